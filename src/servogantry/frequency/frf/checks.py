"""Whether the friction regime held over the measured periods of an FRF run.

:func:`regime_check` looks at the logged run after the transient periods:
the applied command stays off the clip (the loop is then linear in the
excitation); sliding: the bristle deflection of the mass that carries the
friction stays near its sliding value (dynamic models) or the velocity keeps
its sign (static maps); presliding: the bristles never slip. Each failure is
an error naming the options to change.
"""

from __future__ import annotations

import numpy as np

from servogantry.models.friction import DYNAMIC

__all__ = ["SLIDING_Z_FRACTION", "Z_LIMIT", "regime_check"]

#: Presliding check: largest |z| allowed, a tenth of Fc / sigma0.
Z_LIMIT = 0.1
#: Sliding check (dynamic friction): least bristle deflection, as a fraction of its
#: sliding value min(Fc, Fs) / sigma0.
SLIDING_Z_FRACTION = 0.9


def regime_check(
    result, first: int, sliding: bool, v0: float, z_scale: float, peak: float, fp, u_max: float
) -> tuple[dict, str | None]:
    """Whether the regime held over the measured periods: (checks, None) or (checks,
    the error naming the options). The applied command must stay off the clip (the
    loop is then linear in the excitation). Sliding: with a dynamic friction model
    the bristle deflection ``z`` of the mass that carries the friction (the motor
    of a two-mass stage, which the logged encoder-point velocity does not show)
    stays at least :data:`SLIDING_Z_FRACTION` of its sliding value ``min(Fc, Fs) /
    sigma0`` (a reversal, or a slow-down to the Stribeck range, pulls it down);
    with a static model the logged velocity keeps its sign."""
    t = result.time[first:]
    u = np.abs(result["command"][first:])
    clipped = float(np.mean(u >= u_max * (1 - 1e-12)))
    if clipped > 0:
        return {"clipped_fraction": clipped}, (
            f"the applied command reached the clip u_max = {u_max:g} V in "
            f"{100 * clipped:.3g} % of the measured samples: the loop is not linear in the "
            f"excitation (it does not oscillate on its own: the excitation drives it there); "
            f"lower amplitude (--amplitude, now {peak:.3g} V)"
        )
    if sliding:
        v = result["velocity"][first:]
        i = int(np.argmin(v))
        checks = {"min_velocity": float(v[i]), "max_velocity": float(np.max(v))}
        if fp[0] == DYNAMIC:
            z = result["z"][first:]
            j = int(np.argmin(z))
            z_slide = min(fp[4], fp[5]) / fp[1]
            checks |= {"min_z": float(z[j]), "sliding_z": float(z_slide)}
            if z[j] >= SLIDING_Z_FRACTION * z_slide:
                return checks, None
            return checks, (
                f"the friction left the sliding regime in the measured periods (bristle "
                f"deflection z = {z[j]:.3g} m at t = {t[j]:.4g} s, below "
                f"{SLIDING_Z_FRACTION:g} of its sliding value {z_slide:.3g} m: the mass that "
                f"carries the friction slowed to the Stribeck range or reversed; traverse "
                f"{v0:g} m/s); lower amplitude (--amplitude, now {peak:.3g} V) or raise "
                "velocity (--velocity)"
            )
        if v[i] > 0:
            return checks, None
        return checks, (
            f"the velocity reversed in the measured periods (v = {v[i]:.3g} m/s at t = "
            f"{t[i]:.4g} s, traverse {v0:g} m/s): the sliding regime needs it to keep its "
            f"sign; lower amplitude (--amplitude, now {peak:.3g} V) or raise velocity "
            "(--velocity)"
        )
    z = np.abs(result["z"][first:])
    i = int(np.argmax(z))
    checks = {"max_abs_z": float(z[i]), "z_limit": float(Z_LIMIT * z_scale)}
    if z[i] < Z_LIMIT * z_scale:
        return checks, None
    return checks, (
        f"the bristles slipped in the measured periods: |z| = {z[i]:.3g} m at t = "
        f"{t[i]:.4g} s, the presliding regime needs |z| < Fc/sigma0/10 = "
        f"{Z_LIMIT * z_scale:.3g} m; lower amplitude (--amplitude, now {peak:.3g} V), or "
        "measure without the disturbance (--no-disturbance) if it moves the stage"
    )
