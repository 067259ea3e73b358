"""SUMO's SSM device against the project's own footprint geometry, on the same trials (docs/ssm.md).

SUMO's time-to-collision is computed on SUMO's vehicle model: on its lane graph, for its encounter types
(following, merging, crossing at a junction's conflict point), with the vehicles' lengths along their
lanes. :func:`footprint_ttc` computes a TTC on the true trajectories instead: at each step both vehicles
keep their current speed along their own *recorded* future paths (arc length along the poses the trial
recorded), and the TTC is the first time their true footprints (oriented rectangles,
:func:`~lavqa_sumo.risk.geometry.footprint_series`) overlap within a horizon. :func:`cross_check` runs
``proceed`` trials of the scenarios with the device on and compares the two per trial;
``python -m lavqa_sumo.study.ssm_check`` prints the table of docs/ssm.md and can write the per-trial CSV.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lavqa_sumo.risk.geometry import footprint_series

__all__ = ["footprint_ttc", "min_ttc", "project_along_path", "cross_check", "agreement", "main", "ENCOUNTER_TTC_S"]

ENCOUNTER_TTC_S = 3.0
"""Our TTC counts as an encounter below this [s]: the SSM device's own TTC threshold (``SSMSettings``)."""


def _arc_length(pose: np.ndarray) -> np.ndarray:
    d = np.hypot(np.diff(pose[:, 0]), np.diff(pose[:, 1]))
    return np.concatenate(([0.0], np.cumsum(d)))


def project_along_path(pose: np.ndarray, s_m: np.ndarray, k: int, speed_mps: float, times_s: np.ndarray) -> np.ndarray:
    """(J, 3) poses at ``times_s`` ahead of step ``k``, moving at ``speed_mps`` along the recorded path
    ``pose`` (K, 3) with arc lengths ``s_m`` (K,); past the path's end straight on along its last heading."""
    target = s_m[k] + speed_mps * np.asarray(times_s, dtype=float)
    s_end = s_m[-1]
    heading = np.unwrap(pose[:, 2])
    on = np.minimum(target, s_end)
    out = np.empty((len(target), 3))
    out[:, 0] = np.interp(on, s_m, pose[:, 0])
    out[:, 1] = np.interp(on, s_m, pose[:, 1])
    out[:, 2] = np.interp(on, s_m, heading)
    beyond = target - on
    if np.any(beyond > 0):
        out[:, 0] += beyond * math.cos(heading[-1])
        out[:, 1] += beyond * math.sin(heading[-1])
    return out


def footprint_ttc(
    ego_pose: np.ndarray,
    ego_size,
    obstacle_pose: np.ndarray,
    obstacle_size,
    step_s: float,
    horizon_s: float = 10.0,
) -> np.ndarray:
    """(K,) our TTC at each step [s]: both keep their current speed (from the recorded motion over the
    next step) along their own recorded future paths; the first time their footprints overlap, on the
    step grid, within ``horizon_s``; 0 while they overlap, inf without contact in the horizon, NaN where
    the obstacle is not in the network."""
    ego_pose = np.asarray(ego_pose, dtype=float)
    obstacle_pose = np.asarray(obstacle_pose, dtype=float)
    n = len(ego_pose)
    ttc = np.full(n, np.nan)
    present = np.flatnonzero(~np.isnan(obstacle_pose[:, 0]))
    if present.size == 0:
        return ttc
    lo, hi = int(present[0]), int(present[-1]) + 1  # the obstacle's run in the network (contiguous)
    obs = obstacle_pose[lo:hi]
    s_ego, s_obs = _arc_length(ego_pose), _arc_length(obs)
    v_ego = np.diff(s_ego, append=s_ego[-1]) / step_s
    v_ego[-1] = v_ego[-2] if n > 1 else 0.0
    v_obs = np.diff(s_obs, append=s_obs[-1]) / step_s
    if len(v_obs) > 1:
        v_obs[-1] = v_obs[-2]
    times = np.arange(int(round(horizon_s / step_s)) + 1) * step_s
    reach = 0.5 * (math.hypot(*ego_size) + math.hypot(*obstacle_size))
    for k in range(lo, hi):
        j = k - lo
        gap = math.hypot(ego_pose[k, 0] - obs[j, 0], ego_pose[k, 1] - obs[j, 1]) - reach
        if gap > (abs(v_ego[k]) + abs(v_obs[j])) * horizon_s:
            ttc[k] = np.inf  # cannot touch within the horizon
            continue
        a = project_along_path(ego_pose, s_ego, k, float(v_ego[k]), times)
        b = project_along_path(obs, s_obs, j, float(v_obs[j]), times)
        hit = np.flatnonzero(footprint_series(a, ego_size, b, obstacle_size)[0])
        ttc[k] = float(times[hit[0]]) if hit.size else np.inf
    return ttc


def min_ttc(ttc: np.ndarray, step_s: float) -> tuple[float, float]:
    """``(value_s, time_s)`` of a trial's smallest finite TTC (its first step); NaN, NaN without one."""
    finite = np.isfinite(ttc)
    if not finite.any():
        return math.nan, math.nan
    k = int(np.flatnonzero(finite)[np.argmin(ttc[finite])])
    return float(ttc[k]), k * step_s


