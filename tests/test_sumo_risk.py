"""The trial loop records the EKF's estimate and LICP for any tau, on real SUMO."""

import numpy as np
import pytest

from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

TAUS = (0.0, 0.2, 0.4)


@pytest.fixture(scope="module")
def tracked(simulator, scenarios):
    out = {}
    for name in ("merge", "left_turn"):
        sc = scenarios[name]
        i = next(
            i
            for i in range(20)
            if run_trial(
                simulator, sc, TrialConfig(method="proceed", latency_ms=0, trial=i, seed=trial_seed(5, name, i))
            ).row["collided"]
        )
        out[name] = (
            i,
            run_trial(
                simulator,
                sc,
                TrialConfig(
                    method="proceed",
                    latency_ms=0,
                    trial=i,
                    seed=trial_seed(5, name, i),
                    risk_taus_s=TAUS,
                    risk_every_steps=5,
                ),
            ),
        )
    return out


@pytest.mark.parametrize("name", ["merge", "left_turn"])
def test_estimate_and_licp_are_recorded_every_step(tracked, name):
    _, r = tracked[name]
    k = len(r.ego_pose)
    assert r.estimate.shape == (k, 5) and r.estimate_cov.shape == (k, 5, 5) and r.licp.shape == (k, len(TAUS))
    seen = ~np.isnan(r.obstacle_pose[:, 0])
    assert np.array_equal(~np.isnan(r.estimate[:, 0]), seen)
    err = np.linalg.norm(r.estimate[seen, :2] - r.obstacle_pose[seen, :2], axis=1)
    assert np.median(err) < 0.3 and err[20:].max() < 1.5  # the EKF follows SUMO's true obstacle
    evaluated = r.licp[seen & (np.arange(k) % 5 == 0)]
    assert np.isnan(r.licp[seen & (np.arange(k) % 5 != 0)]).all()
    assert not np.isnan(evaluated).any() and ((evaluated >= 0) & (evaluated <= 1)).all()


@pytest.mark.parametrize("name", ["merge", "left_turn"])
def test_a_longer_latency_sees_the_danger_earlier(tracked, name):
    _, r = tracked[name]
    t_hit = r.row["collision_time_s"]
    first = []
    for j in range(len(TAUS)):
        above = np.flatnonzero(np.nan_to_num(r.licp[:, j]) >= 0.3)
        first.append(above[0] * 0.01 if above.size else np.inf)
    assert first[-1] < t_hit  # with tau = 0.4 s the risk crosses 0.3 before the collision
    assert first[2] <= first[1] <= first[0]


def test_tracking_does_not_change_the_trial(simulator, scenarios, tracked):
    i, r = tracked["left_turn"]
    plain = run_trial(
        simulator,
        scenarios["left_turn"],
        TrialConfig(method="proceed", latency_ms=0, trial=i, seed=trial_seed(5, "left_turn", i)),
    )
    assert plain.row == r.row
    again = run_trial(
        simulator,
        scenarios["left_turn"],
        TrialConfig(
            method="proceed",
            latency_ms=0,
            trial=i,
            seed=trial_seed(5, "left_turn", i),
            risk_taus_s=TAUS,
            risk_every_steps=5,
        ),
    )
    assert np.array_equal(again.licp, r.licp, equal_nan=True)  # seeded perception: reproducible


def test_trace_command_writes_the_steps(tmp_path, capsys):
    from lavqa_sumo.trace import main

    out = tmp_path / "t.csv"
    assert (
        main(
            ["--scenario", "left_turn", "--trial", "1", "--latency-ms", "0", "400", "--every", "10", "--out", str(out)]
        )
        == 0
    )
    import pandas as pd

    t = pd.read_csv(out)
    assert {"time_s", "estimate_x_m", "licp_0ms", "licp_400ms", "overlap"} <= set(t.columns)
    text = capsys.readouterr().out
    assert "latency [ms]" in text and "wrote" in text
    assert main(["--scenario", "left_turn", "--every", "0", "--out", str(out)]) == 2
