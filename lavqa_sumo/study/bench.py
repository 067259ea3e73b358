"""What a trial costs, per method, against bare SUMO on the same trials (``python -m lavqa_sumo.bench``).

:func:`method_benchmark`: for each scenario and trial (the sweep's seeds), each method is run once on the
same trial and timed (wall clock, after the trial's reference is recorded, which is cached per process
in a sweep too); then that trial's ego commands are replayed into SUMO with nothing else (no tracking,
no risk, no operator): the bare-SUMO time of the same trial. Printed per method: the mean wall time per
trial, the mean bare-SUMO time, and their ratio (the figure to compare across machines); and the
collision-probability throughput of :func:`lavqa_sumo.risk.collision_probability_batch` at the
operating point of an LICP call (3 modes x the horizon's steps, EKF covariance).

:func:`profile_trials` runs the trials under a sampling profiler and prints where a trial's time goes,
by component: SUMO itself, the boundary around it, tracking, LICP, the operator, the ego's control, the
trial's setup, and the loop's own bookkeeping.

:func:`study_benchmark` runs the default study (the sweep at the paper's settings, figures included,
2 workers, into a temporary folder) and prints its wall time beside the floor: the bare-SUMO time of its
trial runs (their steps times the bare-SUMO time per step measured on a sample of the same trials),
divided among the workers.

:func:`licom_benchmark` times the LICOM: a 200 x 200 grid of 0.5 m cells for one latency, the fast path
(fastest of 7) against the exact evaluation, with their largest difference.

:func:`road_users_benchmark`: a trial with N parked road users beside the designated obstacle against
bare SUMO on the same traffic.

Each prints its table on stdout as it goes (a benchmark's result is its printout).
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.machine import cpu_name
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.boundary import STEP_S

__all__ = [
    "PROFILE_COMPONENTS",
    "risk_throughput",
    "raw_libsumo_replay",
    "method_benchmark",
    "licp_question_benchmark",
    "target_summary",
    "TARGETS",
    "study_benchmark",
    "profile_trials",
    "parked_users_routes",
    "road_users_benchmark",
    "licom_benchmark",
]

_REST = "trial loop: bookkeeping, recording, the rest"
_LICP = "LICP: map matching, prediction, collision probability"

PROFILE_COMPONENTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # (component, the code that is its: "file suffix" or "file suffix:function"), in order of precedence
    (
        _LICP,
        ("risk/licp.py", "risk/prediction.py", "risk/collision.py", "sim/network.py", "study/stages/track.py:get"),
    ),
    ("tracking: observation noise and EKF", ("risk/tracking.py", "risk/ekf.py")),
    (
        "judging: footprints, near misses",
        (
            "risk/geometry.py:rectangles_overlap",
            "risk/geometry.py:rectangles_distance",
            "study/stages/judge.py:observe",
        ),
    ),
    ("ego control: controller and reference pose", ("ego/control.py", "ego/reference.py:pose_at")),
    ("operator: trigger, questions, answers", ("decision/operator.py", "decision/methods.py", "decision/vqa.py")),
    (
        "trial setup: start conditions, arrival timing, speed profile",
        (
            "scenario/load.py",
            "study/arrival.py",
            "study/obstacle.py",
            "study/trial.py:trial_setup",
            "study/reference.py",
        ),
    ),
    ("boundary: reading the world, commanding (ours)", ("sim/sumo.py", "sim/boundary.py", "risk/geometry.py")),
)
"""Where :func:`profile_trials` puts a sample of a trial's time: SUMO when the sample falls in a libsumo
call (by the call: step, the ego's commands, start and close, the reads); else the first component here
with code anywhere on the sample's stack (so a controller step inside the LICP counts as LICP); else the
trial loop's own bookkeeping (``run_trial`` itself)."""

_SUMO_CALLS = {
    "step": "SUMO: step",
    "simulationStep": "SUMO: step",
    "moveToXY": "SUMO: ego command (moveToXY, setSpeed)",
    "setSpeed": "SUMO: ego command (moveToXY, setSpeed)",
    "start": "SUMO: start and close",
    "close": "SUMO: start and close",
    "load": "SUMO: start and close",
    "add": "SUMO: start and close",
}
_SUMO_READS = "SUMO: reads (positions, speeds, ids)"
_SUMO_LINES = (
    ("simulation_step(", "SUMO: step"),
    ("vehicle_moveToXY(", "SUMO: ego command (moveToXY, setSpeed)"),
    ("vehicle_setSpeed(EGO_ID", "SUMO: ego command (moveToXY, setSpeed)"),
    *((f"{name}(", _SUMO_READS) for name in ("get_pos", "get_angle", "get_speed", "get_road", "get_lane_pos")),
    *((f"{name}(", _SUMO_READS) for name in ("get_dist", "getIDList", "getDepartedIDList", "getCollisions")),
    ("getIDCount(", _SUMO_READS),
)
"""The boundary's lines (:mod:`lavqa_sumo.sim.sumo`) that call libsumo's compiled functions directly, by a
token of the line: the SUMO call a sample taken there was in."""


def risk_throughput(horizon_steps: int = 40, repeats: int = 200) -> tuple[float, float]:
    """(evaluations per second, microseconds per evaluation) of the batched collision probability.

    The operating point of an LICP call: 3 mixture modes x ``horizon_steps`` steps, position sd
    about 0.5 m, heading sd 0.03 rad, an obstacle 3-6 m from the ego poses (the near case, where the
    far cut does not apply).
    """
    from lavqa_sumo.risk.collision import collision_probability_batch

    rng = np.random.default_rng(0)
    h = horizon_steps
    ego = np.column_stack([np.linspace(0, 8, h), np.zeros(h), np.zeros(h)])[None]
    means = np.stack(
        [np.column_stack([np.linspace(6, 3, h), np.full(h, 1.0 + j), np.full(h, np.pi / 2)]) for j in range(3)]
    )
    cov = np.diag([0.25, 0.25, 0.03**2])
    covs = np.broadcast_to(cov, (3, h, 3, 3)).copy() * rng.uniform(0.8, 1.2, size=(3, h, 1, 1))
    collision_probability_batch(ego, (4.6, 1.9), means, covs, (4.5, 1.8))
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeats):
            collision_probability_batch(ego, (4.6, 1.9), means, covs, (4.5, 1.8))
        best = min(best, (time.perf_counter() - t0) / repeats)
    n = 3 * h
    return n / best, 1e6 * best / n


