"""The C program of the virtual stage: its source from plain values, and its build.

The template ``templates/virtual_stage.c`` is completed by :func:`stage_source`:
``@@PLANT@@`` is the plant C of :func:`servogantry.codegen.plant_c.plant_c`
(``"model"`` flavour), the other ``@@NAME@@`` fields are the stage's
parameters as exact C literals. The program has two modes:

- server (``--fd N`` or ``--host H --port P``): protocol version 2 of
  :mod:`servogantry.realtime.protocol` on UDP (version 3 for a gantry: both
  axes of a two-axis scenario, ``second=``, with the simulator's coupling),
  one session at a time, the
  stage advanced to absolute deadlines ``origin + k / rate`` (CLOCK_MONOTONIC,
  ``clock_nanosleep`` with TIMER_ABSTIME); the kernel's receive time stamp of
  each command places it in the stage's time (takes effect on arrival);
- replay (``--replay``): events on stdin, one per line, ``C t u flags`` (a
  command at stage time ``t`` [s]; a gantry ``C t u_x u_y flags``), ``S t`` (a
  sample: prints ``t y u_applied x1 x2 z enabled friction_force`` with 17
  significant digits; a gantry ``t``, then ``y u_applied x1 x2 z`` per axis,
  ``enabled``, the friction force per axis), ``R`` (reset): the same stage code
  without a clock, for tests.

The program includes ``sg_wire.h`` (the protocol's constants and byte
helpers, :mod:`servogantry.codegen.wire`, shared with the runner), written
beside the source; the build's hash covers both files.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path

from servogantry.codegen.build import STRICT_FLAGS, run_compiler
from servogantry.codegen.plant_c import AXIS_FIELDS, c_double, plant_c
from servogantry.codegen.wire import WIRE_HEADER, wire_header

#: Compiler flags of the stage (besides ``STRICT_FLAGS``): float64 operation for operation.
C_FLAGS = ("-O2", "-ffp-contract=off")
#: Name of the generated source (and of the template) and of the program.
SOURCE_NAME = "virtual_stage.c"
PROGRAM_NAME = "virtual_stage"


def _template() -> str:
    return resources.files(__package__).joinpath("templates", SOURCE_NAME).read_text("utf-8")


def _literals(values) -> str:
    return ", ".join(c_double(v) for v in values)


#: Keys of one axis' values (``stage_source``'s, and those of ``second``).
AXIS_KEYS = ("axis", "friction", "disturbance", "force_per_volt", "u_max", "resolution",
             "initial_state")  # fmt: skip


def _axes_c(axes: Sequence[Mapping], substeps: float, max_rate_step: float) -> str:
    """The per-axis constants of the template (arrays over the axes)."""
    lines = [f"static const double STAGE_DP_{i}[] = {{{_literals(a['disturbance'])}}};"
             for i, a in enumerate(axes)]  # fmt: skip
    plants = ",\n".join(
        f"    {{{{{_literals(a['axis'][n] for n in AXIS_FIELDS)}}}, "
        f"{{{_literals(a['friction'])}}}, "
        f"{c_double(substeps)}, {c_double(max_rate_step)}, STAGE_DP_{i}}}"
        for i, a in enumerate(axes)
    )
    lines.append(f"static const plant_params STAGE_PLANT[SG_N_AXES] = {{\n{plants}\n}};")
    for name, key in (("FORCE_PER_VOLT", "force_per_volt"), ("U_MAX", "u_max"),
                      ("RESOLUTION", "resolution")):  # fmt: skip
        lines.append(f"static const double STAGE_{name}[SG_N_AXES] = "
                     f"{{{_literals(a[key] for a in axes)}}};")  # fmt: skip
    initial = ", ".join(f"{{{_literals(a['initial_state'])}}}" for a in axes)
    lines.append(f"static const double STAGE_INITIAL[SG_N_AXES][3] = {{{initial}}};")
    return "\n".join(lines)


def stage_source(
    *,
    scenario: str,
    axis: Mapping[str, float],
    friction: Sequence[float],
    disturbance: Sequence[float],
    substeps: float,
    max_rate_step: float,
    step: float,
    force_per_volt: float,
    u_max: float,
    resolution: float,
    initial_state: Sequence[float],
    command_timeout: float,
    second: Mapping | None = None,
    coupling: tuple[float, float] = (0.0, 0.0),
) -> str:
    """The C99 program of the stage (server and replay modes).

    Parameters
    ----------
    scenario : str
        Name shown by the program (characters outside ``[A-Za-z0-9-_. ]``
        become ``?``).
    axis : Mapping[str, float]
        The axis parameters by name (at least those of ``plant_c.AXIS_FIELDS``).
    friction, disturbance : Sequence[float]
        Packed friction and disturbance (``to_array`` layouts).
    substeps : float
        RK4 sub-steps per step, at least.
    max_rate_step : float
        Sub-step rule of the RK4 (``Integrator.max_rate_step``).
    step : float
        Longest RK4 step [s].
    force_per_volt, u_max : float
        ``K_F K_u`` [N/V] and the command saturation [V].
    resolution : float
        Encoder resolution [m] (0: none).
    initial_state : Sequence[float]
        ``x1 x2 z`` at a session's start.
    command_timeout : float
        Default of the program's ``--command-timeout`` [s].
    second : Mapping, optional
        A gantry's y axis: its values by the keys of :data:`AXIS_KEYS` (``axis``,
        ``friction``, ... as above); the program then simulates both axes
        (protocol version 3).
    coupling : (float, float)
        ``(c_xy, c_yx)`` [kg] of a gantry (:class:`servogantry.simulation.gantry.Coupling`;
        not 0: both axes integrated together, as the gantry simulator does).

    Returns
    -------
    str
    """
    name = "".join(c if c.isalnum() or c in "-_. " else "?" for c in scenario)
    first = {"axis": axis, "friction": friction, "disturbance": disturbance,
             "force_per_volt": force_per_volt, "u_max": u_max, "resolution": resolution,
             "initial_state": initial_state}  # fmt: skip
    axes = [first] if second is None else [first, second]
    if second is None and any(c != 0.0 for c in coupling):
        raise ValueError(f"coupling = {coupling!r}: a single axis has no coupling")
    fields = {
        "PLANT": plant_c("model"),
        "SCENARIO": name,
        "N_AXES": str(len(axes)),
        "AXES": _axes_c(axes, substeps, max_rate_step),
        "STEP": c_double(step),
        "C_XY": c_double(coupling[0]),
        "C_YX": c_double(coupling[1]),
        "COMMAND_TIMEOUT": c_double(command_timeout),
    }
    text = _template()
    for key, value in fields.items():
        text = text.replace(f"@@{key}@@", value)
    return text


def default_build_dir() -> Path:
    """The cache folder of built stages: ``$XDG_CACHE_HOME/servogantry/virtual-hw-c``
    (default ``~/.cache/...``), else one under the temporary folder."""
    base = os.environ.get("XDG_CACHE_HOME") or (Path.home() / ".cache")
    folder = Path(base) / "servogantry" / "virtual-hw-c"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / f"servogantry-virtual-hw-c-{os.getuid()}"
        folder.mkdir(parents=True, exist_ok=True)
    return folder


def build_stage(*, out: Path | None = None, cc: str = "gcc", **values) -> Path:
    """Generate and compile the C stage; the path of the program.

    With ``out`` the source, ``sg_wire.h`` and the program are written there
    (rebuilt when the source or the header changed); without, into a cache
    folder named by the hash of both (:func:`default_build_dir`), built once.

    Parameters
    ----------
    out : Path, optional
        Folder of ``virtual_stage.c``, ``sg_wire.h`` and ``virtual_stage``.
    cc : str
        C compiler (gcc or compatible).
    **values
        The keyword arguments of :func:`stage_source`.

    Returns
    -------
    Path

    Raises
    ------
    CompilerError
        No compiler, or it rejected the code.
    """
    source = stage_source(**values)
    header = wire_header()
    # the header's text is in the key: a change of either file rebuilds
    digest = hashlib.sha256(f"{source}\0{header}".encode()).hexdigest()[:16]
    folder = Path(out) if out is not None else default_build_dir() / digest
    folder.mkdir(parents=True, exist_ok=True)
    c_path, exe = folder / SOURCE_NAME, folder / PROGRAM_NAME
    stamp = folder / f"{PROGRAM_NAME}.sha256"
    if exe.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return exe
    c_path.write_text(source)
    (folder / WIRE_HEADER).write_text(header)
    tmp = folder / f".{PROGRAM_NAME}.{os.getpid()}"
    run_compiler([*STRICT_FLAGS, *C_FLAGS, "-o", str(tmp), str(c_path), "-lm"], cc=cc)
    os.replace(tmp, exe)
    stamp.write_text(digest)
    return exe
