"""Flight-model figures: the pitch-driven 2-DOF models (glider_sim.gap.flight_model) on a real 3 h Slocum
segment (comet 2019 222-02-154), beside gliderflight's own models solved on the same rows in the same run.

  flight_model_trim_s_real_3h        estimate_trim (pitch fit and steady vertical-velocity balance)
  flight_model_dynamic_solve_s_real_3h   one integration of our dynamic model
  flight_model_dynamic_products_s_real_3h  flight_products(model="dynamic"): trim + calibration + products
  gliderflight_steady_solve_s_real_3h, gliderflight_dynamic_solve_s_real_3h   the peer's one solve each
Best of three. Run: python bench/flight_model_bench.py
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from gap_bench import _shared  # noqa: E402

from glider_sim.engine.vehicle import config_path, load_vehicle  # noqa: E402
from glider_sim.gap import flight_model as fm  # noqa: E402
from glider_sim.gap.data import load_measured  # noqa: E402

COMET = _shared() / "data" / "slocum" / "comet2019" / "dbd" / "comet-2019-222-02-154.dbd"


def _best(fun, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fun()
        best = min(best, time.perf_counter() - t0)
    return round(best, 3)


def measure_flight_model() -> dict:
    if not COMET.exists():
        return {"flight_model_note": f"{COMET} not found"}
    import gliderflight
    vehicle = load_vehicle(config_path("vehicles/slocum_g2_shallow.yaml"))
    m = load_measured(COMET, vehicle)
    d = fm.flight_data(m, vehicle)
    p = fm.FlightParams.of(vehicle)
    data = dict(time=d.t, pressure=d.pressure / 1e5, pitch=d.pitch, buoyancy_change=d.pumped * 1e6,
                density=d.rho, dhdt=d.dhdt)

    def gf(kind):
        model = (gliderflight.SteadyStateGliderModel(rho0=1024.0) if kind == "steady" else
                 gliderflight.DynamicGliderModel(rho0=1024.0, k1=p.added_surge / p.mass,
                                                 k2=p.added_heave / p.mass, max_CPUs=1))
        model.define(mg=p.mass, Vg=p.volume, Cd0=p.K_D0 / (0.5 * 1024.0 * 0.1), epsilon=p.epsilon)
        model.solve({k: v.copy() for k, v in data.items()})
    return {
        "flight_model_rows_real_3h": len(m.t),
        "flight_model_trim_s_real_3h": _best(lambda: fm.estimate_trim(m, vehicle)),
        "flight_model_steady_solve_s_real_3h": _best(lambda: fm.steady_w(d, p)),
        "flight_model_dynamic_solve_s_real_3h": _best(lambda: fm.dynamic_glide(d, p)),
        "flight_model_dynamic_products_s_real_3h": _best(lambda: fm.flight_products(m, vehicle), 1),
        "gliderflight_steady_solve_s_real_3h": _best(lambda: gf("steady")),
        "gliderflight_dynamic_solve_s_real_3h": _best(lambda: gf("dynamic")),
    }


if __name__ == "__main__":
    print(json.dumps(measure_flight_model(), indent=2))
