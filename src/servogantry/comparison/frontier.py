"""The error-activity frontier: every controller at every design bandwidth of protocol 1,
RMS tracking error against the control activity it costs.

One operating point per controller says little; the trade-off curve says which
controller is better at equal activity. All runs go through one
:func:`~servogantry.simulation.batch.simulate_batch` call (compiled, parallel across the
cores), and each row equals the single run of the same configuration.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.controllers import Controller
from servogantry.models.base import ParameterError
from servogantry.simulation.batch import simulate_batch
from servogantry.simulation.scenario import Scenario
from servogantry.simulation.style import UM, controller_style, new_figure, save_png, styled

#: Design bandwidths of the frontier by default [Hz].
DEFAULT_BANDWIDTHS = (20.0, 30.0, 40.0, 60.0, 80.0, 100.0, 120.0, 150.0)
#: Columns of ``frontier.csv`` (SI units: m, V, V/s).
COLUMNS = ("controller", "bandwidth_hz", "rms_error", "max_error_steady", "rms_u", "tv_u",
           "status", "reason")  # fmt: skip
#: Gains that override the bandwidth rule: cleared so that ``bandwidth_hz`` sets them.
BANDWIDTH_GAINS = ("kp", "ki", "kd", "lam", "k1")


def at_bandwidth(scenario: Scenario, name: str, bandwidth_hz: float) -> Controller:
    """Controller ``name`` as the scenario configures it, at design bandwidth
    ``bandwidth_hz`` [Hz] (explicit ``kp, ki, kd, lam, k1`` cleared)."""
    base = scenario.controller(name)
    if "bandwidth_hz" not in type(base).model_fields:
        raise ParameterError(f"frontier: controller {name!r} has no design bandwidth")
    fields = base.model_dump()
    for key in BANDWIDTH_GAINS:
        if key in fields:
            fields[key] = None
    return type(base)(**{**fields, "bandwidth_hz": float(bandwidth_hz)})


def check_bandwidths(bandwidths: Sequence[float]) -> tuple[float, ...]:
    """The bandwidths as floats: each finite and in (0, 2000] Hz, at least one, none
    repeated (a repeated one would run twice)."""
    values = tuple(float(b) for b in bandwidths)
    bad = [b for b in values if not (np.isfinite(b) and 0.0 < b <= 2000.0)]
    if not values or bad:
        raise ParameterError(
            f"bandwidths: {', '.join(f'{b:g}' for b in bad) or 'none given'}: each must be "
            "a design bandwidth in (0, 2000] Hz"
        )
    repeated = sorted({b for b in values if values.count(b) > 1})
    if repeated:
        raise ParameterError(
            f"bandwidths: {', '.join(f'{b:g}' for b in repeated)} Hz given more than once: "
            "each bandwidth runs once, list it once"
        )
    return values


def run_frontier(
    scenario: Scenario,
    controllers: Sequence[str] | None = None,
    bandwidths: Sequence[float] = DEFAULT_BANDWIDTHS,
    progress: Callable[[float], None] | None = None,
    threads: int | None = None,
) -> pd.DataFrame:
    """Run every controller (default: the scenario's) at every bandwidth [Hz] on a
    single-axis ``scenario``; one row per run with :data:`COLUMNS` (a diverged run keeps
    its row, with its status)."""
    if scenario.is_gantry:
        raise ParameterError(
            f"frontier: scenario {scenario.name!r} is a gantry (2-D trajectory): the "
            "frontier runs single-axis scenarios"
        )
    names = list(controllers or scenario.controllers)
    values = check_bandwidths(bandwidths)
    configs = [(name, b) for name in names for b in values]
    common = scenario.simulate_kwargs()
    runs = [{**common, "controller": at_bandwidth(scenario, n, b)} for n, b in configs]
    rows = simulate_batch(runs, steady_after=scenario.steady_after, threads=threads,
                          progress=progress)  # fmt: skip
    table = [{
        "controller": name, "bandwidth_hz": b, "rms_error": row["rms_error"],
        "max_error_steady": row.get("max_error_steady", np.nan), "rms_u": row["rms_u"],
        "tv_u": row["u_total_variation_per_s"], "status": row["status"].upper(),
        "reason": row["reason"],
    } for (name, b), row in zip(configs, rows, strict=True)]  # fmt: skip
    return pd.DataFrame(table, columns=list(COLUMNS))


def pareto_points(frame: pd.DataFrame) -> pd.Series:
    """Whether each finished run is on the frontier of all of them: no other run has both
    a lower-or-equal RMS error and a lower-or-equal TV u (one strictly)."""
    ok = frame["status"] == "OK"
    e, tv = frame["rms_error"].to_numpy(), frame["tv_u"].to_numpy()
    front = np.zeros(len(frame), dtype=bool)
    for i in np.flatnonzero(ok.to_numpy()):
        others = ok.to_numpy() & (np.arange(len(frame)) != i)
        better = others & (e <= e[i]) & (tv <= tv[i]) & ((e < e[i]) | (tv < tv[i]))
        front[i] = not better.any()
    return pd.Series(front, index=frame.index)


def below(frame: pd.DataFrame, name: str, reference: str) -> pd.Series:
    """For each bandwidth of ``name``: whether its RMS error lies below ``reference``'s
    frontier at the same TV u (log-log interpolation between ``reference``'s points;
    NaN where its TV u is outside their range or a run is not OK)."""
    own = frame[frame["controller"] == name]
    ref = frame[(frame["controller"] == reference) & (frame["status"] == "OK")]
    ref = ref.sort_values("tv_u")
    result = {}
    for _, row in own.iterrows():
        tv = row["tv_u"]
        if row["status"] != "OK" or ref.empty or not ref["tv_u"].min() <= tv <= ref["tv_u"].max():
            result[row["bandwidth_hz"]] = np.nan
            continue
        log_e = np.interp(np.log(tv), np.log(ref["tv_u"]), np.log(ref["rms_error"]))
        result[row["bandwidth_hz"]] = float(row["rms_error"] < np.exp(log_e))
    return pd.Series(result, name=f"{name} below {reference}", dtype=float)


def dominance_lines(frame: pd.DataFrame) -> list[str]:
    """Plain sentences: where each controller is on the frontier of all the runs."""
    front = pareto_points(frame)
    lines = []
    for name, group in frame.groupby("controller", sort=False):
        on = group[front[group.index]]["bandwidth_hz"].tolist()
        failed = group[group["status"] != "OK"]
        text = (f"{name}: on the frontier at {', '.join(f'{b:g}' for b in on)} Hz" if on
                else f"{name}: dominated at every bandwidth" if len(failed) < len(group)
                else f"{name}: not OK at any bandwidth")  # fmt: skip
        if len(failed):
            where = ", ".join(f"{r.bandwidth_hz:g} Hz {r.status}" for r in failed.itertuples())
            text += f" (not OK, left out: {where})"
        lines.append(text)
    return lines


@styled
def frontier_figure(frame: pd.DataFrame, path: Path, title: str) -> Path:
    """RMS error [µm] against control total variation [V/s], log-log, one line per
    controller (its bandwidths marked), the frontier of all the runs circled."""
    fig = new_figure(7.5, 5.2)
    ax = fig.add_subplot()
    front = pareto_points(frame)
    for name, group in frame.groupby("controller", sort=False):
        done = group[group["status"] == "OK"]
        style = controller_style(name)
        ax.plot(done["tv_u"], done["rms_error"] * UM, lw=1.2, label=name, ms=4, **style)
        for _, row in done.iterrows():
            ax.annotate(f"{row['bandwidth_hz']:g}", (row["tv_u"], row["rms_error"] * UM),
                        textcoords="offset points", xytext=(3, 3), fontsize=6,
                        color=style["color"])  # fmt: skip
        bad = group[group["status"] != "OK"]
        if len(bad):
            ax.scatter(bad["tv_u"], bad["rms_error"] * UM, marker="x", s=28, lw=1.0,
                       color=style["color"], zorder=3)  # fmt: skip
    if (frame["status"] != "OK").any():
        ax.scatter([], [], marker="x", color="0.3", label="not OK (saturated, unstable, stopped)")
    on = frame[front]
    ax.scatter(on["tv_u"], on["rms_error"] * UM, s=70, facecolors="none", edgecolors="0.3",
               lw=0.8, label="frontier of all runs", zorder=3)  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set(xlabel="control total variation TV u [V/s]", ylabel="RMS tracking error [µm]",
           title=title)  # fmt: skip
    ax.grid(True, which="both", lw=0.3, color="0.85")
    ax.legend(fontsize=7, frameon=False)
    fig.text(0.01, 0.01, "labels: design bandwidth [Hz]; lower left is better", fontsize=6.5,
             color="0.3")  # fmt: skip
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.13, top=0.92)
    return save_png(fig, Path(path))


def verdicts(frame: pd.DataFrame, reference: str = "pid") -> list[str]:
    """:func:`dominance_lines`, then for each other controller where it lies against
    ``reference``'s frontier (:func:`below`), as plain sentences."""
    lines = dominance_lines(frame)
    names = list(dict.fromkeys(frame["controller"]))
    if reference not in names:
        return lines
    for name in (n for n in names if n != reference):
        flags = below(frame, name, reference)
        yes = [f"{b:g}" for b, v in flags.items() if v == 1.0]
        no = [f"{b:g}" for b, v in flags.items() if v == 0.0]
        outside = [f"{b:g}" for b, v in flags.items() if np.isnan(v)]
        lines.append(
            f"{name} vs {reference}'s frontier: below at {', '.join(yes) or 'no'} Hz"
            + (f"; above at {', '.join(no)} Hz" if no else "")
            + (f"; outside {reference}'s TV u range at {', '.join(outside)} Hz" if outside else "")
        )
    return lines


def write_frontier(
    frame: pd.DataFrame, out_dir: Path, scenario: Scenario, command: list[str] | None = None
) -> list[Path]:
    """``frontier.csv`` (:data:`COLUMNS`, SI units), ``frontier.png`` and ``frontier.json``
    (scenario, its stage hash, bandwidths, the command, the version and the
    :func:`verdicts`) into ``out_dir``."""
    import datetime
    import json
    import sys

    from servogantry.about import package_version
    from servogantry.tuning import stage_hash

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv = out_dir / "frontier.csv"
    frame.to_csv(csv, index=False, float_format="%.17g")
    png = frontier_figure(frame, out_dir / "frontier.png",
                          f"{scenario.name}: error against control activity")  # fmt: skip
    meta = {
        "schema": "servogantry-frontier", "servogantry_version": package_version(),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": list(sys.argv if command is None else command),
        "scenario": {"name": scenario.name, "sha256": stage_hash(scenario)},
        "controllers": list(dict.fromkeys(frame["controller"])),
        "bandwidths_hz": sorted(set(frame["bandwidth_hz"].tolist())),
        "units": {"rms_error": "m", "max_error_steady": "m", "rms_u": "V", "tv_u": "V/s",
                  "bandwidth_hz": "Hz"},
        "verdicts": verdicts(frame),
    }  # fmt: skip
    info = out_dir / "frontier.json"
    info.write_text(json.dumps(meta, indent=2) + "\n")
    return [csv, png, info]
