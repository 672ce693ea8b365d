"""What a newcomer reads: the README, the docs pages, the shipped configs and the docstrings speak
of the library, not of how its work was organized ("session 3", "issue 18", "target 2", "SPEC")."""

import re
from pathlib import Path

ROOT = Path(__file__).parent.parent
INTERNAL = re.compile(r"\b(?:[Ss]ession|[Ii]ssue|[Tt]argets?) \d+|\bSPEC\b")
READ_BY_USERS = [
    "README.md",
    "docs/**/*.md",
    "configs/**/*.yaml",
    "tuning/*.yaml",
    "erl_sb3/**/*.py",
    "rewards/**/*.py",
]


def test_the_reader_finds_internal_vocabulary():
    found = [INTERNAL.search(t) for t in ("see session 5", "Issue 18's target", "target 2 is met", "SPEC §1")]
    assert all(found)
    assert not INTERNAL.search("a spec, the session fixture, the target action, issues")


def test_no_page_config_or_docstring_uses_internal_vocabulary():
    files = [p for pattern in READ_BY_USERS for p in ROOT.glob(pattern) if "_build" not in p.parts]
    assert len(files) > 50 and ROOT / "docs" / "results.md" in files
    hits = [
        f"{p.relative_to(ROOT)}:{i}: {m[0]}"
        for p in files
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if (m := INTERNAL.search(line))
    ]
    assert hits == []
