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
from numba_events import COMPILED_LISTENER

_PLANT_GENERAL = ["disturbance_force", "substep_count", "plant_slopes", "plant_rhs"]
_DP5 = ["plant_step_dp5", "dp5_lugre_sines", "dp5_general", "_dp5_stages_general",
        "_dp5_stages_lugre_sines"]  # fmt: skip
_OTHER_LOOPS = {"batch": ["_run_one", "_run_batch"],
                "gantry": ["_run_gantry", "gantry_step_rk4", "_coupled_rhs"]}  # fmt: skip
#: Per integrator: its LuGre closed loop, and the dispatchers a closed-loop run
#: (LuGre, sines) with it must not compile.
_CASES = {
    "dp5": ("_run_closed_dp5_lugre", {
        "single_axis": ["_run_samples", "_run_closed_rk4_lugre", "_run_samples_custom"],
        "plant": [*_PLANT_GENERAL, "plant_step_rk4", "_rk4_general", "dp5_general",
                  "_dp5_stages_general"],
        **_OTHER_LOOPS,
    }),
    "rk4": ("_run_closed_rk4_lugre", {
        "single_axis": ["_run_samples", "_run_closed_dp5_lugre", "_run_samples_custom"],
        "plant": [*_PLANT_GENERAL, *_DP5],
        **_OTHER_LOOPS,
    }),
}  # fmt: skip

_PROBE = textwrap.dedent(
    """
    import json, sys
    import servogantry as sg
    from servogantry.models import plant
    from servogantry.simulation import batch, gantry
    from servogantry.simulation.engine import single_axis
    from servogantry.simulation.engine.single_axis import kernels_cached

    action, method, loop, names = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
    # the default integrator is Dormand-Prince 5: simulate() without one runs it
    integrator = None if method == "dp5" else sg.Integrator(method=method)
    modules = {"single_axis": single_axis, "plant": plant, "batch": batch, "gantry": gantry}
    before = kernels_cached(integrator)
    if action == "run":
        sg.simulate(sg.PD(), duration=0.01, integrator=integrator)
    compiled = sorted(f"{m}.{n}" for m, ns in names.items() for n in ns
                      if getattr(modules[m], n).signatures)
    print(json.dumps({"before": before, "compiled": compiled,
                      "loop": len(getattr(single_axis, loop).signatures),
                      "after": kernels_cached(integrator)}))
    """
)


def _probe(cache_dir, action: str, method: str) -> dict:
    loop, names = _CASES[method]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, action, method, loop, json.dumps(names)],
        env=env, capture_output=True, text=True, timeout=600, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module", params=["dp5", "rk4"])
def cold_then_warm(request, tmp_path_factory) -> tuple[dict, dict]:
    cache = tmp_path_factory.mktemp("numba-cache")
    return _probe(cache, "run", request.param), _probe(cache, "check", request.param)


@pytest.mark.slow
def test_default_loop_compiles_only_its_kernels(cold_then_warm):
    cold, _ = cold_then_warm
    assert cold["loop"] == 1, "the LuGre loop of the integrator compiled once, one signature"
    assert cold["compiled"] == [], "kernels a run with that integrator does not need"


def test_kernels_cached_tells_cold_from_warm(cold_then_warm):
    cold, warm = cold_then_warm
    assert cold["before"] is False
    assert cold["after"] is True
    assert warm["before"] is True, "a second process finds the loop in the on-disk cache"


_IN_TWO = COMPILED_LISTENER + textwrap.dedent(
    """
    import json
    import servogantry as sg
    from servogantry.models import plant
    from servogantry.simulation import metrics
    from servogantry.simulation.engine import warmup

    waited = []

    class Waiting:  # a progress display: entered after the fork, left after the wait
        def __enter__(self):
            waited.append(("enter", len(compiled)))

        def __exit__(self, *exc):
            waited.append(("exit", len(compiled)))

    done = warmup.compile_in_two(waiting=Waiting)
    sg.tracking_metrics(sg.simulate(sg.PD(), duration=0.01))  # the default loop (DP5, LuGre)
    print(json.dumps({
        "done": done, "compiled_here": compiled, "waited": waited,
        "dp5": [str(s) for s in plant.dp5_lugre_sines.signatures],
        "kernels": {k.py_func.__name__: len(k.signatures) for k in warmup.controller_kernels()},
        "metrics": len(metrics._accumulate_all.signatures),
        "again": warmup.compile_in_two(),
    }))
    """
)


def test_a_first_run_compiles_the_plant_step_in_a_second_process(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", _IN_TWO], env=env, capture_output=True,
                         text=True, timeout=600, check=True)  # fmt: skip
    r = json.loads(out.stdout.strip().splitlines()[-1])
    if (os.cpu_count() or 1) < 2:
        assert r["done"] is False
        return
    assert r["done"] is True
    # the progress display ran around this process's compiling, once
    assert [w[0] for w in r["waited"]] == ["enter", "exit"]
    assert r["waited"][0][1] == 0 and r["waited"][1][1] > 0
    # the forked process compiled the step; this one loaded it from the cache
    assert "dp5_lugre_sines" not in r["compiled_here"]
    assert len(r["dp5"]) == 1
    # the loop called the kernels with the signature they were compiled for
    assert set(r["kernels"].values()) == {1}, r["kernels"]
    assert r["metrics"] == 1
    assert r["again"] is False  # cached now: nothing to do
