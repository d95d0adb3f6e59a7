"""Inverse-dynamics fit (identification/fitting/inverse_dynamics.py) on records like real logs.

The records (synthetic_records.py) come from an independent model integrated by
solve_ivp: PD-controlled traverses at several speeds in both directions (1 kHz,
0.1 µm encoder, 0.2 N force noise), and one accelerating move in one direction
with the force from a load cell and the velocity quantised to 1-rpm steps.
Tolerances: mass, levels and viscous within 2 % on the closed loop (the fits
reach 0.1-0.5 %), within 3-5 % on the quantised sweep; offset within 0.1 N.
"""

from __future__ import annotations

import pandas as pd
import pytest
from identification_fit_helpers import _quiet, _rel
from synthetic_records import SYMMETRIC, TRUTH, closed_loop_traverses

from servogantry.identification import (
    NOT_IDENTIFIED,
    UNRELIABLE,
    UnusableFitError,
    fit_inverse_dynamics,
    validate_frame,
)
from servogantry.models.base import ParameterError


def test_closed_loop_symmetric_identified(symmetric_loop):
    report, _ = _quiet(fit_inverse_dynamics, symmetric_loop, asymmetric=False, offset=True)
    for name in ("M", "Fc", "Fs", "vs", "viscous"):
        assert _rel(report[name].value, SYMMETRIC[name]) < 0.02, report[name]
        assert report[name].status == "identified"
    assert report["F0"].value == pytest.approx(0.0, abs=0.1)
    assert report.usable and report.complete and not report.problems
    # the cut-off was chosen from the record and is stated
    assert 0 < report.details["cutoff_hz"] < 500


def test_closed_loop_asymmetric_levels(asymmetric_loop):
    # levels per direction without an offset (the default): the offset sits in the levels
    report, _ = _quiet(fit_inverse_dynamics, asymmetric_loop)
    assert "F0" not in report.estimates and "absorb" in report.details["offset"]
    F0 = TRUTH["F0"]
    expect = {
        "M": TRUTH["M"],
        "Fc": TRUTH["Fc"] + F0,
        "Fs": TRUTH["Fs"] + F0,
        "viscous": TRUTH["viscous"],
        "Fc_neg": TRUTH["Fc_neg"] - F0,
        "Fs_neg": TRUTH["Fs_neg"] - F0,
        "viscous_neg": TRUTH["viscous_neg"],
    }
    for name, true in expect.items():
        assert _rel(report[name].value, true) < 0.02, (name, report[name])
        assert report[name].identified, report[name]


def test_levels_per_direction_and_offset_are_confounded(asymmetric_loop):
    report, msgs = _quiet(fit_inverse_dynamics, asymmetric_loop, offset=True)
    # only Fc + F0 and Fc_neg - F0 are measured: every level and F0 NOT IDENTIFIED,
    # with the partners named and no interval
    for name in ("Fc", "Fs", "Fc_neg", "Fs_neg", "F0"):
        e = report[name]
        assert e.status == NOT_IDENTIFIED, e
        assert "confounded with" in e.note and e.low == -float("inf")
    assert "F0" in report["Fc"].note
    # mass and viscous coefficients stay identified
    for name in ("M", "viscous", "viscous_neg"):
        assert report[name].identified and _rel(report[name].value, TRUTH[name]) < 0.02
    assert report.usable and not report.complete
    # the determined combinations are right, held in the levels with F0 = 0
    assert report["F0"].value == 0.0
    for name, sign in (("Fc", 1), ("Fs", 1), ("Fc_neg", -1), ("Fs_neg", -1)):
        true = TRUTH[name] + sign * TRUTH["F0"]
        assert report[name].value == pytest.approx(true, rel=0.02), name
        # the warning quotes the value of the table
        assert any(f"{name} is poorly identifiable" in m and f"{report[name].value:.4g} N" in m
                   for m in msgs), name  # fmt: skip
    assert "confounded" in report.details["offset"]


