"""The command filter chain in the generated C step, against the simulator's compiled pieces.

The reference is one sample of the simulator's loop built from the compiled
kernels themselves: ``estimate_velocity``, ``set_window`` (window limited by
the law's ``u_max``), ``controller_step`` and ``shape_command`` (clip at the
amplifier's ``u_max``), called sample by sample on the same measurements.
The generated float64 C must give the same commands bit for bit
(``max |du| == 0``): its arithmetic is the kernels' operation for operation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from codegen_helpers import ALL
from typer.testing import CliRunner

import servogantry as sg
from servogantry.cli.main import app
from servogantry.codegen import STRICT_FLAGS, build, generate, simulate_with_c
from servogantry.codegen.build import run_compiler
from servogantry.codegen.generate import KERNEL_MODULES
from servogantry.controllers import CONTROLLERS, ControlContext, velocity
from servogantry.controllers.filters import (
    LowPass,
    Notch,
    pack_filters,
    set_window,
    shape_command,
)
from servogantry.controllers.registry import controller_step
from servogantry.models import Axis, ParameterError

TS = 1e-4
U_MAX = 4.0  # [V] a low limit: the jumps of the measurement below saturate every law
CHAINS = {
    "notch+lowpass2": (Notch(frequency_hz=300.0), LowPass(frequency_hz=800.0)),
    "lowpass1": (LowPass(frequency_hz=500.0, order=1),),
}
CTX = ControlContext(Ts=TS, axis=Axis(u_max=U_MAX))


@pytest.fixture(scope="module")
def measurements():
    """5000 samples of a PID sine run's measured position (with two jumps) and reference."""
    run = sg.simulate(sg.controllers.PID(), duration=0.5)
    y = run["measured_position"].copy()
    y[1500:2500] += 1e-3  # a measurement jump each way: the commands saturate
    y[3500:4000] -= 1e-3
    ref = np.column_stack(
        [run["reference"], run["reference_velocity"], run["reference_acceleration"]]
    )
    return y, ref


def _reference(ctrl, chain, y, ref, u_clip):
    """Commands, law commands, windows and signals of the simulator's compiled pieces."""
    compiled = ctrl.compile(CTX)
    module, _ = KERNEL_MODULES[compiled.kind]
    cp, cs, vp = compiled.params, compiled.initial_state.copy(), compiled.velocity_params
    vs = np.zeros(len(velocity.STATE_LAYOUT))
    fp, fs = pack_filters(chain, TS)
    u_law = float(cp[module.LAYOUT.index("u_max")])
    nsig = len(compiled.signal_names)
    sig = np.zeros(max(1, nsig))
    out = np.empty((y.size, 4))
    signals = np.empty((y.size, nsig))
    for k in range(y.size):
        v = velocity.estimate_velocity(vp, vs, y[k], math.nan)
        lo, hi = set_window(cs, compiled.window_index, fp, fs, u_law, 0.0)
        c = controller_step(compiled.kind, cp, cs, y[k], v, k * TS, ref[k], sig)
        out[k] = shape_command(c, lo, hi, fp, fs, 0.0, u_clip), c, lo, hi
        signals[k] = sig[:nsig]
    return out, signals


@pytest.mark.parametrize("chain", sorted(CHAINS))
@pytest.mark.parametrize("name", ["pid", "smc", "asmc"])
def test_c_step_with_filters_is_the_simulator_bit_for_bit(name, chain, measurements, tmp_path, cc):
    y, ref = measurements
    ctrl = CONTROLLERS[name]()
    lib = build(generate(ctrl, CTX, command_filters=CHAINS[chain]), tmp_path)
    u, sig = lib.run(y, ref)
    expected, expected_sig = _reference(ctrl, CHAINS[chain], y, ref, U_MAX)
    # exact: same operations in the same order (max |du| == 0)
    assert np.max(np.abs(u - expected[:, 0])) == 0.0
    np.testing.assert_array_equal(sig, expected_sig)
    # the run covers saturation: the applied command at the limit, and the law's
    # command clipped to a window the chain moved away from +-u_max
    u_py, c, lo, hi = expected.T
    at_limit = np.abs(u_py) == U_MAX
    assert 0.01 < at_limit.mean() < 0.99, at_limit.mean()
    clipped = (c == lo) | (c == hi)
    assert clipped.any() and np.any(clipped & (hi != U_MAX) & (lo != -U_MAX))
    # reset zeroes the filter memory: the same commands again
    lib.reset()
    again, _ = lib.run(y, ref)
    np.testing.assert_array_equal(again, u)


def test_window_from_the_law_limit_clip_at_the_amplifier(measurements, tmp_path, cc):
    """As in the simulator: the window keeps the filtered command within the law's
    u_max (params->law.u_max), the last clip is the amplifier's params->u_max."""
    y, ref = measurements
    chain = CHAINS["notch+lowpass2"]
    lib = build(generate("pid", CTX, command_filters=chain), tmp_path)
    lib.blob = lib.new_blob(u_max=3.0)
    u, _ = lib.run(y, ref)
    expected, _ = _reference(CONTROLLERS["pid"](), chain, y, ref, 3.0)
    assert np.max(np.abs(u - expected[:, 0])) == 0.0
    assert np.max(np.abs(u)) == 3.0


