"""The reference loops the benchmarks measure against, and servogantry's
configuration of the same loop.

The references ship with the repository in ``benchmarks/reference/``:
``closed_loop.c`` (plain C99: the loop with RK4 x 10 or Dormand-Prince 5,
PID or ASMC; its header states the loop, with the equations of
docs/theory.md) and ``pycontrol_peer.py`` (the same loop assembled with
python-control). Every benchmark builds and runs them by default; to compare
against other programs of the same command-line shape instead, pass
``--anchor-dir DIR`` or set the environment variable
``SERVOGANTRY_ANCHOR_DIR`` (the option wins) to a folder holding
``closed_loop.c`` and/or ``pycontrol_peer.py``.

The loop is scenario ``sine`` on the X axis: RK4 with 10 sub-steps of 10 us,
a 0.1 µm encoder without noise or delay, a backward difference with a 2 kHz
first-order low-pass, |u| <= 10 V, the PID's triple pole at 2 pi 40 rad/s
and the ASMC's SI gains below.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import servogantry as sg
from servogantry.controllers import ASMC, PID

#: The shipped reference loops.
REFERENCE_DIR = Path(__file__).resolve().parent / "reference"
#: Environment variable naming another folder of reference programs.
ANCHOR_DIR_ENV = "SERVOGANTRY_ANCHOR_DIR"
#: How the C reference is built (into a temporary directory): gcc -O2
#: -march=native as ISO C99 with floating-point contraction off. numba does not
#: fuse multiply-adds, and gcc's default GNU mode would on an FMA machine; the
#: quantised loop turns those last bits into metric differences of 1e-3 (2.6e-3
#: measured on the ASMC with dp5). Without contraction the C loop performs
#: servogantry's operations and reproduces its metrics to the last digit.
C_FLAGS = ("-std=c99", "-O2", "-march=native", "-ffp-contract=off")
DURATION = 10.0
TS = 1e-4


def anchor_controller(name: str):
    """The anchor's controller: ``PID()`` (triple pole at 2 pi 40 rad/s) or the
    ASMC of docs/theory.md eqs. (8)-(15) with the anchor's raw SI adaptation gains."""
    if name == "pid":
        return PID()
    if name == "asmc":
        return ASMC(
            theta_init=0.5, leakage=0.0, adaptation="si",
            gamma1=1e14, gamma2=1e9, gamma3=1e19, gammaD=1e3,
        )  # fmt: skip
    raise ValueError(f"controller must be 'pid' or 'asmc', got {name!r}")


def anchor_simulation(name: str, duration: float = DURATION, integrator=None) -> dict:
    """Keyword arguments of :func:`servogantry.simulate` for the anchor loop."""
    return {
        "controller": anchor_controller(name),
        "trajectory": sg.Sine(amplitude=1e-3, frequency=0.5),
        "duration": duration,
        "Ts": TS,
        "axis": sg.Axis(),
        "friction": sg.LuGre(),
        "sensor": sg.Sensor(resolution=1e-7, noise_rms=0.0, delay_samples=0),
        "disturbance": sg.Disturbance(),
        # the reference loop's scheme, spelled out: it stays RK4 x 10 whatever the default
        "integrator": integrator or sg.Integrator(method="rk4", substeps=10, max_rate_step=0.0),
    }


def add_anchor_dir_option(parser: argparse.ArgumentParser) -> None:
    """``--anchor-dir DIR``: compare against the programs in DIR instead of the shipped ones."""
    parser.add_argument(
        "--anchor-dir",
        type=Path,
        default=None,
        help=f"folder with closed_loop.c / pycontrol_peer.py to compare against instead of "
        f"the shipped benchmarks/reference (default: ${ANCHOR_DIR_ENV}, else the shipped ones)",
    )


def anchor_dir(option: Path | None = None) -> Path:
    """The folder of the reference programs: ``option`` (``--anchor-dir``), else
    ``$SERVOGANTRY_ANCHOR_DIR``, else the shipped :data:`REFERENCE_DIR`."""
    if option is not None:
        return Path(option).expanduser().resolve()
    env = os.environ.get(ANCHOR_DIR_ENV)
    if env:
        return Path(env).expanduser().resolve()
    return REFERENCE_DIR


def describe(folder: Path) -> str:
    """``benchmarks/reference`` for the shipped folder, else the folder as given."""
    return "benchmarks/reference" if folder == REFERENCE_DIR else str(folder)


def parse_metrics(text: str) -> dict[str, float]:
    """``name value`` lines of the references' output as floats (others skipped)."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^(\w+)\s+([-+0-9.eE]+)(\s|$)", line)
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


_BUILDS: dict[Path, Path] = {}
_BUILD_DIR: tempfile.TemporaryDirectory | None = None


def build_c_anchor(folder: Path) -> Path:
    """Compile ``folder/closed_loop.c`` with ``gcc`` and :data:`C_FLAGS` into a
    temporary directory (once per process); returns the executable."""
    global _BUILD_DIR
    source = folder / "closed_loop.c"
    if source in _BUILDS:
        return _BUILDS[source]
    gcc = shutil.which("gcc")
    if gcc is None:
        raise SystemExit("the C reference needs gcc on PATH")
    if not source.is_file():
        raise SystemExit(f"{source} not found (--anchor-dir / ${ANCHOR_DIR_ENV})")
    if _BUILD_DIR is None:
        _BUILD_DIR = tempfile.TemporaryDirectory(prefix="servogantry-anchor-")
    exe = Path(_BUILD_DIR.name) / f"closed_loop_{len(_BUILDS)}"
    build = subprocess.run(
        [gcc, *C_FLAGS, "-o", str(exe), str(source), "-lm"], capture_output=True, text=True
    )
    if build.returncode != 0:
        raise SystemExit(f"building {source} failed:\n{build.stderr}")
    _BUILDS[source] = exe
    return exe


def run_c_anchor(folder: Path, controller: str, repeats: int, *extra: str) -> dict:
    """Build (once) and run ``folder/closed_loop.c``: ``closed_loop CONTROLLER
    REPEATS [name=value ...]``; returns its metrics (``rms_e``, ``wall_s`` =
    best of ``repeats``, ...)."""
    exe = build_c_anchor(folder)
    run = subprocess.run(
        [str(exe), controller, str(repeats), *extra], capture_output=True, text=True
    )
    if run.returncode != 0:
        raise SystemExit(f"{folder / 'closed_loop.c'} {controller} {' '.join(extra)}: "
                         f"exit {run.returncode}\n{run.stderr}")  # fmt: skip
    return parse_metrics(run.stdout)


def run_pycontrol_peer(folder: Path, controller: str, horizon: float) -> dict:
    """Run ``folder/pycontrol_peer.py discrete CONTROLLER T=HORIZON`` with this
    interpreter; returns its metrics (``rms_e``, ``wall_s`` of its one run, ...)."""
    peer = folder / "pycontrol_peer.py"
    if not peer.is_file():
        raise SystemExit(f"{peer} not found (--anchor-dir / ${ANCHOR_DIR_ENV})")
    try:
        import control  # noqa: F401
    except ImportError:
        raise SystemExit('python-control is not installed: pip install ".[bench]"') from None
    out = subprocess.run(
        [sys.executable, str(peer), "discrete", controller, f"T={horizon:g}"],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    return parse_metrics(out)
