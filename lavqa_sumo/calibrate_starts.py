"""``python -m lavqa_sumo.calibrate_starts``: derive the trials' start ranges and check them on a calibration seed.

The criterion, fixed before any run (:data:`lavqa_sumo.study.start_calibration.CRITERION`): the ego starts
90 m before its maneuver (within 2 m) at 18 m/s (within 1 m/s, capped at its road's speed limit), the
paper's 90 m and 5 s straight; the obstacle at 0.9-1.0 of its route's speed limit. The ranges are checked
on references of the calibration seed 777 (no trial runs); the evaluation seed 2026 is refused.

Writes ``<out>/start_ranges.csv`` and ``<out>/start_ranges.md`` (the criterion, the command, every
candidate: the first version's ranges beside the derived ones).
"""

from __future__ import annotations

import sys

from lavqa_sumo.study.reference_command import reference_calibration_main

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_starts"


def _run(names, seed: int, draws: int, command: str, out) -> str:
    from lavqa_sumo.study.start_calibration import calibrate_starts, start_markdown, write_starts

    table = calibrate_starts(names, seed, draws)
    md = start_markdown(table, seed, command)
    write_starts(out, table, md)
    return md


def main(argv: list[str] | None = None) -> int:
    doc = __doc__.splitlines()[0]
    return reference_calibration_main(
        PROG, doc, argv, "references checked per candidate", "folder of start_ranges.csv and .md", _run
    )


if __name__ == "__main__":
    sys.exit(main())
