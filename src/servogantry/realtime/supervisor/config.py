"""The supervisor's limits and safe state, and their packing."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.models.base import ParameterError, Params
from servogantry.models.parameters import Axis
from servogantry.realtime.supervisor.kernel import MODE_STOP, MODE_ZERO


class SupervisorConfig(Params):
    """Limits and safe state of the safety supervisor (safe defaults).

    Read from the ``supervisor:`` section of a scenario file by
    ``servogantry realtime``. The detection rules are in
    :mod:`servogantry.realtime.supervisor`.

    Parameters
    ----------
    position_min, position_max : float
        Soft position limits [m]: a measured position outside
        ``[position_min, position_max]`` trips ``SOFT_LIMIT`` (rule 5);
        ``position_min < position_max``. Default +-20 mm (the largest built-in
        move is 10 mm).
    following_error_max : float
        Following-error limit [m] on ``|y - yd|`` (rule 6); > 0. Default
        0.5 mm (about 100 times the PID tracking error of the built-in scenarios).
    contour_error : float or None
        Contour-error limit [m] of a gantry (the generated runner of a two-axis
        scenario trips ``CONTOUR_ERROR`` beyond it); > 0. None (default):
        ``following_error_max``, 0.5 mm (about 100 times the PID contour error of
        the built-in ``circle``; a point within the following error of its
        reference on both axes can be up to sqrt(2) times that from the path).
    u_max : float or None
        Command clamp [V]; > 0. None (default): the stage's ``Axis.u_max``.
    rate_max : float
        Command rate limit [V/s]: ``|u_k - u_(k-1)| <= rate_max Ts``; > 0.
        Default 2000 V/s (full scale 10 V in 5 ms; twice the encoder-noise
        rate of the PID command at 10 kHz).
    stale_timeout : float
        Sensor watchdog [s]: longest time without a fresh sample (rule 2);
        > 0 and at least one control period. Default 5 ms.
    max_speed : float
        Fastest plausible stage speed [m/s] for the encoder-jump test
        (rule 3); > 0. Default 0.5 m/s (10 times the fastest built-in move).
    safe_state : {"stop", "zero"}
        What a trip drives the command to: ``"stop"`` (default), a
        controlled stop by the velocity brake, then zero; ``"zero"``, a ramp
        to zero at the rate limit. Sensor trips always use ``"zero"``.
    stop_gain : float
        Brake gain [V/(m/s)] of the controlled stop, ``u = -stop_gain v_hat``;
        >= 0. With input gain ``b = K_F K_u / M`` the brake's pole is
        ``b stop_gain`` [1/s] (100 1/s for the default stage): keep it well
        below the control rate. Default 10.
    stop_speed : float
        Speed [m/s] below which the controlled stop is complete; > 0.
        Default 2 mm/s (above the one-count-per-sample speed of a 0.1 µm
        encoder at 10 kHz, 1 mm/s).
    stop_timeout : float
        Longest controlled stop [s] before the command goes to zero anyway;
        > 0. Default 0.5 s.
    amplifier_tolerance : float or None
        Largest difference [V] between the command the amplifier reports
        applying (``u_applied`` of the position packet) and the nearest of
        the last eight commands sent (rule 8: the report may lag by up to
        eight samples); > 0, None: rule off. Default 0.05 V (0.5 % of the default
        10 V full scale; the PID command of the built-in sine is 0.07-0.24 V).
        An amplifier that quantises or measures its command needs a tolerance
        above its resolution.
    amplifier_samples : int
        Consecutive fresh samples beyond ``amplifier_tolerance`` that trip
        ``AMPLIFIER_MISMATCH`` (rule 8); >= 1. Default 3 (3 ms at 1 kHz, where
        the following-error rule needs about 0.15 s on the built-in sine).
    velocity_filter : float
        Time constant ``tau`` [s] of the brake's velocity estimate ``v_hat``,
        a first-order filter of the backward difference updated on each
        fresh sample with gain ``min(1, dt / tau)``; >= 0 (0: the raw
        difference). Default 2 ms (a sample that repeats the position cannot
        end the stop on its own).
    """

    position_min: float = Field(-0.02, description="lower soft limit [m]")
    position_max: float = Field(0.02, description="upper soft limit [m]")
    following_error_max: float = Field(5e-4, gt=0, description="following-error limit [m]")
    contour_error: float | None = Field(None, gt=0, description="gantry contour limit [m]")
    u_max: float | None = Field(None, gt=0, description="command clamp [V]")
    rate_max: float = Field(2000.0, gt=0, description="command rate limit [V/s]")
    stale_timeout: float = Field(5e-3, gt=0, description="sensor watchdog [s]")
    max_speed: float = Field(0.5, gt=0, description="encoder-jump speed bound [m/s]")
    safe_state: Literal["stop", "zero"] = "stop"
    stop_gain: float = Field(10.0, ge=0, description="brake gain [V/(m/s)]")
    stop_speed: float = Field(2e-3, gt=0, description="stop-complete speed [m/s]")
    stop_timeout: float = Field(0.5, gt=0, description="longest controlled stop [s]")
    velocity_filter: float = Field(2e-3, ge=0, description="brake velocity filter [s]")
    amplifier_tolerance: float | None = Field(
        0.05, gt=0, description="applied-command tolerance [V] (None: off)"
    )
    amplifier_samples: int = Field(3, ge=1, description="mismatching samples to trip [-]")

    @model_validator(mode="after")
    def _ordered_limits(self) -> SupervisorConfig:
        if not self.position_min < self.position_max:
            raise ValueError(
                f"position_min = {self.position_min!r} must be below "
                f"position_max = {self.position_max!r}"
            )
        return self

    def to_array(self, Ts: float, axis: Axis | None = None) -> np.ndarray:
        """Pack for :func:`supervisor_step` (layout ``PARAM_LAYOUT``).

        Parameters
        ----------
        Ts : float
            Nominal control period [s] of the rate limit; > 0 and at most
            ``stale_timeout``.
        axis : Axis, optional
            The stage; its ``u_max`` is the clamp when ``u_max`` is None
            (default ``Axis()``).

        Returns
        -------
        ndarray, shape (15,)
        """
        if not (isinstance(Ts, int | float) and math.isfinite(Ts) and Ts > 0):
            raise ParameterError(f"SupervisorConfig: Ts = {Ts!r}: must be a finite number > 0 s")
        if self.stale_timeout < Ts:
            raise ParameterError(
                f"SupervisorConfig.stale_timeout = {self.stale_timeout!r}: must be at least "
                f"one control period Ts = {Ts!r} s"
            )
        u_max = self.u_max if self.u_max is not None else (axis or Axis()).u_max
        return np.array(
            [
                u_max,
                self.rate_max * Ts,
                self.position_min,
                self.position_max,
                self.following_error_max,
                self.stale_timeout,
                self.max_speed,
                float(MODE_STOP if self.safe_state == "stop" else MODE_ZERO),
                self.stop_gain,
                self.stop_speed,
                self.stop_timeout,
                self.velocity_filter,
                float(Ts),
                math.inf if self.amplifier_tolerance is None else self.amplifier_tolerance,
                float(self.amplifier_samples),
            ],
            dtype=np.float64,
        )