class _StackSampler:
    """A sampling profiler: every ``interval_s`` of the process's CPU time (``ITIMER_PROF``, so SUMO's
    C++ counts too) the signal handler files the interrupted stack under a component. A signal that
    arrives inside a libsumo call is handled when the call returns to Python, so the sample's innermost
    frame names the call: libsumo's Python wrapper, or (where the boundary calls libsumo's compiled
    functions directly) the boundary's line that calls it (:data:`_SUMO_LINES`)."""

    def __init__(self, interval_s: float = 0.0005):
        self.interval_s = interval_s
        self.counts: dict[str, int] = {}
        self.detail: dict[str, dict[str, int]] = {_REST: {}, _LICP: {}}
        """The samples of the trial loop's rest and of the LICP by the innermost function of the package on
        their stack (a compiled kernel's samples fall to the function that called it)."""

    @staticmethod
    def classify(frame) -> str | None:
        inner = frame.f_code.co_filename.replace("\\", "/")
        if "/libsumo/" in inner:
            return _SUMO_CALLS.get(frame.f_code.co_name, _SUMO_READS)
        if inner.endswith("lavqa_sumo/sim/sumo.py"):
            import linecache

            line = linecache.getline(frame.f_code.co_filename, frame.f_lineno)
            for token, label in _SUMO_LINES:
                if token in line:
                    return label
        stack = []
        in_trial = False
        f = frame
        while f is not None:
            file = f.f_code.co_filename.replace("\\", "/")
            stack.append((file, f.f_code.co_name))
            if file.endswith("lavqa_sumo/study/trial.py") and f.f_code.co_name == "run_trial":
                in_trial = True
            f = f.f_back
        if not in_trial:
            return None  # outside the trials (the warm-up runs, the profiler itself)
        for label, codes in PROFILE_COMPONENTS:
            for code in codes:
                suffix, _, fn = code.partition(":")
                if any(file.endswith("lavqa_sumo/" + suffix) and (not fn or name == fn) for file, name in stack):
                    return label
        return _REST

    def _handler(self, signum, frame) -> None:
        label = self.classify(frame) if frame is not None else None
        if label is not None:
            self.counts[label] = self.counts.get(label, 0) + 1
        detail = self.detail.get(label) if label is not None else None
        if detail is not None:
            f = frame
            while f is not None:  # past a library's frames (a named tuple's __new__, numba's boxing)
                file = f.f_code.co_filename.replace("\\", "/")
                if "lavqa_sumo/" in file:
                    where = f"{file.rsplit('lavqa_sumo/', 1)[1]}:{f.f_code.co_name}"
                    detail[where] = detail.get(where, 0) + 1
                    break
                f = f.f_back

    def __enter__(self):
        import signal

        self._old = signal.signal(signal.SIGPROF, self._handler)
        signal.setitimer(signal.ITIMER_PROF, self.interval_s, self.interval_s)
        return self

    def __exit__(self, *exc):
        import signal

        signal.setitimer(signal.ITIMER_PROF, 0.0, 0.0)
        signal.signal(signal.SIGPROF, self._old)


