"""``lavqa``: the package's one console script, a subcommand per command module.

``lavqa COMMAND ARGS...`` runs ``python -m lavqa_sumo.<module> ARGS...``: the same ``main``, flags, help,
output and exit codes (``lavqa sumo-gui`` is ``python -m lavqa_sumo.sumo_gui``; the module's own spelling,
``lavqa sumo_gui``, is accepted too). Only the chosen command's module is imported, so ``lavqa --help``
starts no SUMO and loads neither numba nor matplotlib. Exit codes are the command's; 2 for an unknown
command (one line on stderr).
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["COMMANDS", "main", "usage"]

PROG = "lavqa"

COMMANDS: dict[str, tuple[str, str]] = {
    # name: (the module whose main it runs, its one line)
    "sweep": ("lavqa_sumo.sweep", "scenarios x latencies x methods x trials on real SUMO"),
    "sensitivity": ("lavqa_sumo.sensitivity", "the study over the variants of its mechanics"),
    "jitter": ("lavqa_sumo.jitter", "what jitter in the decision latency does to the baseline and to LAVQA"),
    "roc": ("lavqa_sumo.roc", "is LICP a better yield trigger than TTC under latency? (ROC, AUC, lead time)"),
    "console": ("lavqa_sumo.console.app", "a person as the remote operator, in a browser"),
    "describe": ("lavqa_sumo.describe", "check scenario files and print what their ego does"),
    "scan": ("lavqa_sumo.scan", "list every conflict of a network and write a scenario file for each"),
    "trace": ("lavqa_sumo.trace", "one trial, step by step, with the tracker's estimate and LICP per latency"),
    "sumo-gui": ("lavqa_sumo.sumo_gui", "a trial's LICOM on the network in sumo-gui (polygons and a .sumocfg)"),
    "lookahead": ("lavqa_sumo.lookahead", "how far ahead an operator must see to stop the ego in time"),
    "regime": ("lavqa_sumo.regime", "where latency-awareness pays: the ratio over horizon and conflict speed"),
    "calibration": ("lavqa_sumo.calibration", "the predictor's coverage and the perceived risk's lead time"),
    "calibrate-gaps": ("lavqa_sumo.calibrate_gaps", "choose a scenario's obstacle arrival gap on a calibration seed"),
    "calibrate-ttc": ("lavqa_sumo.calibrate_ttc", "choose the TTC operators' threshold theta on a calibration seed"),
    "calibrate-speeds": ("lavqa_sumo.calibrate_speeds", "choose the ego's speed profile on a calibration seed"),
    "calibrate-starts": ("lavqa_sumo.calibrate_starts", "derive the trials' start ranges and check them on a seed"),
    "calibrate-perception": (
        "lavqa_sumo.calibrate_perception",
        "choose the loop's perception reading by the paper's perception observations, on a calibration seed",
    ),
    "build": ("lavqa_sumo.build", "rebuild the built-in networks and write each scenario's .sumocfg"),
    "bench": ("lavqa_sumo.bench", "what a trial costs, per method, against bare SUMO on the same trials"),
}
"""Every command, in the order ``lavqa --help`` lists them."""


def usage() -> str:
    """``lavqa --help``."""
    width = max(len(name) for name in COMMANDS) + 2
    lines = [
        f"usage: {PROG} [-h] [--version] COMMAND [ARGS ...]",
        "",
        "Latency-aware visual question answering (LAVQA) on Eclipse SUMO. Each command is also",
        "python -m lavqa_sumo.<module>, with the same flags, help and output.",
        "",
        "commands:",
        *(f"  {name:<{width}}{line}" for name, (_, line) in COMMANDS.items()),
        "",
        "options:",
        f"  {'-h, --help':<{width}}show this help message and exit",
        f"  {'--version':<{width}}show the package's version and exit",
        "",
        f"'{PROG} COMMAND --help' shows a command's own flags.",
    ]
    return "\n".join(lines) + "\n"


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        return _error(f"a command is required (known: {', '.join(COMMANDS)}; {PROG} --help)")
    first, rest = argv[0], argv[1:]
    if first in ("-h", "--help"):
        sys.stdout.write(usage())
        return 0
    if first == "--version":
        from lavqa_sumo import __version__

        print(f"lavqa_sumo {__version__}")
        return 0
    if first.startswith("-"):
        return _error(f"{first}: unknown option; the command comes first ({PROG} --help lists them)")
    name = first.replace("_", "-")
    if name not in COMMANDS:
        return _error(f"{first}: unknown command (known: {', '.join(COMMANDS)})")
    module = importlib.import_module(COMMANDS[name][0])  # only the chosen command's imports
    return module.main(rest)


if __name__ == "__main__":
    sys.exit(main())
