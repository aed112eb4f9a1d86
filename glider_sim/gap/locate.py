"""Step 4: where the model and the data disagree (per channel, phase and depth band, with correlations),
and the shape of a residual nothing in the library explains (sparse fit on generic terms)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from glider_sim.gap import hindcast as hc

RATE_CHANNELS = ("depth", "heading")      # these residuals integrate a rate error: analyse their rate


def residual_series(ctx: hc.Context, res: hc.Residuals, channel: str) -> tuple[np.ndarray, np.ndarray, str]:
    """(data rows, values, unit) of a channel; depth and heading as rates (per minute) so that the
    integrated window residual becomes the rate error it comes from."""
    v, rows = res.values[channel], res.rows[channel]
    keep = np.isfinite(v)                       # rows of diverged windows are left out
    v, rows = v[keep], rows[keep]
    if channel not in RATE_CHANNELS or len(v) < 3:
        return rows, v, ""
    dv = np.diff(v)
    dt = np.diff(ctx.m.t[rows])
    keep = (np.diff(rows) == 1) & (dt > 0)
    return rows[1:][keep], (dv[keep] / dt[keep]) * 60.0, "/min"


def regressors(ctx: hc.Context, rows: np.ndarray, run: hc.Run | None = None) -> dict:
    m = ctx.m
    out = {"depth": ctx.depth_ref[rows], "time": m.t[rows] - m.t[0]}
    if m.has("temperature_c"):
        out["temperature"] = m.col("temperature_c")[rows]
    if m.has("pitch_deg"):
        out["pitch"] = m.col("pitch_deg")[rows]
    if m.has("roll_deg"):
        out["roll"] = m.col("roll_deg")[rows]
    if run is not None:
        speed = np.full(len(m.t), np.nan)
        speed[run.rows] = run.out[:, 6]
        out["speed²"] = speed[rows] ** 2
    return out


def locate(ctx: hc.Context, res: hc.Residuals, run: hc.Run | None = None, bands: int = 4) -> dict:
    """Per channel: RMSE, mean, per phase, per depth band, and Pearson correlations."""
    out = {}
    depth = ctx.depth_ref
    dmax = float(np.nanmax(depth)) if len(depth) else 1.0
    edges = np.linspace(0.0, max(dmax, 1.0), bands + 1)
    for c in res.values:
        if c == "position":
            v = res.values[c]
            out[c] = {"rmse": float(np.sqrt(np.nanmean(v ** 2))), "mean_north": float(np.nanmean(v[0::2])),
                      "mean_east": float(np.nanmean(v[1::2])), "pairs": len(v) // 2}
            continue
        rows, v, unit = residual_series(ctx, res, c)
        if len(v) < 3:
            continue
        entry = {"unit": unit, "rmse": float(np.sqrt(np.mean(v ** 2))), "mean": float(np.mean(v)),
                 "by_phase": {}, "by_depth": {}, "correlation": {}}
        ph = ctx.seg.phase[rows]
        for p in ("dive", "climb", "surface"):
            k = ph == p
            if k.sum() >= 3:
                entry["by_phase"][p] = {"rmse": float(np.sqrt(np.mean(v[k] ** 2))),
                                        "mean": float(np.mean(v[k]))}
        d = depth[rows]
        for a, b in zip(edges[:-1], edges[1:]):
            k = (d >= a) & (d < b + (1e-9 if b == edges[-1] else 0.0))
            if k.sum() >= 3:
                entry["by_depth"][f"{a:.0f}-{b:.0f} m"] = {"rmse": float(np.sqrt(np.mean(v[k] ** 2))),
                                                          "mean": float(np.mean(v[k]))}
        for name, x in regressors(ctx, rows, run).items():
            ok = np.isfinite(x) & np.isfinite(v)
            if ok.sum() > 5 and np.std(x[ok]) > 0 and np.std(v[ok]) > 0:
                entry["correlation"][name] = float(np.corrcoef(x[ok], v[ok])[0, 1])
        out[c] = entry
    return out


def residual_shape(ctx: hc.Context, res: hc.Residuals, channel: str, run: hc.Run | None = None,
                   max_terms: int = 3) -> dict:
    """Sparse fit of a residual on generic terms by orthogonal matching pursuit (Pati et al. 1993):
    constant, depth, temperature, time, speed², pitch, roll, dive/climb sign, and a sinusoid in time
    at the periodogram peak. Returns the chosen terms, coefficients and the variance they explain."""
    rows, v, unit = residual_series(ctx, res, channel)
    if len(v) < 10:
        return {"channel": channel, "terms": [], "explained": 0.0}
    t = ctx.m.t[rows]
    terms = {"constant": np.ones(len(v))}
    for name, x in regressors(ctx, rows, run).items():
        if np.all(np.isfinite(x)) and np.std(x) > 0:
            terms[name] = (x - np.mean(x)) / np.std(x)
    terms["dive(+1)/climb(-1)"] = np.where(ctx.seg.phase[rows] == "dive", 1.0, -1.0)
    period = dominant_period(t, v)
    if period is not None:
        terms[f"sin(2πt/{period:.0f}s)"] = np.sin(2 * math.pi * t / period)
        terms[f"cos(2πt/{period:.0f}s)"] = np.cos(2 * math.pi * t / period)
    names = list(terms)
    X = np.column_stack([terms[n] for n in names])
    chosen, resid = [], v.copy()
    total = float(np.sum((v - 0.0) ** 2))
    coef = np.zeros(0)
    for _ in range(max_terms):
        scores = [abs(X[:, j] @ resid) / (np.linalg.norm(X[:, j]) + 1e-12) if j not in chosen else -1
                  for j in range(X.shape[1])]
        j = int(np.argmax(scores))
        chosen.append(j)
        coef, *_ = np.linalg.lstsq(X[:, chosen], v, rcond=None)
        resid = v - X[:, chosen] @ coef
        if 1.0 - np.sum(resid ** 2) / total > 0.95:
            break
    return {"channel": channel, "unit": unit, "period_s": period,
            "terms": [{"term": names[j], "coefficient": float(c)} for j, c in zip(chosen, coef)],
            "explained": float(1.0 - np.sum(resid ** 2) / total) if total > 0 else 0.0}


@njit(cache=True)
def lomb_scargle(t: np.ndarray, y: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Lomb-Scargle power (n/2)·(YC²/CC + YS²/SS) of y at the angular frequencies omega, with the time offset
    tan 2ωτ = Σ sin 2ωt / Σ cos 2ωt and the sums weighted 1/n (Lomb 1976; Scargle 1982, Eq. 10; the
    normalisation of scipy.signal.lombscargle's 'power'). The terms at ωt − τ follow from cos ωt and sin ωt
    by the angle-addition identities, so each sample costs two trigonometric evaluations per frequency
    (scipy's evaluates four, on n × len(omega) arrays)."""
    n = len(t)
    w = 1.0 / n
    eps = np.finfo(np.float64).epsneg
    power = np.empty(len(omega))
    for k in range(len(omega)):
        scc = scs = sss = syc = sys = 0.0
        for i in range(n):
            c, s = math.cos(omega[k] * t[i]), math.sin(omega[k] * t[i])
            scc += c * c
            scs += c * s
            sss += s * s
            syc += y[i] * c
            sys += y[i] * s
        cc0, cs0 = w * scc, w * scs
        tau = 0.5 * math.atan2(2.0 * cs0, cc0 - (1.0 - cc0))
        ct, st = math.cos(tau), math.sin(tau)
        yc = w * (ct * syc + st * sys)
        ys = w * (ct * sys - st * syc)
        cc = w * (ct * ct * scc + 2.0 * ct * st * scs + st * st * sss)
        ss = 1.0 - cc
        power[k] = 0.5 * n * (yc * yc / max(cc, eps) + ys * ys / max(ss, eps))
    return power


def dominant_period(t: np.ndarray, v: np.ndarray) -> float | None:
    """Period of the strongest line of the Lomb-Scargle periodogram (lomb_scargle),
    searched between 4 sample intervals and half the record."""
    span = float(t[-1] - t[0])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    if span < 20 * dt:
        return None
    periods = np.geomspace(4 * dt, span / 2, 400)
    power = lomb_scargle(np.asarray(t, float), np.asarray(v - np.mean(v), float), 2 * math.pi / periods)
    return float(periods[int(np.argmax(power))])