def raw_libsumo_replay(scenario, result, seed: int, compiled: bool = True) -> tuple[int, float]:
    """The floor under bare SUMO: a trial's ego commands replayed by libsumo called directly, its compiled
    functions or its public Python API (:func:`lavqa_sumo.sim.sumo.raw_replay`); ``(steps, seconds of
    the stepping loop)``."""
    from lavqa_sumo.sim.sumo import raw_replay
    from lavqa_sumo.study.trial import trial_setup, trial_steps

    setup = trial_setup(scenario, result.start, seed, True, STEP_S, trial_steps(scenario, result.reference, STEP_S))
    return raw_replay(setup, result.ego_commands, compiled)


def method_benchmark(sim, scenarios, methods, trials: int, base_seed: int, latency_ms: float, operator) -> dict:
    """Print, per method, the mean wall time of a trial and of bare SUMO replaying its ego commands (and
    their ratio and the bare-SUMO time per step), bare SUMO's floor with libsumo called directly, and the
    collision-probability throughput at the operator's horizon; ``{"ratios": {method: ratio}, "boundary":
    ratio}`` (the boundary's stepping loop over libsumo's compiled functions called directly; the line
    before it also gives its ratio over libsumo's public Python API, the floor before issue 26)."""
    from lavqa_sumo.scenario.load import draw_start_conditions
    from lavqa_sumo.study.reference import reference_for
    from lavqa_sumo.study.trial import TrialConfig, replay_commands, run_trial, trial_seed

    for m in methods:  # untimed: load the compiled kernels and the road graph, as a sweep's worker has
        seed = trial_seed(base_seed, scenarios[0].name, 0)
        run_trial(
            sim, scenarios[0], TrialConfig(method=m, latency_ms=latency_ms, trial=0, seed=seed, operator=operator)
        )
    wall: dict[str, list[float]] = {m: [] for m in methods}
    bare: dict[str, list[float]] = {m: [] for m in methods}
    steps: dict[str, list[int]] = {m: [] for m in methods}
    raw_steps, raw_s, api_s = 0, 0.0, 0.0  # api_s: the same replays through libsumo's public API
    loop_s: list[float] = []  # the boundary's stepping loops on the same trials as raw_s
    for sc in scenarios:
        for i in range(trials):
            seed = trial_seed(base_seed, sc.name, i)
            start = draw_start_conditions(sc, np.random.default_rng(seed))
            reference_for(sim, sc, start.ego_depart_pos_m, start.ego_depart_speed_mps)  # recorded once, cached
            for m in methods:
                t0 = time.perf_counter()
                r = run_trial(
                    sim, sc, TrialConfig(method=m, latency_ms=latency_ms, trial=i, seed=seed, operator=operator)
                )
                wall[m].append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                loops = loop_s if m == methods[0] else None
                steps[m].append(replay_commands(sim, sc, r, seed, loop_s=loops) + 1)  # the same ego commands
                bare[m].append(time.perf_counter() - t0)
                if m == methods[0]:
                    n_raw, t_raw = raw_libsumo_replay(sc, r, seed)
                    raw_steps, raw_s = raw_steps + n_raw, raw_s + t_raw
                    api_s += raw_libsumo_replay(sc, r, seed, compiled=False)[1]
    n = len(bare[methods[0]])
    print(
        f"machine: {cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; "
        f"{n} trials per method ({', '.join(s.name for s in scenarios)}), tau {latency_ms:g} ms, "
        f"horizon {operator.horizon_s:g} s"
    )
    print(f"{'method':<14}{'wall / trial':>14}{'bare SUMO / trial':>20}{'ratio':>8}{'bare SUMO / step':>19}")
    ratios = {}
    for m in methods:
        w, b = float(np.mean(wall[m])), float(np.mean(bare[m]))
        per_step = 1e6 * float(np.sum(bare[m])) / float(np.sum(steps[m]))
        ratios[m] = w / b
        print(f"{m:<14}{w * 1000:>11.1f} ms{b * 1000:>17.1f} ms{w / b:>7.2f}x{per_step:>16.1f} us")
    boundary_us, raw_us = 1e6 * sum(loop_s) / max(raw_steps, 1), 1e6 * raw_s / max(raw_steps, 1)
    api_us = 1e6 * api_s / max(raw_steps, 1)
    print(
        f"bare SUMO's floor, libsumo called directly (the same commands, step and reads, no start/close): "
        f"{raw_us:.1f} us per step by its compiled functions, {api_us:.1f} us by its public Python API "
        f"({methods[0]}'s trials)"
    )
    print(
        f"the boundary's stepping loop on the same trials (command_ego + step through sim.sumo, no start/close): "
        f"{boundary_us:.1f} us per step, {boundary_us / max(raw_us, 1e-9):.2f}x libsumo's compiled functions "
        f"(target 1.2x), {boundary_us / max(api_us, 1e-9):.2f}x its public API"
    )
    eps, us = risk_throughput(int(round(operator.horizon_s / STEP_S)))
    print(
        f"collision probability (batched, 3 modes x {int(round(operator.horizon_s / STEP_S))} steps): "
        f"{eps:,.0f} evaluations/s ({us:.1f} us each)"
    )
    return {
        "ratios": ratios,
        "boundary": boundary_us / max(raw_us, 1e-9),
        "boundary_api": boundary_us / max(api_us, 1e-9),
    }


