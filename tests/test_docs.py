"""Documents cite only what the repository holds, and the Markdown links resolve.

A design document, research notes or shared reference material that lives outside the
repository cannot be read by someone who clones it: no tracked file may cite one, and
every relative link in the top-level and deploy documents must lead to a tracked file
(and, with a ``#fragment``, to a heading of it).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
THIS = Path(__file__).resolve().relative_to(ROOT).as_posix()
SKIPPED_DIRS = {".git", ".venv", "__pycache__", ".mypy_cache", ".pytest_cache", ".ruff_cache"}

# What citing a document outside the repository looks like.
OUTSIDE = re.compile(
    r"DESIGN\.md"
    r"|\bDESIGN (section |§ ?)?\d"
    r"|(?<![\w.-])(research|shared|seed)/[\w.-]"
    r"|\bresearch (section |§ ?)?\d"
    r"|\b(anchors|aesthetics)\.md"
    r"|\bthesis text\b",
    re.IGNORECASE,
)
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
LINKED_DOCS = ("README.md", "ARCHITECTURE.md", "deploy/*.md")


def tracked_files() -> list[str]:
    """The tracked files (git ls-files), or every file outside the caches without git."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=30
        ).stdout
        files = [name for name in out.decode().split("\0") if name]
        if files:
            return [name for name in files if (ROOT / name).is_file()]
    except (OSError, subprocess.SubprocessError):
        pass
    return [
        path.relative_to(ROOT).as_posix()
        for path in ROOT.rglob("*")
        if path.is_file() and not SKIPPED_DIRS & set(path.relative_to(ROOT).parts)
    ]


def text_of(name: str) -> str | None:
    data = (ROOT / name).read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode()
    except UnicodeDecodeError:
        return None


def test_no_file_cites_a_document_outside_the_repository() -> None:
    found = []
    for name in tracked_files():
        if name == THIS:
            continue
        text = text_of(name)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            match = OUTSIDE.search(line)
            if match:
                found.append(f"{name}:{number}: {match.group(0)!r} in {line.strip()!r}")
    assert not found, "citations of documents not in the repository:\n" + "\n".join(found)


def test_every_cited_markdown_file_exists() -> None:
    """A ``NAME.md`` a file mentions is a tracked Markdown file (by its name)."""
    tracked = tracked_files()
    names = {Path(name).name for name in tracked if name.endswith(".md")}
    missing = []
    for name in tracked:
        if name == THIS or name.endswith(".npz"):
            continue
        text = text_of(name)
        if text is None:
            continue
        for cited in re.findall(r"[\w./-]*\b[\w-]+\.md\b", text):
            if cited.startswith(("http", "file:", "//")) or "://" in cited:
                continue
            if Path(cited).name not in names:
                missing.append(f"{name}: {cited}")
    assert not missing, "Markdown files cited but not in the repository:\n" + "\n".join(missing)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    return {slug(m.group(1)) for m in re.finditer(r"^#{1,6} +(.+?) *#*$", text, re.M)}


def linked_docs() -> list[Path]:
    return sorted({path for pattern in LINKED_DOCS for path in ROOT.glob(pattern)})


def test_the_linked_documents_exist() -> None:
    assert (ROOT / "ARCHITECTURE.md").is_file()
    assert len(linked_docs()) >= 3


@pytest.mark.parametrize("doc", linked_docs(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(doc: Path) -> None:
    tracked = set(tracked_files())
    broken = []
    for target in LINK.findall(doc.read_text()):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto:, file: ...
            continue
        path_part, _, fragment = target.partition("#")
        dest = (doc.parent / path_part).resolve() if path_part else doc
        try:
            relative = dest.relative_to(ROOT).as_posix()
        except ValueError:
            broken.append(f"{target}: outside the repository")
            continue
        if dest.is_dir():
            if not any(name.startswith(relative + "/") for name in tracked):
                broken.append(f"{target}: no tracked file under it")
            continue
        if relative not in tracked:
            broken.append(f"{target}: not a tracked file")
            continue
        if fragment and dest.suffix == ".md" and fragment not in anchors(dest):
            broken.append(f"{target}: no heading #{fragment}")
    assert not broken, f"{doc.relative_to(ROOT)}: broken links:\n" + "\n".join(broken)
