"""MkDocs hooks for the site (``mkdocs.yml``, ``hooks:``).

- The pages show the committed figures of ``results/``, which lives beside ``docs/``: a page links a
  figure as ``../results/<name>.png``, the path that works on the repository. MkDocs only knows the
  files inside ``docs/``, so every PNG of ``results/`` is added to the site (at ``results/<name>.png``)
  and the pages' links to them are pointed at that copy. Any other link out of ``docs/`` stays a
  broken link for ``mkdocs build --strict``.
- The docstrings cross-reference in reST (``:class:`~lavqa_sumo.x.Y```); rendered as plain Markdown the
  role's name would show, so it is dropped and the code kept (``Y`` for a ``~`` reference).
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

RESULTS = "results"
_ROLE = re.compile(r":(?:class|func|meth|attr|data|mod|exc|obj):<code>(~?)([^<]*)</code>")


def on_files(files, config):
    root = Path(config["config_file_path"]).parent
    for png in sorted((root / RESULTS).rglob("*.png")):
        files.append(
            File(
                png.relative_to(root).as_posix(),
                src_dir=str(root),
                dest_dir=config["site_dir"],
                use_directory_urls=config["use_directory_urls"],
            )
        )
    return files


def on_page_markdown(markdown, page, **kwargs):
    depth = page.file.src_uri.count("/")
    outside = re.escape("../" * (depth + 1) + RESULTS + "/")
    inside = "../" * depth + RESULTS + "/"
    return re.sub(r"\]\(" + outside + r"([^)\s]+\.png)\)", lambda m: "](" + inside + m.group(1) + ")", markdown)


def _role(match: re.Match) -> str:
    name = match.group(2)
    return f"<code>{name.rsplit('.', 1)[-1] if match.group(1) else name}</code>"


def on_page_content(html, page, **kwargs):
    return _ROLE.sub(_role, html)
