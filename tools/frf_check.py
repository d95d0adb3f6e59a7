"""Print the measured FRF figures that tests/frequency and tests/controllers assert.

The sliding-regime FRF of the rigid ``sine`` stage against the analytic
``b / (-w^2 + j w a1 + a2)`` (zero-order hold, encoder delay), the presliding
FRF against the linearised friction spring, the ``flexible`` stage's
resonance and (motor encoder) anti-resonance, and a 400 Hz notch's measured
attenuation of the ``sine`` PID's loop: the numbers behind the tests'
pass/fail, for the record.

    python tools/frf_check.py
"""

from __future__ import annotations

import control
import numpy as np

from servogantry.controllers import PID, Notch
from servogantry.frequency.frf import measure_frf, measure_loop
from servogantry.simulation import BUILTIN_SCENARIOS


def zoh(num, den, f_hz, Ts, delay=0):
    """The continuous ``num / den`` held and sampled, times ``z^-delay``, at ``f_hz``."""
    z = np.exp(2j * np.pi * f_hz * Ts)
    return control.c2d(control.tf([num], den), Ts, "zoh")(z) * z ** (-delay)


def worst(result, reference, band):
    """Largest |dB| and |degree| deviation and the lowest coherence in ``band`` [Hz]."""
    f = result.frequencies_hz
    sel = (f >= band[0]) & (f <= band[1])
    ratio = result.plant[sel] / reference[sel]
    return (np.abs(20 * np.log10(np.abs(ratio))).max(),
            np.abs(np.degrees(np.angle(ratio))).max(), result.coherence[sel].min())  # fmt: skip


def extremum_hz(f, level_db, band, lowest=False):
    """Extremum of ``level_db`` in ``band``, a parabola through it in log frequency."""
    idx = np.flatnonzero((f > band[0]) & (f < band[1]))
    i = idx[np.argmin(level_db[idx]) if lowest else np.argmax(level_db[idx])]
    c2, c1, _ = np.polyfit(np.log(f[i - 1 : i + 2]), level_db[i - 1 : i + 2], 2)
    return float(np.exp(-c1 / (2 * c2)))


def main() -> None:
    sine = BUILTIN_SCENARIOS["sine"]
    a, fr = sine.axis, sine.friction
    res = measure_frf(sine)
    ref = zoh(a.K_F * a.K_u, [a.M, a.C + fr.sigma2, a.K], res.frequencies_hz, sine.Ts)
    mag, ph, coh = worst(res, ref, (20, 500))
    print(f"sliding FRF of sine, 20-500 Hz: {mag:.3f} dB, {ph:.2f} deg, coherence >= {coh:.5f}"
          f" (grid to {res.frequencies_hz[-1]:.0f} Hz)")  # fmt: skip
    ideal = sine.replace(sensor=sine.sensor.replace(resolution=0.0))
    res = measure_frf(ideal, regime="presliding", disturbance=False)
    den = [a.M, a.C + fr.beta1 + fr.sigma2, a.K + fr.beta0]
    mag, _, _ = worst(res, zoh(a.K_F * a.K_u, den, res.frequencies_hz, sine.Ts), (5, 200))
    print(
        f"presliding FRF, 5-200 Hz: {mag:.3f} dB; max |z| "
        f"{res.context['checks']['max_abs_z']:.3g} m (limit {fr.Fc / fr.sigma0 / 10:.3g} m)"
    )
    flexible = BUILTIN_SCENARIOS["flexible"]
    for encoder in ("load", "motor"):
        stage = flexible.dynamics.two_mass.replace(encoder=encoder)
        res = measure_frf(flexible.replace(dynamics=flexible.dynamics.replace(two_mass=stage)))
        f = res.frequencies_hz
        level = 20 * np.log10(np.abs(res.plant) * (2 * np.pi * f) ** 2)
        if encoder == "load":
            phase = np.degrees(np.unwrap(np.angle(res.plant)))
            drop = phase[np.argmin(np.abs(f - 150))] - phase[np.argmin(np.abs(f - 600))]
            print(
                f"flexible, load encoder: resonance {extremum_hz(f, level, (150, 600)):.1f} Hz "
                f"(model {stage.resonance_hz:.1f}), phase 150 -> 600 Hz falls {drop:.0f} deg"
            )
        else:
            dip = extremum_hz(f, level, (150, 290), lowest=True)
            print(
                f"flexible, motor encoder: anti-resonance {dip:.1f} Hz "
                f"(model {stage.antiresonance_hz:.1f})"
            )
    plain = measure_loop(sine, PID())
    notched = measure_loop(sine.replace(command_filters=(Notch(frequency_hz=400.0),)), PID())
    i = int(np.argmin(np.abs(plain.frequencies_hz - 400.0)))
    drop = 20 * np.log10(np.abs(plain.open_loop[i]) / np.abs(notched.open_loop[i]))
    print(
        f"a 400 Hz notch (width 0.2, -40 dB) on sine's PID: |L| at "
        f"{plain.frequencies_hz[i]:.0f} Hz falls by {drop:.1f} dB (measured)"
    )


if __name__ == "__main__":
    main()
