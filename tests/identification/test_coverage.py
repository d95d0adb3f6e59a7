"""The shipped fits on the records with real traits (real_traits.py): coverage, tolerance, refusal.

Coverage. On 20 seeds of a shortened closed-loop traverse record
(``gantry_traverses``: 8 s, speeds 10, 50 and 200 mm/s in both directions,
0.6 s plateaus, asymmetric friction with an offset), the inverse-dynamics fit
without an offset (the levels then carry it: ``Fc + F0``, ``Fc_neg - F0``, ...,
``Truth.identifiable``) gives a 95 % interval per parameter. Where the fit
calls a parameter identified, the interval must hold the truth in at least 17
of the 20 seeds. Tolerance logic: were the intervals exact, the number of
seeds covered would be Binomial(20, 0.95), and fewer than 17 has a
probability of 1.6 %; so fewer than 17 means intervals too narrow for the
scatter, or a bias of the estimate beyond its interval. The seeds are fixed,
so the test is deterministic. Both processings of the fit are checked, the
default (friction of the filtered velocity) and consistent filtering
(``filter_columns=True``). The mass's estimate is biased low, by -0.46 %
(default) and -0.30 % (consistent filtering), 2.5 and 1.8 of its standard
errors: the encoder noise in the differentiated acceleration dilutes its slope
(errors in the regressor). Its interval holds the fit's errors-in-variables
bound of that noise (``|M| rho`` upward, ``rho`` about 0.25 % and 0.20 %
here), and so covers the truth in 20 of 20 seeds in both processings.

Tolerances of the single fits (one record each):

- ``rack_sweep`` (one direction, 24.7 kg given, 30 Hz, consistent filtering):
  ``Fc + F0`` and ``viscous`` within 4 % (the fit reaches 1.7 % and 2 %);
  ``Fc`` and ``F0`` NOT IDENTIFIED with the reason, no ``*_neg``.
- ``gantry_traverses`` (the 8-s record above, seed 1), inverse fit without an
  offset: ``M`` within 1 %, ``viscous``, ``viscous_neg`` within 2 %, the
  Coulomb sums within 5 %, the static sums within 12 % and ``vs`` within
  20 % (one fast pass per speed through the hump: ``Fs`` and ``vs`` trade);
  then ``refine_output_error`` from it: ``M`` within 2 %, viscous within 5 %,
  Coulomb within 6 %, the static sums within 12 %, ``vs`` within 20 %.
- ``fit_static`` on the constant-speed phases of traverses at the seven
  default speeds (11.5 s, 0.5 s plateaus) of a stage with one set of levels
  (the static fit's model) and the offset: levels and viscous within 1 %,
  ``vs`` within 5 %, ``F0`` within 0.2 N.

Unusable records (no motion, too short, one direction for levels per
direction) get an ``UnusableFitError`` naming what is missing, or the flags.
The command line takes the options of the rack's fit (``--window``,
``--decimate``, ``--filter-columns``) and refuses a malformed window.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import pytest
import yaml
from real_traits import GANTRY_TRUTH, RACK_TRUTH, gantry_traverses

from servogantry import Axis
from servogantry.cli.main import app
from servogantry.identification import (
    NOT_IDENTIFIED,
    IdentifiabilityWarning,
    UnusableFitError,
    fit_inverse_dynamics,
    fit_static,
    refine_output_error,
)

#: The shortened traverse record of the coverage run and the chain test.
SHORT = {"duration": 8.0, "speeds": (0.01, 0.05, 0.2), "plateau": 0.6}
SEEDS = range(20)
#: Fewest seeds of 20 whose interval holds the truth (module docstring).
MIN_COVERED = 17
#: The stage of the traverses as the drive sees it (60 N/V command to force).
DRIVE = Axis(M=95.0, C=0.0, K=0.0, K_F=60.0, K_u=1.0)


def _truth_without_offset(data) -> dict[str, float]:
    """The fit's names with the values a fit without ``F0`` should find."""
    t = data.metadata["identifiable"]
    return {"M": t["M"], "Fc": t["Fc+F0"], "Fs": t["Fs+F0"], "vs": t["vs"],
            "viscous": t["viscous"], "Fc_neg": t["Fc_neg-F0"], "Fs_neg": t["Fs_neg-F0"],
            "viscous_neg": t["viscous_neg"]}  # fmt: skip


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def _rel(value: float, true: float) -> float:
    return abs(value / true - 1.0)


