"""Where the built-in scenarios, networks and routes are, in a source checkout or an installed package.

The source tree keeps them at the top level (``networks/``, ``routes/``, ``experiments/``, the layout
users edit); the wheel carries the same folders inside the package as ``lavqa_sumo/data/`` (hatchling
``force-include``). :func:`data_root` finds them through :mod:`importlib.resources` and falls back to
the checkout an editable install runs from.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

__all__ = [
    "BUILTIN_SCENARIOS",
    "PAPER_SCENARIOS",
    "DATA_FOLDERS",
    "data_root",
    "builtin_scenario_file",
    "paper_study_file",
    "shown_path",
]

PAPER_SCENARIOS = ("merge", "right_turn", "left_turn")
"""The paper's three conflict situations: the default study (``experiments/paper.toml``)."""
BUILTIN_SCENARIOS = (*PAPER_SCENARIOS, "signalized")
"""Every scenario known by name: the paper's and the signalized crossing with background traffic
(issue 13; its own study, ``experiments/signalized_study.toml``)."""
DATA_FOLDERS = ("networks", "routes", "experiments")


@lru_cache(maxsize=1)
def data_root() -> Path:
    """The folder holding ``networks/``, ``routes/`` and ``experiments/``."""
    packaged = Path(str(resources.files("lavqa_sumo") / "data"))
    if (packaged / "experiments").is_dir():
        return packaged
    return Path(__file__).resolve().parents[2]  # a source checkout (editable install)


def builtin_scenario_file(name: str) -> Path:
    """``experiments/<name>.toml`` of a built-in scenario."""
    return data_root() / "experiments" / f"{name}.toml"


def paper_study_file() -> Path:
    """``experiments/paper.toml``: the sweep read when no ``--config`` is given (the paper's study)."""
    return data_root() / "experiments" / "paper.toml"


def shown_path(path: Path) -> str:
    """``path`` relative to the working folder where it is inside it (as a sweep's ``config.json``
    records a scenario file, rerunnable from a checkout), else absolute."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
