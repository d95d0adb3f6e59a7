"""Parameter files (identification/fitting/parameter_files.py) of the fit chain."""

from __future__ import annotations

import pytest
import yaml

from servogantry import LuGre
from servogantry.identification import parameter_file, read_parameter_file, write_parameter_file
from servogantry.simulation.scenario import Scenario, apply_parameter_file


def test_parameter_file_round_trip(tmp_path, plant, static, dynamic):
    path = write_parameter_file(tmp_path / "params.yaml", [plant, static[0], dynamic[0]])
    doc = yaml.safe_load(path.read_text())
    # plain YAML floats, read back as floats by the safe loader
    assert isinstance(doc["axis"]["M"], float) and isinstance(doc["friction"]["beta0"], float)
    assert doc["friction"]["model"] == "lugre"
    assert set(doc["identification"]) == {"plant", "static", "dynamic"}
    est = doc["identification"]["static"]["estimates"]["Fc"]
    assert est["low"] <= est["value"] <= est["high"] and est["identified"] is True
    assert read_parameter_file(path) == doc
    # servogantry run --params accepts it: the scenario's stage becomes the identified one
    sc = apply_parameter_file(Scenario(), path)
    assert pytest.approx(plant["M"].value) == sc.axis.M
    assert isinstance(sc.friction, LuGre)
    assert sc.friction.beta1 == pytest.approx(dynamic[0]["beta1"].value)


def test_static_result_updates_an_existing_lugre(static):
    base = {"friction": {"model": "lugre", "sigma0": 1e5, "beta0": 2e5, "beta1": 100.0}}
    doc = parameter_file([static[0]], base=base)
    fr = doc["friction"]
    assert fr["model"] == "lugre" and fr["beta1"] == 100.0
    # steady-state level beta0/sigma0 Fc equals the measured Fc
    assert fr["beta0"] / fr["sigma0"] * fr["Fc"] == pytest.approx(static[0]["Fc"].value)
