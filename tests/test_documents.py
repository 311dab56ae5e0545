"""Every reference to a document names a file of this repository: markdown links (and their
anchors), ``docs/<page>.md`` with the section it names (``docs/math.md, "Notation"``), paths
into src/, tests/, benchmarks/, scripts/ and docs/, and top-level pages (``README.md``) from
code, tests, scenarios, templates and docs alike."""

from __future__ import annotations

import re
import subprocess
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".j2", ".xml", ".toml", ".sh", ".cfg", ".txt",
                 ".json"}

MARKDOWN_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
SECTION = re.compile(r"((?:docs/)?[\w.-]+\.md)(?:,\s+|\s+\()\"([^\"]+)\"")
REPOSITORY_PATH = re.compile(
    r"(?<![\w/.-])((?:src|tests|benchmarks|scripts|docs)/[\w./<>*{}$-]+)")
"""A path into the repository's folders (a pattern or placeholder in it, ``<law>``, ``*``, is
not checked); ``src/href`` and other words with one slash only when they name a file."""
TOP_LEVEL_PAGE = re.compile(r"(?<![\w/.-])([A-Z][A-Z_]*\.md)\b")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*$", re.MULTILINE)


def _tracked() -> list[Path]:
    """The repository's text files, but this one (its probe names what does not exist)."""
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.split()
    return [ROOT / name for name in listed
            if (Path(name).suffix in TEXT_SUFFIXES or Path(name).name == "Makefile")
            and ROOT / name != Path(__file__).resolve()]


@cache
def _headings(page: Path) -> list[str]:
    return [h.replace("`", "") for h in HEADING.findall(page.read_text(encoding="utf-8"))]


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but - and _ dropped, spaces to -."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def _names_section(page: Path, title: str) -> bool:
    """``title`` is a heading of ``page``, or one followed by a parenthesis (``"Layouts"`` for
    ``Layouts (fwds run --layout)``)."""
    title = title.replace("`", "")
    return any(h == title or h.startswith(f"{title} (") for h in _headings(page))


def _flat(text: str) -> str:
    """Text with its line breaks (and a comment's leading ``#``) joined, for wrapped names."""
    return re.sub(r"\s*\n\s*(?:#\s*)?", " ", text)


def _broken(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8", errors="replace")
    flat = _flat(text)
    found = []
    if path.suffix == ".md":
        for target in MARKDOWN_LINK.findall(text):
            if re.match(r"[a-z]+:", target):
                continue  # a URL
            file_part, _, anchor = target.partition("#")
            linked = (path.parent / file_part).resolve() if file_part else path
            if not linked.exists():
                found.append(f"link {target}: no such file")
            elif anchor and linked.suffix == ".md" and anchor not in map(_slug,
                                                                         _headings(linked)):
                found.append(f"link {target}: no heading with anchor #{anchor}")
    for page, title in SECTION.findall(flat):
        where = ROOT / page
        if where.exists() and not _names_section(where, title):
            found.append(f'{page}, "{title}": no such section')
    for named in REPOSITORY_PATH.findall(text):
        named = named.rstrip(".,:;)")
        if any(c in named for c in "*<>{}$") or named.endswith("/"):
            continue  # a pattern or a placeholder, not a path
        if named.count("/") == 1 and "." not in named.rpartition("/")[2]:
            continue  # a word pair such as src/href, not a path
        if not (ROOT / named).exists():
            found.append(f"{named}: no such file")
    for page in TOP_LEVEL_PAGE.findall(text):
        if not (ROOT / page).exists():
            found.append(f"{page}: not in the repository")
    return found


@pytest.mark.parametrize("path", _tracked(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_document_a_file_names_is_in_the_repository(path: Path) -> None:
    assert _broken(path) == []


def test_the_check_sees_a_missing_page_a_missing_section_and_a_dead_link(
        tmp_path: Path) -> None:
    page = tmp_path / "probe.md"
    page.write_text('See NOWHERE.md, docs/math.md, "No such heading", [x](nowhere.md), '
                    "[y](../../work/main/docs/math.md#no-anchor), docs/nothing.md and "
                    '[z](https://example.org/x.md) beside docs/math.md, "Notation".\n')
    assert len(_broken(page)) == 5
