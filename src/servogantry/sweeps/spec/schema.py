"""Sweep file schema: the top keys, parsing and loading a file."""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError, describe_value
from servogantry.models.files import read_yaml_mapping
from servogantry.simulation.engine import check_timing
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from servogantry.sweeps.spec.checks import _clean, _integer, _number, _positive
from servogantry.sweeps.spec.distributions import parse_distribution
from servogantry.sweeps.spec.expansion import SweepSpec, with_value
from servogantry.sweeps.spec.grid import _grid_values
from servogantry.sweeps.spec.paths import SweptPath, _coerce, resolve_path

TOP_KEYS = ("name", "description", "scenario", "scenarios", "controllers", "duration",
            "steady_after", "fixed", "seed", "samples", "grid", "random", "trace_every",
            "chunk_size", "command_limit", "position_limit", "controller_model")  # fmt: skip
CONTROLLER_MODELS = ("nominal", "true")


def _load_scenarios(data: dict, base_dir: Path) -> dict[str, Scenario]:
    if "scenario" in data and "scenarios" in data:
        raise ParameterError("scenario, scenarios: give one of them, not both")
    if "scenarios" in data:
        entries = data["scenarios"]
        if not isinstance(entries, list) or not entries:
            raise ParameterError(f"scenarios = {entries!r}: must be a non-empty list")
        keys = [f"scenarios[{i}]" for i in range(len(entries))]
    else:
        entries = [data.get("scenario", "sine")]
        keys = ["scenario"]
    out: dict[str, Scenario] = {}
    for key, entry in zip(keys, entries, strict=True):
        if not isinstance(entry, str) or not entry:
            raise ParameterError(f"{key} = {entry!r}: must be a built-in name or a YAML path")
        source: str | Path = entry
        if entry not in BUILTIN_SCENARIOS and not Path(entry).is_absolute():
            source = base_dir / entry
        try:
            sc = load_scenario(source)
        except ParameterError as err:
            raise ParameterError(f"{key}: {_clean(err)}") from None
        if sc.is_gantry:
            raise ParameterError(
                f"{key}: scenario {sc.name!r} has a 2-D trajectory (gantry); sweeps run "
                "single-axis scenarios only"
            )
        if sc.name in out:
            raise ParameterError(f"{key}: a second scenario named {sc.name!r}; names must differ")
        out[sc.name] = sc
    return out


def _controllers(data: dict, scenarios: dict[str, Scenario]) -> dict[str, tuple[str, ...]]:
    if "controllers" not in data:
        return {name: tuple(sc.controllers) for name, sc in scenarios.items()}
    value = data["controllers"]
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ParameterError(f"controllers = {value!r}: must be a non-empty list of names")
    allowed = ", ".join(sorted(CONTROLLERS))
    for i, name in enumerate(value):
        if not isinstance(name, str) or name not in CONTROLLERS:
            shown = describe_value(name)
            raise ParameterError(f"controllers[{i}] = {shown}: must be one of {allowed}")
    if len(set(value)) != len(value):
        raise ParameterError(f"controllers = {value!r}: a controller is listed twice")
    return {name: tuple(value) for name in scenarios}


def _fixed_tree(tree: dict, overrides: list[tuple[SweptPath, Any]]) -> dict:
    for p, value in overrides:
        if p.controller is not None:
            gains = dict(tree["gains"])
            gains[p.controller] = with_value(gains.get(p.controller, {}), p.parts[2:], value)
            tree = {**tree, "gains": gains}
        else:
            tree = with_value(tree, p.parts, value)
    return tree


def _apply_fixed(
    scenarios: dict[str, Scenario], fixed: dict, controllers: dict[str, tuple[str, ...]]
) -> dict[str, Scenario]:
    """Scenarios with the ``fixed`` overrides (paths like the grid's) applied together."""
    swept = {c for cs in controllers.values() for c in cs}
    out = {}
    for name, sc in scenarios.items():
        where = f" (scenario {name})" if len(scenarios) > 1 else ""
        overrides = []
        for path, value in fixed.items():
            p = resolve_path(path, f"fixed.{path}", {name: sc}, swept)
            overrides.append((p, _coerce(p, value)))
        base = sc.model_dump()
        try:
            sc = Scenario(**_fixed_tree(base, overrides))
            check_timing(sc.duration, sc.Ts, 1.0)
        except ParameterError as err:
            key = "fixed"
            for p, value in overrides:  # name the key that is wrong on its own, if any
                try:
                    single = Scenario(**_fixed_tree(base, [(p, value)]))
                    check_timing(single.duration, single.Ts, 1.0)
                except ParameterError:
                    key = p.text if p.text in ("duration", "steady_after") else f"fixed.{p.text}"
                    break
            raise ParameterError(f"{key}{where}: {_clean(err)}") from None
        out[name] = sc
    return out


