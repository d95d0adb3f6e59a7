"""The evidence for the default integrator: RK4 x 10 (the anchor's scheme) against
Dormand-Prince 5 x 1 on the reference cases, each against a reference tighter than both.

    python benchmarks/integrator_default.py [--duration 0.6]

The references integrate eqs. (1), (4)-(6) with ``scipy.integrate.solve_ivp(DOP853,
rtol=1e-13)`` restarted at every sample instant, so the force's kinks at the samples
(the held command, the linear open-loop force) are taken exactly:

- ``open_loop_sine_force``: F = 2 sin(2 pi 0.5 t) N sampled and held linear between
  the samples, no disturbance, 2 s (the stage breaks away and slides);
- ``open_loop_disturbance``: zero force, the default disturbance, 2 s (presliding, many
  velocity reversals);
- ``closed_loop_pid``, ``closed_loop_asmc``: the sine scenario's loop with an ideal
  encoder (no quantiser, no noise) and the default disturbance for ``--duration``; the
  reference runs the same compiled controller (``ControllerRuntime``) on its own states.

Prints one JSON line per case and scheme: the largest position error over the position
range, and in metres.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from scipy.integrate import solve_ivp

import servogantry as sg
from servogantry.controllers import ASMC, PID, ControlContext
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine.integrator import Integrator

TS = 1e-4
SCHEMES = {
    "rk4x10": Integrator(method="rk4", substeps=10),
    "dp5x1": Integrator(method="dp5", substeps=1),
}
ATOL = [1e-16, 1e-14, 1e-18]  # [y, y', z]: below rtol x each state's magnitude


def lugre_rhs(axis: Axis, friction: sg.LuGre, force, disturbance: Disturbance):
    """Eqs. (1), (4)-(6), state [y, y', z]; ``force(t)`` [N]; the disturbance's sines."""
    terms = list(zip(disturbance.sine_amplitudes, disturbance.sine_frequencies, strict=True))

    def rhs(t, x):
        y, v, z = x
        g = friction.Fc + (friction.Fs - friction.Fc) * math.exp(-((v / friction.vs) ** 2))
        zdot = v - friction.sigma0 * abs(v) / g * z
        friction_force = friction.beta0 * z + friction.beta1 * zdot + friction.sigma2 * v
        d = sum(a * math.sin(2.0 * math.pi * f * t) for a, f in terms)
        return [v, (force(t) - axis.C * v - axis.K * y - friction_force + d) / axis.M, zdot]

    return rhs


def per_sample(rhs, t: np.ndarray, x0: np.ndarray, before_sample=None) -> np.ndarray:
    """Positions at ``t`` (``before_sample(k, x)`` runs at each sample instant first)."""
    x, out = np.array(x0, dtype=float), np.empty(t.size)
    for k in range(t.size):
        out[k] = x[0]
        if before_sample is not None:
            before_sample(k, x)
        if k + 1 < t.size:
            sol = solve_ivp(rhs, (t[k], t[k + 1]), x, method="DOP853", rtol=1e-13, atol=ATOL)
            x = sol.y[:, -1]
    return out


def report(case: str, reference: np.ndarray, positions: dict[str, np.ndarray]) -> None:
    span = float(np.ptp(reference))
    for scheme, position in positions.items():
        err = float(np.max(np.abs(position - reference)))
        print(json.dumps({"case": case, "scheme": scheme, "max_dx_relative": err / span,
                          "max_dx_m": err, "range_m": span}))  # fmt: skip


def open_loop_cases() -> None:
    axis, friction = Axis(), sg.LuGre()
    t = np.arange(round(2.0 / TS)) * TS
    grid = np.append(t, t[-1] + TS)
    f_samples = 2.0 * np.sin(2.0 * np.pi * 0.5 * grid)
    cases = {
        "open_loop_sine_force": (f_samples, Disturbance.none()),
        "open_loop_disturbance": (np.zeros(grid.size), Disturbance()),
    }
    for case, (forces, disturbance) in cases.items():

        def force(s, forces=forces):  # linear between the samples, as the engine holds it
            k = min(int(s / TS), grid.size - 2)
            return forces[k] + (forces[k + 1] - forces[k]) * (s - grid[k]) / TS

        reference = per_sample(lugre_rhs(axis, friction, force, disturbance), t, np.zeros(3))
        positions = {
            name: sg.simulate(open_loop_force=(grid, forces), duration=2.0, Ts=TS, axis=axis,
                              friction=friction, disturbance=disturbance,
                              integrator=scheme)["position"]
            for name, scheme in SCHEMES.items()
        }  # fmt: skip
        report(case, reference, positions)


def closed_loop_cases(duration: float) -> None:
    axis, friction, disturbance = Axis(), sg.LuGre(), Disturbance()
    trajectory = sg.Sine()
    t = np.arange(round(duration / TS)) * TS
    reference_signal = trajectory.sample(t)
    for controller in (PID(), ASMC()):
        compiled = controller.compile(ControlContext(Ts=TS, axis=axis, friction=friction))
        runtime = compiled.runtime()
        held = [0.0]

        def command(k, x, runtime=runtime, held=held):
            u = runtime.step(x[0], t[k], reference_signal[k], v_true=x[1])
            held[0] = axis.K_F * axis.K_u * min(max(u, -axis.u_max), axis.u_max)

        rhs = lugre_rhs(axis, friction, lambda s, held=held: held[0], disturbance)
        reference = per_sample(rhs, t, np.zeros(3), command)
        positions = {
            name: sg.simulate(compiled, duration=duration, Ts=TS, axis=axis, friction=friction,
                              sensor=Sensor(resolution=0.0), disturbance=disturbance,
                              integrator=scheme, trajectory=trajectory)["position"]
            for name, scheme in SCHEMES.items()
        }  # fmt: skip
        report(f"closed_loop_{controller.name}", reference, positions)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.6, help="closed-loop cases [s]")
    args = parser.parse_args(argv)
    open_loop_cases()
    closed_loop_cases(args.duration)


if __name__ == "__main__":
    main()
