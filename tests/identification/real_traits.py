"""Synthetic records with the traits of real logs, from a truth model of their own.

The records stand in for measured logs in the tests and benchmarks of the
identification from any motion (inverse dynamics, output-error refinement,
static fits). They do not come from servogantry's simulator: the truth model
is integrated here, with fixed-step RK4 (``integrator="rk4"``, ``substeps``
steps per sample) or, as a reference, with ``scipy.integrate.solve_ivp``
(Radau, one call per sample interval, ``integrator="solve_ivp"``).

The truth (:class:`Truth`) is a rigid mass on a static friction map,

    M dv/dt = F_drive + d(t) - f(v)
    f(v) = s(v) (Fc + (Fs - Fc) exp(-(v/vs)^2)) + viscous v + F0        v >= 0
    f(v) = s(v) (Fc_neg + (Fs_neg - Fc_neg) exp(-(v/vs)^2)) + viscous_neg v + F0   v < 0

with the magnitudes ``Fc_neg``, ``Fs_neg`` > 0 of the negative direction,
``F0`` an offset [N] acting at every speed, and ``s(v) = tanh(v / v_eps)``
the sign, regularised over ``v_eps`` (0.05 mm/s, below every velocity
quantum used here) so that both integrators agree through a reversal and at
rest (where the stage creeps at ``|v| < v_eps``). :meth:`Truth.static_map`
is the closed form with the exact sign, what a fit should find.

Generators, each with a ``seed`` (all noise from ``numpy.random.default_rng(seed)``):

- :func:`rack_sweep`: the rack-and-pinion test rig's kind of log: one
  direction, a drive's velocity loop accelerating the load to ``v_peak``
  and braking it again, the force from a load cell (noise, an optional
  speed-proportional oscillation of the reading), the velocity from the
  drive in whole-rpm steps (0.333 mm/s for 20 mm/rev), no position (it is
  integrated from the velocity, as the reading layer does), no command.
- :func:`gantry_traverses`: a closed-loop axis log: several constant
  speeds, each in both directions, under a drive cascade (position P ->
  velocity P on a low-passed encoder difference -> command with one sample
  of delay, saturated at +-10 V -> force by a gain), encoder quantisation
  and noise, a noisy force reading, optional force pulses on the plant that
  the log does not see.

Each returns :class:`servogantry.identification.ExperimentData` (SI units:
s, m, m/s, V, N) whose ``metadata`` holds ``experiment``, ``generator``,
``seed``, ``settings``, ``true`` (:meth:`Truth.parameters`) and
``identifiable`` (:meth:`Truth.identifiable`: ``F0`` is determined only
together with the Coulomb and static levels); with
``return_states=True`` also the true ``(t, x, v, F_applied)`` samples.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from servogantry.identification import ExperimentData
from servogantry.records import integrate

#: Velocity of 1 rpm of a pinion moving 20 mm per revolution [m/s] (0.333 mm/s).
RPM_STEP = 0.020 / 60.0


@dataclass(frozen=True)
class Truth:
    """The stage: mass [kg] and the static friction map (module docstring), SI units."""

    M: float
    Fc: float
    Fs: float
    vs: float
    viscous: float
    Fc_neg: float
    Fs_neg: float
    viscous_neg: float
    F0: float
    v_eps: float = 5e-5

    def friction(self, v: float) -> float:
        """The regularised map the integrators use [N] (scalar)."""
        s = math.tanh(v / self.v_eps)
        if v >= 0.0:
            return (s * (self.Fc + (self.Fs - self.Fc) * math.exp(-((v / self.vs) ** 2)))
                    + self.viscous * v + self.F0)  # fmt: skip
        return (s * (self.Fc_neg + (self.Fs_neg - self.Fc_neg) * math.exp(-((v / self.vs) ** 2)))
                + self.viscous_neg * v + self.F0)  # fmt: skip

    def static_map(self, v) -> np.ndarray:
        """The closed form with the exact sign [N] (0 m/s gives F0): what a fit should find."""
        v = np.asarray(v, dtype=float)
        g = np.exp(-((v / self.vs) ** 2))
        pos = self.Fc + (self.Fs - self.Fc) * g + self.viscous * v
        neg = -(self.Fc_neg + (self.Fs_neg - self.Fc_neg) * g) + self.viscous_neg * v
        return np.where(v > 0, pos, np.where(v < 0, neg, 0.0)) + self.F0

    def parameters(self) -> dict:
        """The fit's parameter names and true values (``v_eps`` left out)."""
        out = asdict(self)
        out.pop("v_eps")
        return out

    def identifiable(self) -> dict:
        """What a record of both directions determines: the offset only with the levels.

        ``F0`` shifts both branches alike, so (``Fc``, ``Fs``, ``Fc_neg``,
        ``Fs_neg``, ``F0``) + d (1, 1, -1, -1, 1) gives the same map for any d:
        with ``asymmetric`` and ``offset`` a fit can find the sums ``Fc + F0``,
        ``Fs + F0`` and the differences ``Fc_neg - F0``, ``Fs_neg - F0``, not
        ``F0`` itself. One direction (:func:`rack_sweep`) gives the ``+`` ones only.
        """
        return {"M": self.M, "vs": self.vs, "viscous": self.viscous,
                "viscous_neg": self.viscous_neg, "Fc+F0": self.Fc + self.F0,
                "Fs+F0": self.Fs + self.F0, "Fc_neg-F0": self.Fc_neg - self.F0,
                "Fs_neg-F0": self.Fs_neg - self.F0}  # fmt: skip


