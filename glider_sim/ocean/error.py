"""The forecast's current error: a Gaussian random field correlated in space and time, added to the
current field of each ensemble member, and its size from the depth-averaged currents of past dives.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from glider_sim.config import ConfigError

DIVE_EAST_COLUMNS = ("current_east_mps", "water_vx_mps", "m_water_vx")  # m_water_vx: Slocum's own estimate
DIVE_NORTH_COLUMNS = ("current_north_mps", "water_vy_mps", "m_water_vy")


@dataclass(frozen=True)
class CurrentErrorModel:
    """Size and correlation scales of the error; uniform with depth (an error of the depth-averaged
    current, the part a glider's dead reckoning integrates)."""

    std_north_mps: float
    std_east_mps: float
    length_m: float
    time_s: float
    modes: int = 64

    def realise(self, rng: np.random.Generator) -> "CurrentError":
        return CurrentError(self, rng)


class CurrentError:
    """One realisation: random Fourier features (Rahimi & Recht 2007, NIPS; the spectral method of
    Shinozuka & Deodatis 1991, Appl. Mech. Rev. 44(4) Eq. 46): δ = σ √(2/M) Σ cos(k·x + ω t + φ) with
    k ~ N(0, I/L²), ω ~ N(0, 1/T²), φ ~ U(0, 2π), whose covariance is σ² exp(−r²/2L² − τ²/2T²)."""

    def __init__(self, model: CurrentErrorModel, rng: np.random.Generator):
        m = model.modes
        self.model = model
        self.k = rng.normal(0.0, 1.0 / model.length_m, size=(2, m, 2))  # (component, mode, north/east)
        self.w = rng.normal(0.0, 1.0 / model.time_s, size=(2, m))
        self.phase = rng.uniform(0.0, 2.0 * math.pi, size=(2, m))
        self.amp = math.sqrt(2.0 / m) * np.array([model.std_north_mps, model.std_east_mps])

    def at(self, north_m: float, east_m: float, t_s: float) -> tuple[float, float]:
        """(north, east) error in m/s at a point of the map frame and a sim time."""
        arg = self.k[..., 0] * north_m + self.k[..., 1] * east_m + self.w * t_s + self.phase
        d = self.amp * np.cos(arg).sum(axis=1)
        return float(d[0]), float(d[1])


def std_from_dives(path: str | Path, last: int = 10) -> tuple[float, float]:
    """Sample standard deviations (north, east) of the depth-averaged currents of the last `last` dives,
    from a CSV with columns current_east_mps and current_north_mps (or Slocum's m_water_vx, m_water_vy)."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))]
    except OSError as exc:
        raise ConfigError(path, "<file>", f"cannot read the dive currents: {exc.strerror}") from None
    if not rows:
        raise ConfigError(path, "<file>", "has no dive rows")
    east_col = next((c for c in DIVE_EAST_COLUMNS if c in rows[0]), None)
    north_col = next((c for c in DIVE_NORTH_COLUMNS if c in rows[0]), None)
    if east_col is None or north_col is None:
        raise ConfigError(
            path,
            "<columns>",
            f"needs {DIVE_EAST_COLUMNS[0]} and {DIVE_NORTH_COLUMNS[0]} "
            f"(or {', '.join(DIVE_EAST_COLUMNS[1:] + DIVE_NORTH_COLUMNS[1:])}); has {', '.join(rows[0])}",
        )

    def number(text: str) -> float:
        try:
            return float(text)
        except (TypeError, ValueError):
            return math.nan

    pairs = np.array([(number(r[north_col]), number(r[east_col])) for r in rows])
    pairs = pairs[np.all(np.isfinite(pairs), axis=1)][-last:]
    if len(pairs) < 3:
        raise ConfigError(
            path, east_col, f"needs at least 3 dives with both currents to give a spread, got {len(pairs)}"
        )
    std = pairs.std(axis=0, ddof=1)
    return float(std[0]), float(std[1])
