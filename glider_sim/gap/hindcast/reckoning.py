"""Dead reckoning over each dive, between the GPS fixes before and after it: the position residuals'
basis and the per-dive current."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.stats import median_abs_deviation

from glider_sim.engine import dynamics as dyn
from glider_sim.gap.data import Measured
from glider_sim.gap.hindcast.inputs import ModelSpec, filled
from glider_sim.gap.hindcast.kernel import NOUT, O_DCHI, O_MODE, O_UH, Context, Run

DIVE_DEPTH_M = 3.0         # fixes with a dive deeper than this between them bracket a dive


DR_FRACTION = 0.05         # dead-reckoning resolution of the hindcast: 5 % of the distance flown (speed)


POSITION_REF_M = 10.0      # position residuals are expressed at this common uncertainty


@dataclass
class PositionBasis:
    """What the position channel needs from a full run, per dive: the last GPS fix before it and the first
    after it (as glider operators estimate the depth-averaged current), the through-water displacement
    D = ∫ u_h (cos, sin)(ψ_measured + Δχ) dt (north, east) with the modelled horizontal speed u_h and drift
    angle Δχ and the measured heading, the time free T and ∫depth dt Z (both excluding seabed rest). The
    current and the compass bias act analytically: Δ = Rot(−b)·D + c·T + s·Z, because a uniform current
    does not change the water-relative motion (Fossen 2011 §10.3) and a compass bias only rotates the
    measured heading."""
    pairs: np.ndarray              # (k, 2) fix indices
    D: np.ndarray                  # (k, 2)
    T: np.ndarray                  # (k,)
    Z: np.ndarray                  # (k,)
    gps: np.ndarray                # (k, 2) measured displacement north, east
    rows: np.ndarray               # data row of the later fix
    gps_sigma: float = 5.0         # GPS noise per axis, m (robust second differences of the fixes)

    @classmethod
    def empty(cls) -> "PositionBasis":
        return cls(np.zeros((0, 2), int), np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros((0, 2)),
                   np.zeros(0, int))

    def rotated(self, spec: ModelSpec) -> np.ndarray:
        """D with the heading corrected for the compass bias b: ψ_true = ψ_read − b rotates D by −b."""
        b = math.radians(spec.compass_bias_deg)
        c, s = math.cos(b), math.sin(b)
        return np.column_stack([c * self.D[:, 0] + s * self.D[:, 1], -s * self.D[:, 0] + c * self.D[:, 1]])

    def predict(self, spec: ModelSpec) -> np.ndarray:
        ce, cn, se, sn = spec.current_en
        d = self.rotated(spec)
        return np.column_stack([d[:, 0] + cn * self.T + sn * self.Z, d[:, 1] + ce * self.T + se * self.Z])

    def sigma(self) -> np.ndarray:
        """1σ per component of each dive's displacement: σ² = 2σ_gps² + (DR_FRACTION·distance)²."""
        return np.sqrt(2.0 * self.gps_sigma ** 2 + (DR_FRACTION * np.hypot(self.D[:, 0], self.D[:, 1])) ** 2)

    def compass_sd_deg(self) -> float:
        """Standard error of a compass bias fitted beside a uniform current: a bias b turns each dive's
        through-water displacement, ∂Δ/∂b = (D_e, −D_n), and the current's columns are T; when every
        dive flies the same D/T (one track, one speed) a current takes the bias up exactly. inf with
        fewer than two dives."""
        if len(self.T) < 2:
            return math.inf
        w = 1.0 / self.sigma()
        A = np.zeros((2 * len(self.T), 3))
        A[0::2, 0], A[0::2, 1] = w * self.D[:, 1], w * self.T          # north rows: bias, current north
        A[1::2, 0], A[1::2, 2] = -w * self.D[:, 0], w * self.T         # east rows: bias, current east
        info = A.T @ A
        if np.linalg.matrix_rank(info) < 3:
            return math.inf
        return math.degrees(math.sqrt(np.linalg.inv(info)[0, 0]))


