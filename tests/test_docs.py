"""The README is a front door and the docs a site: its size, its links, the site's nav (no SUMO; the
strict build itself, ``mkdocs build --strict``, is run by ``.ci/run``)."""

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
MAX_README_LINES = 250

_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
_FENCE = re.compile(r"^```.*?^```", re.S | re.M)


def _links(text: str) -> list[str]:
    """The targets of the Markdown links and images in ``text``, fenced code left out."""
    return _LINK.findall(_FENCE.sub("", text))


def _slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it (MkDocs' agrees for these headings)."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    text = _FENCE.sub("", md.read_text())
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} +(.+?) *$", text, re.M)}


def _nav_pages(nav) -> list[str]:
    if isinstance(nav, str):
        return [nav]
    if isinstance(nav, list):
        return [p for item in nav for p in _nav_pages(item)]
    if isinstance(nav, dict):
        return [p for value in nav.values() for p in _nav_pages(value)]
    return []


def _mkdocs() -> dict:
    return yaml.safe_load((ROOT / "mkdocs.yml").read_text())


def test_the_readme_is_at_most_250_lines():
    lines = README.read_text().splitlines()
    assert len(lines) <= MAX_README_LINES, f"README.md has {len(lines)} lines; move a section to docs/"


def test_every_relative_link_of_the_readme_points_at_a_file_and_its_anchor():
    broken = []
    for target in _links(README.read_text()):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        file = README if not path else (ROOT / path)
        if not file.is_file():
            broken.append(f"{target}: no file {path}")
        elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
            broken.append(f"{target}: no heading with anchor #{anchor} in {path or 'README.md'}")
    assert not broken, broken


def test_the_readme_test_command_is_the_ci_script():
    text = README.read_text()
    after = text.split("<!-- test-command -->", 1)[1].lstrip("\n")
    block = re.match(r"```\n(.*?)\n```", after, re.S)
    assert block and block.group(1) == "bash .ci/run"


def test_every_docs_page_is_in_the_nav_and_every_nav_page_exists():
    config = _mkdocs()
    assert config["docs_dir"] == "docs"
    nav = set(_nav_pages(config["nav"]))
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert pages - nav == set(), "pages missing from mkdocs.yml's nav"
    assert nav - pages == set(), "nav entries without a page"


def test_the_headline_table_of_the_readme_is_the_one_in_docs_study():
    def table(text: str) -> str:
        part = text.split("| scenario | tau [ms] | proceed | baseline (paper)", 1)[1]
        return part.split("\n\n", 1)[0]

    assert table(README.read_text()) == table((DOCS / "study.md").read_text())
