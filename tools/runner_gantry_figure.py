"""Regenerate docs/figures/runner-gantry-contour.png: the gantry's contour error on the runner.

    python tools/runner_gantry_figure.py [--controllers pid,asmc] [--out PATH] [--duration 4]
                                         [--realtime-options "--priority 50 --cpu 1"]

Builds the C runner and the C virtual stage of ``circle`` (both axes in one
program, with ``integrator: {method: rk4}`` and ``supervisor: {rate_max:
1.0e9}`` as in docs/runner.md, Lockstep) for each controller
(``servogantry.cli.lockstep.build_lockstep``) in a temporary folder, then for
each:

- runs them in lockstep for the whole scenario (``run_lockstep``) and reads
  the runner log's ``contour_error`` [m];
- computes the simulator's contour error on the simulator's measured points
  (``simulate_gantry_reference``: ``trajectory.contour_error`` of the measured
  x, y), which the lockstep run reproduces sample by sample;
- runs the same runner in real time against the free-running C stage (the
  stage program of the build without ``--lockstep``, as ``servogantry
  virtual-hw --backend c --scenario circle`` starts it), with
  ``--force-platform``: a pre-check refusal on a busy machine does not stop
  the run; a trip (``OVERRUN`` on a loaded machine) is a result and shown.

Draws one PNG: top, the contour error [µm] against time [s] of the three runs;
bottom left, lockstep minus simulator [µm] (zero); bottom right, the measured
XY path with its radial error magnified. Prints one line per run (status,
``contour_rms``, ``rms_error_x``/``_y`` [m]; for real time the stale share and
the pre-check's figures). All figures SI inside, µm only on the plot's axes.
"""

from __future__ import annotations

import argparse
import json
import shlex
import socket
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from servogantry.cli.lockstep import (
    LOOPBACK,
    LockstepBuild,
    build_lockstep,
    run_lockstep,
    simulate_gantry_reference,
)
from servogantry.codegen.runner import read_runner_log
from servogantry.simulation.contour import contour_metrics
from servogantry.simulation.engine import Integrator
from servogantry.simulation.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures" / "runner-gantry-contour.png"
#: The supervisor's rate limit out of the way (it would shape the simulator's commands).
SUPERVISOR = "supervisor:\n  rate_max: 1.0e9\n"
#: Micrometres per metre (the plot's unit only).
UM = 1e6
#: Radial error magnification of the XY panel.
MAGNIFY = 200.0
COLORS = {
    "pid": "tab:blue",
    "asmc": "tab:orange",
    "smc": "tab:green",
    "asmc-integral": "tab:purple",
}
#: The real-time runs' colours (beside their controller's lockstep and simulator colour).
REALTIME_COLORS = {
    "pid": "black",
    "asmc": "tab:red",
    "smc": "tab:brown",
    "asmc-integral": "tab:pink",
}
#: Envelope buckets of a dense trace (a compact PNG, the full range drawn).
BUCKETS = 600


def scenario_file(folder: Path, duration: float) -> Path:
    """``circle`` with RK4 and the supervisor's rate limit widened, as a YAML file."""
    sc = load_scenario("circle").replace(
        name="circle-rk4", duration=duration, integrator=Integrator(method="rk4")
    )
    path = folder / "circle-rk4.yaml"
    path.write_text(sc.to_yaml() + SUPERVISOR)
    return path


def run_realtime(build: LockstepBuild, log: Path, options: tuple[str, ...] = ()) -> dict:
    """The runner in real time against the build's free-running C stage on loopback:
    the runner's JSON line, with the stage's counters under ``"stage"``."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, 0))
    port = sock.getsockname()[1]
    stage = subprocess.Popen(
        [
            str(build.stage_program),
            "--fd",
            str(sock.fileno()),
            "--rate",
            repr(build.rate),
            "--exit-on-bye",
            "--duration",
            "600",
        ],
        pass_fds=(sock.fileno(),),
        stdout=subprocess.PIPE,
        text=True,
    )
    sock.close()
    try:
        proc = subprocess.run(
            [
                str(build.runner),
                "--hw",
                f"udp://{LOOPBACK}:{port}",
                "--log",
                str(log),
                "--force-platform",
                *options,
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        out = stage.communicate(timeout=60)[0]
    finally:
        if stage.poll() is None:
            stage.kill()
            stage.wait()
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode not in (0, 1) or not lines:  # 1: tripped, a reported outcome
        raise RuntimeError(f"runner exit {proc.returncode}: {proc.stdout}{proc.stderr}")
    summary = json.loads(lines[-1])
    if "virtual-hw stopped: " in out:
        summary["stage"] = json.loads(out.split("virtual-hw stopped: ", 1)[1])
    return summary


def signed_radial(trajectory, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``|p - c| - R`` per sample [m] (the contour error with its sign: + outside)."""
    cx, cy = trajectory.center
    return np.hypot(x - cx, y - cy) - trajectory.radius


