"""Given starting values of the nonlinear fits: a parameter file, ``NAME=VALUE``, a mapping.

The parameters the fits know and their SI units; :func:`.resolve_start` adds
the ``"inverse"`` start (the inverse-dynamics fit of the record).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from servogantry.identification.fitting.report import FitReport
from servogantry.models.base import ParameterError

__all__ = ["UNITS", "parse_start", "resolve_given"]

#: The parameters of the inverse and output-error fits, and their SI units.
UNITS = {
    "M": "kg",
    "Fc": "N",
    "Fs": "N",
    "vs": "m/s",
    "viscous": "N s/m",
    "Fc_neg": "N",
    "Fs_neg": "N",
    "viscous_neg": "N s/m",
    "F0": "N",
}
#: Names a start may set: those, and the spring constant.
START_NAMES = {**UNITS, "K": "N/m"}


def parse_start(text: str, what: str = "--start") -> dict[str, float]:
    """``"Fc=20,viscous=100"`` as a mapping; a clear error naming the field otherwise."""
    out: dict[str, float] = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ParameterError(f"{what} {item!r}: NAME=VALUE expected (e.g. Fc=20,viscous=100)")
        if name not in START_NAMES:
            raise ParameterError(
                f"{what} {name!r}: unknown parameter; allowed: {', '.join(START_NAMES)}"
            )
        try:
            number = float(value)
        except ValueError:
            raise ParameterError(f"{what} {name}={value!r}: not a number") from None
        if not math.isfinite(number):
            raise ParameterError(f"{what} {name}={value!r}: must be finite")
        out[name] = number
    if not out:
        raise ParameterError(f"{what} {text!r}: no NAME=VALUE given")
    return out


def _from_parameter_file(path: Path, what: str) -> dict[str, float]:
    """The fitted values of a parameter file: its estimates, else its friction and axis."""
    from servogantry.identification.fitting.parameter_files import read_parameter_file

    doc = read_parameter_file(path)
    out: dict[str, float] = {}
    fr = doc.get("friction") or {}
    C = float((doc.get("axis") or {}).get("C", 0.0))
    for src, dst in (("Fc", "Fc"), ("Fs", "Fs"), ("vs", "vs"), ("F0", "F0"),
                     ("Fc_neg", "Fc_neg"), ("Fs_neg", "Fs_neg")):  # fmt: skip
        if isinstance(fr.get(src), int | float):
            out[dst] = float(fr[src])
    for src, dst in (("sigma2", "viscous"), ("sigma2_neg", "viscous_neg")):
        if isinstance(fr.get(src), int | float):
            out[dst] = float(fr[src]) + C
    if isinstance((doc.get("axis") or {}).get("M"), int | float):
        out["M"] = float(doc["axis"]["M"])
    for section in (doc.get("identification") or {}).values():
        for name, e in ((section or {}).get("estimates") or {}).items():
            if name in START_NAMES and isinstance(e, Mapping) and "value" in e:
                out.setdefault(name, float(e["value"]))
    if not out:
        raise ParameterError(f"{what} {str(path)!r}: no friction, axis or estimates to start from")
    return out


def resolve_given(start: Any, what: str = "start") -> dict[str, float] | None:
    """A given start as a mapping name -> value [SI], or None (no start).

    ``start``: None; a ``.yaml`` path (a parameter file's values); a text
    ``"Fc=20,viscous=100"``; a mapping; a report's estimates.
    """
    if start is None:
        return None
    if isinstance(start, FitReport):
        return {k: float(e.value) for k, e in start.estimates.items() if k in START_NAMES}
    if isinstance(start, Mapping):
        bad = [k for k in start if k not in START_NAMES]
        if bad:
            raise ParameterError(
                f"{what}: unknown parameter {bad[0]!r}; allowed: {', '.join(START_NAMES)}"
            )
        return {k: float(v) for k, v in start.items()}
    if isinstance(start, Path) or (isinstance(start, str) and start.endswith((".yaml", ".yml"))):
        return _from_parameter_file(Path(start), what)
    if isinstance(start, str):
        return parse_start(start, what)
    raise ParameterError(
        f"{what} = {start!r}: 'inverse', a parameter file (.yaml), NAME=VALUE,... or a mapping"
    )
