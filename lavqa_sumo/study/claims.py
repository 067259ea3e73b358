"""The verdict as a table: per claim of the paper, which reading of its mechanics reproduces it (issue 24
item 9), from the sensitivity's summary rows (``results/sensitivity/sensitivity.csv``).

Each claim is a test on the nine cells (three scenarios x 200/300/400 ms) of one reading (a variant
column of the sensitivity), with the paper's rates (:data:`lavqa_sumo.study.report.PAPER_COLLISION_RATES`,
Tables II-IV) where the claim is about them. The tests, stated before they were run on the study (in the
commit that added them):

* ``lavqa_below_baseline``: in every cell LAVQA collides less than the baseline, McNemar p < 0.05
  (Tables II-IV: in every cell of the paper);
* ``ratio_in_ci``: the paper's reduction ratio, recomputed from its rates, inside our paired bootstrap
  95% interval of the ratio, counted over the cells;
* ``ratio_shrinks``: per scenario the reduction ratio falls from 200 to 300 to 400 ms (the paper's do in
  every scenario: 6.25, 2.70, 1.52x in the merge);
* ``lavqa_rises``: per scenario LAVQA's rate rises with latency (the paper's: 16, 37, 66% in the merge);
* ``baseline_near_paper``: the paper's baseline rate inside our Wilson 95% interval, counted over the
  cells;
* ``compensation`` (ours, not a claim of the paper): LAVQA's rate within 5 points of the zero-latency
  operator's in every cell, above or below: it compensates the latency (it does what a latency-free
  operator does), and its edge over the baseline is not an artefact of looking further ahead (far below
  the oracle) nor a loss (far above it).

Beside the verdict, :func:`cost_markdown` gives what each operator's safety costs per reading: the shares
of trials completed and deadlocked and the time lost to the yields.
"""

from __future__ import annotations

import math

from lavqa_sumo.study.report import PAPER_COLLISION_RATES

__all__ = ["CLAIMS", "claim_results", "claims_markdown", "cost_markdown"]

ALPHA = 0.05
COMPENSATION_POINTS = 0.05

CLAIMS = {
    "lavqa_below_baseline": "LAVQA below the baseline in every cell, McNemar p < 0.05 (Tables II-IV, l.468-502)",
    "ratio_in_ci": "the paper's reduction ratio inside our 95% interval (recomputed from its rates)",
    "ratio_shrinks": "the reduction ratio shrinks with latency in every scenario (Tables II-IV)",
    "lavqa_rises": "LAVQA's collision rate rises with latency in every scenario (Tables II-IV)",
    "baseline_near_paper": "the paper's baseline rate inside our Wilson 95% interval",
    "compensation": "ours: LAVQA within 5 points of the zero-latency operator in every cell, above or below",
}
"""Claim key -> what it tests (the rows of the table)."""


def _rows(table, variant: str):
    cells = {}
    for r in table[table["variant"] == variant].to_dict("records"):
        cells[(r["scenario"], int(round(r["latency_ms"])), r["method"])] = r
    return cells


def claim_results(table, variant: str) -> dict[str, tuple[bool, str]]:
    """Claim key -> (holds, the evidence in a few words) for one reading (a ``variant`` of ``table``)."""
    cells = _rows(table, variant)
    keys = sorted({(s, lat) for s, lat, _ in cells}, key=lambda k: (k[0], k[1]))
    scenarios = list(dict.fromkeys(s for s, _ in keys))
    out: dict[str, tuple[bool, str]] = {}

    def get(s, lat, m, col):
        r = cells.get((s, lat, m))
        return math.nan if r is None else float(r[col])

    def lower(s: str, lat: int) -> bool:
        rates = get(s, lat, "lavqa", "collision_rate"), get(s, lat, "baseline", "collision_rate")
        return get(s, lat, "lavqa", "mcnemar_p") < ALPHA and rates[0] < rates[1]

    below = sum(lower(s, lat) for s, lat in keys)
    ps = [p for p in (get(s, lat, "lavqa", "mcnemar_p") for s, lat in keys) if not math.isnan(p)]
    worst = max(ps, default=math.nan)
    out["lavqa_below_baseline"] = (below == len(keys) > 0, f"{below}/{len(keys)}, largest p {worst:.2g}")

    inside = 0
    for s, lat in keys:
        pb, pl = PAPER_COLLISION_RATES.get((s, lat, "baseline")), PAPER_COLLISION_RATES.get((s, lat, "lavqa"))
        if pb is None or pl is None:
            continue
        paper = math.inf if pl == 0 else pb / pl
        lo, hi = get(s, lat, "lavqa", "ratio_ci_low"), get(s, lat, "lavqa", "ratio_ci_high")
        inside += bool(lo <= paper <= hi)
    out["ratio_in_ci"] = (inside == len(keys) > 0, f"{inside}/{len(keys)}")

    def trend(method: str, col: str, falling: bool) -> tuple[bool, str]:
        ok = 0
        for s in scenarios:
            v = [get(s, lat, method, col) for lat in sorted(lat for sc, lat in keys if sc == s)]
            ok += all((a > b) if falling else (a < b) for a, b in zip(v, v[1:]))
        return ok == len(scenarios) > 0, f"{ok}/{len(scenarios)} scenarios"

    out["ratio_shrinks"] = trend("lavqa", "reduction_ratio", falling=True)
    out["lavqa_rises"] = trend("lavqa", "collision_rate", falling=False)

    near = 0
    for s, lat in keys:
        pb = PAPER_COLLISION_RATES.get((s, lat, "baseline"))
        if pb is not None and get(s, lat, "baseline", "ci_low") <= pb <= get(s, lat, "baseline", "ci_high"):
            near += 1
    out["baseline_near_paper"] = (near == len(keys) > 0, f"{near}/{len(keys)}")

    gaps = [get(s, lat, "lavqa", "collision_rate") - get(s, lat, "zero_latency", "collision_rate") for s, lat in keys]
    gaps = [g for g in gaps if not math.isnan(g)]
    if gaps:
        span = f"{100 * min(gaps):+.0f} to {100 * max(gaps):+.0f} points"
        out["compensation"] = (all(abs(g) <= COMPENSATION_POINTS + 1e-9 for g in gaps), span)
    else:
        out["compensation"] = (False, "no zero-latency rows")
    return out


