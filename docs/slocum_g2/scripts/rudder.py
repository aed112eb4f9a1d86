"""Heading rate against the rudder (m_fin) and against roll, in steady flight, per segment.

Model (a first-order Nomoto-type response, as in glidersim's FinModel and fin_response.py):
    τ dr/dt + r = k U^n δ + c s U^n,        s = +1 diving, −1 climbing
r = heading rate from the unwrapped m_heading (centred differences), δ = m_fin [rad, + turns to
starboard per the Slocum set_heading documentation], U = speed through water from the steady flight
model with the peer's mg, Vg, Cd0 (comet.steady_flight), c s U^n = the turn the −10° roll trim causes
(it reverses between dive and climb). For a given τ the model is linear in (k, c): the response is
low-pass filtered input, fitted by least squares; τ on a grid.

Fits are per segment; each fit is then used on the other two segments ("fit on one, check on the
others"). On comet-2019-218-00-034 the rudder was held at 0.2 rad (spiral.mi, set_heading HM_FIN),
so k and c separate only through the dive/climb asymmetry: there the model is the same, with s
carrying the roll turn.

Standard errors: moving-block bootstrap (10 min blocks, 300 resamples) of the per-sample fit.

    .venv/bin/python docs/slocum_g2/scripts/rudder.py        -> results/rudder.md
"""
from __future__ import annotations

import math

import comet
import numpy as np

TAUS = (0.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0)
RNG = np.random.default_rng(20190821)


def lpf(x: np.ndarray, t: np.ndarray, tau: float) -> np.ndarray:
    """First-order lag τ ẏ + y = x, trapezoidal (the form glidersim's FinModel steps)."""
    if tau <= 0:
        return x.copy()
    y = np.empty_like(x)
    y[0] = x[0]
    for i in range(1, len(x)):
        h = t[i] - t[i - 1]
        y[i] = (y[i - 1] * (1 - h / (2 * tau)) + 0.5 * (x[i] + x[i - 1]) * h / tau) / (1 + h / (2 * tau))
    return y


def prepare(name: str) -> dict:
    s = comet.load(name)
    t = s.t
    ph = comet.phases(s)
    U, alpha = comet.steady_flight(s.ch["m_pitch"], s.ch["rho"], s.ch["m_ballast_pumped"],
                                   s.ch["pressure_pa"])
    r = np.gradient(comet.heading_unwrapped(s), t)
    ok = comet.steady_mask(s) & np.isfinite(U) & np.isfinite(r)
    sgn = np.where(ph == "dive", 1.0, np.where(ph == "climb", -1.0, 0.0))
    return {"name": name, "t": t, "r": r, "ok": ok, "fin": s.ch["m_fin"], "U": np.nan_to_num(U),
            "sgn": sgn, "roll": s.ch["m_roll"], "ph": ph, "pitch": s.ch["m_pitch"],
            "alpha": np.nan_to_num(alpha)}


def design(d: dict, tau: float, n: float = 2.0) -> np.ndarray:
    Un = d["U"] ** n
    return np.column_stack([lpf(Un * d["fin"], d["t"], tau), lpf(Un * d["sgn"], d["t"], tau)])


def fit(d: dict, tau: float, n: float = 2.0, rows: np.ndarray | None = None):
    A = design(d, tau, n)
    idx = np.flatnonzero(d["ok"]) if rows is None else rows
    x, *_ = np.linalg.lstsq(A[idx], d["r"][idx], rcond=None)
    res = d["r"][idx] - A[idx] @ x
    return x, float(np.sqrt(np.mean(res ** 2)))


def best_tau(d: dict, n: float = 2.0):
    out = [(tau, *fit(d, tau, n)) for tau in TAUS]
    return min(out, key=lambda o: o[2]), out


def bootstrap(d: dict, tau: float, n: float = 2.0, block_s: float = 600.0, reps: int = 300):
    idx = np.flatnonzero(d["ok"])
    t = d["t"][idx]
    blocks = np.floor((t - t[0]) / block_s).astype(int)
    groups = [idx[blocks == b] for b in np.unique(blocks)]
    A = design(d, tau, n)
    xs = []
    for _ in range(reps):
        pick = np.concatenate([groups[i] for i in RNG.integers(0, len(groups), len(groups))])
        xs.append(np.linalg.lstsq(A[pick], d["r"][pick], rcond=None)[0])
    return np.std(np.array(xs), axis=0)


def block_means(d: dict, model: np.ndarray, block_s: float = 120.0):
    """Means of measured and modelled r over blocks of block_s of steady rows of one phase (the
    lateral oscillation and the compass noise average out; the steady turn remains)."""
    t, ok, ph = d["t"], d["ok"], d["ph"]
    meas, mod = [], []
    i, n = 0, len(t)
    while i < n:
        if not ok[i]:
            i += 1
            continue
        j = i
        while j < n and ok[j] and ph[j] == ph[i] and t[j] - t[i] < block_s:
            j += 1
        if t[j - 1] - t[i] >= 0.75 * block_s:
            meas.append(np.mean(d["r"][i:j]))
            mod.append(np.mean(model[i:j]))
        i = j
    return np.array(meas), np.array(mod)


