"""Friction from any motion: every phase of the static fit, its inverse start, the
output-error refinement, parameter files that hold every term, the presliding
refusal, the confounding check of the least-squares core and the exit codes of
``identify``.

Records from an independent model (synthetic_records.py). Tolerances: 2 % on
the closed loop for the static and inverse fits, 3 % for the output-error fit
from a start 30 % off; the parameter file reproduces the fit's residual RMS
within 1 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from identification_fit_helpers import _quiet, _rel
from synthetic_records import SYMMETRIC, TRUTH, closed_loop_traverses

from servogantry import Axis, Stribeck
from servogantry.cli.main import app
from servogantry.identification import (
    NOT_IDENTIFIED,
    UnusableFitError,
    fit_dynamic,
    fit_inverse_dynamics,
    fit_static,
    least_squares_fit,
    read_parameter_file,
    refine_output_error,
    write_parameter_file,
)
from servogantry.identification.fitting.inverse_dynamics import inverse_signals
from servogantry.models.friction import FRICTION_MODELS, LuGre, force_response

#: The stage the static fit is given: the truth's mass, no spring, all viscous in friction.
STAGE = Axis(M=SYMMETRIC["M"], C=0.0, K=0.0)
#: After the models carry the offset and the v < 0 levels, the round trip runs on the
#: asymmetric truth with an offset; before, on the symmetric one without.
EXTENDED_MODELS = "F0" in LuGre.model_fields


def test_static_finds_every_phase(symmetric_loop):
    report, _ = _quiet(fit_static, symmetric_loop, axis=STAGE, min_samples=100)
    # 3 speeds per traverse, both directions, twice: 12 phases
    assert report.n_used == 12
    assert report.details["phases_v>0"] == 6 and report.details["phases_v<0"] == 6
    # but 3 speeds do not determine a 4-parameter curve: said, not hidden
    assert report.flagged()
    assert any("confounded with" in report[n].note for n in report.flagged())


@pytest.fixture(scope="module")
def many_speeds():
    speeds = (0.003, 0.006, 0.012, 0.025, 0.05, 0.1)
    return closed_loop_traverses(SYMMETRIC, speeds=speeds, phase=0.4, seed=5)


def test_static_on_several_speeds_per_traverse(many_speeds):
    report, _ = _quiet(fit_static, many_speeds, axis=STAGE, min_samples=100)
    assert report.n_used == 24
    for name in ("Fc", "Fs", "vs", "viscous"):
        assert _rel(report[name].value, SYMMETRIC[name]) < 0.02, report[name]
        assert report[name].identified, report[name]
    assert report.usable


def test_static_default_start_converges_on_one_speed_per_traverse():
    data = closed_loop_traverses(
        SYMMETRIC, speeds=(0.004, 0.008, 0.015, 0.03, 0.06, 0.1), one_speed_per_traverse=True
    )
    report, _ = _quiet(fit_static, data, axis=STAGE, min_samples=100)
    assert report.n_used == 12 and report.usable
    assert _rel(report["viscous"].value, SYMMETRIC["viscous"]) < 0.02
    assert _rel(report["Fc"].value, SYMMETRIC["Fc"]) < 0.02
    # a start far off (negative viscous) still ends at the same minimum: the inverse
    # and grid starts run beside it
    bad, _ = _quiet(fit_static, data, axis=STAGE, min_samples=100, start={"viscous": -500.0})
    assert bad["viscous"].value == pytest.approx(report["viscous"].value, rel=1e-6)


def test_static_with_no_phases_is_unusable(sweep):
    with pytest.raises(UnusableFitError, match="usable constant-velocity plateaus"):
        _quiet(fit_static, sweep, axis=STAGE)


def test_output_error_from_a_start_30_percent_off(symmetric_loop):
    start = {"M": 0.8 * SYMMETRIC["M"], "Fc": 14.0, "Fs": 21.0, "vs": 0.013, "viscous": 70.0,
             "F0": 0.0}  # fmt: skip
    report, _ = _quiet(refine_output_error, symmetric_loop, start, segment=0.05)
    for name in ("M", "Fc", "Fs", "vs", "viscous"):
        assert _rel(report[name].value, SYMMETRIC[name]) < 0.03, report[name]
    assert report.residual_unit == "m" and report.usable
    assert report.details["residual_on"] == "position"


def test_output_error_default_start_is_the_inverse_fit(sweep):
    # velocity only (no position column): the residual is on the velocity
    report, _ = _quiet(refine_output_error, sweep, segment=0.2)
    assert report.residual_unit == "m/s"
    assert _rel(report["M"].value, TRUTH["M"]) < 0.05
    # one direction, 1-rpm steps: a wide Stribeck hump trades with the viscous slope
    # (a local minimum 7 % off); 10 %
    assert _rel(report["viscous"].value, TRUTH["viscous"]) < 0.10


@pytest.mark.parametrize("offset", [False, True], ids=["levels-only", "confounded-offset"])
def test_parameter_file_reproduces_the_fit(tmp_path, symmetric_loop, asymmetric_loop, offset):
    data, truth = (asymmetric_loop, TRUTH) if EXTENDED_MODELS else (symmetric_loop, SYMMETRIC)
    report, _ = _quiet(fit_inverse_dynamics, data, asymmetric=EXTENDED_MODELS, offset=offset)
    path = write_parameter_file(tmp_path / "p.yaml", [report])
    doc = read_parameter_file(path)
    terms = doc["identification"]["inverse"]["friction_terms"]
    # every fitted term is in the file: mass, offset, levels (per direction), viscous
    assert doc["axis"]["M"] == pytest.approx(report["M"].value)
    assert {"Fc", "Fs", "vs", "sigma2", *(["F0"] if offset else [])} <= set(terms)
    if EXTENDED_MODELS:
        # what the data determine: the levels hold the constant force (a fitted offset
        # beside levels per direction is confounded with them and written as 0)
        assert doc["friction"].get("F0", 0.0) == 0.0
        assert doc["friction"]["Fc"] == pytest.approx(truth["Fc"] + truth["F0"], rel=0.02)
        assert doc["friction"]["Fc_neg"] == pytest.approx(truth["Fc_neg"] - truth["F0"], rel=0.02)
    fr = dict(doc["friction"])
    cls = FRICTION_MODELS[fr.pop("model")]
    model = cls(**fr)
    # the file's model on the record's signals: the fit's residual
    sig = inverse_signals(data, None, cutoff_hz=report.details["cutoff_hz"],
                          decimate=report.details["decimate"],
                          min_speed=report.details["min_speed"])  # fmt: skip
    offset = 0.0 if "F0" in cls.model_fields else terms["F0"]
    friction = force_response(model, sig.time, sig.v)
    r = doc["axis"]["M"] * sig.a + friction + offset - sig.F
    rms = float(np.sqrt(np.mean(r**2)))
    assert rms == pytest.approx(report.residual_rms, rel=0.01)
    assert truth["M"] == pytest.approx(doc["axis"]["M"], rel=0.02)


def test_plant_coulomb_and_offset_are_written(plant):
    doc = write_parameter_file_doc(plant)
    assert doc["friction"]["model"] == "coulomb_viscous"
    assert doc["friction"]["Fc"] == pytest.approx(max(plant["Fc"].value, 1e-9))
    assert doc["identification"]["plant"]["friction_terms"]["F0"] == pytest.approx(
        plant["F0"].value
    )


def write_parameter_file_doc(report):
    from servogantry.identification import parameter_file

    return parameter_file([report])


def test_unusable_report_writes_no_file(tmp_path, negative_viscous_loop):
    report, _ = _quiet(fit_inverse_dynamics, negative_viscous_loop, asymmetric=False)
    with pytest.raises(ValueError, match="not usable"):
        write_parameter_file(tmp_path / "p.yaml", [report])
    assert not (tmp_path / "p.yaml").exists()


def test_dynamic_refuses_a_sliding_record(dynamic_data):
    slides = Stribeck(Fc=1e-3, Fs=2e-3, vs=1e-3)
    with pytest.raises(UnusableFitError, match="beyond the break-away level Fs"):
        fit_dynamic(dynamic_data, friction=slides)


def test_confounded_columns_are_named_with_no_interval():
    rng = np.random.default_rng(0)
    x = rng.normal(size=300)
    y = 2.0 + 3.0 * x + 0.01 * rng.normal(size=300)
    X = np.column_stack([np.ones(300), np.ones(300), x])  # "a" and "b" are one column twice
    names = ["a", "b", "c"]
    est, _, _ = _quiet(
        least_squares_fit, lambda p: X @ np.array([p[n] for n in names]) - y,
        dict.fromkeys(names, 1.0), units=dict.fromkeys(names, "N"),
        hints={"b": "a constant twice"},
    )[0]  # fmt: skip
    assert est["a"].status == NOT_IDENTIFIED and "confounded with b: a constant twice" in (
        est["a"].note
    )
    assert math.isinf(est["a"].high) and math.isinf(est["b"].stderr)
    assert est["c"].identified and est["c"].value == pytest.approx(3.0, rel=1e-3)


def test_negative_estimate_of_a_nonnegative_parameter_is_flagged():
    x = np.linspace(0.0, 1.0, 100)
    y = -0.5 * x + 0.2 + np.sin(40 * x) * 0.3
    est, _, _ = _quiet(
        least_squares_fit, lambda p: p["c"] * x + p["d"] - y, {"c": 1.0, "d": 0.0},
        units={"c": "N s/m", "d": "N"}, nonnegative=("c",),
    )[0]  # fmt: skip
    assert est["c"].value < 0 and est["c"].status == NOT_IDENTIFIED
    assert "non-physical" in est["c"].note


# the exit codes of identify (docs/identification.md)
@pytest.fixture(scope="module")
def records(tmp_path_factory, symmetric_loop, asymmetric_loop, sweep):
    d = tmp_path_factory.mktemp("records")
    symmetric_loop.write(d / "sym.csv")
    asymmetric_loop.write(d / "asym.csv")
    sweep.write(d / "sweep.csv")
    return d


def _identify(runner, *args):
    return runner.invoke(app, ["identify", *map(str, args), "--no-figures"])


def test_exit_0_when_every_parameter_is_identified(runner, records):
    out = records / "sym.yaml"
    done = _identify(runner, "inverse", records / "sym.csv", "--symmetric", "--out", out)
    assert done.exit_code == 0, done.output
    assert read_parameter_file(out)["identification"]["inverse"]["usable"] is True


def test_exit_3_when_some_parameter_is_flagged(runner, records):
    out = records / "asym.yaml"
    # levels per direction and an offset: confounded, flagged
    done = _identify(runner, "inverse", records / "asym.csv", "--offset", "--out", out)
    assert done.exit_code == 3, done.output
    ident = read_parameter_file(out)["identification"]["inverse"]
    assert "F0" in ident["not_identified"]
    assert ident["estimates"]["F0"]["status"] == NOT_IDENTIFIED
    assert "NOT IDENTIFIED" in done.output


def test_exit_4_when_the_fit_is_not_usable(runner, records):
    out = records / "none.yaml"
    done = _identify(runner, "static", records / "sweep.csv", "--out", out)
    assert done.exit_code == 4, done.output
    assert "not usable" in done.output and "plateaus" in done.output
    assert not out.exists()


def test_refine_and_start_on_the_command_line(runner, records):
    out = records / "refined.yaml"
    done = _identify(runner, "inverse", records / "sym.csv", "--symmetric", "--refine",
                     "--segment", "0.05", "--out", out)  # fmt: skip
    assert done.exit_code == 0, done.output
    doc = read_parameter_file(out)
    assert set(doc["identification"]) == {"inverse", "output_error"}
    assert doc["axis"]["M"] == pytest.approx(SYMMETRIC["M"], rel=0.02)
    # a given start (the static fit of this record's three speeds is not determined:
    # whether its search converges is chance, so the start is tried on the inverse fit)
    done = _identify(runner, "inverse", records / "sym.csv", "--symmetric", "--start",
                     "Fc=20,viscous=100", "--out", records / "s.yaml")  # fmt: skip
    assert done.exit_code == 0, done.output
    done = _identify(runner, "static", records / "sym.csv", "--start", "Fq=1",
                     "--out", records / "s.yaml")  # fmt: skip
    assert done.exit_code == 2 and "unknown parameter" in done.output


def test_figures_of_the_inverse_and_output_error_fits(symmetric_loop):
    from servogantry.identification import plot_fit

    inverse, _ = _quiet(fit_inverse_dynamics, symmetric_loop, asymmetric=False)
    refined, _ = _quiet(refine_output_error, symmetric_loop, inverse, segment=0.05)
    for report in (inverse, refined):
        fig = plot_fit(report)
        titles = " ".join(ax.get_title() for ax in fig.axes)
        assert report.experiment.replace("_", "-") in titles
        assert all(ax.get_ylabel() for ax in fig.axes)


def test_report_friction_uses_only_the_models_fields(symmetric_loop):
    report, _ = _quiet(fit_inverse_dynamics, symmetric_loop, offset=True)
    # the friction mapping holds every term (offset, v < 0 levels) ...
    assert {"F0", "Fc_neg", "Fs_neg", "sigma2_neg"} <= set(report.friction_fields)
    # ... the model is built from the fields its class has, before and after they grow
    model = report.friction
    assert isinstance(model, Stribeck)
    assert set(model.model_dump()) <= set(Stribeck.model_fields)


def test_estimate_status():
    from servogantry.identification import UNRELIABLE, Estimate

    e = Estimate("Fc", 20.0, 0.1, 19.8, 20.2, "N")
    assert e.status == "identified" and e.identified
    flagged = e.flagged(UNRELIABLE, "the halves disagree")
    assert flagged.status == UNRELIABLE and not flagged.identified
    assert flagged.record()["status"] == UNRELIABLE
    # NOT IDENTIFIED wins over UNRELIABLE, and a confounded value loses its interval
    worse = flagged.flagged(NOT_IDENTIFIED, "confounded", unbounded=True)
    assert worse.status == NOT_IDENTIFIED and math.isinf(worse.high)
    assert worse.flagged(UNRELIABLE, "again").status == NOT_IDENTIFIED
    with pytest.raises(ValueError, match=r"Estimate\.status"):
        Estimate("Fc", 1.0, 0.1, 0.9, 1.1, "N", status="fine")
