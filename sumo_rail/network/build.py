"""Build a line network from its plain XML sources with netconvert.

A network folder holds ``<name>.nod.xml`` and ``<name>.edg.xml`` (plain XML a
user edits by hand or in netedit) and the built ``<name>.net.xml`` that
scenarios point to. The build options live here, in one place, so a rebuilt
network is identical to the committed one.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from sumo_rail.errors import ScenarioError, SumoError

#: netconvert options every line network is built with. No internal junction
#: lanes: line position is then the plain sum of edge lengths.
NETCONVERT_OPTIONS = (
    "--no-internal-links", "true",
    "--no-turnarounds", "true",
    "--offset.disable-normalization", "true",
    "--output.street-names", "false",
)


def sumo_binary(name: str) -> str:
    """Path of a SUMO executable (``sumo``, ``netconvert``…) from the pinned ``eclipse-sumo``."""
    try:
        import sumo  # the eclipse-sumo wheel

        candidate = Path(sumo.SUMO_HOME) / "bin" / name
        if candidate.is_file():
            return str(candidate)
    except ImportError:
        pass
    found = shutil.which(name)
    if found is None:
        raise SumoError(f"cannot find the SUMO program {name!r}: install eclipse-sumo (pip install eclipse-sumo)")
    return found


def network_sources(folder: Path) -> tuple[Path, Path, Path]:
    """The ``(nodes, edges, net)`` paths of a network folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError(f"network folder not found: {folder}")
    nods = sorted(folder.glob("*.nod.xml"))
    if len(nods) != 1:
        raise ScenarioError(f"{folder} must hold exactly one *.nod.xml (found {len(nods)})")
    stem = nods[0].name[: -len(".nod.xml")]
    edg = folder / f"{stem}.edg.xml"
    if not edg.is_file():
        raise ScenarioError(f"{folder} has {nods[0].name} but no {edg.name}")
    return nods[0], edg, folder / f"{stem}.net.xml"


def build_network(folder: str | Path, output: str | Path | None = None) -> Path:
    """Run netconvert on a network folder; write the ``.net.xml`` atomically.

    Returns the path written.
    """
    nod, edg, net = network_sources(Path(folder))
    target = Path(output) if output is not None else net
    fd, tmp = tempfile.mkstemp(suffix=".net.xml", dir=target.parent)
    os.close(fd)
    try:
        cmd = [sumo_binary("netconvert"), "--node-files", str(nod), "--edge-files", str(edg),
               "--output-file", tmp, *NETCONVERT_OPTIONS, "--no-warnings", "false"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            msg = (proc.stderr or proc.stdout).strip().splitlines()
            raise ScenarioError(f"netconvert failed on {folder}: {msg[-1] if msg else 'no message'}")
        # netconvert stamps the absolute input paths into the file header;
        # keep the committed file independent of where it was built.
        text = Path(tmp).read_text()
        text = text.replace(str(nod), nod.name).replace(str(edg), edg.name).replace(tmp, target.name)
        Path(tmp).write_text(text)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target
