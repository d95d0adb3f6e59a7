"""The FRF experiment on the simulator, as on a machine.

A periodic multisine ``r`` (:mod:`~servogantry.frequency.frf.excitation`) is
added at the plant input of a stabilising loop; whole periods are recorded,
the first ``transient_periods`` dropped, the rest averaged
(:mod:`~servogantry.frequency.frf.estimate`). The loop is the controller
asked for, or else :data:`DEFAULT_LOOP`, a low-gain PD (5 Hz, as the
identification's plant experiment) that only keeps the stage where it is.

Friction makes the response depend on the amplitude; two regimes:

- ``"sliding"`` (default): the stage traverses at a constant ``velocity``
  ``v0`` (default :data:`STRIBECK_MULTIPLE` = 20 times the friction's
  Stribeck velocity ``vs``, 1e-3 m/s when the model has none: 0.02 m/s),
  the excitation riding on it. While the velocity keeps its sign and stays
  far above ``vs`` the LuGre force only adds ``sigma2 v``: the stage is
  linear, with ``a1 = (C + sigma2) / M``. The logged velocity is checked
  over the measured periods: a reversal is an error naming the options.
- ``"presliding"``: the stage holds still; the excitation is small enough
  that the bristles never slip: ``|z| < Fc / sigma0 / 10`` on the logged
  deflection (else an error). The friction then acts as a spring ``beta0``
  and a damper ``beta1 + sigma2``. Needs a dynamic model (LuGre, Dahl) and
  an encoder fine against the motion (sub-0.1 µm).

**Period.** ``period`` (default: 0.5 s, raised to a whole number of the
disturbance's sine periods when that is at most 4 s: 1 s for the built-in
1 Hz + 5 Hz disturbance); the disturbance's bins carry no tone. The
record is ``(transient_periods + periods) * period``; the traverse starts
within the first period (30 % of it), the excitation fades in over the
next 20 % (presliding: over the first 30 %). **Amplitude**: the tones are
shaped by the nominal stage's response so the predicted motion peaks at a
third of ``v0`` (sliding) or at
``Fc / sigma0 / 200`` (presliding: its response is amplitude-dependent
well below the slip limit), the excitation itself at most half of
``u_max``; ``amplitude`` [V] scales the same shape to another peak. If the
designed excitation fails the regime's check, a second pass is shaped by
the motion per volt the first one measured (a resonance the nominal model
does not know); a given ``amplitude`` gets no second pass.
**Band**: ``f_min`` to ``f_max`` (default 0.45 of the sample rate:
margins need the loop up to near Nyquist; beyond Nyquist is refused).

A nonlinear loop (ASMC, SMC) is measured the same way: its margins are
those of its measured small-signal response about the operating point.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.controllers import PD, Controller, controller_class
from servogantry.frequency.frf.estimate import estimate_periodic, period_spectra
from servogantry.frequency.frf.excitation import Traverse, shaped_multisine, tone_bins
from servogantry.frequency.frf.result import FrfResult
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import DYNAMIC
from servogantry.models.parameters import Disturbance
from servogantry.simulation import Hold, Scenario, load_scenario, simulate
from servogantry.simulation.results import package_version

__all__ = ["DEFAULT_LOOP", "FrfSettings", "measure_frf", "measure_loop"]

#: The stabilising loop without a controller: a 5 Hz PD with acceleration feed-forward.
DEFAULT_LOOP = PD(bandwidth_hz=5.0)
#: Default traverse velocity in Stribeck velocities; the least allowed.
STRIBECK_MULTIPLE = 20.0
#: Stribeck velocity of a model that has none [m/s].
DEFAULT_VS = 1e-3
#: Period without a disturbance [s]; longest one chosen to fit it [s].
BASE_PERIOD, MAX_PERIOD = 0.5, 4.0
#: Design budgets: velocity swing / v0, |z| / (Fc / sigma0), excitation peak / u_max.
VELOCITY_BUDGET, Z_BUDGET, VOLTAGE_BUDGET = 1 / 3, 1 / 200, 0.5
#: Presliding check: largest |z| allowed, a tenth of Fc / sigma0.
Z_LIMIT = 0.1
#: Sliding check (dynamic friction): least bristle deflection, as a fraction of its
#: sliding value min(Fc, Fs) / sigma0.
SLIDING_Z_FRACTION = 0.9
#: Farthest the traverse may go [m] (the 1 m position limit, with room).
TRAVERSE_LIMIT = 0.9
#: Band edge below which the margins may miss a crossover [fraction of the sample rate].
MARGIN_BAND = 0.45


class FrfSettings(Params):
    """How the FRF is measured (module docstring).

    Parameters
    ----------
    regime : {"sliding", "presliding"}
        Traverse at ``velocity`` (default) or hold still with a small excitation.
    velocity : float, optional
        Traverse velocity ``v0`` [m/s] (sliding); >= 20 ``vs``. Default 20 ``vs``.
    amplitude : float, optional
        Peak of the excitation [V]; in (0, u_max). Default: designed (module docstring).
    period : float, optional
        Excitation period [s] (frequency resolution ``1 / period``), rounded to whole
        samples; in (0, 10].
    periods : int
        Periods averaged; >= 2 (coherence). Default 3.
    transient_periods : int
        Periods dropped first (start, fade-in, settling); >= 1. Default 1.
    f_min : float
        Lowest tone [Hz]; > 0. Default 2 Hz.
    f_max : float, optional
        Highest tone [Hz]; below Nyquist. Default 0.45 / Ts.
    n_tones : int
        Log-spaced tones asked for (distinct bins kept); in [3, 5000]. Default 300.
    disturbance : bool
        Keep the scenario's disturbance (default); False: none.
    """

    regime: Literal["sliding", "presliding"] = "sliding"
    velocity: float | None = Field(None, gt=0, le=10, description="traverse velocity [m/s]")
    amplitude: float | None = Field(None, gt=0, description="excitation peak [V]")
    period: float | None = Field(None, gt=0, le=10, description="excitation period [s]")
    periods: int = Field(3, ge=2, le=200, description="periods averaged")
    transient_periods: int = Field(1, ge=1, le=100, description="periods dropped first")
    f_min: float = Field(2.0, gt=0, description="lowest tone [Hz]")
    f_max: float | None = Field(None, gt=0, description="highest tone [Hz]")
    n_tones: int = Field(300, ge=3, le=5000, description="tones asked for")
    disturbance: bool = True

    @model_validator(mode="after")
    def _band(self) -> FrfSettings:
        if self.f_max is not None and self.f_max <= self.f_min:
            raise ValueError(f"f_max = {self.f_max:g} Hz must be > f_min = {self.f_min:g} Hz")
        return self


def _scenario(scenario) -> Scenario:
    if not isinstance(scenario, Scenario | str | Path):
        raise ParameterError(
            f"scenario: a Scenario, a built-in name or a .yaml file, got {type(scenario).__name__}"
        )
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if sc.is_gantry:
        raise ParameterError(f"scenario {sc.name!r} is an X-Y gantry: the FRF needs one axis")
    return sc


def _controller(sc: Scenario, controller) -> tuple[Controller, str | None]:
    if controller is None:
        return DEFAULT_LOOP, None
    if isinstance(controller, str):
        controller_class(controller, "controller")
        return sc.controller(controller), controller
    if isinstance(controller, Controller):
        return controller, type(controller).name
    raise ParameterError(f"controller: a name or a Controller, got {type(controller).__name__}")


def _period(sc: Scenario, requested: float | None, dist: Disturbance) -> tuple[int, list[str]]:
    """Samples per period, and a warning when the disturbance's sines do not fit it."""
    Ts = sc.Ts
    freqs = [
        f
        for f, a in zip(dist.sine_frequencies, dist.sine_amplitudes, strict=True)
        if f > 0 and a != 0
    ]

    def fits(n: int) -> bool:
        return all(abs(f * n * Ts - round(f * n * Ts)) < 1e-6 for f in freqs)

    if requested is not None:
        n = round(requested / Ts)
        if n < 8:
            raise ParameterError(f"period = {requested:g} s: at least 8 samples of Ts = {Ts:g} s")
    else:
        candidates = [
            round(m * BASE_PERIOD / Ts) for m in range(1, int(MAX_PERIOD / BASE_PERIOD) + 1)
        ]
        n = next((c for c in candidates if fits(c)), candidates[0])
    warn = []
    if not fits(n):
        warn.append(
            f"the disturbance's sines ({', '.join(f'{f:g}' for f in freqs)} Hz) are not periodic "
            f"in the excitation period {n * Ts:g} s: their leakage lowers the coherence; give a "
            "period holding whole cycles of each (period), or measure without (disturbance)"
        )
    return n, warn


