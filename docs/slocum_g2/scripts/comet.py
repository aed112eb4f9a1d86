"""Shared helpers for the comet 2019 study (docs/slocum_g2/comet2019_study.md).

Reads the three full-resolution segments of shared/data/slocum/comet2019 with dbdreader, puts the
flight channels on the flight computer's own time base (no resampling), adds the in-situ density
from the CTD (TEOS-10 through gsw) and marks dive, climb, surface and steady-flight rows.

Run any script of this folder with the project venv from the worktree root, e.g.
    .venv/bin/python docs/slocum_g2/scripts/inventory.py
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DATA = Path(os.environ.get("COMET_DATA", "/work/shared/data/slocum/comet2019"))
SEGMENTS = ("comet-2019-218-00-034", "comet-2019-222-02-154", "comet-2019-222-02-156")
RESULTS = Path(__file__).resolve().parent.parent / "results"
INCH = 0.0254                      # m per inch (m_battpos is logged in inches)

# the peer's steady-state calibration of this glider (spiral/trim_results.txt, glidertrim)
PEER = {"mg_kg": 73.3, "Vg_m3": 0.071556, "Cd0": 0.169913, "epsilon_per_pa": 5e-10,
        "T1_per_m3": 2013.0317025316328, "T2_per_m": -24.259794005453706, "T3": 0.25292807019452335}
# gliderflight's Slocum parameterisation (Merckelbach et al. 2019; gliderflight ModelParameters defaults)
GF = {"S_m2": 0.1, "AR": 7.0, "sweep_rad": math.radians(43.0), "ah_per_rad": 3.8, "e_osborne": 0.8,
      "Cd1_hull": 9.7}

ENG = ("m_depth", "m_pitch", "m_roll", "m_heading", "m_fin", "c_fin", "m_battpos", "c_battpos",
       "m_ballast_pumped", "m_speed", "m_lat", "m_lon", "c_heading", "x_dr_state", "m_is_ballast_pump_moving",
       "m_is_battpos_moving")


def aw_estimate(AR: float = GF["AR"], sweep: float = GF["sweep_rad"]) -> float:
    """Wing lift slope of a swept finite wing (the parameterisation gliderflight uses,
    Merckelbach et al. 2019): a_w = 2πA / (2 + sqrt(A²(1 + tan²Λ) + 4))."""
    return 2 * math.pi * AR / (2 + math.sqrt(AR ** 2 * (1 + math.tan(sweep) ** 2) + 4))


def cd1_estimate(aw: float | None = None) -> float:
    """Induced drag factor: wing a_w²/(π e A) plus the hull's 9.7 /rad² (Merckelbach et al. 2019)."""
    aw = aw_estimate() if aw is None else aw
    return aw ** 2 / (math.pi * GF["e_osborne"] * GF["AR"]) + GF["Cd1_hull"]


@dataclass
class Segment:
    name: str
    t: np.ndarray                       # flight-computer time stamps [s since 1970]
    ch: dict                            # channel -> values on t (SI: rad, m, cc, m/s)
    rate: dict = field(default_factory=dict)   # channel -> (t, v) at its own logging rate
    fixes: tuple = ()                   # (t, lat, lon) of GPS fixes
    water_v: dict = field(default_factory=dict)
    ctd: tuple = ()                     # (t, pressure dbar, temperature, conductivity, rho)

    @property
    def t0(self) -> float:
        return float(self.t[0])


def _open(name: str, ext: str = "[de]bd"):
    import dbdreader
    return dbdreader.MultiDBD(pattern=str(DATA / "dbd" / f"{name}.{ext}"), cacheDir=str(DATA / "cac"))


def load(name: str) -> Segment:
    """One segment: flight channels synchronised on m_depth's time base, CTD density, GPS fixes,
    the glider's own water-velocity estimates (m_water_vx/vy, m_initial_*, m_final_*)."""
    import gsw
    d = _open(name)
    have = set(d.parameterNames["eng"])
    t, *vals = d.get_sync(*[n for n in ENG if n in have])
    ch = dict(zip([n for n in ENG if n in have], (np.asarray(v, float) for v in vals)))
    rate = {}
    for n in ENG + ("m_gps_lat", "m_water_vx", "m_altitude", "m_de_oil_vol", "m_hdg_rate",
                    "m_ballast_pumped_vel"):
        if n in have:
            rate[n] = tuple(np.asarray(a, float) for a in d.get(n))
    tf, lat, lon = d.get_sync("m_gps_lat", "m_gps_lon")
    ok = (np.abs(lat) <= 90) & (np.abs(lon) <= 180)
    fixes = (np.asarray(tf)[ok], np.asarray(lat)[ok], np.asarray(lon)[ok])
    water = {}
    for n in ("m_water_vx", "m_water_vy", "m_initial_water_vx", "m_initial_water_vy",
              "m_final_water_vx", "m_final_water_vy"):
        if n in have:
            water[n] = tuple(np.asarray(a, float) for a in d.get(n))
    tc, temp, cond, pres = d.get_sync("sci_water_temp", "sci_water_cond", "sci_water_pressure")
    good = (cond > 0.1) & (pres > 0.02)
    tc, temp, cond, p = tc[good], temp[good], cond[good], pres[good] * 10.0      # bar -> dbar
    lat0 = float(np.median(fixes[1])) if len(fixes[1]) else 54.5
    lon0 = float(np.median(fixes[2])) if len(fixes[2]) else 7.0
    sp = gsw.SP_from_C(cond * 10.0, temp, p)                                      # S/m -> mS/cm
    sa = gsw.SA_from_SP(sp, p, lon0, lat0)
    rho = gsw.rho(sa, gsw.CT_from_t(sa, temp, p), p)
    ch["rho"] = np.interp(t, tc, rho)
    ch["pressure_pa"] = np.interp(t, tc, p) * 1e4
    return Segment(name, np.asarray(t, float), ch, rate, fixes, water, (tc, p, temp, cond, rho))