def simulator_figures(ref) -> dict:
    """The simulator's run in the runner's terms: contour error per sample, RMS values."""
    points = np.column_stack([ref.x["measured_position"], ref.y["measured_position"]])
    metrics = contour_metrics(ref.trajectory, ref.time, points)
    out = {
        "status": "simulated",
        "contour_rms": metrics["contour_rms"],
        "contour_max": metrics["contour_max"],
    }
    for a in "xy":
        r = ref.axis(a)
        e = np.asarray(r["measured_position"]) - np.asarray(r["reference"])
        out[f"rms_error_{a}"] = float(np.sqrt(np.mean(e**2)))
    out["time"] = np.asarray(ref.time)
    out["contour_error"] = ref.trajectory.contour_error(points)
    out["x"], out["y"] = points[:, 0], points[:, 1]
    return out


def _num(value, scale: float = 1.0, fmt: str = ".3g") -> str:
    return "null" if value is None else format(value * scale, fmt)


def outcome(summary: dict) -> str:
    """``finished`` or ``tripped OVERRUN at 1.23 s``."""
    if summary["status"] != "tripped":
        return summary["status"]
    return f"tripped {summary['trip_reason']} at {summary['trip_time']:.3f} s"


def run_line(controller: str, kind: str, s: dict) -> str:
    """One printed line of a run (SI)."""
    line = (
        f"{controller:>5} {kind:<9} {outcome(s)}: contour_rms {_num(s['contour_rms'])} m, "
        f"rms_error_x {_num(s['rms_error_x'])} m, rms_error_y {_num(s['rms_error_y'])} m"
    )
    if kind == "real time":
        c = s["platform_check"]
        line += (
            f", samples {s['samples']}, stale_samples {s['stale_samples']}, "
            f"stale_share {_num(s['stale_share'])}, longest_hold {_num(s['longest_hold'])} s,"
            f" deadline_misses {s['deadline_misses']}; platform_check p50 {_num(c['p50'])} "
            f"p99 {_num(c['p99'])} max {_num(c['max'])} longest_hold "
            f"{_num(c['longest_hold'])} s, holds {c['holds']}, forced {c['forced']}"
        )
        if s["status"] == "tripped":
            line += f"; {s['trip_message']}"
    return line


def envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The min/max envelope of a dense trace (its finite samples)."""
    from servogantry.comparison.plotting import envelope as _envelope

    keep = np.isfinite(y)
    return _envelope(t[keep], y[keep], BUCKETS)


def draw(runs: dict, trajectory, out: Path, load: str) -> Path:
    """The figure of ``runs`` (controller -> {"lockstep", "simulator", "realtime"})."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 6), dpi=110)
    grid = fig.add_gridspec(2, 3, height_ratios=(1.3, 1), hspace=0.45, wspace=0.38)
    top = fig.add_subplot(grid[0, :])
    diff = fig.add_subplot(grid[1, :2])
    xy = fig.add_subplot(grid[1, 2])
    # the lockstep and simulated traces set the scale; a real-time excursion beyond is clipped
    peak = (
        max(
            np.nanmax(r[k]["contour_error"])
            for r in runs.values()
            for k in ("lockstep", "simulator")
        )
        * UM
    )
    ymax = 1.9 * peak
    notes, trips = [], []
    for controller, r in runs.items():
        color = COLORS.get(controller)
        lock, sim, rt = r["lockstep"], r["simulator"], r["realtime"]
        s = rt["summary"]
        t, e = envelope(sim["time"], sim["contour_error"] * UM)
        label = f"{controller} simulator, RMS {sim['contour_rms'] * UM:.3f} µm"
        top.plot(t, e, color=color, lw=2.4, alpha=0.4, label=label)
        t, e = envelope(lock["time"], lock["contour_error"] * UM)
        rms = lock["contour_rms"] * UM
        label = f"{controller} lockstep (dashed: on the simulator), RMS {rms:.3f} µm"
        top.plot(t, e, color=color, lw=0.8, ls="--", label=label)
        live = rt["live"]  # the samples before the trip: from it the axes are disabled
        t, e = envelope(rt["time"][live], rt["contour_error"][live] * UM)
        rt_color = REALTIME_COLORS.get(controller, "black")
        label = (
            f"{controller} real time: {outcome(s)}, stale {s['stale_share'] * 100:.2f} %, "
            f"RMS {rt['contour_rms'] * UM:.3f} µm"
        )
        top.plot(t, e, color=rt_color, lw=0.6, alpha=0.85, label=label)
        if s["status"] == "tripped" and t.size:
            trips.append((controller, rt_color, s, t[-1], e[-1]))
        n = min(len(lock["contour_error"]), len(sim["contour_error"]))
        d = (lock["contour_error"][:n] - sim["contour_error"][:n]) * UM
        td, d = envelope(sim["time"][:n], d)
        label = f"{controller}: max |lockstep − simulator| = {np.max(np.abs(d)):.1e} µm"
        diff.plot(td, d, color=color, lw=1.0, label=label)
        c = s["platform_check"]
        notes.append(
            f"{controller} real time: {outcome(s)}, stale share {_num(s['stale_share'])}, "
            f"pre-check p50/p99/max {_num(c['p50'], UM, '.0f')}/{_num(c['p99'], UM, '.0f')}/"
            f"{_num(c['max'], UM, '.0f')} µs ({'held' if c['holds'] else 'did not hold'}"
            f"{', forced' if c['forced'] else ''})"
        )
    for i, (controller, rt_color, s, t_end, e_end) in enumerate(trips):
        y = min(e_end, 0.97 * ymax)
        span = max(r["lockstep"]["time"][-1] for r in runs.values())
        right = t_end > 0.6 * span  # the label on the side with room
        top.plot(t_end, y, marker="x", ms=9, mew=1.8, color=rt_color, ls="none", zorder=5)
        clipped = f" ({e_end:.0f} µm, off scale)" if e_end > ymax else ""
        top.annotate(
            f"{controller} real time: {s['trip_reason']} at {s['trip_time']:.3f} s{clipped}",
            (t_end, y),
            xytext=(t_end + (-0.03 if right else 0.03) * span, 0.9 - 0.12 * i),
            textcoords=("data", "axes fraction"),
            ha="right" if right else "left",
            va="top",
            fontsize=7,
            color=rt_color,
            bbox={"fc": "white", "ec": rt_color, "lw": 0.5, "alpha": 0.9},
            arrowprops={"arrowstyle": "->", "color": rt_color, "lw": 0.6},
            zorder=6,
        )
    top.set_ylim(0.0, ymax)
    top.set_xlabel("time [s]")
    top.set_ylabel("contour error [µm]")
    fig.suptitle(
        "circle (R = 2 mm, 0.5 Hz), both axes in one C runner at 10 kHz: "
        "contour error of the measured point",
        fontsize=9.5,
        y=0.995,
    )
    top.legend(fontsize=6.5, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    top.grid(alpha=0.3)
    diff.set_xlabel("time [s]")
    diff.set_ylabel("difference [µm]")
    diff.set_title("contour error, lockstep run minus simulator: zero", fontsize=9)
    diff.legend(fontsize=7, loc="upper right")
    diff.grid(alpha=0.3)
    # the XY path: the reference circle and the measured points, radial error magnified
    cx, cy = trajectory.center
    R = trajectory.radius
    phi = np.linspace(0.0, 2.0 * np.pi, 361)
    xy.plot(
        (cx + R * np.cos(phi)) * 1e3,
        (cy + R * np.sin(phi)) * 1e3,
        color="0.6",
        lw=0.8,
        label="path",
    )
    first = next(iter(runs))
    styles = {
        "lockstep": {"color": COLORS.get(first), "lw": 0.8, "label": f"{first} lockstep"},
        "realtime": {
            "color": REALTIME_COLORS.get(first, "black"),
            "lw": 0.5,
            "alpha": 0.7,
            "label": f"{first} real time",
        },
    }
    extent = 0.0  # the lockstep trace's: a real-time excursion beyond is clipped
    for kind, style in styles.items():
        run = runs[first][kind]
        x, y = run["x"], run["y"]
        keep = np.isfinite(x) & np.isfinite(y) & run["live"]
        x, y = x[keep][::20], y[keep][::20]
        theta = np.arctan2(y - cy, x - cx)
        rho = R + MAGNIFY * signed_radial(trajectory, x, y)
        px, py = (cx + rho * np.cos(theta)) * 1e3, (cy + rho * np.sin(theta)) * 1e3
        xy.plot(px, py, **style)
        if kind == "lockstep":
            extent = 1.1 * max(np.max(np.abs(px - cx * 1e3)), np.max(np.abs(py - cy * 1e3)))
    xy.set_xlim(cx * 1e3 - extent, cx * 1e3 + extent)
    xy.set_ylim(cy * 1e3 - extent, cy * 1e3 + extent)
    xy.set_aspect("equal")
    xy.set_xlabel("x [mm]")
    xy.set_ylabel("y [mm]")
    xy.set_title(f"XY, radial error × {MAGNIFY:.0f}", fontsize=9)
    xy.legend(fontsize=6, loc="center", framealpha=0.6)
    fig.text(
        0.01,
        0.008,
        "; ".join(notes) + f". Load average (1/5/15 min): {load}.",
        fontsize=6.5,
        wrap=True,
    )
    fig.subplots_adjust(left=0.09, right=0.98, top=0.865, bottom=0.13)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def log_figures(frame, summary: dict) -> dict:
    """The traces of a runner log: time, contour error, measured x, y (SI)."""
    return {
        "summary": summary,
        "time": frame["time"].to_numpy(),
        "contour_error": frame["contour_error"].to_numpy(),
        "x": frame["position_x"].to_numpy(),
        "y": frame["position_y"].to_numpy(),
        "live": frame["tripped"].to_numpy() == 0,  # not tripped yet
        **{k: summary[k] for k in ("contour_rms", "rms_error_x", "rms_error_y")},
    }


def load_average() -> str:
    """The machine's load averages (1, 5, 15 min) as ``uptime`` gives them."""
    try:
        with open("/proc/loadavg") as f:
            return " ".join(f.read().split()[:3])
    except OSError:
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", default="pid,asmc", help="comma-separated, e.g. pid,asmc")
    parser.add_argument("--duration", type=float, default=4.0, help="seconds of circle")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument(
        "--realtime-options",
        default="",
        help="more options of the real-time runner, e.g. '--priority 50'",
    )
    args = parser.parse_args()
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    options = tuple(shlex.split(args.realtime_options))
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = scenario_file(folder, args.duration)
        for controller in controllers:
            print(f"{controller}: building the gantry runner and C stage ...", flush=True)
            build = build_lockstep(controller, scenario, folder / controller, args.duration)
            print(f"{controller}: lockstep run, {args.duration:g} s ...", flush=True)
            lock = run_lockstep(build, folder / f"{controller}-lockstep.bin")
            print(f"{controller}: simulate_gantry ...", flush=True)
            sim = simulator_figures(simulate_gantry_reference(build))
            print(f"{controller}: real-time run, {args.duration:g} s ...", flush=True)
            load = load_average()
            rt_log = folder / f"{controller}-realtime.bin"
            rt = run_realtime(build, rt_log, options)
            runs[controller] = {
                "lockstep": log_figures(lock.log, lock.summary),
                "simulator": sim,
                "realtime": log_figures(read_runner_log(rt_log), rt),
            }
            print(run_line(controller, "lockstep", lock.summary))
            print(run_line(controller, "simulator", sim))
            print(run_line(controller, "real time", rt))
            print(f"{controller}: load average at the real-time run: {load}", flush=True)
        trajectory = build.scenario.trajectory
    print(f"written {draw(runs, trajectory, args.out, load)}")


if __name__ == "__main__":
    main()
