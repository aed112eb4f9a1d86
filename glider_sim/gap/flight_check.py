"""Does the calibrated model fly? The check the workflow makes before it names any effect.

A model whose hindcast misses the measured depth rate or pitch by more than the data's noise allows is not
a model with a missing effect: its trim, the water density or its priors are wrong, and an effect fitted on
top of it would absorb that error. The check compares, on the steady flight rows of the full calibrated
hindcast,
- the depth-rate misfit (measured minus modelled depth rate: the vertical water velocity, Merckelbach et al.
  2010 §2, w_water = w_measured − w_glider) with FLY_FACTOR × the larger of W_RESOLUTION and the measured
  depth rate's own noise,
- the pitch misfit with PITCH_FACTOR × the pitch channel's gap floor (noise floor and input-history spread,
  glider_sim.gap.search.with_spread). The pitch factor is larger: a 6-DOF pitch a few floors off is a
  model gap the effect search is for (a sensor bias, a moment), while a pitch tens of floors off means the
  trim is wrong and nothing fitted on top can be trusted (docs/deployment_calibration.md: chosen on
  comet 222-02-154, sebastian with the last deployment's trim priors and a 1 % heavy G2).
"""
from __future__ import annotations

import math

import numpy as np

from glider_sim.gap import hindcast as hc
from glider_sim.gap.search import RESOLUTION

FLY_FACTOR = 3.0          # a depth-rate misfit beyond 3 noise levels is not noise
PITCH_FACTOR = 8.0        # a pitch misfit beyond 8 gap floors: the model does not fly (see above)
W_RESOLUTION = 0.01       # m/s: vertical water velocity a flight model cannot know (internal waves, eddies),
#                           of order 1 cm/s RMS in glider records (Merckelbach et al. 2010, §4)
RATE_SPAN_S = 20.0        # the measured depth rate: centred slope over this span (as glidertrim's)
PITCH_SMOOTH_DEGREE = 2   # a steady leg's pitch follows at most a quadratic in time (see pitch_noise_floor)
PITCH_MIN_ROWS = 8        # unbroken runs shorter than this give no estimate of the pitch about its fit


def measured_depth_rate(t: np.ndarray, depth: np.ndarray, span_s: float = RATE_SPAN_S) -> np.ndarray:
    """Centred slope of the depth over ±span_s/2 (NaN where either end is missing), m/s, + down."""
    dt = float(np.nanmedian(np.diff(t))) if len(t) > 1 else 1.0
    k = max(1, int(round(0.5 * span_s / dt)))
    out = np.full(len(t), np.nan)
    if len(t) > 2 * k:
        out[k:-k] = (depth[2 * k:] - depth[:-2 * k]) / (t[2 * k:] - t[:-2 * k])
    return out


def flight_rows(ctx: hc.Context, run: hc.Run) -> tuple[np.ndarray, np.ndarray]:
    """(data rows, run rows) of steady dive and climb flight below the surface zone, each data row once
    (its last output in the chained run). The phase is the measured one: a model resting on the seabed
    where the glider flew counts, with its depth rate 0."""
    phase = np.concatenate([np.full(n, p) for p, n in zip(run.windows.phase, run.windows.lengths)])
    last = {}
    for r, i in enumerate(run.rows):
        if phase[r] in ("dive", "climb"):
            last[int(i)] = r
    rows = np.array(sorted(last), int)
    runs = np.array([last[i] for i in rows], int)
    if not len(rows):
        return rows, runs
    keep = ctx.settled[rows] & (ctx.depth_ref[rows] > ctx.surf_zone)
    return rows[keep], runs[keep]


def pitch_noise_floor(ctx: hc.Context, res: hc.Residuals, resolution_deg: float) -> dict:
    """The pitch a flight model driven by the logged actuators cannot reproduce, over the rows the pitch
    RMSE is taken on (res.rows['pitch']: settled rows below the surface zone, so the surface and the
    inflection transients are out of both). On those rows the actuators are still, so the modelled pitch
    changes only through slow terms (compressibility, density, the speed's drift with depth): the
    steady-glide pitch of Graver 2005 §3.3 (eq. 3.25) is a smooth function of them. Over each unbroken run
    of compared rows of one window the measured pitch is fitted by a polynomial of PITCH_SMOOTH_DEGREE in
    time (numpy.polynomial); what is left (waves, turbulence, internal-wave heave, the sensor's noise) is
    the unmodelled high-frequency part, its RMS pooled over the runs with their fit's degrees of freedom
    taken off. The floor is that RMS and the hindcast's own resolution (glider_sim.gap.search.RESOLUTION,
    the 6-DOF's pitch error on clean synthetic data) in quadrature: {floor_deg, high_frequency_deg,
    resolution_deg, rows}."""
    if "pitch" not in res.values:
        return {"floor_deg": math.nan, "high_frequency_deg": math.nan, "resolution_deg": resolution_deg,
                "rows": 0}
    rows, win = res.rows["pitch"], res.window["pitch"]
    pitch, t = ctx.m.col("pitch_deg")[rows], ctx.m.t[rows]
    breaks = np.flatnonzero((np.diff(rows) != 1) | (np.diff(win) != 0)) + 1
    ss, dof, used = 0.0, 0, 0
    for r in np.split(np.arange(len(rows)), breaks):
        if len(r) < PITCH_MIN_ROWS:
            continue
        tt = t[r] - t[r].mean()
        fit = np.polynomial.Polynomial.fit(tt, pitch[r], PITCH_SMOOTH_DEGREE)
        ss += float(np.sum((pitch[r] - fit(tt)) ** 2))
        dof += len(r) - PITCH_SMOOTH_DEGREE - 1
        used += len(r)
    hf = math.sqrt(ss / dof) if dof > 0 else math.nan
    return {"floor_deg": math.hypot(hf, resolution_deg) if dof > 0 else math.nan, "high_frequency_deg": hf,
            "resolution_deg": resolution_deg, "rows": used}


