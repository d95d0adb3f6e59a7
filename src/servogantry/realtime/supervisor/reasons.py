"""Why the safety supervisor trips: reasons and their messages."""

from __future__ import annotations

import enum


class TripReason(enum.IntEnum):
    """Why the supervisor tripped (``NONE``: it has not)."""

    NONE = 0
    NON_FINITE_MEASUREMENT = 1
    STALE_SENSOR = 2
    ENCODER_JUMP = 3
    NON_FINITE_REFERENCE = 4
    SOFT_LIMIT = 5
    FOLLOWING_ERROR = 6
    NON_FINITE_COMMAND = 7
    STOP_REQUESTED = 8
    AMPLIFIER_MISMATCH = 9
    OVERRUN = 10
    CONTOUR_ERROR = 11

    @property
    def message(self) -> str:
        """One line for reports."""
        return _MESSAGES[self]


_MESSAGES = {
    TripReason.NONE: "not tripped",
    TripReason.NON_FINITE_MEASUREMENT: "position or its sample time is NaN or infinite",
    TripReason.STALE_SENSOR: "no fresh position sample for longer than stale_timeout",
    TripReason.ENCODER_JUMP: "position moved faster than max_speed between two samples",
    TripReason.NON_FINITE_REFERENCE: "reference or time is NaN or infinite",
    TripReason.SOFT_LIMIT: "position beyond the soft limits [position_min, position_max]",
    TripReason.FOLLOWING_ERROR: "|position - reference| above following_error_max",
    TripReason.NON_FINITE_COMMAND: "controller output is NaN or infinite",
    TripReason.STOP_REQUESTED: "stop requested (e.g. Ctrl-C)",
    TripReason.AMPLIFIER_MISMATCH: (
        "the command the amplifier reports applying differs from the commands sent "
        "by more than amplifier_tolerance"
    ),
    TripReason.OVERRUN: (
        "the command was held longer than one period plus max_late (a late loop, "
        "skipped releases or stale samples: the platform or the sample stream, not the "
        "controller)"
    ),
    TripReason.CONTOUR_ERROR: (
        "the gantry's contour error (distance of the measured point to the path) above "
        "contour_error"
    ),
}

#: Trips whose safe state is always ``"zero"`` (the brake needs the sensor).
SENSOR_TRIPS = frozenset(
    {TripReason.NON_FINITE_MEASUREMENT, TripReason.STALE_SENSOR, TripReason.ENCODER_JUMP}
)
