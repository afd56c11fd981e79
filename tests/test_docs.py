"""The manual's sources: a README of one screen, and pages that state what is.

The Sphinx build itself (``sphinx-build -W``, run by CI) checks links, cross-references
and that every public name is in the API reference; these checks need no build.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))
PAGES = [p for p in PAGES if "_build" not in p.parts and "_generated" not in p.parts]


def test_the_readme_is_one_screen_and_starts_with_the_two_commands():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 120
    commands = [line for line in lines[:6] if line.startswith("python3 -m venv")]
    assert len(commands) == 2
    assert "python -m calibration demo" in commands[0] and "python -m pytest -q" in commands[1]


def test_no_page_speaks_of_sessions_issues_or_commits():
    bad = re.compile(r"\bsessions?\b|\bissue\s*#?\d+|\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b", re.I)
    found = [f"{p.relative_to(ROOT)}:{i}: {m.group(0)}" for p in PAGES
             for i, line in enumerate(p.read_text().splitlines(), 1) for m in bad.finditer(line)]
    assert not found, found


def test_every_page_is_in_a_toctree():
    docs = ROOT / "docs"
    pages = {p.relative_to(docs).with_suffix("").as_posix() for p in docs.rglob("*.md")
             if "_build" not in p.parts and "_generated" not in p.parts}
    pages |= {p.relative_to(docs).with_suffix("").as_posix() for p in (docs / "examples").glob("*.ipynb")}
    listed = {"index"}
    for page in docs.rglob("*.md"):
        text = page.read_text()
        for block in re.findall(r"```\{toctree\}(.*?)```", text, re.S):
            for entry in block.splitlines():
                entry = entry.strip()
                if not entry or entry.startswith(":"):
                    continue
                base = page.parent.relative_to(docs)
                path = entry[1:] if entry.startswith("/") else (base / entry).as_posix()
                listed.add(Path(path).as_posix().removeprefix("./"))
    assert pages <= listed, sorted(pages - listed)
