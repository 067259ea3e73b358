"""The sweep's CSV tables at their stated precision (:data:`lavqa_sumo.study.tables.CSV_FLOAT_DIGITS`,
:data:`~lavqa_sumo.study.tables.CSV_COLUMN_DECIMALS`): the same small sweep with numba's compiled kernels,
with numba's kernels run as Python (``NUMBA_DISABLE_JIT=1``) and with the numpy references
(``LAVQA_SUMO_JIT=0``) writes byte-identical ``trials.csv`` and ``summary.csv``. The tracker's step, which
amplifies a last-bit difference, has the same bits on the three paths
(``test_the_ekf_step_has_the_same_bits_compiled_and_uncompiled``), so their ``trials.jsonl``, which keep
every bit, agree in ``peak_perceived_risk`` to 1e-12 (relative; the numpy references of the collision
probability round differently, about 1e-16) and in every other field exactly."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import shared_once

from lavqa_sumo.study.records import TrialRecords
from lavqa_sumo.study.tables import _csv_float, csv_text

SWEEP = [
    *("--scenario", "right_turn", "merge", "--latency-ms", "300", "--methods", "proceed", "baseline", "lavqa"),
    *("--trials", "1", "--workers", "1", "--quiet", "--no-figures"),
]
"""A small sweep whose operators perceive risks (``baseline``, ``lavqa``): 6 trial rows. Before the tracker's
step had one arithmetic, the ``lavqa`` ones differed between the kernels in ``peak_perceived_risk`` by up
to 1.2e-8 (relative); now by about 1e-16."""

KERNELS = {"compiled": {}, "numba interpreted": {"NUMBA_DISABLE_JIT": "1"}, "numpy references": {"LAVQA_SUMO_JIT": "0"}}
"""The three arithmetic paths, by the environment that selects them (:mod:`lavqa_sumo.core.jit`)."""


def _env(extra: dict) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_DISABLE_JIT", "LAVQA_SUMO_JIT")}
    return {**env, **extra}


def _differences(a: Path, b: Path) -> list[str]:
    """The cells that differ between two CSV files (for the failure message)."""
    with open(a, newline="") as fa, open(b, newline="") as fb:
        ra, rb = list(csv.reader(fa)), list(csv.reader(fb))
    if len(ra) != len(rb) or ra[:1] != rb[:1]:
        return [f"{len(ra)} vs {len(rb)} lines, header {ra[:1]} vs {rb[:1]}"]
    head = ra[0]
    return [
        f"line {i + 1} ({', '.join(x[:4])}) {head[j]}: {u!r} vs {v!r}"
        for i, (x, y) in enumerate(zip(ra, rb))
        for j, (u, v) in enumerate(zip(x, y))
        if u != v
    ]


def test_csv_floats_are_written_at_the_stated_precision():
    import pandas as pd

    assert _csv_float(6.5600000000000005) == "6.56" and _csv_float(200.0) == "200.0"
    assert _csv_float(0.7222115462093562) == "0.7222115462" and _csv_float(1e-05) == "1e-05"
    assert _csv_float(175.20645083512105) == "175.2064508" and _csv_float(float("inf")) == "inf"
    frame = pd.DataFrame(
        {
            "latency_ms": [300.0, 300.0],
            "min_distance_m": [0.06814450799050363, float("nan")],
            "peak_perceived_risk": [0.9657995361978731, 7.178160069565287e-06],
            "trial": [0, 1],
            "question_log": ['[{"perceived_risk":0.965800}]', "[]"],
        }
    )
    assert csv_text(frame) == (
        "latency_ms,min_distance_m,peak_perceived_risk,trial,question_log\n"
        '300.0,0.06814450799,0.9658,0,"[{""perceived_risk"":0.965800}]"\n'
        "300.0,,7e-06,1,[]\n"
    )
    assert csv_text(frame.iloc[1:], header=False) == "300.0,,7e-06,1,[]\n"


def _run_sweep(out: Path, extra: dict) -> Path:
    done = subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.sweep", *SWEEP, "--out", str(out)],
        env=_env(extra),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return out


@pytest.fixture(scope="session")
def compiled_sweep(tmp_path_factory) -> Path:
    """:data:`SWEEP` with the compiled kernels, run once per test run (shared by pytest-xdist's workers,
    :func:`conftest.shared_once`): what the uncompiled runs must write byte for byte."""
    return (
        shared_once(tmp_path_factory, "csv_precision_compiled", lambda f: _run_sweep(f / "out", KERNELS["compiled"]))
        / "out"
    )


@pytest.mark.sumo
@pytest.mark.parametrize("kernels", ["numba interpreted", "numpy references"])
def test_compiled_and_uncompiled_kernels_write_byte_identical_tables(compiled_sweep, tmp_path, kernels):
    out = _run_sweep(tmp_path / "out", KERNELS[kernels])
    assert len((compiled_sweep / "trials.csv").read_text().splitlines()) == 1 + 6
    # the records, every bit kept: the same but for the last bits of a perceived risk, not amplified
    records = [TrialRecords(folder).load() for folder in (compiled_sweep, out)]
    assert records[0].keys() == records[1].keys()
    for key, rows in records[0].items():
        for a, b in zip(rows, records[1][key], strict=True):
            assert a.keys() == b.keys(), key
            for field, u in a.items():
                v = b[field]
                if isinstance(u, float) and isinstance(v, float) and math.isnan(u) and math.isnan(v):
                    continue
                if field == "peak_perceived_risk" and isinstance(u, float) and isinstance(v, float):
                    assert abs(u - v) <= 1e-12 * abs(u), (key, u, v)
                else:
                    assert u == v, (key, field, u, v)
    for table in ("trials.csv", "summary.csv"):
        a, b = compiled_sweep / table, out / table
        assert a.read_bytes() == b.read_bytes(), f"{table}, compiled vs {kernels}: " + "; ".join(_differences(a, b))
