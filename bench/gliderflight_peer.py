"""Peer benchmark: gliderflight's DynamicGliderModel on a synthetic Slocum yo.

gliderflight (L. Merckelbach) is a *post-processing* flight model: given a
recorded glider time series (time, pressure, pitch, buoyancy change, density)
it integrates the dynamic force balance (RK45 via scipy.solve_ivp, split over
time intervals in a ProcessPoolExecutor, one per CPU) to get the through-water
speed, angle of attack and vertical water velocity.  We time only
``DynamicGliderModel.solve`` on a 4 h dataset and express it as a real-time
factor (simulated seconds per wall-clock second).

gliderflight input conventions (gliderflight 1.2.x, see GliderModel):
  time             s, strictly increasing
  pressure         bar (m_water_pressure), converted internally with *1e5
  pitch            rad, positive nose up (dive => negative)
  buoyancy_change  cc (m_de_oil_vol), converted internally with *1e-6
  density          kg m^-3, in situ
  Vg in m^3, mg in kg; w is positive upward.

Run:  python bench/gliderflight_peer.py [--duration 14400] [--dt 1.0]
Needs requirements-bench.txt (gliderflight) installed.
"""
import argparse
import json
import time

import numpy as np

RHO0 = 1025.0          # kg m^-3, constant water density used for the dataset
G = 9.81               # m s^-2 (gliderflight's GliderModel.G)
MAX_DEPTH = 200.0      # m, yo between the surface and this depth
VERTICAL_SPEED = 0.2   # m s^-1, nominal |dz/dt| on dive and climb
PITCH_DEG = 25.0       # |pitch| on dive (nose down) and climb (nose up)
BUOYANCY_CC = 200.0    # |buoyancy change| from neutral, cc
MASS_KG = 60.0         # glider mass
EPSILON = 5e-10        # hull compressibility, Pa^-1 (gliderflight default)
PITCH_TAU_S = 15.0     # timescale of the pitch flip at an inflection
PUMP_TAU_S = 30.0      # timescale of the buoyancy pump at an inflection


def _smooth_dive_sign(t, half_period, tau):
    """+1 while diving, -1 while climbing, tanh-smoothed around each switch."""
    tc = np.mod(t, 2.0 * half_period)
    diving = tc < half_period
    # distance (s) to the nearest switch (surface at tc=0/2T, bottom at tc=T)
    d = np.minimum(np.minimum(tc, np.abs(half_period - tc)), 2.0 * half_period - tc)
    return np.where(diving, 1.0, -1.0) * np.tanh(d / tau)


def make_yo_dataset(duration_s=14400.0, dt=1.0):
    """Synthetic Slocum yo record in gliderflight's input units."""
    n = int(round(duration_s / dt)) + 1
    t = np.arange(n, dtype=float) * dt
    # Slocum science timestamps are never perfectly regular.  The jitter also
    # matters to gliderflight 1.2.1: it splits the record into one interval per
    # CPU with both ends inclusive, and a sample landing exactly on a split
    # point is returned twice (solve then fails on a shape mismatch).
    rng = np.random.default_rng(20240601)
    t[1:-1] += rng.uniform(-0.1, 0.1, n - 2) * dt
    half_period = MAX_DEPTH / VERTICAL_SPEED          # 1000 s dive, 1000 s climb

    dive_depth = _smooth_dive_sign(t, half_period, PITCH_TAU_S)
    # depth (m, positive down) from the smoothed +/-0.2 m/s depth rate
    dzdt = VERTICAL_SPEED * dive_depth
    depth = np.concatenate(([0.0], np.cumsum(0.5 * (dzdt[1:] + dzdt[:-1]) * np.diff(t))))
    depth = np.clip(depth, 0.0, None)

    pressure_bar = depth * RHO0 * G / 1e5              # same conversion gliderflight inverts
    pitch = -np.deg2rad(PITCH_DEG) * dive_depth        # nose down while diving
    buoyancy_cc = -BUOYANCY_CC * _smooth_dive_sign(t, half_period, PUMP_TAU_S)
    density = np.full_like(t, RHO0)
    return dict(time=t, pressure=pressure_bar, pitch=pitch,
                buoyancy_change=buoyancy_cc, density=density)


def _neutral_hull_volume():
    """Vg (m^3) that makes the glider neutral at mid depth with zero pump volume."""
    p_mid = 0.5 * MAX_DEPTH * RHO0 * G                 # Pa
    return MASS_KG / RHO0 / (1.0 - EPSILON * p_mid)


def make_model(dt=1.0, gliderflight=None):
    if gliderflight is None:
        import gliderflight
    model = gliderflight.DynamicGliderModel(dt=dt, rho0=RHO0, k1=0.2, k2=0.92)
    # Typical Slocum G2 shallow values; aw and Cd1 are left to gliderflight's
    # parameterisations (from AR=7, Omega=43 deg, eOsborne, Cd1_hull defaults).
    model.define(mg=MASS_KG, Vg=_neutral_hull_volume(), Cd0=0.15,
                 S=0.1, ah=3.8, epsilon=EPSILON)
    missing = model.undefined_parameters()
    if missing:
        raise RuntimeError(f"gliderflight parameters left undefined: {missing}")
    return model


def measure_gliderflight_rtf(duration_s: float = 14400.0, dt: float = 1.0) -> dict:
    """Best-of-3 wall time of DynamicGliderModel.solve over a `duration_s` yo record."""
    import gliderflight

    dataset = make_yo_dataset(duration_s, dt)
    best = float("inf")
    for _ in range(3):
        model = make_model(dt, gliderflight)
        data = {k: v.copy() for k, v in dataset.items()}   # solve() adds 'dhdt' in place
        t0 = time.perf_counter()
        result = model.solve(data)
        seconds = time.perf_counter() - t0
        if result.U.shape != dataset["time"].shape or not np.all(np.isfinite(result.U)):
            raise RuntimeError("gliderflight solve produced non-finite speeds")
        best = min(best, seconds)
    return {
        "gliderflight_rtf_glide_4h": duration_s / best,
        "gliderflight_seconds_4h": best,
        "gliderflight_version": getattr(gliderflight, "__version__", None)
        or _dist_version("gliderflight"),
    }


def _dist_version(name):
    from importlib.metadata import version
    return version(name)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=14400.0, help="record length, s")
    ap.add_argument("--dt", type=float, default=1.0, help="sample interval, s")
    args = ap.parse_args()
    print(json.dumps(measure_gliderflight_rtf(args.duration, args.dt)))
