"""``python -m lavqa_sumo.bench``: what a trial costs, per method, against bare SUMO on the same trials.

For each scenario and trial (the sweep's seeds), each method is run once on the same trial and timed
(wall clock, after the trial's reference is recorded, which is cached per process in a sweep too);
then that trial's ego commands are replayed into SUMO with nothing else (no tracking, no risk, no
operator): the bare-SUMO time of the same trial. Printed per method: the mean wall time per trial, the
mean bare-SUMO time, and their ratio (the figure to compare across machines); and the
collision-probability throughput of :func:`lavqa_sumo.risk.collision_probability_batch` at the
operating point of an LICP call (3 modes x the horizon's steps, EKF covariance).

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

__all__ = ["main", "risk_throughput", "licom_benchmark"]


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
                run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=0, trial=i, seed=seed))  # warm caches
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
    wall: dict[str, list[float]] = {m: [] for m in args.methods}
    bare: dict[str, list[float]] = {m: [] for m in args.methods}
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
                replay_commands(sim, sc, r, seed)  # the same trial's ego commands, bare SUMO
                bare[m].append(time.perf_counter() - t0)
    n = len(bare[args.methods[0]])
    print(
        f"machine: {_cpu_name()}, {os.cpu_count()} cpus, python {platform.python_version()}; "
        f"{n} trials per method ({', '.join(s.name for s in scenarios)}), tau {args.latency_ms:g} ms, "
        f"horizon {operator.horizon_s:g} s"
    )
    print(f"{'method':<14}{'wall / trial':>14}{'bare SUMO / trial':>20}{'ratio':>8}")
    for m in args.methods:
        w, b = float(np.mean(wall[m])), float(np.mean(bare[m]))
        print(f"{m:<14}{w * 1000:>11.1f} ms{b * 1000:>17.1f} ms{w / b:>7.1f}x")
    eps, us = risk_throughput(int(round(operator.horizon_s / STEP_S)))
    print(
        f"collision probability (batched, 3 modes x {int(round(operator.horizon_s / STEP_S))} steps): "
        f"{eps:,.0f} evaluations/s ({us:.1f} us each)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
