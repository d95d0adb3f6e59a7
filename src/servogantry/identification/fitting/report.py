"""Fit results: one estimate with its interval, and one fit's report.

When an estimate counts as poorly identifiable is told in
:mod:`servogantry.identification.fitting`; :func:`.least_squares_fit`
applies those checks.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.models.friction import FRICTION_MODELS, FrictionModel
from servogantry.models.parameters import Axis

__all__ = [
    "CONFIDENCE",
    "IDENTIFIED",
    "NOT_IDENTIFIED",
    "UNRELIABLE",
    "Estimate",
    "FitReport",
    "IdentifiabilityWarning",
    "UnusableFitError",
]

#: Level of the reported confidence intervals.
CONFIDENCE = 0.95
#: The statuses of an estimate: determined by the data; not determined (a flat or
#: confounded direction, a bound, an interval wider than the value, a non-physical sign);
#: determined by each part of the data but differently (the split check).
IDENTIFIED = "identified"
NOT_IDENTIFIED = "NOT IDENTIFIED"
UNRELIABLE = "UNRELIABLE"
STATUSES = (IDENTIFIED, NOT_IDENTIFIED, UNRELIABLE)


class IdentifiabilityWarning(UserWarning):
    """A parameter the data do not determine (named in the message)."""


def _outcome(res: Any, data: Any) -> dict[str, Any]:
    """The search's outcome and the record's name and provenance, as FitReport fields."""
    return {
        "success": bool(res.success),
        "message": str(res.message),
        "nfev": int(res.nfev),
        "source": data.source,
        "provenance": data.provenance,
    }


def _warn(messages: list[str], message: str) -> None:
    """Append ``message`` to a report's ``messages`` and issue it as an
    :class:`IdentifiabilityWarning` at the fit's caller."""
    messages.append(message)
    warnings.warn(message, IdentifiabilityWarning, stacklevel=3)


class UnusableFitError(ParameterError):
    """A record a fit can make nothing of; the message says why.

    No usable phases, too few moving samples, a presliding record beyond
    break-away: the message gives the numbers.
    """


@dataclass(frozen=True)
class Estimate:
    """One fitted parameter.

    Parameters
    ----------
    name : str
        Parameter symbol of docs/theory.md (``M``, ``Fc``, ``beta1``, ...).
    value : float
        Estimate, SI unit ``unit``.
    stderr : float
        Standard error (inf when not determined).
    low, high : float
        95 % confidence interval.
    unit : str
        SI unit.
    identified : bool
        False when poorly identifiable (see module docstring).
    note : str
        Why not identified, or how the value was obtained.
    nuisance : bool
        A parameter fitted only to absorb an effect (offset, Coulomb term of
        the plant fit); not checked for identifiability.
    derived : bool
        A function of fitted parameters (``sigma2 = viscous - C``, ``b = K_F K_u /
        M``), not fitted itself; its flags do not make a fit incomplete.
    status : str
        ``"identified"``, ``"NOT IDENTIFIED"`` or ``"UNRELIABLE"`` (default:
        from ``identified``); any status but ``"identified"`` sets
        ``identified`` to False.
    """

    name: str
    value: float
    stderr: float
    low: float
    high: float
    unit: str
    identified: bool = True
    note: str = ""
    nuisance: bool = False
    status: str = ""
    derived: bool = False

    def __post_init__(self) -> None:
        status = self.status or (IDENTIFIED if self.identified else NOT_IDENTIFIED)
        if status not in STATUSES:
            raise ValueError(f"Estimate.status = {status!r}: one of {', '.join(STATUSES)}")
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "identified", bool(self.identified) and status == IDENTIFIED)

    def flagged(self, status: str, note: str, *, unbounded: bool = False) -> Estimate:
        """This estimate with ``status`` and ``note`` appended (a NOT IDENTIFIED status
        wins over UNRELIABLE); ``unbounded`` drops the interval (``-inf, inf``)."""
        if self.status == NOT_IDENTIFIED:
            status = NOT_IDENTIFIED
        notes = "; ".join(n for n in (self.note, note) if n)
        low, high, stderr = (
            (-math.inf, math.inf, math.inf) if unbounded else (self.low, self.high, self.stderr)
        )
        return replace(
            self, status=status, identified=False, note=notes, low=low, high=high, stderr=stderr
        )

    @property
    def relative_halfwidth(self) -> float:
        """``(high - low) / (2 |value|)`` (inf for a zero estimate)."""
        return (self.high - self.low) / (2 * abs(self.value)) if self.value else math.inf

    def record(self) -> dict[str, Any]:
        """Plain-float mapping for the parameter file's ``identification`` section."""
        out = {
            "value": float(self.value),
            "stderr": float(self.stderr),
            "low": float(self.low),
            "high": float(self.high),
            "unit": self.unit,
            "identified": bool(self.identified),
            "status": self.status,
        }
        if self.note:
            out["note"] = self.note
        if self.nuisance:
            out["nuisance"] = True
        if self.derived:
            out["derived"] = True
        return out


