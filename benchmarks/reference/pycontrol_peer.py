"""servogantry's reference loop assembled the way python-control users do it.

Usage (needs python-control >= 0.10: ``pip install ".[bench]"``)::

    python benchmarks/reference/pycontrol_peer.py discrete pid|asmc [T=seconds] [name=value ...]

Mode ``discrete`` (the one the benchmarks run): python-control 0.10 cannot
interconnect a continuous plant with a discrete controller (an
interconnected system has one timebase), so the plant is discretised by
hand. The plant is a discrete ``control.nlsys`` (``dt = Ts``) whose update
is the sampled-data map ``x(t_k) -> x(t_k + Ts)`` (classic RK4, ``nsub`` = 10
sub-steps, command held, disturbance at the stage times); the controller
(encoder, velocity filter, PID or ASMC) is a second discrete ``nlsys``
whose output is ``u_k`` and whose update is its next state; the two are
joined with ``control.interconnect`` and simulated by one
``control.input_output_response`` call on the grid ``t_k = k Ts``.

The loop, its parameters and the order of every operation are those of
``closed_loop.c`` next to this file (see its header; equations of
docs/theory.md): scalar floating-point arithmetic in the same order, so the
metrics agree with the C loop and with servogantry to the loop's floor.

Prints ``name value`` lines: the metrics of the run (``rms_e``, ``max_e``,
``rms_e_1s``, ``max_e_1s`` for T > 1 s, ``rms_u``, ``tv_u_per_s``), the wall
time of the whole ``input_output_response`` call (``wall_s``, one run) and,
for a horizon other than 10 s, that time scaled to 10 s (``wall_10s``).
``name=value`` overrides any entry of :func:`default_parameters`.
"""

from __future__ import annotations

import math
import sys
import time

import control as ct
import numpy as np

MODES = ("discrete",)


def default_parameters() -> dict[str, float]:
    """The loop's configuration; names as in closed_loop.c."""
    w = 2.0 * math.pi * 40.0
    return {
        # plant, eqs. (1)-(6), and the disturbance's two sines
        "M": 1.0, "C": 0.4, "K": 100.0, "KFKu": 10.0, "umax": 10.0,
        "sigma0": 1e5, "beta0": 1e5, "beta1": 316.2, "Fc": 1.0, "Fs": 1.5, "vs": 1e-3,
        "sigma2": 0.0, "d1": 0.2, "f1": 1.0, "d2": 0.1, "f2": 5.0,
        # scenario, sensor, velocity filter, plant sub-steps
        "A": 1e-3, "f": 0.5, "T": 10.0, "Ts": 1e-4, "q": 1e-7, "fc": 2000.0, "nsub": 10,
        # PID: triple pole at 2 pi 40 rad/s
        "Kp": 3.0 * w * w, "Ki": w**3, "Kd": 3.0 * w,
        # ASMC, eqs. (8)-(15)
        "lam": w, "k1": w, "k2": 2.0, "alpha": 0.5, "phi": 1e-3, "l0": 10.0, "l1": 10.0,
        "gamma1": 1e14, "gamma2": 1e9, "gamma3": 1e19, "gammaD": 1e3, "Dmax": 2.0,
        "th_init": 0.5, "th_min": 0.1, "th_max": 3.0,
    }  # fmt: skip


# ----------------------------------------------------------------- plant --
def plant_map(p: dict):
    """The sampled-data plant map ``(t_k, x, u) -> x(t_k + Ts)``: RK4, ``nsub`` sub-steps."""
    M, C, K, KFKu = p["M"], p["C"], p["K"], p["KFKu"]
    sigma0, beta0, beta1, sigma2 = p["sigma0"], p["beta0"], p["beta1"], p["sigma2"]
    Fc, dF, vs = p["Fc"], p["Fs"] - p["Fc"], p["vs"]
    d1, w1, d2, w2 = p["d1"], 2.0 * math.pi * p["f1"], p["d2"], 2.0 * math.pi * p["f2"]
    n = int(p["nsub"])
    h = p["Ts"] / n
    sin, exp = math.sin, math.exp

    def slopes(t, x1, x2, z, F):
        r = x2 / vs
        g = Fc + dF * exp(-(r * r))
        zdot = x2 - sigma0 * abs(x2) / g * z
        Ff = beta0 * z + beta1 * zdot + sigma2 * x2
        d = d1 * sin(w1 * t)
        d += d2 * sin(w2 * t)
        return x2, (F - C * x2 - K * x1 - Ff + d) / M, zdot

    def advance(t0, x1, x2, z, u):
        F = KFKu * u
        for j in range(n):
            t = t0 + j * h
            a1, a2, a3 = slopes(t, x1, x2, z, F)
            b1, b2, b3 = slopes(t + 0.5 * h, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2,
                                z + 0.5 * h * a3, F)  # fmt: skip
            c1, c2, c3 = slopes(t + 0.5 * h, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2,
                                z + 0.5 * h * b3, F)  # fmt: skip
            e1, e2, e3 = slopes(t + h, x1 + h * c1, x2 + h * c2, z + h * c3, F)
            x1 = x1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
            x2 = x2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
            z = z + h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + e3)
        return x1, x2, z

    return advance


