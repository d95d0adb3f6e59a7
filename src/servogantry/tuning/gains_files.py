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
        feasible: true        # within the budget, and the run is OK
        status: OK            # the tuned run's assessment: OK, SATURATED, UNSTABLE, ...
        reasons: []           # why it is not OK, with the numbers
        evaluations: 60

``scenario.sha256`` is :func:`stage_hash`: what the tuner sees of a scenario (its
nominal stage, reference, sensor, integrator and timing; not its name, controllers or
gains), so a file applies to the scenario it was tuned on and to nothing else unless
forced. The single-controller JSON that ``tune --out`` wrote before version 1 is read
too (it has no hash: it applies with a warning). The built-in scenarios' stored gains
are files of this format in ``servogantry/tuning/gains/``.

Every field is checked when a file is read (:func:`read_gains_file`), and a bad one is a
:class:`GainsFileError` naming the file and the field; so are the safe YAML reader's
refusals (:func:`servogantry.models.files.read_yaml_file`). ``status`` and ``reasons``
(:mod:`servogantry.simulation.assessment`) came after version 1's first files: a file
without them is read, its status unknown (``None``).
"""

from __future__ import annotations

import datetime
import hashlib
import math
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError, describe_value
from servogantry.models.files import read_yaml_file
from servogantry.models.yaml_safe import load_yaml_text
from servogantry.simulation.assessment import ASSESSED
from servogantry.simulation.results import Status
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario
from servogantry.tuning.tuner import nominal_scenario

GAINS_FORMAT = "servogantry-gains"
GAINS_VERSION = 1
#: Built-in scenarios whose stored gains are another's: ``circle`` runs each gantry axis
#: on a 0.5 Hz sinusoid like ``sine`` (its Y axis is lighter; the controllers' nominal
#: model accounts for that). ``mismatch`` needs no entry: its nominal stage is ``sine``'s
#: (same :func:`stage_hash`).
TUNED_ON = {"circle": "sine"}
#: Statuses a controller's entry may record: the assessment's, and the simulator's stops.
STATUSES = (*ASSESSED, *(s.name for s in Status if s is not Status.OK))


class GainsFileError(ParameterError):
    """A gains file that cannot be used (unreadable, malformed, or for another stage)."""


@dataclass
class ControllerGains:
    """One controller's entry: ``gains`` (controller fields), the ``metrics`` they gave
    on the nominal stage (SI), whether they met the budget with a run that is ``OK``,
    evaluations spent, and the ``status`` and ``reasons`` of the tuned run
    (:mod:`servogantry.simulation.assessment`; ``None`` in a file written before
    statuses were recorded)."""

    gains: dict[str, Any]
    metrics: dict[str, float] = field(default_factory=dict)
    feasible: bool = True
    evaluations: int = 0
    status: str | None = None
    reasons: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        doc = {"gains": dict(self.gains), "metrics": dict(self.metrics),
               "feasible": self.feasible}  # fmt: skip
        if self.status is not None:
            doc.update(status=self.status, reasons=list(self.reasons))
        doc["evaluations"] = self.evaluations
        return doc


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
            "controllers": {name: c.to_dict() for name, c in self.controllers.items()},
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
    from servogantry.about import package_version

    budget = next(iter(results.values())).budget
    limits = {"rms_u": budget.rms_u, "tv_u": budget.tv_u}
    if budget.max_sensitivity_db is not None:
        limits["max_sensitivity_db"] = budget.max_sensitivity_db
    return GainsFile(
        scenario_name=scenario.name, scenario_sha256=stage_hash(scenario),
        controllers={name: ControllerGains(r.gains, r.metrics, r.feasible, r.evaluations,
                                           r.status, tuple(r.reasons))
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
    """Read a gains file (YAML of this format, or the older single-controller JSON),
    every field checked: a :class:`GainsFileError` naming the file and the field (or
    the reader's refusal: not UTF-8, invalid YAML, a tag, an alias bomb) otherwise."""
    where = f"gains file {path}"
    try:
        doc = read_yaml_file(path, "gains file")
    except ParameterError as err:  # the safe reader's refusals, as this file's errors
        raise GainsFileError(str(err)) from None
    parsed = parse_gains(doc, where)
    parsed.source = str(path)
    return parsed


def parse_gains(doc: Any, where: str) -> GainsFile:
    """A parsed document (``read_gains_file``'s, or any mapping) as a :class:`GainsFile`;
    ``where`` names it in the messages."""
    if not isinstance(doc, dict):
        raise GainsFileError(f"{where}: a mapping expected, got {describe_value(doc)}")
    return _parse(doc, where) if "format" in doc else _parse_legacy(doc, where)


#: Keys of a gains file, of its ``scenario`` and ``budget`` and of a controller's entry.
TOP_KEYS = ("format", "version", "servogantry_version", "created", "scenario", "budget",
            "procedure", "controllers")  # fmt: skip
SCENARIO_KEYS = ("name", "sha256")
BUDGET_KEYS = ("rms_u", "tv_u", "max_sensitivity_db")
ENTRY_KEYS = ("gains", "metrics", "feasible", "status", "reasons", "evaluations")
#: Keys of the JSON that ``tune --out`` wrote before gains files.
LEGACY_KEYS = ("scenario", "controller", "gains", "metrics", "feasible", "budget", "evaluations")
#: What a JSON writer puts for the non-finite metrics (``Ms = inf``), read back as floats.
_JSON_SPECIALS = {"Infinity": math.inf, "-Infinity": -math.inf, "NaN": math.nan}
_SHA256 = re.compile(r"[0-9a-f]{64}")


def _bad(where: str, field: str, value: Any, must: str) -> GainsFileError:
    return GainsFileError(f"{where}: {field} = {describe_value(value)}: {must}")


def _mapping(value: Any, where: str, field: str, keys: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise _bad(where, field, value, f"must be a mapping with {', '.join(keys)}")
    unknown = [k for k in value if k not in keys]
    if unknown:
        raise GainsFileError(f"{where}: {field}: unknown key {describe_value(unknown[0])} "
                             f"(the keys are {', '.join(keys)})")  # fmt: skip
    return value


def _text(value: Any, where: str, field: str) -> str:
    if isinstance(value, datetime.datetime | datetime.date):  # an unquoted YAML timestamp
        return value.isoformat()
    if not isinstance(value, str):
        raise _bad(where, field, value, "must be a string (quote it)")
    return value


def _flag(value: Any, where: str, field: str) -> bool:
    if not isinstance(value, bool):
        raise _bad(where, field, value, "must be true or false")
    return value


def _count(value: Any, where: str, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise _bad(where, field, value, "must be a whole number >= 0 (simulations spent)")
    return value


def _positive(value: Any, where: str, field: str, unit: str) -> float:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if not (number and math.isfinite(value) and value > 0):
        raise _bad(where, field, value, f"must be a finite number > 0 [{unit}]")
    return float(value)


def _metrics(value: Any, where: str, field: str) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _bad(where, field, value, "must be a mapping of metric name to number")
    out = {}
    for name, number in value.items():
        if isinstance(number, str) and number in _JSON_SPECIALS:
            number = _JSON_SPECIALS[number]
        if isinstance(number, bool) or not isinstance(number, int | float):
            raise _bad(where, f"{field}.{name}", number, "must be a number (SI units)")
        out[name] = float(number)
    return out


def _budget(value: Any, where: str) -> dict[str, float]:
    if value is None:
        return {}
    budget = _mapping(value, where, "budget", BUDGET_KEYS)
    for key in ("rms_u", "tv_u"):
        if key not in budget:
            raise GainsFileError(f"{where}: budget: {key} is missing (budget: rms_u [V], "
                                 "tv_u [V/s], max_sensitivity_db [dB])")  # fmt: skip
    units = {"rms_u": "V", "tv_u": "V/s", "max_sensitivity_db": "dB"}
    return {k: _positive(v, where, f"budget.{k}", units[k]) for k, v in budget.items()
            if v is not None or k != "max_sensitivity_db"}  # fmt: skip


def _entry(name: str, entry: Any, where: str, field: str, legacy: bool = False) -> ControllerGains:
    """One controller's entry (``legacy``: the older JSON's top level, ``entry``)."""
    keys = LEGACY_KEYS if legacy else ENTRY_KEYS
    entry = _mapping(entry, where, field or "the file", keys)
    at = f"{field}." if field else ""
    if "gains" not in entry:
        raise GainsFileError(f"{where}: {at}gains is missing (the controller's gains)")
    status = entry.get("status")
    if status is not None and status not in STATUSES:
        raise _bad(where, f"{at}status", status, f"must be one of {', '.join(STATUSES)}")
    reasons = entry.get("reasons") or []
    if not isinstance(reasons, list) or not all(isinstance(r, str) for r in reasons):
        raise _bad(where, f"{at}reasons", reasons, "must be a list of strings")
    feasible = _flag(entry.get("feasible", True), where, f"{at}feasible")
    if feasible and status not in (None, "OK"):
        raise GainsFileError(f"{where}: {at}feasible is true but {at}status = {status}: a "
                             "tuned run that is not OK is not feasible")  # fmt: skip
    return ControllerGains(
        _gains(entry["gains"], f"{where}: {at}gains", name),
        _metrics(entry.get("metrics"), where, f"{at}metrics"), feasible,
        _count(entry.get("evaluations", 0), where, f"{at}evaluations"), status, tuple(reasons),
    )  # fmt: skip


def _parse(doc: dict, where: str) -> GainsFile:
    if doc.get("format") != GAINS_FORMAT:
        raise GainsFileError(f"{where}: format = {describe_value(doc.get('format'))}: "
                             f"must be {GAINS_FORMAT!r}")  # fmt: skip
    version = doc.get("version")
    if isinstance(version, bool) or version != GAINS_VERSION:
        raise GainsFileError(f"{where}: version = {describe_value(version)}: this "
                             f"servogantry reads version {GAINS_VERSION}")  # fmt: skip
    _mapping(doc, where, "the file", TOP_KEYS)
    if "scenario" not in doc:
        raise GainsFileError(f"{where}: scenario is missing (a mapping with name and sha256)")
    scenario = _mapping(doc["scenario"], where, "scenario", SCENARIO_KEYS)
    name = scenario.get("name")
    if not isinstance(name, str) or not name:
        raise _bad(where, "scenario.name", name, "must be the scenario's name (a string)")
    sha = scenario.get("sha256")
    if sha is not None and not (isinstance(sha, str) and _SHA256.fullmatch(sha)):
        raise _bad(where, "scenario.sha256", sha, "must be 64 lowercase hex digits (or null)")
    entries = doc.get("controllers")
    if not isinstance(entries, dict) or not entries:
        raise GainsFileError(f"{where}: controllers: a mapping of controller name to gains")
    controllers = {
        cname: _entry(cname, entry, where, f"controllers.{cname}")
        for cname, entry in entries.items()
    }
    for key in ("servogantry_version", "created", "procedure"):
        if doc.get(key) is not None:
            _text(doc[key], where, key)
    return GainsFile(
        scenario_name=name, scenario_sha256=sha, controllers=controllers,
        budget=_budget(doc.get("budget"), where),
        servogantry_version=_text(doc.get("servogantry_version") or "", where,
                                  "servogantry_version"),
        created=_text(doc.get("created") or "", where, "created"),
    )  # fmt: skip


def _parse_legacy(doc: dict, where: str) -> GainsFile:
    """The JSON that ``tune --out`` wrote before gains files: one controller, no hash."""
    name, scenario = doc.get("controller"), doc.get("scenario")
    if not isinstance(name, str) or not isinstance(scenario, str) or "gains" not in doc:
        raise GainsFileError(
            f"{where}: neither a gains file (format: {GAINS_FORMAT}) nor the JSON of "
            "`servogantry tune --out` (controller, scenario, gains)"
        )
    entry = _entry(name, doc, where, "", legacy=True)
    return GainsFile(scenario, None, {name: entry}, _budget(doc.get("budget"), where))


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
    another stage, unless ``force``. A built-in's own stored gains (``circle``'s are
    ``sine``'s, :data:`TUNED_ON`) apply without a word."""
    if gains.scenario_sha256 is None:
        return [f"{gains.source}: no scenario hash (an older tune output): it cannot tell "
                f"whether its gains were tuned on {scenario.name!r}"]  # fmt: skip
    if gains.scenario_sha256 == stage_hash(scenario):
        return []
    own = stored_gains(scenario)
    if own is not None and own.source == gains.source:
        return []
    text = (f"{gains.source} was tuned on another stage ({gains.scenario_name!r}, hash "
            f"{gains.scenario_sha256[:12]}) than {scenario.name!r} (hash "
            f"{stage_hash(scenario)[:12]})")  # fmt: skip
    if not force:
        raise GainsFileError(f"{text}; tune this scenario, or force the file's use")
    return [f"{text}: used as forced"]


def _packaged(name: str) -> GainsFile:
    text = resources.files("servogantry.tuning").joinpath(f"gains/{name}.yaml").read_text()
    where = f"stored gains of {name}"
    parsed = parse_gains(load_yaml_text(text, where), where)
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
    (:func:`~servogantry.tuning.gains_files.stored_gains`; ``mismatch`` has ``sine``'s, its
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
