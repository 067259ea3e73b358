"""The scan study's report (``python -m lavqa_sumo.scan --study``): the conflicts ranked by what latency costs
an operator who ignores it, a map, and the same marks for sumo-gui.

The measure (:func:`ranking`): at each latency tau, the latency-agnostic operator's collision rate minus the
latency-aware one's (``baseline`` minus ``lavqa``, in points of 100 trials), with the reduction ratio
baseline / LAVQA, its paired bootstrap interval and McNemar's p from the sweep's own summary
(:mod:`lavqa_sumo.study.report`); a conflict's rank is by the mean of that difference over the latencies
(ties by id). Beside it the rate of the ego on its own (``proceed``, how dangerous the conflict is at all)
and of the zero-latency operator, when the study ran them: LAVQA far below the zero-latency operator means
the gain is the question protocol's, not latency compensation (docs/study.md, "The results").

:func:`write_report` writes into the scan's folder:

* ``ranking.csv``: one row per studied conflict, ranked (per latency ``baseline_<tau>ms``, ``lavqa_<tau>ms``,
  ``loss_points_<tau>ms``, ``ratio_<tau>ms`` with ``ratio_ci_low_/high_<tau>ms``, ``mcnemar_p_<tau>ms``);
* ``report.md``: what was found, skipped, calibrated and studied, the ranking's top, the kinds compared;
* ``conflict_map.png``: the network with each studied conflict marked at the ego's stop line, coloured by
  the measure, the top ones labelled by rank (uncalibrated ones hollow);
* ``sumo_gui/conflicts.add.xml`` (a POI per studied conflict, named by its scenario's name, the slug of
  its id, coloured as on the map, its id, rank and measure as parameters) and
  ``sumo_gui/conflicts.sumocfg`` (``sumo-gui -c`` opens the network with them).
"""

from __future__ import annotations

import math
import os
from collections import Counter
from pathlib import Path

from lavqa_sumo.core.files import atomic_write_text

__all__ = [
    "TOP",
    "MARK_SPREAD",
    "spread_marks",
    "ranking",
    "report_markdown",
    "draw_map",
    "gui_additional_xml",
    "write_report",
]

TOP = 10
"""Conflicts the map labels and the report's first table lists."""
MARK_SPREAD = 0.02
"""Conflicts that share a stop line are marked on a circle of this share of the map's span around it."""


def _ms(v: float) -> str:
    return f"{v:g}ms"


def ranking(summary, conflicts: dict, gaps: dict, latencies_ms):
    """The ranked table (pandas DataFrame, module docstring) from the sweep's ``summary`` (per scenario,
    latency and method); ``conflicts``: scenario name -> :class:`~lavqa_sumo.sim.conflicts.Conflict`;
    ``gaps``: conflict id -> :class:`~lavqa_sumo.study.scan.GapResult`."""
    import pandas as pd

    rows = []
    for name, c in conflicts.items():
        s = summary[summary["scenario"] == name]
        if s.empty:
            continue
        g = gaps[c.conflict_id].chosen
        row = {
            "conflict_id": c.conflict_id,
            "kind": c.kind,
            "junction_id": c.junction_id,
            "scenario": name,
            "signalized": c.signalized,
            "arrival_gap_s": f"[{g.low:g}, {g.high:g}]",
            "x_m": c.ego_stop_x_m,
            "y_m": c.ego_stop_y_m,
            "trials": int(s["trials"].max()),
            "failed": int(s["failed"].sum()),
        }
        for m in ("proceed", "zero_latency"):
            r = s[s["method"] == m]
            row[m] = float(r["collision_rate"].iloc[0]) if len(r) else math.nan
        losses = []
        for lat in latencies_ms:
            b = s[(s["method"] == "baseline") & (s["latency_ms"] == lat)]
            la = s[(s["method"] == "lavqa") & (s["latency_ms"] == lat)]
            if b.empty or la.empty:
                continue
            b, la = b.iloc[0], la.iloc[0]
            loss = 100 * (float(b["collision_rate"]) - float(la["collision_rate"]))
            losses.append(loss)
            row |= {
                f"baseline_{_ms(lat)}": float(b["collision_rate"]),
                f"lavqa_{_ms(lat)}": float(la["collision_rate"]),
                f"loss_points_{_ms(lat)}": loss,
                f"ratio_{_ms(lat)}": float(la["reduction_ratio"]),
                f"ratio_ci_low_{_ms(lat)}": float(la["ratio_ci_low"]),
                f"ratio_ci_high_{_ms(lat)}": float(la["ratio_ci_high"]),
                f"mcnemar_p_{_ms(lat)}": float(la["mcnemar_p"]),
                f"lavqa_deadlock_rate_{_ms(lat)}": float(la["deadlock_rate"]),
            }
        row["loss_points"] = sum(losses) / len(losses) if losses else math.nan
        rows.append(row)
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    df = df.sort_values(["loss_points", "conflict_id"], ascending=[False, True], kind="mergesort")
    df.insert(0, "rank", range(1, len(df) + 1))
    return df.reset_index(drop=True)


