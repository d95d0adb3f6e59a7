"""The project's reference loops (``closed_loop.c``, ``pycontrol_peer.py``) and
servogantry's configuration of the same loop, shared by the benchmarks.

The anchor loop is scenario ``sine`` on the X axis, exactly as the header of
``closed_loop.c`` states it: RK4 with 10 sub-steps of 10 us, a 0.1 um encoder
without noise or delay, a backward difference with a 2 kHz first-order
low-pass, |u| <= 10 V, and the anchor's gains.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import servogantry as sg
from servogantry.controllers import ASMC, PID

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_ANCHOR_DIR = REPO_ROOT / ".." / "shared" / "bench"
DURATION = 10.0
TS = 1e-4


def anchor_controller(name: str):
    """The anchor's controller: ``PID()`` (triple pole at 2 pi 40 rad/s) or the
    ASMC of asmc.md eqs. (8)-(15) with the anchor's raw SI adaptation gains."""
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
        "integrator": integrator or sg.Integrator(substeps=10, max_rate_step=0.0),
    }


def parse_metrics(text: str) -> dict[str, float]:
    """``name value`` lines of the anchors' output as floats (others skipped)."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^(\w+)\s+([-+0-9.eE]+)(\s|$)", line)
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def run_c_anchor(anchor_dir: Path, controller: str, repeats: int, *extra: str) -> dict:
    """Build ``closed_loop.c`` with ``gcc -O2 -march=native`` and run it;
    returns its metrics (``rms_e``, ``wall_s`` = best of ``repeats``, ...)."""
    source = anchor_dir / "closed_loop.c"
    gcc = shutil.which("gcc")
    if gcc is None or not source.is_file():
        raise SystemExit(f"need gcc and {source} (pass --anchor-dir)")
    with tempfile.TemporaryDirectory(prefix="anchor-") as tmp:
        exe = Path(tmp) / "closed_loop"
        subprocess.run(
            [gcc, "-O2", "-march=native", "-o", str(exe), str(source), "-lm"], check=True
        )
        out = subprocess.run(
            [str(exe), controller, str(repeats), *extra], check=True, capture_output=True, text=True
        ).stdout
    return parse_metrics(out)
