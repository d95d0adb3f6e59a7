"""Sweep files: parsing, validation and expansion into runs (format: docs/sweeps.md).

A sweep file is YAML (read with :func:`read_yaml_mapping`, the project's safe
loader) naming one or more scenarios, the controllers, a grid (cartesian
product) and seeded random draws over dotted parameter paths such as
``friction.Fs`` or ``gains.asmc.l0``. :func:`load_sweep` checks everything
before anything runs: every error raises :class:`ParameterError` with a
message naming the key (``grid.friction.Fs[2]: ...``).

Expansion is deterministic: runs are numbered 0..N-1 in the order scenario,
controller, grid point (axes in file order, the last varying fastest),
random sample; the random draws come from ``numpy.random.default_rng(seed)``,
one key after another in file order, all drawn up front. A run is a light,
picklable dict (:meth:`SweepSpec.iter_runs`); :func:`build_run` turns it,
with :meth:`SweepSpec.context`, into the keyword arguments of the batch
simulator (on a Dask worker too).
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError
from servogantry.simulation.engine import check_timing
from servogantry.simulation.scenario import (
    BUILTIN_SCENARIOS,
    GANTRY_FIELDS,
    Scenario,
    load_scenario,
    read_yaml_mapping,
)

#: Version of the expansion rules (part of the sweep digest).
FORMAT_VERSION = 1

TOP_KEYS = ("name", "description", "scenario", "scenarios", "controllers", "duration",
            "steady_after", "fixed", "seed", "samples", "grid", "random", "trace_every",
            "chunk_size", "command_limit", "position_limit", "controller_model")  # fmt: skip
DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "integers", "choice")
GRID_HELPERS = ("linspace", "geomspace")
CONTROLLER_MODELS = ("nominal", "true")
#: Scenario fields a path may not start with (set elsewhere, or gantry only).
_NOT_SWEPT = ("name", "description", "controllers", "gains", *GANTRY_FIELDS)
#: Tag keys: a different model or trajectory kind is a different scenario file.
_TAGS = {"friction": "model", "nominal_friction": "model", "trajectory": "kind"}
#: Rows' own columns: a swept path may not take these names.
RESERVED_COLUMNS = ("run_id", "scenario", "controller", "sample")


def _clean(err: Exception) -> str:
    """A ParameterError's message on one line, without the ``invalid parameters:`` header."""
    lines = [line.strip() for line in str(err).splitlines()]
    return "; ".join(line for line in lines if line and line != "invalid parameters:")


