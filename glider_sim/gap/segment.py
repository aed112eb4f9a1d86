"""Step 1b: split a record into surface, dive, climb and seabed-rest segments.

Phase per row from the smoothed depth rate (60 s running mean of the depth gradient): surface
above `surface_m`, rest when the depth is within 3 m of the deepest point and it barely moves,
dive when descending, climb when ascending. Runs shorter than `min_s` join their neighbour.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from glider_sim.gap.data import Measured

PHASES = ("surface", "dive", "climb", "rest")


@dataclass
class Segment:
    phase: str
    i0: int          # first row
    i1: int          # one past the last row

    def duration(self, m: Measured) -> float:
        return float(m.t[self.i1 - 1] - m.t[self.i0])


@dataclass
class Segments:
    segments: list
    phase: np.ndarray          # per row

    def count(self) -> dict:
        out = {p: 0 for p in PHASES}
        for s in self.segments:
            out[s.phase] += 1
        return out


def segment(m: Measured, surface_m: float = 1.5, still_mps: float = 0.01, min_s: float = 60.0) -> Segments:
    depth = m.col("depth_m")
    idx = np.arange(len(depth))
    ok = np.isfinite(depth)
    d = np.interp(idx, idx[ok], depth[ok]) if ok.any() else np.zeros(len(depth))
    k = max(1, int(round(60.0 / m.dt)))
    rate = np.gradient(d, m.t) if len(d) > 1 else np.zeros(len(d))
    rate = np.convolve(np.pad(rate, (k // 2, k - 1 - k // 2), mode="edge"), np.ones(k) / k, mode="valid")
    deepest = float(np.max(d)) if len(d) else 0.0
    phase = np.where(rate > 0, 1, 2)                       # dive / climb
    phase[(np.abs(rate) < still_mps) & (d > deepest - 3.0) & (deepest > 2 * surface_m)] = 3
    phase[d < surface_m] = 0
    # merge short runs into the previous run
    min_rows = max(1, int(round(min_s / m.dt)))
    runs = _runs(phase)
    for _ in range(3):
        changed = False
        for j, (a, b, p) in enumerate(runs):
            if b - a < min_rows and len(runs) > 1:
                q = runs[j - 1][2] if j > 0 else runs[j + 1][2]
                phase[a:b] = q
                changed = True
        runs = _runs(phase)
        if not changed:
            break
    segs = [Segment(PHASES[p], a, b) for a, b, p in runs]
    return Segments(segs, np.array([PHASES[p] for p in phase]))


def _runs(phase: np.ndarray) -> list:
    if len(phase) == 0:
        return []
    cuts = np.flatnonzero(np.diff(phase)) + 1
    bounds = np.concatenate([[0], cuts, [len(phase)]])
    return [(int(a), int(b), int(phase[a])) for a, b in zip(bounds[:-1], bounds[1:])]
