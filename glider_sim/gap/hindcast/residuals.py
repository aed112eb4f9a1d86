"""Residuals of a run against the data, per channel, in reading space."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from glider_sim.engine.frames import wrap_180, wrap_360
from glider_sim.gap.hindcast.inputs import ModelSpec
from glider_sim.gap.hindcast.kernel import Context, Run
from glider_sim.gap.hindcast.reckoning import POSITION_REF_M, PositionBasis

DYNAMIC_CHANNELS = ("depth", "pitch", "roll", "heading", "speed")


@dataclass
class Residuals:
    """Per-channel residual vectors (model − measured) with the data row of each entry."""
    values: dict = field(default_factory=dict)     # channel -> np.ndarray
    rows: dict = field(default_factory=dict)       # channel -> data rows (position: row of the later fix)
    model: dict = field(default_factory=dict)      # channel -> model values (reading space) for plots
    window: dict = field(default_factory=dict)     # channel -> index of the window each entry comes from

    def rmse(self) -> dict:
        """RMS per channel over the rows the model reached (diverged windows are counted apart)."""
        return {c: float(np.sqrt(np.nanmean(v ** 2))) for c, v in self.values.items() if np.isfinite(v).any()}

    def diverged_fraction(self) -> float:
        n = sum(len(v) for c, v in self.values.items() if c != "position")
        bad = sum(int(np.sum(~np.isfinite(v))) for c, v in self.values.items() if c != "position")
        return bad / n if n else 0.0


def residuals(ctx: Context, run: Run, spec: ModelSpec, burn_in_s: float = 0.0,
              position: PositionBasis | None = None) -> Residuals:
    """Model-minus-measured residuals of a run (see the module docstring for the channels)."""
    m = ctx.m
    parts = {c: ([], [], [], []) for c in ("depth", "pitch", "roll", "heading", "speed", "surface_depth")}

    def add(channel, ok, residual, model, rows, window, centre=False, angle=False):
        """Keep the rows `ok` of a window's residual; if `centre` (a change since an arbitrary start), less
        the mean of each unbroken run of kept rows: what an unsettled stretch between two runs (an actuator
        move faster than the logging resolves) did to the integral does not carry over."""
        r = residual[ok]
        values, row_list, models, windows = parts[channel]
        if angle and len(r):
            r = np.degrees(np.unwrap(np.radians(r)))   # a turn error through ±180° is not a 360° jump
        if centre and len(r):
            run = np.concatenate([[0], np.cumsum(np.diff(rows[ok]) > 1)])
            r = r - (np.bincount(run, r) / np.bincount(run))[run]
        values.append(r)
        row_list.append(rows[ok])
        models.append(model[ok])
        windows.append(np.full(int(ok.sum()), window))

    burn = int(round(burn_in_s / m.dt))
    surface_settle = max(burn, int(round(30.0 / m.dt)))     # heave settles after the depth re-set
    depth, heading = m.col("depth_m"), m.col("heading_deg")
    measured = {c: m.col(c + "_deg") for c in ("pitch", "roll")}      # (once: a missing column is made anew)
    speed = m.col("speed_mps")
    for w, sl in enumerate(run.window_slices()):
        phase = run.windows.phase[w]
        if phase == "rest" or (phase == "surface" and ctx.longitudinal):
            continue                    # the steady longitudinal model has no floating state
        n = len(run.rows[sl])
        if n <= burn + 1:
            continue                    # nothing left after the burn-in
        k0 = min(surface_settle if phase == "surface" else burn, n - 1)
        rows, o = run.rows[sl][k0:], run.out[sl][k0:]   # a diverged window keeps its rows, as NaN (penalised)
        if phase == "surface":
            floating = o[:, 2] + spec.depth_offset_m
            add("surface_depth", np.isfinite(depth[rows]), floating - depth[rows], floating, rows, w)
            continue
        steady = ctx.settled[rows] & (ctx.depth_ref[rows] > ctx.surf_zone)
        d_model = o[:, 2] - o[0, 2]
        d_meas = depth[rows] - ctx.depth_ref[rows[0]]
        ok = np.isfinite(d_meas) & steady
        ok[0] = False
        add("depth", ok, d_model - d_meas, ctx.depth_ref[rows[0]] + d_model, rows, w, centre=True)
        for c, col, bias in (("pitch", 4, spec.pitch_bias_deg), ("roll", 3, 0.0)):
            model = np.degrees(o[:, col]) + bias
            v = measured[c][rows]
            add(c, np.isfinite(v) & steady, model - v, model, rows, w)
        h_model = np.degrees(o[:, 5] - o[0, 5])
        hm = heading[rows]
        if np.isfinite(hm[0]):
            dh = wrap_180(hm - hm[0])
            ok = np.isfinite(dh) & steady
            ok[0] = False
            add("heading", ok, wrap_180(h_model - dh), wrap_360(hm[0] + h_model), rows, w, centre=True,
                angle=True)
        sp = speed[rows]
        ok = np.isfinite(sp) & steady
        if ok.any():
            add("speed", ok, o[:, 6] - sp, o[:, 6], rows, w)
    res = Residuals()
    for c, (v, r, mod, win) in parts.items():
        if v and sum(len(a) for a in v):
            res.values[c] = np.concatenate(v)
            res.rows[c] = np.concatenate(r)
            res.model[c] = np.concatenate(mod)
            res.window[c] = np.concatenate(win)
    if position is not None and len(position.pairs):
        pred = position.predict(spec)
        # each dive scaled to a common POSITION_REF_M uncertainty (PositionBasis.sigma)
        scale = POSITION_REF_M / position.sigma()
        res.values["position"] = ((pred - position.gps) * scale[:, None]).ravel()
        res.rows["position"] = np.repeat(position.rows, 2)
        res.model["position"] = pred.ravel()
    return res