def _pct(v) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.0f}%"


def _p(v: float) -> str:
    return f"{v:.2g}"


def _reason_kind(reason: str) -> str:
    """A skip reason's words before its first number or colon ("ego approach", "protected by signal")."""
    words = []
    for w in reason.split():
        if any(ch.isdigit() for ch in w) or w.endswith(":"):
            break
        words.append(w)
    return " ".join(words) or reason


def report_markdown(rank, listing, gaps: dict, spec, command: str, latencies_ms, failed_note: str) -> str:
    """The report's text (module docstring)."""
    found = Counter(c.kind for c in listing.conflicts)
    reasons = Counter(_reason_kind(s.reason) for s in listing.skipped)
    uncal = [g for g in gaps.values() if g.chosen is None]
    lines = [
        "# Where latency is dangerous: the network's conflicts ranked",
        "",
        f"`{command}`",
        "",
        "## What was found and studied",
        "",
        f"- **Listed**: {len(listing.conflicts)} conflicts ("
        + ", ".join(f"{n} {k}" for k, n in sorted(found.items()))
        + f"); **skipped** {len(listing.skipped)} (`skipped.csv` has each reason"
        + (": " + ", ".join(f"{n} {r}" for r, n in reasons.most_common(4)) if reasons else "")
        + ").",
        f"- **Selected** for the study: {len(listing.selected)} (spread over the junctions; `--max-conflicts`); "
        f"with a scenario file: {len(listing.files)}"
        + (f" ({len(listing.no_file)} have none: a crossing's obstacle is a pedestrian)" if listing.no_file else "")
        + ".",
        f"- **Arrival gaps** calibrated on seed {spec.calibration_seed}, {spec.calibration_trials} `proceed` trials "
        f"per candidate, by the built-in scenarios' criterion (`calibration/`): {len(gaps) - len(uncal)} chosen, "
        f"{len(uncal)} not (reported, not studied)"
        + (
            ": " + ", ".join(f"`{g.conflict_id}`" + (f" ({g.error})" if g.error else "") for g in uncal[:12])
            if uncal
            else ""
        )
        + ("..." if len(uncal) > 12 else "")
        + ".",
        f"- **Studied** on seed {spec.seed}: {len(rank)} conflicts, {spec.trials} trials each per latency and method, "
        f"tau {', '.join(f'{v:g}' for v in latencies_ms)} ms, methods {', '.join(spec.methods)}, the operators' "
        + ("default mechanics" if spec.trigger == "instance" else f"default mechanics but `trigger = {spec.trigger}`")
        + " (docs/study.md). The sweep's own tables: `study/summary.md`, `study/trials.csv`."
        + (f" {failed_note}" if failed_note else ""),
        "",
        "The measure: baseline minus LAVQA collision rate, points of 100 trials, mean over the latencies (per "
        "latency in `ranking.csv`). Ratio = baseline / LAVQA [95% paired bootstrap]; p = McNemar's, uncorrected "
        f"for the {max(1, len(rank)) * len(latencies_ms)} comparisons.",
        "",
    ]
    if len(rank):
        lat_cols = " | ".join(f"tau {v:g} ms: baseline -> LAVQA (p), ratio" for v in latencies_ms)
        lines += [
            f"## The top {min(TOP, len(rank))}",
            "",
            f"| rank | conflict | kind | junction | proceed | {lat_cols} | zero latency | measure [points] |",
            "|---:|---|---|---|---:|" + "---:|" * len(latencies_ms) + "---:|---:|",
        ]
        for _, r in rank.head(TOP).iterrows():
            cells = []
            for v in latencies_ms:
                k = _ms(v)
                if f"baseline_{k}" not in r or (
                    isinstance(r[f"baseline_{k}"], float) and math.isnan(r[f"baseline_{k}"])
                ):
                    cells.append("-")
                    continue
                ratio = r[f"ratio_{k}"]
                ci = f"[{r[f'ratio_ci_low_{k}']:.2f}, {r[f'ratio_ci_high_{k}']:.2f}]"
                cells.append(
                    f"{_pct(r[f'baseline_{k}'])} -> {_pct(r[f'lavqa_{k}'])} ({_p(r[f'mcnemar_p_{k}'])}), "
                    + (f"{ratio:.2f}x {ci}" if math.isfinite(ratio) else "inf")
                )
            lines.append(
                f"| {r['rank']} | `{r['conflict_id']}` | {r['kind']} | {r['junction_id']} | {_pct(r['proceed'])} | "
                + " | ".join(cells)
                + f" | {_pct(r['zero_latency'])} | {r['loss_points']:+.1f} |"
            )
        lines += ["", "## By kind", "", "| kind | studied | measure: median / max [points] | p < 0.05 at every tau |"]
        lines += ["|---|---:|---:|---:|"]
        for kind, g in rank.groupby("kind"):
            ps = [g[f"mcnemar_p_{_ms(v)}"] for v in latencies_ms if f"mcnemar_p_{_ms(v)}" in g]
            sig = sum(all(p.iloc[i] < 0.05 for p in ps) for i in range(len(g))) if ps else 0
            lines.append(
                f"| {kind} | {len(g)} | {g['loss_points'].median():+.1f} / {g['loss_points'].max():+.1f} | {sig} |"
            )
        lines += [
            "",
            "## The map",
            "",
            "![conflicts](conflict_map.png)",
            "",
            "`sumo-gui -c sumo_gui/conflicts.sumocfg` opens the network with a POI per studied conflict (named by "
            "its scenario's name, its id, rank and measure as parameters); each conflict's scenario file is in "
            "`scenarios/` "
            "(`python -m lavqa_sumo.describe FILE`, `python -m lavqa_sumo.sweep --scenario FILE`).",
        ]
    else:
        lines += ["No conflict was studied (none calibrated)."]
    return "\n".join(lines) + "\n"