LICP_HORIZONS_S = (0.4, 2.0, 3.0)
"""The horizons :func:`licp_question_benchmark` times the operator's LICP at: the text's 0.4 s, the
default 2 s and 3 s."""


def licp_question_benchmark(sim, scenarios, trials: int, base_seed: int, latency_ms: float, operator) -> dict:
    """Print and return the operator's cost per LICP evaluation, in the loop (its caches as a trial leaves
    them, not a warm microbenchmark): ``lavqa`` trials at each of :data:`LICP_HORIZONS_S`, every
    evaluation of the assess stage's LICP timed (the prefilter's road users, their map matching and the
    LICP), exhaustive and, from 2 s on, by branch and bound (``TrialConfig.prune_licp``; the same values);
    ``{(horizon_s, pruned): mean seconds}``."""
    import dataclasses

    import lavqa_sumo.study.stages.assess as assess_stage
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    real = assess_stage.latency_induced_collision_probability
    times: list[float] = []

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            times.append(time.perf_counter() - t0)

    out: dict = {}
    print(f"{'LICP per evaluation, in the loop':<34}{'horizon':>9}{'evaluations':>13}{'mean':>10}{'median':>10}")
    assess_stage.latency_induced_collision_probability = timed
    try:
        for horizon_s in LICP_HORIZONS_S:
            for pruned in (False, True) if horizon_s >= 2.0 else (False,):
                op = dataclasses.replace(operator, horizon_s=horizon_s)
                for sc in scenarios:  # untimed: the kernels and the road graph warm
                    seed = trial_seed(base_seed, sc.name, 0)
                    run_trial(sim, sc, TrialConfig("lavqa", latency_ms, 0, seed, operator=op, prune_licp=pruned))
                times.clear()
                for sc in scenarios:
                    for i in range(trials):
                        seed = trial_seed(base_seed, sc.name, i)
                        run_trial(sim, sc, TrialConfig("lavqa", latency_ms, i, seed, operator=op, prune_licp=pruned))
                t = np.asarray(times) if times else np.full(1, np.nan)
                out[(horizon_s, pruned)] = float(t.mean())
                label = "branch and bound" if pruned else "exhaustive"
                mean_ms, median_ms = 1e3 * t.mean(), 1e3 * np.median(t)
                print(f"{label:<34}{horizon_s:>7g} s{len(times):>13}{mean_ms:>7.3f} ms{median_ms:>7.3f} ms")
    finally:
        assess_stage.latency_induced_collision_probability = real
    return out


