"""``python -m lavqa_sumo.bench``: what a trial costs, per method, against bare SUMO on the same trials.

For each scenario and trial (the sweep's seeds), each method is run once on the same trial and timed
(wall clock, after the trial's reference is recorded, which is cached per process in a sweep too);
then that trial's ego commands are replayed into SUMO with nothing else (no tracking, no risk, no
operator): the bare-SUMO time of the same trial. Printed per method: the mean wall time per trial, the
mean bare-SUMO time, and their ratio (the figure to compare across machines); and the
collision-probability throughput of :func:`lavqa_sumo.risk.collision_probability_batch` at the
operating point of an LICP call (3 modes x the horizon's steps, EKF covariance).

``--profile`` instead runs the trials under cProfile and prints where a trial's time goes
(:func:`profile_trials`), by component: SUMO itself, the boundary around it, tracking, LICP,
the operator, the ego's control, the trial's setup, and the loop's own bookkeeping.

``--study`` instead runs the default study (``python -m lavqa_sumo.sweep`` at the paper's settings,
figures included, ``--workers 2``, into a temporary folder) and prints its wall time beside the floor:
the bare-SUMO time of its trial runs (their steps times the bare-SUMO time per step measured on a
sample of the same trials), divided among the workers (:func:`study_benchmark`).

``--licom`` instead times the LICOM (:func:`licom_benchmark`): a 200 x 200 grid of 0.5 m cells for one
latency, the fast path (fastest of 7) against the exact evaluation, with their largest difference.

Single process (the LICOM's fast path uses a thread per CPU); run it on an idle machine. Exit 2 on bad
input.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.resources import PAPER_SCENARIOS
from lavqa_sumo.decision.methods import OperatorSpec, method_names
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.boundary import STEP_S

__all__ = ["main", "risk_throughput", "licom_benchmark", "profile_trials", "PROFILE_COMPONENTS"]

PROFILE_COMPONENTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # (component, the code that is its: "file suffix" or "file suffix:function"), in order of precedence
    (
        "LICP: map matching, prediction, collision probability",
        ("risk/licp.py", "risk/prediction.py", "risk/collision.py", "sim/network.py", "study/trial.py:get"),
    ),
    ("tracking: observation noise and EKF", ("risk/tracking.py",)),
    (
        "judging: footprints, near misses",
        ("risk/geometry.py:rectangles_overlap", "risk/geometry.py:rectangles_distance", "study/trial.py:observe"),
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
    arrives inside a libsumo call is handled when the call returns to its Python wrapper, so the sample's
    innermost frame names the call."""

    def __init__(self, interval_s: float = 0.0005):
        self.interval_s = interval_s
        self.counts: dict[str, int] = {}

    @staticmethod
    def classify(frame) -> str | None:
        inner = frame.f_code.co_filename.replace("\\", "/")
        if "/libsumo/" in inner:
            return _SUMO_CALLS.get(frame.f_code.co_name, _SUMO_READS)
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
        return "trial loop: bookkeeping, recording, the rest"

    def _handler(self, signum, frame) -> None:
        label = self.classify(frame) if frame is not None else None
        if label is not None:
            self.counts[label] = self.counts.get(label, 0) + 1

    def __enter__(self):
        import signal

        self._old = signal.signal(signal.SIGPROF, self._handler)
        signal.setitimer(signal.ITIMER_PROF, self.interval_s, self.interval_s)
        return self

    def __exit__(self, *exc):
        import signal

        signal.setitimer(signal.ITIMER_PROF, 0.0, 0.0)
        signal.signal(signal.SIGPROF, self._old)


def raw_libsumo_replay(scenario, result, seed: int) -> tuple[int, float]:
    """The floor under bare SUMO: a trial's ego commands replayed by libsumo called directly
    (:func:`lavqa_sumo.sim.sumo.raw_replay`); ``(steps, seconds of the stepping loop)``."""
    from lavqa_sumo.sim.sumo import raw_replay
    from lavqa_sumo.study.trial import trial_setup, trial_steps

    setup = trial_setup(scenario, result.start, seed, True, STEP_S, trial_steps(scenario, result.reference, STEP_S))
    return raw_replay(setup, result.ego_commands)


