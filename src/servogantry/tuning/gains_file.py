"""Gains files: the protocol-2 (equal activity) gains of a scenario, as written by
``servogantry tune --out FILE.yaml`` and read by ``servogantry run --gains FILE.yaml``.

Layout (YAML; SI units)::

    format: servogantry-gains
    version: 1
    servogantry_version: 0.1.0
    created: 2026-12-16T20:00:00+00:00
    scenario: {name: sine, sha256: ...}   # the stage the gains were tuned on
    budget: {rms_u: 0.12, tv_u: 445.0, max_sensitivity_db: 6.0}  # [V], [V/s], Ms [dB]
    procedure: servogantry.tuning.tuner
    controllers:
      pid:
        gains: {kp: 2.1e6, ki: 8.8e8, kd: 1.2e3}
        metrics: {rms_error: 2.4e-8, ..., sensitivity_peak_db: 5.1}  # on the nominal stage
        feasible: true
        evaluations: 60

``scenario.sha256`` is :func:`stage_hash`: what the tuner sees of a scenario (its
nominal stage, reference, sensor, integrator and timing; not its name, controllers or
gains), so a file applies to the scenario it was tuned on and to nothing else unless
forced. The single-controller JSON that ``tune --out`` wrote before version 1 is read
too (it has no hash: it applies with a warning). The built-in scenarios' stored gains
are files of this format in ``servogantry/tuning/gains/``.
"""

from __future__ import annotations

import datetime
import hashlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError, describe_value
from servogantry.models.files import read_yaml_file
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario
from servogantry.tuning.tuner import nominal_scenario

GAINS_FORMAT = "servogantry-gains"
GAINS_VERSION = 1
#: Built-in scenarios whose stored gains are another's: ``circle`` runs each gantry axis
#: on a 0.5 Hz sinusoid like ``sine`` (its Y axis is lighter; the controllers' nominal
#: model accounts for that). ``mismatch`` needs no entry: its nominal stage is ``sine``'s
#: (same :func:`stage_hash`).
TUNED_ON = {"circle": "sine"}


class GainsFileError(ParameterError):
    """A gains file that cannot be used (unreadable, malformed, or for another stage)."""


@dataclass
class ControllerGains:
    """One controller's entry: ``gains`` (controller fields), the ``metrics`` they gave
    on the nominal stage (SI), whether they met the budget, evaluations spent."""

    gains: dict[str, Any]
    metrics: dict[str, float] = field(default_factory=dict)
    feasible: bool = True
    evaluations: int = 0


@dataclass
class GainsFile:
    """A read gains file (see the module docstring); ``source``: where it came from."""

    scenario_name: str
    scenario_sha256: str | None
    controllers: dict[str, ControllerGains]
    budget: dict[str, float] = field(default_factory=dict)
    servogantry_version: str = ""
    created: str = ""
    source: str = ""

    def gains(self, controller: str) -> dict[str, Any]:
        """The gains of ``controller``; a :class:`GainsFileError` naming the file and the
        controllers it has if it has none."""
        try:
            return dict(self.controllers[controller].gains)
        except KeyError:
            raise GainsFileError(
                f"{self.source}: no gains for controller {controller!r} (it has "
                f"{', '.join(self.controllers) or 'none'})"
            ) from None

    def to_dict(self) -> dict:
        return {
            "format": GAINS_FORMAT, "version": GAINS_VERSION,
            "servogantry_version": self.servogantry_version, "created": self.created,
            "scenario": {"name": self.scenario_name, "sha256": self.scenario_sha256},
            "budget": dict(self.budget), "procedure": "servogantry.tuning.tuner",
            "controllers": {
                name: {"gains": c.gains, "metrics": c.metrics, "feasible": c.feasible,
                       "evaluations": c.evaluations}
                for name, c in self.controllers.items()
            },
        }  # fmt: skip


def stage_hash(scenario: Scenario) -> str:
    """SHA-256 of what the tuner sees of ``scenario``: its nominal stage (the controllers'
    model), reference, sensor, disturbance, integrator and timing, as YAML; the name,
    description, controllers, gains and motion-metric settings do not count."""
    seen = nominal_scenario(scenario).model_copy(
        update={"name": "", "description": "", "controllers": ("pid",), "gains": {}}
    )
    return hashlib.sha256(seen.to_yaml(exclude=("motion",)).encode()).hexdigest()