def _number(value: Any, key: str, *, low: float | None = None, strict_low: bool = False) -> float:
    """A finite real number (not a bool), optionally bounded below."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParameterError(f"{key} = {value!r}: must be a finite number")
    if low is not None and (value <= low if strict_low else value < low):
        raise ParameterError(f"{key} = {value!r}: must be {'>' if strict_low else '>='} {low:g}")
    return float(value)


def _positive(data: dict, key: str, default: float) -> float:
    return _number(data.get(key, default), key, low=0.0, strict_low=True)


def _integer(value: Any, key: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(f"{key} = {value!r}: must be an integer")
    if value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ParameterError(f"{key} = {value!r}: must be {bound}")
    return value


def _scalar(value: Any, key: str) -> Any:
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    raise ParameterError(
        f"{key} = {value!r}: a swept value must be a finite number, a string, a boolean or null"
    )


def _with(tree: dict, parts: list[str] | tuple[str, ...], value: Any) -> dict:
    """Copy of the nested mapping ``tree`` with ``tree[p0][p1]... = value`` (copy on write)."""
    out = dict(tree)
    head = parts[0]
    out[head] = value if len(parts) == 1 else _with(tree.get(head) or {}, parts[1:], value)
    return out


def _accepts_float(annotation: Any) -> bool:
    if annotation is float:
        return True
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        return float in typing.get_args(annotation)
    return False


@dataclass(frozen=True)
class Distribution:
    """One random key: ``{uniform: [low, high]}`` and the like (docs/sweeps.md).

    Parameters
    ----------
    kind : str
        One of ``DISTRIBUTIONS``.
    args : tuple
        ``uniform``/``log-uniform``: (low, high); ``normal``: (mean, std);
        ``integers``: (low, high), both included; ``choice``: the values.
    clip : (low, high) or None
        Optional bounds the draws are clipped to (``None`` on a side: open).
    """

    kind: str
    args: tuple
    clip: tuple[float | None, float | None] | None = None

    @property
    def is_float(self) -> bool:
        return self.kind in ("uniform", "normal", "log-uniform")

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """``n`` draws as plain Python values."""
        a = self.args
        if self.kind == "uniform":
            x = rng.uniform(a[0], a[1], n)
        elif self.kind == "normal":
            x = rng.normal(a[0], a[1], n)
        elif self.kind == "log-uniform":
            x = np.exp(rng.uniform(math.log(a[0]), math.log(a[1]), n))
        elif self.kind == "integers":
            x = rng.integers(a[0], a[1], n, endpoint=True)
        else:
            return [a[i] for i in rng.integers(0, len(a), n).tolist()]
        if self.clip is not None:
            low, high = self.clip
            x = np.clip(x, -np.inf if low is None else low, np.inf if high is None else high)
        return x.tolist()


def _distribution(value: Any, key: str) -> Distribution:
    """Parse ``{name: args[, clip: [low, high]]}``."""
    if not isinstance(value, dict):
        raise ParameterError(
            f"{key} = {value!r}: must be a mapping like {{uniform: [low, high]}}; "
            f"distributions: {', '.join(DISTRIBUTIONS)}"
        )
    data = dict(value)
    clip = data.pop("clip", None)
    names = list(data)
    if len(names) != 1 or names[0] not in DISTRIBUTIONS:
        bad = [n for n in names if n not in DISTRIBUTIONS]
        what = f"unknown distribution {bad[0]!r}" if bad else "give exactly one distribution"
        raise ParameterError(
            f"{key}: {what}; must be one of {', '.join(DISTRIBUTIONS)} (plus optional clip)"
        )
    kind = names[0]
    args = data[kind]
    where = f"{key}.{kind}"
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise ParameterError(f"{where} = {args!r}: must be a non-empty list of values")
        if clip is not None:
            raise ParameterError(f"{key}.clip: not available for choice")
        return Distribution(kind, tuple(_scalar(v, f"{where}[{i}]") for i, v in enumerate(args)))
    if not isinstance(args, list) or len(args) != 2:
        meaning = "[mean, std]" if kind == "normal" else "[low, high]"
        raise ParameterError(f"{where} = {args!r}: must be a list of two numbers {meaning}")
    if kind == "integers":
        low, high = (_integer(v, f"{where}[{i}]", -(2**62), 2**62) for i, v in enumerate(args))
        if high < low:
            raise ParameterError(f"{where} = {args!r}: need low <= high (both included)")
        if clip is not None:
            raise ParameterError(f"{key}.clip: not available for integers")
        return Distribution(kind, (low, high))
    a, b = (_number(v, f"{where}[{i}]") for i, v in enumerate(args))
    if kind == "normal" and b < 0:
        raise ParameterError(f"{where}[1] = {args[1]!r}: the standard deviation must be >= 0")
    if kind in ("uniform", "log-uniform") and not a < b:
        raise ParameterError(f"{where} = {args!r}: need low < high")
    if kind == "log-uniform" and a <= 0:
        raise ParameterError(f"{where}[0] = {args[0]!r}: log-uniform bounds must be > 0")
    bounds = None
    if clip is not None:
        if not isinstance(clip, list) or len(clip) != 2:
            raise ParameterError(f"{key}.clip = {clip!r}: must be [low, high] (null: open side)")
        bounds = tuple(
            None if c is None else _number(c, f"{key}.clip[{i}]") for i, c in enumerate(clip)
        )
        if None not in bounds and bounds[1] < bounds[0]:
            raise ParameterError(f"{key}.clip = {clip!r}: need low <= high")
    return Distribution(kind, (a, b), bounds)


def _grid_values(value: Any, key: str) -> list:
    """A grid axis: a non-empty list, or ``{linspace|geomspace: [start, stop, n]}``."""
    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in GRID_HELPERS:
            raise ParameterError(
                f"{key} = {value!r}: a grid axis is a list of values or one of "
                f"{{linspace: [start, stop, n]}}, {{geomspace: [start, stop, n]}}"
            )
        helper, args = next(iter(value.items()))
        where = f"{key}.{helper}"
        if not isinstance(args, list) or len(args) != 3:
            raise ParameterError(f"{where} = {args!r}: must be [start, stop, n]")
        start, stop = _number(args[0], f"{where}[0]"), _number(args[1], f"{where}[1]")
        n = _integer(args[2], f"{where}[2]", 1, 100_000)
        if helper == "geomspace" and (start <= 0 or stop <= 0):
            raise ParameterError(f"{where} = {args!r}: geomspace bounds must be > 0")
        fn = np.linspace if helper == "linspace" else np.geomspace
        return fn(start, stop, n).tolist()
    if not isinstance(value, list) or not value:
        raise ParameterError(f"{key} = {value!r}: must be a non-empty list of values")
    return [_scalar(v, f"{key}[{i}]") for i, v in enumerate(value)]


@dataclass(frozen=True)
class SweptPath:
    """A resolved dotted path: where it points and whether floats are expected."""

    text: str
    parts: tuple[str, ...]
    controller: str | None  # gains.<controller>.* paths: that controller only
    accepts_float: bool
    accepts_int_only: bool


def _walk(obj: BaseModel, parts: tuple[str, ...], key: str) -> Any:
    """Annotation of the field at ``parts`` below the model ``obj``."""
    for i, name in enumerate(parts):
        fields = type(obj).model_fields
        owner = type(obj).__name__
        if name not in fields:
            allowed = [f for f in fields if f not in _NOT_SWEPT]
            hint = difflib.get_close_matches(name, allowed, n=1)
            did = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ParameterError(
                f"{key}: unknown parameter {name!r} of {owner}{did}; allowed: {', '.join(allowed)}"
            )
        value = getattr(obj, name)
        if value is None and name.startswith("nominal_"):
            value = getattr(obj, name.removeprefix("nominal_"))
        last = i == len(parts) - 1
        if last and isinstance(value, BaseModel):
            sub = ", ".join(type(value).model_fields)
            raise ParameterError(
                f"{key}: {name} is a parameter set ({type(value).__name__}); sweep one of its "
                f"fields: {sub}"
            )
        if last:
            return fields[name].annotation
        if not isinstance(value, BaseModel):
            raise ParameterError(
                f"{key}: {owner}.{name} is a value; it has no field {parts[i + 1]!r}"
            )
        obj = value
    raise AssertionError("unreachable")  # pragma: no cover


def resolve_path(
    text: Any, key: str, scenarios: dict[str, Scenario], controllers: set[str]
) -> SweptPath:
    """Check a dotted path against every scenario (or the controller it names)."""
    if not isinstance(text, str) or not text or any(not p for p in text.split(".")):
        raise ParameterError(f"{key}: {text!r} is not a dotted parameter path like friction.Fs")
    parts = tuple(text.split("."))
    if text in RESERVED_COLUMNS:
        raise ParameterError(f"{key}: {text!r} is a column of its own; not a parameter path")
    roots = [f for f in Scenario.model_fields if f not in _NOT_SWEPT]
    if parts[0] == "gains":
        if len(parts) < 3:
            raise ParameterError(f"{key}: a gain path is gains.<controller>.<field>")
        name = parts[1]
        if name not in CONTROLLERS:
            raise ParameterError(
                f"{key}: controller {name!r} is not one of {', '.join(sorted(CONTROLLERS))}"
            )
        if name not in controllers:
            raise ParameterError(
                f"{key}: controller {name!r} is not in this sweep "
                f"(controllers: {', '.join(sorted(controllers))})"
            )
        annotation = _walk(CONTROLLERS[name](), parts[2:], key)
        return SweptPath(text, parts, name, _accepts_float(annotation), annotation is int)
    if parts[0] not in roots:
        hint = difflib.get_close_matches(parts[0], roots, n=1)
        did = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ParameterError(
            f"{key}: unknown parameter {parts[0]!r}{did}; a path starts with one of "
            f"{', '.join(roots)}, or is gains.<controller>.<field>"
        )
    if len(parts) == 2 and _TAGS.get(parts[0]) == parts[1]:
        raise ParameterError(
            f"{key}: {text} cannot be swept; to compare {parts[1]}s, list one scenario file "
            "per choice under scenarios:"
        )
    annotations = set()
    for name, sc in scenarios.items():
        try:
            annotations.add(_walk(sc, parts, key))
        except ParameterError as err:
            if len(scenarios) == 1:
                raise
            raise ParameterError(f"{err} (scenario {name})") from None
    annotation = annotations.pop()
    return SweptPath(text, parts, None, _accepts_float(annotation), annotation is int)


def _coerce(path: SweptPath, value: Any) -> Any:
    """YAML integers for float fields become floats (one column type)."""
    if path.accepts_float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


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
        if name not in CONTROLLERS:
            raise ParameterError(f"controllers[{i}] = {name!r}: must be one of {allowed}")
    if len(set(value)) != len(value):
        raise ParameterError(f"controllers = {value!r}: a controller is listed twice")
    return {name: tuple(value) for name in scenarios}


@dataclass
class SweepSpec:
    """A validated sweep (build with :func:`load_sweep` or :func:`parse_sweep`).

    Attributes
    ----------
    name : str
        Sweep name (default: the file stem).
    scenarios : dict
        Base scenario of each name, with ``duration``, ``steady_after`` and
        ``fixed`` applied (and the controllers' model pinned, see
        ``controller_model``).
    controllers : dict
        Controllers swept for each scenario.
    grid : dict
        Path -> list of values (cartesian product).
    random : dict
        Path -> :class:`Distribution`.
    samples : int
        Random draws (1 without ``random``).
    seed : int
        Seed of ``numpy.random.default_rng``.
    trace_every : int
        Store every ``trace_every``-th sample of the traces (0: metrics only).
    chunk_size : int
        Runs per committed chunk.
    command_limit : float
        ``|u|`` before clipping beyond which a run is stopped as diverged [V].
    position_limit : float
        ``|x1|`` beyond which a run is stopped as diverged [m].
    controller_model : {"nominal", "true"}
        ``nominal``: swept plant values change the true plant only; ``true``:
        the controllers' model follows them.
    """

    name: str
    scenarios: dict[str, Scenario]
    controllers: dict[str, tuple[str, ...]]
    grid: dict[str, list] = field(default_factory=dict)
    random: dict[str, Distribution] = field(default_factory=dict)
    samples: int = 1
    seed: int = 0
    trace_every: int = 0
    chunk_size: int = 16
    command_limit: float = 1e3
    position_limit: float = 1.0
    controller_model: str = "nominal"
    description: str = ""
    _paths: dict[str, SweptPath] = field(default_factory=dict, repr=False)
    _draws: dict[str, list] | None = field(default=None, repr=False)

    @property
    def columns(self) -> tuple[str, ...]:
        """The swept parameters (grid then random keys, file order): one column each."""
        return (*self.grid, *self.random)

    def path(self, text: str) -> SweptPath:
        return self._paths[text]

    def draws(self) -> dict[str, list]:
        """Every random key's draws (``samples`` each), drawn once, up front."""
        if self._draws is None:
            rng = np.random.default_rng(self.seed)
            self._draws = {
                p: [_coerce(self._paths[p], v) for v in d.draw(rng, self.samples)]
                for p, d in self.random.items()
            }
        return self._draws

    def _applies(self, path: str, controller: str) -> bool:
        owner = self._paths[path].controller
        return owner is None or owner == controller

    def _grid_size(self, controller: str) -> int:
        return math.prod(len(v) for p, v in self.grid.items() if self._applies(p, controller))

    def __len__(self) -> int:
        return sum(self._grid_size(c) * self.samples for s in self.scenarios
                   for c in self.controllers[s])  # fmt: skip

    def iter_runs(self) -> Iterator[dict]:
        """Runs in run_id order: ``{run_id, scenario, controller, sample, params}``.

        ``params`` maps each swept path that applies to the run (a
        ``gains.<c>.*`` path applies to controller ``c`` only) to its value.
        """
        draws = self.draws()
        run_id = 0
        for scenario in self.scenarios:
            for controller in self.controllers[scenario]:
                axes = [(p, v) for p, v in self.grid.items() if self._applies(p, controller)]
                keys = [p for p in self.random if self._applies(p, controller)]
                for point in itertools.product(*(v for _, v in axes)):
                    fixed = {p: value for (p, _), value in zip(axes, point, strict=True)}
                    for sample in range(self.samples):
                        params = {**fixed, **{p: draws[p][sample] for p in keys}}
                        yield {"run_id": run_id, "scenario": scenario, "controller": controller,
                               "sample": sample, "params": params}  # fmt: skip
                        run_id += 1

    def context(self) -> dict:
        """What :func:`build_run` needs besides a run: plain, picklable data."""
        return {
            "scenarios": {name: sc.model_dump() for name, sc in self.scenarios.items()},
            "position_limit": self.position_limit,
            "command_limit": self.command_limit,
            "trace_every": self.trace_every,
        }

    def digest(self) -> str:
        """SHA-256 of everything that decides the rows (not ``chunk_size``)."""
        h = hashlib.sha256()
        head = {
            "format": FORMAT_VERSION,
            "scenarios": {n: sc.model_dump(mode="json") for n, sc in self.scenarios.items()},
            "options": {k: v for k, v in self.context().items() if k != "scenarios"},
            "columns": list(self.columns),
        }
        h.update(json.dumps(head, sort_keys=True).encode())
        for run in self.iter_runs():
            h.update(json.dumps(run, sort_keys=True).encode())
        return h.hexdigest()

    def validate_runs(self) -> None:
        """Build every run's scenario and controller (cached), before anything runs."""
        context = self.context()
        seen_scenarios: set = set()
        seen_controllers: set = set()
        for run in self.iter_runs():
            items = run["params"].items()
            sc_key = (run["scenario"], tuple(i for i in items if not i[0].startswith("gains.")))
            gain_key = (run["scenario"], run["controller"],
                        tuple(i for i in items if i[0].startswith("gains.")))  # fmt: skip
            if sc_key in seen_scenarios and gain_key in seen_controllers:
                continue
            try:
                build_run(context, run)
            except ParameterError as err:
                raise ParameterError(self._diagnose(context, run, err)) from None
            seen_scenarios.add(sc_key)
            seen_controllers.add(gain_key)

    def _diagnose(self, context: dict, run: dict, err: ParameterError) -> str:
        """Name the key responsible for a run's error (the first one invalid on its own)."""
        params = run["params"]
        label = f"run {run['run_id']}"
        for path, value in params.items():
            try:
                build_run(context, {**run, "params": {path: value}})
            except ParameterError:
                if path in self.grid:
                    label = f"grid.{path}[{self.grid[path].index(value)}]"
                else:
                    label = f"random.{path} (sample {run['sample']}: drew {value!r})"
                    if self.random[path].is_float:
                        label += " (to clip the draws into range, add clip: [low, high])"
                break
        where = [run["scenario"], run["controller"]] if label.startswith("run") else []
        if len(self.scenarios) > 1 and not where:
            where.append(f"scenario {run['scenario']}")
        if len(params) > 1 or (label.startswith("run") and params):
            where.append(", ".join(f"{p} = {v!r}" for p, v in params.items()))
        detail = f" ({'; '.join(where)})" if where else ""
        return f"{label}{detail}: {_clean(err)}"