def study_benchmark(workers: int = 2, sample_trials: int = 6, base_seed: int = 2026) -> dict:
    """Run the default study (the sweep's defaults, figures included) with ``workers`` worker processes
    in a temporary folder and print its wall time beside the bare-SUMO floor: the study's trial-run steps
    times the bare-SUMO time per step of ``sample_trials`` of its trials per scenario (each method's own
    ego commands replayed, as in the per-method table), over ``workers``."""
    import json
    import tempfile

    import pandas as pd

    from lavqa_sumo import sweep as sweep_cli
    from lavqa_sumo.decision.methods import REGISTRY
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, replay_commands, run_trial, trial_seed

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        code = sweep_cli.main(["--out", tmp, "--workers", str(workers), "--quiet"])
        wall = time.perf_counter() - t0
        if code != 0:
            raise RuntimeError(f"the study exited {code}")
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
        f"machine: {_cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; default study "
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
        "trial loop: bookkeeping, recording, the rest",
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
        f"machine: {_cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; {n} samples of "
        f"{len(configs)} {method} trials ({', '.join(s.name for s in scenarios)}), tau {latency_ms:g} ms; "
        f"{1000 * cpu_s / len(configs):.1f} ms CPU per trial"
    )
    print(f"{'component':<62}{'ms / trial':>11}{'share':>8}")
    for r in rows:
        print(f"{r['component']:<62}{r['ms_per_trial']:>11.1f}{100 * float(r['share']):>7.1f}%")
    return rows


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _parser():
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.bench", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=list(PAPER_SCENARIOS), metavar="NAME_OR_FILE")
    p.add_argument("--trials", type=int, default=6, help="trials per scenario (default: 6)")
    p.add_argument("--latency-ms", type=float, default=300.0, help="tau (default: 300)")
    p.add_argument("--methods", nargs="+", default=list(method_names()), metavar="METHOD")
    p.add_argument("--horizon-s", type=float, default=OperatorSpec().horizon_s)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument(
        "--study",
        action="store_true",
        help="only the study benchmark: the default study's wall time with --workers 2, beside its bare-SUMO floor",
    )
    p.add_argument(
        "--profile",
        metavar="METHOD",
        help="only the profile: where a trial of METHOD spends its time, by component (a sampling profiler)",
    )
    p.add_argument(
        "--licom",
        action="store_true",
        help="only the LICOM benchmark: a 200 x 200 grid at 0.5 m per scenario and latency 0.5-2.5 s",
    )
    p.add_argument(
        "--road-users",
        nargs="+",
        type=int,
        metavar="N",
        help="only the scaling benchmark: a trial with N parked road users beside the designated obstacle, "
        "all within sensor range, against bare SUMO on the same traffic (e.g. 1 10 50)",
    )
    return p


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


def road_users_benchmark(sim, scenario, counts, trials: int, base_seed: int, latency_ms: float, operator) -> None:
    """Print, per count of road users, the mean wall time of a ``lavqa`` trial and of bare SUMO replaying
    its ego commands on the same traffic, and their ratio."""
    import dataclasses
    import tempfile

    from lavqa_sumo.study.trial import TrialConfig, replay_commands, run_trial, trial_seed

    print(f"{'road users':>10}{'wall / trial':>14}{'bare SUMO / trial':>20}{'ratio':>8}  ({scenario.name}, lavqa)")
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
            print(f"{n + 1:>10}{w * 1000:>11.1f} ms{b * 1000:>17.1f} ms{w / b:>7.1f}x")


