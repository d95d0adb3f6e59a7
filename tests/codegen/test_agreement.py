"""The generated C step equals the Python kernels, sample for sample, on a full ``sine`` run.

Each C step runs the velocity estimator, the law and the output clip on the
measured positions and references of a ``servogantry.simulate`` run of the
Python kernels (10 s, 100 000 samples); its commands and signals are compared
with the run's ``command`` and logged signals.

float32: the single-precision code rounds the measured position (about 1 mm)
to a spacing of 1.2e-10 m; the backward difference divides that by Ts = 1e-4 s,
so the velocity estimate carries about 1e-6 m/s of rounding, which the
derivative and sliding-surface gains turn into commands off by 1e-5 to 2e-4 V
(measured: max |du| / max |u| = 1.2e-4 (pd) to 5.9e-4 (smc)). The test bound
is 2e-3 of max |u|.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import servogantry as sg
from servogantry.codegen import build, generate
from servogantry.controllers import ASMC, CONTROLLERS, ControlContext, VelocityEstimator
from servogantry.controllers.asmc import LAYOUT

#: float32 bound on max |u_C - u_py| / max |u_py| (see the module docstring; measured <= 5.9e-4).
FLOAT32_COMMAND_TOL = 2e-3


def _check_against_run(lib, run, references):
    u, sig = lib.run(run["measured_position"], references(run))
    return u, sig


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_float64_commands_equal_the_python_kernel(name, libraries, sine_runs, references):
    run = sine_runs(name)
    assert run.success and run.time.size == 100_000
    lib = libraries(name)
    u, sig = _check_against_run(lib, run, references)
    # the bound; measured: identical bit for bit (max difference 0.0)
    np.testing.assert_allclose(u, run["command"], rtol=1e-12, atol=0.0)
    for i, signal in enumerate(lib.code.signal_names):
        # the logged internal signals agree to the same bound
        np.testing.assert_allclose(sig[:, i], run[signal], rtol=1e-12, atol=0.0, err_msg=signal)


@pytest.mark.parametrize("name", ["pid", "smc", "asmc"])
def test_float32_commands_within_rounding_of_the_position(name, libraries, sine_runs, references):
    run = sine_runs(name)
    u, _ = _check_against_run(libraries(name, float32=True), run, references)
    scale = np.max(np.abs(run["command"]))
    error = np.max(np.abs(u - run["command"])) / scale
    # single precision of the ~1 mm position through the backward difference (module docstring)
    assert error < FLOAT32_COMMAND_TOL, error
    assert error > 1e-7  # it really is float32 arithmetic (eps32 = 1.2e-7)


def test_velocity_estimate_of_the_c_step(libraries, sine_runs, references):
    run = sine_runs("asmc")
    lib = libraries("asmc")
    lib.reset()
    y, ref = run["measured_position"], references(run)
    v = []
    for k in range(2000):
        lib.step(y[k], *ref[k])
        v.append(lib.state_value("v"))
    # the C state's velocity is the simulator's logged estimate (same kernel, same inputs)
    np.testing.assert_array_equal(v, run["velocity_estimate"][:2000])


def test_levant_estimator_and_options(cc, tmp_path, references):
    ctrl = ASMC(velocity=VelocityEstimator(method="levant", lipschitz=5.0), observer="exponential",
                compensation="desired", surface="integral", couple_theta23=True)  # fmt: skip
    run = sg.simulate(ctrl, duration=2.0)
    lib = build(generate(ctrl), tmp_path)
    u, _ = lib.run(run["measured_position"], references(run))
    # every option branch of the kernel, the Levant differentiator: same bound as above
    np.testing.assert_allclose(u, run["command"], rtol=1e-12, atol=0.0)


def test_parameters_set_at_run_time(libraries, sine_runs, references):
    """Changing a field of the parameter struct equals compiling with that value."""
    ctrl = CONTROLLERS["asmc"]()
    compiled = ctrl.compile(ControlContext(Ts=1e-4))
    params = compiled.params.copy()
    params[LAYOUT.index("lam")] *= 1.5
    params[LAYOUT.index("l0")] = 20.0
    run = sg.simulate(dataclasses.replace(compiled, params=params), duration=1.0)
    lib = libraries("asmc")
    lib.set_param("law.lam", params[LAYOUT.index("lam")])
    lib.set_param("law.l0", 20.0)
    try:
        lib.reset()
        u, _ = lib.run(run["measured_position"], references(run))
    finally:
        lib.blob = lib.new_blob()  # the shared fixture back to the generated parameters
    # bound of the issue; measured identical
    np.testing.assert_allclose(u, run["command"], rtol=1e-12, atol=0.0)


def test_reset_restarts_from_the_initial_state(libraries, sine_runs, references):
    run = sine_runs("pid")
    lib = libraries("pid")
    y, ref = run["measured_position"][:5000], references(run)[:5000]
    lib.reset()
    first, _ = lib.run(y, ref)
    lib.reset()
    second, _ = lib.run(y, ref)
    np.testing.assert_array_equal(first, second)  # deterministic: same state, same commands
    assert lib.state_value("k") == 5000


#: A nominal (and true) LuGre with direction-dependent levels and an offset.
ASYMMETRIC = sg.LuGre(Fc=1.0, Fs=1.5, sigma2=0.4, F0=0.3, Fc_neg=0.7, Fs_neg=1.1, sigma2_neg=0.8)


@pytest.mark.parametrize("name", ["asmc", "pid-lugre"])
def test_asymmetric_offset_nominal_friction_in_c(name, cc, tmp_path, references):
    """The laws that compensate friction with the nominal ``g(x2)`` of each direction and
    the offset ``F0``: the C step equals the Python kernel on a run that moves both ways."""
    ctx = ControlContext(Ts=1e-4, friction=ASYMMETRIC)
    ctrl = CONTROLLERS[name]()
    run = sg.simulate(ctrl, duration=1.0, friction=ASYMMETRIC, nominal_friction=ASYMMETRIC)
    assert run.success
    v = run["velocity"]
    assert v.max() > 1e-3 and v.min() < -1e-3  # both directions' levels are exercised
    lib = build(generate(ctrl, ctx), tmp_path)
    u, sig = lib.run(run["measured_position"], references(run))
    # measured: identical bit for bit, as the symmetric kernels above
    np.testing.assert_allclose(u, run["command"], rtol=1e-12, atol=0.0)
    for i, signal in enumerate(lib.code.signal_names):
        np.testing.assert_allclose(sig[:, i], run[signal], rtol=1e-12, atol=0.0, err_msg=signal)
    # the offset is in the compensation: the estimate at rest-like samples is not 0-centred
    assert abs(np.mean(run["friction_estimate"])) > 0.05
