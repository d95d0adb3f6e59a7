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
  Stribeck velocity ``vs``, 1e-3 m/s when the model has none: 0.02 m/s,
  raised to the least velocity that moves a whole number of encoder steps
  plus ``1 / periods`` per period, so that the quantisation error changes
  from period to period: :mod:`~servogantry.frequency.frf.quantisation`;
  when the loop's tracking makes the stage travel otherwise, one more run
  at a velocity retargeted from the measured travel), the excitation
  riding on it. While the velocity keeps its sign and stays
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

**An unstable loop** (:mod:`~servogantry.frequency.frf.stability`: the
command oscillates on its own, at the clip or not) is not an error: the
result says so (``stable`` False, the oscillation, the nearest mode of the
scenario's ``dynamics`` and the remedy in the first warning), its margins
are not given (``Ms`` infinite), and the regime's checks, which such a loop
fails too, are not raised. The regime's checks and a run that stops remain
errors otherwise. The result also flags the lines the encoder's
quantisation limits, and warns of a fragile loop (``Ms`` above 6 dB, a gain
margin within 6 dB).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.controllers import PD, Controller, controller_class
from servogantry.frequency.frf.checks import regime_check
from servogantry.frequency.frf.estimate import estimate_periodic, period_spectra
from servogantry.frequency.frf.excitation import Traverse, shaped_multisine, tone_bins
from servogantry.frequency.frf.quantisation import (
    dither_factor,
    dithering_velocity,
    quantisation_floor,
)
from servogantry.frequency.frf.result import FrfResult
from servogantry.frequency.frf.stability import (
    detect_oscillation,
    instability_warning,
    plant_modes,
)
from servogantry.models.base import ParameterError, Params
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
        Traverse velocity ``v0`` [m/s] (sliding); >= 20 ``vs``. Default 20 ``vs``, raised
        to a whole number of encoder steps plus ``1 / periods`` per period (module
        docstring).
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
    # sliding: the positive traverse's sigma2; presliding through v = 0: the mean of the
    # two directions' (frequency.linear_plant)
    viscous = fp[7] if regime == "sliding" else 0.5 * (fp[7] + fp[11])
    damping, spring = axis.C + viscous, axis.K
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
        (sliding) or a bristle slip (presliding) of a stable loop. An
        unstable loop is no error: ``result.stable`` is False (module docstring).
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
    n, period_warn = _period(sc, s.period, dist)
    warn += period_warn
    v_min, sensor = STRIBECK_MULTIPLE * vs, sc.sensor
    v0 = s.velocity or dithering_velocity(v_min, sensor.resolution, n * Ts, s.periods)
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
        "duration": total * Ts,
        "disturbance": dist,
        "metadata": {"scenario": sc.name, "experiment": "frf"},
    }

    def run(exc, v0=v0):
        r = exc.signal(total, start=start, fade=round((0.2 if sliding else 0.3) * n))
        moving = Traverse(velocity=v0, ramp_time=max(start, 1) * Ts) if sliding else Hold()
        result = simulate(law, excitation=r, progress=progress, **{**kw, "trajectory": moving})
        if not result.success:
            raise ParameterError(
                f"the FRF run stopped at t = {result.time[-1]:.4g} s: {result.message}; the "
                "loop does not hold the stage: lower amplitude (--amplitude) or check the "
                "controller"
            )
        osc = detect_oscillation(result["command"], n, s.transient_periods, s.periods, Ts,
                                 disturbance_hz=tuple(dist.sine_frequencies),
                                 u_max=sc.axis.u_max)  # fmt: skip
        return r, result, osc, *regime_check(result, first, sliding, v0, z_scale, exc.peak,
                                             fp, sc.axis.u_max)  # fmt: skip

    nominal = _nominal_response(sc, s.regime, bins * df)
    budgets = (
        VELOCITY_BUDGET * v0 if sliding else Z_BUDGET * z_scale,
        VOLTAGE_BUDGET * sc.axis.u_max,
    )
    exc = shaped_multisine(n, Ts, bins, nominal, *budgets, s.amplitude)
    r, result, osc, checks, problem = run(exc)
    if problem is not None and s.amplitude is None and not osc.unstable:
        # as on a machine: shape a second pass by how the first one moved the stage
        spectra = [
            period_spectra(x, n, s.transient_periods, s.periods).mean(axis=0)[bins]
            for x in (result["velocity" if sliding else "z"], r)
        ]
        moved = spectra[0] / spectra[1]
        response = np.where(np.abs(moved) > np.abs(nominal), moved, nominal)
        exc = shaped_multisine(n, Ts, bins, response, *budgets)
        r, result, osc, checks, problem = run(exc)
        checks["second_pass"] = True
    if sliding and s.velocity is None and problem is None and not osc.unstable:
        # the loop's tracking sets the travel: retarget it to whole steps + 1 / periods
        factor = dither_factor(result["measured_position"], n, s.transient_periods,
                               s.periods, sensor.resolution)  # fmt: skip
        if factor is not None:
            v0 *= factor
            r, result, osc, checks, problem = run(exc, v0)
            checks["dither_pass"] = True
    if osc.unstable:  # the regime's checks fail too: the oscillation is the cause
        notches = tuple(
            f.frequency_hz for f in sc.command_filters if getattr(f, "kind", "") == "notch"
        )
        warn.insert(0, instability_warning(osc, modes=plant_modes(sc.dynamics),
                                           notches_hz=notches, controller=name))  # fmt: skip
    elif problem is not None:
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
    quant = None
    if sensor.resolution > 0:
        quant = quantisation_floor(result["measured_position"], n, s.transient_periods,
                                   s.periods, sensor.resolution, sensor.noise_rms)  # fmt: skip
    return FrfResult.build(est, Ts, context, warn, oscillation=osc, quantisation=quant)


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
