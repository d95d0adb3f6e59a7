"""``servogantry validate PARAMS.yaml LOG.csv --out DIR``: replay a log on an identified model.

Prints the position fit (NRMSE, docs/validation.md) and, closed loop, the
command's relative error, and writes ``DIR/validate.json`` and the overlay
figure ``DIR/validate.png``. A log written by ``servogantry experiment``
carries what the replay needs. A record of a machine's own loop is replayed
closed loop with ``--controller`` (e.g. ``cascade``) and its settings
(``--set controller.FIELD=VALUE`` or ``--gains`` JSON) on the record's
``reference`` column, its ``injection`` [V] and ``disturbance`` [N] columns
added; for other logs name ``--mode`` (and, closed loop, ``--reference``).
The log is read as ``identify`` reads a record (a record file, or one data
file with ``--columns``/``--units``); ``--set`` changes a field of the model.
A parameter file without a ``friction`` section is refused unless
``--friction none``. Usage and data errors exit with code 2 and a message.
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


def _controller_settings(settings: list[str]) -> tuple[dict, list[str]]:
    """The ``--set controller.FIELD=VALUE`` entries as a mapping, and the other entries."""
    from servogantry.models.yaml_safe import load_yaml_text

    fields, rest = {}, []
    for entry in settings:
        key, eq, text = entry.partition("=")
        section, dot, name = key.strip().partition(".")
        if section != "controller":
            rest.append(entry)
            continue
        if not eq or not dot or not name.strip():
            _fail(
                f"--set {entry!r}: write controller.FIELD=VALUE, e.g. controller.position_gain=30"
            )
        try:
            fields[name.strip()] = load_yaml_text(text, f"--set {key.strip()}")
        except ParameterError as err:
            _fail(str(err))
    return fields, rest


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
        str | None,
        typer.Option(
            help="closed loop: the record's controller (e.g. cascade); its settings with "
            "--set controller.FIELD=VALUE or --gains"
        ),
    ] = None,
    gains: Annotated[
        str | None, typer.Option(help="closed loop: its gains, JSON (e.g. '{\"bandwidth_hz\": 5}')")
    ] = None,
    friction: Annotated[
        str | None,
        typer.Option(
            help="none: replay without friction (a parameter file without a friction "
            "section is refused otherwise)"
        ),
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
    settings: Annotated[
        list[str] | None,
        typer.Option("--set", help=SET_HELP + "; controller.FIELD=VALUE sets --controller's"),
    ] = None,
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
    if friction is not None and friction != "none":
        _fail(f"--friction {friction!r}: the only value is none (replay without friction); "
              "give a friction model in the parameter file or with --set "
              "friction.FIELD=VALUE")  # fmt: skip
    fields, settings = _controller_settings(settings or [])
    if fields and controller is None:
        _fail("--set controller.*: name the controller too (--controller, e.g. cascade)")
    ctrl = None
    try:
        if controller is not None:
            cls = controller_class(controller, "--controller")
            given = {**(_mapping(gains, "--gains", '{"bandwidth_hz": 5}') or {}), **fields}
            cls.check_keys(given)
            ctrl = cls(**given)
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
                result = validate_model(model, data, mode=mode, controller=ctrl, trajectory=ref,
                                        friction=friction)  # fmt: skip
        except (DataError, ParameterError) as err:
            _fail(str(err))
    for w in caught:
        warn(str(w.message))
    table = Table(title=f"validation ({result.mode}-loop replay): {result.source}")
    for col in ("signal", "fit (NRMSE)", "||u - u_m|| / ||u||", "residual RMS"):
        table.add_column(col, justify="left" if col == "signal" else "right")
    table.add_row("position", _fmt(result.position_fit_percent), "-",
                  f"{result.residual_rms:.4g} m")  # fmt: skip
    if result.command_fit_percent is not None or result.command_relative_error is not None:
        rel = result.command_relative_error
        rel = 100.0 * rel if rel is not None and rel == rel else None
        table.add_row("command", _fmt(result.command_fit_percent), _fmt(rel), "-")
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