@dataclass
class FitReport:
    """Outcome of one identification.

    Parameters
    ----------
    experiment : str
        ``"plant"``, ``"static"`` or ``"dynamic"``.
    estimates : dict of str to Estimate
        Fitted (and derived) parameters in report order.
    assumed : dict of str to float
        Values taken as known (e.g. ``K_F``, ``K_u`` from a datasheet, the
        static friction used by the dynamic fit).
    warnings : list of str
        Every identifiability and data caveat, as also issued with
        :func:`warnings.warn`.
    axis_fields : dict
        What to write under ``axis:`` of the parameter file.
    friction_fields : dict or None
        What to write under ``friction:`` (with ``model``), or None.
    residual_rms : float
        RMS of the residuals at the solution (unit of the fitted signal).
    residual_unit : str
        ``"N"`` or ``"m"``.
    n_used : int
        Number of residuals (samples or plateaus) in the fit.
    success : bool
        ``least_squares`` converged.
    message : str
        Its message.
    nfev : int
        Residual evaluations.
    source : str
        Data source name.
    curves : dict of str to array
        Data for the figures (:mod:`.figures`).
    provenance : dict or None
        The record's files, checksums and conversions
        (:func:`servogantry.records.read_record`), written to the parameter file.
    problems : list of str
        Why the fit is not usable (no usable phases, diverged, non-physical,
        a refused record); empty when it is. No parameter file is written
        from a report with problems.
    details : dict
        Facts of the fit for the record (filter cut-off, noise level, split
        checks), written under ``identification``.
    """

    experiment: str
    estimates: dict[str, Estimate]
    assumed: dict[str, float]
    warnings: list[str]
    axis_fields: dict[str, float]
    friction_fields: dict[str, Any] | None
    residual_rms: float
    residual_unit: str
    n_used: int
    success: bool
    message: str
    nfev: int
    source: str
    curves: dict[str, np.ndarray] = field(default_factory=dict)
    provenance: dict[str, Any] | None = None
    problems: list[str] = field(default_factory=list)
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def usable(self) -> bool:
        """True when the fit converged and nothing makes it unusable (``problems`` empty)."""
        return not self.problems

    @property
    def complete(self) -> bool:
        """True when usable and every fitted (not nuisance, not derived) parameter is
        identified."""
        return self.usable and not self.flagged(derived=False)

    def __getitem__(self, name: str) -> Estimate:
        return self.estimates[name]

    @property
    def axis(self) -> Axis | None:
        """The identified stage (unset fields at ``Axis()`` defaults), or None."""
        return Axis(**self.axis_fields) if self.axis_fields else None

    @property
    def friction(self) -> FrictionModel | None:
        """The identified friction model, or None."""
        if not self.friction_fields:
            return None
        fields = dict(self.friction_fields)
        cls = FRICTION_MODELS[fields.pop("model")]
        # terms the installed model does not have (offset, the v < 0 levels) stay in the
        # parameter file's friction mapping only
        return cls(**{k: v for k, v in fields.items() if k in cls.model_fields})

    def not_identified(self) -> list[str]:
        """Names of the non-nuisance parameters flagged NOT IDENTIFIED."""
        return [
            e.name for e in self.estimates.values() if e.status == NOT_IDENTIFIED and not e.nuisance
        ]

    def unreliable(self) -> list[str]:
        """Names of the non-nuisance parameters flagged UNRELIABLE (the split check)."""
        return [
            e.name for e in self.estimates.values() if e.status == UNRELIABLE and not e.nuisance
        ]

    def flagged(self, derived: bool = True) -> list[str]:
        """Names of the non-nuisance parameters not identified, for any reason (without
        the derived ones when ``derived`` is False)."""
        return [
            e.name
            for e in self.estimates.values()
            if not e.identified and not e.nuisance and (derived or not e.derived)
        ]

    def record(self) -> dict[str, Any]:
        """The ``identification.<experiment>`` section of the parameter file."""
        return {
            "data": self.source,
            "estimates": {k: e.record() for k, e in self.estimates.items()},
            "assumed": {k: float(v) for k, v in self.assumed.items()},
            "not_identified": self.not_identified(),
            "unreliable": self.unreliable(),
            "usable": self.usable,
            "problems": list(self.problems),
            "warnings": list(self.warnings),
            "residual_rms": float(self.residual_rms),
            "residual_unit": self.residual_unit,
            "n_used": int(self.n_used),
            "converged": bool(self.success),
            **({"details": dict(self.details)} if self.details else {}),
            **({"record": self.provenance} if self.provenance else {}),
        }

    def summary(self) -> str:
        """Plain-text table of the estimates and warnings."""
        lines = [f"{self.experiment} fit of {self.source} ({self.n_used} residuals)"]
        for e in self.estimates.values():
            flag = "" if e.identified or e.nuisance else f"  {e.status}"
            lines.append(
                f"  {e.name:8s} = {e.value:.6g} {e.unit}  95% [{e.low:.6g}, {e.high:.6g}]{flag}"
            )
        lines += [f"  warning: {w}" for w in self.warnings]
        lines += [f"  NOT USABLE: {p}" for p in self.problems]
        return "\n".join(lines)
