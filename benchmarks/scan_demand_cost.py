"""What a trial costs with a district's demand, before and after the network and demand are cut to the
conflict's surroundings (issue 25, item 5; :mod:`lavqa_sumo.sim.netcut`): the A10KW district shipped in the
eclipse-sumo wheel, with its own demand (``game/A10KW.sumocfg``), per conflict and per run.

    python benchmarks/scan_demand_cost.py [--trials 3] [--seed 1] [--radius-m 450] [--warmup-s 120]
        [--out DIR] [--conflicts SLUG ...]

Scans the district twice (``python -m lavqa_sumo.scan --sumocfg``: ``--cut-radius-m off``, the whole
district's network and demand, "before"; ``--cut-radius-m R``, the cut, "after"), writes a third copy of
each studied conflict's scenario without ``[traffic]`` ("none": the whole network, no background traffic,
no warm-up), and runs the same ``proceed`` trials (latency 0, the sweep's trial seeds of ``--seed``) of each
in this process, one SUMO at a time. Per run: the wall time of the whole trial (``run_trial``: loading,
the reference, the warm-up, the trial), the trial's own steps (from the ego's insertion to the end), the
vehicles SUMO steps at the ego's insertion and at most during the trial (``libsumo.vehicle.getIDCount``),
and the ratios against "none" (the issue's target: "after" within 3x of "none") and "before"/"after".
"after + state": the cut with both levers, each seed's warm-up saved as SUMO state (``TrialConfig.
warmup_cache``, made by an untimed first pass of the same trials, as a study's later runs of a seed would
find it) and the timed runs started from it; a state SUMO would not restore exactly is refused and
stepped, and the output says how many were kept.
"In the cut area": the vehicles on the cut network's edges, counted every 0.1 s (in "before" too: how many of
the district's vehicles near the conflict the cut demand reproduces). An untimed trial runs first (the
process's one-off costs). The machine's load (other studies) enters every figure alike; medians are printed.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

A10KW = Path("game/A10KW/osm.net.xml")
SUMOCFG = Path("game/A10KW.sumocfg")
CONFLICTS = (
    "left_turn-59909485-225981818-3_0--256366931-3_0-8008670-0_0",
    "left_turn-2840903166-279915154-0_0--279915146_0--279915154-1_0",
)
"""Two of the district's conflicts its demand drives through (most of its junctions see none of it)."""
VARIANTS = ("before", "after", "after + state", "none")


def _tools() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME) / "tools"


def _scan(out: Path, radius: str, warmup_s: float, junctions=()) -> None:
    from lavqa_sumo import scan

    tools = _tools()
    argv = [str(tools / A10KW), "--sumocfg", str(tools / SUMOCFG), "--out", str(out)]
    argv += ["--junctions", *junctions] if junctions else []
    if scan.main(argv + ["--cut-radius-m", radius, "--warmup-s", f"{warmup_s:g}"]) != 0:
        raise SystemExit(f"the scan into {out} failed")


def _without_traffic(path: Path) -> Path:
    """A copy of the scenario file without its ``[traffic]`` table (same name, so the same trial seeds)."""
    text = re.sub(r"\n\[traffic\].*", "\n", path.read_text(), flags=re.S)
    out = path.with_name(path.stem + ".none.toml")
    out.write_text(text)
    return out


def _area(net: Path) -> frozenset[str]:
    """The edge ids (internal ones too) of a cut network: where "in the area" counts vehicles."""
    import xml.etree.ElementTree as ET

    return frozenset(e.get("id", "") for e in ET.parse(net).getroot().iter("edge"))


def run(scenario_file: Path, trials: int, seed: int, area: frozenset[str], warmup_cache=None) -> list[dict]:
    """The ``proceed`` trials of one scenario file: per run its costs and vehicle counts (all of them, and
    those on the edges of ``area``)."""
    import libsumo

    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    sc = load_scenario(scenario_file)
    sim = process_simulator()
    rows = []
    for i in range(trials):
        seen: dict = {"t0": None, "steps": 0, "at_insertion": 0, "peak": 0, "area_at_insertion": 0, "area_peak": 0}

        def on_step(view, seen=seen) -> None:
            n = libsumo.vehicle.getIDCount()
            if seen["steps"] % 10 == 0 or seen["t0"] is None:  # every 0.1 s: the count costs a call per vehicle
                inside = sum(libsumo.vehicle.getRoadID(v) in area for v in libsumo.vehicle.getIDList())
                seen["area_peak"] = max(seen["area_peak"], inside)
            if seen["t0"] is None:
                seen["t0"], seen["at_insertion"], seen["area_at_insertion"] = time.perf_counter(), n, inside
            seen["steps"] += 1
            seen["peak"] = max(seen["peak"], n)

        config = TrialConfig(
            method="proceed",
            latency_ms=0.0,
            trial=i,
            seed=trial_seed(seed, sc.name, i),
            on_step=on_step,
            warmup_cache=warmup_cache,
        )
        t = time.perf_counter()
        result = run_trial(sim, sc, config)
        end = time.perf_counter()
        rows.append(
            {
                "run_s": end - t,
                "trial_s": end - (seen["t0"] or end),
                "steps": seen["steps"],
                "at_insertion": seen["at_insertion"],
                "peak": seen["peak"],
                "area_at_insertion": seen["area_at_insertion"],
                "area_peak": seen["area_peak"],
                "collided": bool(result.row.get("collided")),
            }
        )
    return rows