def licom_benchmark(sim, scenarios, base_seed: int, repeats: int = 7) -> list[dict]:
    """Print and return the LICOM time for a 200 x 200 grid at 0.5 m: for each scenario, the scene 3 s
    before the first trial whose proceeding ego collides, at tau = 0.5 .. 2.5 s; the fastest of
    ``repeats`` runs of the fast path, one run of the exact reference, and their largest difference."""
    from lavqa_sumo.risk.licom import GridSpec, lane_poses, latency_induced_collision_map
    from lavqa_sumo.sim.network import lane_shapes
    from lavqa_sumo.study.analysis import LICOM_LATENCIES_S, moment_step, tracked_at, tracked_trial
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    print(
        f"machine: {_cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; "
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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    prog = "python -m lavqa_sumo.bench"
    try:
        for m in args.methods:
            if m not in method_names():
                raise InputError(f"--methods: unknown method {m!r} (known: {', '.join(method_names())})")
        if not 1 <= args.trials <= 10_000:
            raise InputError(f"--trials: must be in [1, 10000], got {args.trials}")
        if not 0 <= args.latency_ms <= 60_000:
            raise InputError(f"--latency-ms: must be in [0, 60000] ms, got {args.latency_ms:g}")
        try:
            operator = OperatorSpec(horizon_s=args.horizon_s)
        except ValueError as exc:
            raise InputError(f"--horizon-s: {exc}") from None
        scenarios = [load_scenario(s) for s in args.scenario]
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    from lavqa_sumo.scenario.load import draw_start_conditions
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.reference import reference_for
    from lavqa_sumo.study.trial import TrialConfig, replay_commands, run_trial, trial_seed

    sim = process_simulator()
    if args.road_users:
        try:
            for n in args.road_users:
                if not 0 <= n <= 500:
                    raise InputError(f"--road-users: each must be in [0, 500], got {n}")
                parked_users_routes(scenarios[0], n)
        except InputError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return 2
        counts = [max(0, n - 1) for n in args.road_users]  # the designated obstacle is one of them
        road_users_benchmark(sim, scenarios[0], counts, args.trials, args.seed, args.latency_ms, operator)
        return 0
    if args.licom:
        licom_benchmark(sim, scenarios, args.seed)
        return 0
    if args.study:
        study_benchmark(workers=2, base_seed=args.seed)
        return 0
    if args.profile:
        if args.profile not in method_names():
            print(f"{prog}: error: --profile: unknown method {args.profile!r}", file=sys.stderr)
            return 2
        profile_trials(sim, scenarios, args.trials, args.seed, args.latency_ms, operator, args.profile)
        return 0
    for m in args.methods:  # untimed: load the compiled kernels and the road graph, as a sweep's worker has
        seed = trial_seed(args.seed, scenarios[0].name, 0)
        run_trial(
            sim, scenarios[0], TrialConfig(method=m, latency_ms=args.latency_ms, trial=0, seed=seed, operator=operator)
        )
    wall: dict[str, list[float]] = {m: [] for m in args.methods}
    bare: dict[str, list[float]] = {m: [] for m in args.methods}
    steps: dict[str, list[int]] = {m: [] for m in args.methods}
    raw_steps, raw_s = 0, 0.0
    for sc in scenarios:
        for i in range(args.trials):
            seed = trial_seed(args.seed, sc.name, i)
            start = draw_start_conditions(sc, np.random.default_rng(seed))
            reference_for(sim, sc, start.ego_depart_pos_m, start.ego_depart_speed_mps)  # recorded once, cached
            for m in args.methods:
                t0 = time.perf_counter()
                r = run_trial(
                    sim, sc, TrialConfig(method=m, latency_ms=args.latency_ms, trial=i, seed=seed, operator=operator)
                )
                wall[m].append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                steps[m].append(replay_commands(sim, sc, r, seed) + 1)  # the same trial's ego commands, bare SUMO
                bare[m].append(time.perf_counter() - t0)
                if m == args.methods[0]:
                    n_raw, t_raw = raw_libsumo_replay(sc, r, seed)
                    raw_steps, raw_s = raw_steps + n_raw, raw_s + t_raw
    n = len(bare[args.methods[0]])
    print(
        f"machine: {_cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; "
        f"{n} trials per method ({', '.join(s.name for s in scenarios)}), tau {args.latency_ms:g} ms, "
        f"horizon {operator.horizon_s:g} s"
    )
    print(f"{'method':<14}{'wall / trial':>14}{'bare SUMO / trial':>20}{'ratio':>8}{'bare SUMO / step':>19}")
    for m in args.methods:
        w, b = float(np.mean(wall[m])), float(np.mean(bare[m]))
        per_step = 1e6 * float(np.sum(bare[m])) / float(np.sum(steps[m]))
        print(f"{m:<14}{w * 1000:>11.1f} ms{b * 1000:>17.1f} ms{w / b:>7.2f}x{per_step:>16.1f} us")
    print(
        f"bare SUMO's floor, libsumo called directly (the same commands, step and reads, no start/close): "
        f"{1e6 * raw_s / max(raw_steps, 1):.1f} us per step ({args.methods[0]}'s trials)"
    )
    eps, us = risk_throughput(int(round(operator.horizon_s / STEP_S)))
    print(
        f"collision probability (batched, 3 modes x {int(round(operator.horizon_s / STEP_S))} steps): "
        f"{eps:,.0f} evaluations/s ({us:.1f} us each)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
