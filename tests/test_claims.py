"""The verdict table (issue 24 item 9): each claim's test on a reading's nine cells, on synthetic rows."""

import math

import pandas as pd

from lavqa_sumo.study.claims import CLAIMS, claim_results, claims_markdown
from lavqa_sumo.study.report import PAPER_COLLISION_RATES

SCENARIOS = ("merge", "right_turn", "left_turn")
LATENCIES = (200, 300, 400)


def rows(variant, lavqa_rate, baseline_rate, oracle_rate, p=0.001, ratio_ci=(1.0, 1.0), ci=(0.0, 0.0)):
    """One reading: ``*_rate(scenario, latency)`` give the rates."""
    out = []
    for s in SCENARIOS:
        for lat in LATENCIES:
            b, lv, z = baseline_rate(s, lat), lavqa_rate(s, lat), oracle_rate(s, lat)
            common = {"variant": variant, "scenario": s, "latency_ms": float(lat)}
            out.append({**common, "method": "baseline", "collision_rate": b, "ci_low": b + ci[0], "ci_high": b + ci[1]})
            out.append(
                {**common, "method": "lavqa", "collision_rate": lv, "mcnemar_p": p,
                 "reduction_ratio": math.inf if lv == 0 else b / lv,
                 "ratio_ci_low": ratio_ci[0], "ratio_ci_high": ratio_ci[1]}
            )  # fmt: skip
            out.append({**common, "method": "zero_latency", "collision_rate": z})
    return out


def paper(method):
    return lambda s, lat: PAPER_COLLISION_RATES[(s, lat, method)]


def test_the_papers_own_rates_reproduce_every_claim_of_the_paper():
    t = pd.DataFrame(
        rows("paper", paper("lavqa"), paper("baseline"), paper("lavqa"), ratio_ci=(1.0, 20.0), ci=(-0.01, 0.01))
    )
    got = claim_results(t, "paper")
    assert all(got[k][0] for k in CLAIMS), got
    assert got["lavqa_below_baseline"][1] == "9/9, largest p 0.001"


def test_a_reading_whose_lavqa_does_not_help_reproduces_none_and_one_far_below_its_oracle_is_flagged():
    flat = pd.DataFrame(rows("flat", lambda s, lat: 0.8, lambda s, lat: 0.8, lambda s, lat: 0.8, p=1.0))
    got = claim_results(flat, "flat")
    assert not any(got[k][0] for k in CLAIMS if k != "compensation") and got["compensation"][0]
    # LAVQA far below the zero-latency operator: its edge is not latency compensation
    art = pd.DataFrame(rows("art", lambda s, lat: 0.1, lambda s, lat: 0.8, lambda s, lat: 0.8))
    got = claim_results(art, "art")
    assert got["lavqa_below_baseline"][0] and not got["compensation"][0]
    assert got["compensation"][1] == "-70 to -70 points"
    # a ratio that grows with latency does not shrink
    grows = pd.DataFrame(
        rows("g", lambda s, lat: 0.5 - lat / 1000, lambda s, lat: 0.8, lambda s, lat: 0.5 - lat / 1000)
    )
    assert not claim_results(grows, "g")["ratio_shrinks"][0] and not claim_results(grows, "g")["lavqa_rises"][0]


def test_the_markdown_has_a_row_per_reading_and_a_column_per_claim():
    t = pd.DataFrame(
        rows("default", lambda s, lat: 0.1, lambda s, lat: 0.8, lambda s, lat: 0.1)
        + rows("text_literal", lambda s, lat: 0.8, lambda s, lat: 0.8, lambda s, lat: 0.8, p=1.0)
    )
    md = claims_markdown(t)
    table = [line for line in md.splitlines() if line.startswith("| ")]
    assert table[0] == "| reading | 1 | 2 | 3 | 4 | 5 | 6 |"
    assert table[1].startswith("| default | **yes** (9/9") and table[2].startswith("| text_literal | no (0/9")
