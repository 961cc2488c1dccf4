"""The bare libsumo loop sumo-rail is measured against (``benchmarks/bench.py``).

N trains on the network's line; every step one position read, one speed read
and one speed write per train, then one SUMO step: what any co-simulation
must at least do. Prints the microseconds per step.

    python benchmarks/floor.py NET.net.xml [--trains 5] [--steps 44000] [--spacing 10000]

``bench.py`` uses the team's reference loop beside the checkout when it is
there (``--floor`` names another); this one measures the same thing.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("net", type=Path)
    ap.add_argument("--trains", type=int, default=5)
    ap.add_argument("--steps", type=int, default=44000)
    ap.add_argument("--spacing", type=float, default=10000.0, help="[m] between train fronts")
    ap.add_argument("--step-length", type=float, default=0.1)
    ap.add_argument("--vmax", type=float, default=70.0, help="[m/s] speed the trains accelerate to")
    a = ap.parse_args()

    import libsumo

    from sumo_rail.network.line import read_line

    line = read_line(a.net)
    folder = Path(tempfile.mkdtemp(prefix="sumo-rail-floor-"))
    routes = folder / "floor.rou.xml"
    first = float(line.lengths[0])
    vehicles = "".join(
        f'<vehicle id="v{i}" type="t" route="r" depart="0" departSpeed="0" '
        f'departPos="{min(250.0 + (a.trains - 1 - i) * a.spacing, first - 1.0):.1f}"/>' for i in range(a.trains))
    routes.write_text(f'<routes><vType id="t" vClass="rail_fast" length="200" maxSpeed="120" sigma="0"/>'
                      f'<route id="r" edges="{" ".join(line.edges)}"/>{vehicles}</routes>')
    libsumo.start(["sumo", "-n", str(a.net), "-r", str(routes), "--step-length", str(a.step_length),
                   "--no-step-log", "--no-warnings", "--railsignal-moving-block", "--collision.action", "warn",
                   "--time-to-teleport", "-1", "--xml-validation", "never"])
    ids = [f"v{i}" for i in range(a.trains)]
    libsumo.simulationStep()
    for v in ids:
        libsumo.vehicle.setSpeedMode(v, 0)
    t0 = time.perf_counter()
    for _ in range(a.steps):
        for v in ids:
            libsumo.vehicle.getDistance(v)
            s = libsumo.vehicle.getSpeed(v)
            libsumo.vehicle.setSpeed(v, min(a.vmax, s + 0.016))
        libsumo.simulationStep()
    elapsed = time.perf_counter() - t0
    libsumo.close()
    print(f"floor_us_per_step {elapsed / a.steps * 1e6:.2f} trains {a.trains} steps {a.steps}")


if __name__ == "__main__":
    main()