def study_benchmark(workers: int = 2, sample_trials: int = 6, base_seed: int = 2026) -> dict:
    """Run the default study (the sweep's defaults, figures included) with ``workers`` worker processes
    in a temporary folder and print its wall time beside the bare-SUMO floor: the study's trial-run steps
    times the bare-SUMO time per step of ``sample_trials`` of its trials per scenario (each method's own
    ego commands replayed, as in the per-method table), over ``workers``. ``RuntimeError`` if the study
    did not finish cleanly."""
    import dataclasses
    import json
    import tempfile

    import pandas as pd

    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.decision.methods import REGISTRY
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.sweep import FigureOptions, run_sweep, sweep_config_from_file
    from lavqa_sumo.study.trial import TrialConfig, replay_commands, run_trial, trial_seed

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        # python -m lavqa_sumo.sweep --out TMP --workers N --quiet: the paper's study file, figures included
        config_file = str(paper_study_file()) if paper_study_file().is_file() else None
        cfg = sweep_config_from_file(Path(config_file) if config_file else None)
        cfg = dataclasses.replace(cfg, workers=workers, out=tmp)
        result = run_sweep(
            cfg,
            tmp,
            figures=FigureOptions(),
            on_notice=lambda text: print(text, file=sys.stderr),
            provenance={"argv": ["--out", tmp, "--workers", str(workers), "--quiet"], "config_file": config_file},
        )
        wall = time.perf_counter() - t0
        if result.summary is None or result.interrupted:
            raise RuntimeError(f"the study was interrupted ({result.interrupted or 'before any trial finished'})")
        if result.figures_error:
            raise RuntimeError(f"the study's figures failed: {result.figures_error}")
        if result.failed:
            raise RuntimeError(f"{result.failed} of the study's trials failed; first: {result.first_error}")
        trials = pd.read_csv(Path(tmp) / "trials.csv")
        config = json.loads((Path(tmp) / "config.json").read_text())
    # one run per trial of a latency-free method (its row is repeated for every latency)
    free = [m for m in trials["method"].unique() if REGISTRY[m].latency_free]
    runs = pd.concat(
        [
            trials[~trials["method"].isin(free)],
            trials[trials["method"].isin(free)].drop_duplicates(["scenario", "method", "trial"]),
        ]
    )
    sim = process_simulator()
    floor = 0.0
    per_step = {}
    for name, group in runs.groupby("scenario"):
        sc = load_scenario(str(name))
        steps = bare = 0.0
        for i in range(sample_trials):
            seed = trial_seed(base_seed, sc.name, i)
            r = run_trial(sim, sc, TrialConfig(method="lavqa", latency_ms=300.0, trial=i, seed=seed))
            t1 = time.perf_counter()
            steps += replay_commands(sim, sc, r, seed) + 1
            bare += time.perf_counter() - t1
        per_step[str(name)] = bare / steps
        floor += float(group["steps"].sum()) * per_step[str(name)]
    floor /= workers
    print(
        f"machine: {cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; default study "
        f"({len(runs)} trial runs, {len(trials)} rows, figures included), --workers {workers}"
    )
    print(
        f"study wall {wall:.1f} s; bare-SUMO floor {floor:.1f} s ({int(runs['steps'].sum())} steps at "
        + ", ".join(f"{n} {1e6 * v:.1f} us" for n, v in per_step.items())
        + f" per step, over {workers} workers); ratio {wall / floor:.2f}x"
    )
    return {"wall_s": wall, "floor_s": floor, "runs": len(runs), "config": config}


