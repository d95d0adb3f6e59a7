"""Numbers for people: engineering notation with SI prefixes, never truncated.

Every table of the package (the CLI's, the report's, ``identify``'s) prints a
value with :func:`engineering`: four significant digits, an SI prefix that keeps
the mantissa in [1, 1000), and the unit, so ``583.70e-6`` with unit ``m`` reads
``583.7 µm`` and ``1.2e-7`` reads ``120.0 nm``; nothing is cut with an ellipsis.
"""

from __future__ import annotations

import math

#: SI prefixes by power of 1000, from 1e-15 to 1e15.
PREFIXES = {
    -5: "f",
    -4: "p",
    -3: "n",
    -2: "µ",
    -1: "m",
    0: "",
    1: "k",
    2: "M",
    3: "G",
    4: "T",
    5: "P",
}
#: Units that take no prefix (a prefix on them reads wrongly: "mdB", "k%").
NO_PREFIX = frozenset({"dB", "%", "°", "deg", "-", ""})


def engineering(value: float | None, unit: str = "", digits: int = 4) -> str:
    """``value`` in engineering notation with ``digits`` significant digits and ``unit``.

    ``engineering(5.8370e-4, "m")`` -> ``"583.7 µm"``; ``engineering(0.0, "V")`` ->
    ``"0 V"``; NaN and None print as ``"n/a"``, infinities as ``"inf V"``. Units in
    :data:`NO_PREFIX` (dB, %, degrees, none) are printed in plain fixed or
    scientific notation instead.
    """
    if value is None or math.isnan(value := float(value)):
        return "n/a"
    tail = f" {unit}" if unit else ""
    if math.isinf(value):
        return f"{'-' if value < 0 else ''}inf{tail}"
    if value == 0.0:
        return f"0{tail}"
    if unit in NO_PREFIX:
        if 1e-3 <= abs(value) < 1e6:
            return f"{value:.{digits}g}{tail}"
        return f"{value:.{digits - 1}e}{tail}"
    power = math.floor(math.log10(abs(value)) / 3)
    mantissa = round(
        value / 1000.0**power, digits - 1 - math.floor(math.log10(abs(value / 1000.0**power)))
    )
    if abs(mantissa) >= 1000.0:  # rounding carried into the next prefix (999.97 -> 1000)
        power, mantissa = power + 1, mantissa / 1000.0
    if power not in PREFIXES:
        return f"{value:.{digits - 1}e}{tail}"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(mantissa))))
    return f"{mantissa:.{decimals}f} {PREFIXES[power]}{unit}".rstrip()