def predict_rms(d: dict, k: float, tau: float, c: float | None, n: float = 2.0):
    """RMS of the per-sample heading-rate residual on d with the gain k and lag τ of another segment;
    c given: fully transferred; c None: the roll-turn term refitted on d (trim differs between dives)."""
    A = design(d, tau, n)
    idx = np.flatnonzero(d["ok"])
    if c is None:
        c = float(np.linalg.lstsq(A[idx, 1:2], d["r"][idx] - k * A[idx, 0], rcond=None)[0][0])
    res = d["r"][idx] - A[idx] @ np.array([k, c])
    var = float(np.var(d["r"][idx]))
    rms = float(np.sqrt(np.mean(res ** 2)))
    bm, bp = block_means(d, A @ np.array([k, c]))
    brms = float(np.sqrt(np.mean((bm - bp) ** 2)))
    return rms, 1.0 - rms ** 2 / var, c, brms, 1.0 - brms ** 2 / float(np.var(bm)), len(bm)


def main() -> None:
    data = [prepare(n) for n in comet.SEGMENTS]
    deg = math.degrees
    L = ["# Heading rate against the rudder and roll (comet 2019)", "",
         "Generated by `docs/slocum_g2/scripts/rudder.py`. Model: τ ṙ + r = k U² δ + c s U² "
         "(r heading rate, δ = m_fin, U speed through water from the steady model with the peer's mg, "
         "Vg, Cd0; s = +1 dive, −1 climb). Steady rows only (comet.steady_mask).", "",
         "## Per segment", "",
         "| segment | steady rows | fin mean ± sd (rad), dive / climb | mean r (deg/s), dive / climb | "
         "mean U (m/s), dive / climb | roll mean (deg), dive / climb | best τ (s) | "
         "k (rad/s per m²/s² per rad) ± se | "
         "c (rad/s per m²/s²) ± se | residual RMS (deg/s) | RMS of r (deg/s) |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    fits = {}
    for d in data:
        (tau, x, rms), table = best_tau(d)
        se = bootstrap(d, tau)
        fits[d["name"]] = (tau, x, se, rms, table)
        ok = d["ok"]
        cells = []
        for what in ("fin", "r", "U", "roll"):
            vals = []
            for p in ("dive", "climb"):
                m = ok & (d["ph"] == p)
                v = d[what][m]
                if what == "fin":
                    vals.append(f"{np.mean(v):+.3f} ± {np.std(v):.3f}")
                elif what == "U":
                    vals.append(f"{np.mean(v):.3f}")
                else:
                    vals.append(f"{deg(np.mean(v)):+.2f}")
            cells.append(" / ".join(vals))
        L.append(f"| {d['name']} | {int(ok.sum())} | {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} | "
                 f"{tau:.0f} | "
                 f"{x[0]:.3f} ± {se[0]:.3f} | {x[1]:.4f} ± {se[1]:.4f} | {deg(rms):.3f} | "
                 f"{deg(float(np.std(d['r'][ok]))):.3f} |")
    L += ["", "Residual RMS against τ (deg/s), k at each τ:", "",
          "| segment | " + " | ".join(f"τ={tau:.0f} s" for tau in TAUS) + " |",
          "|---|" + "---|" * len(TAUS)]
    for name, (tau, x, se, rms, table) in fits.items():
        L.append(f"| {name} | " + " | ".join(f"{deg(o[2]):.3f} (k {o[1][0]:.2f})" for o in table) + " |")
    L += ["", "## Fit on one segment, check on the others", "",
          "Gain k and lag τ from the row's segment. 'refit c': the roll-turn term c refitted on the target "
          "(the trim differs from dive to dive); 'all transferred': k, τ and c from the fit segment. "
          "Skill = 1 − RMS²/var(r).", "",
          "Per sample (4.5 s rows) and on 120 s block means of steady rows of one phase.", "",
          "| fit on | check on | RMS refit c (deg/s) | skill refit c | RMS all transferred | "
          "skill all transferred | "
          "RMS own fit | 120 s blocks: RMS refit c (deg/s) | skill | blocks |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for src in data:
        tau, x, se, rms, _ = fits[src["name"]]
        for dst in data:
            if dst is src:
                continue
            r1, s1, _, b1, bs1, nb = predict_rms(dst, x[0], tau, None)
            r2, s2, *_ = predict_rms(dst, x[0], tau, x[1])
            L.append(f"| {src['name']} | {dst['name']} | {deg(r1):.3f} | {s1:.2f} | {deg(r2):.3f} | "
                     f"{s2:.2f} | "
                     f"{deg(fits[dst['name']][3]):.3f} | {deg(b1):.3f} | {bs1:.2f} | {nb} |")
    L += ["", "Own fit on 120 s block means:", "",
          "| segment | blocks | RMS of block r (deg/s) | RMS residual (deg/s) | skill |",
          "|---|---|---|---|---|"]
    for d in data:
        tau, x, se, rms, _ = fits[d["name"]]
        bm, bp = block_means(d, design(d, tau) @ x)
        L.append(f"| {d['name']} | {len(bm)} | {deg(float(np.sqrt(np.mean(bm ** 2)))):.3f} | "
                 f"{deg(float(np.sqrt(np.mean((bm - bp) ** 2)))):.3f} | "
                 f"{1 - np.mean((bm - bp) ** 2) / np.var(bm):.2f} |")
    L += ["", "## The fin that holds a heading", "",
          "With both terms ∝ U², the steady fin for r = 0 is δ_hold = −s·c/k, whatever the speed. "
          "Predicted from each fit, against the mean m_fin of the heading-controlled segments "
          "(their mean r is within "
          "0.13 deg/s of 0):", "",
          "| fit on | δ_hold dive / climb (rad) | measured 154 dive / climb | measured 156 dive / climb |",
          "|---|---|---|---|"]
    meas = {}
    for d in data[1:]:
        meas[d["name"]] = " / ".join(f"{np.mean(d['fin'][d['ok'] & (d['ph'] == p)]):+.3f}"
                                     for p in ("dive", "climb"))
    for name, (tau, x, se, rms, _) in fits.items():
        # propagated se of c/k from the bootstrap se (independent errors assumed)
        rel = math.hypot(se[0] / x[0], se[1] / x[1])
        h = x[1] / x[0]
        L.append(f"| {name} | {-h:+.3f} / {h:+.3f} (± {abs(h) * rel:.3f}) | {meas[data[1]['name']]} | "
                 f"{meas[data[2]['name']]} |")
    L += ["", "## Speed dependence", "",
          "Same model with U^n instead of U² (n = 0: turn rate independent of speed, as the kernel's "
          "V²-scaled yaw damping implies; n = 1: physical damping ∝ U r; n = 2: glidersim's FinModel). "
          "Residual RMS "
          "(deg/s) at each segment's best τ:", "", "| segment | n = 0 | n = 1 | n = 2 |", "|---|---|---|---|"]
    for d in data:
        row = []
        for n in (0.0, 1.0, 2.0):
            (tau, x, rms), _ = best_tau(d, n)
            row.append(f"{deg(rms):.4f} (k {x[0]:.3g})")
        L.append(f"| {d['name']} | " + " | ".join(row) + " |")
    L += ["", "## Roll", "",
          "Within each phase: correlation of the roll deviation from its phase mean with the heading-rate "
          "residual of the segment's own fit (does roll explain turning beyond the fin?), and the slope of "
          "roll on the fin (does the rudder roll the glider?).", "",
          "| segment | phase | roll sd (deg) | corr(roll dev, r residual) | d roll / d fin (deg/rad) ± se |",
          "|---|---|---|---|---|"]
    for d in data:
        tau, x, se, rms, _ = fits[d["name"]]
        res = d["r"] - design(d, tau) @ x
        for p in ("dive", "climb"):
            m = d["ok"] & (d["ph"] == p)
            roll = d["roll"][m] - np.mean(d["roll"][m])
            fin = d["fin"][m] - np.mean(d["fin"][m])
            cc = float(np.corrcoef(roll, res[m])[0, 1])
            if np.std(fin) > 1e-3:
                A = np.column_stack([fin, np.ones_like(fin)])
                b, rr, *_ = np.linalg.lstsq(A, roll, rcond=None)
                resid = roll - A @ b
                # slope stderr with an effective sample size from the lag-1 autocorrelation of the residual
                rho1 = float(np.corrcoef(resid[1:], resid[:-1])[0, 1])
                neff = len(fin) * (1 - rho1) / (1 + rho1)
                se_ols = math.sqrt(np.sum(resid ** 2) / (len(fin) - 2) / np.sum(fin ** 2))
                slope = f"{deg(b[0]):+.2f} ± {deg(se_ols * math.sqrt(len(fin) / max(neff, 1.0))):.2f}"
            else:
                slope = "fin held constant"
            L.append(f"| {d['name']} | {p} | {deg(float(np.std(roll))):.2f} | {cc:+.2f} | {slope} |")
    # the spiral of 034: turn radius
    d = data[0]
    L += ["", "## The rudder-held spiral (comet-2019-218-00-034, δ = 0.2 rad)", "",
          "| phase | mean r (deg/s) | mean horizontal speed (m/s) | radius (m) | r/U² (rad/s per m²/s²) |",
          "|---|---|---|---|---|"]
    for p in ("dive", "climb"):
        m = d["ok"] & (d["ph"] == p)
        r = float(np.mean(d["r"][m]))
        # γ = |θ| + |α|
        uh = float(np.mean(d["U"][m] * np.cos(np.abs(d["pitch"][m]) + d["alpha"][m])))
        L.append(f"| {p} | {deg(r):.3f} | {uh:.3f} | {uh / abs(r):.1f} | "
                 f"{np.mean(d['r'][m] / d['U'][m] ** 2):.4f} |")
    text = "\n".join(L) + "\n"
    p = comet.write_result("rudder.md", text)
    print(text)
    print(f"wrote {p}")


if __name__ == "__main__":
    main()