def pitch_means(run: hc.Run, res: hc.Residuals) -> dict:
    """Mean pitch misfit (model − measured, °) on the dive and on the climb windows: a pitch offset that
    changes sign with the phase is a battery-to-pitch gain or a per-phase moment the model lacks, one of
    the same sign on both a pitch offset."""
    if "pitch" not in res.values:
        return {"dive": None, "climb": None}
    phase = np.asarray(run.windows.phase)[res.window["pitch"]]
    return {p: _mean(res.values["pitch"][phase == p]) for p in ("dive", "climb")}


def _rms(v: np.ndarray) -> float:
    v = v[np.isfinite(v)]
    return float(np.sqrt(np.mean(v ** 2))) if len(v) else math.nan


def _mean(v: np.ndarray) -> float | None:
    v = v[np.isfinite(v)]
    return float(np.mean(v)) if len(v) else None


def check(ctx: hc.Context, run: hc.Run, res: hc.Residuals, gap_floor: dict) -> dict:
    """The flight check of a full run and its residuals (see the module docstring): {flies, the misfits,
    what they are allowed, the modelled and measured speed, the vertical water velocity's mean on dives and
    climbs, and the pitch against its noise floor (pitch_noise_floor) with its mean misfit on dives and
    climbs (model − measured)}."""
    m = ctx.m
    pitch_rmse = res.rmse().get("pitch")
    rows, runs = flight_rows(ctx, run)
    w_meas = measured_depth_rate(m.t, m.col("depth_m"))
    w_model = run.out[runs, hc.O_ZDOT] if len(runs) else np.zeros(0)
    w_water = -(w_meas[rows] - w_model)          # + up, as the hindcast table's column
    depth_noise = math.sqrt(2.0) * gap_floor.get("depth", 0.0) / RATE_SPAN_S
    w_allowed = FLY_FACTOR * max(W_RESOLUTION, depth_noise)
    pitch_allowed = PITCH_FACTOR * gap_floor.get("pitch", math.nan)
    w_rmse = _rms(w_water)
    speed = run.out[runs, hc.O_SPEED] if len(runs) else np.zeros(0)
    sp_meas = m.col("speed_mps")[rows]
    diving = w_meas[rows] > 0
    out = {"depth_rate_rmse_mps": w_rmse, "depth_rate_allowed_mps": w_allowed,
           "measured_depth_rate_rms_mps": _rms(w_meas[rows]),
           "pitch_rmse_deg": pitch_rmse, "pitch_allowed_deg": pitch_allowed,
           "speed_model_mps": float(np.nanmean(speed)) if len(speed) else math.nan,
           "speed_measured_mps": float(np.nanmean(sp_meas)) if np.isfinite(sp_meas).any() else None,
           "w_water_mean_dive_mps": _mean(w_water[diving]), "w_water_mean_climb_mps": _mean(w_water[~diving]),
           "rows": int(np.isfinite(w_water).sum())}
    pf = pitch_noise_floor(ctx, res, RESOLUTION["pitch"])
    out.update({"pitch_noise_floor_deg": pf["floor_deg"],
                "pitch_high_frequency_deg": pf["high_frequency_deg"],
                "pitch_within_floor": bool(pitch_rmse is not None and pitch_rmse <= pf["floor_deg"])})
    out.update({f"pitch_mean_{p}_deg": v for p, v in pitch_means(run, res).items()})
    miss_w = not (w_rmse <= w_allowed)                  # NaN (nothing flown) is a miss
    miss_p = pitch_rmse is not None and m.has("pitch_deg") and not (pitch_rmse <= pitch_allowed)
    out["flies"] = not (miss_w or miss_p)
    out["misses"] = [c for c, miss in (("depth rate", miss_w), ("pitch", miss_p)) if miss]
    return out


def verdict(flight: dict, calibrated: bool = True) -> str:
    """The verdict of a model that does not fly, with its figures."""
    f = flight
    parts = []
    if f["pitch_rmse_deg"] is not None and math.isfinite(f["pitch_rmse_deg"]):
        parts.append(f"pitch {f['pitch_rmse_deg']:.2g}° RMS (allowed {f['pitch_allowed_deg']:.2g}°)")
    parts.append(f"depth rate {f['depth_rate_rmse_mps']:.2g} m/s RMS (allowed "
                 f"{f['depth_rate_allowed_mps']:.2g}, "
                 f"measured {f['measured_depth_rate_rms_mps']:.2g} m/s RMS)")
    speed = f"speed {f['speed_model_mps']:.2g} m/s"
    if f["speed_measured_mps"] is not None:
        speed += f" (measured {f['speed_measured_mps']:.2g})"
    parts.append(speed)
    return (f"the {'calibrated' if calibrated else 'uncalibrated'} model does not reproduce the flight: "
            + ", ".join(parts) +
            "; check trim, density and priors; no effect named")