def plant_system(p: dict) -> ct.NonlinearIOSystem:
    """Plant + LuGre as a discrete ``nlsys`` (states x1, x2, z; input u; output y = x1)."""
    advance = plant_map(p)

    def update(t, x, u, params):
        x1, x2, z = x.tolist()
        return np.array(advance(t, x1, x2, z, float(u[0])))

    def output(t, x, u, params):
        return x[0:1]

    return ct.nlsys(update, output, dt=p["Ts"], inputs=["u"], outputs=["y"],
                    states=["x1", "x2", "z"], name="plant")  # fmt: skip


# ------------------------------------------------------------ controller --
def clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else (hi if v > hi else v)


def control_law(p: dict, controller: str):
    """One sample of the sampled-data controller as a pure function
    ``law(t, state, x1) -> (u, next state)``, and its initial state.

    State: ``[y_prev, v]`` (encoder history, velocity estimate) followed by
    ``[I]`` (PID) or ``[z0, z1, th1, th2, th3, D]`` (ASMC)."""
    Ts, q, A, umax = p["Ts"], p["q"], p["A"], p["umax"]
    a = math.exp(-2.0 * math.pi * p["fc"] * Ts)
    wr = 2.0 * math.pi * p["f"]
    Aw, Aww = A * wr, -A * wr * wr
    M = p["M"]
    b, a1, a2 = p["KFKu"] / M, p["C"] / M, p["K"] / M
    sin, cos, floor = math.sin, math.cos, math.floor

    def measure(t, state, x1):
        sn = sin(wr * t)
        yd, yd1, yd2 = A * sn, Aw * cos(wr * t), Aww * sn
        y = q * floor(x1 / q + 0.5)
        v = a * state[1] + (1.0 - a) * ((y - state[0]) / Ts)
        return yd, yd1, yd2, y, v

    if controller == "pid":
        Kp, Ki, Kd = p["Kp"], p["Ki"], p["Kd"]

        def pid(t, state, x1):
            yd, yd1, yd2, y, v = measure(t, state, x1)
            integral = state[2]
            er = yd - y
            uu = (Kp * er + Ki * integral + Kd * (yd1 - v) + yd2) / b
            u = clip(uu, -umax, umax)
            if u == uu:
                integral += Ts * er
            return u, [y, v, integral]

        return pid, [0.0, 0.0, 0.0]

    lam, k1, k2, alpha, phi = p["lam"], p["k1"], p["k2"], p["alpha"], p["phi"]
    l0, l1, sigma0 = p["l0"], p["l1"], p["sigma0"]
    g1, g2, g3, gD, Dmax = p["gamma1"], p["gamma2"], p["gamma3"], p["gammaD"], p["Dmax"]
    Fc, dF, vs = p["Fc"], p["Fs"] - p["Fc"], p["vs"]
    true = (p["beta0"] / M, p["beta1"] / M, p["beta1"] * p["sigma0"] / M)
    lo = [p["th_min"] * t for t in true]
    hi = [p["th_max"] * t for t in true]
    exp = math.exp

    def asmc(t, state, x1):
        yd, yd1, yd2, y, v = measure(t, state, x1)
        z0, z1, th1, th2, th3, D = state[2:]
        e = y - yd
        ed = v - yd1
        s = ed + lam * e  # (8)
        w = v / vs
        g = Fc + dF * exp(-(w * w))
        r = abs(v) / g
        sgn = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
        sat = clip(s / phi, -1.0, 1.0)
        uu = a2 * y + a1 * v + yd2 - lam * ed  # (9)
        uu = uu + th1 * z0 + th2 * v - th3 * r * z1
        uu = (uu - k1 * s - k2 * abs(s) ** alpha * sgn - D * sat) / b
        u = clip(uu, -umax, umax)
        if u == uu:  # anti-windup: adaptation frozen while clipped
            th1 = clip(th1 + Ts * (-g1 * z0 * s), lo[0], hi[0])  # (12)
            th2 = clip(th2 + Ts * (-g2 * v * s), lo[1], hi[1])  # (13)
            th3 = clip(th3 + Ts * (g3 * r * z1 * s), lo[2], hi[2])  # (14)
            if abs(s) >= phi:
                D += Ts * gD * abs(s)  # (15), outside the dead zone
            D = clip(D, 0.0, Dmax)
        decay = sigma0 * r  # (10)-(11)
        c0, c1 = -l0 * s, l1 * r * s
        if decay * Ts > 1.0:
            ex = exp(-decay * Ts)
            z0 = ex * z0 + (1.0 - ex) / decay * (v + c0)
            z1 = ex * z1 + (1.0 - ex) / decay * (v + c1)
        else:
            z0 = z0 + Ts * (v - decay * z0 + c0)
            z1 = z1 + Ts * (v - decay * z1 + c1)
        return u, [y, v, z0, z1, th1, th2, th3, D]

    return asmc, [0.0, 0.0, 0.0, 0.0, *(p["th_init"] * t for t in true), 0.0]


