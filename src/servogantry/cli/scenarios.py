"""The scenario argument of the commands (a built-in name or FILE.yaml, with ``--params``)
and the protocol-2 gains that go with it (``--gains``, or a built-in's stored gains)."""

from __future__ import annotations

from pathlib import Path

from servogantry.cli.output import fail as _fail
from servogantry.cli.output import warn
from servogantry.errors import ParameterError


def load_scenario_source(source: str):
    from servogantry.simulation.scenario import load_scenario

    try:
        return load_scenario(source)
    except ParameterError as err:
        _fail(str(err))


def load_scenario_argument(source: str, params: Path | None):
    """The scenario argument, with a ``--params`` file applied."""
    sc = load_scenario_source(source)
    if params is not None:
        from servogantry.simulation.scenario import apply_parameter_file

        try:
            sc = apply_parameter_file(sc, params)
        except ParameterError as err:
            _fail(str(err))
    return sc


def same_stage_args(source: str, params: Path | None) -> str:
    """The scenario argument (and ``--params``) as typed, for a suggested command."""
    return source + (f" --params {params}" if params is not None else "")


def gains_for_run(path, sc, names, source, params, protocol, force):
    """``--gains`` read and checked against the scenario, or the stored gains; a clear
    failure (with the commands that fix it) when protocol 2 has none."""
    from servogantry.tuning import GainsFileError, check_gains_apply, read_gains_file
    from servogantry.tuning import stored_gains as builtin_gains

    if path is not None and protocol == "bandwidth":
        _fail("--gains: a gains file holds protocol-2 gains; use --protocol activity (or both)")
    if protocol == "bandwidth":
        return None
    args = same_stage_args(source, params)
    tune_hint = (
        f"`servogantry tune {args} --controllers {','.join(names)} --out tuned.yaml`, "
        f"then `servogantry run {args} --controllers {','.join(names)} --protocol {protocol} "
        "--gains tuned.yaml`"
    )
    try:
        gains = read_gains_file(path) if path is not None else builtin_gains(sc)
    except GainsFileError as err:  # unreadable or malformed: forcing cannot help
        _fail(f"--gains: {err}")
    if gains is None:
        _fail(
            f"--protocol {protocol}: no stored protocol-2 gains for this scenario "
            f"(they belong to the built-in scenarios, unchanged): run {tune_hint}"
        )
    try:
        for text in check_gains_apply(gains, sc, force) if path is not None else []:
            warn(text)
    except GainsFileError as err:  # tuned on another stage
        _fail(f"--gains: {err} (--force-gains uses it anyway; or run {tune_hint})")
    missing = [n for n in names if n not in gains.controllers]
    if missing:
        _fail(f"--gains: {gains.source} has no gains for {', '.join(missing)} (it has "
              f"{', '.join(gains.controllers)}): run {tune_hint}")  # fmt: skip
    return gains
