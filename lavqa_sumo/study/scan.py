"""A whole network's conflicts: the listing's files, and the study over them (``python -m lavqa_sumo.scan``,
issue 25).

:func:`write_listing` writes what the scan found (:func:`lavqa_sumo.sim.conflicts.list_conflicts`):
``conflicts.csv``, ``skipped.csv`` and a scenario file per selected conflict
(:mod:`lavqa_sumo.scenario.generate`). :func:`select_conflicts` chooses which conflicts get a file and are
studied: with a limit, spread over the junctions (the first conflict of every junction, then the second of
every junction, ...; within a junction its kinds in :data:`KIND_ORDER`, then by id), so a capped study sees
as many junctions as it can.

:func:`run_scan_study` is the study (``--study``):

1. **The arrival gaps, on the calibration seed.** Each selected conflict's ``arrival_gap_s`` by the written
   criterion of the built-in scenarios (:data:`lavqa_sumo.study.gap_calibration.CRITERION`: ``proceed``
   trials only, the evaluation seed never), with :attr:`ScanStudySpec.calibration_trials` trials per
   candidate, one conflict per worker process (:func:`lavqa_sumo.study.executor.run_isolated`). Every
   candidate tried goes to ``calibration/arrival_gaps_<conflict>.{csv,md}``; the chosen range is written
   into the conflict's scenario file. A conflict no candidate satisfies is reported and not studied,
   never forced; one whose calibration fails (a worker's error) likewise.
2. **The latency sweep** over the calibrated conflicts with the sweep's own machinery
   (:func:`lavqa_sumo.study.sweep.run_sweep` into ``study/``: worker processes or Dask, resume, the
   failed-trial rows, the effective configuration), the operators' default mechanics.
3. **The report** (:mod:`lavqa_sumo.study.scan_report`).

A run killed at any point resumes: a conflict's calibration is kept once its files are written (with a
fingerprint of its scenario file and the calibration's settings, ``calibration/arrival_gaps_<conflict>.json``,
written last), the sweep resumes from its records, and the report is made from them again.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from lavqa_sumo.core.config import InputError, Range
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.core.seeds import CALIBRATION_SEED, EVALUATION_SEED, evaluation_seed_refused
from lavqa_sumo.sim.conflicts import Conflict, Skipped
from lavqa_sumo.study import gap_calibration

if TYPE_CHECKING:
    from lavqa_sumo.study.sweep import SweepResult

__all__ = [
    "KIND_ORDER",
    "CONFLICT_COLUMNS",
    "SKIPPED_COLUMNS",
    "STUDY_CONFLICTS",
    "ScanStudySpec",
    "Listing",
    "GapResult",
    "ScanStudyResult",
    "gap_note",
    "calibrate_job",
    "select_conflicts",
    "write_listing",
    "check_sumocfg",
    "cut_radius",
    "sweep_config",
    "write_scan_config",
    "calibrate_conflicts",
    "run_scan_study",
]

KIND_ORDER = ("left_turn", "minor_entry_left", "minor_entry_straight", "minor_entry_right", "merge", "crossing")
"""The order a junction's conflicts are selected in (the paper's situations first)."""
CONFLICT_COLUMNS = [f.name for f in fields(Conflict)] + ["selected", "scenario"]
"""The columns of ``conflicts.csv`` (edge lists space-separated)."""
SKIPPED_COLUMNS = [f.name for f in fields(Skipped)]
STUDY_CONFLICTS = 24
"""How many conflicts ``--study`` selects unless ``--max-conflicts`` says otherwise."""


@dataclass(frozen=True)
class ScanStudySpec:
    """The study's settings (``--study``); the defaults are sized for a laptop's minutes (docs/scan.md)."""

    calibration_seed: int = CALIBRATION_SEED
    calibration_trials: int = 20
    """``proceed`` trials per arrival-gap candidate (the built-in scenarios' calibration took 40)."""
    centres_s: tuple[float, ...] = gap_calibration.CENTRES_S
    half_widths_s: tuple[float, ...] = gap_calibration.HALF_WIDTHS_S
    seed: int = EVALUATION_SEED
    trials: int = 30
    """Trials per conflict, latency and method."""
    latency_ms: tuple[float, ...] = (200.0, 400.0)
    methods: tuple[str, ...] = ("proceed", "baseline", "lavqa", "zero_latency")
    workers: int = 2
    trial_timeout_s: float = 600.0
    trigger: str = "cadence"
    """When the ego asks (``OperatorSpec.trigger``): the study's default ``cadence`` (issue 36), or the
    variants ``instance`` (the former default, the paper's VQA instance as we read it) and ``rising_risk``
    (docs/study.md); the rest of the operators' mechanics are the defaults."""

    def __post_init__(self):
        if evaluation_seed_refused(self.calibration_seed):
            raise InputError(f"--calibration-seed: {evaluation_seed_refused(self.calibration_seed)}")
        if not 1 <= self.calibration_trials <= 10_000:
            raise InputError(f"--calibration-trials: must be in [1, 10000], got {self.calibration_trials}")
        if not 1 <= self.trials <= 100_000:
            raise InputError(f"--trials: must be in [1, 100000], got {self.trials}")
        if not self.centres_s or not self.half_widths_s or not all(0 < w <= 5 for w in self.half_widths_s):
            raise InputError("--gap-centres-s/--gap-half-widths-s: at least one each, half widths in (0, 5] s")
        if not self.latency_ms or any(not 0 < v <= 60_000 for v in self.latency_ms):
            raise InputError("--latency-ms: every latency must be in (0, 60000] ms")
        if not {"baseline", "lavqa"} <= set(self.methods):
            raise InputError("--methods: the ranking compares baseline and lavqa; both must be among them")
        if self.workers < 0:
            raise InputError(f"--workers: must be >= 0, got {self.workers}")
        from lavqa_sumo.decision.methods import TRIGGERS

        if self.trigger not in TRIGGERS:
            raise InputError(f"--trigger: must be one of {', '.join(TRIGGERS)}, got {self.trigger!r}")


@dataclass(frozen=True)
class Listing:
    """What the scan wrote: every conflict found, the selected ones with their scenario files."""

    conflicts: tuple[Conflict, ...]
    selected: tuple[Conflict, ...]
    files: dict = field(default_factory=dict)
    """conflict id -> its scenario file (selected conflicts that have one)."""
    skipped: tuple[Skipped, ...] = ()
    """What the listing left out (a short approach, a protecting signal)."""
    no_file: tuple[Skipped, ...] = ()
    """Selected conflicts listed without a scenario file (a crossing, or a file that does not load), with the
    reason; in ``skipped.csv`` too."""
    cuts: dict = field(default_factory=dict)
    """conflict id -> its :class:`~lavqa_sumo.sim.netcut.NetCut` (``--cut-radius-m`` with ``--sumocfg``)."""
    cut_errors: dict = field(default_factory=dict)
    """conflict id -> why its cut failed (its file names the whole network)."""

    def cut_summary(self, out: Path) -> str:
        """The end of the scan's summary line: how many were cut, how many cuts failed and the first reason."""
        text = f"; {len(self.cuts)} cut in {Path(out) / 'cut'}" if self.cuts else ""
        if self.cut_errors:
            first = next(iter(self.cut_errors.values()))
            text += f"; {len(self.cut_errors)} cuts failed (those files name the whole network), first: {first}"
        return text


@dataclass(frozen=True)
class GapResult:
    """One conflict's arrival-gap calibration: the range chosen (None: no candidate met the criterion) or
    the error that stopped it."""

    conflict_id: str
    scenario: str
    chosen: Range | None
    candidates: int
    error: str = ""
    resumed: bool = False


def select_conflicts(conflicts, limit: int | None) -> list[Conflict]:
    """The conflicts a scan writes files for and studies: all (``limit`` None), else ``limit`` of them spread
    over the junctions (module docstring), in that order."""
    conflicts = list(conflicts)
    if limit is None or limit >= len(conflicts):
        return conflicts
    rank = {k: i for i, k in enumerate(KIND_ORDER)}
    by_junction: dict[str, list[Conflict]] = {}
    for c in sorted(conflicts, key=lambda c: (c.junction_id, rank.get(c.kind, len(rank)), c.conflict_id)):
        by_junction.setdefault(c.junction_id, []).append(c)
    out: list[Conflict] = []
    depth = 0
    while len(out) < limit:
        for j in sorted(by_junction):
            if depth < len(by_junction[j]):
                out.append(by_junction[j][depth])
                if len(out) == limit:
                    break
        depth += 1
    return out


def _csv(columns: list[str], rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: " ".join(v) if isinstance(v, tuple) else v for k, v in r.items()})
    return buf.getvalue()