@pytest.fixture(scope="module")
def coverage_runs():
    """Per processing (``filter_columns`` False, True) and parameter: (identified, covered)."""
    counts = {mode: {} for mode in (False, True)}
    for seed in SEEDS:
        data = gantry_traverses(seed, **SHORT)
        truth = _truth_without_offset(data)
        for mode in counts:
            report = _quiet(fit_inverse_dynamics, data, offset=False, filter_columns=mode)
            for name, true in truth.items():
                e = report[name]
                ident, cov = counts[mode].get(name, (0, 0))
                ok = e.status == "identified"
                counts[mode][name] = (ident + ok, cov + (ok and e.low <= true <= e.high))
    return counts


NAMES = ("M", "Fc", "Fs", "vs", "viscous", "Fc_neg", "Fs_neg", "viscous_neg")
CASES = [
    pytest.param(mode, name, id=f"{'filter_columns' if mode else 'default'}-{name}")
    for mode in (False, True)
    for name in NAMES
]


@pytest.mark.slow
@pytest.mark.parametrize(("mode", "name"), CASES)
def test_the_intervals_hold_the_truth_in_17_of_20_seeds(coverage_runs, mode, name):
    identified, covered = coverage_runs[mode][name]
    # a parameter the fit calls identified in fewer seeds is not claimed: then it
    # must hold the truth in 17 of 20 of the seeds it is claimed in
    need = math.ceil(MIN_COVERED * identified / len(SEEDS))
    assert identified >= MIN_COVERED, (name, identified)
    assert covered >= need, f"{name}: {covered} of {identified} identified seeds cover"


@pytest.mark.parametrize("offset", [False, True], ids=["levels-only", "offset"])
def test_the_rack_sweep_under_consistent_filtering(rack_record, offset):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = fit_inverse_dynamics(
            rack_record, mass=RACK_TRUTH.M, cutoff_hz=30.0, decimate=4, filter_columns=True,
            offset=offset,
        )  # fmt: skip
    true = rack_record.metadata["identifiable"]
    # the level holds the constant force: the sum the record determines
    assert _rel(report["Fc"].value, true["Fc+F0"]) < 0.04
    assert _rel(report["viscous"].value, true["viscous"]) < 0.04
    assert report["viscous"].identified
    assert not any(n.endswith("_neg") for n in report.estimates)
    assert any("one direction only" in str(w.message) for w in caught)
    assert report.usable and report.details["filter_columns"] is True
    if not offset:
        assert "F0" not in report.estimates and "F0" not in report["Fc"].note
        return
    # one direction with an offset: every level of it and F0 flagged, no interval
    assert report["F0"].value == 0.0
    for name in ("Fc", "Fs", "F0"):
        e = report[name]
        assert e.status == NOT_IDENTIFIED and "one direction only" in e.note, e
        assert e.low == -math.inf and e.high == math.inf, e
    assert any(
        issubclass(w.category, IdentifiabilityWarning) and "one direction only" in str(w.message)
        for w in caught
    )


@pytest.fixture(scope="module")
def short_traverses():
    return gantry_traverses(1, **SHORT)


