"""``python -m lavqa_sumo.scan``: list every conflict of a network and write a scenario file for each.

``python -m lavqa_sumo.scan NET [--sumocfg CFG] --out DIR [--kinds ...] [--junctions ...]
[--max-conflicts N] [--vclass passenger]`` reads a SUMO network (``.net.xml`` or ``.net.xml.gz``), lists its
conflict situations for an ego of ``--vclass`` (:func:`lavqa_sumo.sim.conflicts.list_conflicts`: unprotected
left turns, entries from minor roads, merges, turns across pedestrian crossings; the rules are that module's
docstring) and writes into ``DIR``:

* ``conflicts.csv``: one row per conflict (its id, kind, junction, the ego's and the obstacle's edges and
  lanes, approaches, speed limits, ``signalized``, ``protected``, and ``scenario``: its file, empty for a
  crossing);
* ``skipped.csv``: what was left out and why (a short approach, a protecting signal, a crossing's scenario);
* ``scenarios/<slug>.toml``: one scenario file per conflict (:mod:`lavqa_sumo.scenario.generate`), with
  ``scenarios/scan.rou.xml``; each loads and ``python -m lavqa_sumo.describe`` takes it. Its obstacle's
  ``arrival_gap_s`` is a placeholder to calibrate;
* ``config.json``: the command line and the effective settings.

``--max-conflicts N`` keeps the first N conflicts in id order (the rest are in neither file). Exit codes: 0
done, 2 bad input (one line on stderr: a missing or unreadable file, an unknown kind or junction).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from dataclasses import asdict, fields
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.sim.conflicts import KINDS, Conflict, Skipped

__all__ = ["main", "CONFLICT_COLUMNS", "SKIPPED_COLUMNS"]

PROG = "python -m lavqa_sumo.scan"

CONFLICT_COLUMNS = [f.name for f in fields(Conflict)] + ["scenario"]
"""The columns of ``conflicts.csv`` (edge lists space-separated)."""
SKIPPED_COLUMNS = [f.name for f in fields(Skipped)]


def _csv(columns: list[str], rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: " ".join(v) if isinstance(v, tuple) else v for k, v in r.items()})
    return buf.getvalue()


def _check_sumocfg(path: Path) -> None:
    import xml.etree.ElementTree as ET

    if not path.is_file():
        raise InputError(f"{path}: sumocfg file not found")
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        raise InputError(f"{path}: not XML: {exc}") from None


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("net", metavar="NET", help="the network, .net.xml or .net.xml.gz")
    p.add_argument("--sumocfg", help="a .sumocfg whose demand each scenario takes as [traffic]")
    p.add_argument("--out", required=True, help="the output folder")
    p.add_argument("--kinds", nargs="+", default=list(KINDS), help=f"kinds to list (default all: {' '.join(KINDS)})")
    p.add_argument("--junctions", nargs="+", help="only these junction ids (default: every junction)")
    p.add_argument("--max-conflicts", type=int, help="keep the first N conflicts in id order")
    p.add_argument("--vclass", default="passenger", help="the ego's vehicle class (default passenger)")
    p.add_argument(
        "--min-approach-s",
        type=float,
        default=5.0,
        help="the approach a conflict needs, in seconds at its speed limit (default 5)",
    )
    p.add_argument("--min-approach-m", type=float, help="... or in metres (replaces --min-approach-s)")
    p.add_argument("--max-approach-m", type=float, default=300.0, help="approaches are extended to this (default 300)")
    p.add_argument("--include-protected", action="store_true", help="list signal-protected conflicts too")
    args = p.parse_args(argv)
    try:
        import sumolib.net.lane

        for k in args.kinds:
            if k not in KINDS:
                raise InputError(f"--kinds: unknown kind {k!r} (known: {', '.join(KINDS)})")
        if args.vclass not in sumolib.net.lane.SUMO_VEHICLE_CLASSES:
            raise InputError(f"--vclass: unknown vehicle class {args.vclass!r}")
        if args.max_conflicts is not None and args.max_conflicts < 0:
            raise InputError(f"--max-conflicts: must be >= 0, got {args.max_conflicts}")
        if not args.min_approach_s >= 0 or (args.min_approach_m is not None and not args.min_approach_m >= 0):
            raise InputError("--min-approach-s/--min-approach-m: must be >= 0")
        if not args.max_approach_m > 0:
            raise InputError(f"--max-approach-m: must be > 0, got {args.max_approach_m:g}")
        if args.sumocfg is not None:
            _check_sumocfg(Path(args.sumocfg))
        from lavqa_sumo.sim.conflicts import list_conflicts

        try:
            found = list_conflicts(
                args.net,
                vclass=args.vclass,
                min_approach_s=args.min_approach_s,
                min_approach_m=args.min_approach_m,
                max_approach_m=args.max_approach_m,
                kinds=args.kinds,
                junctions=args.junctions,
                include_protected=args.include_protected,
            )
        except InputError as exc:
            msg = str(exc)
            if msg.startswith("junctions:"):
                raise InputError("--" + msg) from None
            raise
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2

    from lavqa_sumo.core.files import atomic_write_text
    from lavqa_sumo.scenario.generate import write_scenarios

    out = Path(args.out)
    conflicts = list(found.conflicts)
    if args.max_conflicts is not None:
        conflicts = conflicts[: args.max_conflicts]
    written, no_file = write_scenarios(
        conflicts, out / "scenarios", args.net, sumocfg=args.sumocfg, vclass=args.vclass, lead_s=args.min_approach_s
    )
    files = {w.conflict.conflict_id: w.path.relative_to(out).as_posix() for w in written}
    rows = [{**asdict(c), "scenario": files.get(c.conflict_id, "")} for c in conflicts]
    skipped = list(found.skipped) + no_file
    atomic_write_text(out / "conflicts.csv", _csv(CONFLICT_COLUMNS, rows))
    atomic_write_text(out / "skipped.csv", _csv(SKIPPED_COLUMNS, [asdict(s) for s in skipped]))
    from lavqa_sumo import __version__

    counts = {k: sum(c.kind == k for c in conflicts) for k in KINDS}
    settings = {
        "command": f"{PROG} {' '.join(argv)}",
        "argv": argv,
        **vars(args),
        "lavqa_sumo": __version__,
        "junctions_scanned": found.junctions_scanned,
        "conflicts": len(conflicts),
        "conflicts_by_kind": counts,
        "skipped": len(skipped),
        "scenario_files": len(written),
    }
    atomic_write_text(out / "config.json", json.dumps(settings, indent=2) + "\n")
    by_kind = ", ".join(f"{n} {k}" for k, n in counts.items() if n)
    print(
        f"{len(conflicts)} conflicts at {found.junctions_scanned} junctions ({by_kind or 'none'}), "
        f"{len(skipped)} skipped; wrote {out / 'conflicts.csv'}, {out / 'skipped.csv'}, "
        f"{len(written)} scenario files in {out / 'scenarios'} and {out / 'config.json'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