@pytest.mark.parametrize("asymmetric", [True, False], ids=["asymmetric", "symmetric"])
def test_one_direction_sweep(sweep, asymmetric):
    report, msgs = _quiet(fit_inverse_dynamics, sweep, offset=True, asymmetric=asymmetric)
    assert report.details["motion_from"] == "velocity"  # no position column: the drive's
    assert _rel(report["M"].value, TRUTH["M"]) < 0.03
    assert _rel(report["viscous"].value, TRUTH["viscous"]) < 0.05
    # one direction: every level of it and the offset are not told apart, the note says
    # so with the partners, no interval, the determined sum in the level
    for name in ("Fc", "Fs", "F0"):
        e = report[name]
        assert e.status == NOT_IDENTIFIED, e
        assert e.low == -float("inf") and e.high == float("inf"), e
    for name, partners in (("Fc", "Fs, F0"), ("Fs", "Fc, F0"), ("F0", "Fc, Fs")):
        note = report[name].note
        assert note.startswith(f"confounded with {partners}") and "one direction only" in note
    assert report["F0"].value == 0.0
    # the sum the level holds: within 10 % (on this sweep the Stribeck hump trades with
    # the viscous slope, test_refinement_on_the_sweep)
    assert _rel(report["Fc"].value, TRUTH["Fc"] + TRUTH["F0"]) < 0.10
    assert not any(n.endswith("_neg") for n in report.estimates)
    assert any("one direction only" in m for m in msgs)


def test_one_direction_sweep_without_offset(sweep):
    # the default: the levels absorb the constant force, nothing to confound with them
    report, msgs = _quiet(fit_inverse_dynamics, sweep)
    assert "F0" not in report.estimates
    assert "F0" not in report["Fc"].note
    assert _rel(report["Fc"].value, TRUTH["Fc"] + TRUTH["F0"]) < 0.10
    assert any("one direction only" in m and "cannot be told apart" not in m for m in msgs)


def test_negative_viscous_is_not_usable(negative_viscous_loop):
    report, _ = _quiet(fit_inverse_dynamics, negative_viscous_loop, asymmetric=False)
    assert report["viscous"].value < 0 and report["viscous"].status == NOT_IDENTIFIED
    assert "non-physical" in report["viscous"].note
    assert not report.usable
    assert any("non-physical viscous" in p for p in report.problems)


def test_split_check_flags_a_level_that_changes(symmetric_loop):
    # the second half of the record has a Coulomb level 30 % higher
    other = closed_loop_traverses({**SYMMETRIC, "Fc": 26.0, "Fs": 36.0}, seed=3)
    a, b = symmetric_loop.to_frame(), other.to_frame()
    b["time"] += a["time"].iloc[-1] + symmetric_loop.Ts
    b["position"] += a["position"].iloc[-1] - b["position"].iloc[0]
    joined = _quiet(validate_frame, pd.concat([a, b], ignore_index=True), source="joined")[0]
    report, msgs = _quiet(fit_inverse_dynamics, joined, asymmetric=False)
    assert report["Fc"].status == UNRELIABLE, report["Fc"]
    assert "first half" in report["Fc"].note and "second half" in report["Fc"].note
    assert any("Fc is UNRELIABLE" in m for m in msgs)


def test_too_little_motion_is_unusable(symmetric_loop):
    with pytest.raises(UnusableFitError, match="usable moving samples"):
        _quiet(fit_inverse_dynamics, symmetric_loop, min_speed=1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mass": -1.0}, "mass = -1.0"),
        ({"cutoff_hz": 900.0}, "cutoff_hz = 900.0"),
        ({"decimate": 0}, "decimate = 0"),
        ({"model": "lugre"}, "model = 'lugre'"),
        ({"window": (2.0, 1.0)}, "window"),
        ({"min_speed": -1.0}, "min_speed"),
    ],
)
def test_bad_options_name_the_field(symmetric_loop, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        fit_inverse_dynamics(symmetric_loop, **kwargs)


def test_given_mass_and_window(symmetric_loop):
    report, _ = _quiet(
        fit_inverse_dynamics, symmetric_loop, mass=SYMMETRIC["M"], asymmetric=False,
        window=(0.0, 4.0),
    )  # fmt: skip
    assert "M" not in report.estimates and report.assumed["M"] == SYMMETRIC["M"]
    assert _rel(report["viscous"].value, SYMMETRIC["viscous"]) < 0.02
