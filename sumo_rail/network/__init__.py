"""SUMO line networks: build from plain XML sources, query limits and gradients."""

from sumo_rail.network.line import Line, read_line
from sumo_rail.network.build import build_network

__all__ = ["Line", "read_line", "build_network"]