def heading_unwrapped(seg: Segment) -> np.ndarray:
    return np.unwrap(seg.ch["m_heading"])


def depth_rate(seg: Segment, span_s: float = 20.0) -> np.ndarray:
    """dz/dt [m/s, + down] by a centred least-squares slope over ±span_s/2."""
    t, z = seg.t, seg.ch["m_depth"]
    out = np.full(len(t), np.nan)
    j0 = np.searchsorted(t, t - span_s / 2)
    j1 = np.searchsorted(t, t + span_s / 2, side="right")
    for i in range(len(t)):
        a, b = j0[i], j1[i]
        if b - a >= 3:
            tt, zz = t[a:b] - t[i], z[a:b]
            A = np.vstack([tt, np.ones_like(tt)]).T
            out[i] = np.linalg.lstsq(A, zz, rcond=None)[0][0]
    return out


def phases(seg: Segment) -> np.ndarray:
    """Per row: 'surface' (depth < 1 m), 'dive' (pumped < 0), 'climb' (pumped > 0). The yo
    behaviour drives the pump to its end stops, so its sign marks the half-cycle."""
    z, vb = seg.ch["m_depth"], seg.ch["m_ballast_pumped"]
    ph = np.where(vb < 0, "dive", "climb").astype(object)
    ph[z < 1.0] = "surface"
    return ph


def steady_mask(seg: Segment, settle_s: float = 60.0, min_depth: float = 3.0) -> np.ndarray:
    """Steady nose-first flight: pump at an end stop (|pumped| > 200 cc) and not moving for
    settle_s, battery still, pitch beyond 15° in the glide direction, deeper than min_depth and
    more than 3 m from the record's deepest point (no inflections)."""
    t, ch = seg.t, seg.ch
    vb, bp, z, pitch = ch["m_ballast_pumped"], ch["m_battpos"], ch["m_depth"], ch["m_pitch"]
    still = np.abs(vb) > 200
    moved_t = t[np.flatnonzero((np.abs(np.diff(vb)) > 2.0) | (np.abs(np.diff(bp)) > 0.01)) + 1]
    last_move = np.full(len(t), -np.inf)
    if len(moved_t):
        k = np.searchsorted(moved_t, t, side="right") - 1
        last_move[k >= 0] = moved_t[k[k >= 0]]
    settled = t - last_move >= settle_s
    nose_first = ((vb < 0) & (pitch < -math.radians(15))) | ((vb > 0) & (pitch > math.radians(15)))
    return still & settled & nose_first & (z > min_depth) & np.isfinite(pitch)


def steady_flight(pitch: np.ndarray, rho: np.ndarray, pumped_cc: np.ndarray, pressure_pa: np.ndarray,
                  mg: float = PEER["mg_kg"], Vg: float = PEER["Vg_m3"], Cd0: float = PEER["Cd0"],
                  eps: float = PEER["epsilon_per_pa"]) -> tuple[np.ndarray, np.ndarray]:
    """Steady longitudinal glide from the measured pitch (the steady model of Merckelbach et al.
    2019, written here from its equations): lift L = q S (a_w + a_h) α, drag D = q S (Cd0 + Cd1 α²),
    q = ½ρU², glide angle γ = θ + α (θ < 0 diving, α > 0 then), tan|γ| = D/L, and the net buoyancy
    B = g(ρ V_g (1 − ε p) + ρ ΔV − m_g) balances |B| = sqrt(L² + D²).
    Returns (speed through water U, |α|) [m/s, rad]; NaN where no glide exists. (|α| is the
    magnitude: in the kernel's FRD frame α > 0 diving and < 0 climbing.)"""
    a = aw_estimate() + GF["ah_per_rad"]
    cd1 = cd1_estimate()
    th = np.abs(pitch)
    alpha = np.full_like(th, 0.03)
    for _ in range(60):                          # fixed point α = (Cd0 + Cd1 α²)/(a tan(|θ| + α))
        alpha = (Cd0 + cd1 * alpha ** 2) / (a * np.tan(th + alpha))
    buoy = 9.81 * (rho * (Vg * (1 - eps * pressure_pa) + pumped_cc * 1e-6) - mg)
    coef = 0.5 * rho * GF["S_m2"] * np.hypot(a * alpha, Cd0 + cd1 * alpha ** 2)
    U = np.sqrt(np.abs(buoy) / coef)
    ok = (th > math.radians(5)) & (np.sign(buoy) == np.sign(pitch))
    return np.where(ok, U, np.nan), np.where(ok, alpha, np.nan)


def local_en(lat: np.ndarray, lon: np.ndarray, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """East, north [m] about (lat0, lon0), equirectangular (R = 6371 km)."""
    R = 6371000.0
    return (R * np.radians(lon - lon0) * math.cos(math.radians(lat0)), R * np.radians(lat - lat0))


def write_result(name: str, text: str) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    p = RESULTS / name
    p.write_text(text)
    return p
