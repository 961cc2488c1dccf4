"""A single railway line read from a SUMO ``.net.xml``.

The line is the ordered chain of normal edges a train runs over. Position
along the line ("line km") is the distance from the start of the first edge:
``x = offset[edge] + lane_position``. Internal junction lanes are not part of
the line (networks are built with ``--no-internal-links``), so offsets are
plain cumulative edge lengths.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sumo_rail.errors import ScenarioError


@dataclass(frozen=True)
class Line:
    """Ordered edges of a line with their geometry and limits.

    Attributes
    ----------
    edges : tuple of str
        Edge ids in running order.
    lengths : ndarray
        Edge lengths [m] (lane 0).
    speeds : ndarray
        Edge speed limits [m/s] as built in the network.
    gradients : ndarray
        Mean gradient per edge [‰] from the lane shape's elevation
        (positive uphill); 0 for a flat network.
    """

    edges: tuple[str, ...]
    lengths: np.ndarray
    speeds: np.ndarray
    gradients: np.ndarray
    offsets: np.ndarray = field(init=False)
    index: dict[str, int] = field(init=False)

    def __post_init__(self) -> None:
        offsets = np.concatenate(([0.0], np.cumsum(self.lengths)[:-1]))
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "index", {e: i for i, e in enumerate(self.edges)})

    @property
    def length(self) -> float:
        """Total line length [m]."""
        return float(self.offsets[-1] + self.lengths[-1])

    @property
    def is_flat(self) -> bool:
        return not np.any(self.gradients)

    def edge_index(self, x: np.ndarray) -> np.ndarray:
        """Index of the edge holding each line position ``x`` [m]."""
        idx = np.searchsorted(self.offsets, x, side="right") - 1
        return np.clip(idx, 0, len(self.edges) - 1)

    def gradient_at(self, x: np.ndarray) -> np.ndarray:
        """Gradient [‰ = N/kN of line resistance] under positions ``x``."""
        return self.gradients[self.edge_index(x)]

    def limit_over(self, x_front: np.ndarray, length: float, speeds: np.ndarray | None = None) -> np.ndarray:
        """Most restrictive edge limit [m/s] under a train spanning ``[x - length, x]``.

        Railway practice: a train may accelerate past the end of a restriction
        only once its rear has cleared it.
        """
        speeds = self.speeds if speeds is None else speeds
        x_front = np.asarray(x_front, dtype=float)
        i_front = self.edge_index(x_front)
        i_rear = self.edge_index(x_front - length)
        out = np.minimum(speeds[i_front], speeds[i_rear])
        # Edges shorter than the train between rear and front: take their limit too.
        wide = np.flatnonzero(i_front - i_rear > 1)
        if wide.size:
            flat, lo, hi = out.reshape(-1), i_rear.reshape(-1), i_front.reshape(-1)
            for k in wide.tolist():
                flat[k] = speeds[lo[k] : hi[k] + 1].min()
            out = flat.reshape(out.shape)
        return out

    def edge_offset(self, edge: str) -> float:
        try:
            return float(self.offsets[self.index[edge]])
        except KeyError:
            raise ScenarioError(f"edge {edge!r} is not on the line ({self.edges[0]} … {self.edges[-1]})") from None


def _shape_z(shape: str) -> tuple[float, float]:
    pts = [p.split(",") for p in shape.split()]
    z0 = float(pts[0][2]) if len(pts[0]) > 2 else 0.0
    z1 = float(pts[-1][2]) if len(pts[-1]) > 2 else 0.0
    return z0, z1


def read_line(net_file: str | Path, route: list[str] | None = None) -> Line:
    """Read the line from a SUMO network.

    Parameters
    ----------
    net_file : path
        A ``.net.xml`` built by netconvert.
    route : list of str, optional
        Edge ids in running order. Default: the network must be a single
        unbranched chain, which is then followed from its only source.

    Raises
    ------
    ScenarioError
        Unreadable network, unknown route edge, disconnected route, or a
        branching network without an explicit route.
    """
    path = Path(net_file)
    if not path.is_file():
        raise ScenarioError(f"network file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ScenarioError(f"cannot read network {path}: {exc}") from None
    if root.tag != "net":
        raise ScenarioError(f"{path} is not a SUMO network (root element <{root.tag}>)")

    info: dict[str, tuple[str, str, float, float, float]] = {}
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        lane = edge.find("lane")
        if lane is None:
            continue
        try:
            length = float(lane.get("length"))
            speed = float(lane.get("speed"))
            z0, z1 = _shape_z(lane.get("shape", "0,0"))
        except (TypeError, ValueError, IndexError):
            raise ScenarioError(f"network {path}: edge {edge.get('id')!r} has a lane without a numeric "
                                "length, speed or shape") from None
        grad = 1000.0 * (z1 - z0) / length if length > 0 else 0.0
        info[edge.get("id")] = (edge.get("from"), edge.get("to"), length, speed, grad)
    if not info:
        raise ScenarioError(f"network {path} has no edges")

    if route is None:
        route = _single_chain(info, path)
    else:
        for a, b in zip(route, route[1:]):
            if a not in info or b not in info:
                break
            if info[a][1] != info[b][0]:
                raise ScenarioError(f"route edges {a!r} and {b!r} are not connected in {path}")
    missing = [e for e in route if e not in info]
    if missing:
        raise ScenarioError(f"route edge {missing[0]!r} is not in the network {path}")

    return Line(
        edges=tuple(route),
        lengths=np.array([info[e][2] for e in route]),
        speeds=np.array([info[e][3] for e in route]),
        gradients=np.array([info[e][4] for e in route]),
    )


def _single_chain(info: dict, path: Path) -> list[str]:
    out_of: dict[str, list[str]] = {}
    into: set[str] = set()
    for eid, (frm, to, *_rest) in info.items():
        out_of.setdefault(frm, []).append(eid)
        into.add(to)
    if any(len(v) > 1 for v in out_of.values()):
        raise ScenarioError(f"network {path} branches: give the line's edges as 'route' in the scenario")
    sources = [n for n in out_of if n not in into]
    if len(sources) != 1:
        raise ScenarioError(f"network {path} is not a single line: give the line's edges as 'route'")
    chain, node = [], sources[0]
    while node in out_of:
        eid = out_of[node][0]
        chain.append(eid)
        node = info[eid][1]
        if len(chain) > len(info):
            raise ScenarioError(f"network {path} contains a loop: give the line's edges as 'route'")
    return chain