def spread_marks(points: dict, radius_m: float) -> dict:
    """Conflict id -> its mark: its point (``points``: id -> (x, y), the ego's stop line), or, where several
    share a point (one lane's turns), spread evenly on a circle of ``radius_m`` around it, in id order."""
    groups: dict = {}
    for cid in sorted(points):
        x, y = points[cid]
        groups.setdefault((round(x, 1), round(y, 1)), []).append(cid)
    out = {}
    for (x, y), ids in groups.items():
        for k, cid in enumerate(ids):
            a = 2 * math.pi * k / len(ids)
            r = radius_m if len(ids) > 1 else 0.0
            out[cid] = (x + r * math.cos(a), y + r * math.sin(a))
    return out


def _colours(values):
    """RGB in [0, 1] per value on the package's green-to-red map, 0 and the largest value its ends."""
    import matplotlib

    from lavqa_sumo.sim.gui_export import CMAP

    finite = [v for v in values if math.isfinite(v)]
    lo, hi = min([0.0, *finite]), max([1.0, *finite])
    cmap = matplotlib.colormaps[CMAP]
    return [cmap((v - lo) / (hi - lo))[:3] if math.isfinite(v) else (0.6, 0.6, 0.6) for v in values], (lo, hi)


def draw_map(net, rank, uncalibrated, marks: dict, path: Path, title: str = "") -> Path:
    """``conflict_map.png`` (module docstring); ``uncalibrated``: conflicts drawn hollow; ``marks``: conflict
    id -> where it is drawn (:func:`spread_marks`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    from lavqa_sumo.sim.gui_export import CMAP
    from lavqa_sumo.sim.network import lane_shapes

    shapes = [s for s, _w in lane_shapes(net)]
    fig, ax = plt.subplots(figsize=(9, 8), dpi=110)
    ax.add_collection(LineCollection(shapes, colors="0.75", linewidths=0.6, zorder=1))
    if uncalibrated:
        ax.scatter(
            [marks[c.conflict_id][0] for c in uncalibrated],
            [marks[c.conflict_id][1] for c in uncalibrated],
            s=30,
            facecolors="none",
            edgecolors="0.4",
            zorder=2,
            label="not calibrated (not studied)",
        )
    if len(rank):
        colours, (lo, hi) = _colours(list(rank["loss_points"]))
        xy = [marks[c] for c in rank["conflict_id"]]
        ax.scatter([p[0] for p in xy], [p[1] for p in xy], s=55, c=colours, edgecolors="k", linewidths=0.5, zorder=3)
        for (_, r), p in zip(rank.head(TOP).iterrows(), xy):
            ax.annotate(str(r["rank"]), p, xytext=(4, 4), textcoords="offset points", fontsize=8)
        sm = plt.cm.ScalarMappable(norm=Normalize(lo, hi), cmap=CMAP)
        fig.colorbar(sm, ax=ax, shrink=0.7, label="baseline - LAVQA collision rate [points], mean over tau")
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or "Conflicts ranked by what ignoring latency costs (labels: rank)", fontsize=10)
    if uncalibrated:
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".part.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def gui_additional_xml(rank, marks: dict) -> str:
    """A POI per ranked conflict, named by its id, at its mark (module docstring)."""
    import xml.etree.ElementTree as ET

    from lavqa_sumo.sim.gui_export import xml_comment, xml_text

    root = ET.Element("additional")
    root.append(xml_comment(" python -m lavqa_sumo.scan --study: a POI per studied conflict, coloured by its measure "))
    colours, _ = _colours(list(rank["loss_points"])) if len(rank) else ([], None)
    for (_, r), rgb in zip(rank.iterrows(), colours):
        poi = ET.SubElement(
            root,
            "poi",
            id=str(r["scenario"]),  # the conflict id's slug: SUMO refuses ":" and ">" in an id
            type=f"lavqa_conflict rank {r['rank']}",
            color=",".join(str(int(round(255 * v))) for v in rgb),
            layer="10",
            x=f"{marks[r['conflict_id']][0]:.2f}",
            y=f"{marks[r['conflict_id']][1]:.2f}",
            width="6",
            height="6",
        )
        for key in ("conflict_id", "rank", "kind", "junction_id", "loss_points"):
            v = r[key]
            ET.SubElement(poi, "param", key=key, value=f"{v:.1f}" if isinstance(v, float) else str(v))
    return xml_text(root)


def write_report(out: Path, net, listing, gaps: dict, sweep, spec, command: str):
    """Write the report's files (module docstring) into ``out``: ``(report.md path, every file written)``."""
    from lavqa_sumo.sim.gui_export import sumocfg_xml

    out = Path(out)
    by_name = {Path(listing.files[c.conflict_id]).stem: c for c in listing.selected if c.conflict_id in listing.files}
    summary = None if sweep is None else sweep.summary
    import pandas as pd

    rank = (
        ranking(summary, by_name, gaps, spec.latency_ms)
        if summary is not None and len(summary)
        else pd.DataFrame(columns=["rank", "conflict_id", "loss_points", "x_m", "y_m", "kind"])
    )
    written = []
    atomic_write_text(out / "ranking.csv", rank.to_csv(index=False))
    written.append(out / "ranking.csv")
    failed_note = ""
    if sweep is not None and sweep.failed:
        rows, first = sweep.failures()
        failed_note = (
            f"{sweep.failed} of {rows} trial rows failed (first: {first}); their conflicts' rates count the rest."
        )
    text = report_markdown(rank, listing, gaps, spec, command, spec.latency_ms, failed_note)
    atomic_write_text(out / "report.md", text)
    written.append(out / "report.md")
    uncal = [c for c in listing.selected if c.conflict_id in gaps and gaps[c.conflict_id].chosen is None]
    drawn = [c for c in listing.selected if c.conflict_id in gaps]
    xs = [c.ego_stop_x_m for c in drawn] or [0.0]
    ys = [c.ego_stop_y_m for c in drawn] or [0.0]
    span = max(max(xs) - min(xs), max(ys) - min(ys), 100.0)
    marks = spread_marks({c.conflict_id: (c.ego_stop_x_m, c.ego_stop_y_m) for c in drawn}, MARK_SPREAD * span)
    written.append(draw_map(net, rank, uncal, marks, out / "conflict_map.png"))
    gui = out / "sumo_gui"
    gui.mkdir(parents=True, exist_ok=True)
    atomic_write_text(gui / "conflicts.add.xml", gui_additional_xml(rank, marks))
    net_rel = os.path.relpath(Path(net).resolve(), gui.resolve())
    note = "sumo-gui -c conflicts.sumocfg: the network with a POI per studied conflict (python -m lavqa_sumo.scan)"
    atomic_write_text(gui / "conflicts.sumocfg", sumocfg_xml(Path(net_rel).as_posix(), "conflicts.add.xml", note))
    written += [gui / "conflicts.add.xml", gui / "conflicts.sumocfg"]
    return out / "report.md", written
