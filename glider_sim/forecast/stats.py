"""Surfacing statistics of an ensemble: per surfacing, the 95 % ellipse, the bounding box and the
probability of being inside the watch circle.

Ellipse methods (positions in metres north/east of the watch-circle centre; n members, p = 2):
- `chi2`: Gaussian with the sample mean and covariance, Mahalanobis radius² = χ²₂(level);
- `hotelling`: prediction region for one more draw from the same distribution,
  radius² = p(n−1)(n+1)/(n(n−p))·F_{p,n−p}(level) (Hotelling T², e.g. Chew 1966, JASA 61, Eq. 3.3);
- `empirical`: the ⌈level·(n+1)⌉-th smallest Mahalanobis radius² of the members themselves (the
  rank rule of conformal prediction, Vovk et al. 2005 §2.2), so no Gaussian shape is assumed.
Which one the forecast uses was chosen on tuning seeds and checked on others (docs/forecast.md).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

METHODS = ("chi2", "hotelling", "empirical")
DEFAULT_METHOD = "hotelling"


def ellipse_radius2(
    points: np.ndarray, mean: np.ndarray, cov_inv: np.ndarray, method: str, level: float
) -> float:
    """Squared Mahalanobis radius of the `level` ellipse for n points in 2-D."""
    n, p = len(points), 2
    if method == "chi2":
        return float(stats.chi2.ppf(level, p))
    if method == "hotelling":
        return float(p * (n - 1) * (n + 1) / (n * (n - p)) * stats.f.ppf(level, p, n - p))
    if method == "empirical":
        d2 = np.sort(mahalanobis2(points, mean, cov_inv))
        rank = math.ceil(level * (n + 1))
        return float(d2[min(rank, n) - 1])  # fewer than 19 members at 95 %: the largest radius
    raise ValueError(f"unknown ellipse method '{method}' (known: {', '.join(METHODS)})")


def mahalanobis2(points: np.ndarray, mean: np.ndarray, cov_inv: np.ndarray) -> np.ndarray:
    d = np.atleast_2d(points) - mean
    return np.einsum("ij,jk,ik->i", d, cov_inv, d)


def ellipse(points: np.ndarray, method: str = DEFAULT_METHOD, level: float = 0.95) -> dict | None:
    """{mean, cov, radius2, semi_axes_m, angle_deg (of the major axis, clockwise from north)}; None with
    fewer than 4 points or a degenerate spread."""
    points = np.asarray(points, dtype=float)
    if len(points) < 4:
        return None
    mean = points.mean(axis=0)
    cov = np.cov(points, rowvar=False)
    eigval, eigvec = np.linalg.eigh(cov)
    if eigval[0] <= 1e-9 * max(eigval[1], 1e-12) or eigval[1] <= 1e-12:
        return None
    cov_inv = np.linalg.inv(cov)
    r2 = ellipse_radius2(points, mean, cov_inv, method, level)
    major = eigvec[:, 1]  # (north, east) direction
    return {
        "mean": mean.tolist(),
        "cov": cov.tolist(),
        "cov_inv": cov_inv.tolist(),
        "radius2": r2,
        "method": method,
        "level": level,
        "semi_axes_m": [math.sqrt(r2 * eigval[1]), math.sqrt(r2 * eigval[0])],
        "angle_deg": math.degrees(math.atan2(major[1], major[0])) % 180.0,
    }


def inside(ell: dict, north_m: float, east_m: float) -> bool:
    return (
        float(mahalanobis2(np.array([north_m, east_m]), np.array(ell["mean"]), np.array(ell["cov_inv"]))[0])
        <= ell["radius2"]
    )


def outline(ell: dict, n: int = 72) -> np.ndarray:
    """(n+1, 2) points (north, east) around the ellipse, counter-clockwise seen from above (east-north)."""
    a, b = ell["semi_axes_m"]
    ang = math.radians(ell["angle_deg"])
    major = np.array([math.cos(ang), math.sin(ang)])  # (north, east)
    minor = np.array([-major[1], major[0]])
    s = np.linspace(0.0, 2.0 * math.pi, n + 1)
    pts = np.array(ell["mean"]) + np.outer(a * np.cos(s), major) + np.outer(b * np.sin(s), minor)
    area2 = np.sum(pts[:-1, 1] * pts[1:, 0] - pts[1:, 1] * pts[:-1, 0])  # shoelace in (east, north)
    return pts if area2 > 0 else pts[::-1]


def surfacing_table(
    results: list[dict], radius_m: float, method: str = DEFAULT_METHOD, level: float = 0.95
) -> list[dict]:
    """Per surfacing k (k-th surfacing after a dive): members that reached it, P(inside the circle),
    the ellipse, the bounding box and the time spread. Truth runs are left out."""
    members = [r for r in results if not r.get("truth")]
    ks = sorted({s["k"] for r in members for s in r["surfacings"]})
    table = []
    for k in ks:
        hits = [s for r in members for s in r["surfacings"] if s["k"] == k]
        pts = np.array([[s["north_m"], s["east_m"]] for s in hits])
        t = np.array([s["t_s"] for s in hits])
        n_inside = sum(s["inside"] for s in hits)
        lat, lon = [s["lat"] for s in hits], [s["lon"] for s in hits]
        table.append(
            {
                "k": k,
                "members": len(members),
                "reached": len(hits),
                "inside": int(n_inside),
                "p_inside": n_inside / len(hits),
                "p_inside_of_all": n_inside / max(len(members), 1),
                "t_mean_s": float(t.mean()),
                "t_min_s": float(t.min()),
                "t_max_s": float(t.max()),
                "time_utc": [s["time_utc"] for s in hits],
                "mean_north_m": float(pts[:, 0].mean()),
                "mean_east_m": float(pts[:, 1].mean()),
                "mean_distance_m": float(np.hypot(pts[:, 0], pts[:, 1]).mean()),
                "bbox": {"lat_min": min(lat), "lat_max": max(lat), "lon_min": min(lon), "lon_max": max(lon)},
                "ellipse": ellipse(pts, method, level),
            }
        )
    return table


def coverage(truth: dict, table: list[dict]) -> list[tuple[int, bool]]:
    """For each surfacing of the truth run that the ensemble has an ellipse for: (k, inside it)."""
    by_k = {row["k"]: row for row in table}
    out = []
    for s in truth["surfacings"]:
        row = by_k.get(s["k"])
        if row is not None and row["ellipse"] is not None:
            out.append((s["k"], inside(row["ellipse"], s["north_m"], s["east_m"])))
    return out
