"""A sweep's tables from its records, in chunks (at the edge: pandas lives here).

``trials.csv``, ``summary.csv`` and the figures' choice of trial are computed from ``trials.jsonl``
(:mod:`lavqa_sumo.study.records`) without holding the sweep's rows: the sweep's process holds one chunk
of rows (:data:`CHUNK_ROWS`) and a few numbers per trial, whatever the number of trials.

1. :func:`index_records` reads the records once, line by line: which trial runs are done (one byte per
   run of the sweep, also what a resume needs), where each row of ``trials.csv`` starts in the file
   (:class:`TaskGrid`; 8 bytes per row, in the table's order: scenario, method, latency ascending,
   trial), and the table's columns and their types (the distinct row layouts and one sample of each
   type of value per column: the types pandas gives the whole table, :func:`trials_frame`).
2. :func:`iter_trial_chunks` reads the rows in the table's order, :data:`CHUNK_ROWS` at a time, each
   chunk a slice of the table :func:`trials_frame` builds in memory (same columns, types, index).
3. :class:`StreamingSummary` folds the chunks into per-cell (scenario, latency, method) counts; it keeps
   of each trial only what a statistic needs trial by trial: the two float columns it averages and the
   time lost (24 bytes a trial: a float mean depends on the order of its sum, and the tables are kept
   byte for byte) and, where a baseline is in the sweep, the trial number and its collision (9 bytes a
   trial: the paired comparison matches trials and bootstraps over them).

:func:`summarise` and :func:`trials_frame` are the same tables from an in-memory DataFrame (the
reference the chunked ones are tested against: ``tests/test_sweep_streaming.py``).

The CSV files are written at a stated precision (:func:`csv_text`: :data:`CSV_FLOAT_DIGITS`,
:data:`CSV_COLUMN_DECIMALS`); the records and the in-memory tables keep every bit.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from lavqa_sumo.core.files import atomic_path
from lavqa_sumo.decision.methods import REGISTRY
from lavqa_sumo.study.records import TrialRecords, task_key
from lavqa_sumo.study.stats import wilson_interval

__all__ = [
    "CHUNK_ROWS",
    "CSV_FLOAT_DIGITS",
    "CSV_COLUMN_DECIMALS",
    "JUDGED",
    "TaskGrid",
    "RecordIndex",
    "SweepTables",
    "index_records",
    "iter_trial_chunks",
    "StreamingSummary",
    "build_tables",
    "csv_text",
    "load_trials_frame",
    "summarise",
    "trials_frame",
]

CHUNK_ROWS = 500
"""Rows of ``trials.csv`` read, written and summarised at a time."""

CSV_FLOAT_DIGITS = 10
"""Significant digits of the floats a sweep writes to its CSV tables (``trials.csv``, ``summary.csv``,
``detection_delays.csv``; :func:`csv_text`). The compiled kernels (numba) are built for the host CPU, and the numpy
references (``LAVQA_SUMO_JIT=0``) and numba's interpreted kernels (``NUMBA_DISABLE_JIT=1``) round differently again
(but for the tracker's step, which has one arithmetic everywhere), so the last bits of a float differ from one
machine or kernel to another (1e-16 relative, e.g. a ``min_distance_m`` by 8.9e-16 on another machine:
``docs/performance.md``). At 10 digits such a difference shows only in a value within about 1e-15 of a rounding
boundary (about 1 value in 10^5), and every digit the study means is kept: times on SUMO's 0.01 s grid, positions of
a few hundred metres to 1e-7 m, rates, intervals and p-values to 10 significant digits (0.8748524849), far below what
a trial's noise resolves. A value is written as the shortest decimal that reads back as the rounded value, as pandas
writes any float (``200.0``, ``16.67``, ``1e-05``, ``inf``): a file reads back with the same column types, and a
value that needs no more digits is written as before."""

CSV_COLUMN_DECIMALS = {"peak_perceived_risk": 6}
"""Columns written rounded to a number of decimals instead (then as :data:`CSV_FLOAT_DIGITS`): the trial's
largest perceived collision probability, to the 6 decimals at which ``question_log`` holds each question's
(its JSON is written as it is). It comes through the obstacle tracker, whose CTRV EKF carries a difference of
the last bit forward and amplifies it (the Jacobian's yaw-rate column, ``v dt cos(th2) / w - v (sin th2 -
sin th) / w^2``, cancels at a small yaw rate ``w``): to 4.9e-7 between two machines (``docs/performance.md``),
so its digits past about the sixth decimal are rounding noise. At 6 decimals a difference ``d`` still shows in
about ``d / 1e-6`` of the values (those near a rounding boundary), in some of another machine's. Between the
compiled and the uncompiled kernels on one machine the tracker's step has the same bits
(:func:`lavqa_sumo.risk.tracking.ctrv_ekf_step` runs as Python with the compiled kernel's arithmetic and
LAPACK routine), so nothing is amplified: the perceived risks differ by about 1e-15 relative, which 6
decimals hide but in about 1 value in 10^9 (before, with the numpy filter as the fallback: up to 2.3e-8,
which showed in about 1 % of the question log's risks; ``tests/test_csv_precision.py``)."""

JUDGED = ("collided", "completed", "sumo_collision", "time_to_complete_s", "min_distance_m")
"""The judge's columns the summary reads; a failed trial's row has none of them."""

_CELL = ["scenario", "latency_ms", "method"]


class TaskGrid:
    """Where each trial run and each row of a sweep sits.

    A run's *task position* is its place in the order the sweep runs them
    (:func:`~lavqa_sumo.study.tasks.iter_tasks`: scenario, trial, method, latency); a row's *row
    position* is its place in ``trials.csv`` (scenario and method in the sweep's order, latency
    ascending, trial). :meth:`locate` reads a record's key (:func:`~lavqa_sumo.study.records.task_key`).
    """

    def __init__(self, config, names: list[str]):
        self.names = list(names)
        self.methods = tuple(config.methods)
        self.latencies_ms = tuple(float(v) for v in config.latency_ms)
        self.trials = int(config.trials)
        n_lat = len(self.latencies_ms)
        self._free = [REGISTRY[m].latency_free for m in self.methods]
        self._method_offset: list[int] = []
        per_trial = 0
        for free in self._free:
            self._method_offset.append(per_trial)
            per_trial += 1 if free else n_lat
        self._per_trial = per_trial
        self.n_tasks = len(self.names) * self.trials * per_trial
        """Trial runs of the sweep."""
        self.n_rows = len(self.names) * len(self.methods) * n_lat * self.trials
        """Rows of its ``trials.csv`` when every run is done."""
        by_rank = sorted(range(n_lat), key=lambda j: self.latencies_ms[j])
        self._by_rank = by_rank  # the latency (index in the sweep's list) of each rank, ascending
        self._rank = [by_rank.index(j) for j in range(n_lat)]
        self._scenario = {n: i for i, n in enumerate(self.names)}
        self._method = {m: i for i, m in enumerate(self.methods)}
        self._latency: dict[str, int] = {}
        for j, v in enumerate(self.latencies_ms):
            self._latency.setdefault(f"{v:g}", j)
        self._all_latencies = ",".join(f"{v:g}" for v in self.latencies_ms)

    def locate(self, key: str) -> tuple[int, int, int, int] | None:
        """``(scenario, method, latency, trial)`` indices of a run of this sweep (latency: index in the
        sweep's list, -1 for a latency-free method's run, which stands for all); None for a key that is
        no run of this sweep."""
        parts = key.rsplit("|", 3)
        if len(parts) != 4:
            return None
        name, method, trial, lats = parts
        s, m = self._scenario.get(name), self._method.get(method)
        if s is None or m is None or not trial.isdigit() or str(int(trial)) != trial:
            return None
        t = int(trial)
        if t >= self.trials:
            return None
        if self._free[m]:
            if lats != self._all_latencies:
                return None
            return s, m, -1, t
        j = self._latency.get(lats)
        return None if j is None else (s, m, j, t)

    def task_position(self, s: int, m: int, j: int, t: int) -> int:
        """The run's place in :func:`~lavqa_sumo.study.tasks.iter_tasks`."""
        return (s * self.trials + t) * self._per_trial + self._method_offset[m] + max(j, 0)

    def row_positions(self, s: int, m: int, j: int, t: int) -> list[int]:
        """The places in ``trials.csv`` of the run's rows, in the order of its record's rows."""
        n_lat = len(self.latencies_ms)
        lats = range(n_lat) if j < 0 else (j,)
        return [((s * len(self.methods) + m) * n_lat + self._rank[jj]) * self.trials + t for jj in lats]

    def row_in_record(self, pos: int) -> int:
        """Which of its record's rows the row at ``trials.csv`` place ``pos`` is."""
        n_lat = len(self.latencies_ms)
        m = (pos // (self.trials * n_lat)) % len(self.methods)
        return self._by_rank[(pos // self.trials) % n_lat] if self._free[m] else 0

    def key(self, s: int, m: int, j: int, t: int) -> str:
        """The record key of a run (the inverse of :meth:`locate`)."""
        lats = self.latencies_ms if j < 0 else (self.latencies_ms[j],)
        return task_key(self.names[s], self.methods[m], t, lats)


_MISSING = object()


@dataclass
class RecordIndex:
    """What :func:`index_records` found in ``trials.jsonl``."""

    records: int
    """Readable lines (any key)."""
    done: Any
    """numpy bool array by task position: the run is recorded (its first record counts)."""
    rows: int = 0
    """Rows of ``trials.csv`` (the done runs' rows)."""
    offsets: Any = None
    """numpy int64 array by row position: where its record's line starts, -1 without one (tables only)."""
    columns: list[str] = field(default_factory=list)
    """The rows' keys, in the order of their first appearance in task order (pandas' column order)."""
    samples: dict[str, dict] = field(default_factory=dict)
    """Per column, one value of each type met (both extremes of the integers): what types it gets."""
    present: dict[str, int] = field(default_factory=dict)
    """Per column, the rows that have it (the others get NaN)."""
    typical_ints: list[str] = field(default_factory=list)
    """The integer columns of the first row without an error, in task order."""


def _sample(kinds: dict, v) -> None:
    t = type(v)
    if t is float:
        kinds.setdefault("nan" if v != v else "float", v)
    elif t is int:
        lo, hi = kinds.get("int_min"), kinds.get("int_max")
        if lo is None or v < lo:
            kinds["int_min"] = v
        if hi is None or v > hi:
            kinds["int_max"] = v
    else:
        kinds.setdefault(t.__name__, v)


def index_records(records: TrialRecords, grid: TaskGrid, tables: bool = False) -> RecordIndex:
    """Read ``trials.jsonl`` once, a line at a time (a torn tail is cut off, :meth:`TrialRecords.scan`):
    the done runs and, with ``tables``, where each row is and the table's columns and types."""
    import numpy as np

    index = RecordIndex(records=0, done=np.zeros(grid.n_tasks, dtype=bool))
    if tables:
        index.offsets = np.full(grid.n_rows, -1, dtype=np.int64)
    schemas: dict[tuple, tuple[int, int]] = {}  # a row layout -> its first (task position, row)
    schema_rows: Counter = Counter()
    # the first row without an error: (its task position, its integer columns)
    typical: tuple[int, list[str]] = (grid.n_tasks, [])
    for offset, key, rows in records.scan():
        index.records += 1
        where = grid.locate(key)
        if where is None:
            continue  # not a run of this sweep
        pos = grid.task_position(*where)
        if index.done[pos]:
            continue  # a key met twice keeps its first record
        row_pos = grid.row_positions(*where)
        if len(rows) != len(row_pos):
            continue  # not a record this sweep writes
        index.done[pos] = True
        if not tables:
            continue
        index.rows += len(rows)
        index.offsets[row_pos] = offset
        for i, row in enumerate(rows):
            schema = tuple(row)
            schema_rows[schema] += 1
            if schema not in schemas or (pos, i) < schemas[schema]:
                schemas[schema] = (pos, i)
            for c, v in row.items():
                _sample(index.samples.setdefault(c, {}), v)
            if pos < typical[0] and not row.get("error"):
                ints = [c for c, v in row.items() if isinstance(v, int) and not isinstance(v, bool)]
                typical = (pos, ints)
    if tables:
        for schema in sorted(schemas, key=schemas.__getitem__):  # pandas: keys in order of first appearance
            index.columns += [c for c in schema if c not in index.present]
            for c in schema:
                index.present[c] = index.present.get(c, 0) + schema_rows[schema]
        index.typical_ints = typical[1]
    return index


@dataclass
class _Layout:
    """The columns and types of the whole trials table, applied to each chunk (:func:`_chunk_frame`)."""

    columns: list[str]
    dtypes: dict
    add_error: bool
    add_judged: list[str]
    int64_columns: list[str]


def _layout(index: RecordIndex) -> _Layout:
    """The types pandas gives each column of the whole table (:func:`trials_frame`): inferred from one
    sample of each type of value met in it (and a NaN where some row lacks it), since pandas' inference
    depends only on which types a column holds."""
    import pandas as pd

    dtypes = {}
    for c in index.columns:
        kinds = index.samples.get(c, {})
        rows: list[dict] = [{c: v} for v in kinds.values()]
        if index.present.get(c, 0) < index.rows:
            rows.append({})
        dtypes[c] = pd.DataFrame(rows, columns=[c])[c].dtype
    has_na = {c for c in index.columns if "nan" in index.samples.get(c, {}) or index.present.get(c, 0) < index.rows}
    return _Layout(
        columns=list(index.columns),
        dtypes=dtypes,
        add_error="error" not in index.columns,
        add_judged=[c for c in JUDGED if c not in index.columns],
        int64_columns=[c for c in index.typical_ints if c in has_na],
    )


def _chunk_frame(rows: list[dict], layout: _Layout, start: int):
    """A chunk of rows as the slice ``start:start + len(rows)`` of :func:`trials_frame`'s table."""
    import numpy as np
    import pandas as pd

    frame = pd.DataFrame(rows, columns=layout.columns, dtype=object)  # the values as they are, then typed
    for c, dtype in layout.dtypes.items():
        if not (isinstance(dtype, np.dtype) and dtype.kind == "O"):
            frame[c] = frame[c].astype(dtype)
    if layout.add_error:
        frame["error"] = ""
    frame["error"] = frame["error"].fillna("")
    for c in layout.add_judged:
        frame[c] = None
    for c in layout.int64_columns:
        frame[c] = frame[c].astype("Int64")
    frame.index = pd.RangeIndex(start, start + len(frame))
    return frame


def iter_trial_chunks(
    records: TrialRecords, grid: TaskGrid, index: RecordIndex, chunk_rows: int = CHUNK_ROWS
) -> Iterator[Any]:
    """The trials table (``trials.csv``) in consecutive chunks of ``chunk_rows`` rows, each a pandas
    DataFrame equal to that slice of :func:`load_trials_frame`'s table; read from the records' lines at
    ``index.offsets`` (:func:`index_records` with ``tables``)."""
    import numpy as np

    if chunk_rows < 1:
        raise ValueError(f"chunk_rows must be >= 1, got {chunk_rows}")
    if not index.rows:
        return
    layout = _layout(index)
    block = 1 << 16
    buf: list[dict] = []
    start = 0
    with open(records.path, "rb") as f:
        for lo in range(0, len(index.offsets), block):
            part = index.offsets[lo : lo + block]
            for i in np.flatnonzero(part >= 0):
                pos = lo + int(i)
                _, rows = records.read_at(f, int(part[i]))
                buf.append(rows[grid.row_in_record(pos)])
                if len(buf) == chunk_rows:
                    yield _chunk_frame(buf, layout, start)
                    start += len(buf)
                    buf = []
    if buf:
        yield _chunk_frame(buf, layout, start)


class _Cell:
    """One row of the summary while it is counted: the counts, and per trial what must stay per trial."""

    PIECES = 8
    """Chunks' pieces of a column kept before they are joined into one."""

    def __init__(self, key: tuple, paired: bool, columns):
        self.key = key
        self.paired = paired
        self.has_braked = "braked" in columns
        self.has_reference = "reference_duration_s" in columns
        self.has_whom = "collision_with" in columns and "collision_with_class" in columns
        self.rows = self.n = self.collisions = self.sumo = self.agree = self.completed = 0
        self.braked = self.dead = self.obstacle = 0
        self.any_done = False
        self.others: Counter = Counter()
        self.columns: dict[str, list] = {"ttc": [], "min_distance": [], "lost": [], "trial": [], "hit": []}

    def _keep(self, name: str, values) -> None:
        import pandas as pd

        pieces = self.columns[name]
        pieces.append(values)
        if len(pieces) > self.PIECES:
            joined = pd.concat(pieces, ignore_index=True) if isinstance(values, pd.Series) else _np_concat(pieces)
            pieces[:] = [joined]

    def add(self, g, good) -> None:
        """``g``: this cell's rows of a chunk; ``good``: those without an error."""
        self.rows += len(g)
        n = len(good)
        self.n += n
        if not n:
            return
        hit = good["collided"].astype(bool)
        sumo = good["sumo_collision"].astype(bool)
        done = good["completed"].astype(bool)
        self.collisions += int(hit.sum())
        self.sumo += int(sumo.sum())
        self.agree += int((sumo == hit).sum())
        self.completed += int(done.sum())
        self._keep("ttc", good["time_to_complete_s"].reset_index(drop=True))
        self._keep("min_distance", good["min_distance_m"].reset_index(drop=True))
        if self.has_braked:
            self.braked += int(good["braked"].astype(bool).sum())
        self.dead += int((~hit & ~done).sum())
        if self.has_reference and done.any():
            self.any_done = True
            lost = (good["time_to_complete_s"] - good["reference_duration_s"])[done]
            self._keep("lost", lost.reset_index(drop=True))
        if self.has_whom:
            whom = good.loc[hit, ["collision_with", "collision_with_class"]]
            self.obstacle += int((whom["collision_with"] == "obstacle").sum())
            others = whom[whom["collision_with"] != "obstacle"]["collision_with_class"].value_counts()
            self.others.update({k: int(v) for k, v in others.items()})
        if self.paired:
            self._keep("trial", good["trial"].to_numpy())
            self._keep("hit", hit.to_numpy())

    def _mean(self, name: str) -> float:
        import pandas as pd

        return float(pd.concat(self.columns[name], ignore_index=True).mean())

    def row(self, whom: bool) -> dict:
        """The summary's row (as :func:`summarise` computes it from the whole table)."""
        nan = float("nan")
        sc, lat, m = self.key
        n, k = self.n, self.collisions
        lo, hi = wilson_interval(k, n)
        row = {
            "scenario": sc,
            "latency_ms": lat,
            "method": m,
            "trials": n,
            "failed": self.rows - n,
            "collisions": k,
            "collision_rate": k / n if n else nan,
            "ci_low": lo,
            "ci_high": hi,
            "sumo_collisions": self.sumo,
            "sumo_agreement": self.agree / n if n else nan,
            "completion_rate": self.completed / n if n else nan,
            "mean_time_to_complete_s": self._mean("ttc") if n else nan,
            "mean_min_distance_m": self._mean("min_distance") if n else nan,
        }
        if n:
            row |= {
                "braked_rate": self.braked / n if self.has_braked else nan,
                "deadlocks": self.dead,
                "deadlock_rate": self.dead / n,
                "mean_time_lost_s": self._mean("lost") if self.any_done else nan,
            }
        else:
            row |= {"braked_rate": nan, "deadlocks": 0, "deadlock_rate": nan, "mean_time_lost_s": nan}
        if whom:
            row["collisions_obstacle"] = self.obstacle
            row["collisions_others"] = json.dumps(
                {str(c): int(v) for c, v in sorted(self.others.items())}, sort_keys=True
            )
        return row

    def hits(self):
        """``(trials, collided)`` of this cell's trials without an error, in trial order (numpy)."""
        import numpy as np

        if not self.columns["trial"]:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
        return _np_concat(self.columns["trial"]), _np_concat(self.columns["hit"])


def _np_concat(pieces):
    import numpy as np

    return np.concatenate(pieces)


class StreamingSummary:
    """:func:`summarise`, fed with the trials table in consecutive chunks (in the table's order, e.g.
    :func:`iter_trial_chunks`); :meth:`result` is the same DataFrame, to the last bit.

    ``paired``: keep what the comparison with the baseline needs (False when the sweep has none: its
    columns are then NaN anyway).
    """

    def __init__(self, paired: bool = True):
        self.paired = paired
        self.cells: dict[tuple, _Cell] = {}
        self.whom = False

    def add(self, chunk) -> None:
        """Count the next chunk of rows."""
        ok = chunk[chunk["error"].fillna("") == ""]
        if "collision_with" in ok:
            self.whom = self.whom or bool(
                (ok["collided"].astype(bool) & (ok["collision_with"].fillna("obstacle") != "obstacle")).any()
            )
        for key, g in chunk.groupby(_CELL, sort=False):
            cell = self.cells.get(key)
            if cell is None:
                cell = self.cells[key] = _Cell(key, self.paired, chunk.columns)
            cell.add(g, g[g["error"].fillna("") == ""])

    def result(self):
        """``summary.csv`` (pandas DataFrame)."""
        import pandas as pd

        from lavqa_sumo.study.report import add_paired_statistics_of, add_reduction_ratio

        summary = add_reduction_ratio(pd.DataFrame([c.row(self.whom) for c in self.cells.values()]))

        def pairs(scenario, latency_ms, method):
            import numpy as np

            base, own = (
                self.cells.get((scenario, latency_ms, "baseline")),
                self.cells.get((scenario, latency_ms, method)),
            )
            if base is None or own is None:
                return np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
            (bt, bh), (mt, mh) = base.hits(), own.hits()
            _, ib, im = np.intersect1d(bt, mt, assume_unique=True, return_indices=True)
            return bh[ib], mh[im]

        return add_paired_statistics_of(summary, pairs)


@dataclass
class SweepTables:
    """What :func:`build_tables` made of a sweep's records."""

    rows: int
    """Rows of ``trials.csv`` (0: nothing recorded; then nothing else is set or written)."""
    failed: int = 0
    """Rows whose trial failed."""
    first_error: str = ""
    """The error of the first failed row, in the table's order."""
    summary: Any = None
    """``summary.csv`` (pandas DataFrame)."""
    representative: Any = None
    """The rows :func:`~lavqa_sumo.study.analysis.representative_trial` looks at (per scenario the first
    trial and the first ``proceed`` trial that collided): what the figures need of the trials."""


def build_tables(
    records: TrialRecords, grid: TaskGrid, trials_csv: Path | None = None, chunk_rows: int = CHUNK_ROWS
) -> SweepTables:
    """The sweep's tables from its records, a chunk at a time (module docstring); with ``trials_csv``
    the trials table is written there (atomically), chunk by chunk."""
    import pandas as pd

    index = index_records(records, grid, tables=True)
    if not index.rows:
        return SweepTables(0)
    summary = StreamingSummary(paired="baseline" in grid.methods)
    tables = SweepTables(index.rows)
    firsts: dict[tuple[str, str], dict] = {}  # per scenario: its first row and its first collided proceed row
    pick = ["scenario", "method", "trial", "collided"]

    def consume(chunk, write) -> None:
        summary.add(chunk)
        bad = chunk["error"] != ""
        tables.failed += int(bad.sum())
        if bad.any() and not tables.first_error:
            tables.first_error = str(chunk.loc[bad, "error"].iloc[0])
        for sc, g in chunk.groupby("scenario", sort=False):
            hit = g[(g["method"] == "proceed") & g["collided"].astype(bool)]
            for which, rows in (("first", g), ("hit", hit)):
                if len(rows):
                    row = rows.loc[rows["trial"].idxmin(), pick].to_dict()
                    if (sc, which) not in firsts or row["trial"] < firsts[sc, which]["trial"]:
                        firsts[sc, which] = row
        if write is not None:
            write(csv_text(chunk, header=chunk.index[0] == 0))

    chunks = iter_trial_chunks(records, grid, index, chunk_rows)
    if trials_csv is None:
        for chunk in chunks:
            consume(chunk, None)
    else:
        with atomic_path(trials_csv) as tmp, open(tmp, "w", encoding="utf-8") as f:
            for chunk in chunks:
                consume(chunk, f.write)
    tables.summary = summary.result()
    tables.representative = pd.DataFrame(list(firsts.values()), columns=pick)
    return tables


def _csv_float(value) -> str:
    """One float of a CSV table: rounded to :data:`CSV_FLOAT_DIGITS` significant digits, then the shortest
    decimal that reads back as that (Python's ``repr``, as pandas writes floats)."""
    return repr(float(f"{value:.{CSV_FLOAT_DIGITS}g}"))


def _to_decimals(value, decimals: int) -> float:
    return float(f"{value:.{decimals}f}")  # correctly rounded (Python's round); nan and inf stay


def csv_text(frame, header: bool = True) -> str:
    """``frame.to_csv(index=False)`` (pandas DataFrame) at the tables' stated precision: every float column
    to :data:`CSV_FLOAT_DIGITS` significant digits, those of :data:`CSV_COLUMN_DECIMALS` first to their
    decimals; text, integer and boolean columns (the JSON ones, ``question_log``, among the text) as they
    are. ``header``: with the header line (off for the second and later chunks of a table)."""
    import numpy as np

    fixed = {
        c: frame[c].map(lambda v, n=n: _to_decimals(v, n)).astype(float)
        for c, n in CSV_COLUMN_DECIMALS.items()
        if c in frame and isinstance(frame[c].dtype, np.dtype) and frame[c].dtype.kind == "f"
    }
    if fixed:
        frame = frame.assign(**fixed)
    return frame.to_csv(index=False, header=header, float_format=_csv_float)


def load_trials_frame(records: TrialRecords, config, scenarios):
    """The whole trials table in memory (pandas DataFrame), as ``trials.csv``: every record at once."""
    from lavqa_sumo.study.tasks import iter_tasks, task_key_of

    done = records.load()
    rows = [r for t in iter_tasks(config, scenarios) if (k := task_key_of(t)) in done for r in done[k]]
    return trials_frame(rows, [s.name for s in scenarios], config.methods)


def trials_frame(rows: list[dict], names: list[str], methods: tuple[str, ...]):
    """The trials table from its rows in task order (pandas DataFrame): sorted by scenario, method,
    latency and trial; integer columns stay integers where failed rows leave them empty."""
    import pandas as pd

    trials = pd.DataFrame(rows)
    if "error" not in trials:
        trials["error"] = ""
    trials["error"] = trials["error"].fillna("")
    for c in JUDGED:  # every trial failed: the summary still has its columns (empty)
        if c not in trials:
            trials[c] = None
    # integer columns stay integers where failed rows leave them empty
    typical = next((r for r in rows if not r.get("error")), {})
    for c, v in typical.items():
        if isinstance(v, int) and not isinstance(v, bool) and trials[c].isna().any():
            trials[c] = trials[c].astype("Int64")
    order = {n: i for i, n in enumerate(names)}
    morder = {m: i for i, m in enumerate(methods)}
    return trials.sort_values(
        ["scenario", "method", "latency_ms", "trial"],
        key=lambda c: c.map(order) if c.name == "scenario" else (c.map(morder) if c.name == "method" else c),
        kind="stable",
    ).reset_index(drop=True)


def _yield_columns(good) -> dict:
    """What the yields cost: the share of trials that braked, the deadlocks (neither collided nor
    completed: a yield never released before the time limit), and the mean time lost against the
    reference by the trials that completed [s]."""
    nan = float("nan")
    n = len(good)
    if not n:
        return {"braked_rate": nan, "deadlocks": 0, "deadlock_rate": nan, "mean_time_lost_s": nan}
    done = good["completed"].astype(bool)
    dead = ~good["collided"].astype(bool) & ~done
    lost = nan
    if "reference_duration_s" in good and done.any():
        lost = float((good["time_to_complete_s"] - good["reference_duration_s"])[done].mean())
    return {
        "braked_rate": float(good["braked"].astype(bool).mean()) if "braked" in good else nan,
        "deadlocks": int(dead.sum()),
        "deadlock_rate": float(dead.mean()),
        "mean_time_lost_s": lost,
    }


def _whom_columns(good) -> dict:
    """Whom the ego hit first: the designated obstacle, or another road user by its vClass (JSON)."""
    whom = good.loc[good["collided"].astype(bool), ["collision_with", "collision_with_class"]]
    others = whom[whom["collision_with"] != "obstacle"]["collision_with_class"].value_counts()
    return {
        "collisions_obstacle": int((whom["collision_with"] == "obstacle").sum()),
        "collisions_others": json.dumps({str(k): int(v) for k, v in sorted(others.items())}, sort_keys=True),
    }


def summarise(trials):
    """``summary.csv``: per scenario, latency and method (pandas DataFrame in, DataFrame out): the
    collision rate with its Wilson interval, SUMO's own count, completion, the reduction ratio and the
    paired comparison with the baseline (:func:`~lavqa_sumo.study.report.add_paired_statistics`). Where
    the ego hit anyone but the designated obstacle (a scenario with its own demand), also whom it hit
    first (``collisions_obstacle``, ``collisions_others`` by class). The whole table in memory: a sweep
    uses :class:`StreamingSummary` over its chunks, which gives the same DataFrame."""
    import pandas as pd

    from lavqa_sumo.study.report import add_paired_statistics, add_reduction_ratio

    rows = []
    ok = trials[trials["error"].fillna("") == ""]
    whom = "collision_with" in ok and bool(
        (ok["collided"].astype(bool) & (ok["collision_with"].fillna("obstacle") != "obstacle")).any()
    )
    for (sc, lat, m), g in trials.groupby(_CELL, sort=False):
        good = ok[(ok["scenario"] == sc) & (ok["latency_ms"] == lat) & (ok["method"] == m)]
        n = len(good)
        k = int(good["collided"].astype(bool).sum())
        lo, hi = wilson_interval(k, n)
        rows.append(
            {
                "scenario": sc,
                "latency_ms": lat,
                "method": m,
                "trials": n,
                "failed": len(g) - n,
                "collisions": k,
                "collision_rate": k / n if n else float("nan"),
                "ci_low": lo,
                "ci_high": hi,
                "sumo_collisions": int(good["sumo_collision"].astype(bool).sum()),
                "sumo_agreement": float((good["sumo_collision"].astype(bool) == good["collided"].astype(bool)).mean())
                if n
                else float("nan"),
                "completion_rate": float(good["completed"].astype(bool).mean()) if n else float("nan"),
                "mean_time_to_complete_s": float(good["time_to_complete_s"].mean()) if n else float("nan"),
                "mean_min_distance_m": float(good["min_distance_m"].mean()) if n else float("nan"),
                **_yield_columns(good),
                **(_whom_columns(good) if whom else {}),
            }
        )
    return add_paired_statistics(add_reduction_ratio(pd.DataFrame(rows)), trials)
