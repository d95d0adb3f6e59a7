"""``servogantry experiment`` and ``servogantry identify``: thin commands over identification.

``servogantry experiment plant|static|dynamic --out data.csv`` runs a
virtual experiment (encoder: 0.1 µm quantisation, 0.02 µm rms noise) and
writes the data file. ``servogantry identify plant|static|dynamic DATA
--out params.yaml`` fits, prints the estimates with their 95 % intervals,
writes the parameter file (``servogantry run --params`` reads it) and a
PNG figure ``<out stem>-<experiment>.png`` next to it. ``DATA`` is CSV,
Parquet or MATLAB ``.mat``; ``--columns time=t,position=pos,command=u`` maps
the file's column names and ``--units time=ms,position=mm`` converts to SI
(:mod:`servogantry.identification.columns`); a record file (``.yaml``,
:mod:`servogantry.records.spec`) describes several files, their clocks, units
and gains. ``--set axis.M=24.7`` sets a field of the prior model
(:mod:`~servogantry.cli.settings`).

``servogantry identify inverse DATA`` fits mass, offset and friction curve to
any motion by inverse dynamics (``--mass``, ``--cutoff``, ``--window``,
``--decimate``, ``--filter-columns``, ``--symmetric``, ``--offset``);
``--refine`` refines it by output error (simulating the record over ``--segment`` seconds).
``--start inverse|PARAMS.yaml|"Fc=20,viscous=100"`` starts the static curve fit
or the refinement.

Exit codes: 0 the fit is usable and every parameter identified; 2 usage or
data error; 3 usable, but some parameter NOT IDENTIFIED or UNRELIABLE (the
file is written, the flags in it); 4 the fit is not usable (no usable phases,
diverged, non-physical, a presliding refusal): the reason is printed and no
parameter file is written.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from servogantry.cli.fit_tables import notes as _notes
from servogantry.cli.fit_tables import table as _table
from servogantry.cli.output import (
    MAX_MEMORY_HELP,
    check_output_path,
    console,
    limits,
    warn,
    write_errors,
)
from servogantry.cli.output import fail as _fail
from servogantry.cli.settings import SET_HELP, apply_settings, parse_window
from servogantry.errors import ParameterError, describe_value

EXPERIMENTS = ("plant", "static", "dynamic")
WINDOW_HELP = (
    "inverse: fit only the samples START <= t < STOP [s], START,STOP (a side may be empty: "
    "open end); the filter runs over the whole record"
)
FILTER_COLUMNS_HELP = (
    "inverse: consistent filtering: regress on the low-passed friction columns of the "
    "unfiltered velocity, not on the friction of the low-passed velocity"
)
#: The fits of ``identify``: the experiments and the inverse-dynamics fit of any motion.
FITS = (*EXPERIMENTS, "inverse")
#: Exit codes of ``identify`` (docs/identification.md).
EXIT_FLAGGED = 3
EXIT_UNUSABLE = 4


def _kind(kind: str, allowed: tuple[str, ...] = EXPERIMENTS) -> str:
    if kind not in allowed:
        _fail(f"experiment {kind!r}: must be one of {', '.join(allowed)}")
    return kind


def _unusable(message: str) -> None:
    """Print ``not usable: message`` and exit with code 4 (no parameter file)."""
    console.print(f"[red]not usable:[/red] {escape(message)}", highlight=False)
    raise typer.Exit(code=EXIT_UNUSABLE)


def _stage(params: Path | None, seed: int | None):
    """Virtual stage (axis, friction, sensor, disturbance) from a parameter file."""
    from servogantry.identification import EXPERIMENT_SENSOR
    from servogantry.models.parameters import Disturbance
    from servogantry.simulation.scenario import Scenario, apply_parameter_file

    base = Scenario(sensor=EXPERIMENT_SENSOR, disturbance=Disturbance.none())
    if params is not None:
        try:
            base = apply_parameter_file(base, params)
        except ParameterError as err:
            _fail(str(err))
    sensor = base.sensor if seed is None else base.sensor.replace(seed=seed)
    return base.axis, base.friction, sensor, base.disturbance


def experiment(
    kind: Annotated[str, typer.Argument(help="plant, static or dynamic")],
    out: Annotated[
        Path | None, typer.Option(help="data file to write, .csv or .parquet [<kind>.csv]")
    ] = None,
    params: Annotated[
        Path | None,
        typer.Option(help="parameter file of the virtual stage (axis, friction, sensor, ...)"),
    ] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="sensor noise seed")] = None,
) -> None:
    """Run a virtual identification experiment and write its data file."""
    from servogantry.identification import run_experiment

    kind = _kind(kind)
    out = out or Path(f"{kind}.csv")
    if out.suffix.lower() not in {".csv", ".parquet", ".pq"}:
        _fail(f"--out {str(out)!r}: must end in .csv or .parquet")
    check_output_path(out, "file")
    axis, friction, sensor, disturbance = _stage(params, seed)
    with console.status(f"running the virtual {kind} experiment"):
        try:
            data = run_experiment(
                kind, axis=axis, friction=friction, sensor=sensor, disturbance=disturbance
            )
        except ParameterError as err:
            _fail(str(err))
    with write_errors("--out", out):
        out.parent.mkdir(parents=True, exist_ok=True)
        data.write(out)
    console.print(
        f"{kind} experiment: {len(data)} samples over {data.time[-1] - data.time[0]:.3f} s at "
        f"Ts = {data.Ts:g} s; position span {data.position.max() - data.position.min():.4g} m, "
        f"|command| <= {abs(data.command).max():.4g} V",
        highlight=False,
    )
    console.print(f"data written to {out.resolve()}", highlight=False)


def _prior(params: Path | None, settings: list[str] | None = None):
    """(raw mapping, Axis, friction or None) of a prior parameter file and ``--set``."""
    from servogantry.identification import read_parameter_file
    from servogantry.models.parameters import Axis
    from servogantry.simulation.scenario import PARAMETER_FILE_KEYS, Scenario

    raw = {}
    if params is not None:
        try:
            raw = read_parameter_file(params)
        except ParameterError as err:
            _fail(str(err))
    raw = apply_settings(raw, settings)
    if not raw:
        return {}, Axis(), None
    where = f"--params {str(params)!r}" if params is not None else "--set"
    if settings and params is not None:
        where += " with --set"
    try:
        if not any(k in raw for k in (*PARAMETER_FILE_KEYS, "identification")):
            _fail(f"{where}: none of the keys axis, friction, identification")
        # every section checked now, before the fit runs (and the result is merged into it)
        for key in (*PARAMETER_FILE_KEYS, "identification"):
            if raw.get(key) is not None and not isinstance(raw[key], dict):
                _fail(f"{where}: {key} = {describe_value(raw[key])}: must be a mapping of "
                      "field: value")  # fmt: skip
        sections = Scenario(**{k: raw[k] for k in PARAMETER_FILE_KEYS if k in raw})
    except ParameterError as err:
        _fail(f"{where}: {err}")
    axis = sections.axis if "axis" in raw else Axis()
    return raw, axis, sections.friction if "friction" in raw else None


#: Units shown in another form in the table: no SI prefix goes on them.
def identify(
    kind: Annotated[str, typer.Argument(help="plant, static, dynamic or inverse")],
    data: Annotated[
        Path,
        typer.Argument(
            help="record file (.yaml: files, columns, units, gains, clocks) or one data file: "
            ".csv/.tsv/.txt, .parquet, .mat, .tdms, .mf4 (SI unless --units)"
        ),
    ],
    out: Annotated[Path, typer.Option(help="parameter file to write (YAML)")] = Path("params.yaml"),
    params: Annotated[
        Path | None,
        typer.Option(help="earlier parameter file to start from (e.g. the plant fit)"),
    ] = None,
    force_constant: Annotated[
        float | None, typer.Option(help="K_F [N/A] from the datasheet (default: --params or 10)")
    ] = None,
    amplifier_gain: Annotated[
        float | None, typer.Option(help="K_u [A/V] from the datasheet (default: --params or 1)")
    ] = None,
    columns: Annotated[
        str | None,
        typer.Option(
            help="one data file: its column (#N for the N-th, or a .mat variable) for each "
            "documented one, NAME=COLUMN,...: time=t,position=pos,command=u[,velocity=v]"
            "[,force=f]; unmapped names are looked up as they are"
        ),
    ] = None,
    units: Annotated[
        str | None,
        typer.Option(
            help="one data file: the logged unit of its columns, NAME=UNIT,... (others SI): "
            "any unit pint knows, e.g. time=ms,position=in,force=kN; gains need a record file"
        ),
    ] = None,
    settings: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
    figures: Annotated[bool, typer.Option(help="write the PNG figure")] = True,
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
    start: Annotated[
        str | None,
        typer.Option(
            help="static, inverse: start of the nonlinear fit: inverse (the inverse-dynamics "
            "fit; the static default), a parameter file PARAMS.yaml, or NAME=VALUE,... "
            "(SI: Fc=20,viscous=100)"
        ),
    ] = None,
    refine: Annotated[
        bool,
        typer.Option(
            help="inverse: refine by output error, simulating the record (off by default: "
            "the replay is unstable below the Stribeck velocity over long segments)"
        ),
    ] = False,
    mass: Annotated[
        float | None,
        typer.Option(help="inverse: moving mass M [kg] taken as known (default: fitted)"),
    ] = None,
    cutoff: Annotated[
        float | None,
        typer.Option(help="inverse: low-pass cut-off [Hz] (default: chosen from the record)"),
    ] = None,
    asymmetric: Annotated[
        bool,
        typer.Option(
            "--asymmetric/--symmetric", help="inverse: friction levels per direction (Fc_neg, ...)"
        ),
    ] = True,
    offset: Annotated[
        bool,
        typer.Option(
            help="inverse: fit the constant force F0 [N] (off: with levels per direction the "
            "levels absorb it; beside them it is never determined)"
        ),
    ] = False,
    window: Annotated[str | None, typer.Option(help=WINDOW_HELP)] = None,
    decimate: Annotated[
        int | None,
        typer.Option(
            help="inverse: keep every n-th filtered sample (default: 5 per cut-off period)"
        ),
    ] = None,
    filter_columns: Annotated[bool, typer.Option(help=FILTER_COLUMNS_HELP)] = False,
    segment: Annotated[
        float, typer.Option(help="inverse --refine: simulated segment length [s]")
    ] = 0.1,
) -> None:
    """Fit an experiment's data; print the estimates and write a parameter file.

    Exit codes: 0 usable, every parameter identified; 2 usage or data error;
    3 usable, some parameter NOT IDENTIFIED or UNRELIABLE (file written, flags
    in it); 4 not usable (no usable phases, diverged, non-physical, presliding
    refusal): the reason printed, no file written.
    """
    from servogantry.identification import (
        DataError,
        UnusableFitError,
        fit_dynamic,
        fit_inverse_dynamics,
        fit_plant,
        fit_static,
        load_data,
        refine_output_error,
        save_fit_figure,
        write_parameter_file,
    )
    from servogantry.identification.columns import column_spec
    from servogantry.identification.fitting.starts import resolve_start

    kind = _kind(kind, FITS)
    if start is not None and kind not in ("static", "inverse"):
        _fail(f"--start: only for static and inverse, not {kind}")
    inverse_only = (mass, cutoff, window, decimate)
    if (refine or filter_columns or any(o is not None for o in inverse_only)) and kind != "inverse":
        _fail(
            f"--refine, --mass, --cutoff, --window, --decimate, --filter-columns: only for "
            f"inverse, not {kind}"
        )
    if decimate is not None and decimate < 1:
        _fail(f"--decimate {decimate!r}: an integer >= 1")
    span = parse_window(window) if window is not None else None
    if mass is not None and not (math.isfinite(mass) and mass > 0):
        _fail(f"--mass {mass!r}: a mass > 0 kg")
    if cutoff is not None and not (math.isfinite(cutoff) and cutoff > 0):
        _fail(f"--cutoff {cutoff!r}: a frequency > 0 Hz below the Nyquist frequency")
    if not (math.isfinite(segment) and segment > 0):
        _fail(f"--segment {segment!r}: a length > 0 s")
    start_value = None
    if start is not None and start != "inverse":
        try:
            start_value = resolve_start(start, what="--start")
        except ParameterError as err:
            _fail(str(err))
    try:
        spec = column_spec(columns, units, what=("--columns", "--units"))
    except DataError as err:
        _fail(str(err))
    check_output_path(out, "file")
    if figures:
        check_output_path(out.with_name(f"{out.stem}-{kind}.png"), "file")
    raw, axis, friction = _prior(params, settings)
    changes = {}
    if force_constant is not None:
        changes["K_F"] = force_constant
    if amplifier_gain is not None:
        changes["K_u"] = amplifier_gain
    try:
        axis = axis.replace(**changes) if changes else axis
    except ParameterError as err:
        _fail(str(err))
    if params is None and not raw.get("axis") and kind == "inverse":
        console.print(
            "[yellow]note:[/yellow] no --params: M is fitted (or --mass), no spring force is "
            f"subtracted (K = 0), and a command-only record's force is K_F K_u u with K_F K_u = "
            f"{axis.K_F * axis.K_u:g} N/V",
            highlight=False,
        )
    elif params is None and not raw.get("axis"):
        console.print(
            f"[yellow]note:[/yellow] no --params: the stage is taken as Axis() defaults "
            f"(M = {axis.M:g} kg, C = {axis.C:g} N s/m, K = {axis.K:g} N/m, K_F K_u = "
            f"{axis.K_F * axis.K_u:g} N/V)",
            highlight=False,
        )
    if kind == "dynamic" and friction is None:
        console.print(
            "[yellow]note:[/yellow] no friction in --params: the static levels (Fc, Fs, vs, "
            "sigma2) are LuGre() defaults; run identify static first",
            highlight=False,
        )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with limits(max_memory):
                measured = load_data(data, experiment=kind, columns=spec.columns, units=spec.units)
            reports = []
            if kind == "plant":
                report = fit_plant(measured, axis=axis)
            elif kind == "static":
                report = fit_static(measured, axis=axis, start=start_value or "inverse")
            elif kind == "inverse":
                # the stage of --params, else none: no spring, all viscous in the friction
                # (the datasheet gains of a command-only record kept)
                given = (
                    axis if raw.get("axis") else (axis.replace(K=0.0, C=0.0) if changes else None)
                )
                report = fit_inverse_dynamics(
                    measured, axis=given, mass=mass, cutoff_hz=cutoff, asymmetric=asymmetric,
                    offset=offset, start=start_value, window=span, decimate=decimate,
                    filter_columns=filter_columns,
                )  # fmt: skip
                if refine:
                    reports.append(report)
                    report = refine_output_error(
                        measured, start_value or report, axis=given, mass=mass, segment=segment
                    )
            else:
                report = fit_dynamic(measured, axis=axis, friction=friction)
        except UnusableFitError as err:
            _unusable(str(err))
        except (DataError, ParameterError) as err:
            _fail(str(err))
    reports.append(report)
    for rep in reports[:-1]:
        console.print(_table(rep))
    console.print(_table(report))
    notes = _notes(report)
    if notes:
        console.print("notes:", highlight=False)
        for line in notes:
            console.print(line, highlight=False, markup=False)
    seen = set(report.warnings)
    for w in caught:
        text = str(w.message)
        if text not in seen:
            seen.add(text)
            warn(text)
    for text in report.warnings:
        warn(text)
    console.print(
        f"residual RMS {report.residual_rms:.4g} {report.residual_unit} over "
        f"{report.n_used} residuals",
        highlight=False,
    )
    unusable = [p for rep in reports for p in rep.problems]
    if unusable:
        _unusable("; ".join(unusable) + " (no parameter file written)")
    with write_errors("--out", out):
        out.parent.mkdir(parents=True, exist_ok=True)
        write_parameter_file(out, reports, base=raw)
    console.print(f"parameter file written to {out.resolve()}", highlight=False)
    if figures:
        with write_errors("--out", out):
            fig = save_fit_figure(report, out.with_name(f"{out.stem}-{kind}.png"))
        console.print(f"figure written to {fig.resolve()}", highlight=False)
    flagged = sorted({n for rep in reports for n in rep.flagged(derived=False)})
    if flagged:
        console.print(
            f"[yellow]exit {EXIT_FLAGGED}:[/yellow] not identified or unreliable: "
            f"{escape(', '.join(flagged))} (flagged in the parameter file)",
            highlight=False,
        )
        raise typer.Exit(code=EXIT_FLAGGED)
