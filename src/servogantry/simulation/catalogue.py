"""The built-in scenarios at a glance, known without building them.

Each entry is the scenario's name, simulated time [s] and one-line
description: :mod:`~servogantry.simulation.scenario` builds every built-in
scenario from its entry here, and the command line lists them (``servogantry
scenarios``, the help texts) without importing the simulator.
"""

from __future__ import annotations

from typing import NamedTuple


class Listing(NamedTuple):
    """A built-in scenario's name, duration [s] and description."""

    name: str
    duration: float
    description: str


#: The built-in scenarios, by name, in the order they are listed.
BUILTIN_LISTING: dict[str, Listing] = {
    entry.name: entry
    for entry in (
        Listing("sine", 10.0, "the paper's tracking task: 1 mm, 0.5 Hz sine, 10 s"),
        Listing("slow-sine", 5.0, "presliding / low speed: 10 µm, 1 Hz sine, 5 s"),
        Listing("point-to-point", 2.0, "jerk-limited 0 -> 10 mm -> 0 (ruckig), 2 s"),
        Listing(
            "mismatch",
            10.0,
            "sine with true beta0 +50 %, beta1 -50 %, Fc +50 %, Fs +50 %, M +20 % "
            "from the controllers' nominal model",
        ),
        Listing(
            "flexible",
            10.0,
            "sine on a two-mass stage: 0.8 kg motor, 0.2 kg load, 300 Hz mode "
            "(damping ratio 0.02), encoder on the load",
        ),
        Listing(
            "flexible-notch",
            10.0,
            "flexible with a 300 Hz notch (width 0.3, -40 dB) on every command",
        ),
        Listing("circle", 4.0, "XY contouring: radius 2 mm at 0.5 Hz on the gantry, 4 s"),
    )
}
