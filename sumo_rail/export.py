"""Write one run's outputs into a (staging) folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import yaml

if TYPE_CHECKING:
    from sumo_rail.results import Result


def resolved_config(result: "Result", source: str) -> dict:
    """The effective configuration of a run: scenario, controller and versions."""
    import sumo_rail

    cfg = result.scenario.to_yaml_dict()
    cfg["controller"] = result.controller
    cfg["controller_resolved"] = {"label": result.controller, "source": source,
                                  "params": result.controller_params}
    cfg["versions"] = {"sumo_rail": sumo_rail.__version__, "sumo": _sumo_version()}
    return cfg


def _sumo_version() -> str:
    try:
        from importlib.metadata import version

        return version("eclipse-sumo")
    except Exception:
        return "unknown"


def write_run(result: "Result", folder: Path, *, source: str = "", figures: bool = True) -> list[Path]:
    """timeseries.parquet, summary.csv, scenario.resolved.yaml and figures/ into ``folder``."""
    from sumo_rail import plotting

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    df = result.to_pandas()
    p = folder / "timeseries.parquet"
    df.to_parquet(p, index=False)
    written.append(p)
    p = folder / "summary.csv"
    result.metrics().to_csv(p, index=False, float_format="%.6g")
    written.append(p)
    p = folder / "scenario.resolved.yaml"
    p.write_text(yaml.safe_dump(resolved_config(result, source), sort_keys=False, allow_unicode=True))
    written.append(p)
    if figures:
        written += plotting.run_figures(result, folder / "figures")
    return written