def profile_trials(sim, scenarios, trials: int, base_seed: int, latency_ms: float, operator, method: str) -> list[dict]:
    """Where a trial's time goes: run ``trials`` trials per scenario of ``method`` under a sampling
    profiler (each trial run once before, so the reference, the road graph and the compiled kernels are
    warm, as in a sweep) and print, per component (:data:`PROFILE_COMPONENTS`, and SUMO's calls), the
    CPU time per trial and its share. A sampler, not a tracing profiler such as cProfile, because
    tracing inflates code of many small Python calls (the boundary's reads) several times over."""
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    configs = []
    for sc in scenarios:
        for i in range(trials):
            seed = trial_seed(base_seed, sc.name, i)
            c = TrialConfig(method=method, latency_ms=latency_ms, trial=i, seed=seed, operator=operator)
            run_trial(sim, sc, c)  # warm
            configs.append((sc, c))
    sampler = _StackSampler()
    t0 = time.process_time()
    with sampler:
        for sc, c in configs:
            run_trial(sim, sc, c)
    cpu_s = time.process_time() - t0
    n = sum(sampler.counts.values()) or 1
    order = [
        "SUMO: step",
        "SUMO: ego command (moveToXY, setSpeed)",
        _SUMO_READS,
        "SUMO: start and close",
        *(label for label, _ in PROFILE_COMPONENTS),
        _REST,
    ]
    rows: list[dict] = [
        {
            "component": label,
            "ms_per_trial": 1000 * cpu_s * sampler.counts.get(label, 0) / n / len(configs),
            "share": sampler.counts.get(label, 0) / n,
        }
        for label in order
    ]
    print(
        f"machine: {cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; {n} samples of "
        f"{len(configs)} {method} trials ({', '.join(s.name for s in scenarios)}), tau {latency_ms:g} ms; "
        f"{1000 * cpu_s / len(configs):.1f} ms CPU per trial"
    )
    print(f"{'component':<62}{'ms / trial':>11}{'share':>8}")
    for r in rows:
        print(f"{r['component']:<62}{r['ms_per_trial']:>11.1f}{100 * float(r['share']):>7.1f}%")
    for label, title in ((_LICP, "the LICP"), (_REST, "the trial loop's rest")):
        top = sorted(sampler.detail[label].items(), key=lambda kv: -kv[1])[:8]
        if top:
            print(f"{title} by the package's innermost function (ms / trial):")
            print("  " + ", ".join(f"{where} {1000 * cpu_s * k / n / len(configs):.1f}" for where, k in top))
    return rows