def write_listing(
    found,
    out: Path,
    net,
    *,
    limit: int | None,
    sumocfg=None,
    vclass="passenger",
    lead_s=5.0,
    gaps=None,
    cut_radius_m: float | None = None,
    warmup_s: float | None = None,
):
    """Write ``conflicts.csv`` (every conflict found, ``selected`` and its ``scenario`` file),
    ``skipped.csv`` and ``scenarios/`` (one file per selected conflict, with its ``.sumocfg`` for sumo-gui;
    ``gaps``: conflict id -> the calibrated :class:`~lavqa_sumo.core.config.Range` and its note, written in
    place of the placeholder; with ``cut_radius_m``, each one's cut network (and with ``sumocfg`` demand) in
    ``cut/<slug>/``, :mod:`lavqa_sumo.scenario.generate`); the :class:`Listing`."""
    from lavqa_sumo.scenario.generate import WARMUP_S, write_scenarios

    out = Path(out)
    selected = select_conflicts(found.conflicts, limit)
    written, no_file = write_scenarios(
        selected,
        out / "scenarios",
        net,
        sumocfg=sumocfg,
        vclass=vclass,
        lead_s=lead_s,
        gaps=gaps or {},
        cut_radius_m=cut_radius_m,
        cut_dir=out / "cut",
        warmup_s=WARMUP_S if warmup_s is None else warmup_s,
    )
    files, refused = _gui_files(written)
    no_file = list(no_file) + refused
    chosen = {c.conflict_id for c in selected}
    rows = [
        {
            **asdict(c),
            "selected": c.conflict_id in chosen,
            "scenario": files[c.conflict_id].relative_to(out).as_posix() if c.conflict_id in files else "",
        }
        for c in found.conflicts
    ]
    skipped = tuple(found.skipped)
    atomic_write_text(out / "conflicts.csv", _csv(CONFLICT_COLUMNS, rows))
    atomic_write_text(out / "skipped.csv", _csv(SKIPPED_COLUMNS, [asdict(s) for s in skipped + tuple(no_file)]))
    cuts = {w.conflict.conflict_id: w.cut for w in written if w.cut is not None}
    errors = {w.conflict.conflict_id: w.cut_error for w in written if w.cut_error}
    return Listing(tuple(found.conflicts), tuple(selected), files, skipped, tuple(no_file), cuts, errors)


