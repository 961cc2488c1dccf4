"""Ordinary sliding mode control (spec §6.2), the paper's SMC baseline.

``σ = ε̇ + λ ε`` and, with the fixed nominal resistance,
``u = ŵ⁰(v) + r + [ν − λ ε̇ − k₁ σ − k₂ sgn(σ)] / (ξ (d+β))``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from sumo_rail.controllers.base import Controller, Observation, Params


class SMCParams(Params):
    lam: float = Field(0.1, gt=0)        # [1/s] sliding-surface slope λ
    k1: float = Field(0.2, ge=0)         # [1/s] proportional reaching gain
    k2: float = Field(0.02, ge=0)        # [m/s²] switching gain
    switching: Literal["sign", "sat"] = "sign"
    boundary: float = Field(0.05, gt=0)  # [m/s] boundary-layer width φ for "sat"


def switch(sigma: np.ndarray, mode: str, boundary: float) -> np.ndarray:
    """The switching function: ``sgn(σ)`` or the boundary layer ``sat(σ/φ)``."""
    if mode == "sign":
        return np.sign(sigma)
    return np.clip(sigma / boundary, -1.0, 1.0)


class SMC(Controller):
    """Sliding mode control on the neighbourhood error with fixed nominal resistance."""

    name = "smc"
    Params = SMCParams

    def reset(self) -> None:
        self._sigma = np.zeros(self.ctx.n)

    def _law(self, obs: Observation) -> np.ndarray:
        p = self.params
        sigma = obs.eps_dot + p.lam * obs.eps
        self._sigma = sigma
        fb = -p.lam * obs.eps_dot - p.k1 * sigma - p.k2 * switch(sigma, p.switching, p.boundary)
        return self.feedforward(obs) + fb / self.xi_gain

    def state(self) -> dict[str, np.ndarray]:
        return {"sigma": self._sigma}