def parked_users_routes(scenario, n: int) -> str:
    """A route file of ``n`` vehicles parked along the edges that neither the ego's nor the obstacle's
    route uses, 5 m apart from 10 m on (static road users within range: tracked every step, their risk
    pruned by the reachability prefilter)."""
    from lavqa_sumo.sim.network import network_topology

    topo = network_topology(scenario.network)
    used = set(scenario.ego_edges) | set(scenario.obstacle_edges)
    free = [e for e in topo.edge_lengths_m if e not in used and not e.startswith(":")]
    slots = [(e, pos) for e in free for pos in np.arange(10.0, topo.edge_lengths_m[e] - 10.0, 5.0)]
    if len(slots) < n:
        raise InputError(f"--road-users: {scenario.name} has room for {len(slots)} parked vehicles, not {n}")
    lines = ["<routes>", '    <vType id="parked" vClass="passenger" length="4.0" width="1.8" minGap="0.5"/>']
    for i, (e, pos) in enumerate(slots[:n]):
        lines += [
            f'    <vehicle id="user{i}" type="parked" depart="0" departPos="{pos:.1f}" departSpeed="0">',
            f'        <route edges="{e}"/>',
            f'        <stop lane="{e}_0" endPos="{pos:.1f}" duration="3600"/>',
            "    </vehicle>",
        ]
    return "\n".join(lines + ["</routes>"]) + "\n"


def road_users_benchmark(sim, scenario, counts, trials: int, base_seed: int, latency_ms: float, operator) -> dict:
    """Print, per count of road users, the mean wall time of a ``lavqa`` trial and of bare SUMO replaying
    its ego commands on the same traffic, and their ratio."""
    import dataclasses
    import tempfile

    from lavqa_sumo.study.trial import TrialConfig, replay_commands, run_trial, trial_seed

    print(f"{'road users':>10}{'wall / trial':>14}{'bare SUMO / trial':>20}{'ratio':>8}  ({scenario.name}, lavqa)")
    ratios: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            path = Path(tmp) / f"users{n}.rou.xml"
            path.write_text(parked_users_routes(scenario, n))
            sc = dataclasses.replace(scenario, traffic_routes=(path,))
            wall, bare = [], []
            for i in range(trials):
                seed = trial_seed(base_seed, sc.name, i)
                # untimed: warm the reference, the road graph and the compiled kernels
                run_trial(sim, sc, TrialConfig(method="lavqa", latency_ms=latency_ms, trial=i, seed=seed))
                t0 = time.perf_counter()
                r = run_trial(
                    sim, sc, TrialConfig(method="lavqa", latency_ms=latency_ms, trial=i, seed=seed, operator=operator)
                )
                wall.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                replay_commands(sim, sc, r, seed)
                bare.append(time.perf_counter() - t0)
            w, b = float(np.mean(wall)), float(np.mean(bare))
            ratios[n + 1] = w / b
            print(f"{n + 1:>10}{w * 1000:>11.1f} ms{b * 1000:>17.1f} ms{w / b:>7.2f}x")
    return ratios