def claims_markdown(table, seed: int | None = None) -> str:
    """Rows: the readings (the variants, in the table's order); columns: the claims; cells: holds or not,
    with the evidence in brief. The trials per cell are the table's (``trials``), the ``seed`` the
    sweeps'."""
    variants = list(dict.fromkeys(table["variant"]))
    counts = sorted({int(n) for n in table["trials"]}) if "trials" in table else []
    trials = "-".join(str(n) for n in sorted({counts[0], counts[-1]})) if counts else "?"
    lines = [
        "# Which reading of the paper's mechanics reproduces which of its claims",
        "",
        "Each cell: **yes** or no, with the evidence over the nine cells of that reading's sweep (three "
        f"scenarios x 200/300/400 ms, {trials} trials each" + ("" if seed is None else f", seed {seed}") + "; the "
        "tests are stated in `lavqa_sumo/study/claims.py`). Rows: `default`, the reconstructed loop; "
        "`text_literal`, the text's reading; the others one change from the default. Columns:",
        "",
        *[f"{i}. {text}" for i, text in enumerate(CLAIMS.values(), 1)],
        "",
        "| reading | " + " | ".join(str(i) for i in range(1, len(CLAIMS) + 1)) + " |",
        "|---|" + "---|" * len(CLAIMS),
    ]
    for v in variants:
        results = claim_results(table, v)
        cells = [f"{'**yes**' if results[k][0] else 'no'} ({results[k][1]})" for k in CLAIMS]
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cost_markdown(table) -> str:
    """The cost of each operator's safety per reading: over its nine cells, the range of its collision
    rates, the mean shares of trials completed and deadlocked, and the mean time lost to the yields
    (``mean_time_lost_s``: the trial's time to complete beyond the ego's own plan's). Rows the variants,
    columns the methods (those of the table, in its order)."""
    variants = list(dict.fromkeys(table["variant"]))
    methods = list(dict.fromkeys(table["method"]))

    def pct(x: float) -> str:
        return "-" if math.isnan(x) else f"{100 * x:.0f}%"

    def cell(g) -> str:
        if not len(g):
            return "-"
        lo, hi = g["collision_rate"].min(), g["collision_rate"].max()
        rates = pct(lo) if lo == hi else f"{100 * lo:.0f}-{pct(hi)}"
        lost = g["mean_time_lost_s"].mean()
        return f"{rates} / {pct(g['completion_rate'].mean())} / {pct(g['deadlock_rate'].mean())} / " + (
            "-" if math.isnan(lost) else f"{lost:.2f} s"
        )

    lines = [
        "## The cost of each operator's safety",
        "",
        "Per reading and method, over its cells: collision rates (lowest-highest) / trials completed / "
        "deadlocked (means) / mean time lost to the yields [s].",
        "",
        "| reading | " + " | ".join(methods) + " |",
        "|---|" + "---|" * len(methods),
    ]
    for v in variants:
        g = table[table["variant"] == v]
        lines.append(f"| {v} | " + " | ".join(cell(g[g["method"] == m]) for m in methods) + " |")
    return "\n".join(lines)