def check_sumocfg(path: Path) -> None:
    """A ``--sumocfg`` that exists and is XML, else an :class:`InputError` naming it."""
    import xml.etree.ElementTree as ET

    if not path.is_file():
        raise InputError(f"{path}: sumocfg file not found")
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        raise InputError(f"{path}: not XML: {exc}") from None


def cut_radius(text, warmup_s: float = 0.0) -> float | None:
    """``--cut-radius-m``: a radius > 0 [m], or ``off`` (None); ``--warmup-s`` checked beside it."""
    from lavqa_sumo.sim.netcut import check_radius

    if not 0 <= warmup_s <= 3600:
        raise InputError(f"--warmup-s: must be in [0, 3600] s, got {warmup_s:g}")
    if text is None or str(text).strip().lower() == "off":
        return None
    try:
        radius = float(text)
    except ValueError:
        raise InputError(f"--cut-radius-m: a number of metres or off, got {text!r}") from None
    check_radius(radius)
    return radius


def write_scan_config(out: Path, command: str, settings: dict, found, limit, spec, listed_s: float) -> None:
    """``config.json``: the command, its ``settings`` (argv and flags), the study's effective settings and
    what the listing found."""
    from lavqa_sumo import __version__
    from lavqa_sumo.sim.conflicts import KINDS

    config = {
        "command": command,
        **settings,
        "max_conflicts_effective": limit,
        "study_spec": None if spec is None else asdict(spec),
        "lavqa_sumo": __version__,
        "junctions_scanned": found.junctions_scanned,
        "conflicts": len(found.conflicts),
        "conflicts_by_kind": {k: sum(c.kind == k for c in found.conflicts) for k in KINDS},
        "skipped": len(found.skipped),
        "listing_s": round(listed_s, 3),
    }
    Path(out).mkdir(parents=True, exist_ok=True)
    atomic_write_text(Path(out) / "config.json", json.dumps(config, indent=2) + "\n")


