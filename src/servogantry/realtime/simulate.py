"""The supervised loop as a simulation: the real-time loop over simulated hardware.

:func:`simulate_supervised` runs exactly the code of ``servogantry realtime``
(:class:`~servogantry.realtime.loop.RealtimeLoop`, the
:class:`~servogantry.realtime.supervisor.Supervisor`, the controller's
compiled kernels) against :class:`~servogantry.realtime.virtual_hw.SimulatedHardware`
in simulated time, with faults injected. Without faults and with the
supervisor's limits out of reach it reproduces ``servogantry.simulate``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from servogantry.controllers import controller_class
from servogantry.controllers.base import (
    CompiledController,
    ControlContext,
    Controller,
    CustomController,
)
from servogantry.models.base import ParameterError
from servogantry.realtime.faults import FaultSchedule
from servogantry.realtime.loop import LoopResult, RealtimeLoop
from servogantry.realtime.supervisor import Supervisor, SupervisorConfig
from servogantry.realtime.virtual_hw import SimulatedHardware
from servogantry.simulation.engine import check_timing
from servogantry.simulation.scenario import (
    BUILTIN_SCENARIOS,
    Scenario,
    load_scenario,
    plain_name,
    read_yaml_mapping,
)


def compile_for(scenario: Scenario, controller, Ts: float) -> CompiledController:
    """The controller compiled for period ``Ts`` on the scenario's nominal model.

    Parameters
    ----------
    scenario : Scenario
        Its ``nominal_axis``/``nominal_friction`` (default: the true ones)
        and ``gains`` (for a controller given by name).
    controller : str, Controller, CustomController or CompiledController
        A name of ``servogantry.controllers.CONTROLLERS`` or a controller.
    Ts : float
        Control period [s].
    """
    if isinstance(controller, str):
        controller_class(controller)
        controller = scenario.controller(controller)
    if isinstance(controller, CompiledController):
        return controller
    if not isinstance(controller, Controller | CustomController):
        raise ParameterError(f"controller must be a Controller, got {type(controller).__name__}")
    ctx = ControlContext(
        Ts=Ts,
        axis=scenario.nominal_axis or scenario.axis,
        friction=scenario.nominal_friction or scenario.friction,
    )
    return controller.compile(ctx)


def simulate_supervised(
    scenario: str | Path | Scenario = "sine",
    controller="pid",
    *,
    supervisor: SupervisorConfig | None = None,
    faults: FaultSchedule | None = None,
    duration: float | None = None,
    Ts: float | None = None,
    initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
    after_trip: float = 0.05,
    max_late: float | None = None,
) -> LoopResult:
    """Run a scenario through the supervised real-time loop in simulated time.

    Per sample: the stage (compiled RK4) is sampled, faults are applied,
    the controller's kernel (through the scenario's ``command_filters``, as
    the simulator runs them) and the supervisor run, and the command is
    held over the period. The stage is rigid: a scenario with non-rigid
    ``dynamics`` is refused.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A built-in name, a YAML file or a :class:`Scenario` (single axis).
    controller : str, Controller, CustomController or CompiledController
        The control law (default ``"pid"`` with the scenario's gains).
    supervisor : SupervisorConfig, optional
        Limits (default ``SupervisorConfig()``); the clamp defaults to the
        scenario's ``axis.u_max``.
    faults : FaultSchedule, optional
        Injected faults; the fault clock is the simulated time.
    duration : float, optional
        Simulated time [s] (default the scenario's).
    Ts : float, optional
        Control period [s] (default the scenario's).
    initial_state : (float, float, float)
        Initial position [m], velocity [m/s], bristle deflection [m].
    after_trip : float
        Simulated seconds [s] run after a trip has reached the safe state.
    max_late : float, optional
        The loop's hold budget [s] (``OVERRUN`` beyond one period plus it; ``inf``:
        never); default ``loop.DEFAULT_MAX_LATE_PERIODS`` periods.

    Returns
    -------
    LoopResult
        ``log`` holds every sample (``loop.LOG_COLUMNS``); ``truth`` the true
        position, velocity and applied command at each sample.

    Raises
    ------
    ParameterError
        Invalid inputs, non-rigid ``dynamics``, or a command filter at or
        above the Nyquist frequency ``1 / (2 Ts)``.

    Examples
    --------
    >>> from servogantry.realtime import FaultSchedule, parse_fault
    >>> r = simulate_supervised("sine", duration=0.5, Ts=1e-3,
    ...                         faults=FaultSchedule(faults=(parse_fault("nan@0.2"),)))
    >>> r.supervisor.reason.name, r.supervisor.time
    ('NON_FINITE_MEASUREMENT', 0.2)
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    Ts = float(Ts if Ts is not None else sc.Ts)
    duration = float(duration if duration is not None else sc.duration)
    n = check_timing(duration, Ts, 1.0)
    compiled = compile_for(sc, controller, Ts)
    hw = SimulatedHardware(sc, faults=faults, step=Ts, initial_state=initial_state)
    sup = Supervisor(supervisor or SupervisorConfig(), Ts, sc.axis)
    reference = sc.trajectory.sample(np.arange(n) * Ts)
    loop = RealtimeLoop(hw, compiled, sup, reference, rate=1.0 / Ts, after_trip=after_trip,
                        command_filters=sc.command_filters, max_late=max_late)  # fmt: skip
    result = loop.run()
    result.truth = hw.truth()
    return result


def load_supervised_scenario(source: str | Path) -> tuple[Scenario, SupervisorConfig]:
    """A scenario and the supervisor configuration of its ``supervisor:`` section.

    A built-in name gets ``SupervisorConfig()``. A YAML scenario file may
    carry, besides the keys of :class:`~servogantry.simulation.Scenario`, a
    ``supervisor:`` mapping of :class:`SupervisorConfig` fields (read with
    the scenario files' safe loader; omitted fields keep their defaults)::

        duration: 10.0
        supervisor:
          following_error_max: 2.0e-4
          stale_timeout: 0.01

    Parameters
    ----------
    source : str or Path
        A built-in scenario name or a ``.yaml`` file.

    Returns
    -------
    (Scenario, SupervisorConfig)

    Raises
    ------
    ParameterError
        Unknown name, unreadable file or invalid contents (the message names the key).
    """
    text = str(source)
    if text in BUILTIN_SCENARIOS:
        return BUILTIN_SCENARIOS[text], SupervisorConfig()
    path = Path(source)
    if path.suffix.lower() not in {".yaml", ".yml"} and not path.exists():
        return load_scenario(source), SupervisorConfig()  # raises the scenario loader's error
    data = read_yaml_mapping(path, "scenario file")
    section = data.pop("supervisor", None)
    if section is None:
        config = SupervisorConfig()
    else:
        try:
            config = SupervisorConfig.from_dict(section)
        except ParameterError as err:
            raise ParameterError(f"scenario file {text!r}: supervisor: {err}") from None
    data.setdefault("name", plain_name(path.stem))
    return Scenario(**data), config
