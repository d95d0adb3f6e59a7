"""What a single-axis run compiles on an empty numba cache, and that the cache serves it.

Each check runs in a fresh interpreter with its own temporary ``NUMBA_CACHE_DIR``
(never the shared cache): which dispatchers got a signature, not how long it took.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

#: Dispatchers a default closed-loop run (LuGre, sines, RK4) must not compile.
_NOT_NEEDED = {
    "single_axis": ["_run_samples", "_run_closed_dp5_lugre", "_run_samples_custom"],
    "plant": [
        "disturbance_force", "substep_count", "plant_slopes", "plant_rhs", "plant_step_dp5",
        "dp5_lugre_sines", "dp5_general", "_dp5_stages_general", "_dp5_stages_lugre_sines",
    ],
    "batch": ["_run_one", "_run_batch"],
    "gantry": ["_run_gantry", "gantry_step_rk4", "_coupled_rhs"],
}  # fmt: skip

_PROBE = textwrap.dedent(
    """
    import json, sys
    import servogantry as sg
    from servogantry.models import plant
    from servogantry.simulation import batch, gantry
    from servogantry.simulation.engine import single_axis
    from servogantry.simulation.engine.single_axis import kernels_cached

    modules = {"single_axis": single_axis, "plant": plant, "batch": batch, "gantry": gantry}
    before = kernels_cached(sg.Integrator(method="rk4"))
    if sys.argv[1] == "run":
        sg.simulate(sg.PD(), duration=0.01, integrator=sg.Integrator(method="rk4"))
    names = json.loads(sys.argv[2])
    compiled = sorted(f"{m}.{n}" for m, ns in names.items() for n in ns
                      if getattr(modules[m], n).signatures)
    print(json.dumps({"before": before, "compiled": compiled,
                      "loop": len(single_axis._run_closed_rk4_lugre.signatures),
                      "after": kernels_cached(sg.Integrator(method="rk4"))}))
    """
)


def _probe(cache_dir, action: str) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, action, json.dumps(_NOT_NEEDED)],
        env=env, capture_output=True, text=True, timeout=600, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def cold_then_warm(tmp_path_factory) -> tuple[dict, dict]:
    cache = tmp_path_factory.mktemp("numba-cache")
    return _probe(cache, "run"), _probe(cache, "check")


def test_default_loop_compiles_only_its_kernels(cold_then_warm):
    cold, _ = cold_then_warm
    assert cold["loop"] == 1, "the RK4 LuGre loop compiled once, one signature"
    assert cold["compiled"] == [], "kernels a default run does not need"


def test_kernels_cached_tells_cold_from_warm(cold_then_warm):
    cold, warm = cold_then_warm
    assert cold["before"] is False
    assert cold["after"] is True
    assert warm["before"] is True, "a second process finds the loop in the on-disk cache"