def licom_benchmark(sim, scenarios, base_seed: int, repeats: int = 7) -> list[dict]:
    """Print and return the LICOM time for a 200 x 200 grid at 0.5 m: for each scenario, the scene 3 s
    before the first trial whose proceeding ego collides, at tau = 0.5 .. 2.5 s; the fastest of
    ``repeats`` runs of the fast path, one run of the exact reference, and their largest difference."""
    from lavqa_sumo.risk.licom import GridSpec, lane_poses, latency_induced_collision_map
    from lavqa_sumo.sim.network import lane_shapes
    from lavqa_sumo.study.analysis import LICOM_LATENCIES_S, moment_step, tracked_at, tracked_trial
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    print(
        f"machine: {cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; "
        f"LICOM 200 x 200 cells of 0.5 m, fastest of {repeats}"
    )
    print(f"{'scenario':<12}{'tau':>6}{'poses':>7}{'fast':>10}{'exact':>11}{'ratio':>8}{'max |diff|':>12}")
    rows = []
    for sc in scenarios:
        trial = next(
            (
                i
                for i in range(50)
                if run_trial(
                    sim,
                    sc,
                    TrialConfig(method="proceed", latency_ms=0, trial=i, seed=trial_seed(base_seed, sc.name, i)),
                ).row["collided"]
            ),
            0,
        )
        st = tracked_trial(sim, sc, trial, trial_seed(base_seed, sc.name, trial))
        k = moment_step(st)
        ego, obs = st.result.ego_pose[k], st.result.obstacle_pose[k]
        grid = GridSpec.centred(0.5 * (ego[0] + obs[0]), 0.5 * (ego[1] + obs[1]), 0.5, 200, 200)
        poses = lane_poses(lane_shapes(sc.network, sc.ego_type.vclass), grid)
        obstacles = tracked_at(st, k)
        size = (sc.ego_type.length_m, sc.ego_type.width_m)
        for tau in LICOM_LATENCIES_S:
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                fast = latency_induced_collision_map(obstacles, tau, poses, size, prediction=sc.spec.prediction)
                times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            exact = latency_induced_collision_map(
                obstacles, tau, poses, size, prediction=sc.spec.prediction, exact=True
            )
            te = time.perf_counter() - t0
            diff = float(np.nanmax(np.abs(fast.values - exact.values)))
            tf = min(times)
            rows.append({"scenario": sc.name, "tau_s": tau, "fast_ms": tf * 1000, "exact_ms": te * 1000, "diff": diff})
            print(
                f"{sc.name:<12}{tau:>5.1f}s{poses.cell.size:>7}{tf * 1000:>7.1f} ms{te * 1000:>8.0f} ms"
                f"{te / tf:>7.0f}x{diff:>12.4f}"
            )
    worst = max(rows, key=lambda r: r["fast_ms"])
    print(
        f"slowest: {worst['fast_ms']:.1f} ms ({worst['scenario']}, tau {worst['tau_s']:g} s); "
        f"largest difference from exact: {max(r['diff'] for r in rows):.4f}"
    )
    return rows


TARGETS = {
    "operator methods": 1.3,
    "boundary": 1.2,
    "study_s": 120.0,
    "road users 50": 1.5,
}
"""Issue 26's targets (2 cores): each operator method's trial at most 1.3x bare SUMO's, the boundary at most
1.2x libsumo's own calls, the default study at most 2 minutes, a 50-road-user trial at most 1.5x bare
SUMO's on the same traffic; and the operator's LICP at 2-3 s at no more than at 0.4 s."""


def target_summary(methods: dict, licp: dict, users: dict | None, study: dict | None) -> list[str]:
    """The lines of ``--targets``' closing table: each target, the measured figure, met or not."""
    from lavqa_sumo.decision.methods import operator_methods

    def verdict(ok: bool) -> str:
        return "met" if ok else "not met"

    lines = ["target (2 cores)                                   measured                                   verdict"]
    ops = {m: r for m, r in methods["ratios"].items() if m in operator_methods()}
    if ops:
        worst = max(ops.values())
        figures = ", ".join(f"{m} {r:.2f}x" for m, r in ops.items())
        lines.append(f"operator methods <= 1.3x bare SUMO per trial       {figures}: {verdict(worst <= 1.3)}")
    b = methods["boundary"]
    api = methods.get("boundary_api")
    against = f" compiled functions ({api:.2f}x its public API)" if api is not None else ""
    lines.append(f"boundary <= 1.2x libsumo's own calls              {b:.2f}x{against}: {verdict(b <= 1.2)}")
    if study is not None:
        w = study["wall_s"]
        lines.append(f"default study, all methods <= 2 min               {w / 60:.1f} min: {verdict(w <= 120.0)}")
    if users:
        n = max(users)
        r = users[n]
        lines.append(f"{n}-road-user trial <= 1.5x bare SUMO             {r:.2f}x: {verdict(r <= 1.5)}")
    base = licp.get((0.4, False))
    if base is not None:
        long = {k: v for k, v in licp.items() if k[0] >= 2.0}
        best = {h: min(v for (hh, _), v in long.items() if hh == h) for h in sorted({k[0] for k in long})}
        figures = ", ".join(f"{h:g} s {1e3 * v:.3f} ms" for h, v in best.items())
        ok = all(v <= base for v in best.values())
        lines.append(f"LICP per evaluation at 2-3 s <= at 0.4 s ({1e3 * base:.3f} ms)  {figures}: {verdict(ok)}")
    return lines
