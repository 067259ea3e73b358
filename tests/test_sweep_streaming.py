"""The sweep's tables from ``trials.jsonl`` in chunks equal the whole-table ones byte for byte, the sweep
runs its trials in bounded batches and keeps no rows, and the task grid agrees with the task order
(issue 14: a 10^5-trial sweep does not grow the sweep's process with its trials)."""

import json
import random
import shutil
import tracemalloc

import pandas as pd
import pytest

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.study import sweep as sweep_module
from lavqa_sumo.study.records import RECORDS_FILE, TrialRecords
from lavqa_sumo.study.report import summary_markdown
from lavqa_sumo.study.sweep import FigureOptions, SweepConfig, load_scenarios, run_sweep
from lavqa_sumo.study.tables import (
    TaskGrid,
    build_tables,
    csv_text,
    index_records,
    iter_trial_chunks,
    load_trials_frame,
    summarise,
)
from lavqa_sumo.study.tasks import build_tasks, iter_tasks, task_key_of

CONFIG = SweepConfig(
    scenarios=("merge", "left_turn"),
    methods=("proceed", "baseline", "lavqa", "zero_latency"),
    latency_ms=(400.0, 200.0),  # not ascending: trials.csv sorts them
    trials=4,
    seed=11,
    workers=2,
    # the former default's protocol, whose operators collide too: the edits below need collisions to edit
    operator=OperatorSpec(trigger="instance", yield_mode="withhold", baseline_view="stale"),
)


@pytest.fixture(scope="module")
def real_sweep(tmp_path_factory):
    """A real small sweep (64 rows, a latency-free and a latency-bound method, a baseline to pair with, one
    trial killed by a segfault)."""
    out = tmp_path_factory.mktemp("streaming") / "out"
    mp = pytest.MonkeyPatch()
    mp.setenv("LAVQA_SUMO_FAULT", "merge:baseline:1")
    try:
        result = run_sweep(CONFIG, out, figures=FigureOptions(study=False))
    finally:
        mp.undo()
    assert result.failed == 2 and result.rows == 64  # the baseline's trial 1 at both latencies
    return out, result


def _whole_tables(folder, config):
    """The tables as the sweep computed them before: every row in memory."""
    trials = load_trials_frame(TrialRecords(folder), config, load_scenarios(config))
    return trials, summarise(trials)