def gains_file(scenario: Scenario, results: dict, created: str | None = None) -> GainsFile:
    """The gains file of :func:`~servogantry.tuning.tune` results (``{name: TuningResult}``,
    one shared budget) on ``scenario``."""
    from servogantry.simulation.results import package_version

    budget = next(iter(results.values())).budget
    limits = {"rms_u": budget.rms_u, "tv_u": budget.tv_u}
    if budget.max_sensitivity_db is not None:
        limits["max_sensitivity_db"] = budget.max_sensitivity_db
    return GainsFile(
        scenario_name=scenario.name, scenario_sha256=stage_hash(scenario),
        controllers={name: ControllerGains(r.gains, r.metrics, r.feasible, r.evaluations)
                     for name, r in results.items()},
        budget=limits,
        servogantry_version=package_version(),
        created=created or datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    )  # fmt: skip


def write_gains_file(path: str | Path, gains: GainsFile) -> Path:
    """Write ``gains`` as YAML (the layout of the module docstring)."""
    path = Path(path)
    path.write_text(yaml.safe_dump(gains.to_dict(), sort_keys=False))
    return path


def read_gains_file(path: str | Path) -> GainsFile:
    """Read a gains file (YAML of this format, or the older single-controller JSON)."""
    where = f"gains file {path}"
    doc = read_yaml_file(path, "gains file")
    if not isinstance(doc, dict):
        raise GainsFileError(f"{where}: a mapping expected, got {describe_value(doc)}")
    parsed = _parse(doc, where) if "format" in doc else _parse_legacy(doc, where)
    parsed.source = str(path)
    return parsed


def _parse(doc: dict, where: str) -> GainsFile:
    if doc.get("format") != GAINS_FORMAT:
        raise GainsFileError(f"{where}: format = {describe_value(doc.get('format'))}: "
                             f"must be {GAINS_FORMAT!r}")  # fmt: skip
    if doc.get("version") != GAINS_VERSION:
        raise GainsFileError(f"{where}: version = {describe_value(doc.get('version'))}: this "
                             f"servogantry reads version {GAINS_VERSION}")  # fmt: skip
    scenario = doc.get("scenario")
    if not isinstance(scenario, dict) or not isinstance(scenario.get("name"), str):
        raise GainsFileError(f"{where}: scenario: a mapping with name and sha256 expected")
    entries = doc.get("controllers")
    if not isinstance(entries, dict) or not entries:
        raise GainsFileError(f"{where}: controllers: a mapping of controller name to gains")
    controllers = {}
    for name, entry in entries.items():
        if not isinstance(entry, dict):
            raise GainsFileError(f"{where}: controllers.{name}: a mapping expected")
        controllers[name] = ControllerGains(
            _gains(entry.get("gains"), f"{where}: controllers.{name}.gains", name),
            dict(entry.get("metrics") or {}), bool(entry.get("feasible", True)),
            int(entry.get("evaluations", 0)),
        )  # fmt: skip
    return GainsFile(
        scenario_name=scenario["name"], scenario_sha256=scenario.get("sha256"),
        controllers=controllers, budget=dict(doc.get("budget") or {}),
        servogantry_version=str(doc.get("servogantry_version", "")),
        created=str(doc.get("created", "")),
    )  # fmt: skip


def _parse_legacy(doc: dict, where: str) -> GainsFile:
    """The JSON that ``tune --out`` wrote before gains files: one controller, no hash."""
    name, scenario = doc.get("controller"), doc.get("scenario")
    if not isinstance(name, str) or not isinstance(scenario, str) or "gains" not in doc:
        raise GainsFileError(
            f"{where}: neither a gains file (format: {GAINS_FORMAT}) nor the JSON of "
            "`servogantry tune --out` (controller, scenario, gains)"
        )
    entry = ControllerGains(_gains(doc["gains"], f"{where}: gains", name),
                            dict(doc.get("metrics") or {}), bool(doc.get("feasible", True)),
                            int(doc.get("evaluations", 0)))  # fmt: skip
    return GainsFile(scenario, None, {name: entry}, dict(doc.get("budget") or {}))


