"""``servogantry rt-check``: can this machine hold a loop rate? The bare loop's wake-ups.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`; the
measurement is :func:`servogantry.realtime.platform_check.check_platform`.
Exits with 0 when the check ran (and, with ``--max-late``, the platform holds
the rate within it), 3 when it ran and the platform does not hold the rate
within ``--max-late``, 2 on a usage error. With ``--scenario`` the budget
defaults to the controller's tolerated hold at ``--rate``
(:mod:`servogantry.realtime.hold_budget`), the default of ``servogantry realtime``.
"""

from __future__ import annotations

import contextlib
import json
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from servogantry.cli.output import console
from servogantry.cli.output import fail as _fail
from servogantry.cli.realtime import CpuOption, LockMemoryOption
from servogantry.errors import ParameterError

_US = 1e6


def _table(check) -> Table:
    table = Table(title=f"rt-check: {check.rate:g} Hz, {check.duration:g} s per measurement")
    table.add_column("figure")
    for name in check.measurements:
        table.add_column(name, justify="right")
    rows = [
        ("periods", lambda s: str(s.periods)),
        ("latency p50 [µs]", lambda s: f"{s.latency_p50 * _US:.1f}"),
        ("latency p99 [µs]", lambda s: f"{s.latency_p99 * _US:.1f}"),
        ("latency p99.9 [µs]", lambda s: f"{s.latency_p999 * _US:.1f}"),
        ("latency max [µs]", lambda s: f"{s.latency_max * _US:.1f}"),
        ("late periods (> 1 period)", lambda s: str(s.late_periods)),
        ("longest run of late periods", lambda s: str(s.longest_late_run)),
        ("longest hold [µs]", lambda s: f"{s.longest_hold * _US:.1f}"),
    ]
    for name, cell in rows:
        table.add_row(escape(name), *(escape(cell(s)) for s in check.measurements.values()))
    return table


def _tolerated(scenario: str, controller: str, rate: float):
    """The tolerated hold of ``controller`` on ``scenario`` at ``rate`` [Hz]
    (:func:`~servogantry.realtime.hold_budget.tolerated_hold`, the supervisor's limit)."""
    from servogantry.controllers import controller_class
    from servogantry.realtime.hold_budget import tolerated_hold
    from servogantry.realtime.simulate import load_supervised_scenario

    controller_class(controller, "--controller")
    sc, config = load_supervised_scenario(scenario)
    return tolerated_hold(sc, controller, rate, following_error_max=config.following_error_max,
                          supervisor=config)  # fmt: skip


def rt_check(
    rate: Annotated[float, typer.Option(help="loop rate to check [Hz] (0-1e6)")] = 10000.0,
    duration: Annotated[float, typer.Option(help="time measured at each priority [s] (> 0)")] = 5.0,
    priority: Annotated[
        int,
        typer.Option(help="SCHED_FIFO priority of the second measurement (1-99; Linux)"),
    ] = 50,
    no_priority: Annotated[
        bool, typer.Option("--no-priority", help="measure at normal priority only")
    ] = False,
    cpu: CpuOption = None,
    lock_memory: LockMemoryOption = False,
    max_late: Annotated[
        float | None,
        typer.Option(
            help="budget: the longest a command may be held beyond one period [s] (>= 0); "
            "exit 3 when the platform exceeds it (default with --scenario: the controller's "
            "tolerated hold)"
        ),
    ] = None,
    scenario: Annotated[
        str | None,
        typer.Option(
            help="take --max-late from this scenario's controller: its tolerated hold at --rate "
            "(simulated; built-in name or FILE.yaml)"
        ),
    ] = None,
    controller: Annotated[
        str, typer.Option(help="the controller of --scenario (pid, pd, smc, asmc, ...)")
    ] = "pid",
    json_output: Annotated[
        bool, typer.Option("--json", help="print the figures as one JSON line (seconds)")
    ] = False,
) -> None:
    """Measure how late a bare loop at --rate wakes up, without and with real-time priority."""
    from servogantry.realtime.platform_check import MAX_RATE, check_platform
    from servogantry.realtime.scheduling import parse_cpus, priority_range

    if not 0 < rate <= MAX_RATE:
        _fail(f"--rate = {rate!r}: must be a number in (0, {MAX_RATE:g}] Hz")
    if not 0 < duration < float("inf"):
        _fail(f"--duration = {duration!r}: must be a finite number > 0 s")
    if max_late is not None and not 0 <= max_late < float("inf"):
        _fail(f"--max-late = {max_late!r}: must be a finite number >= 0 s")
    lo, hi = priority_range()
    if not lo <= priority <= hi:
        _fail(f"--priority = {priority}: must be an integer in {lo}-{hi} (SCHED_FIFO)")
    budget = None
    try:
        if scenario is not None and max_late is None:
            budget = _tolerated(scenario, controller, rate)
            max_late = budget.max_late
        cpus = parse_cpus(cpu) if cpu is not None else None
        waiting = f"measuring wake-ups at {rate:g} Hz for {duration:g} s" + (
            "" if no_priority else " at normal, then at real-time priority"
        )
        with contextlib.nullcontext() if json_output else console.status(waiting):
            check = check_platform(
                rate,
                duration,
                priority=None if no_priority else priority,
                cpus=cpus,
                lock_memory=lock_memory,
                max_late=max_late,
            )
    except ParameterError as err:
        _fail(str(err))
    if json_output:
        source = "simulation" if budget is not None else ("given" if max_late is not None else None)
        extra = {"max_late_source": source}
        if budget is not None:
            extra["hold_budget"] = budget.record()
        print(json.dumps({**check.record(), **extra}))
    else:
        platform = check.platform
        console.print(
            f"{platform['kernel']} ({'PREEMPT_RT' if platform['preempt_rt'] else 'not PREEMPT_RT'}"
            f"), {platform['cpus']} CPUs, isolated: {platform['isolated_cpus'] or 'none'}, "
            f"load {platform['load_average']}",
            highlight=False,
        )
        if budget is not None:
            console.print(f"hold budget: {escape(budget.statement)}", highlight=False)
        console.print(_table(check))
        if check.priority_refused:
            console.print(f"[yellow]priority refused:[/] {escape(check.priority_refused)}")
        console.print(escape(check.verdict()), highlight=False)
    if check.holds is False:
        raise typer.Exit(3)