@dataclass(frozen=True)
class CheckRow:
    scenario: str
    trial: int
    collided: bool
    collision_time_s: float
    sumo_collision_time_s: float
    ssm_conflicts: int
    ssm_min_ttc_s: float
    ssm_min_ttc_time_s: float
    ssm_max_drac_mps2: float
    ssm_min_pet_s: float
    ours_min_ttc_s: float
    ours_min_ttc_time_s: float


def cross_check(
    scenario_names=("merge", "right_turn", "left_turn"),
    trials: int = 50,
    seed: int = 2026,
    horizon_s: float = 10.0,
    timing_trials: int = 20,
    simulator=None,
) -> tuple[list[CheckRow], dict]:
    """``proceed`` trials of each scenario with SUMO's SSM device, and our footprint TTC on the same
    trials' true trajectories. Returns the per-trial rows and the timing: the first ``timing_trials``
    of each scenario also run without the device (mean wall time per trial with and without; their rows
    must agree on every column but the ``ssm_*`` ones, else a ``RuntimeError``)."""
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    sim = simulator or process_simulator()
    rows: list[CheckRow] = []
    wall = {"with_ssm_s": 0.0, "without_ssm_s": 0.0, "trials": 0}
    for name in scenario_names:
        sc = load_scenario(name)
        size_e = (sc.ego_type.length_m, sc.ego_type.width_m)
        size_o = (sc.obstacle_type.length_m, sc.obstacle_type.width_m)
        for i in range(trials):
            s = trial_seed(seed, sc.name, i)
            if i < timing_trials:  # the reference recorded (cached per process) outside the timing
                run_trial(sim, sc, TrialConfig("proceed", 0.0, i, s))
            t0 = time.perf_counter()
            res = run_trial(sim, sc, TrialConfig("proceed", 0.0, i, s, ssm=True))
            t1 = time.perf_counter()
            if i < timing_trials:
                bare = run_trial(sim, sc, TrialConfig("proceed", 0.0, i, s)).row
                t2 = time.perf_counter()
                wall["with_ssm_s"] += t1 - t0
                wall["without_ssm_s"] += t2 - t1
                wall["trials"] += 1
                same = {k: v for k, v in res.row.items() if not k.startswith("ssm_")}
                if json_equal(same, bare) is False:
                    raise RuntimeError(f"{name} trial {i}: the SSM device changed the trial")
            r = res.row
            ours = min_ttc(footprint_ttc(res.ego_pose, size_e, res.obstacle_pose, size_o, 0.01, horizon_s), 0.01)
            rows.append(
                CheckRow(
                    name,
                    i,
                    bool(r["collided"]),
                    float(r["collision_time_s"]),
                    float(r["sumo_collision_time_s"]),
                    int(r["ssm_conflicts"]),
                    float(r["ssm_min_ttc_s"]),
                    float(r["ssm_min_ttc_time_s"]),
                    float(r["ssm_max_drac_mps2"]),
                    float(r["ssm_min_pet_s"]),
                    ours[0],
                    ours[1],
                )
            )
    return rows, wall


def json_equal(a: dict, b: dict) -> bool:
    """Two rows equal, NaN equal to NaN."""
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y:
            return False
    return True


def agreement(rows: list[CheckRow]) -> dict:
    """The agreement of SUMO's minTTC with ours, over ``rows`` (one scenario's, or any set): how often
    each sees an encounter (TTC below :data:`ENCOUNTER_TTC_S`), and where both do the median absolute
    difference of the values and of their times, the correlation of the values, and (collided trials)
    SUMO's TTC-0 time minus our first footprint contact."""
    n = len(rows)
    sumo = np.array([r.ssm_min_ttc_s < ENCOUNTER_TTC_S for r in rows], dtype=bool)  # NaN compares False
    ours = np.array([r.ours_min_ttc_s < ENCOUNTER_TTC_S for r in rows], dtype=bool)
    both = [r for r, a, b in zip(rows, sumo, ours) if a and b]
    dv = np.array([abs(r.ssm_min_ttc_s - r.ours_min_ttc_s) for r in both])
    dt = np.array([r.ssm_min_ttc_time_s - r.ours_min_ttc_time_s for r in both])
    x = np.array([r.ssm_min_ttc_s for r in both])
    y = np.array([r.ours_min_ttc_s for r in both])
    corr = float(np.corrcoef(x, y)[0, 1]) if len(both) > 2 and x.std() > 0 and y.std() > 0 else math.nan
    near = np.array([abs(r.ssm_min_ttc_s - r.ours_min_ttc_s) for r in both if not r.collided])
    hit = [r for r in rows if r.collided]
    zero = [r for r in hit if r.ssm_min_ttc_s == 0.0]
    lag = np.array([r.ssm_min_ttc_time_s - r.collision_time_s for r in zero])
    return {
        "trials": n,
        "collided": len(hit),
        "ssm_conflict": sum(r.ssm_conflicts > 0 for r in rows),
        "ssm_encounter": int(sumo.sum()),
        "ours_encounter": int(ours.sum()),
        "both": len(both),
        "only_ssm": int((sumo & ~ours).sum()),
        "only_ours": int((ours & ~sumo).sum()),
        "median_abs_diff_ttc_s": float(np.median(dv)) if dv.size else math.nan,
        "median_time_diff_s": float(np.median(dt)) if dt.size else math.nan,
        "near_both": int(near.size),
        "near_median_abs_diff_ttc_s": float(np.median(near)) if near.size else math.nan,
        "corr": corr,
        "collided_ssm_ttc0": len(zero),
        "collided_no_ssm_conflict": sum(r.ssm_conflicts == 0 for r in hit),
        "ttc0_lag_median_s": float(np.median(lag)) if lag.size else math.nan,
        "ttc0_lag_min_s": float(lag.min()) if lag.size else math.nan,
        "ttc0_lag_max_s": float(lag.max()) if lag.size else math.nan,
        "ssm_pet": sum(r.ssm_min_pet_s == r.ssm_min_pet_s for r in rows),
        "ssm_drac_over_3": sum(r.ssm_max_drac_mps2 > 3.0 for r in rows),
    }


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.2f}"
    return str(v)


