"""The result store (sweeps/store.py): atomic parts, resume, merge, refusal of another sweep.

Spec: chunks are Parquet part files in ``<out>.parts/`` written atomically,
with a manifest holding the sweep digest; reopening skips the run_ids
already there (and drops leftovers of interrupted writes); finishing merges
the parts sorted by run_id into ``<out>``, each run once, and removes the
folder; a different sweep against the same output is refused unless
overwriting. These tests use synthetic rows (no simulation).
"""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from servogantry.simulation.batch import METRIC_NAMES
from servogantry.sweeps.spec import parse_sweep
from servogantry.sweeps.store import MANIFEST, TRACE_COLUMNS, ResultStore, StoreError, read_record

SWEEP = {
    "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1, "seed": 2,
    "samples": 3, "grid": {"gains.asmc.l0": [10, 20]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}},
}  # fmt: skip


def _rows(spec, ids):
    runs = {r["run_id"]: r for r in spec.iter_runs()}
    out = []
    for i in ids:
        run = runs[i]
        out.append({
            "run_id": i, "scenario": run["scenario"], "controller": run["controller"],
            "sample": run["sample"], **run["params"],
            **{m: float(i) for m in METRIC_NAMES},
            "status": "OK", "reason": "", "samples": 1000, "rhs_evaluations": 40_000,
        })  # fmt: skip
    return out


@pytest.fixture
def spec():
    return parse_sweep(SWEEP)


def test_resume_and_merge(tmp_path, spec):
    out = tmp_path / "r.parquet"
    store = ResultStore(out, spec)
    assert store.total == 9 and store.remaining == 9
    store.write(_rows(spec, [3, 4, 5]))
    store.write(_rows(spec, [0, 1]))
    assert json.loads((store.parts / MANIFEST).read_text())["digest"] == spec.digest()
    # a killed write leaves at most a temporary file: it is dropped on reopening
    (store.parts / ".tmp-0123-part-000000006-dead.parquet").write_bytes(b"PAR1 half")
    again = ResultStore(out, spec)
    assert again.done == {0, 1, 3, 4, 5} and again.remaining == 4
    assert not list(again.parts.glob(".tmp-*"))
    with pytest.raises(StoreError, match=r"5 rows for 9 runs \(missing run_ids \[2, 6, 7, 8\]\)"):
        again.finish()
    again.write(_rows(spec, [8, 2, 6, 7]))
    table = again.finish()
    assert not again.parts.exists()
    assert table.column("run_id").to_pylist() == list(range(9))
    frame = pq.read_table(out).to_pandas()
    assert frame["run_id"].tolist() == list(range(9))
    assert frame["gains.asmc.l0"].isna().tolist() == [True] * 3 + [False] * 6
    assert read_record(out)["digest"] == spec.digest()
    assert ResultStore(out, spec).finished  # rerunning: nothing to do


def test_duplicate_chunk_is_merged_once(tmp_path, spec):
    store = ResultStore(tmp_path / "r.parquet", spec)
    store.write(_rows(spec, range(9)))
    store.write(_rows(spec, [4, 5]))
    assert store.finish().column("run_id").to_pylist() == list(range(9))


def test_unreadable_part_is_redone(tmp_path, spec):
    store = ResultStore(tmp_path / "r.parquet", spec)
    store.write(_rows(spec, [0, 1]))
    (store.parts / "part-000000005-deadbeef.parquet").write_bytes(b"not parquet")
    assert ResultStore(tmp_path / "r.parquet", spec).done == {0, 1}


def test_another_sweep_is_refused(tmp_path, spec):
    out = tmp_path / "r.parquet"
    ResultStore(out, spec).write(_rows(spec, [0]))
    other = parse_sweep({**SWEEP, "seed": 3})
    with pytest.raises(StoreError, match=r"different sweep.*--overwrite"):
        ResultStore(out, other)
    store = ResultStore(out, other, overwrite=True)
    assert store.done == set()
    store.write(_rows(other, range(9)))
    store.finish()
    with pytest.raises(StoreError, match="different sweep"):
        ResultStore(out, spec)  # the finished file of another sweep
    assert ResultStore(out, spec, overwrite=True).remaining == 9
    assert not out.exists()


def test_trace_columns_survive_resume(tmp_path):
    spec = parse_sweep({"controllers": ["pd"], "duration": 0.1, "trace_every": 500,
                        "grid": {"axis.M": [0.9, 1.1]}})  # fmt: skip
    rows = _rows(spec, [0, 1])
    for row in rows:
        row |= {name: [0.0, float(row["run_id"])] for name in TRACE_COLUMNS}
    store = ResultStore(tmp_path / "t.parquet", spec)
    store.write(rows[:1])
    again = ResultStore(tmp_path / "t.parquet", spec)
    assert again.done == {0}
    again.write(rows[1:])
    table = again.finish()
    assert table.column("trace.command").to_pylist() == [[0.0, 0.0], [0.0, 1.0]]
