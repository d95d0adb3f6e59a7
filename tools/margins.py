"""Measured margins of the built-in scenarios' controllers, both protocols.

For each built-in single-axis scenario and controller, the loop is measured
with the frequency-response experiment (``servogantry.frequency.frf.measure_loop``,
sliding regime) and its sensitivity peak Ms, gain and phase margins and
crossover printed as a Markdown table (docs/comparison.md measures its own
when the site is built). A loop the experiment cannot measure (it does not
hold the traverse, or its command sits at the clip: unstable or
limit-cycling) is reported as such.

    python tools/margins.py [--scenarios sine,flexible] [--controllers pid,asmc]
"""

from __future__ import annotations

import argparse

from servogantry.comparison.run import protocol_controller
from servogantry.frequency.frf import measure_loop
from servogantry.models.base import ParameterError
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

PROTOCOLS = {"bandwidth": "1 (equal bandwidth)", "activity": "2 (equal activity)"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    single = [n for n, s in BUILTIN_SCENARIOS.items() if not s.is_gantry]
    parser.add_argument("--scenarios", default=",".join(single))
    parser.add_argument("--controllers", default=None, help="default: each scenario's")
    args = parser.parse_args()
    print("| scenario | protocol | controller | Ms [dB] | gain margin [dB] | phase margin [deg] "
          "| crossover [Hz] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name in args.scenarios.split(","):
        scenario = BUILTIN_SCENARIOS[name]
        names = args.controllers.split(",") if args.controllers else scenario.controllers
        for protocol, label in PROTOCOLS.items():
            for controller in names:
                try:
                    ctrl = protocol_controller(scenario, controller, protocol)
                    r = measure_loop(scenario, ctrl)
                    m = r.margins
                    cells = (f"{r.sensitivity_peak_db:.2f}", f"{m.gain_margin_db:.2f}",
                             f"{m.phase_margin_deg:.1f}", f"{m.crossover_hz:.0f}")  # fmt: skip
                except (ParameterError, KeyError) as err:
                    text = str(err).splitlines()[-1]
                    unstable = "reversed" in text or "clip" in text or "sliding regime" in text
                    reason = "no loop to measure (" if unstable else ""
                    cells = (f"{reason}{text[:60]}{')' if reason else ''}", "", "", "")
                print(f"| {name} | {label} | {controller} | " + " | ".join(cells) + " |",
                      flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