def _gui_files(written) -> tuple[dict, list[Skipped]]:
    """Load each written scenario file (a file that does not load is removed and the conflict reported
    with SUMO's or the loader's reason) and write its ``.sumocfg`` and demo route file beside it, so
    ``sumo-gui -c scenarios/<conflict>.sumocfg`` opens it (as ``python -m lavqa_sumo.build`` does for
    the built-in scenarios); ``(conflict id -> file, refused)``."""
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.scenario.sumo_files import demo_routes_text, sumocfg_text

    files, refused = {}, []
    for w in written:
        c = w.conflict
        try:
            sc = load_scenario(w.path)
        except InputError as exc:
            w.path.unlink(missing_ok=True)
            reason = f"its scenario file does not load: {exc}".replace("\n", " ")
            refused.append(
                Skipped(
                    c.conflict_id, c.kind, c.junction_id, c.ego_from_lane, c.ego_to_lane, c.obstacle_from_lane, reason
                )
            )
            continue
        demo = w.path.with_suffix(".demo.rou.xml")
        atomic_write_text(demo, demo_routes_text(sc))
        cfg = sumocfg_text(sc, w.path.parent, demo, generator="python -m lavqa_sumo.scan")
        atomic_write_text(w.path.with_suffix(".sumocfg"), cfg)
        files[c.conflict_id] = w.path
    return files, refused


# --- 1. the arrival gaps ------------------------------------------------------------------------------


def _gap_fingerprint(text: str, spec: ScanStudySpec) -> dict:
    return {
        "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "seed": spec.calibration_seed,
        "trials": spec.calibration_trials,
        "centres_s": list(spec.centres_s),
        "half_widths_s": list(spec.half_widths_s),
    }


def calibrate_job(job: dict) -> dict:
    """One conflict's calibration, in a worker process: every candidate tried and the chosen range."""
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator

    sc = load_scenario(job["file"])
    rows, chosen = gap_calibration.calibrate_gap(
        process_simulator(), sc, job["centres_s"], job["half_widths_s"], job["trials"], job["seed"]
    )
    return {"rows": [asdict(r) for r in rows], "chosen": None if chosen is None else [chosen.low, chosen.high]}


def calibrate_conflicts(
    files: dict,
    out: Path,
    spec: ScanStudySpec,
    command: str,
    on_done: Callable[[GapResult], None] | None = None,
    fresh: bool = False,
) -> dict[str, GapResult]:
    """The arrival gap of each conflict in ``files`` (conflict id -> scenario file, as the scan wrote it,
    with the placeholder), into ``out`` (``arrival_gaps_<name>.{csv,md,json}``); a conflict calibrated
    before with the same file and settings is not run again (unless ``fresh``). Returns conflict id ->
    :class:`GapResult`."""
    from lavqa_sumo.study.executor import run_isolated

    out = Path(out)
    results: dict[str, GapResult] = {}
    jobs = []
    for cid, path in files.items():
        path = Path(path)
        name = path.stem
        fp = _gap_fingerprint(path.read_text(), spec)
        done = out / f"arrival_gaps_{name}.json"
        if done.is_file() and not fresh:
            old = json.loads(done.read_text())
            if old.get("fingerprint") == fp:
                gap = old["chosen"]
                results[cid] = GapResult(cid, name, None if gap is None else Range(*gap), old["candidates"], "", True)
                if on_done is not None:
                    on_done(results[cid])
                continue
        jobs.append(
            (
                cid,
                name,
                fp,
                {
                    "file": str(path.resolve()),
                    "centres_s": list(spec.centres_s),
                    "half_widths_s": list(spec.half_widths_s),
                    "trials": spec.calibration_trials,
                    "seed": spec.calibration_seed,
                },
            )
        )

    def done_one(i, value, error):
        cid, name, fp, _job = jobs[i]
        if error is not None:
            results[cid] = GapResult(cid, name, None, 0, error)
        else:
            rows = [gap_calibration.GapCandidate(**r) for r in value["rows"]]
            chosen = None if value["chosen"] is None else Range(*value["chosen"])
            gap_calibration.write_gap_calibration(out, rows, chosen, f"{command} (conflict {cid})")
            meta = {"conflict_id": cid, "fingerprint": fp, "chosen": value["chosen"], "candidates": len(rows)}
            atomic_write_text(out / f"arrival_gaps_{name}.json", json.dumps(meta, indent=1) + "\n")
            results[cid] = GapResult(cid, name, chosen, len(rows))
        if on_done is not None:
            on_done(results[cid])

    # a candidate runs calibration_trials trials of about 0.1-1 s each; a conflict runs at most all of them
    limit = spec.trial_timeout_s * max(1, len(spec.centres_s) * len(spec.half_widths_s))
    workers = spec.workers or os.cpu_count() or 1
    run_isolated([j[3] for j in jobs], calibrate_job, done_one, workers=workers, timeout_s=limit)
    return {cid: results[cid] for cid in files if cid in results}