#: The rack of the public rack-and-pinion record (values of the same size as identified there).
RACK_TRUTH = Truth(M=24.7, Fc=14.0, Fs=25.0, vs=0.035, viscous=57.0,
                   Fc_neg=12.0, Fs_neg=21.0, viscous_neg=50.0, F0=1.5)  # fmt: skip
#: A gantry axis of about 95 kg (carriage, beam, motor parts).
GANTRY_TRUTH = Truth(M=95.0, Fc=20.0, Fs=28.0, vs=0.01, viscous=120.0,
                     Fc_neg=17.0, Fs_neg=24.0, viscous_neg=105.0, F0=3.0)  # fmt: skip


def _advance(truth: Truth, x: float, v: float, force: float, Ts: float, integrator: str,
             substeps: int) -> tuple[float, float]:  # fmt: skip
    """The state after one sample period with the force held [N]."""
    M = truth.M
    if integrator == "rk4":
        h = Ts / substeps
        for _ in range(substeps):
            a1 = (force - truth.friction(v)) / M
            v2 = v + 0.5 * h * a1
            a2 = (force - truth.friction(v2)) / M
            v3 = v + 0.5 * h * a2
            a3 = (force - truth.friction(v3)) / M
            v4 = v + h * a3
            a4 = (force - truth.friction(v4)) / M
            x += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return x, v
    if integrator == "solve_ivp":
        from scipy.integrate import solve_ivp

        def rhs(_t, y):
            return [y[1], (force - truth.friction(y[1])) / M]

        def jac(_t, y):
            dv = 1e-9 * max(1.0, abs(y[1]) / truth.v_eps) * truth.v_eps
            dfdv = (truth.friction(y[1] + dv) - truth.friction(y[1] - dv)) / (2 * dv)
            return [[0.0, 1.0], [0.0, -dfdv / M]]

        sol = solve_ivp(rhs, (0.0, Ts), [x, v], method="Radau", jac=jac, rtol=1e-10, atol=1e-13)
        return float(sol.y[0, -1]), float(sol.y[1, -1])
    raise ValueError(f"integrator {integrator!r}: 'rk4' or 'solve_ivp'")


def _record(t, columns: dict, metadata: dict, source: str, states, return_states: bool):
    data = ExperimentData(time=t, metadata=metadata, source=source, **columns)
    return (data, states) if return_states else data


