"""Benchmark: deriving nps-auv2 completely (target <= 5 s on the 2-core machine).

Run on demand:  .venv/bin/python tests/benchmarks/bench_derive.py
"""

from __future__ import annotations

import statistics
import time


def derive_all(name: str = "nps-auv2") -> None:
    from auvrac.core.vehicle import load_vehicle
    from auvrac.derive.model import body_model, earth_model
    from auvrac.derive.regressor import regressor

    vehicle = load_vehicle(name)
    earth_model(body_model(vehicle, "plant"))
    regressor(earth_model(body_model(vehicle, "controller")), vehicle.controller.adapted)


def main() -> None:
    import sympy  # noqa: F401  (import cost is not derivation)

    times = []
    for _ in range(5):
        from sympy.core.cache import clear_cache
        clear_cache()
        t = time.perf_counter()
        derive_all()
        times.append(time.perf_counter() - t)
    print(f"derive nps-auv2 (plant + controller + regressor): median {statistics.median(times):.3f} s, "
          f"max {max(times):.3f} s over {len(times)} runs (cache cleared each run)")


if __name__ == "__main__":
    main()
