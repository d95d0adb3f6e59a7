"""``servogantry identify plant RECORD.yaml`` (cli/identify.py with records/).

Spec: the command takes a record file where it takes a data file; the parameter
file it writes carries the record's provenance under
``identification.<experiment>.record`` (files, SHA-256, conversions, offsets,
tares, grid); a bad record file exits 2 with the reader's message.
"""

from __future__ import annotations

import hashlib
import warnings

import pytest
import yaml
from records_helpers import REL, clean_reference, tared_load_cell, write_record
from text import flat

from servogantry.cli.main import app
from servogantry.identification import fit_plant


def _identify(runner, record, out):
    done = runner.invoke(app, ["identify", "plant", str(record), "--no-figures",
                               "--out", str(out)])  # fmt: skip
    return done


def test_identify_plant_from_a_record_file_writes_its_provenance(runner, short_plant, tmp_path):
    record = tared_load_cell(tmp_path, short_plant)
    out = tmp_path / "p.yaml"
    done = _identify(runner, record, out)
    # 1 s of record does not bound the small damping C: exit 3, the file written with the flag
    assert done.exit_code == 3, done.output
    assert "plant fit: record.yaml" in flat(done.output)
    params = yaml.safe_load(out.read_text())
    plant = params["identification"]["plant"]
    assert plant["estimates"]["C"]["status"] == "NOT IDENTIFIED"
    assert plant["data"] == "record.yaml"
    rec = plant["record"]
    assert rec["record"] == "record.yaml"
    assert [f["path"] for f in rec["files"]] == ["encoder.csv", "cell.csv"]
    for f in rec["files"]:
        assert f["sha256"] == hashlib.sha256((tmp_path / f["path"]).read_bytes()).hexdigest()
    cell = rec["files"][1]
    assert cell["conversions"]["force"] == {"unit": "V", "scale": "-200 N/V", "factor": -200.0,
                                            "to": "N"}  # fmt: skip
    assert cell["offset_s"] == pytest.approx(0.15, rel=1e-12)
    assert cell["tare"]["force"]["samples"] == 90
    assert rec["grid"]["from"] == "encoder.csv" and "interpolation" in rec["grid"]
    # the estimates are those of the clean record (the API's fit of the SI file)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = fit_plant(clean_reference(tmp_path, short_plant, "force"))
    for key in ("M", "K"):
        assert params["axis"][key] == pytest.approx(ref[key].value, rel=REL), key
    assert plant["n_used"] == ref.n_used


def test_identify_plant_from_a_bad_record_file_exits_2_naming_it(runner, short_plant, tmp_path):
    tared_load_cell(tmp_path, short_plant)
    record = write_record(tmp_path, {"path": "encoder.csv"},
                          {"path": "cell.csv", "columns": {"time": "t [s]", "force": "F [V]"},
                           "units": {"force": "m"}})  # fmt: skip
    out = tmp_path / "p.yaml"
    done = _identify(runner, record, out)
    assert done.exit_code == 2, done.output
    expected = "record.yaml: files[1]: cell.csv: force (column 'F [V]'): unit 'm' gives m, which is"
    assert expected in flat(done.output)
    assert "Traceback" not in done.output
    assert not out.exists()
