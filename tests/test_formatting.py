"""Engineering notation for every table (formatting.py).

Spec: ``engineering(value, unit, digits=4)`` prints ``digits`` significant digits and an
SI prefix (f to P) that keeps the mantissa in [1, 1000), then the unit; rounding that
carries to 1000 moves to the next prefix; zero is ``0``, NaN and None ``n/a``, infinities
``inf``; values beyond the prefixes, and units that take no prefix (dB, %, degrees, none),
print in plain fixed or scientific notation. Nothing is ever cut.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from servogantry.formatting import NO_PREFIX, PREFIXES, engineering

POWER = {prefix: power for power, prefix in PREFIXES.items()}
PREFIXED = re.compile(r"(-?\d+(?:\.\d+)?) ([fpnµmkMGTP]?)(\S+)")


def _parse(text: str, unit: str) -> tuple[float, str, str]:
    """(value, mantissa text, prefix) of a prefixed ``text`` in ``unit``."""
    m = PREFIXED.fullmatch(text)
    assert m is not None, text
    prefix, rest = m[2], m[3]
    if rest != unit:  # the unit's own first letter was taken for a prefix ("m" of "mV")
        prefix, rest = "", m[2] + m[3]
    assert rest == unit, text
    return float(m[1]) * 1000.0 ** POWER[prefix], m[1], prefix


def _significant(mantissa: str) -> int:
    return len(mantissa.lstrip("-").replace(".", "").lstrip("0"))


def _within_rounding(shown: float, value: float, digits: int) -> bool:
    """|shown - value| at most half a unit of the ``digits``-th significant digit."""
    half = 0.5 * 10.0 ** (math.floor(math.log10(abs(value))) - digits + 1)
    return abs(shown - value) <= half * (1 + 1e-9)


@pytest.mark.parametrize("value, unit, text", [
    (5.837e-4, "m", "583.7 µm"),
    (1.2e-7, "m", "120.0 nm"),
    (1.0e-15, "m", "1.000 fm"),
    (3.3e-12, "m", "3.300 pm"),
    (2.5e-3, "V", "2.500 mV"),
    (1.0, "V", "1.000 V"),
    (12.34, "V/s", "12.34 V/s"),
    (4.5e3, "V/s", "4.500 kV/s"),
    (7.0e6, "Hz", "7.000 MHz"),
    (1.0e9, "N", "1.000 GN"),
    (2.0e12, "W", "2.000 TW"),
    (9.99e14, "m", "999.0 Tm"),
    (1.0e15, "m", "1.000 Pm"),
])  # fmt: skip
def test_prefix_across_the_range(value, unit, text):
    assert engineering(value, unit) == text


@pytest.mark.parametrize("value, text", [
    (999.97, "1.000 kV"),
    (999.94, "999.9 V"),
    (0.99996, "1.000 V"),
    (999.96e-6, "1.000 mV"),
    (-999.97, "-1.000 kV"),
])  # fmt: skip
def test_rounding_carries_into_the_next_prefix(value, text):
    assert engineering(value, "V") == text


def test_negative_values_mirror_the_positive():
    for value in (5.837e-4, 1.2e-7, 999.97, 3.0, 4.5e3, 1e-18, 1e18):
        assert engineering(-value, "m") == "-" + engineering(value, "m")


@pytest.mark.parametrize("value, unit, text", [
    (0.0, "V", "0 V"),
    (-0.0, "m", "0 m"),
    (0, "m", "0 m"),
    (math.nan, "m", "n/a"),
    (np.nan, "", "n/a"),
    (None, "V", "n/a"),
    (math.inf, "V", "inf V"),
    (-math.inf, "m", "-inf m"),
    (math.inf, "", "inf"),
])  # fmt: skip
def test_zero_missing_and_infinite(value, unit, text):
    assert engineering(value, unit) == text


def test_a_numpy_float32_nan_is_na():
    assert engineering(np.float32("nan"), "m") == "n/a"


def test_numpy_and_integer_values():
    assert engineering(np.float64(5.837e-4), "m") == "583.7 µm"
    assert engineering(np.float32(1.5), "V") == "1.500 V"
    assert engineering(3, "s") == "3.000 s"


@pytest.mark.parametrize("value", [1e18, 1.234e-18, 9.9e-16, 1.0005e18, -3e21])
def test_beyond_the_prefixes_is_scientific(value):
    text = engineering(value, "m")
    m = re.fullmatch(r"(-?\d\.\d{3}e[+-]\d+) m", text)
    assert m is not None, text
    assert _within_rounding(float(m[1]), value, 4)


def test_carry_past_the_last_prefix_is_scientific():
    assert engineering(999.96e15, "m") == "1.000e+18 m"
    assert engineering(9.9996e-16, "m") == "1.000 fm"  # the carry brings it into range


@pytest.mark.parametrize("value, unit, text", [
    (12.3, "dB", "12.3 dB"),
    (-3.01, "dB", "-3.01 dB"),
    (45.6789, "%", "45.68 %"),
    (0.5, "%", "0.5 %"),
    (90.0, "°", "90 °"),
    (1e-5, "dB", "1.000e-05 dB"),
    (2e7, "%", "2.000e+07 %"),
    (0.25, "", "0.25"),
    (0.25, "-", "0.25 -"),
])  # fmt: skip
def test_units_without_prefix(value, unit, text):
    assert unit in NO_PREFIX
    assert engineering(value, unit) == text


def test_units_without_prefix_never_take_one():
    for unit in ("dB", "%"):
        for value in (1e-4, 3e-3, 0.7, 12.0, 4.4e3, 5e5, 7e6):
            text = engineering(value, unit)
            number = text.removesuffix(f" {unit}")
            assert _within_rounding(float(number), value, 4), text


@pytest.mark.parametrize("digits, text", [
    (1, "600 µm"), (2, "580 µm"), (3, "584 µm"), (4, "583.7 µm"), (5, "583.70 µm"),
    (6, "583.700 µm"),
])  # fmt: skip
def test_digits(digits, text):
    assert engineering(5.837e-4, "m", digits) == text


def test_digits_carry():
    assert engineering(999.97, "V", 6) == "999.970 V"
    assert engineering(999.9996, "V", 6) == "1.00000 kV"
    assert engineering(999.97, "V", 1) == "1 kV"
    assert engineering(12.3, "dB", 2) == "12 dB"


@pytest.mark.parametrize("digits", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("unit", ["m", "V", "V/s"])
def test_never_truncates(digits, unit):
    """Parsed back, the text is the value within the rounding of its digits, with a
    mantissa in [1, 1000) and all its significant digits."""
    rng = np.random.default_rng(digits)
    values = 10.0 ** rng.uniform(-15.0, 17.99, 400)
    edges = [10.0**k * f for k in range(-15, 15) for f in (1.0, 0.99995, 0.9999999, 1.00049)]
    for v in [*values, *edges]:
        for value in (v, -v):
            text = engineering(value, unit, digits)
            if re.fullmatch(rf"-?\d(\.\d+)?e[+-]\d+ {re.escape(unit)}", text):
                shown = float(text.split()[0])
                # only beyond the prefixes (a value just under 1 f that rounds to it may
                # print either way)
                assert abs(value) < 1e-15 or abs(shown) >= 1e18, text
            else:
                shown, mantissa, _ = _parse(text, unit)
                assert 1e-15 <= abs(shown) < 1e18, text
                assert 1.0 <= abs(float(mantissa)) < 1000.0, text
                whole = len(mantissa.lstrip("-").split(".")[0])
                assert _significant(mantissa) == max(digits, whole), text
            assert _within_rounding(shown, value, digits), (value, text)