def rack_sweep(
    seed: int = 0, *, truth: Truth = RACK_TRUTH, fs: float = 2000.0, duration: float = 0.5,
    start: float = 0.045, v_peak: float = 0.6, accel: float = 3.0, velocity_gain: float = 7800.0,
    force_noise: float = 0.5, velocity_step: float = RPM_STEP, ripple: float = 0.0,
    ripple_hz: float = 55.0, integrator: str = "rk4", substeps: int = 10,
    return_states: bool = False,
):  # fmt: skip
    """One accelerating and braking run in one direction, logged like the rack-and-pinion rig.

    Parameters
    ----------
    seed : int
        Seed of the load cell's noise and of the oscillation's phase.
    truth : Truth
        The stage (default :data:`RACK_TRUTH`, 24.7 kg).
    fs : float
        Sample rate [Hz] of the log and of the drive's loop (2 kHz).
    duration : float
        Length of the record [s] (0.5 s).
    start : float
        When the drive starts [s]; before it, the force is 0 and the rack at rest.
    v_peak, accel : float
        The drive's velocity reference [m/s], a triangle: ``+accel`` [m/s^2] from
        ``start`` to ``v_peak``, then ``-accel`` to 0; the drive is disabled
        (force 0) when its speed reads 1 step (or 0.1 mm/s) after the peak, and
        friction stops the rack: one direction only.
    velocity_gain : float
        The drive's velocity loop [N/(m/s)] on its quantised speed, with the
        reference's acceleration fed forward with the true mass (bandwidth
        about 50 Hz at 24.7 kg).
    force_noise : float
        Load cell noise, rms [N], white.
    velocity_step : float
        The drive's speed resolution [m/s] (default 1 rpm at 20 mm/rev = 0.333 mm/s);
        the logged velocity is rounded to it. 0: not quantised.
    ripple : float
        Amplitude of an oscillation of the force *reading* per unit speed
        [N/(m/s)] (0: none; about 60 on the rig, where it is a 50-70 Hz
        resonance of 20 N rms at 0.5 m/s).
    ripple_hz : float
        Its frequency [Hz].
    integrator, substeps :
        ``"rk4"`` with ``substeps`` steps per sample, or ``"solve_ivp"`` (Radau).
    return_states : bool
        Also return the true samples ``{"t", "x", "v", "force"}`` (force as applied).

    Returns
    -------
    ExperimentData
        ``time``, ``velocity`` (quantised), ``force`` (load cell), ``position``
        (trapezoidal integral of the logged velocity; ``metadata["derived"]``),
        ``command`` None.
    """
    rng = np.random.default_rng(seed)
    Ts = 1.0 / fs
    n = int(round(duration * fs))
    t = np.arange(n) * Ts
    t_peak = start + v_peak / accel
    t_stop = t_peak + v_peak / accel
    a_ref = np.where((t >= start) & (t < t_peak), accel, 0.0)
    a_ref = np.where((t >= t_peak) & (t < t_stop), -accel, a_ref)
    v_ref = np.clip(np.where(t < t_peak, accel * (t - start), v_peak - accel * (t - t_peak)),
                    0.0, None)  # fmt: skip
    x = v = 0.0
    xs, vs_, fs_ = np.empty(n), np.empty(n), np.empty(n)
    v_log = np.empty(n)
    stopped = False
    for k in range(n):
        v_meas = velocity_step * round(v / velocity_step) if velocity_step > 0 else v
        # the drive's enable: off before the move, and once it has braked to its lowest speed
        stopped = stopped or (t[k] > t_peak and v_meas <= max(velocity_step, 1e-4))
        on = start <= t[k] < t_stop and not stopped
        force = truth.M * a_ref[k] + velocity_gain * (v_ref[k] - v_meas) if on else 0.0
        xs[k], vs_[k], fs_[k], v_log[k] = x, v, force, v_meas
        x, v = _advance(truth, x, v, force, Ts, integrator, substeps)
    phase = rng.uniform(0.0, 2 * np.pi)
    f_log = fs_ + force_noise * rng.standard_normal(n)
    f_log += ripple * np.abs(vs_) * np.sin(2 * np.pi * ripple_hz * t + phase)
    position, how = integrate(t, v_log)
    settings = {"fs": fs, "duration": duration, "start": start, "v_peak": v_peak, "accel": accel,
                "velocity_gain": velocity_gain, "force_noise": force_noise,
                "velocity_step": velocity_step, "ripple": ripple, "ripple_hz": ripple_hz,
                "integrator": integrator, "substeps": substeps}  # fmt: skip
    meta = {"experiment": "inverse", "generator": "rack_sweep", "seed": seed,
            "settings": settings, "true": truth.parameters()}  # fmt: skip
    meta["identifiable"] = truth.identifiable()
    meta["derived"] = {"position": how}
    cols = {"position": position, "command": None, "velocity": v_log, "force": f_log}
    states = {"t": t, "x": xs, "v": vs_, "force": fs_}
    return _record(t, cols, meta, f"rack_sweep(seed={seed})", states, return_states)