def _vs(friction) -> float:
    return float(getattr(friction, "vs", DEFAULT_VS))


def _nominal_response(sc: Scenario, regime: str, f_hz: np.ndarray) -> np.ndarray:
    """Velocity (sliding) or displacement (presliding) per volt of the nominal rigid stage."""
    axis = sc.nominal_axis or sc.axis
    fp = (sc.nominal_friction or sc.friction).to_array()
    s = 2j * np.pi * f_hz
    damping, spring = axis.C + fp[7], axis.K
    if regime == "presliding":
        damping, spring = damping + fp[3], spring + fp[2]
    g = axis.K_F * axis.K_u / (axis.M * s * s + damping * s + spring)
    return g * s if regime == "sliding" else g


def measure_frf(
    scenario: Scenario | str | Path,
    controller: Controller | str | None = None,
    settings: FrfSettings | None = None,
    *,
    progress: Callable[[float], None] | None = None,
    **options,
) -> FrfResult:
    """Measure the plant FRF (and the loop's) on the simulated stage (module docstring).

    Parameters
    ----------
    scenario : Scenario, or a built-in name or YAML file
        The stage (axis, friction, sensor, dynamics, filters, disturbance, Ts);
        its trajectory and duration are replaced by the experiment's.
    controller : Controller or str, optional
        The loop (a name takes the scenario's gains); default :data:`DEFAULT_LOOP`.
    settings : FrfSettings, optional
        The experiment; or give its fields as keyword ``options``.
    progress : callable, optional
        Called with the simulated fraction (0..1).

    Returns
    -------
    FrfResult
        ``P``, ``L``, ``S``, ``T`` (python-control frequency data), the
        coherence, the margins and the context.

    Raises
    ------
    ParameterError
        Bad settings (naming the field), a grid beyond Nyquist, a traverse
        beyond the position limit, a run that stopped, a velocity reversal
        (sliding) or a bristle slip (presliding).
    """
    if settings is not None and options:
        raise ParameterError("give settings or keyword options, not both")
    if isinstance(settings, dict):
        settings = FrfSettings(**settings)
    if settings is not None and not isinstance(settings, FrfSettings):
        raise ParameterError(
            f"settings: an FrfSettings or a mapping of its fields, got {type(settings).__name__}"
        )
    s = settings or FrfSettings(**options)
    sc = _scenario(scenario)
    law, name = _controller(sc, controller)
    Ts = sc.Ts
    nyquist, warn = 0.5 / Ts, []
    f_max = s.f_max if s.f_max is not None else MARGIN_BAND / Ts
    if not f_max < nyquist:
        raise ParameterError(
            f"f_max = {f_max:g} Hz: the grid must stay below the Nyquist frequency "
            f"{nyquist:g} Hz (Ts = {Ts:g} s); lower f_max (--f-max), e.g. to {MARGIN_BAND / Ts:g}"
        )
    if f_max < MARGIN_BAND / Ts * (1 - 1e-9) and name is not None:
        warn.append(
            f"f_max = {f_max:g} Hz is below {MARGIN_BAND} of the sample rate: a "
            "crossover above it is not seen by the margins"
        )
    if s.amplitude is not None and not s.amplitude < sc.axis.u_max:
        raise ParameterError(
            f"amplitude = {s.amplitude:g} V: must be below the amplifier's clip u_max = "
            f"{sc.axis.u_max:g} V (lower --amplitude)"
        )
    friction = sc.friction
    dist = sc.disturbance if s.disturbance else Disturbance.none()
    vs = _vs(sc.nominal_friction or friction)
    sliding = s.regime == "sliding"
    v0 = s.velocity if s.velocity is not None else STRIBECK_MULTIPLE * vs
    if sliding and v0 < STRIBECK_MULTIPLE * vs * (1 - 1e-9):
        raise ParameterError(
            f"velocity = {v0:g} m/s: the sliding regime needs at least {STRIBECK_MULTIPLE:g} "
            f"Stribeck velocities ({STRIBECK_MULTIPLE * vs:g} m/s, vs = {vs:g} m/s); raise "
            "velocity (--velocity)"
        )
    if not sliding and not friction.is_dynamic:
        raise ParameterError(
            f"regime presliding: the friction model {type(friction).__name__} is a static map "
            "with no presliding; use lugre or dahl, or the sliding regime"
        )
    n, period_warn = _period(sc, s.period, dist)
    warn += period_warn
    df = 1.0 / (n * Ts)
    bins = tone_bins(n, Ts, s.f_min, f_max, s.n_tones, tuple(dist.sine_frequencies))
    fp = friction.to_array()
    z_scale = fp[4] / fp[1]  # Fc / sigma0 [m]
    total = (s.transient_periods + s.periods) * n
    start = round(0.3 * n) if sliding else 0
    trajectory = Traverse(velocity=v0, ramp_time=max(start, 1) * Ts) if sliding else Hold()
    if sliding and (end := trajectory.end_position(total * Ts)) > TRAVERSE_LIMIT:
        raise ParameterError(
            f"the traverse ends at {end:.3g} m (velocity {v0:g} m/s over {total * Ts:g} s), "
            f"beyond {TRAVERSE_LIMIT:g} m of the 1 m position limit: lower velocity "
            "(--velocity), periods (--periods) or period (--period)"
        )
    first = s.transient_periods * n
    for t in dist.step_times:
        if first * Ts <= t < total * Ts:
            warn.append(f"a disturbance step at t = {t:g} s falls in the measured periods")
    kw = {
        **sc.simulate_kwargs(),
        "trajectory": trajectory,
        "duration": total * Ts,
        "disturbance": dist,
        "metadata": {"scenario": sc.name, "experiment": "frf"},
    }

    def run(exc):
        r = exc.signal(total, start=start, fade=round((0.2 if sliding else 0.3) * n))
        result = simulate(law, excitation=r, progress=progress, **kw)
        if not result.success:
            raise ParameterError(
                f"the FRF run stopped at t = {result.time[-1]:.4g} s: {result.message}; the "
                "loop does not hold the stage: lower amplitude (--amplitude) or check the "
                "controller"
            )
        return r, result, *_regime(result, first, sliding, v0, z_scale, exc.peak, fp,
                                   sc.axis.u_max)  # fmt: skip

    nominal = _nominal_response(sc, s.regime, bins * df)
    budgets = (
        VELOCITY_BUDGET * v0 if sliding else Z_BUDGET * z_scale,
        VOLTAGE_BUDGET * sc.axis.u_max,
    )
    exc = shaped_multisine(n, Ts, bins, nominal, *budgets, s.amplitude)
    r, result, checks, problem = run(exc)
    if problem is not None and s.amplitude is None:
        # as on a machine: shape a second pass by how the first one moved the stage
        spectra = [
            period_spectra(x, n, s.transient_periods, s.periods).mean(axis=0)[bins]
            for x in (result["velocity" if sliding else "z"], r)
        ]
        moved = spectra[0] / spectra[1]
        response = np.where(np.abs(moved) > np.abs(nominal), moved, nominal)
        exc = shaped_multisine(n, Ts, bins, response, *budgets)
        r, result, checks, problem = run(exc)
        checks["second_pass"] = True
    if problem is not None:
        raise ParameterError(problem)
    est = estimate_periodic(
        result["command"],
        result["measured_position"],
        r,
        n,
        Ts,
        bins,
        s.transient_periods,
        s.periods,
    )
    context = {
        "scenario": sc.name,
        "controller": name,
        "loop": name or "default low-gain PD (5 Hz), stabilising only",
        "regime": s.regime,
        "Ts": Ts,
        "v0": v0 if sliding else 0.0,
        "amplitude": exc.peak,
        "period": n * Ts,
        "periods": s.periods,
        "transient_periods": s.transient_periods,
        "f_min": float(est.frequencies_hz[0]),
        "f_max": float(est.frequencies_hz[-1]),
        "tones": int(bins.size),
        "disturbance": s.disturbance,
        "checks": checks,
        "report_loop": name is not None,
        "package_version": package_version(),
    }
    return FrfResult.build(est, Ts, context, warn)


def _regime(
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
            f"excitation; lower amplitude (--amplitude, now {peak:.3g} V) or check the "
            "controller (a loop that oscillates at the clip has no margins to measure)"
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


def measure_loop(
    scenario: Scenario | str | Path,
    controller: Controller | str,
    settings: FrfSettings | None = None,
    **options,
) -> FrfResult:
    """The loop of ``controller`` on ``scenario``'s stage: :func:`measure_frf` with a
    controller required; ``result.sensitivity_peak_db`` is ``Ms`` [dB] (about a second
    of wall time, a few seconds simulated)."""
    if controller is None:
        raise ParameterError("measure_loop: give the controller whose loop is measured")
    return measure_frf(scenario, controller, settings, **options)
