"""Every table of rates in README.md and docs/*.md prints what the committed file it cites holds.

A table is a block of lines starting with ``|`` (outside fenced code). The file it is tied to is the
nearest ``results/...`` reference (a file or a folder) in the text above it, back to the previous heading
or table; a ``.md`` there (``results/summary.md``, ``results/sensitivity/claims.md``) is written next to
the CSV it is made from, in the same folder. Each table is identified by the start of its header row:
:data:`COVERED` names the reference it must make, the committed files its cells are checked against and
the check that recomputes them; :data:`NOT_COVERED` gives the reason a table is not checked. A table in
neither fails :func:`test_every_table_is_covered_or_excused`, and one whose text cites a ``results/``
CSV, ``.md`` or folder (not a ``.txt`` log) must be covered.

A cell agrees with a value when it prints the value at the cell's own precision: a rate ``81%`` or
``9.0%`` is the CSV's rate x 100 to as many decimals as printed (the generated tables print ``.0f`` or
``.1f``, the hand-written ones round the same way; at an exact tie either neighbour), seconds, ratios
(``10.00x [5.87-23.25]``) and points likewise (``+`` kept); a p-value (``8.3e-25``, ``0.031``, ``1``) to
the significant digits printed, at least two for a plain decimal (``:.2g``, as ``summary.md`` and
``sensitivity.md`` print them: ``1`` is p >= 0.995); ``inf`` only where the file has inf and ``-`` only
where it has no value. The paper's numbers in brackets (``81% (100%)``, ``(6.25x)``, ``(2.44x; printed
2.41x)``, the perception check's "paper" columns) are the paper's, not ours, and are not checked.

Covered (the table, by its header; the reference above it -> the files its cells are checked against):

* docs/calibration.md, the perception check (``| scenario | GT crosses lambda``):
  ``results/calibration/calibration.md`` -> ``results/calibration/perception_check.csv``, the medians
  ``perception_markdown`` takes (ground truth: ``gt_cross_s - maneuver_start_s`` at 0.4 and 2 s; the
  fresh and stale views' ``cross_delay_s`` at the row's tau, 2 s).
* README.md and docs/study.md, the collision rates at the default (``| scenario | tau [ms] | proceed |
  baseline (paper)``): ``results/summary.md`` -> ``results/summary.csv``: ``collision_rate`` of
  proceed, baseline, lavqa, zero_latency; LAVQA's ``reduction_ratio [ratio_ci_low-ratio_ci_high]``,
  ``mcnemar_p``, ``braked_rate / deadlock_rate``.
* docs/calibration.md, the start ranges (``| scenario | ego depart position``):
  ``results/calibration/start_ranges.{csv,md}`` -> ``start_ranges.csv``: the first version's and the
  chosen candidate's ranges, the chosen one's ``median_start_distance_m`` and its ego speed limit in km/h.
* docs/calibration.md, the prediction's coverage (``| scenario | 0.4 s ahead``): ``results/calibration/``
  -> ``results/calibration/coverage.csv``, the mean of ``inside_95`` per scenario and horizon (``.1f``,
  as ``calibration.md``).
* docs/latency.md, jitter (``| scenario | median tau [ms]``): ``results/jitter/jitter.md`` ->
  ``results/jitter/jitter.csv``: the baseline's and LAVQA's (quantile 0.5) rates at sigma 0, 0.25, 0.5,
  LAVQA's ``mcnemar_p`` (``p <=``: the largest of the three), LAVQA at the 0.9 quantile and its
  ``mcnemar_p_vs_median``.
* docs/networks.md, Scenario IV (``| tau [ms] | proceed | baseline | LAVQA (reduction ratio``):
  ``results/signalized/summary.md`` -> ``results/signalized/summary.csv``: the rates, LAVQA's ratio,
  interval and p, its first contacts (``collisions_obstacle``, ``collisions_others``) and
  ``deadlock_rate``.
* docs/scan.md, the two rankings (``| rank | conflict | kind | proceed | baseline -> LAVQA``):
  ``results/scan/adlershof/`` and ``results/scan/adlershof_cadence/`` -> their ``ranking.csv``: rank,
  kind, ``proceed``, ``baseline_<tau>ms -> lavqa_<tau>ms``, ``mcnemar_p_400ms`` (cadence),
  ``zero_latency``, ``loss_points``.
* docs/sensitivity.md, the sensitivity (``| scenario | tau [ms] | default | text_literal``):
  ``results/sensitivity/claims.md`` (written next to ``sensitivity.md`` from the same CSV) ->
  ``results/sensitivity/sensitivity.csv``: per variant baseline -> LAVQA rate, LAVQA's ``mcnemar_p``,
  the zero-latency rate.
* README.md, docs/sensitivity.md and docs/study.md, the claims (``| reading | 1 | 2``):
  ``results/sensitivity/claims.md`` -> ``results/sensitivity/sensitivity.csv`` through
  ``lavqa_sumo.study.claims.claim_results`` (the cells ``claims_markdown`` writes, string for string).
* docs/sensitivity.md, the cost of each operator's safety (``| reading | baseline | lavqa |
  zero_latency |``): ``results/sensitivity/sensitivity.md`` -> ``results/sensitivity/sensitivity.csv``
  through ``lavqa_sumo.study.claims.cost_markdown`` (its rows, string for string).
* README.md and docs/study.md, the regime map (``| scenario | turn speed | horizon [s] | baseline at``):
  ``results/regime/regime.csv``: per scenario, profile and horizon ``baseline_rate`` and ``lavqa_rate``
  at each tau of the header, and the one ``zero_latency_rate``.
* docs/ssm.md, the triggers in time (``| scenario, tau | in time``): ``results/roc/roc.md`` ->
  ``results/roc/roc.csv``: ``in_time_rate`` and ``median_lead_s`` per trigger of the header.
* docs/ssm.md, the TTC operators (``| scenario | tau | baseline | LAVQA | `ttc```):
  ``results/summary.md`` -> ``results/summary.csv``: the rates and ``ttc_lavqa``'s ``mcnemar_p``.
* docs/ssm.md, SUMO's SSM against our TTC (``| | merge | right_turn | left_turn |``):
  ``results/ssm/ssm_check.md`` -> ``results/ssm/ssm_check.csv``, each row recomputed from the per-trial
  rows by the definitions of ``lavqa_sumo.study.ssm_check.agreement`` (restated in :func:`_ssm_row_values`,
  which keeps numba out of this test).
* docs/study.md, the look-ahead (``| scenario | collisions | collision after``):
  ``results/lookahead_decel.md`` -> no CSV: the look-ahead needs the reference trajectories (a
  simulation), so the collisions are counted in ``results/trials.csv`` and the rest is checked against
  the first tables of the generated ``results/lookahead.md`` (9 m/s^2) and ``results/lookahead_decel.md``.
* docs/study.md, the detection delays (``| scenario | method | 0 ms``): ``results/detection_delays.csv``,
  ``rise_delay_s / cross_delay_s``.

Not covered, deliberately (:data:`NOT_COVERED` has each one's reason): the tables of timings, memory and
speed-ups (every table of docs/performance.md, docs/networks.md's demand
costs, docs/risk.md's evaluation speeds, docs/console.md's measured timing: logs in
``results/performance/*.txt`` or benchmark output, no CSV of rates); the tables of definitions, settings
and mappings without numbers of the study (docs/console.md's keys and records, docs/risk.md's
paper-to-code table, docs/scan.md's conflict kinds, docs/ssm.md's ROC columns and device settings,
docs/study.md's mechanics and scenario mapping). Two tables of numbers cannot be tied to any
committed file: docs/risk.md's LICP threshold crossings (``python -m lavqa_sumo.trace``'s output, not
committed) and docs/study.md's ego timing (``python -m lavqa_sumo.describe`` at the middle of the start
ranges, not committed; ``start_ranges.csv`` has medians over 20 draws, other numbers).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")))

_FENCE = re.compile(r"^\s*```")
_HEADING = re.compile(r"^#{1,6} ")
_REFERENCE = re.compile(r"results/[\w.\-/<>{},]*")
_NUMBER = r"(-|inf|[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"
"""A number as the tables print it, ``inf``, or ``-`` for none (``#`` in a cell's pattern)."""


# --- the tables ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    line: int
    cells: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    page: str
    line: int
    header: tuple[str, ...]
    rows: tuple[Row, ...]
    cites: str | None
    """The nearest ``results/...`` reference above the table, back to the previous heading or table."""

    @property
    def head(self) -> str:
        return " ".join(("| " + " | ".join(self.header) + " |").split())


def _cells(line: str) -> tuple[str, ...]:
    text = line.strip()
    text = text[1:] if text.startswith("|") else text
    text = text[:-1] if text.endswith("|") and not text.endswith("\\|") else text
    return tuple(c.strip() for c in re.split(r"(?<!\\)\|", text))


def parse_tables(page: str, text: str | None = None) -> list[Table]:
    """The tables of ``page`` (a path under the repository; ``text``: its text instead of the file's)."""
    lines = (ROOT / page).read_text().splitlines() if text is None else text.splitlines()
    tables: list[Table] = []
    fenced, cites, i = False, None, 0
    while i < len(lines):
        line = lines[i]
        if _FENCE.match(line):
            fenced = not fenced
        elif not fenced and line.startswith("|"):
            end = i
            while end < len(lines) and lines[end].startswith("|"):
                end += 1
            rows = tuple(Row(k + 1, _cells(lines[k])) for k in range(i + 2, end))
            tables.append(Table(page, i + 1, _cells(line), rows, cites))
            cites, i = None, end
            continue
        elif not fenced and _HEADING.match(line):
            cites = None
        for ref in _REFERENCE.findall(line):
            cites = ref.rstrip(".,")
        i += 1
    return tables


# --- a cell against a value ---------------------------------------------------------------------------


def _fixed(value: float, decimals: int, plus: bool) -> str:
    text = f"{value:.{decimals}f}"
    if float(text) == 0:
        text = text.lstrip("-")
    return "+" + text if plus and not text.startswith("-") else text


def _significant(printed: str) -> int:
    """The significant digits of a printed p-value: as printed, at least 2 for a plain decimal."""
    mantissa = printed.lower().split("e")[0].lstrip("+-")
    digits = len(mantissa.replace(".", "").lstrip("0")) or 1
    return digits if "e" in printed.lower() else max(digits, 2)


def render(printed: str, value, *, scale: float = 1.0, p: bool = False) -> list[str]:
    """What a cell printed like ``printed`` shows for ``value`` (times ``scale``), first the value's own
    rounding, then (at an exact tie) its neighbour's: fixed point to the printed decimals (a leading
    ``+`` kept), a p-value (``p``) to the printed significant digits."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ["-"]
    v = float(value) * scale
    if math.isinf(v):
        return ["inf" if v > 0 else "-inf"]
    if p:
        digits = _significant(printed)

        def show(x: float) -> str:
            return f"{x:.{digits}g}"

    else:
        decimals = len(printed.split(".", 1)[1]) if "." in printed else 0

        def show(x: float) -> str:
            return _fixed(x, decimals, printed.startswith("+"))

    return list(dict.fromkeys(show(x) for x in (v, v * (1 + 1e-9), v * (1 - 1e-9))))


@dataclass(frozen=True)
class Value:
    value: object
    scale: float = 1.0
    p: bool = False


def pct(v) -> Value:
    """A rate printed in percent."""
    return Value(v, 100.0)


def num(v) -> Value:
    """A number printed as it is (seconds, counts, ratios, points)."""
    return Value(v)


def pval(v) -> Value:
    """A p-value, printed to its significant digits."""
    return Value(v, p=True)


@dataclass(frozen=True)
class Mismatch:
    page: str
    line: int
    column: str
    cell: str
    printed: str
    expected: str
    source: str

    def __str__(self) -> str:
        return (
            f"{self.page}:{self.line}: column {self.column!r}, cell {self.cell!r}: prints {self.printed!r}, "
            f"{self.source} gives {self.expected!r}"
        )


@dataclass
class Cells:
    """One table's cells against the values of its files; collects the mismatches."""

    table: Table
    source: str
    mismatches: list[Mismatch] = field(default_factory=list)

    def cell(self, row: Row, col: int) -> str:
        return row.cells[col] if col < len(row.cells) else ""

    def add(self, row: Row, col: int, printed: str, expected: str) -> None:
        column = self.table.header[col] if col < len(self.table.header) else f"#{col}"
        self.mismatches.append(
            Mismatch(self.table.page, row.line, column, self.cell(row, col), printed, expected, self.source)
        )

    def read(self, row: Row, col: int, pattern: str) -> tuple[str, ...] | None:
        """The groups of the cell read by ``pattern`` (a regular expression, ``#`` a number), or None (a
        mismatch) when it does not read so."""
        m = re.fullmatch(pattern.replace("#", _NUMBER), self.cell(row, col))
        if m is None:
            self.add(row, col, self.cell(row, col), f"a cell like {pattern!r}")
            return None
        return m.groups()

    def compare(self, row: Row, col: int, printed: str, want: Value) -> None:
        shown = render(printed, want.value, scale=want.scale, p=want.p)
        if printed not in shown:
            self.add(row, col, printed, shown[0])

    def numbers(self, row: Row, col: int, pattern: str, *want: Value) -> None:
        """The cell read by ``pattern`` (its ``#``) prints ``want``, in order."""
        got = self.read(row, col, pattern)
        if got is None:
            return
        numbers = [g for g in got if g is not None]
        if len(numbers) != len(want):
            self.add(row, col, self.cell(row, col), f"{len(want)} numbers")
            return
        for printed, w in zip(numbers, want):
            self.compare(row, col, printed, w)

    def key(self, row: Row, col: int) -> float | None:
        """The number a row is looked up by (its tau), None (a mismatch) when the cell is not one."""
        got = self.read(row, col, r"(\d+(?:\.\d+)?)")
        return None if got is None else float(got[0])

    def equal(self, row: Row, col: int, expected: str) -> None:
        if self.cell(row, col) != expected:
            self.add(row, col, self.cell(row, col), expected)

    def one(self, row: Row, col: int, path: str, **where) -> dict | None:
        """The one row of the CSV ``path`` where every column equals ``where``'s (None: a mismatch)."""
        found = [r for r in _records(path) if all(r[k] == v for k, v in where.items())]
        if len(found) != 1:
            self.add(row, col, self.cell(row, col), f"one row of {path} with {where} (found {len(found)})")
            return None
        return found[0]


@functools.cache
def _csv(path: str) -> pd.DataFrame:
    return pd.read_csv(ROOT / path)


@functools.cache
def _records(path: str) -> tuple[dict, ...]:
    return tuple(_csv(path).to_dict("records"))


def _median(values) -> float:
    values = pd.Series(values, dtype=float).dropna()
    return float(values.median()) if len(values) else math.nan


def _scenario(label: str) -> str:
    """``right turn`` -> ``right_turn`` (the hand-written tables spell some with a space)."""
    return label.replace(" ", "_")


# --- the checks, one per kind of table ----------------------------------------------------------------


def check_headline(t: Cells) -> None:
    summary = "results/summary.csv"
    for row in t.table.rows:
        scenario, latency = row.cells[0], t.key(row, 1)
        rows = {
            m: t.one(row, 0, summary, scenario=scenario, latency_ms=latency, method=m)
            for m in ("proceed", "baseline", "lavqa", "zero_latency")
        }
        if any(r is None for r in rows.values()):
            continue
        for col, method in ((2, "proceed"), (3, "baseline"), (4, "lavqa"), (5, "zero_latency")):
            t.numbers(row, col, r"#%(?: \(.*\))?", pct(rows[method]["collision_rate"]))  # (...): the paper's
        lavqa = rows["lavqa"]
        ratio = (lavqa["reduction_ratio"], lavqa["ratio_ci_low"], lavqa["ratio_ci_high"])
        if math.isnan(float(lavqa["reduction_ratio"])):  # 0 / 0: no ratio, printed "-"
            assert row.cells[6].startswith("- ("), (
                f"{t.table.page}:{row.line}: no ratio in the CSV, got {row.cells[6]!r}"
            )
        else:
            t.numbers(row, 6, r"#x? \[#-#\](?: \(.*\))?", *map(num, ratio))
        t.numbers(row, 7, "#", pval(lavqa["mcnemar_p"]))
        t.numbers(row, 8, "#% / #%", pct(lavqa["braked_rate"]), pct(lavqa["deadlock_rate"]))


def check_perception(t: Cells) -> None:
    checks = _csv("results/calibration/perception_check.csv")
    for row in t.table.rows:
        mine = checks[checks["scenario"] == row.cells[0]]
        truth = mine[mine["view"] == "ground_truth"]
        cross = [
            _median(g["gt_cross_s"] - g["maneuver_start_s"]) for g in (truth[truth["horizon_s"] == h] for h in (0.4, 2))
        ]
        t.numbers(row, 1, "# / # s", *map(num, cross))
        got = t.read(row, 3, r"(\d+) ms: # / # s")
        if got is None:
            continue
        at = mine[(mine["horizon_s"] == 2) & (mine["latency_ms"] == float(got[0]))]
        for printed, view in zip(got[1:], ("fresh", "stale")):
            t.compare(row, 3, printed, num(_median(at.loc[at["view"] == view, "cross_delay_s"])))


def check_start_ranges(t: Cells) -> None:
    ranges = _csv("results/calibration/start_ranges.csv")
    for row in t.table.rows:
        mine = ranges[ranges["scenario"] == row.cells[0]]
        first = mine[mine["candidate"].str.startswith("first version")]
        chosen = mine[mine["chosen"].astype(bool)]
        if len(first) != 1 or len(chosen) != 1:
            t.add(row, 0, row.cells[0], "one first version and one chosen candidate")
            continue
        for col, name in ((1, "ego_depart_pos_m"), (2, "ego_depart_speed_mps"), (3, "obstacle_speed_mps")):
            bounds = [float(x) for r in (first, chosen) for x in str(r[name].iloc[0]).split()]
            t.numbers(row, col, r"\[#, #\] -> \[#, #\](?: \(.*\))?", *map(num, bounds))
        t.numbers(row, 4, "# m", num(chosen["median_start_distance_m"].iloc[0]))
        limit = re.search(r"\(the road's # km/h\)".replace("#", _NUMBER), t.cell(row, 2))
        if limit:  # the ego's speed limit, said in km/h
            t.compare(row, 2, limit.group(1), Value(chosen["ego_speed_limit_mps"].iloc[0], 3.6))


def check_coverage(t: Cells) -> None:
    coverage = _csv("results/calibration/coverage.csv")
    horizons = [float(re.match(r"[\d.]+", h).group()) for h in t.table.header[1:]]
    for row in t.table.rows:
        for col, h in enumerate(horizons, 1):
            g = coverage[(coverage["scenario"] == row.cells[0]) & (coverage["horizon_s"] == h)]
            t.numbers(row, col, "#%", pct(g["inside_95"].astype(float).mean() if len(g) else math.nan))


def check_jitter(t: Cells) -> None:
    jitter = "results/jitter/jitter.csv"
    for row in t.table.rows:
        scenario, latency = row.cells[0], t.key(row, 1)

        def cell(method: str, sigma: float, quantile: float | None = None, col: int = 0):
            where = dict(scenario=scenario, median_latency_ms=latency, sigma=sigma, method=method)
            return t.one(row, col, jitter, **where, **({} if quantile is None else {"lavqa_quantile": quantile}))

        base = [cell("baseline", s, col=2) for s in (0.0, 0.25, 0.5)]
        median = [cell("lavqa", s, 0.5, col=3) for s in (0.0, 0.25, 0.5)]
        high = [cell("lavqa", s, 0.9, col=4) for s in (0.25, 0.5)]
        if any(r is None for r in base + median + high):
            continue
        t.numbers(row, 2, "# / # / #%", *(pct(r["collision_rate"]) for r in base))
        got = t.read(row, 3, r"# / # / #% \(p (<= )?#\)")
        if got is not None:
            for printed, r in zip(got[:3], median):
                t.compare(row, 3, printed, pct(r["collision_rate"]))
            ps = [r["mcnemar_p"] for r in median]
            for p in [max(ps)] if got[3] else ps:  # "p <= x": the largest; "p x": every one
                t.compare(row, 3, got[4], pval(p))
        t.numbers(
            row,
            4,
            r"# / #% \(#, #\)",
            *(pct(r["collision_rate"]) for r in high),
            *(pval(r["mcnemar_p_vs_median"]) for r in high),
        )


def check_signalized(t: Cells) -> None:
    summary = "results/signalized/summary.csv"
    for row in t.table.rows:
        latency = t.key(row, 0)
        rows = {
            m: t.one(row, 0, summary, scenario="signalized", latency_ms=latency, method=m)
            for m in ("proceed", "baseline", "lavqa", "zero_latency")
        }
        if any(r is None for r in rows.values()):
            continue
        lavqa = rows["lavqa"]
        t.numbers(row, 1, "#%", pct(rows["proceed"]["collision_rate"]))
        t.numbers(row, 2, "#%", pct(rows["baseline"]["collision_rate"]))
        ratio = (lavqa["reduction_ratio"], lavqa["ratio_ci_low"], lavqa["ratio_ci_high"])
        t.numbers(
            row, 3, r"#% \(#x? \[#-#\], #\)", pct(lavqa["collision_rate"]), *map(num, ratio), pval(lavqa["mcnemar_p"])
        )
        t.numbers(row, 4, "#%", pct(rows["zero_latency"]["collision_rate"]))
        others = json.loads(lavqa["collisions_others"]) if isinstance(lavqa["collisions_others"], str) else {}
        unnamed = sorted(set(others) - {"passenger", "bicycle", "pedestrian"})
        if unnamed:
            t.add(row, 5, row.cells[5], f"first contacts with {unnamed} too")
        classes = [lavqa["collisions_obstacle"], *(others.get(k, 0) for k in ("passenger", "bicycle", "pedestrian"))]
        t.numbers(row, 5, "#, #, #, #", *map(num, classes))
        t.numbers(row, 6, "#%", pct(lavqa["deadlock_rate"]))


_KINDS = {"left turn": "left_turn", "minor right": "minor_entry_right", "minor left": "minor_entry_left"}
"""The scan tables' short kinds."""


def _check_ranking(t: Cells, folder: str) -> None:
    ranking = f"{folder}/ranking.csv"
    latencies = re.search(r"tau (\d+) / (\d+) ms", t.table.header[4]).groups()
    at = re.search(r"McNemar p at (\d+) ms", t.table.header[4])
    for row in t.table.rows:
        got = t.read(row, 1, "`(.+)`")
        r = None if got is None else t.one(row, 1, ranking, conflict_id=got[0])
        if r is None:
            continue
        t.numbers(row, 0, "#", num(r["rank"]))
        t.equal(row, 2, {v: k for k, v in _KINDS.items()}.get(r["kind"], r["kind"]))
        t.numbers(row, 3, "#%", pct(r["proceed"]))
        pattern = " / ".join(["# -> #%"] * len(latencies)) + (r" \(#\)" if at else "")
        rates = [pct(r[f"{m}_{lat}ms"]) for lat in latencies for m in ("baseline", "lavqa")]
        t.numbers(row, 4, pattern, *rates, *([pval(r[f"mcnemar_p_{at.group(1)}ms"])] if at else []))
        t.numbers(row, 5, "#%", pct(r["zero_latency"]))
        t.numbers(row, 6, "#", num(r["loss_points"]))


def check_scan_default(t: Cells) -> None:
    _check_ranking(t, "results/scan/adlershof")


def check_scan_cadence(t: Cells) -> None:
    _check_ranking(t, "results/scan/adlershof_cadence")


def check_sensitivity(t: Cells) -> None:
    table = "results/sensitivity/sensitivity.csv"
    for row in t.table.rows:
        scenario, latency = row.cells[0], t.key(row, 1)
        for col, variant in enumerate(t.table.header[2:], 2):
            where = dict(variant=variant, scenario=scenario, latency_ms=latency)
            b, lv, z = (t.one(row, col, table, **where, method=m) for m in ("baseline", "lavqa", "zero_latency"))
            if b is None or lv is None or z is None:
                continue
            rates = pct(b["collision_rate"]), pct(lv["collision_rate"])
            t.numbers(row, col, r"# -> #% \(#\) \[#\]", *rates, pval(lv["mcnemar_p"]), pct(z["collision_rate"]))


def check_claims(t: Cells) -> None:
    from lavqa_sumo.study.claims import CLAIMS, claim_results

    table = _csv("results/sensitivity/sensitivity.csv")
    head = Row(t.table.line, t.table.header)
    if t.table.header[1:] != tuple(str(i) for i in range(1, len(CLAIMS) + 1)):
        t.add(head, 1, t.table.head, f"the claims 1-{len(CLAIMS)} as columns")
        return
    variants = list(dict.fromkeys(table["variant"]))
    if [row.cells[0] for row in t.table.rows] != variants:
        t.add(head, 0, t.table.head, f"a row per reading, in the CSV's order: {variants}")
    for row in t.table.rows:
        if row.cells[0] not in variants:
            continue
        results = claim_results(table, row.cells[0])
        for col, key in enumerate(CLAIMS, 1):
            holds, evidence = results[key]
            t.equal(row, col, f"{'**yes**' if holds else 'no'} ({evidence})")


def check_cost(t: Cells) -> None:
    """The cost of each operator's safety, row for row as ``cost_markdown`` writes it."""
    from lavqa_sumo.study.claims import cost_markdown

    table = _csv("results/sensitivity/sensitivity.csv")
    written = {}
    for line in cost_markdown(table).splitlines():
        if line.startswith("| ") and not line.startswith("| reading"):
            cells = _cells(line)
            written[cells[0]] = cells
    head = Row(t.table.line, t.table.header)
    methods = list(dict.fromkeys(table["method"]))
    if list(t.table.header[1:]) != methods:
        t.add(head, 1, t.table.head, f"the methods as columns: {methods}")
        return
    for row in t.table.rows:
        if row.cells[0] not in written:
            t.add(row, 0, row.cells[0], f"a reading of the CSV: {list(written)}")
            continue
        for col in range(1, len(t.table.header)):
            t.equal(row, col, written[row.cells[0]][col])


def check_regime(t: Cells) -> None:
    """The regime map's rates: per scenario, profile and horizon the baseline's and LAVQA's at each tau
    of the header, and the zero-latency operator's (one rate: it has no latency)."""
    regime = "results/regime/regime.csv"
    lats = [float(x) for x in re.findall(r"\d+", t.table.header[3].split("at", 1)[1])]
    for row in t.table.rows:
        scenario, profile = _scenario(row.cells[0]), row.cells[1]
        horizon = t.key(row, 2)
        if horizon is None:
            continue
        found = [
            t.one(row, 3, regime, scenario=scenario, profile=profile, horizon_s=horizon, latency_ms=lat) for lat in lats
        ]
        if any(r is None for r in found):
            continue
        pattern = " / ".join(["#"] * len(lats)) + "%"
        t.numbers(row, 3, pattern, *(pct(r["baseline_rate"]) for r in found))
        t.numbers(row, 4, pattern, *(pct(r["lavqa_rate"]) for r in found))
        zero = {r["zero_latency_rate"] for r in found}
        if len(zero) != 1:
            t.add(row, 5, t.cell(row, 5), f"one zero-latency rate, the CSV has {sorted(zero)}")
            continue
        t.numbers(row, 5, "#%", pct(found[0]["zero_latency_rate"]))


def check_roc(t: Cells) -> None:
    roc = "results/roc/roc.csv"
    triggers = t.table.header[1].split(": ", 1)[1].split(" / ")
    for row in t.table.rows:
        got = t.read(row, 0, r"(.+), (\d+) ms")
        if got is None:
            continue
        where = dict(scenario=_scenario(got[0]), latency_ms=float(got[1]))
        rows = [t.one(row, 0, roc, **where, trigger=trigger) for trigger in triggers]
        if any(r is None for r in rows):
            continue
        t.numbers(row, 1, " / ".join(["#"] * len(rows)) + "%", *(pct(r["in_time_rate"]) for r in rows))
        t.numbers(row, 2, " / ".join(["#"] * len(rows)), *(num(r["median_lead_s"]) for r in rows))


def check_ttc(t: Cells) -> None:
    summary = "results/summary.csv"
    for row in t.table.rows:
        scenario = _scenario(row.cells[0])
        latencies = [float(x) for x in re.findall(r"\d+", row.cells[1])]
        rates = " / ".join(["#"] * len(latencies)) + "%"
        for col, method in ((2, "baseline"), (3, "lavqa"), (4, "ttc"), (5, "ttc_lavqa")):
            rows = [t.one(row, col, summary, scenario=scenario, latency_ms=lat, method=method) for lat in latencies]
            if any(r is None for r in rows):
                continue
            values = [pct(r["collision_rate"]) for r in rows]
            if method == "ttc_lavqa":  # its McNemar p against the baseline in brackets
                values += [pval(r["mcnemar_p"]) for r in rows]
                t.numbers(row, col, rates + r" \(" + ", ".join(["#"] * len(rows)) + r"\)", *values)
            else:
                t.numbers(row, col, rates, *values)


_ENCOUNTER_TTC_S = 3.0
"""``lavqa_sumo.study.ssm_check.ENCOUNTER_TTC_S``: a TTC below it is an encounter (the device's threshold)."""


def _ssm_row_values(g: pd.DataFrame) -> dict[str, float]:
    """The rows of ``ssm_check.md`` (by their labels) over one scenario's per-trial rows: the definitions
    of ``lavqa_sumo.study.ssm_check.agreement``."""
    collided = g["collided"].astype(bool)
    sumo, ours = g["ssm_min_ttc_s"] < _ENCOUNTER_TTC_S, g["ours_min_ttc_s"] < _ENCOUNTER_TTC_S  # NaN: False
    both = g[sumo & ours]
    diff = (both["ssm_min_ttc_s"] - both["ours_min_ttc_s"]).abs()
    x, y = both["ssm_min_ttc_s"].to_numpy(float), both["ours_min_ttc_s"].to_numpy(float)
    corr = float(np.corrcoef(x, y)[0, 1]) if len(both) > 2 and x.std() > 0 and y.std() > 0 else math.nan
    near = diff[~both["collided"].astype(bool)]
    hit = g[collided]
    zero = hit[hit["ssm_min_ttc_s"] == 0.0]
    lag = zero["ssm_min_ttc_time_s"] - zero["collision_time_s"]
    return {
        "trials": len(g),
        "collided (our footprints)": len(hit),
        "SSM logged a conflict": int((g["ssm_conflicts"] > 0).sum()),
        "SSM minTTC < 3 s": int(sumo.sum()),
        "our TTC < 3 s": int(ours.sum()),
        "both": len(both),
        "only SSM": int((sumo & ~ours).sum()),
        "only ours": int((ours & ~sumo).sum()),
        "median abs. difference of min TTC, both [s]": _median(diff),
        "median time of SSM's min minus ours, both [s]": _median(
            both["ssm_min_ttc_time_s"] - both["ours_min_ttc_time_s"]
        ),
        "correlation of min TTC, both": corr,
        "both, not collided": len(near),
        "median abs. difference of min TTC, both, not collided [s]": _median(near),
        "collided with SSM minTTC = 0": len(zero),
        "collided without any SSM conflict": int((hit["ssm_conflicts"] == 0).sum()),
        "SSM TTC-0 time minus our contact, median [s]": _median(lag),
        "... min [s]": float(lag.min()) if len(lag) else math.nan,
        "... max [s]": float(lag.max()) if len(lag) else math.nan,
        "SSM PET defined": int(g["ssm_min_pet_s"].notna().sum()),
        "SSM maxDRAC > 3 m/s^2": int((g["ssm_max_drac_mps2"] > 3.0).sum()),
    }


def check_ssm(t: Cells) -> None:
    rows = _csv("results/ssm/ssm_check.csv")
    values = {name: _ssm_row_values(rows[rows["scenario"] == name]) for name in t.table.header[1:]}
    for row in t.table.rows:
        for col, name in enumerate(t.table.header[1:], 1):
            if row.cells[0] not in values[name]:
                t.add(row, 0, row.cells[0], "a row of ssm_check.md")
                break
            t.numbers(row, col, "#", num(values[name][row.cells[0]]))


def _first_table(page: str) -> dict[str, dict[str, str]]:
    """The first table of a generated ``page``: its first column -> its cells by header."""
    table = parse_tables(page)[0]
    return {row.cells[0]: dict(zip(table.header, row.cells)) for row in table.rows}


def check_lookahead(t: Cells) -> None:
    trials = _csv("results/trials.csv")
    hits = trials[(trials["method"] == "proceed") & trials["collided"].astype(bool)]
    hits = hits.drop_duplicates(["scenario", "trial"])
    emergency, decel = _first_table("results/lookahead.md"), _first_table("results/lookahead_decel.md")
    horizons = re.findall(r"[\d.]+(?= s)", t.table.header[5].split("horizon ", 1)[-1].split(",")[0])
    numbers = re.compile(_NUMBER)

    def md(cells: dict[str, str] | None, column: str, k: int = 0) -> float:
        return float(numbers.findall(cells[column])[k]) if cells and column in cells else math.nan

    for row in t.table.rows:
        scenario = row.cells[0]
        fast, slow = emergency.get(scenario), decel.get(scenario)
        t.numbers(row, 1, "#", num(int((hits["scenario"] == scenario).sum())))
        after = ("collision after the maneuver's start (median)", "after conflict-zone entry (median)")
        t.numbers(row, 2, "# / # s", *(num(md(fast, c)) for c in after))
        need = "look-ahead needed: min / median / max"
        t.numbers(row, 3, "# / # / # s", *(num(md(fast, need, k)) for k in range(3)))
        t.numbers(row, 4, "# / # / # s", *(num(md(slow, need, k)) for k in range(3)))
        seen = [num(md(fast, f"seen with horizon {h} s")) for h in horizons]
        t.numbers(row, 5, " / ".join(["#"] * len(seen)), *seen)


def check_detection_delays(t: Cells) -> None:
    delays = "results/detection_delays.csv"
    latencies = [float(re.match(r"\d+", h).group()) for h in t.table.header[2:]]
    for row in t.table.rows:
        for col, latency in enumerate(latencies, 2):
            r = t.one(row, col, delays, scenario=row.cells[0], method=row.cells[1], latency_ms=latency)
            if r is not None:
                t.numbers(row, col, "# / #", num(r["rise_delay_s"]), num(r["cross_delay_s"]))


# --- which table is which -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Spec:
    header: str
    """The start of the table's header row."""
    pages: tuple[str, ...]
    cites: str
    """The ``results/...`` reference the text above the table makes."""
    sources: tuple[str, ...]
    """The committed files its cells are checked against."""
    check: Callable[[Cells], None]


COVERED = (
    Spec(
        "| scenario | GT crosses lambda",
        ("docs/calibration.md",),
        "results/calibration/calibration.md",
        ("results/calibration/perception_check.csv",),
        check_perception,
    ),
    Spec(
        "| scenario | tau [ms] | proceed | baseline (paper) |",
        ("README.md", "docs/study.md"),
        "results/summary.md",
        ("results/summary.csv",),
        check_headline,
    ),
    Spec(
        "| scenario | ego depart position [m] |",
        ("docs/calibration.md",),
        "results/calibration/start_ranges.{csv,md}",
        ("results/calibration/start_ranges.csv",),
        check_start_ranges,
    ),
    Spec(
        "| scenario | 0.4 s ahead |",
        ("docs/calibration.md",),
        "results/calibration/",
        ("results/calibration/coverage.csv",),
        check_coverage,
    ),
    Spec(
        "| scenario | median tau [ms] | baseline: fixed",
        ("docs/latency.md",),
        "results/jitter/jitter.md",
        ("results/jitter/jitter.csv",),
        check_jitter,
    ),
    Spec(
        "| tau [ms] | proceed | baseline | LAVQA (reduction ratio",
        ("docs/networks.md",),
        "results/signalized/summary.md",
        ("results/signalized/summary.csv",),
        check_signalized,
    ),
    Spec(
        "| rank | conflict | kind | proceed | baseline -> LAVQA, tau 200 / 400 ms |",
        ("docs/scan.md",),
        "results/scan/adlershof/",
        ("results/scan/adlershof/ranking.csv",),
        check_scan_default,
    ),
    Spec(
        "| rank | conflict | kind | proceed | baseline -> LAVQA, tau 200 / 400 ms (McNemar p",
        ("docs/scan.md",),
        "results/scan/adlershof_cadence/",
        ("results/scan/adlershof_cadence/ranking.csv",),
        check_scan_cadence,
    ),
    Spec(
        "| scenario | tau [ms] | default | text_literal |",
        ("docs/sensitivity.md",),
        "results/sensitivity/claims.md",
        ("results/sensitivity/sensitivity.csv",),
        check_sensitivity,
    ),
    Spec(
        "| reading | 1 | 2 |",
        ("README.md", "docs/sensitivity.md", "docs/study.md"),
        "results/sensitivity/claims.md",
        ("results/sensitivity/sensitivity.csv",),
        check_claims,
    ),
    Spec(
        "| reading | baseline | lavqa | zero_latency |",
        ("docs/sensitivity.md",),
        "results/sensitivity/sensitivity.md",
        ("results/sensitivity/sensitivity.csv",),
        check_cost,
    ),
    Spec(
        "| scenario | turn speed | horizon [s] | baseline at",
        ("README.md", "docs/study.md"),
        "results/regime/regime.csv",
        ("results/regime/regime.csv",),
        check_regime,
    ),
    Spec(
        "| scenario, tau | in time:",
        ("docs/ssm.md",),
        "results/roc/roc.md",
        ("results/roc/roc.csv",),
        check_roc,
    ),
    Spec(
        "| scenario | tau | baseline | LAVQA | `ttc` |",
        ("docs/ssm.md",),
        "results/summary.md",
        ("results/summary.csv",),
        check_ttc,
    ),
    Spec(
        "| | merge | right_turn | left_turn |",
        ("docs/ssm.md",),
        "results/ssm/ssm_check.md",
        ("results/ssm/ssm_check.csv",),
        check_ssm,
    ),
    Spec(
        "| scenario | collisions | collision after",
        ("docs/study.md",),
        "results/lookahead_decel.md",
        ("results/trials.csv", "results/lookahead.md", "results/lookahead_decel.md"),
        check_lookahead,
    ),
    Spec(
        "| scenario | method | 0 ms |",
        ("docs/study.md",),
        "results/detection_delays.csv",
        ("results/detection_delays.csv",),
        check_detection_delays,
    ),
)
"""The tables checked, by the start of their header row."""

_TIMINGS = "timings of the code, from a benchmark log in results/performance/*.txt, not rates of the study"
NOT_COVERED = {
    ("docs/console.md", "| key | what it does |"): "the console's keys, no numbers",
    ("docs/console.md", "| quantity | what it is |"): "definitions of the console's records, no numbers",
    ("docs/console.md", "| what | measured |"): "benchmarks/console_timing.py's timings, printed, not committed",
    ("docs/networks.md", "| radius | conflict | traffic |"): _TIMINGS + " (scan_demand_cost_<R>m_*.txt)",
    ("docs/networks.md", "| conflict | traffic | run [s] |"): _TIMINGS + " (scan_demand_cost_450m_state_*.txt)",
    ("docs/performance.md", "| what | command | before |"): _TIMINGS,
    ("docs/performance.md", "| component | before [ms / trial] |"): _TIMINGS,
    ("docs/performance.md", "| change | where | result |"): "the speed-ups and their results, " + _TIMINGS,
    ("docs/performance.md", "| method | before (two runs) |"): _TIMINGS,
    ("docs/performance.md", "| run | what | install |"): "the suite's runs from a fresh clone: " + _TIMINGS,
    ("docs/performance.md", "| method | before: wall / bare SUMO"): _TIMINGS,
    ("docs/performance.md", "| target | measured |"): "targets and verdicts, " + _TIMINGS,
    ("docs/performance.md", "| what (18 trials per method"): _TIMINGS,
    ("docs/performance.md", "| target (2 cores) |"): "targets and verdicts, " + _TIMINGS,
    ("docs/performance.md", "| change | where | how it is checked |"): "the speed-ups and their checks, no rates",
    ("docs/performance.md", "| trials | `trials.jsonl` |"): "memory of benchmarks/sweep_memory.py, not rates",
    ("docs/performance.md", "| run | workers | trial runs |"): "benchmarks/dask_scaling.py's timings, not rates",
    ("docs/risk.md", "| latency tau [ms] | merge (collision"): (
        "`python -m lavqa_sumo.trace`'s output for trial 0: its trace.csv is not committed, so the table "
        "cannot be tied to any committed file"
    ),
    ("docs/risk.md", "| case (40-step horizon"): "the LICP kernels' evaluation speeds, " + _TIMINGS,
    ("docs/risk.md", "| paper | here |"): "the paper's definitions mapped to code, no numbers",
    ("docs/scan.md", "| kind | the ego | the obstacle |"): "the conflict kinds, definitions",
    ("docs/ssm.md", "| column | meaning |"): "the ROC table's columns, definitions",
    ("docs/ssm.md", "| option | value | meaning |"): "SUMO's SSM device settings, configuration",
    ("docs/study.md", "| mechanic | default | why |"): "the mechanics and their sources, no rates",
    ("docs/calibration.md", "| observation | ours | paper | deviation [s] |"): "the perception criterion's "
    "terms in seconds, as results/calibration/perception_criterion/criterion.md prints them, no rates",
    ("docs/study.md", "| scenario | paper | network |"): "the scenarios mapped to the paper, prose",
    ("docs/study.md", "| scenario | start to maneuver [m] |"): (
        "`python -m lavqa_sumo.describe` at the middle of the start ranges: not committed, so the table "
        "cannot be tied to any committed file (start_ranges.csv has medians over 20 draws, other numbers)"
    ),
}
"""The tables not checked, by page and the start of their header row, with the reason."""

TABLES = [table for page in PAGES for table in parse_tables(page)]


def _specs(table: Table) -> list[Spec]:
    return [s for s in COVERED if table.page in s.pages and table.head.startswith(s.header)]


def _excuses(table: Table) -> list[str]:
    return [why for (page, head), why in NOT_COVERED.items() if page == table.page and table.head.startswith(head)]


def check_table(table: Table) -> list[Mismatch]:
    """The mismatches of ``table`` (a covered one) against its files."""
    (spec,) = _specs(table)
    cells = Cells(table, ", ".join(spec.sources))
    spec.check(cells)
    return cells.mismatches


CHECKED = [t for t in TABLES if _specs(t)]


# --- the tests ----------------------------------------------------------------------------------------


def test_every_table_is_covered_or_excused():
    unclassified = [f"{t.page}:{t.line}: {t.head}" for t in TABLES if len(_specs(t)) + len(_excuses(t)) != 1]
    assert not unclassified, "add each to COVERED (with its check) or NOT_COVERED (with the reason):\n" + "\n".join(
        unclassified
    )


def test_every_entry_names_a_table_that_exists():
    stale = [s.header for s in COVERED if not any(s in _specs(t) for t in TABLES)]
    stale += [
        f"{page}: {head}"
        for page, head in NOT_COVERED
        if not any(t.page == page and t.head.startswith(head) for t in TABLES)
    ]
    assert not stale, stale


def test_every_table_whose_text_cites_a_results_table_is_checked():
    citing = [t for t in TABLES if t.cites and not t.cites.endswith((".txt", ".png", ".json"))]
    unchecked = [f"{t.page}:{t.line}: {t.head} (cites {t.cites})" for t in citing if not _specs(t)]
    assert citing and not unchecked, unchecked


def test_every_table_of_percentages_in_the_readme_is_checked():
    rates = [t for t in TABLES if t.page == "README.md" and any(re.search(r"\d%", c) for r in t.rows for c in r.cells)]
    assert rates and all(_specs(t) for t in rates)


@pytest.mark.parametrize("table", CHECKED, ids=[f"{t.page}:{t.line}" for t in CHECKED])
def test_the_table_cites_the_folder_of_the_files_it_is_checked_against(table):
    (spec,) = _specs(table)
    assert table.cites == spec.cites, f"{table.page}:{table.line}: the text above cites {table.cites!r}"
    folder = spec.cites if spec.cites.endswith("/") else spec.cites.rsplit("/", 1)[0] + "/"
    for source in spec.sources:
        assert (ROOT / source).is_file(), source
        assert source.startswith(folder), f"{source} is not in {folder}"


@pytest.mark.parametrize("table", CHECKED, ids=[f"{t.page}:{t.line}" for t in CHECKED])
def test_the_table_prints_what_its_files_hold(table):
    assert table.rows
    mismatches = check_table(table)
    assert not mismatches, "\n".join(map(str, mismatches))


# --- the test can fail --------------------------------------------------------------------------------


def _table(page: str, check: Callable[[Cells], None]) -> Table:
    return next(t for t in CHECKED if t.page == page and _specs(t)[0].check is check)


def _bump(cell: str) -> str | None:
    """``cell`` with the last digit of its first number moved by 5 (past any tie), None without a number."""
    m = re.search(r"\d+(?:\.\d+)?", cell)
    if m is None:
        return None
    changed = m.group()[:-1] + str((int(m.group()[-1]) + 5) % 10)
    return cell[: m.start()] + changed + cell[m.end() :]


def _with_cells(table: Table, row: Row, changes: dict[int, str]) -> Table:
    """``table`` with ``row`` alone, its cells ``changes`` (column -> new text) changed."""
    cells = tuple(changes.get(col, cell) for col, cell in enumerate(row.cells))
    return dataclasses.replace(table, rows=(Row(row.line, cells),))


def test_an_altered_rate_in_the_page_is_reported_with_its_line_and_the_csvs_value():
    table = _table("README.md", check_headline)
    row, col = table.rows[-1], table.header.index("LAVQA (paper)")
    printed = re.match(r"\d+", row.cells[col]).group()
    wrong = str(int(printed) + 10)
    cells = list(row.cells)
    cells[col] = wrong + cells[col][len(printed) :]
    lines = (ROOT / "README.md").read_text().splitlines()
    lines[row.line - 1] = "| " + " | ".join(cells) + " |"  # the page, altered in memory
    found = [m for t in parse_tables("README.md", "\n".join(lines)) if _specs(t) for m in check_table(t)]
    assert [(m.page, m.line, m.column, m.printed, m.expected) for m in found] == [
        ("README.md", row.line, "LAVQA (paper)", wrong, printed)
    ]
    assert "results/summary.csv" in str(found[0])


def test_the_papers_numbers_in_brackets_are_not_checked():
    table = _table("docs/study.md", check_headline)
    row = table.rows[0]
    papers = {
        col: re.sub(r"\(.*\)$", lambda m: re.sub(r"\d", "9", m.group()), cell)
        for col, cell in enumerate(row.cells)
        if cell.endswith(")")
    }
    assert len(papers) == 3 and all(papers[col] != row.cells[col] for col in papers)
    assert check_table(_with_cells(table, row, papers)) == []


def test_an_altered_p_value_and_a_ratio_where_the_csv_has_none_are_reported():
    """The default's headline has no ratio (0 / 0, printed "-"); a ratio printed there, or a changed
    McNemar p, is a mismatch (ratios and their intervals are checked in every table that has them:
    ``test_a_changed_number_in_any_column_is_reported``)."""
    table = _table("docs/study.md", check_headline)
    row = table.rows[0]
    found = check_table(_with_cells(table, row, {7: _bump(row.cells[7])}))
    assert [(m.column, m.printed, m.expected) for m in found] == [(table.header[7], _bump(row.cells[7]), row.cells[7])]
    with pytest.raises(AssertionError, match="no ratio in the CSV"):
        check_table(_with_cells(table, row, {6: "2.00x [1.00-3.00] (6.25x)"}))


@pytest.mark.parametrize("table", CHECKED, ids=[f"{t.page}:{t.line}" for t in CHECKED])
def test_a_changed_number_in_any_column_is_reported(table):
    """In the first row, each column's first number (not the paper's), changed, is a mismatch."""
    row = table.rows[0]
    changed = {}
    for col, cell in enumerate(row.cells):
        if table.header[col].startswith("paper"):
            continue
        ours, bracket, paper = cell.partition(" (") if "(paper)" in table.header[col] else (cell, "", "")
        changed[col] = None if _bump(ours) is None else _bump(ours) + bracket + paper
    unreported = [
        f"{table.header[col]}: {row.cells[col]!r} -> {cell!r}"
        for col, cell in changed.items()
        if cell is not None and not check_table(_with_cells(table, row, {col: cell}))
    ]
    assert any(changed.values()) and not unreported, unreported


def test_a_cell_that_no_longer_reads_as_numbers_is_reported():
    table = _table("docs/latency.md", check_jitter)
    row = table.rows[0]
    (m,) = check_table(_with_cells(table, row, {4: row.cells[4].split(" (")[0]}))
    assert m.line == row.line and m.expected.startswith("a cell like")


@pytest.mark.parametrize(
    "printed, value, kwargs, agrees",
    [
        ("81", 0.81, {"scale": 100}, True),
        ("81.0", 0.81, {"scale": 100}, True),
        ("80", 0.81, {"scale": 100}, False),
        ("23", 0.225, {"scale": 100}, True),  # a tie: either neighbour
        ("22", 0.225, {"scale": 100}, True),
        ("+0.79", 0.79, {}, True),
        ("0.79", -0.79, {}, False),
        ("+0.0", -0.0, {}, True),
        ("inf", math.inf, {}, True),
        ("inf", 10.0, {}, False),
        ("-", math.nan, {}, True),
        ("8.3e-25", 8.271806e-25, {"p": True}, True),
        ("8.2e-25", 8.271806e-25, {"p": True}, False),
        ("3e-15", 3.1086e-15, {"p": True}, True),
        ("1", 1.0, {"p": True}, True),
        ("1", 0.96, {"p": True}, False),  # "1" from :.2g is p >= 0.995
        ("0.5", 0.5, {"p": True}, True),
        ("0.002", 0.001953125, {"p": True}, True),
        ("6.1e-05", 6.103515625e-05, {"p": True}, True),
    ],
)
def test_a_cell_agrees_with_a_value_at_its_printed_precision(printed, value, kwargs, agrees):
    assert (printed in render(printed, value, **kwargs)) is agrees
