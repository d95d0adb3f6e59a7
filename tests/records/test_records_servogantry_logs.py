"""servogantry's own CSV logs with a leading ``#`` metadata line read back.

``servogantry experiment ... --out FILE.csv`` (``ExperimentData.write``) writes
``# {json metadata}`` as the first line, then the header and the rows. The
shared reader must take that line for metadata, not for the header: the
columns are the writer's, every value comes back exactly (``%.17g``), and the
JSON is the record's metadata. The same with the shortest and the widest
metadata lines, and with the header's names as the only other text.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from servogantry.records import read_record
from servogantry.records.text import detect_layout

QUANTITIES = {"time": "s", "position": "m", "command": "V"}


@pytest.fixture(scope="module")
def written(tmp_path_factory, short_plant):
    path = tmp_path_factory.mktemp("own") / "plant.csv"
    short_plant.write(path)
    return short_plant, path


def test_the_metadata_line_is_not_the_header(written):
    data, path = written
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# {") and json.loads(first[2:]) == data.metadata
    layout = detect_layout(path)
    assert layout.names == ("time", "position", "command")
    assert layout.data_line == 2 and layout.comments == (first,)


def test_a_servogantry_csv_log_reads_back_exactly(written):
    data, path = written
    record = read_record(path, QUANTITIES, required=set(QUANTITIES))
    for name in QUANTITIES:
        np.testing.assert_array_equal(record.columns[name], getattr(data, name))
    assert record.metadata == data.metadata
    assert record.metadata["experiment"] == "plant"


@pytest.mark.parametrize(
    "metadata",
    [
        {},  # "# {}": one field
        {"experiment": "plant", "virtual": True, "note": "x"},  # as wide as the data, text
        {"a": [1.0, 2.0], "b": 3},  # as wide as the data, with numbers
    ],
)
def test_metadata_lines_of_any_width_are_metadata(tmp_path, short_plant, metadata):
    data = replace(short_plant, metadata=metadata)
    path = data.write(tmp_path / "log.csv")
    record = read_record(path, QUANTITIES, required=set(QUANTITIES))
    np.testing.assert_array_equal(record.columns["position"], data.position)
    assert record.metadata == metadata