def _med(rows: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--seed", type=int, default=1, help="the sweep's seed the trial seeds derive from")
    p.add_argument("--radius-m", default="450", help="--cut-radius-m of the cut scan (default 450)")
    p.add_argument("--warmup-s", type=float, default=120.0, help="[traffic] warmup_s (default 120)")
    p.add_argument(
        "--out",
        default=str(Path(tempfile.gettempdir()) / "scan_demand_cost"),
        help="default: scan_demand_cost in the system's temporary folder",
    )
    p.add_argument("--conflicts", nargs="+", default=list(CONFLICTS), help="scenario slugs of the scan")
    args = p.parse_args(argv)
    out = Path(args.out)
    from lavqa_sumo.sim.sumo import process_simulator  # noqa: F401  (libsumo loaded before the clock starts)

    t = time.perf_counter()
    _scan(out / "whole", "off", args.warmup_s)
    t_whole = time.perf_counter() - t
    import csv

    rows = {Path(r["scenario"]).stem: r for r in csv.DictReader((out / "whole" / "conflicts.csv").open())}
    missing = [s for s in args.conflicts if s not in rows]
    if missing:
        raise SystemExit(f"{missing[0]}: no such scenario in {out / 'whole' / 'scenarios'}")
    junctions = sorted({rows[s]["junction_id"] for s in args.conflicts})
    t = time.perf_counter()
    _scan(out / "cut", args.radius_m, args.warmup_s, junctions)
    t_cut = time.perf_counter() - t
    print(
        f"scans: whole district {t_whole:.1f} s; cut at {args.radius_m} m, {len(junctions)} junctions' conflicts: "
        f"{t_cut:.1f} s (cached on a rerun)"
    )
    lines = [
        f"A10KW, proceed, latency 0, {args.trials} trials (seeds of --seed {args.seed}), warm-up {args.warmup_s:g} s, "
        f"cut radius {args.radius_m} m; medians per run",
        "",
        "| conflict | traffic | run [s] | trial's steps [s] | steps | vehicles at insertion | peak | "
        "in the cut area at insertion | peak | collided | run / none | trial / none |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    first = True
    states: list[str] = []
    for slug in args.conflicts:
        files = {
            "before": out / "whole" / "scenarios" / f"{slug}.toml",
            "after": out / "cut" / "scenarios" / f"{slug}.toml",
        }
        if not files["before"].is_file():
            raise SystemExit(f"{slug}: no such scenario in {out / 'whole' / 'scenarios'}")
        files["none"] = _without_traffic(files["before"])
        area = _area(out / "cut" / "cut" / slug / "net.net.xml")
        if first:  # an untimed trial first: the process's one-off costs (imports, compiled kernels)
            run(files["none"], 1, args.seed + 1, area)
            first = False
        res = {}
        for v in ("none", "after", "before"):
            print(f"{slug} {v}: {args.trials} trials ...", file=sys.stderr, flush=True)
            res[v] = run(files[v], args.trials, args.seed, area)
        # the first lever on top of the cut: each seed's warm-up state made by an untimed first pass, then
        # the timed runs start from it (as every run of a seed after the first would in a study)
        cache = out / "warmup_states" / slug
        print(f"{slug} after + state: {args.trials} trials, twice ...", file=sys.stderr, flush=True)
        run(files["after"], args.trials, args.seed, area, cache)
        res["after + state"] = run(files["after"], args.trials, args.seed, area, cache)
        kept, refused = (len(list(cache.glob(f"*.{ext}"))) for ext in ("xml.gz", "inexact"))
        states.append(
            f"{slug[:40]}: {kept} warm-up states kept, {refused} refused as inexact (the trials' and the "
            f"reference's) in {cache}"
        )
        none_run, none_trial = _med(res["none"], "run_s"), _med(res["none"], "trial_s")
        for v in VARIANTS:
            r = res[v]
            lines.append(
                f"| {slug[:40]} | {v} | {_med(r, 'run_s'):.2f} | {_med(r, 'trial_s'):.2f} | {_med(r, 'steps'):.0f} | "
                f"{_med(r, 'at_insertion'):.0f} | {_med(r, 'peak'):.0f} | {_med(r, 'area_at_insertion'):.0f} | "
                f"{_med(r, 'area_peak'):.0f} | {sum(x['collided'] for x in r)}/{len(r)} | "
                f"{_med(r, 'run_s') / none_run:.1f}x | {_med(r, 'trial_s') / none_trial:.1f}x |"
            )
        b = res["before"]
        for v in ("after", "after + state"):
            a = res[v]
            lines.append(
                f"| | before / {v} | {_med(b, 'run_s') / _med(a, 'run_s'):.1f}x | "
                f"{_med(b, 'trial_s') / _med(a, 'trial_s'):.1f}x | | | | | | | | |"
            )
    print("\n".join(lines + [""] + states))
    return 0


if __name__ == "__main__":
    sys.exit(main())