def test_the_traverses_by_inverse_dynamics_then_output_error(short_traverses):
    truth = _truth_without_offset(short_traverses)
    inverse = _quiet(fit_inverse_dynamics, short_traverses, offset=False)
    refined = _quiet(refine_output_error, short_traverses, inverse)
    tolerances = {
        "inverse": {"M": 0.01, "viscous": 0.02, "viscous_neg": 0.02, "Fc": 0.05,
                    "Fc_neg": 0.05, "Fs": 0.12, "Fs_neg": 0.12, "vs": 0.20},
        "output error": {"M": 0.02, "viscous": 0.05, "viscous_neg": 0.05, "Fc": 0.06,
                         "Fc_neg": 0.06, "Fs": 0.12, "Fs_neg": 0.12, "vs": 0.20},
    }  # fmt: skip
    for (what, tol), report in zip(tolerances.items(), (inverse, refined), strict=True):
        assert report.usable, (what, report.problems)
        for name, limit in tol.items():
            assert _rel(report[name].value, truth[name]) < limit, (what, report[name])


def test_the_mass_interval_holds_the_errors_in_variables_bound(short_traverses):
    report = _quiet(fit_inverse_dynamics, short_traverses, offset=False)
    e = report["M"]
    rho = report.details["acceleration_noise"]["attenuation_bound"]
    assert 0.001 < rho < 0.005, rho  # encoder noise of 0.2 um and a 1 um quantum
    assert "errors-in-variables bound" in e.note and f"{100 * rho:.2g} %" in e.note, e.note
    # upward only: the noise dilutes the slope, the estimate is low
    up, down = e.high - e.value, e.value - e.low
    assert up - down == pytest.approx(abs(e.value) * rho, rel=1e-6)


def test_the_static_fit_on_the_plateaus_of_the_traverses():
    one_set = replace(GANTRY_TRUTH, Fc_neg=GANTRY_TRUTH.Fc, Fs_neg=GANTRY_TRUTH.Fs,
                      viscous_neg=GANTRY_TRUTH.viscous)  # fmt: skip
    data = gantry_traverses(2, truth=one_set, duration=11.5, plateau=0.5)
    report = _quiet(fit_static, data, axis=DRIVE)
    assert report.usable and not report.problems
    for name in ("Fc", "Fs", "viscous"):
        assert _rel(report[name].value, getattr(one_set, name)) < 0.01, report[name]
    assert _rel(report["vs"].value, one_set.vs) < 0.05
    assert report["F0"].value == pytest.approx(one_set.F0, abs=0.2)


@pytest.mark.parametrize(
    ("record", "inverse_match"),
    [
        pytest.param({"duration": 2.0, "speeds": (0.0,)}, "0 usable moving", id="no-motion"),
        pytest.param({"duration": 0.05, "speeds": (0.05,)}, "usable moving", id="too-short"),
    ],
)
def test_an_unusable_record_is_refused_by_every_fit(record, inverse_match):
    data = gantry_traverses(0, plateau=0.5, **record)
    with pytest.raises(UnusableFitError, match=rf"{inverse_match} samples.*record more motion"):
        _quiet(fit_inverse_dynamics, data)
    with pytest.raises(UnusableFitError, match="0 usable constant-velocity plateaus"):
        _quiet(fit_static, data, axis=DRIVE)
    # the refinement starts from the inverse fit, and says which fit could not run
    with pytest.raises(UnusableFitError, match=r"inverse-dynamics fit: .*usable moving samples"):
        _quiet(refine_output_error, data)


def test_the_rack_options_on_the_command_line(runner, rack_record, tmp_path):
    data = rack_record.write(tmp_path / "rack.csv")
    out = tmp_path / "p.yaml"
    args = ["identify", "inverse", str(data), "--mass", "24.7", "--cutoff", "30",
            "--window", "0.040,0.26", "--decimate", "4", "--filter-columns", "--no-figures",
            "--out", str(out)]  # fmt: skip
    done = runner.invoke(app, args)
    assert done.exit_code == 3, done.output  # Fc, F0 flagged: one direction
    details = yaml.safe_load(out.read_text())["identification"]["inverse"]["details"]
    assert details["filter_columns"] is True and details["decimate"] == 4
    assert details["samples"]["v < 0"] == 0
    for bad in ("0.3,0.1", "0.1", "a,b"):
        done = runner.invoke(app, [*args[:8], bad, *args[9:]])
        assert done.exit_code == 2 and "--window" in done.output, done.output