def markdown(rows: list[CheckRow], wall: dict) -> str:
    """The table of docs/ssm.md."""
    names = list(dict.fromkeys(r.scenario for r in rows))
    stats = {n: agreement([r for r in rows if r.scenario == n]) for n in names}
    labels = {
        "trials": "trials",
        "collided": "collided (our footprints)",
        "ssm_conflict": "SSM logged a conflict",
        "ssm_encounter": f"SSM minTTC < {ENCOUNTER_TTC_S:g} s",
        "ours_encounter": f"our TTC < {ENCOUNTER_TTC_S:g} s",
        "both": "both",
        "only_ssm": "only SSM",
        "only_ours": "only ours",
        "median_abs_diff_ttc_s": "median abs. difference of min TTC, both [s]",
        "median_time_diff_s": "median time of SSM's min minus ours, both [s]",
        "corr": "correlation of min TTC, both",
        "near_both": "both, not collided",
        "near_median_abs_diff_ttc_s": "median abs. difference of min TTC, both, not collided [s]",
        "collided_ssm_ttc0": "collided with SSM minTTC = 0",
        "collided_no_ssm_conflict": "collided without any SSM conflict",
        "ttc0_lag_median_s": "SSM TTC-0 time minus our contact, median [s]",
        "ttc0_lag_min_s": "... min [s]",
        "ttc0_lag_max_s": "... max [s]",
        "ssm_pet": "SSM PET defined",
        "ssm_drac_over_3": "SSM maxDRAC > 3 m/s^2",
    }
    out = ["| | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for key, label in labels.items():
        out.append(f"| {label} | " + " | ".join(_fmt(stats[n][key]) for n in names) + " |")
    if wall["trials"]:
        on, off = wall["with_ssm_s"] / wall["trials"], wall["without_ssm_s"] / wall["trials"]
        out.append("")
        out.append(
            f"Wall time per proceed trial over {wall['trials']} trials: {1000 * on:.1f} ms with the device, "
            f"{1000 * off:.1f} ms without ({100 * (on / off - 1):+.1f}%); the rows agree on every other column."
        )
    return "\n".join(out)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m lavqa_sumo.study.ssm_check", description=__doc__.split("\n")[0])
    p.add_argument("--scenario", nargs="+", default=["merge", "right_turn", "left_turn"])
    p.add_argument("--trials", type=int, default=50, help="proceed trials per scenario (default: 50)")
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--horizon-s", type=float, default=10.0, help="our TTC's horizon (default: 10 s)")
    p.add_argument("--timing-trials", type=int, default=20, help="trials per scenario also run without the device")
    p.add_argument("--csv", metavar="FILE", help="also write the per-trial rows here")
    args = p.parse_args(argv)
    if not 1 <= args.trials <= 10_000:
        p.error(f"--trials: must be in [1, 10000], got {args.trials}")
    if not 0 < args.horizon_s <= 60:
        p.error(f"--horizon-s: must be in (0, 60] s, got {args.horizon_s:g}")
    if args.timing_trials < 0:
        p.error(f"--timing-trials: must be >= 0, got {args.timing_trials}")
    from lavqa_sumo.core.config import InputError
    from lavqa_sumo.scenario.load import load_scenario

    try:
        for name in args.scenario:
            load_scenario(name)
    except (InputError, ValueError, OSError) as exc:
        p.error(f"--scenario: {exc}".replace("\n", " "))
    rows, wall = cross_check(tuple(args.scenario), args.trials, args.seed, args.horizon_s, args.timing_trials)
    if args.csv:
        import csv
        import dataclasses

        with open(Path(args.csv), "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=[f.name for f in dataclasses.fields(CheckRow)])
            w.writeheader()
            for r in rows:
                w.writerow(dataclasses.asdict(r))
    sys.stdout.write(markdown(rows, wall) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
