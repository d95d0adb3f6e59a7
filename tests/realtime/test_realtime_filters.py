"""Command filters and flexible dynamics on the real-time path.

The loop runs a scenario's ``command_filters`` as the simulator does: replaying
the encoder samples of a ``servogantry.simulate`` run (extended path, filters on)
through :class:`RealtimeLoop` gives its commands bit for bit (PID, SMC, ASMC and a
user kernel; the ASMC saturates through the chain, so the clip window is used).
The virtual stage is rigid and refuses non-rigid ``dynamics``, naming them, in
Python, in ``simulate_supervised`` and on the command line (exit code 2).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest
from typer.testing import CliRunner

import servogantry as sg
from servogantry.cli.main import app
from servogantry.controllers import CustomController
from servogantry.controllers.filters import LowPass, Notch
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Actuator, Dynamics, Mode
from servogantry.models.parameters import Sensor
from servogantry.realtime import (
    HardwareInterface,
    LoopStatus,
    Measurement,
    RealtimeLoop,
    SimulatedHardware,
    Supervisor,
    SupervisorConfig,
    TripReason,
    VirtualStage,
    simulate_supervised,
)
from servogantry.realtime.loop import MemorySink
from servogantry.realtime.simulate import compile_for
from servogantry.simulation.engine import Integrator
from servogantry.simulation.scenario import load_scenario

FILTERS = (Notch(frequency_hz=300.0, width=0.3), LowPass(frequency_hz=1500.0))
#: Supervisor limits no healthy run reaches: it passes the controller's command through.
OPEN = SupervisorConfig(rate_max=1e9, following_error_max=1.0, max_speed=1e3,
                        stale_timeout=1.0)  # fmt: skip
N = 2000  # 0.2 s at the sine scenario's 10 kHz


class Replay(HardwareInterface):
    """Serves recorded encoder samples in simulated time: sample ``k`` at ``t = k T``."""

    realtime = False

    def __init__(self, y: np.ndarray, T: float) -> None:
        self.y, self.T, self.t = y, T, 0.0
        self.commands: list[float] = []

    def clock(self) -> float:
        return self.t

    def wait_until(self, t: float, spin: float = 0.0) -> None:
        self.t = max(self.t, t)

    def read_position(self) -> Measurement:
        k = int(round(self.t / self.T))
        return Measurement(float(self.y[k]), k * self.T, k, 1)

    def write_command(self, u: float) -> None:
        self.commands.append(u)

    def enable(self) -> None:
        pass

    def disable(self) -> None:
        pass


@nb.njit
def _pd_kernel(p, s, y, v, t, ref, sig):
    """A user PD with feedforward: ``u = Kp e + Kd e' + M yd'' / K_F`` [V], unclipped."""
    return p[0] * (ref[0] - y) + p[1] * (ref[1] - v) + p[2] * ref[2]


def _custom() -> CustomController:
    return CustomController(_pd_kernel, params=(4.0e4, 60.0, 0.25), name="user-pd")


def _replay(sc, controller, filters):
    """The simulator's run with ``filters``, and the loop replaying its encoder samples."""
    run = sg.simulate(controller, **sc.replace(command_filters=filters).simulate_kwargs())
    assert run.success and run.time.size == N
    T = sc.Ts
    hw = Replay(run["measured_position"], T)
    ref = np.column_stack([run["reference"], run["reference_velocity"],
                           run["reference_acceleration"]])  # fmt: skip
    loop = RealtimeLoop(hw, compile_for(sc, controller, T), Supervisor(OPEN, T, sc.axis), ref,
                        1.0 / T, log=MemorySink(), command_filters=filters,
                        max_late=math.inf)  # fmt: skip
    return run, loop.run()


@pytest.fixture(scope="module")
def sine():
    return load_scenario("sine").replace(duration=N * 1e-4)


@pytest.mark.parametrize("name", ["pid", "smc", "asmc", "custom"])
@pytest.mark.slow
def test_the_loop_with_filters_replays_the_simulators_commands_bit_for_bit(sine, name):
    ctrl = _custom() if name == "custom" else sine.controller(name)
    run, r = _replay(sine, ctrl, FILTERS)
    assert r.status is LoopStatus.FINISHED and r.samples == N
    u_sim = run["command"]
    # same kernels, same inputs, same order of operations: identical doubles
    np.testing.assert_array_equal(r.log["controller_command"].to_numpy(), u_sim)
    np.testing.assert_array_equal(r.log["command"].to_numpy(), u_sim)
    np.testing.assert_array_equal(r.log["velocity_estimate"].to_numpy(), run["velocity_estimate"])
    # the chain did something: without it the same inputs give other commands
    _, plain = _replay(sine, ctrl, ())
    assert np.max(np.abs(plain.log["command"].to_numpy() - u_sim)) > 1e-3
    if name == "asmc":  # it saturates through the chain: the window clipped it
        assert np.max(np.abs(u_sim)) == sine.axis.u_max