def _gains(gains: Any, where: str, controller: str) -> dict[str, Any]:
    if controller not in CONTROLLERS:
        raise GainsFileError(f"{where}: {controller!r} is not one of {', '.join(CONTROLLERS)}")
    if not isinstance(gains, dict):
        raise GainsFileError(f"{where}: a mapping of gain name to value expected")
    fields = CONTROLLERS[controller].model_fields
    unknown = sorted(set(gains) - set(fields))
    if unknown:
        raise GainsFileError(f"{where}: {', '.join(map(str, unknown))} not parameters of "
                             f"{controller} ({', '.join(sorted(fields))})")  # fmt: skip
    try:
        CONTROLLERS[controller](**gains)
    except ValueError as err:
        raise GainsFileError(f"{where}: {err}") from None
    return dict(gains)


def check_gains_apply(gains: GainsFile, scenario: Scenario, force: bool = False) -> list[str]:
    """Whether ``gains`` were tuned on ``scenario`` (its :func:`stage_hash`): the warnings
    to show (none when they were); a :class:`GainsFileError` when they were tuned on
    another stage, unless ``force``."""
    if gains.scenario_sha256 is None:
        return [f"{gains.source}: no scenario hash (an older tune output): it cannot tell "
                f"whether its gains were tuned on {scenario.name!r}"]  # fmt: skip
    if gains.scenario_sha256 == stage_hash(scenario):
        return []
    text = (f"{gains.source} was tuned on another stage ({gains.scenario_name!r}, hash "
            f"{gains.scenario_sha256[:12]}) than {scenario.name!r} (hash "
            f"{stage_hash(scenario)[:12]})")  # fmt: skip
    if not force:
        raise GainsFileError(f"{text}; tune this scenario, or force the file's use")
    return [f"{text}: used as forced"]


def _packaged(name: str) -> GainsFile:
    text = resources.files("servogantry.tuning").joinpath(f"gains/{name}.yaml").read_text()
    doc = yaml.safe_load(text)
    parsed = _parse(doc, f"stored gains of {name}")
    parsed.source = f"stored gains of {name} (servogantry/tuning/gains/{name}.yaml)"
    return parsed


def stored_gains(scenario: Scenario) -> GainsFile | None:
    """The stored protocol-2 gains of a built-in scenario, unchanged (same name and
    :func:`stage_hash` as the built-in); ``None`` for any other scenario."""
    builtin = BUILTIN_SCENARIOS.get(scenario.name)
    if builtin is None or stage_hash(scenario) != stage_hash(builtin):
        return None
    name = TUNED_ON.get(scenario.name, scenario.name)
    for candidate in (name, *(s for s in BUILTIN_SCENARIOS if s != name)):
        if resources.files("servogantry.tuning").joinpath(f"gains/{candidate}.yaml").is_file():
            stored = _packaged(candidate)
            if candidate == name or stored.scenario_sha256 == stage_hash(scenario):
                return stored
    return None


def tuned_gains(scenario: str, controller: str) -> dict[str, Any]:
    """Stored protocol-2 gains of ``controller`` for the built-in scenario ``scenario``
    (:func:`~servogantry.tuning.gains_file.stored_gains`; ``mismatch`` has ``sine``'s, its
    nominal stage). Raises ``KeyError`` naming what is missing and the command that
    tunes it."""
    stored = stored_gains(BUILTIN_SCENARIOS[scenario]) if scenario in BUILTIN_SCENARIOS else None
    hint = (f"run `servogantry tune {scenario if scenario in BUILTIN_SCENARIOS else 'FILE.yaml'}"
            f" --controllers {controller} --out tuned.yaml`")  # fmt: skip
    if stored is None:
        raise KeyError(f"no stored protocol-2 gains for scenario {scenario!r}; {hint}")
    try:
        return stored.gains(controller)
    except GainsFileError:
        raise KeyError(
            f"no stored protocol-2 gains for controller {controller!r} on scenario "
            f"{scenario!r}; {hint}"
        ) from None
