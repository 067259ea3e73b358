import json

import pytest
from scipy.stats import binomtest

from lavqa_sumo.study.stats import wilson_interval


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (37, 50), (1, 1), (500, 1000)])
def test_wilson_matches_scipy(k, n):
    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ref.low, ref.high), abs=1e-12)


def test_wilson_edge_cases():
    lo, hi = wilson_interval(0, 0)
    assert lo != lo and hi != hi  # nan
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def test_wilson_is_exact_at_the_bounds():
    assert wilson_interval(0, 50)[0] == 0.0
    assert wilson_interval(50, 50)[1] == 1.0


def test_mcnemar_exact_matches_the_binomial_sum():
    from math import comb

    from lavqa_sumo.study.stats import mcnemar_exact_p

    b, c = 8, 2
    by_hand = 2 * sum(comb(b + c, k) for k in range(min(b, c) + 1)) / 2 ** (b + c)  # 0.109375
    assert mcnemar_exact_p(b, c) == pytest.approx(by_hand, rel=1e-12)
    assert mcnemar_exact_p(c, b) == pytest.approx(by_hand, rel=1e-12)
    assert mcnemar_exact_p(0, 0) == 1.0 and mcnemar_exact_p(5, 5) == 1.0
    assert mcnemar_exact_p(12, 0) < 0.001
    with pytest.raises(ValueError):
        mcnemar_exact_p(-1, 3)


def test_bootstrap_ratio_interval_is_seeded_and_covers_the_ratio():
    import numpy as np

    from lavqa_sumo.study.stats import bootstrap_ratio_ci

    rng = np.random.default_rng(3)
    base = (rng.random(200) < 0.8).astype(int)
    method = base * (rng.random(200) < 0.5)  # the method collides in about half of the baseline's collisions
    ratio = base.mean() / method.mean()
    lo, hi = bootstrap_ratio_ci(base, method, np.random.default_rng(11))
    assert lo < ratio < hi and 1.0 < lo and hi < 4.0
    assert bootstrap_ratio_ci(base, method, np.random.default_rng(11)) == (lo, hi)  # seeded: reproducible
    assert bootstrap_ratio_ci(base, base, np.random.default_rng(1)) == (1.0, 1.0)  # identical outcomes
    assert bootstrap_ratio_ci(base, np.zeros(200), np.random.default_rng(1)) == (np.inf, np.inf)
    lo0, hi0 = bootstrap_ratio_ci([], [], np.random.default_rng(1))
    assert lo0 != lo0 and hi0 != hi0  # nan without trials


def test_the_summary_pairs_each_method_with_the_baseline_by_trial():
    import pandas as pd

    from lavqa_sumo.study.sweep import summarise

    rows = []
    base_hits = [1, 1, 1, 1, 0, 1, 1, 0]
    lavqa_hits = [0, 1, 0, 0, 0, 1, 0, 1]  # 4 collisions avoided, 1 new one
    for m, hits in (("baseline", base_hits), ("lavqa", lavqa_hits)):
        for i, h in enumerate(hits):
            rows.append(
                {
                    "scenario": "s",
                    "latency_ms": 300.0,
                    "method": m,
                    "trial": i,
                    "collided": bool(h),
                    "sumo_collision": bool(h),
                    "completed": not h,
                    "time_to_complete_s": 10.0,
                    "min_distance_m": 0.0,
                    "error": "",
                }
            )
    trials = pd.DataFrame(rows[::-1])  # order does not matter: pairs are matched by trial
    s = summarise(trials).set_index("method")
    assert s.loc["lavqa", "baseline_only_collisions"] == 4 and s.loc["lavqa", "method_only_collisions"] == 1
    assert s.loc["lavqa", "mcnemar_p"] == pytest.approx(0.375)  # 2 * (1 + 5) / 32
    assert s.loc["lavqa", "ratio_ci_low"] <= s.loc["lavqa", "reduction_ratio"] <= s.loc["lavqa", "ratio_ci_high"]
    assert s.loc["baseline"][["mcnemar_p", "ratio_ci_low", "ratio_ci_high"]].isna().all()


def _whom_trials(withs):
    import pandas as pd

    return pd.DataFrame(
        {
            "scenario": "s",
            "latency_ms": 300.0,
            "method": "proceed",
            "trial": i,
            "collided": bool(w),
            "collision_with": w.split(":")[0] if w else "",
            "collision_with_class": w.split(":")[1] if w else "",
            "sumo_collision": bool(w),
            "completed": not w,
            "time_to_complete_s": 10.0,
            "min_distance_m": 0.0,
            "error": "",
        }
        for i, w in enumerate(withs)
    )


def test_the_summary_says_whom_the_ego_hit_first_where_anyone_but_the_obstacle_was_hit():
    from lavqa_sumo.study.report import summary_markdown
    from lavqa_sumo.study.sweep import summarise

    withs = ["obstacle:passenger", "bg.1:passenger", "", "walker:pedestrian", "obstacle:passenger", "bg.2:passenger"]
    s = summarise(_whom_trials(withs)).iloc[0]
    assert s["collisions"] == 5 and s["collisions_obstacle"] == 2
    assert json.loads(s["collisions_others"]) == {"passenger": 2, "pedestrian": 1}
    assert "| obstacle 2, passenger 2, pedestrian 1 |" in summary_markdown(summarise(_whom_trials(withs)))
    # only the obstacle hit (the paper's scenarios): the summary keeps its columns
    only = summarise(_whom_trials(["obstacle:passenger", ""]))
    assert "collisions_others" not in only and "Hit first" not in summary_markdown(only)
