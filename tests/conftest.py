"""Shared fixtures: short scenarios on the real paper network and on tiny test lines."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
PAPER_NET = ROOT / "networks" / "paper" / "paper.net.xml"


def build_atp_line(folder: Path) -> Path:
    """A 45 km line for protection tests: 70 m/s, 40 m/s over km 20-24, 70 m/s (built with netconvert)."""
    from sumo_rail.network.build import build_network

    (folder / "atp.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="20000" y="0"/>'
        '<node id="c" x="24000" y="0"/><node id="d" x="45000" y="0"/></nodes>')
    (folder / "atp.edg.xml").write_text(
        '<edges><edge id="ab" from="a" to="b" speed="70" allow="rail_fast"/>'
        '<edge id="bc" from="b" to="c" speed="40" allow="rail_fast"/>'
        '<edge id="cd" from="c" to="d" speed="70" allow="rail_fast"/></edges>')
    return build_network(folder)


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