def dive_pairs(m: Measured, depth: np.ndarray) -> list[tuple[int, int]]:
    """(last fix before, first fix after) each dive, a stretch of rows deeper than DIVE_DEPTH_M: the
    fixes glider operators difference for the depth-averaged current."""
    if len(m.fix_t) < 2:
        return []
    under = np.nan_to_num(depth, nan=0.0) > DIVE_DEPTH_M
    edges = np.flatnonzero(np.diff(np.concatenate([[0], under.astype(int), [0]])))
    last_before: dict[int, int] = {}           # first fix after a stretch -> last fix before it
    for i0, i1 in zip(edges[::2], edges[1::2] - 1):
        a = int(np.searchsorted(m.fix_t, m.t[i0], side="right")) - 1
        b = int(np.searchsorted(m.fix_t, m.t[i1], side="left"))
        if a >= 0 and b < len(m.fix_t):
            # stretches with no fix between them (yo tops above DIVE_DEPTH_M, or a fix logged late
            # after the dive began) are one dive, from its last fix before the final descent
            last_before[b] = max(a, last_before.get(b, a))
    return sorted((a, b) for b, a in last_before.items())


def position_basis(ctx: Context, full: Run) -> PositionBasis:
    m = ctx.m
    pairs = dive_pairs(m, ctx.depth_ref)
    if not pairs:                                   # (dives the model did not fly through are left out)
        return PositionBasis.empty()
    n = len(m.t)
    out = np.full((n, NOUT), np.nan)
    out[full.rows] = full.out                       # the last run row of each data row (windows share ends)
    psi = np.radians(filled(m.col("heading_deg"))) + out[:, O_DCHI]
    uh = out[:, O_UH]
    free = (out[:, O_MODE] != dyn.RESTING).astype(float)
    series = np.column_stack([uh * np.cos(psi), uh * np.sin(psi), free, free * ctx.depth_ref])
    good = np.all(np.isfinite(series), axis=1)
    cum = cumulative_trapezoid(np.nan_to_num(series), m.t, axis=0, initial=0.0)
    bad = np.cumsum(~good)
    keep, D, T, Z, G, R = [], [], [], [], [], []
    for a, b in pairs:
        ta, tb = m.fix_t[a], m.fix_t[b]
        ia, ib = np.searchsorted(m.t, ta), min(np.searchsorted(m.t, tb), n - 1)
        if ia >= n or bad[ib] - bad[max(ia - 1, 0)] > 0:
            continue                                # the model did not fly all of this dive
        d = np.array([np.interp(tb, m.t, cum[:, k]) - np.interp(ta, m.t, cum[:, k]) for k in range(4)])
        keep.append((a, b))
        D.append(d[0:2])
        T.append(d[2])
        Z.append(d[3])
        G.append((m.fix_north[b] - m.fix_north[a], m.fix_east[b] - m.fix_east[a]))
        R.append(ib)
    if not keep:
        return PositionBasis.empty()
    gps_sigma = 5.0
    if len(m.fix_north) > 10:
        d2 = np.concatenate([np.diff(m.fix_north, 2), np.diff(m.fix_east, 2)])
        gps_sigma = max(float(median_abs_deviation(d2, scale="normal")) / math.sqrt(6.0), 2.0)
    return PositionBasis(np.array(keep), np.array(D), np.array(T), np.array(Z), np.array(G), np.array(R),
                         gps_sigma)


def dive_currents(ctx: Context, basis: PositionBasis, spec: ModelSpec) -> list[dict]:
    """The depth-averaged current of each dive, c = (GPS displacement − Rot(−b)·D)/T, with its 1σ per
    component (sigma()/T), beside the logger's own estimate where the files carry one (Slocum m_water_vx/vy:
    the first value logged after the dive's closing fix, within 10 min)."""
    m = ctx.m
    rows = []
    d, sigma = basis.rotated(spec), basis.sigma()
    for k, (a, b) in enumerate(basis.pairs):
        c = (basis.gps[k] - d[k]) / basis.T[k]
        sig = sigma[k] / basis.T[k]
        row = {"dive": k + 1, "t_start_s": float(m.fix_t[a]), "t_end_s": float(m.fix_t[b]),
               "duration_s": float(m.fix_t[b] - m.fix_t[a]), "time_free_s": float(basis.T[k]),
               "through_water_m": float(np.hypot(*basis.D[k])), "current_east_mps": float(c[1]),
               "current_north_mps": float(c[0]), "sigma_east_mps": float(sig), "sigma_north_mps": float(sig)}
        for name in ("m_water_vx", "m_water_vy", "m_initial_water_vx", "m_initial_water_vy"):
            t, v = m.logged.get(name, (np.zeros(0), np.zeros(0)))
            after = (t > m.fix_t[b] - 1.0) & (t <= m.fix_t[b] + 600.0) & np.isfinite(v)
            row[name] = float(v[after][0]) if after.any() else math.nan
        rows.append(row)
    return rows