def _pin_nominal(sc: Scenario, paths: list[SweptPath], mode: str) -> Scenario:
    """Keep the controllers' model at the scenario's plant when the true plant is swept."""
    roots = {p.parts[0] for p in paths if p.controller is None}
    changes = {}
    for section in ("axis", "friction"):
        nominal = f"nominal_{section}"
        if getattr(sc, nominal) is not None:
            continue
        if nominal in roots or (mode == "nominal" and section in roots):
            changes[nominal] = getattr(sc, section)
    return sc.model_copy(update=changes) if changes else sc


def parse_sweep(data: dict, base_dir: Path = Path("."), name: str = "sweep") -> SweepSpec:
    """Validate a parsed sweep file (see :func:`load_sweep`); paths relative to ``base_dir``."""
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        hint = difflib.get_close_matches(str(unknown[0]), TOP_KEYS, n=1)
        did = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ParameterError(f"{unknown[0]}: unknown key{did}; allowed keys: {', '.join(TOP_KEYS)}")
    scenarios = _load_scenarios(data, base_dir)
    controllers = _controllers(data, scenarios)
    swept = {c for cs in controllers.values() for c in cs}

    fixed = data.get("fixed") or {}
    if not isinstance(fixed, dict):
        raise ParameterError(f"fixed = {fixed!r}: must be a mapping of path: value")
    fixed = dict(fixed)
    for key in ("duration", "steady_after"):
        if key in data:
            if key in fixed:
                raise ParameterError(f"{key}: also given under fixed; give it once")
            fixed[key] = _number(data[key], key, low=0.0, strict_low=key == "duration")
    scenarios = _apply_fixed(scenarios, fixed, controllers)

    sections = {}
    for section in ("grid", "random"):
        value = data.get(section) or {}
        if not isinstance(value, dict):
            raise ParameterError(f"{section} = {value!r}: must be a mapping of path: values")
        sections[section] = value
    paths: dict[str, SweptPath] = {}
    for section, entries in sections.items():
        for text in entries:
            key = f"{section}.{text}"
            if text in paths:
                raise ParameterError(f"{key}: also swept in grid; sweep a parameter once")
            if text in fixed:
                raise ParameterError(f"{key}: also set under fixed; give it once")
            paths[text] = resolve_path(text, key, scenarios, swept)
    grid = {}
    for text, value in sections["grid"].items():
        p = paths[text]
        grid[text] = [_coerce(p, v) for v in _grid_values(value, f"grid.{text}")]
    random = {}
    for text, value in sections["random"].items():
        dist = parse_distribution(value, f"random.{text}")
        if dist.is_float and paths[text].accepts_int_only:
            raise ParameterError(
                f"random.{text}: {dist.kind} draws real numbers but {text} is an integer; "
                "use {integers: [low, high]}"
            )
        random[text] = dist

    if random:
        if "samples" not in data:
            raise ParameterError("samples: required with random (the number of draws)")
        samples = _integer(data["samples"], "samples", 1, 10_000_000)
    else:
        if "samples" in data:
            raise ParameterError(
                "samples: needs a random section (without random draws every sample is the "
                "same run)"
            )
        samples = 1
    mode = data.get("controller_model", "nominal")
    if mode not in CONTROLLER_MODELS:
        raise ParameterError(
            f"controller_model = {mode!r}: must be one of {', '.join(CONTROLLER_MODELS)}"
        )
    scenarios = {n: _pin_nominal(sc, list(paths.values()), mode) for n, sc in scenarios.items()}
    label = data.get("name", name)
    if not isinstance(label, str) or not label:
        raise ParameterError(f"name = {label!r}: must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ParameterError(f"description = {description!r}: must be a string")
    spec = SweepSpec(
        name=label,
        description=description,
        scenarios=scenarios,
        controllers=controllers,
        grid=grid,
        random=random,
        samples=samples,
        seed=_integer(data.get("seed", 0), "seed", 0, 2**63 - 1),
        trace_every=_integer(data.get("trace_every", 0), "trace_every", 0),
        chunk_size=_integer(data.get("chunk_size", 16), "chunk_size", 1, 100_000),
        command_limit=_positive(data, "command_limit", 1e3),
        position_limit=_positive(data, "position_limit", 1.0),
        controller_model=mode,
        _paths=paths,
    )
    spec.validate_runs()
    return spec


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (YAML; format: docs/sweeps.md).

    Parameters
    ----------
    path : str or Path
        The sweep file; scenario paths in it are relative to its folder.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ParameterError
        Unreadable file, unknown key or path, bad distribution, a value out
        of its field's range, ...: the message names the key.
    """
    path = Path(path)
    data = read_yaml_mapping(path, "sweep file")
    try:
        return parse_sweep(data, path.parent, path.stem)
    except ParameterError as err:
        raise ParameterError(f"sweep file {str(path)!r}: {err}") from None
