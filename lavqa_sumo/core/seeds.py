"""The two seeds of the study: the evaluation seed every reported table runs on, and the calibration seed
every free parameter is chosen on (docs/calibration.md). The evaluation seed never tunes anything: the
calibration commands refuse it."""

from __future__ import annotations

__all__ = ["CALIBRATION_SEED", "EVALUATION_SEED", "evaluation_seed_refused", "refuse_evaluation_seed"]

EVALUATION_SEED = 2026
"""The sweep's default seed (``[sweep] seed`` of ``experiments/paper.toml``): the study's tables."""
CALIBRATION_SEED = 777
"""The seed the arrival gaps and the TTC threshold are chosen on (``calibrate_gaps``, ``calibrate_ttc``)."""


def evaluation_seed_refused(seed: int) -> str | None:
    """The error a calibration command gives for ``--seed`` (None: the seed may calibrate)."""
    if seed == EVALUATION_SEED:
        return (
            f"--seed {seed} is the evaluation seed, which never tunes anything; calibrate on another "
            f"({CALIBRATION_SEED})"
        )
    return None


def refuse_evaluation_seed(prog: str, seed: int) -> bool:
    """A calibration command's check of ``--seed``: True (its one error line printed to stderr, the
    command then exits 2) when it is the evaluation seed."""
    import sys

    refused = evaluation_seed_refused(seed)
    if refused:
        print(f"{prog}: error: {refused}", file=sys.stderr)
    return refused is not None
