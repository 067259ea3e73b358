"""The console's study: its settings, the seeded counterbalanced order of its trials, and its tables.

A study of ``trials`` trials in ``mode = "study"`` runs ``trials / 2`` of the scenario's trials (the
same seeds, hence the same start conditions, as trial ``i`` of a sweep with the same ``seed``), each once
in the baseline view and once in the LAVQA view. The order is made of blocks of two, one of each view,
the view that comes first in a block drawn at random: so each view is first in about half the blocks and
neither gains from practice (counterbalanced), and the two runs of one trial are never back to back.
``mode = "baseline"`` or ``"lavqa"`` runs trials ``0 .. trials - 1`` in that view, in order.

Everything written is the sweep's format: ``trials.jsonl`` (a record per finished trial, so a closed tab
or a killed server loses only the trial that was running), ``trials.csv``, ``summary.csv``/``.md``,
``config.json``, plus ``delays.csv``: every answered question's network delay, response time and their
sum, the file a sweep's ``[sweep.latency] kind = "empirical"`` reads; and ``human_summary.csv``: per view
the collisions, the answers and the median response, with the paired comparison of the two views
(discordant trials and the exact McNemar p).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from lavqa_sumo.core.config import check
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.study.records import TrialRecords, task_key

__all__ = ["ConsoleConfig", "study_order", "run_key", "write_tables", "human_summary", "MODES", "METHOD_OF_VIEW"]

MODES = ("baseline", "lavqa", "study")
METHOD_OF_VIEW = {"baseline": "human_baseline", "lavqa": "human_lavqa"}
NETWORK_KINDS = ("fixed", "lognormal")
LICOM_VIEWS = ("tau", "expected")
ORDER_STREAM = 15
"""The study's order is drawn from ``default_rng(SeedSequence([seed, ORDER_STREAM]))``."""