def test_closed_loop_through_c_with_filters_is_the_simulator(cc):
    chain = CHAINS["notch+lowpass2"]
    u_max = 0.08  # [V] below the sine's command (0.1 to 0.2 V): it saturates
    kwargs = {"duration": 0.3, "axis": Axis(u_max=u_max), "command_filters": chain}
    python = sg.simulate(sg.controllers.PID(), **kwargs)
    c = simulate_with_c("pid", **kwargs)
    assert c.success and python.success
    # the chain runs once, inside the C step; bit for bit the simulator's loop
    np.testing.assert_array_equal(c.signals, python.signals)
    assert np.mean(np.abs(python["command"]) == u_max) > 0.01  # saturated
    assert c.params["command_filters"] == python.params["command_filters"]
    with pytest.raises(ParameterError, match="excitation"):
        simulate_with_c("pid", duration=0.01, excitation=np.zeros(100))


def test_without_filters_nothing_changes_with_filters_the_header_says_so():
    plain = generate("asmc")
    empty = generate("asmc", command_filters=[])
    assert (empty.header, empty.source) == (plain.header, plain.source)
    assert "_filter_" not in plain.source and "command_filters" not in plain.header
    code = generate("asmc", command_filters=[{"kind": "notch", "frequency_hz": 300.0}])
    assert "#define ASMC_FILTER_SECTIONS 1" in code.header
    assert "[0] notch 300 Hz, width 0.2, depth -40 dB" in code.header
    assert code.record["command_filters"] == [
        {"kind": "notch", "frequency_hz": 300.0, "width": 0.2, "depth_db": -40.0}
    ]
    # the coefficients of the initialiser are the packed chain's, round-tripped exactly
    b0 = float(code.header.split("{ .b0 = ", 1)[1].split(",", 1)[0])
    assert b0 == pack_filters([Notch(frequency_hz=300.0)], 1e-4)[0][1]


def test_invalid_chains_are_refused_naming_the_field():
    ctx = ControlContext(Ts=1e-3)  # Nyquist 500 Hz
    chain = [LowPass(frequency_hz=100.0), Notch(frequency_hz=600.0)]
    with pytest.raises(ParameterError, match=r"command_filters\[1\]\.frequency_hz = 600 Hz"):
        generate("pid", ctx, command_filters=chain)
    with pytest.raises(ParameterError, match="Nyquist frequency 500 Hz"):
        generate("pid", ctx, command_filters=chain)
    with pytest.raises(ParameterError, match=r"command_filters\[0\]\.kind = 'band'"):
        generate("pid", command_filters=[{"kind": "band", "frequency_hz": 10.0}])
    with pytest.raises(ParameterError, match="must be a list of filters"):
        generate("pid", command_filters={"kind": "notch", "frequency_hz": 10.0})


@pytest.mark.parametrize("float32", [False, True], ids=["float64", "float32"])
@pytest.mark.parametrize("name", ALL)
def test_generated_chain_compiles_warning_free(name, float32, tmp_path, cc):
    code = generate(name, float32=float32, command_filters=CHAINS["notch+lowpass2"])
    _, source = code.write(tmp_path)
    for flags in (["-O0"], ["-O2"]):
        run_compiler([*STRICT_FLAGS, *flags, "-c", "-o", str(tmp_path / "a.o"), str(source)])


def test_float32_chain_within_rounding(tmp_path, cc):
    # the sine run's own measurements (no jumps: a clip decided differently in float32
    # would freeze the integrator at another sample and the runs would part)
    run = sg.simulate(sg.controllers.PID(), duration=0.5)
    y = run["measured_position"]
    ref = np.column_stack(
        [run["reference"], run["reference_velocity"], run["reference_acceleration"]]
    )
    chain = CHAINS["notch+lowpass2"]
    lib = build(generate("pid", CTX, float32=True, command_filters=chain), tmp_path)
    u, _ = lib.run(y, ref)
    expected, _ = _reference(CONTROLLERS["pid"](), chain, y, ref, U_MAX)
    error = np.max(np.abs(u - expected[:, 0])) / np.max(np.abs(expected[:, 0]))
    # single-precision rounding of the position through the derivative, the bound of
    # test_agreement.py (measured 8.9e-5)
    assert 1e-7 < error < 2e-3, error


def test_cli_scenario_filters_reach_the_generated_code(tmp_path):
    scenario = tmp_path / "shaped.yaml"
    scenario.write_text(
        "name: shaped\nTs: 1.0e-4\ncommand_filters:\n"
        "  - {kind: notch, frequency_hz: 300.0}\n"
        "  - {kind: low-pass, frequency_hz: 800.0, order: 1}\n"
    )
    runner = CliRunner()
    out = tmp_path / "out"
    result = runner.invoke(app, ["codegen", "pid", "--scenario", str(scenario), "--out", str(out)])
    assert result.exit_code == 0, result.output
    header = (out / "pid.h").read_text()
    assert "#define PID_FILTER_SECTIONS 2" in header
    assert "[1] low-pass 800 Hz, order 1" in header
    # a runner at 1 kHz puts the 800 Hz low-pass above its Nyquist frequency
    bad = tmp_path / "runner"
    result = runner.invoke(app, ["codegen", "pid", "--runner", "--scenario", str(scenario),
                                 "--rate", "1000", "--out", str(bad)])  # fmt: skip
    assert result.exit_code == 2
    assert "command_filters[1].frequency_hz = 800 Hz" in " ".join(result.output.split())
    assert not bad.exists()
