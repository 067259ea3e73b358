"""``python -m lavqa_sumo.sensitivity``: the study over the LICP horizon and lambda.

For each horizon in ``--horizons-s`` (default 0.4, 1, 2 s) and each lambda in ``--lambdas`` (default
0.1, 0.3, 0.5) it runs ``python -m lavqa_sumo.sweep`` (same scenarios, latencies, trials and seed;
methods baseline, lavqa and zero_latency) into ``OUT/horizon_<H>s_lambda_<L>/``, then writes
``OUT/sensitivity.csv`` (every cell's summary rows with its horizon and lambda) and
``OUT/sensitivity.md`` (per scenario and latency, baseline -> lavqa collision rates and the reduction
ratio for each horizon and lambda). Extra arguments after ``--`` go to every sweep (e.g.
``-- --workers 2``). Exit codes as the sweep's.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .report import format_ratio

__all__ = ["main", "sensitivity_markdown"]


def _cell(horizon_s: float, lam: float) -> str:
    return f"horizon_{horizon_s:g}s_lambda_{lam:g}"


def sensitivity_markdown(table) -> str:
    """Per scenario: rows latency, columns (horizon, lambda): ``baseline% -> lavqa% (ratio)``."""
    lines = ["# Sensitivity of the study to the LICP horizon and lambda", "",
             "Each cell: baseline collision rate -> LAVQA collision rate (reduction ratio); zero-latency "
             "operator in brackets. Same trials (seeds) in every cell.", ""]
    cells = list(dict.fromkeys(zip(table["horizon_s"], table["risk_threshold"])))
    for sc, g in table.groupby("scenario", sort=False):
        lines += [f"## {sc}", "",
                  "| Latency (ms) | " + " | ".join(f"H {h:g} s, lambda {lam:g}" for h, lam in cells) + " |",
                  "|---:|" + "---:|" * len(cells)]
        for lat, gl in g.groupby("latency_ms", sort=True):
            out = []
            for h, lam in cells:
                c = gl[(gl["horizon_s"] == h) & (gl["risk_threshold"] == lam)]

                def rate(m):
                    r = c.loc[c["method"] == m, "collision_rate"]
                    return float(r.iloc[0]) if len(r) else math.nan

                ratio = c.loc[c["method"] == "lavqa", "reduction_ratio"]
                b, lv, z = rate("baseline"), rate("lavqa"), rate("zero_latency")
                out.append(f"{100 * b:.0f}% -> {100 * lv:.0f}% ({format_ratio(float(ratio.iloc[0]) if len(ratio) else math.nan)})"
                           + ("" if math.isnan(z) else f" [{100 * z:.0f}%]"))
            lines.append(f"| {lat:g} | " + " | ".join(out) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.sensitivity", description=__doc__.splitlines()[0])
    p.add_argument("--horizons-s", nargs="+", type=float, default=[0.4, 1.0, 2.0])
    p.add_argument("--lambdas", nargs="+", type=float, default=[0.1, 0.3, 0.5])
    p.add_argument("--methods", nargs="+", default=["baseline", "lavqa", "zero_latency"])
    p.add_argument("--out", default="results/sensitivity")
    args = p.parse_args(argv)

    import pandas as pd

    from . import sweep

    out = Path(args.out)
    frames = []
    worst = 0
    for h in args.horizons_s:
        for lam in args.lambdas:
            cell = out / _cell(h, lam)
            rc = sweep.main(["--methods", *args.methods, "--horizon-s", f"{h:g}", "--lambda", f"{lam:g}",
                             "--out", str(cell), "--no-figures", *extra])
            if rc in (2, 130):  # bad input, or interrupted: rerunning the command resumes where it stopped
                return rc
            worst = max(worst, rc)
            s = pd.read_csv(cell / "summary.csv")
            s.insert(0, "risk_threshold", lam)
            s.insert(0, "horizon_s", h)
            frames.append(s)
    table = pd.concat(frames, ignore_index=True)
    table.to_csv(out / "sensitivity.csv", index=False)
    (out / "sensitivity.md").write_text(sensitivity_markdown(table) + "\n")
    print(f"wrote {out / 'sensitivity.csv'} and {out / 'sensitivity.md'}")
    return worst


if __name__ == "__main__":
    sys.exit(main())
