"""CHANGELOG.md moves with the version: its newest entry is step_framework.__version__."""

from __future__ import annotations

import re
from pathlib import Path

from step_framework import __version__

ROOT = Path(__file__).resolve().parents[1]


def test_the_newest_changelog_entry_is_this_version():
    headings = re.findall(r"^## (\d+\.\d+\.\d+)\b", (ROOT / "CHANGELOG.md").read_text(encoding="utf-8"), flags=re.M)
    assert headings and headings[0] == __version__, f"CHANGELOG.md's newest entry {headings[:1]} != {__version__}"

