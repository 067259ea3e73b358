"""Rebuild the built-in networks from their plain XML and write each scenario's ``.sumocfg``.

``python -m lavqa_sumo.build`` regenerates ``networks/*.net.xml`` with the ``netconvert`` of the
``eclipse-sumo`` wheel and ``experiments/<scenario>.sumocfg`` (with ``routes/<scenario>.demo.rou.xml``,
one ego and one obstacle at the middle of the scenario's start ranges) so ``sumo-gui -c`` opens each
scenario. ``--check`` only compares and exits 1 if anything is out of date (the tests do the same).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from .config import InputError
from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario, repo_root
from .sumo_backend import sumo_options

__all__ = ["sumo_binary", "netconvert_args", "build_network", "normalise_net_xml", "sumocfg_text",
           "demo_routes_text", "main"]

NETCONVERT_OPTIONS = ("--no-turnarounds", "true", "--offset.disable-normalization", "true")
"""Options every built-in network is built with (no U-turn connections; coordinates as in the plain XML)."""


def sumo_binary(name: str) -> str:
    """Path of a SUMO tool (``sumo``, ``netconvert``, ...) from the eclipse-sumo wheel, else from PATH."""
    try:
        import sumo  # the eclipse-sumo wheel

        candidate = Path(sumo.SUMO_HOME) / "bin" / name
        if candidate.is_file():
            return str(candidate)
    except ImportError:
        pass
    found = shutil.which(name)
    if found is None:
        raise InputError(f"{name}: SUMO binary not found (pip install eclipse-sumo)")
    return found


def plain_files(network_dir: Path, name: str) -> dict[str, Path]:
    """The plain-XML inputs of network ``name`` that exist: node, edge and (optional) connection files."""
    files = {"-n": network_dir / f"{name}.nod.xml", "-e": network_dir / f"{name}.edg.xml",
             "-x": network_dir / f"{name}.con.xml"}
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
        proc = subprocess.run(netconvert_args(network_dir, name, f"{name}.net.xml"), cwd=tmp,
                              capture_output=True, text=True)
        if proc.returncode != 0:
            msg = (proc.stderr.strip().splitlines() or ["netconvert failed"])[-1]
            raise InputError(f"{network_dir / name}: netconvert: {msg}")
        shutil.copy(Path(tmp) / f"{name}.net.xml", output)


def normalise_net_xml(text: str) -> str:
    """A ``.net.xml`` without its generated header comment (date, paths), for comparison."""
    return re.sub(r"<!--.*?-->", "", text, count=1, flags=re.S).strip()


def demo_routes_text(scenario: Scenario) -> str:
    """Route file with one ego and one obstacle at the middle of the scenario's start ranges."""
    e, o = scenario.spec.ego, scenario.spec.obstacle
    root = ET.Element("routes")
    root.append(ET.Comment(" Demo vehicles for sumo-gui: the middle of the scenario's start ranges. SUMO drives "
                           "both with its own rules here; lavqa_sumo's trials command them instead. "))
    ET.SubElement(root, "vehicle", id="ego", type=scenario.ego_type.id, depart="0.00",
                  departPos=f"{e.depart_pos_m.mid:.2f}", departSpeed=f"{e.depart_speed_mps.mid:.2f}"
                  ).append(ET.Element("route", edges=" ".join(scenario.ego_edges)))
    obstacle = ET.SubElement(root, "vehicle", id="obstacle", type=scenario.obstacle_type.id,
                             depart=f"{o.depart_time_s.mid:.2f}", departPos=f"{o.depart_pos_m.mid:.2f}",
                             departSpeed=f"{o.speed_mps.mid:.2f}")
    obstacle.append(ET.Element("route", edges=" ".join(scenario.obstacle_edges)))
    obstacle.append(ET.Element("param", key="junctionModel.ignoreIDs", value="ego"))
    ET.indent(root, space="    ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def sumocfg_text(scenario: Scenario, cfg_dir: Path, demo_routes: Path, step_s: float = 0.01) -> str:
    """A ``.sumocfg`` with the trial's SUMO options, the network, the route file and the demo vehicles."""
    import os

    def rel(p: Path) -> str:
        return Path(os.path.relpath(p, cfg_dir)).as_posix()

    root = ET.Element("configuration")
    inp = ET.SubElement(root, "input")
    ET.SubElement(inp, "net-file", value=rel(scenario.network))
    ET.SubElement(inp, "route-files", value=f"{rel(scenario.routes)},{rel(demo_routes)}")
    opts = sumo_options(step_s, 23423, scenario.spec.maneuver.duration_s)
    other = ET.SubElement(root, "processing")
    for key, value in zip(opts[::2], opts[1::2]):
        ET.SubElement(other, key.lstrip("-"), value=value)
    ET.SubElement(ET.SubElement(root, "time"), "end", value="30")
    ET.indent(root, space="    ")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<!-- Scenario ' + scenario.name +
            ': generated by python -m lavqa_sumo.build; open with sumo-gui -c -->\n' +
            ET.tostring(root, encoding="unicode") + "\n")


def is_current(path: Path, expected: str) -> bool:
    """Whether ``path`` holds ``expected`` (a ``.net.xml`` up to its generated header comment)."""
    if not path.is_file():
        return False
    current = path.read_text()
    if path.name.endswith(".net.xml"):
        return normalise_net_xml(current) == normalise_net_xml(expected)
    return current == expected


def _network_outputs(root: Path) -> list[tuple[Path, str]]:
    """(path, text) of every built network."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in BUILTIN_SCENARIOS:
            built = Path(tmp) / f"{name}.net.xml"
            build_network(root / "networks", name, built)
            out.append((root / "networks" / f"{name}.net.xml", built.read_text()))
    return out


def _scenario_outputs(root: Path) -> list[tuple[Path, str]]:
    """(path, text) of every demo route file and ``.sumocfg`` (the scenarios are checked against the networks)."""
    out = []
    for name in BUILTIN_SCENARIOS:
        scenario = load_scenario(root / "experiments" / f"{name}.toml")
        demo = root / "routes" / f"{name}.demo.rou.xml"
        out.append((demo, demo_routes_text(scenario)))
        out.append((root / "experiments" / f"{name}.sumocfg", sumocfg_text(scenario, root / "experiments", demo)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lavqa_sumo.build", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report files that are out of date")
    args = parser.parse_args(argv)
    root = repo_root()
    try:
        if args.check:
            outputs = _network_outputs(root) + _scenario_outputs(root)
            stale = [path for path, text in outputs if not is_current(path, text)]
            for path in stale:
                print(f"out of date: {path.relative_to(root)} (run python -m lavqa_sumo.build)", file=sys.stderr)
            return 1 if stale else 0
        for make in (_network_outputs, _scenario_outputs):  # networks first: scenarios are checked against them
            for path, text in make(root):
                path.write_text(text)
                print(f"wrote {path.relative_to(root)}")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0

if __name__ == "__main__":
    sys.exit(main())