def build_run(context: dict, run: dict) -> tuple[dict, float]:
    """Keyword arguments of the batch simulator for ``run``, and its ``steady_after`` [s].

    Parameters
    ----------
    context : dict
        :meth:`SweepSpec.context`.
    run : dict
        One run of :meth:`SweepSpec.iter_runs`.

    Returns
    -------
    (dict, float)
        ``{"controller": ..., "trajectory": ..., ...}`` (the keywords of
        ``servogantry.simulate``) and the steady-state window start [s].
    """
    tree = context["scenarios"][run["scenario"]]
    gains = []
    for path, value in run["params"].items():
        parts = path.split(".")
        if parts[0] == "gains":
            gains.append((parts[2:], value))
        else:
            tree = _with(tree, parts, value)
    sc = Scenario(**tree)
    name = run["controller"]
    if gains:
        cls = CONTROLLERS[name]
        data = cls(**sc.gains.get(name, {})).model_dump()
        for parts, value in gains:
            data = _with(data, parts, value)
        controller = cls(**data)
    else:
        controller = sc.controller(name)
    check_timing(sc.duration, sc.Ts, context["position_limit"])
    kwargs = sc.simulate_kwargs()
    kwargs.pop("metadata")
    kwargs["controller"] = controller
    kwargs["position_limit"] = context["position_limit"]
    return kwargs, sc.steady_after


def _fixed_tree(tree: dict, overrides: list[tuple[SweptPath, Any]]) -> dict:
    for p, value in overrides:
        if p.controller is not None:
            gains = dict(tree["gains"])
            gains[p.controller] = _with(gains.get(p.controller, {}), p.parts[2:], value)
            tree = {**tree, "gains": gains}
        else:
            tree = _with(tree, p.parts, value)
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
        dist = _distribution(value, f"random.{text}")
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
