"""A LICOM on the network in sumo-gui: an additional file of coloured polygons and a ``.sumocfg`` loading it.

    python -m lavqa_sumo.sumo_gui --scenario right_turn --trial 0 --time-s 4.0 --latency-s 1.0 --out gui/
    sumo-gui -c gui/right_turn_proceed_t4.00s_tau1s.sumocfg

The map's on-road cells become SUMO ``<poly>`` elements (type ``licom``, filled, above the road),
coloured like the figures (green 0 to red 1, :data:`lavqa_sumo.figures.CMAP`) in ``levels`` steps;
neighbouring cells of a row with the same colour are merged into one rectangle, so a 200 x 200 map
needs hundreds of polygons, not thousands. The trial is rerun (deterministic in its seed) with the
EKF, and the map is of its state at ``--time-s``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["licom_additional_xml", "sumocfg_xml", "write_sumo_gui", "main"]


def _xml_text(root) -> str:
    import xml.etree.ElementTree as ET

    ET.indent(root, space="    ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _schema(xsd: str) -> dict:
    """The root attributes that name SUMO's schema (SUMO validates against its local copy of it)."""
    return {"xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
            "xsi:noNamespaceSchemaLocation": f"http://sumo.dlr.de/xsd/{xsd}"}


def _comment(text: str):
    """An XML comment (a comment may not contain "--")."""
    import xml.etree.ElementTree as ET

    while "--" in text:
        text = text.replace("--", "- -")
    return ET.Comment(text)


def licom_additional_xml(m, levels: int = 20, layer: float = 5.0, alpha: int = 150, note: str = "") -> str:
    """The SUMO additional file (text) of a :class:`~lavqa_sumo.licom.LICOM` as coloured polygons."""
    import xml.etree.ElementTree as ET

    import matplotlib

    from .figures import CMAP

    cmap = matplotlib.colormaps[CMAP]
    grid = m.grid
    root = ET.Element("additional", _schema("additional_file.xsd"))
    root.append(_comment(f" LICOM for tau = {m.tau_s:g} s: {grid.nx} x {grid.ny} cells of {grid.cell_m:g} m; colour = "
                           f"collision probability in {levels} steps (green 0 .. red 1){'; ' + note if note else ''} "))
    level = np.where(np.isnan(m.values), -1, np.minimum((np.nan_to_num(m.values) * levels).astype(int), levels - 1))
    n = 0
    for iy in range(grid.ny):
        row = level[iy]
        starts = np.flatnonzero(np.diff(np.concatenate([[-2], row])) != 0)  # runs of one level
        ends = np.concatenate([starts[1:], [grid.nx]])
        for a, b in zip(starts, ends):
            lv = int(row[a])
            if lv < 0:
                continue
            x0, x1 = grid.x_min_m + a * grid.cell_m, grid.x_min_m + b * grid.cell_m
            y0 = grid.y_min_m + iy * grid.cell_m
            y1 = y0 + grid.cell_m
            r, g, bl, _ = cmap((lv + 0.5) / levels)
            ET.SubElement(root, "poly", id=f"licom_{n}", type="licom",
                          color=f"{int(r * 255)},{int(g * 255)},{int(bl * 255)},{alpha}", fill="1", layer=f"{layer:g}",
                          shape=f"{x0:.2f},{y0:.2f} {x1:.2f},{y0:.2f} {x1:.2f},{y1:.2f} {x0:.2f},{y1:.2f} {x0:.2f},{y0:.2f}")
            n += 1
    return _xml_text(root)


def sumocfg_xml(net_file: str, additional_file: str, note: str = "") -> str:
    """A ``.sumocfg`` (text) loading the network and the polygons."""
    import xml.etree.ElementTree as ET

    root = ET.Element("configuration", _schema("sumoConfiguration.xsd"))
    if note:
        root.append(_comment(f" {note} "))
    inp = ET.SubElement(root, "input")
    ET.SubElement(inp, "net-file", value=net_file)
    ET.SubElement(inp, "additional-files", value=additional_file)
    t = ET.SubElement(root, "time")
    ET.SubElement(t, "begin", value="0")
    ET.SubElement(t, "end", value="1")
    return _xml_text(root)


def write_sumo_gui(m, network: Path, out_dir: Path, name: str, note: str = "") -> tuple[Path, Path]:
    """Write ``<name>.licom.add.xml`` and ``<name>.sumocfg`` (network + the polygons) into ``out_dir``;
    ``note`` (what the map is of) goes into both files as a comment."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    add = out_dir / f"{name}.licom.add.xml"
    cfg = out_dir / f"{name}.sumocfg"
    net_rel = os.path.relpath(Path(network).resolve(), out_dir.resolve())
    note = note or f"sumo-gui -c {cfg.name}: the network with the LICOM (tau = {m.tau_s:g} s) drawn on it"
    for path, text in ((add, licom_additional_xml(m, note=note)), (cfg, sumocfg_xml(net_rel, add.name, note))):
        tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    return add, cfg


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m lavqa_sumo.sumo_gui", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="right_turn", help="built-in scenario name or scenario file")
    p.add_argument("--trial", type=int, default=0, help="trial index (default 0)")
    p.add_argument("--seed", type=int, default=2026, help="the sweep's base seed (default 2026)")
    p.add_argument("--method", default="proceed", help="the method whose trial it is (default proceed); an "
                   "operator method runs at --latency-s")
    p.add_argument("--time-s", type=float, required=True, help="the moment of the trial [s]")
    p.add_argument("--latency-s", type=float, default=1.0, help="tau of the map [s] (default 1.0)")
    p.add_argument("--out", default="sumo_gui", help="output folder (default sumo_gui)")
    args = p.parse_args(argv)
    from .config import InputError
    from .scenario import load_scenario

    try:
        scenario = load_scenario(args.scenario)
        if args.trial < 0:
            raise InputError(f"--trial: must be >= 0, got {args.trial}")
        if not 0 <= args.latency_s <= 60:
            raise InputError(f"--latency-s: must be in [0, 60], got {args.latency_s:g}")
        from .methods import METHODS

        if args.method not in METHODS:
            raise InputError(f"--method: unknown method {args.method!r} (known: {', '.join(METHODS)})")
    except InputError as exc:
        print(f"{p.prog}: error: {exc}", file=sys.stderr)
        return 2
    from .figures import map_at, tracked_trial
    from .sumo_backend import SumoSimulator
    from .trial import trial_seed

    st = tracked_trial(SumoSimulator(), scenario, args.trial, trial_seed(args.seed, scenario.name, args.trial),
                       args.method, args.latency_s * 1000.0)
    k = int(round(args.time_s / 0.01))
    if not 0 <= k < len(st.result.ego_pose):
        print(f"{p.prog}: error: --time-s: the trial lasts {(len(st.result.ego_pose) - 1) * 0.01:.2f} s, "
              f"got {args.time_s:g}", file=sys.stderr)
        return 2
    m = map_at(st, k, args.latency_s)
    name = f"{scenario.name}_{args.method}_t{k * 0.01:.2f}s_tau{args.latency_s:g}s"
    from . import __version__

    note = (f"lavqa_sumo {__version__}, python -m lavqa_sumo.sumo_gui: scenario {args.scenario}, trial {args.trial}, "
            f"method {args.method}, "
            f"seed {args.seed}, time_s {args.time_s:g}, latency_s {args.latency_s:g}")
    add, cfg = write_sumo_gui(m, scenario.network, Path(args.out), name, note)
    print(f"wrote {add} and {cfg}: sumo-gui -c {cfg}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
