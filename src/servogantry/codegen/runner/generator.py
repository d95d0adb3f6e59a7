"""``servogantry codegen CONTROLLER --runner``: a standalone C99 real-time runner.

:func:`generate_runner` lays out, for one generated controller, supervisor,
reference and rate, the folder of a POSIX program that runs the controller and the safety
supervisor against hardware speaking the UDP protocol of
:mod:`servogantry.realtime.protocol` (``docs/runner.md``):

- ``<name>.h``/``<name>.c``: the controller (:func:`servogantry.codegen.generate`),
  compiled for the period ``1 / rate`` on the scenario's nominal model, with
  the scenario's ``command_filters`` chain in its step (discretised for that
  period; the chain's last clip is then the supervisor's clamp, as in the
  Python loop's ``filtered_control_sample``);
- ``sg_supervisor.h``/``sg_supervisor.c``: the supervisor translated from its
  numba kernel (:mod:`~servogantry.codegen.runner.supervisor`), with the
  scenario's ``supervisor:`` limits for that period;
- ``sg_runner.c``: the program (UDP client, log, statistics, replay) and
  ``sg_timing.h``, its timing (sync, stale policy, hold budget, platform
  pre-check): the package's templates, unchanged;
- ``sg_runner_config.h``: what ties them together (names, rate, defaults, the
  platform's remedies);
- ``sg_wire.h``: the protocol's constants and little-endian helpers, shared with
  the C virtual stage (:mod:`servogantry.codegen.wire`);
- ``reference.bin``: the scenario's reference ``yd, yd', yd''`` sampled at
  the releases ``r_k = k / rate`` (runner table format,
  :mod:`~servogantry.codegen.runner.logformat`);
- ``Makefile`` (``make`` builds ``<name>_runner`` warning-free under
  ``-std=c99 -Wall -Wextra -Werror -pedantic``) and ``runner.json`` (what it
  was generated from).

A gantry (``gantry=``, :class:`~servogantry.codegen.runner.gantry.GantrySpec`)
gets one program for both axes: the same files, ``SG_N_AXES 2`` and the y axis'
parameters in ``sg_runner_config.h``, both axes' references in ``reference.bin``
(:func:`~servogantry.codegen.runner.gantry.gantry_reference_columns`) and the
log of :func:`~servogantry.codegen.runner.gantry.gantry_log_columns`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from servogantry.codegen.generate import GeneratedCode
from servogantry.codegen.runner.gantry import (
    GantrySpec,
    gantry_config,
    gantry_log_columns,
    gantry_reference_columns,
    single_axis_config,
)
from servogantry.codegen.runner.logformat import write_runner_table
from servogantry.codegen.runner.supervisor import SupervisorSpec, params_initializer, supervisor_c
from servogantry.codegen.wire import WIRE_HEADER, wire_header
from servogantry.controllers import velocity
from servogantry.models.base import ParameterError
from servogantry.simulation.engine import check_work
from servogantry.simulation.results import package_version

#: Default hardware address baked into the program (``--hw`` overrides it).
DEFAULT_HW = "udp://127.0.0.1:5555"
#: Highest loop rate [Hz] (``servogantry.realtime.loop.MAX_RATE``: a period of 10 us).
MAX_RATE = 100_000.0
#: Default ``--max-late`` in periods of the loop, until the controller's tolerated hold is
#: computed from its simulation.
DEFAULT_MAX_LATE_PERIODS = 10
#: Largest ``--max-late`` [s] (``SGT_MAX_LATE_MAX`` of ``sg_timing.h``).
MAX_LATE = 3600.0
#: Columns of the runner's log, in the order ``sg_runner.c`` writes them: those of the
#: Python loop's log (``servogantry.realtime.loop.log.LOG_COLUMNS``), all of which apply.
RUNNER_LOG_COLUMNS = (
    "seq", "tick", "time", "jitter", "compute", "position", "sample_time", "hw_seq", "fresh",
    "reference", "reference_velocity", "reference_acceleration", "error", "velocity_estimate",
    "controller_command", "command", "applied_command", "tripped", "trip_reason",
)  # fmt: skip
#: Columns of ``reference.bin``.
REFERENCE_COLUMNS = ("reference", "reference_velocity", "reference_acceleration")
#: Columns a replay input must have (``trip_request``, ``trip_request_time`` optional).
REPLAY_INPUT_COLUMNS = (
    "time", "position", "sample_time", "reference", "reference_velocity",
    "reference_acceleration", "applied_command",
)  # fmt: skip
#: Columns of a replay output, one row per input row.
REPLAY_OUTPUT_COLUMNS = (
    "controller_command", "velocity_estimate", "command", "tripped", "trip_reason",
    "trip_time", "safe",
)  # fmt: skip
_TEMPLATE = "sg_runner.c"
_TIMING = "sg_timing.h"


def _template(name: str = _TEMPLATE) -> str:
    return resources.files(__package__).joinpath("templates", name).read_text()


@dataclass(frozen=True)
class RunnerCode:
    """A generated runner folder, in memory (see :meth:`write`).

    Attributes
    ----------
    name : str
        C prefix of the controller (``<name>.h``).
    program : str
        File name of the program ``make`` builds (``<name>_runner``).
    rate : float
        Loop rate [Hz] everything was compiled for.
    samples : int
        Releases in ``reference.bin``.
    controller : GeneratedCode
        The controller's C pair.
    supervisor_params : ndarray
        The supervisor's packed parameters (``SGSUP_PARAMS_INIT``).
    reference : ndarray, shape (samples, 3) or (samples, 6)
        ``[yd, yd', yd'']`` [m, m/s, m/s^2] at the releases (a gantry: x's, then y's).
    record : dict
        What it was generated from (``runner.json``).
    files : dict
        File name -> text (``reference.bin`` is written from ``reference``).
    """

    name: str
    program: str
    rate: float
    samples: int
    controller: GeneratedCode
    supervisor_params: np.ndarray
    reference: np.ndarray
    record: dict
    files: dict[str, str] = field(default_factory=dict)
    reference_columns: tuple[str, ...] = REFERENCE_COLUMNS

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write every file into ``out_dir`` (created if needed); returns their paths.

        Parameters
        ----------
        out_dir : str or Path
            Target folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for fname, text in self.files.items():
            path = out / fname
            path.write_text(text)
            paths.append(path)
        paths.append(write_runner_table(out / "reference.bin", self.reference_columns,
                                        self.reference))  # fmt: skip
        return paths


def _c_string(text: str) -> str:
    """A C string literal of ASCII ``text`` (µ written as u)."""
    return json.dumps(text.replace("µ", "u"), ensure_ascii=True)


def _config_header(code: GeneratedCode, program: str, rate: float, scenario: str, hw: str,
                   max_late: float, remedies: tuple[str, ...], columns: tuple[str, ...],
                   axes: str) -> str:  # fmt: skip
    p = code.name
    names = ", ".join(json.dumps(c) for c in columns)
    vel = velocity.STATE_LAYOUT[1]  # control_sample: v = vs[1] while the controller is skipped
    return f"""/* sg_runner_config.h: generated by servogantry {package_version()}
 * (`servogantry codegen --runner`); do not edit. Ties sg_runner.c to the controller {p}.h. */
#ifndef SERVOGANTRY_SG_RUNNER_CONFIG_H
#define SERVOGANTRY_SG_RUNNER_CONFIG_H

#include "{p}.h"

#define SG_PROGRAM {json.dumps(program)}
#define SG_CONTROLLER_NAME {json.dumps(code.record["controller"]["name"])}
#define SG_SCENARIO_NAME {json.dumps(scenario)}
/** Loop rate [Hz] the controller, the supervisor and the reference were compiled for. */
#define SG_RATE {rate!r}
#define SG_DEFAULT_HW {json.dumps(hw)}
/** Default --max-late [s]: the hold beyond one period that trips OVERRUN. */
#define SG_DEFAULT_MAX_LATE {max_late!r}
/** What helps a platform that does not hold the rate (platform_check.REMEDIES). */
#define SG_REMEDIES {_c_string("; ".join(remedies) or "none listed")}
/** The reference table, looked up beside the program unless --reference is given. */
#define SG_REFERENCE_FILE "reference.bin"
/** Columns of the log (servogantry.realtime.loop.log.LOG_COLUMNS). */
#define SG_LOG_COLUMN_NAMES {{ {names} }}

#define SG_CTRL_PARAMS {p}_params
#define SG_CTRL_STATE {p}_state
#define SG_CTRL_DEFAULT_PARAMS {p}_default_params
#define SG_CTRL_INIT {p}_init
#define SG_CTRL_STEP {p}_step
/** The velocity estimate held while the controller is skipped (velocity state {vel!r}). */
#define SG_CTRL_VELOCITY(state) ((state).velocity.{vel})
/** 1: the step runs a command filter chain ({len(code.command_filters)} filter(s)), whose last
 * clip is the supervisor's clamp (filtered_control_sample); 0: none, the law's raw output. */
#define SG_CTRL_FILTERED {1 if code.command_filters else 0}

/* the axes: SG_N_AXES (1, or 2 for a gantry), each axis' parameters, reference columns */
{axes}
#endif
"""


def _makefile(name: str, program: str) -> str:
    objects = f"sg_runner.o sg_supervisor.o {name}.o"
    return f"""# Makefile of the generated runner (servogantry codegen --runner).
# `make` builds {program}.
# ISO C99, every warning an error; -ffp-contract=off keeps the arithmetic the numba kernels';
# -pthread for the log's writer thread.
CC = cc
CFLAGS = -std=c99 -Wall -Wextra -Werror -pedantic -O2 -ffp-contract=off -pthread
LDLIBS = -lm
PROGRAM = {program}
OBJECTS = {objects}

$(PROGRAM): $(OBJECTS)
\t$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(OBJECTS) $(LDLIBS)

sg_runner.o: sg_runner.c sg_runner_config.h sg_supervisor.h sg_wire.h {name}.h sg_timing.h
sg_supervisor.o: sg_supervisor.c sg_supervisor.h
{name}.o: {name}.c {name}.h

clean:
\trm -f $(PROGRAM) $(OBJECTS)

.PHONY: clean
"""


def check_rate(rate: float, option: str = "--rate") -> float:
    """``rate`` [Hz] if the runner can schedule it: a finite number in (0, MAX_RATE].

    Parameters
    ----------
    rate : float
        Loop rate [Hz].
    option : str
        Name for messages.

    Raises
    ------
    ParameterError
        Not a finite number, <= 0, or above :data:`MAX_RATE` (100 kHz).
    """
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not math.isfinite(rate):
        raise ParameterError(f"{option} = {rate!r}: must be a finite number in (0, "
                             f"{MAX_RATE:g}] Hz")  # fmt: skip
    if not 0 < rate <= MAX_RATE:
        raise ParameterError(
            f"{option} = {rate:g} Hz: must be in (0, {MAX_RATE:g}] Hz (the loop cannot be "
            f"scheduled faster than a period of {1e6 / MAX_RATE:g} us)"
        )
    return float(rate)


def check_max_late(value: float | None, rate: float, option: str = "--max-late") -> float:
    """``value`` [s] if it is a number in [0, :data:`MAX_LATE`]; None: the default,
    :data:`DEFAULT_MAX_LATE_PERIODS` periods of ``rate`` [Hz].

    Parameters
    ----------
    value : float or None
        The hold beyond one period that trips ``OVERRUN`` [s].
    rate : float
        Loop rate [Hz].
    option : str
        Name for messages.
    """
    if value is None:
        return DEFAULT_MAX_LATE_PERIODS / rate
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (0 <= value <= MAX_LATE)  # NaN fails too
    ):
        raise ParameterError(
            f"{option} = {value!r}: must be a number in [0, {MAX_LATE:g}] s (the hold beyond "
            "one period that trips OVERRUN)"
        )
    return float(value)


def generate_runner(
    code: GeneratedCode,
    supervisor: SupervisorSpec,
    reference: np.ndarray,
    *,
    rate: float,
    scenario: str,
    hw: str = DEFAULT_HW,
    max_late: float | None = None,
    remedies: tuple[str, ...] = (),
    record: dict | None = None,
    gantry: GantrySpec | None = None,
) -> RunnerCode:
    """Lay out the runner folder of a generated controller.

    ``servogantry codegen --runner`` (:func:`servogantry.cli.codegen.build_runner`)
    composes the arguments from a controller name and a scenario.

    Parameters
    ----------
    code : GeneratedCode
        The controller, generated (float64) for ``Ts = 1 / rate``.
    supervisor : SupervisorSpec
        The supervisor's kernels and packed parameters for the same period.
    reference : ndarray, shape (n, 3), or (n, 6) for a gantry
        ``[yd, yd', yd'']`` [m, m/s, m/s^2] at the releases ``r_k = k / rate`` (a
        gantry: x's, then y's).
    rate : float
        Loop rate [Hz], in (0, 100 000].
    scenario : str
        Scenario name (shown by the program).
    hw : str
        Default hardware address ``udp://HOST:PORT`` of the program.
    max_late : float, optional
        Default of the program's ``--max-late`` [s], in [0, 3600]: the hold beyond one
        period that trips ``OVERRUN``; default :data:`DEFAULT_MAX_LATE_PERIODS` periods.
    remedies : tuple of str
        What helps a platform that does not hold the rate, for the program's refusal
        (``servogantry.realtime.platform_check.REMEDIES``).
    record : dict, optional
        More of what it was generated from, for ``runner.json``.
    gantry : GantrySpec, optional
        The second axis and the contour check: one program drives both axes.

    Returns
    -------
    RunnerCode

    Raises
    ------
    ParameterError
        An invalid rate, limit or reference, or a controller not compiled for
        ``1 / rate`` or in float32.
    """
    rate = check_rate(rate)
    late = check_max_late(max_late, rate)
    if code.float32:
        raise ParameterError("the runner is float64 (its supervisor and log are): drop --float32")
    ts = float(code.compiled.velocity_params[velocity.PARAM_LAYOUT.index("Ts")])
    if abs(ts - 1.0 / rate) > 1e-9 / rate:
        raise ParameterError(f"the controller was compiled for Ts = {ts!r} s, the runner "
                             f"runs at 1 / rate = {1.0 / rate!r} s")  # fmt: skip
    ref = np.ascontiguousarray(reference, dtype=np.float64)
    width = 3 if gantry is None else 6
    if ref.ndim != 2 or ref.shape[1] != width or ref.shape[0] < 1:
        raise ParameterError(f"runner: reference must have shape (n, {width}), got {ref.shape}")
    if gantry is None:
        columns, ref_columns, axes = RUNNER_LOG_COLUMNS, REFERENCE_COLUMNS, single_axis_config(code)
    else:
        if not (math.isfinite(gantry.contour_max) and gantry.contour_max > 0):
            raise ParameterError(f"supervisor: contour_error = {gantry.contour_max!r}: must be "
                                 "a finite number > 0 m")  # fmt: skip
        columns, ref_columns = gantry_log_columns(RUNNER_LOG_COLUMNS), gantry_reference_columns()
        axes = gantry_config(
            gantry, code, params_initializer(supervisor.param_layout, gantry.supervisor_params_y)
        )
    n = ref.shape[0]
    # the reference and the statistics in memory, the log streamed (a bound kept from
    # when the program held its whole log: it leaves room for both)
    check_work(f"runner: {n / rate:.6g} s at {rate:.6g} Hz", samples=n,
               values=5 + len(columns), hint="give a shorter --duration")  # fmt: skip
    program = f"{code.name}_runner"
    sup_h, sup_c = supervisor_c(supervisor)
    config = _config_header(code, program, rate, scenario, hw, late, tuple(remedies), columns, axes)
    full_record = {
        "servogantry": package_version(),
        "controller": code.record["controller"]["name"],
        "c_prefix": code.name,
        "program": program,
        "scenario": scenario,
        "rate": rate,
        "samples": n,
        "duration": n / rate,
        "hw": hw,
        "max_late": late,
        "log_columns": list(columns),
        "axes": 1 if gantry is None else 2,
        **({} if gantry is None else {"path": gantry.path, "contour_error": gantry.contour_max}),
        **({"command_filters": code.record["command_filters"]} if code.command_filters else {}),
        **(record or {}),
    }
    files = {
        f"{code.name}.h": code.header,
        f"{code.name}.c": code.source,
        "sg_supervisor.h": sup_h,
        "sg_supervisor.c": sup_c,
        "sg_runner_config.h": config,
        "sg_runner.c": _template(),
        _TIMING: _template(_TIMING),
        WIRE_HEADER: wire_header(),
        "Makefile": _makefile(code.name, program),
        "runner.json": json.dumps(full_record, indent=2) + "\n",
    }
    return RunnerCode(
        name=code.name,
        program=program,
        rate=rate,
        samples=n,
        controller=code,
        supervisor_params=np.asarray(supervisor.params, dtype=np.float64).copy(),
        reference=ref,
        record=full_record,
        files=files,
        reference_columns=ref_columns,
    )
