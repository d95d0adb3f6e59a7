"""A validated sweep, its expansion into runs, and a run's inputs."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError
from servogantry.simulation.batch import check_run_size
from servogantry.simulation.engine import check_timing, work_limit
from servogantry.simulation.scenario import Scenario
from servogantry.sweeps.spec.checks import _clean
from servogantry.sweeps.spec.distributions import Distribution
from servogantry.sweeps.spec.paths import SweptPath, _coerce

#: Version of the expansion rules (part of the sweep digest).
FORMAT_VERSION = 1


def with_value(tree, parts: list[str] | tuple[str, ...], value: Any):
    """Copy of the nested mapping ``tree`` with ``tree[p0][p1]... = value`` (copy on write);
    a part that is a whole number indexes a list (``command_filters.0.frequency_hz``)."""
    head = parts[0]
    if isinstance(tree, list | tuple):
        out = list(tree)
        i = int(head)
        out[i] = value if len(parts) == 1 else with_value(out[i], parts[1:], value)
        return out
    out = dict(tree)
    out[head] = value if len(parts) == 1 else with_value(tree.get(head) or {}, parts[1:], value)
    return out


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

    def check_size(self) -> None:
        """Refuse a sweep of more runs than ``work_limit("runs")`` (default
        :data:`~servogantry.simulation.engine.MAX_RUNS`, 100 000), counted
        from the grid's axis lengths and ``samples``, before anything is
        expanded or drawn."""
        total = len(self)
        limit = work_limit("runs")
        if total > limit:
            sizes = " x ".join(f"{len(v)} ({p})" for p, v in self.grid.items())
            factors = ", ".join(filter(None, (
                f"grid {sizes}" if sizes else "", f"samples {self.samples}"
                if self.random else "", f"{sum(map(len, self.controllers.values()))} "
                "scenario-controller pairs",
            )))  # fmt: skip
            raise ParameterError(
                f"the sweep has {total:,} runs ({factors}), beyond the limit of "
                f"{limit:,.0f} runs: split it into several sweep files or use fewer grid "
                "points or samples (the limit: servogantry sweep --max-runs, or "
                "servogantry.simulation.work_limits(runs=...))"
            )

    def validate_runs(self) -> None:
        """Build every run's scenario and controller (cached), before anything runs
        (after :meth:`check_size`)."""
        self.check_size()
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
        try:  # the base scenario alone (a fixed duration beyond the limits, ...)
            build_run(context, {**run, "params": {}})
        except ParameterError:
            params = {}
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
            tree = with_value(tree, parts, value)
    sc = Scenario(**tree)
    name = run["controller"]
    if gains:
        cls = CONTROLLERS[name]
        data = cls(**sc.gains.get(name, {})).model_dump()
        for parts, value in gains:
            data = with_value(data, parts, value)
        controller = cls(**data)
    else:
        controller = sc.controller(name)
    n = check_timing(sc.duration, sc.Ts, context["position_limit"])
    kwargs = sc.simulate_kwargs()
    kwargs.pop("metadata")
    check_run_size("simulate", n, sc.Ts, kwargs, trace_every=context["trace_every"], hint="")
    kwargs["controller"] = controller
    kwargs["position_limit"] = context["position_limit"]
    return kwargs, sc.steady_after