def _check_chunked_equal_whole(folder, config, tmp_path, chunk_rows):
    scenarios = load_scenarios(config)
    grid = TaskGrid(config, [s.name for s in scenarios])
    records = TrialRecords(folder)
    trials, summary = _whole_tables(folder, config)
    assert len(trials) > chunk_rows  # several chunks
    index = index_records(records, grid, tables=True)
    chunks = list(iter_trial_chunks(records, grid, index, chunk_rows))
    assert len(chunks) == -(-len(trials) // chunk_rows) and max(len(c) for c in chunks) == chunk_rows
    pd.testing.assert_frame_equal(pd.concat(chunks), trials)  # each chunk a slice of the whole table
    tables = build_tables(records, grid, tmp_path / "trials.csv", chunk_rows=chunk_rows)
    assert (tmp_path / "trials.csv").read_text() == csv_text(trials)  # the whole table, at the CSV precision
    pd.testing.assert_frame_equal(tables.summary, summary)
    assert tables.summary.to_csv(index=False) == summary.to_csv(index=False)
    assert summary_markdown(tables.summary) == summary_markdown(summary)
    bad = trials["error"] != ""
    assert (tables.rows, tables.failed) == (len(trials), int(bad.sum()))
    assert tables.first_error == (trials.loc[bad, "error"].iloc[0] if bad.any() else "")
    return tables, trials, summary


@pytest.mark.parametrize("chunk_rows", [7, 1])
def test_chunked_tables_equal_the_whole_table_ones_on_a_real_sweep(real_sweep, tmp_path, chunk_rows):
    out, result = real_sweep
    tables, trials, summary = _check_chunked_equal_whole(out, CONFIG, tmp_path, chunk_rows)
    # and the sweep's own files are those tables
    assert (out / "trials.csv").read_text() == csv_text(trials)
    assert (out / "summary.csv").read_text() == csv_text(summary)
    assert (out / "summary.md").read_text() == summary_markdown(summary) + "\n"
    assert summary["mcnemar_p"].notna().any() and summary["failed"].sum() == 2
    # the figures' choice of trial from the few rows kept equals the one from the whole table
    from lavqa_sumo.study.analysis import representative_trial

    for name in CONFIG.scenarios:
        assert representative_trial(tables.representative, name) == representative_trial(trials, name)
    assert len(tables.representative) <= 2 * len(CONFIG.scenarios)


def test_trials_are_read_from_the_records_only_when_asked_for(real_sweep):
    out, result = real_sweep
    assert result._trials is None  # not held by the sweep
    assert csv_text(result.trials) == (out / "trials.csv").read_text()
    assert result.failed == int((result.trials["error"] != "").sum()) == 2


def test_shuffled_duplicated_stale_and_torn_records_and_whom_columns(real_sweep, tmp_path):
    """Records in any order (workers finish in any order), a key met twice (its first record counts),
    keys of another sweep, a torn last line, and first contacts with other road users (the summary's
    "hit first" columns): the chunked tables still equal the whole-table ones."""
    out, _ = real_sweep
    folder = tmp_path / "edited"
    folder.mkdir()
    shutil.copy(out / "run.json", folder)
    lines = (out / RECORDS_FILE).read_text().splitlines()
    rng = random.Random(5)
    rng.shuffle(lines)
    edited = []
    for i, line in enumerate(lines):
        rec = json.loads(line)
        for row in rec["rows"]:
            if row.get("collided") and i % 3 == 0:
                row["collision_with"] = f"car{i}"
                row["collision_with_class"] = "pedestrian" if i % 2 else "passenger"
        edited.append(json.dumps(rec))
    first = json.loads(edited[0])
    twice = json.loads(edited[0])
    for row in twice["rows"]:
        row["collided"] = not row.get("collided")  # a second record of the same key: ignored
    stale = json.loads(edited[1])
    name, method, _, lats = stale["key"].rsplit("|", 3)
    stale["key"] = f"{name}|{method}|99|{lats}"  # a trial this sweep does not have
    other = {**stale, "key": f"town|{method}|0|{lats}"}  # a scenario it does not have
    edited[3:3] = [json.dumps(twice), json.dumps(stale), json.dumps(other)]
    (folder / RECORDS_FILE).write_text("\n".join(edited) + '\n{"key": "merge|proceed|0|400,200", "rows": [{"sc')
    tables, trials, summary = _check_chunked_equal_whole(folder, CONFIG, tmp_path, 7)
    others = [json.loads(v) for v in summary["collisions_others"]]
    assert any("pedestrian" in o for o in others) and any("passenger" in o for o in others)
    assert "Hit first" in summary_markdown(tables.summary)
    assert (folder / RECORDS_FILE).read_text().endswith("\n")  # the torn line was cut off
    kept = TrialRecords(folder).load()[first["key"]]  # the first record of the key, not the second
    assert [r.get("collided") for r in kept] == [r.get("collided") for r in first["rows"]]
    assert len(trials) == 64


@pytest.mark.sumo
def test_the_sweep_runs_in_bounded_batches_with_the_same_results(tmp_path, monkeypatch):
    from lavqa_sumo.study import executor

    cfg = SweepConfig(scenarios=("merge",), methods=("proceed",), latency_ms=(300.0,), trials=5, seed=3, workers=2)
    whole = run_sweep(cfg, tmp_path / "whole", figures=FigureOptions(study=False))
    sizes = []
    real = executor.run_isolated

    def spy(items, *args, **kwargs):
        sizes.append(len(items))
        return real(items, *args, **kwargs)

    monkeypatch.setattr(executor, "run_isolated", spy)
    monkeypatch.setattr(sweep_module, "BATCH_TASKS", 2)
    batched = run_sweep(cfg, tmp_path / "batched", figures=FigureOptions(study=False))
    assert sizes == [2, 2, 1] and batched.runs_done == 5
    for name in ("trials.csv", "summary.csv", "summary.md"):
        assert (tmp_path / "batched" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    pd.testing.assert_frame_equal(batched.trials, whole.trials)


def test_the_task_grid_agrees_with_the_task_order():
    cfg = SweepConfig(
        scenarios=("merge", "left_turn"),
        methods=("zero_latency", "baseline", "proceed"),
        latency_ms=(300.0, 100.0, 200.0),
        trials=3,
    )
    scenarios = load_scenarios(cfg)
    grid = TaskGrid(cfg, [s.name for s in scenarios])
    tasks = list(iter_tasks(cfg, scenarios))
    assert [task_key_of(t) for t in tasks] == [task_key_of(t) for t in build_tasks(cfg, scenarios)]
    assert grid.n_tasks == len(tasks) == 2 * 3 * (1 + 3 + 1)
    rows = []
    for pos, t in enumerate(tasks):
        where = grid.locate(task_key_of(t))
        assert where is not None and grid.task_position(*where) == pos and grid.key(*where) == task_key_of(t)
        for i, (row_pos, lat) in enumerate(zip(grid.row_positions(*where), t.rows_latencies_ms)):
            assert grid.row_in_record(row_pos) == i
            rows.append((row_pos, (t.scenario.name, cfg.methods.index(t.method), lat, t.trial)))
    order = {n: i for i, n in enumerate(cfg.scenarios)}
    by_table = sorted(rows, key=lambda r: (order[r[1][0]], *r[1][1:]))
    assert [p for p, _ in by_table] == list(range(grid.n_rows))  # row positions: the order of trials.csv
    for key in ("merge|proceed|07|300,100,200", "merge|baseline|0|300,100,200", "merge|proceed|3|300,100,200"):
        assert grid.locate(key) is None  # not canonical, a latency-bound method with all latencies, out of range
    for key in ("merge|baseline|0|250", "town|proceed|0|300,100,200", "merge|lavqa|0|300", "junk"):
        assert grid.locate(key) is None


def _synthetic(folder, source, trials):
    """``trials`` records of one cell (``proceed``, 300 ms) made of ``source``'s proceed rows."""
    rows = [
        json.loads(line)["rows"][0]
        for line in (source / RECORDS_FILE).read_text().splitlines()
        if json.loads(line)["key"].startswith("left_turn|proceed|")
    ]
    folder.mkdir()
    with open(folder / RECORDS_FILE, "w") as f:
        for i in range(trials):
            row = {**rows[i % len(rows)], "trial": i, "latency_ms": 300.0}
            f.write(json.dumps({"key": f"left_turn|proceed|{i}|300", "rows": [row]}) + "\n")


def test_the_summary_stage_holds_a_few_bytes_per_row(real_sweep, tmp_path):
    """Python's allocations while the tables of 300 and of 3000 rows are made, in chunks of 100 rows:
    the difference is a few bytes per row (the index and the averaged columns), not the rows (about
    5 KB each in memory)."""
    out, _ = real_sweep
    peaks = {}
    for n in (300, 3000):
        cfg = SweepConfig(scenarios=("left_turn",), methods=("proceed",), latency_ms=(300.0,), trials=n)
        _synthetic(tmp_path / f"s{n}", out, n)
        grid = TaskGrid(cfg, ["left_turn"])
        tracemalloc.start()
        tables = build_tables(TrialRecords(tmp_path / f"s{n}"), grid, tmp_path / f"s{n}" / "trials.csv", 100)
        peaks[n] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert tables.rows == n and int(tables.summary["trials"].iloc[0]) == n
    per_row = (peaks[3000] - peaks[300]) / 2700
    assert per_row < 300, f"{per_row:.0f} bytes per row"
