"""The sampled-data engine: sensor -> velocity estimate -> controller -> ZOH -> plant.

At each sample ``t_k = k Ts`` the compiled loop

1. logs the true state and the reference,
2. samples the encoder (noise, quantisation, whole-sample delay),
3. estimates velocity and calls the controller kernel,
4. clips the command at ``u_max`` (the amplifier) and holds it,
5. integrates the plant over ``[t_k, t_k + Ts]`` (RK4, sub-stepped).

In open-loop force mode a prescribed force, sampled at the instants
``k Ts``, replaces steps 3-4 and is linear between them. The loop
allocates nothing per sample; Python sets up, runs it in chunks (for
progress) and collects the result.

One module per part:

- ``sample_steps``: the compiled per-sample steps 1-5 (inlined into the loops);
- ``integrator``: :class:`Integrator`, the plant integration options;
- ``checks``: the checks of timing, command limit and work size (memory, time);
- ``records``: a run's parameter record and :func:`rebuild_simulation`;
- ``axis_run``: :class:`AxisRun`, one axis' loop arrays, from :func:`prepare_axis`;
- ``single_axis``: the compiled sample loops and :func:`simulate`.
"""

from __future__ import annotations

from servogantry.simulation.engine.axis_run import AxisRun, prepare_axis
from servogantry.simulation.engine.checks import (
    MAX_EVALUATIONS,
    MAX_MEMORY,
    MAX_RUNS,
    check_command_limit,
    check_timing,
    check_work,
    work_limit,
    work_limits,
)
from servogantry.simulation.engine.integrator import Integrator, minimum_substeps
from servogantry.simulation.engine.records import friction_record, rebuild_simulation
from servogantry.simulation.engine.sample_steps import (
    N_CORE,
    advance,
    control_sample,
    log_state,
    sense_encoder,
    state_status,
)
from servogantry.simulation.engine.single_axis import (
    CLOSED_LOOP,
    OPEN_LOOP_FORCE,
    kernels_cached,
    run_in_chunks,
    simulate,
)

__all__ = [
    "CLOSED_LOOP",
    "MAX_EVALUATIONS",
    "MAX_MEMORY",
    "MAX_RUNS",
    "N_CORE",
    "OPEN_LOOP_FORCE",
    "AxisRun",
    "Integrator",
    "advance",
    "check_command_limit",
    "check_timing",
    "check_work",
    "control_sample",
    "friction_record",
    "kernels_cached",
    "log_state",
    "minimum_substeps",
    "prepare_axis",
    "rebuild_simulation",
    "run_in_chunks",
    "sense_encoder",
    "simulate",
    "state_status",
    "work_limit",
    "work_limits",
]