@dataclass(frozen=True)
class ConsoleConfig:
    """``python -m lavqa_sumo.console``'s settings (table ``[console]`` of ``--config``, then flags)."""

    scenario: str = "right_turn"
    """A built-in scenario or a scenario file."""
    mode: str = "lavqa"
    """``"baseline"`` (the current scene only), ``"lavqa"`` (the scene with the LICOM and LICP at
    t + tau) or ``"study"`` (both, in a seeded counterbalanced order)."""
    trials: int = 10
    """Trials the person does (``study``: an even number, half of them in each view)."""
    seed: int = 2026
    """The base seed: trial ``i`` has the start conditions of trial ``i`` of a sweep with this seed."""
    network_ms: float = 300.0
    """The injected network delay, round trip: half before the question is shown, half after the
    answer is sent (``lognormal``: the median) [ms]."""
    network_kind: str = "fixed"
    """``"fixed"`` or ``"lognormal"`` (each question draws its own delay from the trial's seed)."""
    network_sigma: float = 0.0
    """``lognormal``: the standard deviation of the log of the delay."""
    lavqa_quantile: float = 0.5
    """The LAVQA view shifts by this quantile of the network delay, plus the expected response."""
    licom: str = "tau"
    """The LAVQA view's map and figure: ``"tau"`` (the LICOM and LICP at t + tau, tau the
    ``lavqa_quantile`` quantile of the network delay plus the expected response) or ``"expected"``
    (their expectation over the network delay's distribution, shifted by the expected response:
    :func:`~lavqa_sumo.risk.licom.expected_collision_map`)."""
    slowdown: float = 1.0
    """Wall seconds per simulation second (1: real time; 2: half speed). Times in the records are
    simulation times; a response time is the person's, as measured."""
    break_s: float = 3.0
    """The pause between two trials [s]."""
    host: str = "127.0.0.1"
    port: int = 8765
    """0: any free port (printed)."""
    out: str = "results/console"

    def __post_init__(self):
        check(self.mode in MODES, "mode", f"must be one of {', '.join(MODES)}, got {self.mode!r}")
        check(1 <= self.trials <= 10_000, "trials", f"must be in [1, 10000], got {self.trials}")
        check(
            self.mode != "study" or self.trials % 2 == 0,
            "trials",
            f"a study runs each trial in both views: needs an even number, got {self.trials}",
        )
        check(0 <= self.seed < 2**63, "seed", f"must be in [0, 2^63), got {self.seed}")
        check(0 <= self.network_ms <= 60_000, "network_ms", f"must be in [0, 60000] ms, got {self.network_ms:g}")
        check(
            self.network_kind in NETWORK_KINDS,
            "network_kind",
            f"must be one of {', '.join(NETWORK_KINDS)}, got {self.network_kind!r}",
        )
        check(0 <= self.network_sigma <= 3, "network_sigma", f"must be in [0, 3], got {self.network_sigma:g}")
        check(
            self.network_kind != "lognormal" or self.network_sigma > 0,
            "network_sigma",
            "a lognormal delay needs sigma > 0",
        )
        check(0 < self.lavqa_quantile < 1, "lavqa_quantile", f"must be in (0, 1), got {self.lavqa_quantile:g}")
        check(self.licom in LICOM_VIEWS, "licom", f"must be one of {', '.join(LICOM_VIEWS)}, got {self.licom!r}")
        check(1 <= self.slowdown <= 20, "slowdown", f"must be in [1, 20], got {self.slowdown:g}")
        check(0 <= self.break_s <= 600, "break_s", f"must be in [0, 600] s, got {self.break_s:g}")
        check(0 <= self.port <= 65535, "port", f"must be in [0, 65535], got {self.port}")
        check(bool(self.out), "out", "must not be empty")

    @property
    def network(self) -> LatencyModel:
        """The per-question network delay."""
        if self.network_kind == "fixed":
            return LatencyModel("fixed", self.network_ms / 1000.0, lavqa_quantile=self.lavqa_quantile)
        return LatencyModel(
            "lognormal", self.network_ms / 1000.0, self.network_sigma, lavqa_quantile=self.lavqa_quantile
        )

    def fingerprint(self, scenario_digest: str) -> dict:
        """What decides the study's records (a different one in the same folder is refused)."""
        d = dataclasses.asdict(self)
        for k in ("host", "port", "out", "break_s"):
            d.pop(k)
        return {"console": d, "scenario_digest": scenario_digest}


def study_order(config: ConsoleConfig) -> list[tuple[int, str]]:
    """``(trial, method)`` of every run, in the order the person does them (module docstring)."""
    if config.mode != "study":
        return [(i, METHOD_OF_VIEW[config.mode]) for i in range(config.trials)]
    rng = np.random.default_rng(np.random.SeedSequence([int(config.seed), ORDER_STREAM]))
    n = config.trials // 2
    first, second = rng.permutation(n), rng.permutation(n)
    if n > 1:  # a trial's two runs never in the same block
        for b in range(n):
            if first[b] == second[b]:
                c = (b + 1) % n
                second[b], second[c] = second[c], second[b]
    order: list[tuple[int, str]] = []
    for b in range(n):
        block = [(int(first[b]), "human_baseline"), (int(second[b]), "human_lavqa")]
        if rng.random() < 0.5:
            block.reverse()
        order += block
    return order


def run_key(scenario: str, method: str, trial: int, config: ConsoleConfig) -> str:
    """The record key of a run (the sweep's :func:`~lavqa_sumo.study.records.task_key`)."""
    return task_key(scenario, method, trial, (config.network.median_s * 1000.0,))


def _frame(records: TrialRecords):
    import pandas as pd

    rows = [r for _, _, rs in records.scan() for r in rs]
    return pd.DataFrame(rows)


