"""``servogantry frf``: the frequency response of a stage and its loop, with margins.

``servogantry frf SCENARIO|FILE.yaml [--controller NAME] --out DIR`` measures on
the simulator (:func:`servogantry.frequency.frf.measure_frf`): a periodic
multisine at the plant input of the loop, whole periods averaged; writes
``frf.csv``, ``frf.json`` and ``bode.png``. ``servogantry frf --data LOG.csv
--out DIR`` estimates the same from a measured log (time, command, position
and, for the loop, the excitation), its columns mapped and converted by
``--columns`` / ``--units`` as for ``identify``.

Exit codes: 0 when the loop was stable (warnings, such as a sensitivity peak
above 6 dB or quantisation-limited tones, are printed as ``warning: ...``
and listed in ``frf.json``); 1 when the loop was unstable (it oscillates on
its own: the outputs are written, with the oscillation, the nearest plant
mode and the remedy in the warning, and no margins); 2 for usage and data
errors (a message, nothing written).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import Progress

from servogantry.cli.output import (
    MAX_MEMORY_HELP,
    check_output_path,
    console,
    limits,
    warn,
    write_errors,
)
from servogantry.cli.output import fail as _fail
from servogantry.cli.scenarios import load_scenario_argument
from servogantry.errors import ParameterError

#: The log's column of the excitation r, beside the documented ones of ``identify``.
EXCITATION = "excitation"
#: Units of the excitation column: how many make one volt.
#: The quantities of a measured loop log, SI.
LOG_QUANTITIES = {"time": "s", "command": "V", "position": "m", EXCITATION: "V"}


def _split_excitation(text: str | None, option: str) -> tuple[str | None, str | None]:
    """(the ``excitation=...`` value, the rest of a ``--columns``/``--units`` list)."""
    if not text:
        return None, text
    found, rest = None, []
    for entry in text.split(","):
        key, eq, value = entry.partition("=")
        if eq and key.strip().lower() == EXCITATION:
            if found is not None:
                _fail(f"{option}: {EXCITATION!r} is given twice")
            found = value.strip()
            if not found:
                _fail(f"{option}: {EXCITATION!r} has an empty value")
        else:
            rest.append(entry)
    return found, ",".join(rest)


def _read_log(data: Path, columns: str | None, units: str | None):
    """(time, command, position, excitation or None) of the log, in SI (servogantry.records)."""
    from servogantry.identification.columns import column_spec
    from servogantry.records import DataError, read_record

    exc_col, columns = _split_excitation(columns, "--columns")
    exc_unit, units = _split_excitation(units, "--units")
    try:
        spec = column_spec(columns, units, what=("--columns", "--units"))
        cols = {**spec.columns, **({EXCITATION: exc_col} if exc_col else {})}
        unit_map = {**spec.units, **({EXCITATION: exc_unit} if exc_unit else {})}
        record = read_record(data, LOG_QUANTITIES, required={"time", "command", "position"},
                             columns=cols, units=unit_map)  # fmt: skip
    except DataError as err:
        _fail(str(err))
    c = record.columns
    return c["time"], c["command"], c["position"], c.get(EXCITATION)


#: Exit code of a run whose loop was unstable (outputs written; 2 is bad input).
EXIT_UNSTABLE = 1


def _report(result) -> None:
    import numpy as np

    ctx = result.context
    coh = result.coherence
    console.print(
        f"{ctx['tones']} tones, {ctx['f_min']:g} to {ctx['f_max']:g} Hz, period "
        f"{ctx['period']:g} s, {ctx['periods']} periods averaged; coherence min "
        f"{np.min(coh):.4f}, median {np.median(coh):.4f}",
        highlight=False,
        markup=False,
    )
    quant = result.quantisation
    if quant is not None:
        console.print(
            f"encoder floor {quant['floor']:.3g} m per line (step {quant['resolution']:.3g} m): "
            f"{quant['flagged_tones']} of {ctx['tones']} tones quantisation-limited",
            highlight=False,
            markup=False,
        )
    if not result.stable:
        osc = result.oscillation
        console.print(
            f"unstable loop: it oscillates at {osc.frequency_hz:.4g} Hz; no margins "
            "(the responses are those of the oscillating loop)",
            highlight=False,
            markup=False,
        )
    elif result.has_loop and ctx.get("report_loop"):
        m = result.margins
        console.print(
            f"gain margin {m.gain_margin_db:.2f} dB at {m.phase_crossover_hz:.4g} Hz, phase "
            f"margin {m.phase_margin_deg:.2f} deg at {m.crossover_hz:.4g} Hz, Ms "
            f"{m.sensitivity_peak_db:.2f} dB (modulus margin {m.modulus_margin:.3f}) at "
            f"{m.sensitivity_peak_hz:.4g} Hz",
            highlight=False,
            markup=False,
        )


def frf(
    out: Annotated[Path, typer.Option(help="output folder (frf.csv, frf.json, bode.png)")],
    scenario: Annotated[
        str | None,
        typer.Argument(help="built-in name or FILE.yaml (default sine; not with --data)"),
    ] = None,
    controller: Annotated[
        str | None,
        typer.Option(help="the loop to measure (default: a low-gain PD, plant FRF only)"),
    ] = None,
    data: Annotated[
        Path | None,
        typer.Option(help="a measured log (CSV or Parquet): time, command, position[, excitation]"),
    ] = None,
    columns: Annotated[
        str | None,
        typer.Option(
            help="--data: the log's column for each one, NAME=COLUMN,...: "
            "time=t,command=u,position=y,excitation=r"
        ),
    ] = None,
    units: Annotated[
        str | None,
        typer.Option(
            help="--data: units, NAME=UNIT,... (others SI): time s|ms|us, position "
            "m|mm|um|nm, command V|mV, excitation V|mV"
        ),
    ] = None,
    regime: Annotated[
        str, typer.Option(help="sliding (traverse) or presliding (hold)")
    ] = "sliding",
    velocity: Annotated[
        float | None, typer.Option(help="traverse velocity in m/s (default 20 Stribeck velocities)")
    ] = None,
    amplitude: Annotated[
        float | None, typer.Option(help="excitation peak [V] (default: designed)")
    ] = None,
    period: Annotated[
        float | None,
        typer.Option(
            help="excitation period in s (default 0.5 s or the disturbance's; "
            "--data: detected from the excitation)"
        ),
    ] = None,
    periods: Annotated[int, typer.Option(help="periods averaged (>= 2)")] = 3,
    transient_periods: Annotated[int, typer.Option(help="periods dropped first")] = 1,
    f_min: Annotated[float, typer.Option(help="lowest tone [Hz]")] = 2.0,
    f_max: Annotated[
        float | None, typer.Option(help="highest tone [Hz] (default 0.45 of the sample rate)")
    ] = None,
    tones: Annotated[int, typer.Option(help="log-spaced tones asked for")] = 300,
    disturbance: Annotated[
        bool, typer.Option(help="keep the scenario's disturbance (--no-disturbance: none)")
    ] = True,
    params: Annotated[
        Path | None, typer.Option(help="parameter file (YAML: axis, friction, ...)")
    ] = None,
    resolution: Annotated[
        float | None,
        typer.Option(
            help="--data: the encoder's step in m (flags the tones its quantisation limits)"
        ),
    ] = None,
    figures: Annotated[bool, typer.Option(help="write bode.png")] = True,
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
) -> None:
    """Measure the FRF of a stage (and its loop's margins), or estimate it from a log.

    Exit code 0: done (warnings printed and in frf.json); 1: the loop was unstable
    (outputs written, the oscillation and the remedy in the warning, no margins);
    2: bad input.
    """
    from servogantry.frequency.frf import FrfSettings, frf_from_log, measure_frf, write_frf

    check_output_path(out, "dir")
    if data is not None:
        if scenario is not None or controller is not None:
            _fail(
                "--data: give the log alone, without a SCENARIO or --controller (the loop "
                "is the one that ran)"
            )
        simulated_only = {
            "--regime": regime != "sliding", "--velocity": velocity is not None,
            "--amplitude": amplitude is not None, "--periods": periods != 3,
            "--f-min": f_min != 2.0, "--f-max": f_max is not None, "--tones": tones != 300,
            "--no-disturbance": not disturbance, "--params": params is not None,
        }  # fmt: skip
        given = [name for name, on in simulated_only.items() if on]
        if given:
            _fail(
                f"{', '.join(given)}: they shape the simulated experiment; a log's periods, "
                "tones and regime are those it was measured with (with --data: --period, "
                "--transient-periods, --columns, --units)"
            )
        time, command, position, r = _read_log(data, columns, units)
        try:
            with limits(max_memory):
                result = frf_from_log(
                    time,
                    command,
                    position,
                    r,
                    period=period,
                    transient_periods=transient_periods,
                    resolution=resolution,
                    source=data.name,
                )
        except ParameterError as err:
            _fail(str(err))
    else:
        if columns is not None or units is not None:
            _fail("--columns, --units: they map the columns of a log; use them with --data")
        if resolution is not None:
            _fail(
                "--resolution: the encoder's step of a log, with --data; a scenario's "
                "encoder step is its sensor.resolution"
            )
        if regime not in ("sliding", "presliding"):
            _fail(f"--regime = {regime!r}: must be sliding or presliding")
        sc = load_scenario_argument(scenario or "sine", params)
        if controller is not None:
            from servogantry.controllers import controller_class

            try:
                controller_class(controller, "--controller")
            except ParameterError as err:
                _fail(str(err))
        try:
            settings = FrfSettings(
                regime=regime,
                velocity=velocity,
                amplitude=amplitude,
                period=period,
                periods=periods,
                transient_periods=transient_periods,
                f_min=f_min,
                f_max=f_max,
                n_tones=tones,
                disturbance=disturbance,
            )
        except ParameterError as err:
            _fail(str(err))
        loop = controller or "the default low-gain PD"
        console.print(
            f"measuring the FRF of {sc.name} ({regime}, loop: {loop})",
            highlight=False,
            markup=False,
        )
        with Progress(console=console, transient=True) as bar:
            task = bar.add_task(f"{sc.name} frf", total=1.0)
            try:
                with limits(max_memory):
                    result = measure_frf(
                        sc, controller, settings, progress=lambda f: bar.update(task, completed=f)
                    )
            except ParameterError as err:
                _fail(str(err))
    _report(result)
    for text in result.warnings:
        warn(text)
    with write_errors("--out", out):
        write_frf(result, out, figures=figures)
    console.print(f"results written to {out.resolve()}", highlight=False, markup=False)
    if not result.stable:
        raise typer.Exit(code=EXIT_UNSTABLE)
