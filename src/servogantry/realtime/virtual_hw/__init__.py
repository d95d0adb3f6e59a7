"""Virtual hardware: a scenario's stage simulated in wall-clock or simulated time.

:class:`VirtualStage` is the true plant of a scenario (eqs. (1)-(6),
compiled RK4 of :func:`servogantry.models.plant.plant_step_rk4`), advanced
to any instant with the amplifier command held (zero-order hold) and read
through the scenario's encoder (noise, then quantisation, as in
``simulation.engine.sense_encoder``; the sensor's whole-sample delay is not
modelled: real delays come from the loop and the network). It is the rigid
body: a scenario with non-rigid ``dynamics`` (two-mass stage, modes,
actuator lag or delay) is refused, naming them (``stage.check_rigid``).

Two front ends:

- :class:`VirtualHardwareServer` (``servogantry virtual-hw``): the stage in
  wall-clock time behind the UDP protocol of
  :mod:`servogantry.realtime.protocol`. It samples the encoder at its own
  ``rate``, integrating the plant exactly up to each sample instant and to
  each command's arrival (a command takes effect when it arrives), and
  sends each sample to the client. It sleeps in ``select`` between events.
- :class:`SimulatedHardware`: the same stage behind
  :class:`~servogantry.realtime.hardware.HardwareInterface` in *simulated*
  time, for running the real-time loop as a simulation (sample at each
  loop instant, command held over the period: the sampled-data loop of
  ``servogantry.simulate``).

Both inject the faults of a :class:`~servogantry.realtime.faults.FaultSchedule`.

A third, ``servogantry virtual-hw --backend c``, is the same stage and
protocol generated in C (no faults, no encoder noise): it keeps up at
10 kHz, where the Python server cannot answer within a period.

Where each part lives:

- :mod:`~servogantry.realtime.virtual_hw.stage`: :class:`VirtualStage` and
  its compiled integrator ``advance_plant``;
- :mod:`~servogantry.realtime.virtual_hw.simulated`: :class:`SimulatedHardware`;
- :mod:`~servogantry.realtime.virtual_hw.server`: :class:`VirtualHardwareServer`;
- :mod:`~servogantry.realtime.virtual_hw.c_backend`: the C stage's checks,
  values and process; its C is generated and built by
  :mod:`servogantry.codegen.stage`.
"""

from servogantry.realtime.virtual_hw.server import VirtualHardwareServer
from servogantry.realtime.virtual_hw.simulated import SimulatedHardware
from servogantry.realtime.virtual_hw.stage import (
    DEFAULT_COMMAND_TIMEOUT,
    VirtualStage,
    advance_plant,
)

__all__ = [
    "DEFAULT_COMMAND_TIMEOUT",
    "SimulatedHardware",
    "VirtualHardwareServer",
    "VirtualStage",
    "advance_plant",
]
