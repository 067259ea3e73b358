"""A LICOM on the network in sumo-gui: an additional file of coloured polygons and a ``.sumocfg`` loading it.

The map's on-road cells become SUMO ``<poly>`` elements (type ``licom``), coloured like the figures
(:data:`CMAP`, green 0 to red 1) in ``levels`` steps; runs of one colour in a row are merged into one
rectangle. The road users of that moment (the ego, the obstacle and everyone else) are polygons of
type ``road_user`` above the map, each with its SUMO id. ``python -m lavqa_sumo.sumo_gui`` writes one
for a trial's moment.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from lavqa_sumo.core.files import atomic_write_text

__all__ = ["CMAP", "licom_additional_xml", "sumocfg_xml", "write_sumo_gui", "xml_comment", "xml_text"]

CMAP = "RdYlGn_r"
"""Green (0, safe) to red (1, unsafe): the colours of every LICOM the package draws."""


def xml_text(root) -> str:
    import xml.etree.ElementTree as ET

    ET.indent(root, space="    ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _schema(xsd: str) -> dict:
    """The root attributes that name SUMO's schema (SUMO validates against its local copy of it)."""
    return {
        "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
        "xsi:noNamespaceSchemaLocation": f"http://sumo.dlr.de/xsd/{xsd}",
    }


def xml_comment(text: str):
    """An XML comment (a comment may not contain "--")."""
    import xml.etree.ElementTree as ET

    while "--" in text:
        text = text.replace("--", "- -")
    return ET.Comment(text)


def licom_additional_xml(m, levels: int = 20, layer: float = 5.0, alpha: int = 150, note: str = "", users=()) -> str:
    """The SUMO additional file (text) of a :class:`~lavqa_sumo.risk.licom.LICOM` as coloured polygons;
    ``users``: ``(id, "r,g,b", corners (4, 2))`` of each road user to draw above it."""
    import xml.etree.ElementTree as ET

    import matplotlib

    cmap = matplotlib.colormaps[CMAP]
    grid = m.grid
    root = ET.Element("additional", _schema("additional_file.xsd"))
    root.append(
        xml_comment(
            f" LICOM for tau = {m.tau_s:g} s: {grid.nx} x {grid.ny} cells of {grid.cell_m:g} m; colour = "
            f"collision probability in {levels} steps (green 0 .. red 1){'; ' + note if note else ''} "
        )
    )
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
            ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
            _poly(root, f"licom_{n}", "licom", f"{int(r * 255)},{int(g * 255)},{int(bl * 255)},{alpha}", layer, ring)
            n += 1
    for uid, colour, corners in users:
        _poly(root, f"user_{uid}", "road_user", f"{colour},255", layer + 1, [*map(tuple, corners), tuple(corners[0])])
    return xml_text(root)


def _poly(root, pid: str, kind: str, colour: str, layer: float, ring) -> None:
    """A filled SUMO ``<poly>`` through the points ``ring``."""
    import xml.etree.ElementTree as ET

    shape = " ".join(f"{x:.2f},{y:.2f}" for x, y in ring)
    ET.SubElement(root, "poly", id=pid, type=kind, color=colour, fill="1", layer=f"{layer:g}", shape=shape)


def sumocfg_xml(net_file: str, additional_file: str, note: str = "") -> str:
    """A ``.sumocfg`` (text) loading the network and the polygons."""
    import xml.etree.ElementTree as ET

    root = ET.Element("configuration", _schema("sumoConfiguration.xsd"))
    if note:
        root.append(xml_comment(f" {note} "))
    inp = ET.SubElement(root, "input")
    ET.SubElement(inp, "net-file", value=net_file)
    ET.SubElement(inp, "additional-files", value=additional_file)
    t = ET.SubElement(root, "time")
    ET.SubElement(t, "begin", value="0")
    ET.SubElement(t, "end", value="1")
    return xml_text(root)


def write_sumo_gui(m, network: Path, out_dir: Path, name: str, note: str = "", users=()) -> tuple[Path, Path]:
    """Write ``<name>.licom.add.xml`` and ``<name>.sumocfg`` (network + the polygons) into ``out_dir``;
    ``note`` (what the map is of) goes into both files as a comment; ``users`` as
    :func:`licom_additional_xml` takes them."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    add = out_dir / f"{name}.licom.add.xml"
    cfg = out_dir / f"{name}.sumocfg"
    net_rel = os.path.relpath(Path(network).resolve(), out_dir.resolve())
    note = note or f"sumo-gui -c {cfg.name}: the network with the LICOM (tau = {m.tau_s:g} s) drawn on it"
    atomic_write_text(add, licom_additional_xml(m, note=note, users=users))
    atomic_write_text(cfg, sumocfg_xml(net_rel, add.name, note))
    return add, cfg
