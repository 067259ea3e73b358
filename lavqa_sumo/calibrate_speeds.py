"""``python -m lavqa_sumo.calibrate_speeds``: choose the ego's speed profile on a calibration seed.

The criterion, fixed before any run (:data:`lavqa_sumo.study.speed_calibration.CRITERION`): among the
candidate profiles (the approach, cruising as today or from rest as in the co-author's harness, and a
turn's speed limit through its junction) whose references never exceed a lateral acceleration of 4 m/s^2,
the one closest to the paper's phases (90 m, 5 s straight, 2.5 s maneuver). Only references are recorded
(no trial runs); the calibration seed is 777, the evaluation seed 2026 is refused.

Writes ``<out>/speed_profiles.csv`` (one row per scenario and candidate) and ``<out>/speed_profiles.md``
(the criterion, the command and the table).
"""

from __future__ import annotations

import sys

from lavqa_sumo.study.reference_command import reference_calibration_main

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_speeds"


def _run(names, seed: int, draws: int, command: str, out) -> str:
    from lavqa_sumo.study.speed_calibration import calibrate_speeds, speed_markdown, write_speeds

    table = calibrate_speeds(names, seed, draws)
    md = speed_markdown(table, seed, command)
    write_speeds(out, table, md)
    return md


def main(argv: list[str] | None = None) -> int:
    doc = __doc__.splitlines()[0]
    return reference_calibration_main(
        PROG, doc, argv, "ego start draws per cruising candidate", "folder of speed_profiles.csv and .md", _run
    )


if __name__ == "__main__":
    sys.exit(main())