def test_simulate_supervised_runs_the_scenarios_filters(sine):
    # an encoder without quantisation, the engine on RK4: the two formulations agree to
    # rounding (test_realtime_simulation.py, without filters)
    sc = sine.replace(command_filters=FILTERS, duration=0.05, sensor=Sensor(resolution=0.0),
                      integrator=Integrator(method="rk4"))  # fmt: skip
    ref = sg.simulate(sc.controller("pid"), **sc.simulate_kwargs())
    plain = sg.simulate(sc.controller("pid"), **sc.replace(command_filters=()).simulate_kwargs())
    r = simulate_supervised(sc, "pid", supervisor=SupervisorConfig(rate_max=1e9))
    assert r.status is LoopStatus.FINISHED
    # the virtual stage's RK4 against the engine's: rounding (as without filters)
    np.testing.assert_allclose(r.log["command"], ref["command"], rtol=0, atol=1e-12)
    assert np.max(np.abs(ref["command"] - plain["command"])) > 1e-3


def test_the_chain_is_discretised_for_the_loops_rate(sine):
    sc = sine.replace(command_filters=(Notch(frequency_hz=3000.0),))  # below 5 kHz
    T = 1.0 / 2000.0  # the loop at 2 kHz: 3 kHz is above its Nyquist frequency
    with pytest.raises(ParameterError, match=r"command_filters\[0\]\.frequency_hz = 3000 Hz"):
        RealtimeLoop(Replay(np.zeros(10), T), compile_for(sc, "pid", T),
                     Supervisor(OPEN, T, sc.axis), np.zeros((10, 3)), 2000.0,
                     command_filters=sc.command_filters)  # fmt: skip
    with pytest.raises(ParameterError, match="command_filters"):
        RealtimeLoop(Replay(np.zeros(10), T), compile_for(sc, "pid", T),
                     Supervisor(OPEN, T, sc.axis), np.zeros((10, 3)), 2000.0,
                     command_filters={"kind": "notch"})  # fmt: skip


@nb.njit
def _nan_after(p, s, y, v, t, ref, sig):
    """A user kernel that diverges (NaN) from ``t = p[0]`` [s] on."""
    return math.nan if t >= p[0] else 50.0 * (ref[0] - y)


def test_a_diverging_law_trips_and_leaves_the_chains_memory_finite(sine):
    T = sine.Ts
    ctrl = CustomController(_nan_after, params=(0.01,))
    loop = RealtimeLoop(Replay(np.full(N, 1e-5), T), compile_for(sine, ctrl, T),
                        Supervisor(OPEN, T, sine.axis), np.zeros((400, 3)), 1.0 / T,
                        log=MemorySink(), command_filters=FILTERS)  # fmt: skip
    r = loop.run()
    assert r.supervisor.reason is TripReason.NON_FINITE_COMMAND
    assert np.all(np.isfinite(loop.chain.state)) and np.any(loop.chain.state != 0.0)


# --- the rigid virtual stage refuses flexible dynamics ---


@pytest.mark.parametrize(
    ("dynamics", "named"),
    [
        (None, "dynamics.two_mass"),  # the built-in flexible scenario
        (Dynamics(modes=(Mode(frequency_hz=500.0, modal_mass=2.0),)), "dynamics.modes"),
        (Dynamics(actuator=Actuator(delay=1e-4)), "dynamics.actuator"),
    ],
)
def test_the_virtual_stage_refuses_non_rigid_dynamics(dynamics, named):
    sc = load_scenario("flexible") if dynamics is None else load_scenario("sine").replace(
        dynamics=dynamics)  # fmt: skip
    for make in (lambda: VirtualStage(sc), lambda: SimulatedHardware(sc),
                 lambda: simulate_supervised(sc, "pid", duration=0.01)):  # fmt: skip
        with pytest.raises(ParameterError, match=rf"dynamics \({named}\) is not supported"):
            make()


@pytest.mark.parametrize("backend", ["python", "c"])
def test_virtual_hw_refuses_a_flexible_scenario_with_exit_code_2(backend):
    res = CliRunner().invoke(app, ["virtual-hw", "--port", "0", "--scenario", "flexible",
                                   "--backend", backend])  # fmt: skip
    assert res.exit_code == 2, res.output
    said = " ".join(res.output.split())  # the console wraps long lines
    assert "dynamics (dynamics.two_mass) is not supported by the virtual stage" in said


def test_realtime_refuses_a_filter_above_the_loops_nyquist_frequency(tmp_path):
    path = tmp_path / "notched.yaml"
    path.write_text("command_filters: [{kind: notch, frequency_hz: 800.0}]\n")
    res = CliRunner().invoke(app, ["realtime", str(path), "--hw", "udp://127.0.0.1:9",
                                   "--rate", "1000"])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "command_filters[0].frequency_hz = 800 Hz" in " ".join(res.output.split())
