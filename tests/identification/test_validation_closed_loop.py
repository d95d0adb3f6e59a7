"""Closed-loop validation of a drive record (docs/validation.md): the record's own loop.

A synthetic record of a drive is made by an independent numpy loop (no servogantry
kernel): a 95 kg ball-screw stage with Coulomb and viscous friction, the drive's
cascade (position P, velocity PI on a low-pass filtered encoder difference, one
sample of output delay, +-10 V), 1 kHz, test pulses injected into the command and
a measured disturbance force. ``validate_model`` with the cascade and the drive's
settings replays it on the true model above 95 % (NRMSE of the position), clearly
worse with a wrong friction; a model without friction is refused.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from servogantry.cli.main import app
from servogantry.controllers import Cascade
from servogantry.errors import ParameterError
from servogantry.identification import validate_model
from servogantry.identification.data import ExperimentData
from servogantry.identification.validation import RecordReference, command_error

TS = 1e-3
N = 4000
AXIS = {"M": 95.0, "C": 0.0, "K": 0.0, "K_F": 50.0, "K_u": 2.0, "u_max": 10.0}
FRICTION = {"model": "coulomb_viscous", "Fc": 30.0, "sigma2": 80.0}
DRIVE = {"position_gain": 25.0, "velocity_gain": 90.0, "velocity_integral_time": 0.04,
         "velocity_filter_hz": 80.0, "delay_samples": 1}  # fmt: skip
TRUE = {"axis": AXIS, "friction": FRICTION}
RESOLUTION = 1e-7  # the encoder [m]


def _pulses(t):
    """+-1.5 V for 10 ms every 0.4 s, alternating sign [V]."""
    k = np.floor(t / 0.4)
    on = (t - 0.4 * k) < 0.01
    return np.where(on & (k > 0), 1.5 * np.where(k % 2 == 0, 1.0, -1.0), 0.0)


def _drive_record() -> ExperimentData:
    """The drive's loop and the stage, written out sample by sample in numpy."""
    t = TS * np.arange(N)
    ref = 2e-4 * np.sin(2 * np.pi * 0.5 * t)  # both directions
    ref_v = np.gradient(ref, TS)  # the set-point generator's velocity
    injection = _pulses(t)
    disturbance = 8.0 * np.sin(2 * np.pi * 0.7 * t)  # [N], e.g. a cable
    gain = AXIS["K_F"] * AXIS["K_u"]
    a = math.exp(-2 * math.pi * DRIVE["velocity_filter_hz"] * TS)
    x, v = 0.0, 0.0
    y_prev, v_f, integral, formed = 0.0, 0.0, 0.0, 0.0
    ys, us = np.empty(N), np.empty(N)
    for k in range(N):
        y = RESOLUTION * np.round(x / RESOLUTION)
        v_meas = 0.0 if k == 0 else (y - y_prev) / TS
        y_prev = y
        vd = DRIVE["position_gain"] * (ref[k] - y) + ref_v[k]
        v_f = a * v_f + (1 - a) * v_meas
        ev = vd - v_f
        c = DRIVE["velocity_gain"] * (ev + integral / DRIVE["velocity_integral_time"])
        limit = AXIS["u_max"] - injection[k]
        c_clipped = min(max(c, -AXIS["u_max"] - injection[k]), limit)
        if c_clipped == c:
            integral += TS * ev
        out, formed = formed, c_clipped  # one sample of output delay
        u = min(max(out + injection[k], -AXIS["u_max"]), AXIS["u_max"])
        ys[k], us[k] = y, u
        force = gain * u + disturbance[k]

        def rate(xx, vv, force=force):
            fr = FRICTION["Fc"] * np.sign(vv) + FRICTION["sigma2"] * vv
            return vv, (force - fr) / AXIS["M"]

        h = TS / 20
        for _ in range(20):  # RK4, the force held over the sample
            k1 = rate(x, v)
            k2 = rate(x + h / 2 * k1[0], v + h / 2 * k1[1])
            k3 = rate(x + h / 2 * k2[0], v + h / 2 * k2[1])
            k4 = rate(x + h * k3[0], v + h * k3[1])
            x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return ExperimentData(time=t, position=ys, command=us, reference=ref,
                          injection=injection, disturbance=disturbance,
                          source="drive.csv")  # fmt: skip


@pytest.fixture(scope="module")
def record():
    return _drive_record()


@pytest.fixture(scope="module")
def replays(record):
    true = validate_model(TRUE, record, controller=Cascade(**DRIVE))
    weak = validate_model({"axis": AXIS, "friction": {**FRICTION, "Fc": 3.0}}, record,
                          controller=Cascade(**DRIVE))  # fmt: skip
    return true, weak


def test_record_moves_both_ways_and_the_pulses_show(record):
    v = np.gradient(record.position, TS)
    assert v.max() > 5e-3 and v.min() < -5e-3
    assert np.ptp(record.position) > 3e-4


def test_true_model_replays_the_drive_loop_above_95_percent(replays):
    true, _ = replays
    assert true.mode == "closed" and true.controller["name"] == "cascade"
    assert true.inputs == {"reference": "column", "injection": "column", "disturbance": "column"}
    assert true.position_fit_percent > 95.0, true.position_fit_percent
    assert true.command_relative_error < 0.1, true.command_relative_error
    print(f"true model: position fit {true.position_fit_percent:.2f} %, command error "
          f"{100 * true.command_relative_error:.2f} %")  # fmt: skip


