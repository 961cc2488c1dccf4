"""Figures of a run or a comparison (paper Figs. 3–10). matplotlib is imported lazily."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

if TYPE_CHECKING:
    from sumo_rail.results import Result


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    _plt().close(fig)
    return path


def reference(result: "Result", path: Path) -> Path:
    """Fig. 3: the leader's reference speed and position."""
    plt = _plt()
    ref = result.reference
    t = ref.t
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, ref.v, color="C0", label="reference speed")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("v_r [m/s]", color="C0")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(t, ref.x / 1000, color="C1", label="reference position (train 1)")
    ax2.set_ylabel("x_r [km]", color="C1")
    ax.set_title(f"Reference: {result.scenario.reference.accel} m/s² start, "
                 f"{result.scenario.reference.decel} m/s² braking, max {ref.v.max():.0f} m/s")
    return _save(fig, path)


def disturbance(result: "Result", path: Path) -> Path:
    """Fig. 4: external disturbance per train."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, vid in enumerate(result.ids):
        ax.plot(result.t, result.series["d"][:, i], lw=0.7, label=vid)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("d [N/kN]")
    ax.set_title("External disturbance")
    ax.legend(ncol=len(result.ids), fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def vx(result: "Result", path: Path, title: str | None = None) -> Path:
    """Figs. 5–7: speed against position for every train, with a zoom on the cruise phase."""
    plt = _plt()
    s = result.series
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, vid in enumerate(result.ids):
        ax.plot(s["x"][:, i] / 1000, s["v"][:, i], lw=0.8, label=vid)
    ax.set_xlabel("x [km]")
    ax.set_ylabel("v [m/s]")
    ax.set_title(title or f"V–X curves, {result.controller}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center", ncol=len(result.ids), fontsize=8)
    cruise = result.cruise_mask()
    if cruise.any():
        k = np.nonzero(cruise)[0]
        # Zoom on the first 300 s of the first cruise phase of the leader.
        k = k[: int(300 / result.dt)]
        ins = ax.inset_axes([0.35, 0.12, 0.35, 0.38])
        vline = s["v_ref"][k[0], 0]
        for i in range(result.n):
            ins.plot(s["x"][k, 0] / 1000, s["v"][k, i], lw=0.6)
        band = max(0.5, float(np.abs(s["e_dot"][k]).max()) * 1.1)
        ins.set_ylim(vline - band, vline + band)
        ins.set_title("cruise (zoom, speeds vs train 1 position)", fontsize=7)
        ins.tick_params(labelsize=6)
        ins.grid(alpha=0.3)
    return _save(fig, path)


def position_error(result: "Result", path: Path, title: str | None = None) -> Path:
    """Figs. 8–10: position error per train, with a zoom after the start transient."""
    plt = _plt()
    s = result.series
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, vid in enumerate(result.ids):
        ax.plot(result.t, s["e"][:, i], lw=0.8, label=vid)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e = x − x_ref [m]")
    ax.set_title(title or f"Position error, {result.controller}")
    ax.grid(alpha=0.3)
    ax.legend(ncol=len(result.ids), fontsize=8)
    after = result.t >= result.scenario.metrics.transient
    if after.any():
        ins = ax.inset_axes([0.55, 0.62, 0.42, 0.33])
        k = np.nonzero(after)[0][: int(600 / result.dt)]
        for i in range(result.n):
            ins.plot(result.t[k], s["e"][k, i], lw=0.6)
        ins.set_title("after the start transient (zoom)", fontsize=7)
        ins.tick_params(labelsize=6)
        ins.grid(alpha=0.3)
    return _save(fig, path)


def speed_error(result: "Result", path: Path) -> Path:
    plt = _plt()
    s = result.series
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, vid in enumerate(result.ids):
        ax.plot(result.t, s["e_dot"][:, i], lw=0.6, label=vid)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("ė = v − v_ref [m/s]")
    ax.set_title(f"Speed error, {result.controller}")
    ax.legend(ncol=len(result.ids), fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def run_figures(result: "Result", folder: Path) -> list[Path]:
    """The figures ``sumo-rail run`` writes."""
    return [
        reference(result, folder / "fig03_reference.png"),
        disturbance(result, folder / "fig04_disturbance.png"),
        vx(result, folder / "fig05_vx.png"),
        position_error(result, folder / "fig08_position_error.png"),
        speed_error(result, folder / "speed_error.png"),
    ]


def comparison(results: Sequence["Result"], path: Path) -> Path:
    """Side by side: speed error and position error of every controller (train 5 and all trains' envelope)."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(results), figsize=(4.2 * len(results), 6), sharex=True, squeeze=False)
    ylim_v = max(float(np.abs(r.series["e_dot"][r.cruise_mask()]).max()) if r.cruise_mask().any() else 0.1
                 for r in results) * 1.1
    after = [r.t >= r.scenario.metrics.transient for r in results]
    after = [a if a.any() else np.ones_like(a) for a in after]  # run shorter than the transient
    ylim_x = max(max(float(np.abs(r.series["e"][a]).max()) for r, a in zip(results, after)) * 1.1, 1e-3)
    for col, r in enumerate(results):
        for i in range(r.n):
            axes[0, col].plot(r.t, r.series["e_dot"][:, i], lw=0.5)
            axes[1, col].plot(r.t, r.series["e"][:, i], lw=0.5)
        axes[0, col].set_title(r.controller)
        axes[0, col].set_ylim(-ylim_v, ylim_v)
        axes[1, col].set_ylim(-ylim_x, ylim_x)
        axes[1, col].set_xlabel("t [s]")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("speed error [m/s]\n(scale: cruise max)")
    axes[1, 0].set_ylabel("position error [m]\n(scale: after transient)")
    fig.suptitle("Controllers on the same scenario and seed (all trains)")
    return _save(fig, path)
