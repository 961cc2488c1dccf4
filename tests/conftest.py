"""Shared fixtures: short scenarios on the real paper network and on tiny test lines."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
PAPER_NET = ROOT / "networks" / "paper" / "paper.net.xml"


def write_scenario(folder: Path, body: str, name: str = "s.yaml") -> Path:
    p = folder / name
    p.write_text(textwrap.dedent(body))
    return p


@pytest.fixture
def short_paper(tmp_path: Path) -> Path:
    """The paper scenario cut to 60 s (same network, trains, topology and disturbance)."""
    text = PAPER.read_text().replace("duration: 4400", "duration: 60")
    text = text.replace("../networks/", f"{ROOT}/networks/").replace("../controllers/", f"{ROOT}/controllers/")
    p = tmp_path / "paper_short.yaml"
    p.write_text(text)
    return p
