"""No committed file names a machine's path: a temporary folder, a home, a checkout (the brief's rule).
Logs and docs write placeholders instead (``<tmp>``, ``<dir>``, ``<venv>``, ``<home>``), and commands'
defaults are built at run time (``tempfile.gettempdir()``)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

MACHINE_PATH = re.compile(r"(?<![\w.<>~-])/(?:" + "|".join(["tmp", "home", "root", "Users", "work"]) + r")(?:/|\b)")
"""An absolute path into a temporary folder, a home or this machine's work folder (not part of a longer
path or a URL, where the folder's name follows another name)."""


def _committed_files() -> list[str]:
    done = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    return [p for p in done.stdout.decode().split("\0") if p]


def test_the_pattern_finds_a_machine_path_and_not_a_url():
    tmp, home, work = ("/" + name for name in ("tmp", "home", "work"))  # not spelled out: this file is scanned too
    assert MACHINE_PATH.search(f"run from {tmp})") and MACHINE_PATH.search(f"--out {tmp}/study1")
    assert MACHINE_PATH.search(f'"{home}/user/x"') and MACHINE_PATH.search(f"cd {work}/main")
    assert not MACHINE_PATH.search(f"https://example.org{tmp}/x") and not MACHINE_PATH.search(f"networks{work}")
    assert not MACHINE_PATH.search("<tmp>/nk_a") and not MACHINE_PATH.search(f"~{tmp}")


def test_no_committed_file_names_a_machine_path():
    files = _committed_files()
    assert len(files) > 100  # the checkout's own files, not an empty listing
    found = []
    for name in files:
        try:
            text = (ROOT / name).read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue  # a binary file (a figure), or one deleted in the working tree
        for number, line in enumerate(text.splitlines(), 1):
            if MACHINE_PATH.search(line):
                found.append(f"{name}:{number}: {line.strip()[:120]}")
    assert not found, "\n".join(found)
