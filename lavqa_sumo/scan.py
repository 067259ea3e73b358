"""``python -m lavqa_sumo.scan``: list every conflict of a network and write a scenario file for each.

``python -m lavqa_sumo.scan NET [--sumocfg CFG [--warmup-s 120]] [--cut-radius-m 450|off] --out DIR
[--kinds ...] [--junctions ...] [--max-conflicts N] [--vclass passenger]`` reads a SUMO network (``.net.xml``
or ``.net.xml.gz``), lists its conflict situations for an ego of ``--vclass``
(:func:`lavqa_sumo.sim.conflicts.list_conflicts`: unprotected left turns, entries from minor roads, merges,
turns across pedestrian crossings; the rules are that module's docstring) and writes into ``DIR``:

* ``conflicts.csv``: one row per conflict (its id, kind, junction, the ego's and the obstacle's edges and
  lanes, approaches, speed limits, ``signalized``, ``protected``, and ``scenario``: its file, empty for a
  crossing);
* ``skipped.csv``: what was left out and why (a short approach, a protecting signal, a crossing's scenario);
* ``scenarios/<slug>.toml``: one scenario file per conflict (:mod:`lavqa_sumo.scenario.generate`), with
  ``scenarios/scan.rou.xml``; each loads and ``python -m lavqa_sumo.describe`` takes it. Its obstacle's
  ``arrival_gap_s`` is a placeholder to calibrate;
* ``cut/<slug>/``: each scenario's network, and with ``--sumocfg`` its demand, cut to ``--cut-radius-m``
  around its junction (default 450 m with ``--sumocfg`` or ``--study``, where trials run; a listing alone
  names the whole network unless it is given, so that it takes seconds; :mod:`lavqa_sumo.sim.netcut`: the
  junction's right of way checked identical to the original's; cutRoutes.py for the demand), which its
  file names as ``network`` and ``[traffic] routes``, so a trial loads the streets and steps the road
  users near the conflict, not the district's (``--cut-radius-m off``: the whole network, and ``[traffic]
  sumocfg``); ``[traffic] warmup_s`` is ``--warmup-s`` (default 120 s);
* ``config.json``: the command line and the effective settings.

``conflicts.csv`` lists every conflict found; ``--max-conflicts N`` selects N of them for scenario files
(and the study), spread over the junctions (:func:`lavqa_sumo.study.scan.select_conflicts`); without it,
all of them, or with ``--study`` 24.

``--study`` then studies the selected conflicts (:func:`lavqa_sumo.study.scan.run_scan_study`): each one's
arrival gap calibrated on the calibration seed by the built-in scenarios' criterion (``calibration/``), the
latency sweep over the calibrated ones (``study/``, resumable: run the same command again), and the report:
``ranking.csv``, ``report.md``, ``conflict_map.png``, ``sumo_gui/conflicts.{add.xml,sumocfg}``
(:mod:`lavqa_sumo.study.scan_report`).

Exit codes: 0 done, 1 some trials or calibrations failed (the rest are reported), 2 bad input (one line on
stderr: a missing or unreadable file, an unknown kind, junction or method), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.sim.conflicts import KINDS

__all__ = ["main"]

PROG = "python -m lavqa_sumo.scan"


def _parser() -> argparse.ArgumentParser:
    from lavqa_sumo.study.scan import ScanStudySpec

    d = ScanStudySpec()
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("net", metavar="NET", help="the network, .net.xml or .net.xml.gz")
    p.add_argument("--sumocfg", help="a .sumocfg whose demand each scenario takes as [traffic]")
    p.add_argument(
        "--cut-radius-m",
        default=None,
        help="cut the network (and demand) to this radius around each conflict, or off (default: 450 with "
        "--sumocfg or --study, else off)",
    )
    p.add_argument("--warmup-s", type=float, default=120.0, help="with --sumocfg: [traffic] warmup_s (default 120)")
    p.add_argument("--out", required=True, help="the output folder")
    g = p.add_argument_group("what to list")
    g.add_argument("--kinds", nargs="+", default=list(KINDS), help=f"kinds to list (default all: {' '.join(KINDS)})")
    g.add_argument("--junctions", nargs="+", help="only these junction ids (default: every junction)")
    g.add_argument("--max-conflicts", type=int, help="select N conflicts, spread over the junctions (--study: 24)")
    g.add_argument("--vclass", default="passenger", help="the ego's vehicle class (default passenger)")
    g.add_argument(
        "--min-approach-s",
        type=float,
        default=5.0,
        help="the approach a conflict needs, in seconds at its speed limit (default 5)",
    )
    g.add_argument("--min-approach-m", type=float, help="... or in metres (replaces --min-approach-s)")
    g.add_argument("--max-approach-m", type=float, default=300.0, help="approaches are extended to this (default 300)")
    g.add_argument("--include-protected", action="store_true", help="list signal-protected conflicts too")
    s = p.add_argument_group("the study (--study)")
    s.add_argument("--study", action="store_true", help="calibrate, sweep and rank the selected conflicts")
    s.add_argument("--trials", type=int, default=d.trials, help=f"trials per conflict, latency, method ({d.trials})")
    s.add_argument("--latency-ms", nargs="+", type=float, default=list(d.latency_ms), help="tau (default 200 400)")
    s.add_argument("--methods", nargs="+", default=list(d.methods), help="default: " + " ".join(d.methods))
    s.add_argument("--seed", type=int, default=d.seed, help=f"the evaluation seed (default {d.seed})")
    s.add_argument("--calibration-seed", type=int, default=d.calibration_seed)
    s.add_argument("--calibration-trials", type=int, default=d.calibration_trials, help="per gap candidate")
    s.add_argument("--gap-centres-s", nargs="+", type=float, default=list(d.centres_s))
    s.add_argument("--gap-half-widths-s", nargs="+", type=float, default=list(d.half_widths_s))
    s.add_argument("--workers", type=int, default=d.workers, help=f"worker processes (default {d.workers})")
    s.add_argument("--executor", choices=("processes", "dask"), default="processes")
    s.add_argument("--dask-scheduler", help="run the trials on this Dask scheduler (tcp://HOST:PORT)")
    s.add_argument("--trial-timeout-s", type=float, default=d.trial_timeout_s)
    s.add_argument(
        "--trigger",
        default=d.trigger,
        help=f"when the ego asks: {d.trigger} (the default: a question every 0.1 s), instance (the former "
        "default) or rising_risk",
    )
    s.add_argument("--fresh", action="store_true", help="discard calibrations and trials already in --out")
    s.add_argument("--quiet", action="store_true", help="no progress")
    return p


def _check(args) -> None:
    import sumolib.net.lane

    from lavqa_sumo.study.scan import check_sumocfg, cut_radius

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
        check_sumocfg(Path(args.sumocfg))
    if args.cut_radius_m is None:  # trials will run: cut; a listing alone: files on the whole network, in seconds
        from lavqa_sumo.scenario.generate import CUT_RADIUS_M

        args.cut_radius_m = str(CUT_RADIUS_M) if (args.sumocfg is not None or args.study) else "off"
    args.cut_radius_m = cut_radius(args.cut_radius_m, args.warmup_s)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    command = f"{PROG} {' '.join(argv)}"
    try:
        _check(args)
        from lavqa_sumo.sim.conflicts import list_conflicts
        from lavqa_sumo.study.scan import STUDY_CONFLICTS, ScanStudySpec, write_scan_config

        spec = None
        if args.study:
            spec = ScanStudySpec(
                calibration_seed=args.calibration_seed,
                calibration_trials=args.calibration_trials,
                centres_s=tuple(args.gap_centres_s),
                half_widths_s=tuple(args.gap_half_widths_s),
                seed=args.seed,
                trials=args.trials,
                latency_ms=tuple(args.latency_ms),
                methods=tuple(args.methods),
                workers=args.workers,
                trial_timeout_s=args.trial_timeout_s,
                trigger=args.trigger,
            )
        t0 = time.monotonic()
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
            raise InputError("--" + str(exc)) if str(exc).startswith("junctions:") else exc from None
        listed_s = time.monotonic() - t0
        limit = args.max_conflicts if args.max_conflicts is not None or not args.study else STUDY_CONFLICTS
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: --out exists and is not a folder")
        write_scan_config(out, command, {"argv": argv, **vars(args)}, found, limit, spec, listed_s)
        if spec is None:
            from lavqa_sumo.study.scan import write_listing

            listing = write_listing(found, out, args.net, limit=limit, vclass=args.vclass, **_traffic(args))
            _say_listing(found, listing, out, listed_s)
            return 0
        return _study(args, found, out, spec, limit, command, argv, listed_s)
    except InputError as exc:
        print(f"{PROG}: error: {exc}".replace("\n", " "), file=sys.stderr)
        return 2


def _traffic(args) -> dict:
    return {"sumocfg": args.sumocfg, "lead_s": args.min_approach_s} | {
        k: getattr(args, k) for k in ("cut_radius_m", "warmup_s")
    }


def _say_listing(found, listing, out, listed_s) -> None:
    counts = {k: sum(c.kind == k for c in found.conflicts) for k in KINDS}
    by_kind = ", ".join(f"{n} {k}" for k, n in counts.items() if n)
    print(
        f"{len(found.conflicts)} conflicts at {found.junctions_scanned} junctions ({by_kind or 'none'}), "
        f"{len(listing.skipped)} skipped, listed in {listed_s:.1f} s; wrote {out / 'conflicts.csv'}, "
        f"{out / 'skipped.csv'}, {len(listing.files)} scenario files in {out / 'scenarios'}"
        + (f" ({len(listing.no_file)} conflicts have none, skipped.csv says why)" if listing.no_file else "")
        + f" and {out / 'config.json'}"
        + listing.cut_summary(out)
    )


def _study(args, found, out, spec, limit, command, argv, listed_s) -> int:
    from lavqa_sumo.core.progress import Progress
    from lavqa_sumo.study.scan import run_scan_study

    bars: list[Progress] = []

    def start(n: int) -> None:
        for b in bars:
            b.close()
        bars.append(Progress(n, label="calibrations" if len(bars) == 0 else "trials", enabled=not args.quiet))

    def stage(text: str) -> None:
        if not args.quiet:
            print(f"{PROG}: {text}", file=sys.stderr)

    t0 = time.monotonic()
    try:
        result = run_scan_study(
            found,
            args.net,
            out,
            spec,
            limit=limit,
            vclass=args.vclass,
            **_traffic(args),
            executor=args.executor,
            dask_scheduler=args.dask_scheduler,
            fresh=args.fresh,
            command=command,
            on_stage=stage,
            on_start=start,
            on_item=lambda: bars[-1].update(),
            provenance={"argv": argv, "config_file": None},
        )
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        for b in bars:
            b.close()
    failed_cal = [g for g in result.gaps.values() if g.error]
    sweep = result.sweep
    print(
        f"{len(found.conflicts)} conflicts listed in {listed_s:.1f} s, {len(result.gaps)} calibrated "
        f"({sum(g.chosen is not None for g in result.gaps.values())} chosen), "
        f"studied in {time.monotonic() - t0:.0f} s; "
        f"wrote {result.report}, {out / 'ranking.csv'}, {out / 'conflict_map.png'} and {out / 'sumo_gui'}"
    )
    if sweep is not None and sweep.interrupted:
        print(f"{PROG}: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    rc = 0
    if failed_cal:
        print(f"{PROG}: {len(failed_cal)} calibrations failed; first: {failed_cal[0].error}", file=sys.stderr)
        rc = 1
    if sweep is not None and sweep.failed:
        rows, first = sweep.failures()
        print(f"{PROG}: {sweep.failed} of {rows} trials failed; first: {first}", file=sys.stderr)
        rc = 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