def controller_system(p: dict, controller: str) -> tuple[ct.NonlinearIOSystem, list[float]]:
    """The controller as a discrete ``nlsys`` (input y = true position, output u)
    and its initial state. The encoder history starts at the first measurement
    (the plant starts at 0, so ``y_prev = 0``)."""
    law, state0 = control_law(p, controller)

    def update(t, x, u, params):
        return np.array(law(t, x.tolist(), float(u[0]))[1])

    def output(t, x, u, params):
        return np.array([law(t, x.tolist(), float(u[0]))[0]])

    system = ct.nlsys(update, output, dt=p["Ts"], inputs=["y"], outputs=["u"],
                      states=len(state0), name="ctrl")  # fmt: skip
    return system, state0


# ------------------------------------------------------------------- run --
def metrics(p: dict, x1: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """The metrics of closed_loop.c from the true positions and commands at t_k."""
    Ts, A, wr = p["Ts"], p["A"], 2.0 * math.pi * p["f"]
    se2 = se2_1 = emax = emax_1 = su2 = tv = 0.0
    n_1 = 0
    u_prev = 0.0
    for k in range(x1.size):
        t = k * Ts
        e = float(x1[k]) - A * math.sin(wr * t)
        se2 += e * e
        emax = max(emax, abs(e))
        if t >= 1.0:
            se2_1 += e * e
            emax_1 = max(emax_1, abs(e))
            n_1 += 1
        uk = float(u[k])
        su2 += uk * uk
        if k > 0:
            tv += abs(uk - u_prev)
        u_prev = uk
    out = {"rms_e": math.sqrt(se2 / x1.size), "max_e": emax}
    if n_1:
        out |= {"rms_e_1s": math.sqrt(se2_1 / n_1), "max_e_1s": emax_1}
    return out | {"rms_u": math.sqrt(su2 / x1.size), "tv_u_per_s": tv / (x1.size * Ts)}


def run_discrete(p: dict, controller: str) -> dict[str, float]:
    n = round(p["T"] / p["Ts"])
    plant = plant_system(p)
    ctrl, state0 = controller_system(p, controller)
    loop = ct.interconnect([plant, ctrl], inplist=[], outlist=["plant.y", "ctrl.u"], name="loop")
    times = np.arange(n) * p["Ts"]
    response = ct.input_output_response(loop, times, 0.0, initial_state=[0.0, 0.0, 0.0, *state0])
    return metrics(p, response.states[0], response.outputs[1])


def main(argv: list[str]) -> int:
    usage = f"usage: {argv[0]} {'|'.join(MODES)} pid|asmc [T=seconds] [name=value ...]"
    if len(argv) < 3 or argv[1] not in MODES or argv[2] not in ("pid", "asmc"):
        print(usage, file=sys.stderr)
        return 2
    mode, controller = argv[1], argv[2]
    p = default_parameters()
    for arg in argv[3:]:
        name, eq, value = arg.partition("=")
        if not eq or name not in p:
            print(f"bad parameter: {arg}\n{usage}", file=sys.stderr)
            return 2
        p[name] = float(value)
    start = time.perf_counter()
    result = run_discrete(p, controller)
    wall = time.perf_counter() - start
    print(f"program      python-control {ct.__version__} peer ({mode})")
    print(f"controller   {controller}")
    print(f"horizon_s    {p['T']:g}")
    for name, value in result.items():
        print(f"{name:<12} {value:.10e}")
    print(f"wall_s       {wall:.6e}  (one run of {p['T']:g} s simulated)")
    if p["T"] != 10.0:
        print(f"wall_10s     {wall * 10.0 / p['T']:.6e}  (scaled linearly to 10 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
