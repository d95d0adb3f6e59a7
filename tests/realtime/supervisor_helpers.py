"""Helpers of the supervisor tests: the period and a healthy sample stream."""

from __future__ import annotations

from servogantry.realtime.supervisor import Supervisor, SupervisorConfig

TS = 1e-3
# comparisons of commands that the kernel computes as u_prev +- du: one rounding of a double
RATE_RTOL = 1e-12


def make(**kw) -> Supervisor:
    return Supervisor(SupervisorConfig(**kw), Ts=TS)


def run(sup: Supervisor, samples) -> list[float]:
    """Step through ``(t, y, t_y, yd, u_ctrl)`` samples; the commands."""
    return [sup.step(*s) for s in samples]


def healthy(k: int, y: float = 0.0, u: float = 0.1):
    """Sample k of a healthy stream: fresh, at rest, on the reference."""
    return (k * TS, y, k * TS, y, u)
