"""Shared fixtures of the codegen tests: the C compiler, sine runs, built libraries.

Plain constants live in ``codegen_helpers`` beside this file; pytest puts this
directory on ``sys.path`` when it loads the conftest, so the tests in
``translate/`` import them too.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import servogantry as sg
from servogantry.cli.codegen import build_runner
from servogantry.codegen import build, generate
from servogantry.codegen.build import STRICT_FLAGS, run_compiler
from servogantry.codegen.translate import REAL, Scalar, Translator
from servogantry.controllers import CONTROLLERS

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "realtime"))
from rt_helpers import E2E_SCENARIO, LOOPBACK
from runner_helpers import RATE

#: The controllers of the issue (each with its velocity estimator) and the other kernels.
REQUIRED = ("pid", "smc", "asmc")
ALL = tuple(sorted(CONTROLLERS))


@pytest.fixture(scope="session")
def cc() -> str:
    path = shutil.which("cc")
    # the tests compile with the machine's C compiler: missing is a failure
    assert path is not None, "no C compiler 'cc' on PATH"
    return path


@pytest.fixture(scope="session")
def sine_runs():
    """Python-kernel runs of the full 10 s ``sine`` scenario, by controller name."""
    cache: dict[str, sg.SimulationResult] = {}

    def get(name: str) -> sg.SimulationResult:
        if name not in cache:
            from servogantry.simulation.scenario import load_scenario

            sc = load_scenario("sine")
            cache[name] = sg.simulate(sc.controller(name), **sc.simulate_kwargs())
        return cache[name]

    return get


@pytest.fixture(scope="session")
def libraries(cc, tmp_path_factory):
    """Built C controllers (default parameters), by ``(name, float32)``."""
    cache = {}

    def get(name: str, float32: bool = False):
        key = (name, float32)
        if key not in cache:
            folder = tmp_path_factory.mktemp(f"{name}-{'f32' if float32 else 'f64'}")
            cache[key] = build(generate(name, float32=float32), folder)
        return cache[key]

    return get


def _references(result) -> np.ndarray:
    """``[yd, yd', yd'']`` rows of a result."""
    return np.column_stack(
        [result["reference"], result["reference_velocity"], result["reference_acceleration"]]
    )


@pytest.fixture(scope="session")
def references():
    """``references(result)``: the ``[yd, yd', yd'']`` rows of a result."""
    return _references


@pytest.fixture(scope="session")
def compile_scalar(cc):
    """``compile_scalar(func, arg_types, folder, float32=False) -> (ctypes entry, C source)``."""
    return _compile_scalar_function


def _compile_scalar_function(func, arg_types, tmp_path, float32=False):
    """Translate ``func`` alone (scalar arguments), compile it and return a ctypes callable."""
    names = list(func.__code__.co_varnames[: func.__code__.co_argcount])
    t = Translator("tt", float32=float32)
    fn = t.function(func, {n: Scalar(ty) for n, ty in zip(names, arg_types, strict=True)})
    ctype = {REAL: t.real, "int": "int", "bool": "int"}
    params = ", ".join(f"{ctype[ty]} {n}" for n, ty in zip(names, arg_types, strict=True))
    body = fn.call({n: n for n in names})
    unused = "".join(f"    (void){n};\n" for n in names if n not in fn.used)
    source = "\n".join(
        [
            "#include <math.h>",
            *(f"#define {k} {v}" for k, v in t.defines.items()),
            *t.helper_definitions(),
            *(f.code for f in t.functions.values()),
            f"{ctype[fn.returns[0]]} tt_entry({params});",
            f"{ctype[fn.returns[0]]} tt_entry({params})\n{{\n{unused}    return {body};\n}}\n",
        ]
    )
    c_file = tmp_path / f"{func.__name__}.c"
    c_file.write_text(source)
    lib_file = tmp_path / f"lib{func.__name__}{'32' if float32 else ''}.so"
    run_compiler([*STRICT_FLAGS, "-O2", "-fPIC", "-shared", "-o", str(lib_file), str(c_file)])
    lib = ctypes.CDLL(str(lib_file))
    cmap = {REAL: ctypes.c_float if float32 else ctypes.c_double, "int": ctypes.c_int,
            "bool": ctypes.c_int}  # fmt: skip
    entry = lib.tt_entry
    entry.argtypes = [cmap[ty] for ty in arg_types]
    entry.restype = cmap[fn.returns[0]]
    return entry, source


# --- the C runner's tests (test_runner*.py) ---


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "e2e.yaml"
    path.write_text(E2E_SCENARIO)
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory, scenario_file):
    """Generated and built runner folders by controller (and reference length [s]):
    ``(RunnerCode, folder, make output)``."""
    cache = {}

    def get(controller: str, duration: float = 1.5):
        key = (controller, duration)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"runner-{controller}")
            code = build_runner(
                controller, scenario_file, rate=RATE, duration=duration, force_rate=True
            )  # the replay compared at RATE, however it tracks
            code.write(out)
            make = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
            assert make.returncode == 0, make.stdout + make.stderr
            cache[key] = (code, out, make.stdout + make.stderr)
        return cache[key]

    return get


@pytest.fixture
def virtual_stage(scenario_file):
    """The Python virtual stage (``servogantry virtual-hw``) in a thread on 127.0.0.1."""
    from servogantry.realtime.simulate import load_supervised_scenario
    from servogantry.realtime.virtual_hw import VirtualHardwareServer, VirtualStage

    sc, _ = load_supervised_scenario(scenario_file)
    server = VirtualHardwareServer(VirtualStage(sc, step=1e-4), host=LOOPBACK, port=0,
                                   rate=2000.0)  # fmt: skip
    thread = threading.Thread(target=server.serve, kwargs={"duration": 60.0}, daemon=True)
    thread.start()
    yield server
    server.stop()
    thread.join(10.0)
    server.close()
