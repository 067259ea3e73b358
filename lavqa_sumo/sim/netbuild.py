"""Building SUMO networks from plain XML with the ``netconvert`` of the eclipse-sumo wheel, and finding
SUMO's binaries."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from lavqa_sumo.core.config import InputError

__all__ = [
    "NETCONVERT_OPTIONS",
    "sumo_binary",
    "plain_files",
    "netconvert_args",
    "build_network",
    "normalise_net_xml",
    "is_current",
]

NETCONVERT_OPTIONS = (
    "--no-turnarounds",
    "true",
    "--offset.disable-normalization",
    "true",
    "--junctions.limit-turn-speed",
    "4.0",
)
"""Options every built-in network is built with (no U-turn connections; coordinates as in the plain XML)."""


def sumo_binary(name: str) -> str:
    """Path of a SUMO tool (``sumo``, ``netconvert``, ...): ``sumolib.checkBinary`` (``<NAME>_BINARY``,
    ``SUMO_HOME``, the eclipse-sumo wheel), else from PATH."""
    import sumolib

    found = sumolib.checkBinary(name)
    if not Path(found).is_file():
        found = shutil.which(found) or ""
    if not found:
        raise InputError(f"{name}: SUMO binary not found (pip install eclipse-sumo)")
    return found


def plain_files(network_dir: Path, name: str) -> dict[str, Path]:
    """The plain-XML inputs of network ``name`` that exist: node, edge and (optional) connection files."""
    files = {
        "-n": network_dir / f"{name}.nod.xml",
        "-e": network_dir / f"{name}.edg.xml",
        "-x": network_dir / f"{name}.con.xml",
    }
    return {flag: p for flag, p in files.items() if p.is_file()}


def netconvert_args(network_dir: Path, name: str, output: str) -> list[str]:
    """netconvert's command line for network ``name``, with file names relative to ``network_dir``."""
    args = [sumo_binary("netconvert")]
    for flag, p in plain_files(network_dir, name).items():
        args += [flag, p.name]
    return args + list(NETCONVERT_OPTIONS) + ["-o", output]


def build_network(network_dir: Path, name: str, output: Path) -> None:
    """Run netconvert on network ``name``'s plain XML; an error is an :class:`InputError` with its message.

    It runs in a scratch copy of the plain files, so the header of the ``.net.xml`` names only relative
    file names, never this machine's folders.
    """
    files = plain_files(network_dir, name)
    if "-n" not in files or "-e" not in files:
        raise InputError(f"{network_dir / name}.nod.xml/.edg.xml: plain network files missing")
    with tempfile.TemporaryDirectory() as tmp:
        for p in files.values():
            shutil.copy(p, Path(tmp) / p.name)
        proc = subprocess.run(
            netconvert_args(network_dir, name, f"{name}.net.xml"), cwd=tmp, capture_output=True, text=True
        )
        if proc.returncode != 0:
            msg = (proc.stderr.strip().splitlines() or ["netconvert failed"])[-1]
            raise InputError(f"{network_dir / name}: netconvert: {msg}")
        shutil.copy(Path(tmp) / f"{name}.net.xml", output)


def normalise_net_xml(text: str) -> str:
    """A ``.net.xml`` without its generated header comment (date, paths), for comparison."""
    return re.sub(r"<!--.*?-->", "", text, count=1, flags=re.S).strip()


def is_current(path: Path, expected: str) -> bool:
    """Whether ``path`` holds ``expected`` (a ``.net.xml`` up to its generated header comment)."""
    if not path.is_file():
        return False
    current = path.read_text()
    if path.name.endswith(".net.xml"):
        return normalise_net_xml(current) == normalise_net_xml(expected)
    return current == expected