# --- 2. the sweep, 3. the report ---------------------------------------------------------------------------


@dataclass
class ScanStudyResult:
    """What :func:`run_scan_study` did."""

    gaps: dict
    sweep: SweepResult | None
    """The sweep's result (None: no conflict was calibrated)."""
    report: Path | None = None
    written: list = field(default_factory=list)


def gap_note(spec: ScanStudySpec, name: str) -> str:
    return (
        f"calibrated on seed {spec.calibration_seed} ({spec.calibration_trials} proceed trials per candidate) by the "
        f"built-in scenarios' criterion: ../calibration/arrival_gaps_{name}.md"
    )


def sweep_config(spec: ScanStudySpec, files, out: Path):
    """The latency sweep's :class:`~lavqa_sumo.study.sweep.SweepConfig` over the calibrated scenario
    ``files``, into ``out``: the study's trials, seed, latencies, methods, workers and time limit, and the
    operators' default mechanics with the study's ``trigger``."""
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.study.kinematics import KinematicsSpec
    from lavqa_sumo.study.sweep import SweepConfig

    return SweepConfig(
        scenarios=tuple(files),
        latency_ms=tuple(spec.latency_ms),
        methods=tuple(spec.methods),
        trials=spec.trials,
        seed=spec.seed,
        workers=spec.workers,
        out=str(out),
        trial_timeout_s=spec.trial_timeout_s,
        operator=OperatorSpec(trigger=spec.trigger),
        # a district's conflicts keep their cars cruising: its approaches are not built for a 5 s start
        # from rest, and their arrival gaps are calibrated cruising
        kinematics=KinematicsSpec(kind="cruise"),
    )


def run_scan_study(
    found,
    net,
    out: Path,
    spec: ScanStudySpec,
    *,
    limit: int | None,
    sumocfg=None,
    vclass: str = "passenger",
    lead_s: float = 5.0,
    cut_radius_m: float | None = None,
    warmup_s: float | None = None,
    executor: str = "processes",
    dask_scheduler: str | None = None,
    fresh: bool = False,
    command: str = "python -m lavqa_sumo.scan",
    on_stage: Callable[[str], None] | None = None,
    on_start: Callable[[int], None] | None = None,
    on_item: Callable[[], None] | None = None,
    provenance: dict | None = None,
) -> ScanStudyResult:
    """The study over the scan ``found`` of network ``net`` (module docstring), into ``out``."""
    from lavqa_sumo.decision.methods import method_names
    from lavqa_sumo.study.scan_report import write_report
    from lavqa_sumo.study.sweep import FigureOptions, run_sweep

    unknown = sorted(set(spec.methods) - set(method_names()))
    if unknown:
        raise InputError(f"--methods: unknown method {unknown[0]!r}")
    out = Path(out)
    say = on_stage or (lambda text: None)
    traffic = {"sumocfg": sumocfg, "cut_radius_m": cut_radius_m, "warmup_s": warmup_s}
    listing = write_listing(found, out, net, limit=limit, vclass=vclass, lead_s=lead_s, **traffic)
    say(f"calibrating the arrival gaps of {len(listing.files)} conflicts on seed {spec.calibration_seed}")
    if on_start is not None:
        on_start(len(listing.files))
    gaps = calibrate_conflicts(
        listing.files,
        out / "calibration",
        spec,
        command,
        on_done=lambda r: on_item() if on_item else None,
        fresh=fresh,
    )
    calibrated = {cid: g for cid, g in gaps.items() if g.chosen is not None}
    listing = write_listing(
        found,
        out,
        net,
        limit=limit,
        vclass=vclass,
        lead_s=lead_s,
        **traffic,
        gaps={cid: (g.chosen, gap_note(spec, g.scenario)) for cid, g in calibrated.items()},
    )
    result = ScanStudyResult(gaps, None)
    if calibrated:
        files = [str(listing.files[cid].resolve()) for cid in sorted(calibrated)]
        config = sweep_config(spec, files, out / "study")
        say(f"the latency sweep over {len(files)} calibrated conflicts")
        result.sweep = run_sweep(
            config,
            out / "study",
            executor,
            dask_scheduler=dask_scheduler,
            fresh=fresh,
            figures=FigureOptions(study=False),
            on_start=on_start,
            on_trial=on_item,
            on_notice=say,
            provenance=provenance,
        )
    result.report, result.written = write_report(out, net, listing, gaps, result.sweep, spec, command)
    return result
