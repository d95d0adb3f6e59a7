"""``servogantry validate PARAMS.yaml LOG.csv --out DIR``: replay a log on an identified model.

Prints the position fit (NRMSE, docs/validation.md) and writes
``DIR/validate.json`` and the overlay figure ``DIR/validate.png``. A log
written by ``servogantry experiment`` carries what the replay needs; for
other logs name ``--mode`` (and, closed loop, ``--controller``, ``--gains``
and ``--reference``). The log is read as ``identify`` reads a record (a record
file, or one data file with ``--columns``/``--units``); ``--set`` changes a
field of the model. Usage and data errors exit with code 2 and a message.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from servogantry.cli.output import (
    MAX_MEMORY_HELP,
    check_output_path,
    console,
    limits,
    warn,
    write_errors,
)
from servogantry.cli.output import fail as _fail
from servogantry.cli.settings import SET_HELP, apply_settings
from servogantry.errors import ParameterError

#: Longest JSON option text [characters].
_MAX_JSON = 100_000


def _mapping(text: str | None, option: str, example: str) -> dict | None:
    """A JSON object given on the command line (``json.loads``, never eval)."""
    if text is None:
        return None
    if len(text) > _MAX_JSON:
        _fail(f"{option}: {len(text)} characters; at most {_MAX_JSON}")
    try:
        value = json.loads(text)
    except (ValueError, RecursionError) as err:
        _fail(f"{option}: not valid JSON ({err}); give an object such as {example}")
    if not isinstance(value, dict):
        _fail(f"{option}: must be a JSON object such as {example}, got {type(value).__name__}")
    return value


def _fmt(x: float | None, unit: str = " %") -> str:
    return "-" if x is None else f"{x:.3f}{unit}"


def validate(
    params: Annotated[Path, typer.Argument(help="parameter file (YAML) from identify")],
    log: Annotated[
        Path,
        typer.Argument(
            help="logged experiment: a record file (.yaml) or one data file (.csv/.tsv/.txt, "
            ".parquet, .mat, .tdms, .mf4; SI unless --units)"
        ),
    ],
    out: Annotated[Path, typer.Option(help="folder for validate.json and validate.png")] = Path(
        "validation"
    ),
    mode: Annotated[
        str | None,
        typer.Option(help="auto, open or closed (default auto from the log's metadata)"),
    ] = None,
    controller: Annotated[
        str | None, typer.Option(help="closed loop: the logged controller's name (e.g. pd)")
    ] = None,
    gains: Annotated[
        str | None, typer.Option(help="closed loop: its gains, JSON (e.g. '{\"bandwidth_hz\": 5}')")
    ] = None,
    reference: Annotated[
        str | None,
        typer.Option(help="closed loop: the logged reference, JSON with kind (t = 0 at row 0)"),
    ] = None,
    columns: Annotated[
        str | None,
        typer.Option(help="one data file: NAME=COLUMN,... as for identify (#N for the N-th)"),
    ] = None,
    units: Annotated[
        str | None, typer.Option(help="one data file: NAME=UNIT,... as for identify (pint units)")
    ] = None,
    settings: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
    figures: Annotated[bool, typer.Option(help="write the PNG figure")] = True,
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
) -> None:
    """Replay a logged experiment on an identified model; report the position fit."""
    from servogantry.controllers import controller_class
    from servogantry.identification import DataError, load_data, read_parameter_file
    from servogantry.identification.columns import column_spec
    from servogantry.identification.validation import MODES, plot_validation, validate_model
    from servogantry.simulation.style import save_png

    if mode is not None and mode not in MODES:
        _fail(f"--mode {mode!r}: must be one of {', '.join(MODES)}")
    if gains is not None and controller is None:
        _fail("--gains: name the controller too (--controller, e.g. pd)")
    ctrl = None
    try:
        if controller is not None:
            ctrl = controller_class(controller, "--controller")(
                **(_mapping(gains, "--gains", '{"bandwidth_hz": 5}') or {})
            )
    except ParameterError as err:
        _fail(str(err))
    ref = _mapping(reference, "--reference", '{"kind": "sine", "amplitude": 0.001}')
    try:
        spec = column_spec(columns, units, what=("--columns", "--units"))
        model = apply_settings(read_parameter_file(params), settings) if settings else params
    except (DataError, ParameterError) as err:
        _fail(str(err))
    check_output_path(out, "dir")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with limits(max_memory):
                data = load_data(log, columns=spec.columns, units=spec.units)
                result = validate_model(model, data, mode=mode, controller=ctrl, trajectory=ref)
        except (DataError, ParameterError) as err:
            _fail(str(err))
    for w in caught:
        warn(str(w.message))
    table = Table(title=f"validation ({result.mode}-loop replay): {result.source}")
    for col in ("signal", "fit (NRMSE)", "residual RMS"):
        table.add_column(col, justify="left" if col == "signal" else "right")
    table.add_row("position", _fmt(result.position_fit_percent), f"{result.residual_rms:.4g} m")
    if result.command_fit_percent is not None:
        table.add_row("command", _fmt(result.command_fit_percent), "-")
    console.print(table)
    for text in ([result.caveat] if result.caveat else []) + result.notes:
        warn(text)
    with write_errors("--out", out):
        out.mkdir(parents=True, exist_ok=True)
        target = out / "validate.json"
        target.write_text(json.dumps(result.record(), indent=2) + "\n")
        console.print(f"report written to {target.resolve()}", highlight=False)
        if figures:
            fig = save_png(plot_validation(result), out / "validate.png")
            console.print(f"figure written to {fig.resolve()}", highlight=False)