def traverse_reference(speeds, plateau: float, accel: float, dwell: float, duration: float,
                       fs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Position [m], velocity [m/s] and time [s] of the traverses, repeated to ``duration``.

    Each speed ``s`` of ``speeds`` [m/s]: accelerate at ``accel`` [m/s^2] to
    ``+s``, hold it ``plateau`` [s], brake, rest ``dwell`` [s]; the same at
    ``-s`` back to the start. The cycle repeats until ``duration`` [s].
    """
    Ts = 1.0 / fs
    pieces = []  # (velocity at the end, length [s]) of piecewise-linear velocity
    for s in speeds:
        for sign in (1.0, -1.0):
            ramp = s / accel
            pieces += [(sign * s, ramp), (sign * s, plateau), (0.0, ramp), (0.0, dwell)]
    knots_t, knots_v = [0.0], [0.0]
    while knots_t[-1] < duration:
        for v_end, length in pieces:
            knots_t.append(knots_t[-1] + length)
            knots_v.append(v_end)
    n = int(round(duration * fs))
    t = np.arange(n) * Ts
    v = np.interp(t, knots_t, knots_v)
    x, _ = integrate(t, v)
    return t, x, v


def gantry_traverses(
    seed: int = 0, *, truth: Truth = GANTRY_TRUTH, fs: float = 1000.0, duration: float = 60.0,
    speeds=(0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4), plateau: float = 1.5, accel: float = 2.0,
    dwell: float = 0.2, position_gain: float = 40.0, velocity_gain: float = 300.0,
    velocity_filter_hz: float = 200.0, force_gain: float = 60.0, u_max: float = 10.0,
    resolution: float = 1e-6, position_noise: float = 2e-7, force_noise: float = 0.5,
    pulses: int = 0, pulse_force: float = 80.0, pulse_width: float = 0.005,
    integrator: str = "rk4", substeps: int = 4, return_states: bool = False,
):  # fmt: skip
    """Traverses at constant speeds in both directions under a drive cascade, logged at ``fs``.

    Parameters
    ----------
    seed : int
        Seed of the encoder and force noise and of the pulse instants.
    truth : Truth
        The stage (default :data:`GANTRY_TRUTH`, 95 kg, asymmetric, F0 = 3 N).
    fs : float
        Sample rate of the drive and of the log [Hz] (1 kHz).
    duration : float
        Length [s] (60 s: one cycle of the seven default speeds takes 25.4 s, then it repeats).
    speeds, plateau, accel, dwell :
        The reference (:func:`traverse_reference`): speeds [m/s], time at each [s],
        acceleration [m/s^2], rest between moves [s].
    position_gain : float
        Position loop P [1/s]: velocity command = reference velocity +
        ``position_gain`` x position error.
    velocity_gain : float
        Velocity loop P [V/(m/s)] on the filtered velocity.
    velocity_filter_hz : float
        First-order low-pass of the encoder's backward difference [Hz].
    force_gain : float
        Command to force [N/V] (amplifier and motor, K_F K_u).
    u_max : float
        Command saturation [V] (+-10 V).
    resolution, position_noise : float
        Encoder quantum [m] and rms noise added before it [m].
    force_noise : float
        Noise of the force reading [N rms] (the drive's current measurement).
    pulses, pulse_force, pulse_width :
        Number of force pulses [N] of ``pulse_width`` [s] on the plant at seeded
        random instants, of random sign; not in the logged force (a cable snag,
        a knock). Their instants are in ``metadata["pulses"]``.
    integrator, substeps :
        ``"rk4"`` with ``substeps`` steps per sample, or ``"solve_ivp"`` (Radau).
    return_states : bool
        Also return the true samples ``{"t", "x", "v", "force"}`` (applied force).

    Returns
    -------
    ExperimentData
        ``position`` (encoder), ``command`` [V] as held by the amplifier (the
        value computed one sample earlier), ``force`` = ``force_gain`` x command
        + noise [N], ``velocity`` None.
    """
    rng = np.random.default_rng(seed)
    Ts = 1.0 / fs
    t, x_ref, v_ref = traverse_reference(speeds, plateau, accel, dwell, duration, fs)
    n = t.size
    noise = position_noise * rng.standard_normal(n)
    disturbance = np.zeros(n)
    starts = np.sort(rng.uniform(1.0, max(duration - 1.0, 1.0), pulses)) if pulses else []
    width = max(1, int(round(pulse_width * fs)))
    for t0 in starts:
        k = int(t0 * fs)
        disturbance[k : k + width] = pulse_force * rng.choice((-1.0, 1.0))
    alpha = 1.0 - math.exp(-2 * math.pi * velocity_filter_hz * Ts)
    x = v = v_f = y_prev = u_held = 0.0
    ys, us = np.empty(n), np.empty(n)
    xs, vs_, fs_ = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        y = resolution * round((x + noise[k]) / resolution) if resolution > 0 else x + noise[k]
        if k:
            v_f += alpha * ((y - y_prev) / Ts - v_f)
        y_prev = y
        v_cmd = v_ref[k] + position_gain * (x_ref[k] - y)
        u_new = min(max(velocity_gain * (v_cmd - v_f), -u_max), u_max)
        force = force_gain * u_held  # held: computed one sample earlier
        ys[k], us[k], xs[k], vs_[k], fs_[k] = y, u_held, x, v, force
        x, v = _advance(truth, x, v, force + disturbance[k], Ts, integrator, substeps)
        u_held = u_new
    f_log = force_gain * us + force_noise * rng.standard_normal(n)
    settings = {"fs": fs, "duration": duration, "speeds": list(speeds), "plateau": plateau,
                "accel": accel, "dwell": dwell, "position_gain": position_gain,
                "velocity_gain": velocity_gain, "velocity_filter_hz": velocity_filter_hz,
                "force_gain": force_gain, "u_max": u_max, "resolution": resolution,
                "position_noise": position_noise, "force_noise": force_noise,
                "pulses": pulses, "pulse_force": pulse_force, "pulse_width": pulse_width,
                "integrator": integrator, "substeps": substeps}  # fmt: skip
    meta = {"experiment": "inverse", "generator": "gantry_traverses", "seed": seed,
            "settings": settings, "true": truth.parameters(),
            "identifiable": truth.identifiable(), "pulses": [float(s) for s in starts]}  # fmt: skip
    cols = {"position": ys, "command": us, "velocity": None, "force": f_log}
    states = {"t": t, "x": xs, "v": vs_, "force": fs_}
    return _record(t, cols, meta, f"gantry_traverses(seed={seed})", states, return_states)