def test_wrong_friction_replays_clearly_worse(replays):
    true, weak = replays
    assert weak.position_fit_percent < true.position_fit_percent - 10.0
    assert weak.command_relative_error > 2.0 * true.command_relative_error
    print(f"Fc / 10: position fit {weak.position_fit_percent:.2f} %, command error "
          f"{100 * weak.command_relative_error:.2f} %")  # fmt: skip


def test_without_the_injected_pulses_the_replay_misses_them(record, replays):
    true, _ = replays
    bare = validate_model(TRUE, ExperimentData(time=record.time, position=record.position,
                                               command=record.command,
                                               reference=record.reference),
                          controller=Cascade(**DRIVE))  # fmt: skip
    assert bare.inputs == {"reference": "column"}
    assert bare.position_fit_percent < true.position_fit_percent - 10.0


def test_a_model_without_friction_is_refused_unless_none_is_said(record):
    with pytest.raises(ParameterError, match=r"no friction section: the replay needs the "
                                             r"stage's friction .* friction='none'"):  # fmt: skip
        validate_model({"axis": AXIS}, record, controller=Cascade(**DRIVE))
    bare = validate_model({"axis": AXIS}, record, controller=Cascade(**DRIVE), friction="none")
    assert "replayed without friction (friction 'none')" in bare.notes
    with pytest.raises(ParameterError, match="friction = 'zero': must be a friction model or"):
        validate_model({"axis": AXIS}, record, controller=Cascade(**DRIVE), friction="zero")


def test_friction_fields_left_to_defaults_are_named(record):
    result = validate_model({"axis": AXIS, "friction": {"model": "coulomb_viscous",
                                                        "sigma2": 80.0}},
                            record, controller=Cascade(**DRIVE))  # fmt: skip
    assert any("defaults used: Fc = 1.0" in note for note in result.notes), result.notes


def test_record_reference_and_command_error():
    ref = RecordReference(position=(0.0, 1.0, 4.0, 9.0), Ts=0.5)
    got = ref.sample(np.array([0.0, 0.5, 1.0, 1.5, 9.0]))
    np.testing.assert_allclose(got[:, 0], [0.0, 1.0, 4.0, 9.0, 9.0])
    np.testing.assert_allclose(got[1, 1], (4.0 - 0.0) / 1.0)  # central difference
    assert command_error([1.0, -1.0], [1.0, -1.0]) == 0.0
    assert command_error([3.0, 4.0], [0.0, 0.0]) == 1.0
    with pytest.raises(ParameterError, match=r"RecordReference\.position"):
        RecordReference(position=(1.0,), Ts=1e-3)


def test_cli_replays_the_drive_loop_with_set_controller(record, tmp_path):
    from typer.testing import CliRunner

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(TRUE))
    log = record.write(tmp_path / "drive.csv")
    sets = [f"--set=controller.{k}={v}" for k, v in DRIVE.items()]
    done = CliRunner().invoke(app, ["validate", str(params), str(log), "--controller", "cascade",
                                    *sets, "--out", str(tmp_path / "v")])  # fmt: skip
    assert done.exit_code == 0, done.output
    doc = json.loads((tmp_path / "v" / "validate.json").read_text())
    assert doc["mode"] == "closed" and doc["position_fit_percent"] > 95.0
    assert doc["controller"]["position_gain"] == 25.0 and doc["controller"]["delay_samples"] == 1
    assert doc["inputs"]["injection"] == "column"
    assert 0.0 <= doc["command_relative_error"] < 0.1
    assert "||u - u_m|| / ||u||" in done.output
    assert (tmp_path / "v" / "validate.png").is_file()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "controller.delay_samples=9"], "Cascade.delay_samples = 9: input should be "
                                                  "less than or equal to 8"),
        (["--set", "controller.position_gain=-1"], "Cascade.position_gain = -1: input should be "
                                                   "greater than 0"),
        (["--set", "controller.gain=1"], "Cascade.gain"),
        (["--friction", "zero"], "--friction 'zero': the only value is none"),
    ],
)  # fmt: skip
def test_cli_refuses_bad_settings_naming_them(record, tmp_path, args, message):
    from typer.testing import CliRunner

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(TRUE))
    log = record.write(tmp_path / "drive.csv")
    done = CliRunner().invoke(app, ["validate", str(params), str(log), "--controller", "cascade",
                                    *args, "--out", str(tmp_path / "v")])  # fmt: skip
    assert done.exit_code == 2
    assert message in " ".join(done.output.split()), done.output


def test_cli_refuses_a_model_without_friction(record, tmp_path):
    from typer.testing import CliRunner

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"axis": AXIS}))
    log = record.write(tmp_path / "drive.csv")
    args = ["validate", str(params), str(log), "--controller", "cascade", "--no-figures",
            "--out", str(tmp_path / "v")]  # fmt: skip
    done = CliRunner().invoke(app, args)
    assert done.exit_code == 2
    text = " ".join(done.output.split())
    assert "has no friction section" in text and "--friction none" in text
    assert CliRunner().invoke(app, [*args, "--friction", "none"]).exit_code == 0
