"""Real-time operation: safety supervisor, hardware interface, fixed-rate loop, virtual hardware.

- :mod:`~servogantry.realtime.supervisor`: the safety supervisor in front of
  every command (soft limits, following error, clamp and rate limit,
  watchdog, NaN guard), a compiled kernel and its wrapper;
- :mod:`~servogantry.realtime.hardware`: the interface users implement for
  their DAQ or drive, and its UDP implementation;
- :mod:`~servogantry.realtime.protocol`: the UDP wire format;
- :mod:`~servogantry.realtime.loop`: the fixed-rate loop with jitter
  statistics and a non-blocking log;
- :mod:`~servogantry.realtime.virtual_hw`: the stage simulated in wall-clock
  time behind UDP, or in simulated time behind the interface;
- :mod:`~servogantry.realtime.faults`: fault injection;
- :mod:`~servogantry.realtime.simulate`: the supervised loop as a simulation.
"""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.realtime.faults import (
        Fault,
        FaultInjector,
        FaultSchedule,
        load_faults,
        parse_fault,
    )
    from servogantry.realtime.hardware import (
        HardwareError,
        HardwareInterface,
        Measurement,
        UdpHardware,
        parse_hw_url,
    )
    from servogantry.realtime.loop import LOG_COLUMNS, LoopResult, LoopStatus, RealtimeLoop
    from servogantry.realtime.simulate import load_supervised_scenario, simulate_supervised
    from servogantry.realtime.supervisor import (
        Supervisor,
        SupervisorConfig,
        SupervisorStatus,
        TripReason,
        supervisor_step,
    )
    from servogantry.realtime.virtual_hw import (
        SimulatedHardware,
        VirtualHardwareServer,
        VirtualStage,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "LOG_COLUMNS",
    "Fault",
    "FaultInjector",
    "FaultSchedule",
    "HardwareError",
    "HardwareInterface",
    "LoopResult",
    "LoopStatus",
    "Measurement",
    "RealtimeLoop",
    "SimulatedHardware",
    "Supervisor",
    "SupervisorConfig",
    "SupervisorStatus",
    "TripReason",
    "UdpHardware",
    "VirtualHardwareServer",
    "VirtualStage",
    "load_faults",
    "load_supervised_scenario",
    "parse_fault",
    "parse_hw_url",
    "simulate_supervised",
    "supervisor_step",
]