def human_summary(trials) -> list[dict]:
    """Per view: trials, collisions, collision rate, completed, questions, answered, the median
    response and the late answers (the page's end-of-study table)."""
    out: list[dict] = []
    if trials is None or len(trials) == 0:
        return out
    for method, g in trials.groupby("method", sort=True):
        responses = [
            float(v) for s in g.get("question_response_ms", []) for v in str(s).split(";") if v not in ("", "nan")
        ]
        out.append(
            {
                "method": method,
                "trials": int(len(g)),
                "collisions": int(g["collided"].astype(bool).sum()),
                "collision_rate": round(float(g["collided"].astype(bool).mean()), 3),
                "completed": int(g["completed"].astype(bool).sum()),
                "questions": int(g["questions"].sum()),
                "answered": int(g["answered"].sum()) if "answered" in g else 0,
                "median_response_ms": round(float(np.median(responses)), 1) if responses else math.nan,
                "late_answers": int(g["late_answers"].sum()) if "late_answers" in g else 0,
            }
        )
    views = {m: g.set_index("trial")["collided"].astype(bool) for m, g in trials.groupby("method")}
    if set(views) == {"human_baseline", "human_lavqa"}:  # the study's paired comparison, trial by trial
        from lavqa_sumo.study.stats import mcnemar_exact_p

        base, lav = views["human_baseline"], views["human_lavqa"]
        both = base.index.intersection(lav.index)
        b, c = int((base[both] & ~lav[both]).sum()), int((~base[both] & lav[both]).sum())
        for row in out:
            if row["method"] == "human_lavqa":
                row.update(paired_trials=int(len(both)), baseline_only=b, lavqa_only=c, mcnemar_p=mcnemar_exact_p(b, c))
    return out


def write_tables(out: Path, records: TrialRecords, scenario_name: str, config: ConsoleConfig) -> list[dict]:
    """``trials.csv``, ``summary.csv``/``.md`` (the sweep's tables) and ``delays.csv`` from the records;
    returns :func:`human_summary`."""
    from lavqa_sumo.study.report import summary_markdown
    from lavqa_sumo.study.tables import TaskGrid, build_tables, csv_text

    methods = ("human_baseline", "human_lavqa") if config.mode == "study" else (METHOD_OF_VIEW[config.mode],)
    n = config.trials // 2 if config.mode == "study" else config.trials
    grid = TaskGrid(
        SimpleNamespace(methods=methods, latency_ms=(config.network.median_s * 1000.0,), trials=n), [scenario_name]
    )
    tables = build_tables(records, grid, out / "trials.csv")
    if tables.summary is not None:
        atomic_write_text(out / "summary.csv", csv_text(tables.summary))
        atomic_write_text(out / "summary.md", summary_markdown(tables.summary) + "\n")
    trials = _frame(records)
    lines = ["trial,method,question,network_ms,response_ms,delay_ms"]
    for _, r in trials.iterrows() if len(trials) else []:
        nets = str(r.get("question_network_ms", "")).split(";")
        resps = str(r.get("question_response_ms", "")).split(";")
        for q, (nw, rs) in enumerate(zip(nets, resps), start=1):
            if nw and rs and rs != "nan":
                lines.append(f"{int(r['trial'])},{r['method']},{q},{nw},{rs},{float(nw) + float(rs):g}")
    atomic_write_text(out / "delays.csv", "\n".join(lines) + "\n")
    rows = human_summary(trials)
    if rows:
        import pandas as pd

        atomic_write_text(out / "human_summary.csv", pd.DataFrame(rows).to_csv(index=False))
    return rows


def write_config(out: Path, config: ConsoleConfig, scenario_summary: dict, order, argv) -> None:
    """``config.json``: the effective settings, the scenario and the order of the runs."""
    atomic_write_text(
        out / "config.json",
        json.dumps(
            {
                "console": dataclasses.asdict(config),
                "network": config.network.describe(),
                "operator": dataclasses.asdict(OperatorSpec()),
                "argv": list(argv),
                "scenario": scenario_summary,
                "order": [{"position": i + 1, "trial": t, "method": m} for i, (t, m) in enumerate(order)],
            },
            indent=2,
            default=str,
        )
        + "\n",
    )
