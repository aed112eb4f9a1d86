"""Step 5: the greedy search over the effect library (step 3, the calibration, is in gap.calibrate).

Every candidate is fitted with scipy.optimize.least_squares through the hindcast. Candidates are
compared with an information criterion in which each residual channel keeps its own unknown
variance (Gaussian profile likelihood, Schwarz 1978 BIC):

    IC = Σ_c n_c · ln(RSS_c / n_c) + k · ln(Σ_c n_c),

with n_c the *effective* sample size of channel c: one per hindcast window (or GPS pair), since the
model errors are correlated inside a window. An effect is named only if
  (1) ΔIC < −IC_THRESHOLD = −6 (strong evidence, Kass & Raftery 1995: 2 ln B > 6),
  (2) it removes at least EXPLAIN_MIN of the excess over the noise floor on a channel with a
      significant gap (RMS > GAP_FACTOR × floor), and
  (3) its parameters are at least DETECT_SIGMA standard errors away from zero.
A runner-up that does nearly as well (ΔIC within AMBIGUITY_IC) by changing the residuals in the same
way (cosine of the two residual changes > AMBIGUITY_COS) is observationally equivalent: both are
reported as ambiguous instead of one being named.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import median_abs_deviation

from glider_sim.engine.effects import REGISTRY, EffectSpec
from glider_sim.gap import hindcast as hc

IC_THRESHOLD = 6.0
GAP_FACTOR = 1.5
EXPLAIN_MIN = 0.5
DETECT_SIGMA = 4.0
AMBIGUITY_IC = 4.0
AMBIGUITY_COS = 0.9            # ... and their changes to the residual point the same way
IRLS_PASSES = 2
FIT_BUDGET_S = 7200.0          # simulated seconds per fit-run evaluation (window subset)

# Hindcast resolution floor per channel, measured on clean synthetic data with realistic noise
# (test_gap_hidden.py: Slocum yos at 5 s rows): below this a residual is not a model gap.
RESOLUTION = {"depth": 0.05, "pitch": 0.12, "roll": 0.15, "heading": 1.0, "speed": 0.01,
              "surface_depth": 0.03, "position": 10.0}
LONGITUDINAL_RESOLUTION = {"depth": 0.3}   # steady longitudinal model (no transients): clean synthetic data
UNITS = {"depth": "m", "pitch": "deg", "roll": "deg", "heading": "deg", "speed": "m/s",
         "surface_depth": "m", "position": "m"}


@dataclass(frozen=True)
class Candidate:
    """One searchable effect, a view of its registry entry (engine.effects): the fitted parameters with
    their scale (a typical detectable size), bounds and prior, and whether the hindcast must re-simulate
    ('dynamic') or the effect acts on the outputs only ('analytic': sensor offsets, current, compass)."""
    spec: EffectSpec

    name = property(lambda self: self.spec.name)
    params = property(lambda self: self.spec.fitted)
    kind = property(lambda self: self.spec.kind)
    discrete = property(lambda self: self.spec.discrete)
    scale = property(lambda self: tuple(self.spec.params[p].scale for p in self.params))
    lower = property(lambda self: tuple(self.spec.params[p].bounds[0] for p in self.params))
    upper = property(lambda self: tuple(self.spec.params[p].bounds[1] for p in self.params))
    magnitudes = property(lambda self: tuple(p for p in self.params if not self.spec.params[p].reference))

    def prior(self, m) -> list:
        """Where the fit starts: each parameter's prior (a measured column's name: its mean)."""
        priors = [self.spec.params[p].prior for p in self.params]
        return [float(np.nanmean(m.col(v))) if isinstance(v, str) else v for v in priors]

    def effects(self, x) -> dict:
        return {self.name: {**self.spec.defaults, **{p: float(v) for p, v in zip(self.params, x)}}}


CANDIDATES = [Candidate(spec) for spec in REGISTRY.values()]
CANDIDATE = {c.name: c for c in CANDIDATES}

def progress(iterable, desc: str, total: int | None = None, enabled: bool = True):
    """tqdm progress bar on stderr (silent when not enabled)."""
    if not enabled:
        return iterable
    from tqdm import tqdm
    return tqdm(iterable, desc=desc, total=total, file=sys.stderr, leave=False, dynamic_ncols=True)


# ---- the objective ------------------------------------------------------------------------------

FIT_CACHE = 256                # fit runs kept (by their dynamic parameters), about 0.1-1 MB each
FULL_CACHE = 4                 # full runs kept (by the whole spec)


class Evaluator:
    """Residuals for a given effects mapping, with the runs cached: fit runs by their dynamic parameters,
    full runs by the whole spec (a run depends on nothing else, so a cached one is the same run)."""

    def __init__(self, ctx: hc.Context, calibration: dict | None = None, fit_budget_s: float = FIT_BUDGET_S):
        self.ctx = ctx
        self.calibration = dict(calibration or {})       # calibrated vehicle parameters, name -> value
        self.fit_budget_s = fit_budget_s
        self.smooth_wingtip = False
        self._cache: dict = {}
        self._full: dict = {}
        self.reference(())

    def spec(self, effects: dict) -> hc.ModelSpec:
        spec = hc.model_spec(self.ctx.vehicle, effects, self.calibration)
        spec.wingtip_smooth = self.smooth_wingtip
        spec.pitch_drives = self.ctx.longitudinal
        return spec

    def reference(self, effects) -> None:
        """Full (chained) run with `effects`: position basis, window initial states, fit windows."""
        effects = dict(effects)
        ctx = self.ctx
        spec = self.spec(effects)
        self.full = self.full_run(spec)
        self.basis = hc.position_basis(ctx, self.full)
        w = ctx.windows
        finite = [bool(np.all(np.isfinite(self.full.out[sl]))) for sl in self.full.window_slices()]
        rest = [p == "rest" for p in w.phase] + [False]
        lands = [rest[i - 1] or rest[i + 1] for i in range(len(w.phase))]     # (rest[-1] is the pad)
        # windows the reference model cannot fly (diverged) are left out of the fits, and so are those
        # where the glider lands on or lifts off the seabed (beside a measured rest): when the hull
        # leaves the seabed depends discontinuously on the buoyancy, so a local fit there has no useful
        # gradient (the full runs still judge them), unless a phase has no other window (one per segment)
        flying = [i for i, p in enumerate(w.phase) if p in ("dive", "climb") and finite[i]]
        away = {w.phase[i] for i in flying if not lands[i]}
        flying = [i for i in flying if not lands[i] or w.phase[i] not in away]
        self.dropped_windows = sum(1 for i, p in enumerate(w.phase)
                                   if p in ("dive", "climb") and not finite[i])
        ref = hc.residuals(ctx, self.full, spec, 0.0)    # surface channel: from the full run (see residuals)
        self._surface = (ref.values.get("surface_depth"), ref.rows.get("surface_depth"),
                         ref.model.get("surface_depth"), spec.depth_offset_m)
        dur = np.array([(w.lengths[i] - 1) * ctx.m.dt for i in flying])
        step = max(1, int(math.ceil(dur.sum() / self.fit_budget_s))) if len(dur) else 1
        chosen = fit_subset(flying, [w.phase[i] for i in flying], step)
        self.fit_windows = w.subset(chosen)
        self.fit_index = np.asarray(chosen, int)          # their indices among ctx.windows
        r0 = np.concatenate([[0], np.cumsum(w.lengths)])
        self.fit_init = np.array([self._full_state(r0[i]) for i in chosen]) if chosen else np.zeros((0, 12))
        self._cache.clear()

    def full_run(self, spec: hc.ModelSpec) -> hc.Run:
        """The full (chained) run of `spec`, simulated once per distinct spec."""
        key = (spec.P.tobytes(),) + tuple(getattr(spec, f.name) for f in fields(spec) if f.name != "P")
        run = self._full.get(key)
        if run is None:
            run = hc.simulate(self.ctx, spec, self.ctx.windows)
            _store(self._full, key, run, FULL_CACHE)
        return run

    def _full_state(self, r: int, row: int | None = None) -> np.ndarray:
        o = self.full.out[r]
        if not np.all(np.isfinite(o)):          # the reference diverged here: start from the measurement
            return self.ctx.meas_state(self.full.rows[r])
        x = np.zeros(12)
        x[0:6] = o[0:6]
        x[6] = o[6]
        return x

    def residuals(self, effects: dict, full: bool = False) -> hc.Residuals:
        spec = self.spec(effects)
        if full:
            run = self.last_full_run = self.full_run(spec)
            return hc.residuals(self.ctx, run, spec, 0.0, hc.position_basis(self.ctx, run))
        key = spec.dynamic_key
        run = self._cache.get(key)
        if run is None:
            run = hc.simulate(self.ctx, spec, self.fit_windows, self.fit_init)
            _store(self._cache, key, run, FIT_CACHE)
        res = hc.residuals(self.ctx, run, spec, hc.BURN_IN_S, self.basis)
        v, rows, model, off = self._surface
        if v is not None and len(v):
            # the floating depth comes from the reference run, with this spec's pressure-sensor zero
            d = spec.depth_offset_m - off
            res.values["surface_depth"], res.model["surface_depth"] = v + d, model + d
            res.rows["surface_depth"] = rows
        return res


def fit_subset(windows: list, phases: list, step: int) -> list:
    """About one in `step` of `windows`, spread evenly over the record within each phase: dives and climbs
    alternate, so a plain stride of 2 would keep only dives, and dive-only data cannot tell drag from
    buoyancy (both scale the dive's depth rate; a climb's goes the other way with buoyancy)."""
    if step <= 1:
        return list(windows)
    chosen = []
    for phase in dict.fromkeys(phases):
        mine = [w for w, p in zip(windows, phases) if p == phase]
        k = max(1, round(len(mine) / step))
        chosen += [mine[int(j)] for j in np.unique(np.round(np.linspace(0, len(mine) - 1, k)))]
    return sorted(chosen)


def _store(cache: dict, key, value, size: int) -> None:
    """cache[key] = value, dropping the oldest entries beyond `size`."""
    cache[key] = value
    while len(cache) > size:
        del cache[next(iter(cache))]


def high_frequency_rms(ctx: hc.Context, res: hc.Residuals) -> dict:
    """High-frequency misfit of each residual channel, RMS(Δ²r)/√6 over consecutive rows (= σ for white
    noise): the part no smooth physical term can take up (noise, unresolved oscillations such as a
    growing lateral mode in climbs). Ramps and offsets, which effects produce, have no second difference."""
    out = {}
    for c, v in res.values.items():
        if c == "position" or len(v) < 5:
            continue
        rows, win = res.rows[c], res.window.get(c, np.zeros(len(v), int))
        ok = ((rows[2:] - rows[1:-1] == 1) & (rows[1:-1] - rows[:-2] == 1)
              & (win[2:] == win[:-2]))                    # three consecutive rows of one window
        d2 = np.diff(v, 2)[ok]
        d2 = d2[np.isfinite(d2)]
        if len(d2) >= 5:
            out[c] = float(np.sqrt(np.mean(d2 ** 2) / 6.0))
    return out


def noise_floor(ctx: hc.Context, res: hc.Residuals | None = None, basis=None) -> dict:
    """Per-channel floor: the largest of the measurement noise (robust second-difference estimate,
    σ = MAD(Δ²x)/Φ⁻¹(3/4)/√6, scipy.stats.median_abs_deviation), the high-frequency part of the
    nominal residual (high_frequency_rms)
    and the hindcast resolution RESOLUTION."""
    m = ctx.m

    def sd2(v):
        d2 = np.diff(v, 2)                   # NaN wherever a triple of consecutive rows is incomplete
        d2 = d2[np.isfinite(d2)]
        if len(d2) < 5:
            return 0.0
        return float(median_abs_deviation(d2, scale="normal")) / math.sqrt(6.0)
    under = ctx.settled & (ctx.depth_ref > ctx.surf_zone)
    est = {"depth": math.sqrt(2.0) * sd2(np.where(under, m.col("depth_m"), np.nan)),
           "pitch": sd2(np.where(under, m.col("pitch_deg"), np.nan)),
           "roll": sd2(np.where(under, m.col("roll_deg"), np.nan)),
           "heading": math.sqrt(2.0) * sd2(np.where(under, np.degrees(np.unwrap(np.radians(
               np.nan_to_num(m.col("heading_deg"))))), np.nan)),
           "speed": sd2(np.where(under, m.col("speed_mps"), np.nan)),
           "surface_depth": sd2(np.where(ctx.seg.phase == "surface", m.col("depth_m"), np.nan))}
    hf = high_frequency_rms(ctx, res) if res is not None else {}
    resolution = dict(RESOLUTION, **(LONGITUDINAL_RESOLUTION if ctx.longitudinal else {}))
    return {c: max(est.get(c, 0.0), hf.get(c, 0.0), resolution[c]) for c in resolution}


TIMING_SD = 1.0 / math.sqrt(12.0)        # a move's time within its logging interval, uniform: σ = Δt/√12
WINGTIP_PHASES = (0.0, 0.2, 0.4, 0.6, 0.8)


def input_history_spread(ev: Evaluator, effects: dict) -> dict:
    """Per-channel RMS spread of the full hindcast of `effects` over input histories that the log cannot
    tell apart. The actuators move between the logged rows (DESIGN.md §measured data: rows every 1-10 s):
    a move's time within its interval is uncertain by Δt/√12, propagated to first order by two runs
    with the inputs read ±Δt/√12 late, spread |r₊ − r₋|/2. With missed wingtip steps, which pulses are
    lost depends on the stepper's accumulator, which the log never shows (it starts unknown, and a
    reversal between two rows moves it without changing the net count): the members over WINGTIP_PHASES.
    The hindcast is one of them (phase 0) and the truth is from another phase, so their expected squared
    difference is 2σ², σ² the variance over the phases. The two add in quadrature."""
    ctx = ev.ctx
    base = ev.spec(effects)

    def values(**change):
        spec = ev.spec(effects)
        for k, v in change.items():
            setattr(spec, k, v)
        res = hc.residuals(ctx, ev.full_run(spec), spec, 0.0)        # (the flight channels only)
        return {c: res.values[c] for c in hc.DYNAMIC_CHANNELS if c in res.values}

    def rms(v):
        v = v[np.isfinite(v)]
        return float(np.sqrt(np.mean(v ** 2))) if len(v) else 0.0
    # (the rows of a channel come from the data, so every run has the same ones)
    early, late = values(input_shift=-TIMING_SD), values(input_shift=TIMING_SD)
    var = {c: rms(0.5 * (late[c] - early[c])) ** 2 for c in early}
    if base.wingtip_loss > 0.0 and not base.wingtip_smooth:
        members = [values(wingtip_phase=a) for a in WINGTIP_PHASES]
        for c in var:
            var[c] += 2.0 * rms(np.nanstd(np.array([mb[c] for mb in members]), axis=0)) ** 2
    return {c: math.sqrt(v) for c, v in var.items()}


def with_spread(floors: dict, spread: dict) -> dict:
    """The floor of a model's gap: its noise floor and its input-history spread in quadrature."""
    return {c: math.hypot(f, spread.get(c, 0.0)) for c, f in floors.items()}


def effective_n(res: hc.Residuals, ctx: hc.Context) -> dict:
    """Independent pieces per channel: distinct windows it has rows in (position: two per dive)."""
    win_of_row = np.zeros(len(ctx.m.t), int)
    for w, (s, n) in enumerate(zip(ctx.windows.starts, ctx.windows.lengths)):
        win_of_row[s:s + n] = w
    out = {}
    for c, rows in res.rows.items():
        out[c] = len(rows) if c == "position" else max(len(np.unique(win_of_row[rows])), 1)   # position: the
        # east and north displacement of each dive
    return out


def info_criterion(rss: dict, n_eff: dict, n_rows: dict, k: int) -> float:
    """Σ_c n_c ln(RSS_c/N_c) + k ln(Σ n_c): per-channel unknown variance, effective sample sizes."""
    total = 0.0
    for c, r in rss.items():
        total += n_eff[c] * math.log(max(r / n_rows[c], 1e-300))
    return total + k * math.log(max(sum(n_eff.values()), 2))


@dataclass
class Fit:
    name: str
    params: dict
    stderr: dict
    ic: float
    rss: dict
    nfev: int
    x: np.ndarray = None
    ok: bool = True
    vec: np.ndarray = None


def split(cands: list, x, make) -> dict:
    """Merge make(candidate, its slice of x) over the candidates (x holds their parameters in order)."""
    out, i = {}, 0
    for c in cands:
        out.update(make(c, x[i:i + len(c.params)]))
        i += len(c.params)
    return out


def standard_errors(jac: np.ndarray, fun: np.ndarray, n_eff_total: int) -> np.ndarray:
    """(JᵀJ)⁻¹ s² with s² the weighted residual over the effective sample size; through the SVD,
    var_j = Σ_i V_ji² / s_i² · s², so an unresolved direction (s_i ≈ 0) gets an infinite error, not zero."""
    k = jac.shape[1]
    s2 = float(np.sum(fun ** 2)) / max(n_eff_total - k, 1)
    try:
        _, sv, Vt = np.linalg.svd(jac, full_matrices=False)
    except np.linalg.LinAlgError:
        return np.full(k, np.inf)
    resolved = sv > 1e-9 * max(sv.max(), 1e-300)
    inv = np.full(len(sv), np.inf)
    inv[resolved] = 1.0 / sv[resolved] ** 2
    load = Vt.T ** 2
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.sum(np.where(load > 1e-12, load * inv, 0.0), axis=1) * s2)


class Search:
    """The greedy effect search on one dataset."""

    def __init__(self, ev: Evaluator, floors: dict, show_progress: bool = False):
        self.ev, self.floors, self.show = ev, floors, show_progress
        self.refresh({})
        self.log: list = []

    def refresh(self, effects: dict) -> None:
        """Channel layout and effective sample sizes of the current fit windows."""
        base = self.ev.residuals(effects)
        self.channels = sorted(base.values)
        self.n_rows = {c: len(base.values[c]) for c in self.channels}
        self.n_eff = effective_n(base, self.ev.ctx)

    def rss(self, res: hc.Residuals) -> dict:
        return {c: float(np.sum(np.nan_to_num(res.values[c], nan=1e3) ** 2)) for c in self.channels}

    def vector(self, res: hc.Residuals, weights: dict) -> np.ndarray:
        return np.concatenate([np.nan_to_num(res.values[c], nan=1e3) * weights[c] for c in self.channels])

    def weights(self, res: hc.Residuals) -> dict:
        """Channel weights for least squares: 1/RMS_c (at least the floor), scaled to the effective
        sample size, so that each channel enters as in the profile likelihood."""
        out = {}
        for c in self.channels:
            v = np.nan_to_num(res.values[c], nan=1e3)
            rms = max(float(np.sqrt(np.mean(v ** 2))), self.floors[c])
            out[c] = math.sqrt(self.n_eff[c] / self.n_rows[c]) / rms
        return out

    def gap_channels(self, res: hc.Residuals, floors: dict | None = None) -> list:
        rms, floors = res.rmse(), floors or self.floors
        return [c for c in self.channels if rms.get(c, 0.0) > GAP_FACTOR * floors[c]]

    def excess(self, res: hc.Residuals) -> dict:
        rms = res.rmse()
        return {c: max(rms[c] ** 2 - self.floors[c] ** 2, 0.0) for c in self.channels}

    def fit(self, fixed_effects: dict, cands: list, x0=None, weights=None, quick: bool = False) -> Fit:
        """Fit the parameters of `cands` (a list of Candidates) jointly, `fixed_effects` held, starting
        from their priors (or x0). `quick`: a short screening run without reweighting."""
        x0 = np.array(np.concatenate([c.prior(self.ev.ctx.m) for c in cands]) if x0 is None else x0, float)
        scale = np.concatenate([c.scale for c in cands])
        lo = np.concatenate([c.lower for c in cands])
        hi = np.concatenate([c.upper for c in cands])
        x0 = np.clip(x0, lo + 1e-12 * scale, hi - 1e-12 * scale)
        w = weights or self.weights(self.ev.residuals(fixed_effects))

        def effects_of(x):
            return {**fixed_effects, **split(cands, x, lambda c, v: c.effects(v))}
        self.ev.smooth_wingtip = any(c.discrete for c in cands)
        try:
            sol, w = self._least_squares(effects_of, x0 / scale, (lo / scale, hi / scale), scale, w, quick)
        except (ValueError, FloatingPointError):
            return Fit(",".join(c.name for c in cands), {}, {}, math.inf, {}, 0, x0, ok=False)
        finally:
            self.ev.smooth_wingtip = False
        x, jac = sol.x * scale, sol.jac / scale
        se = standard_errors(jac, sol.fun, sum(self.n_eff.values()))
        if len(cands) == 1 and cands[0].discrete and not quick:
            x = self._grid_refine(fixed_effects, cands[0], x, w, effects_of)
            se = np.array([self.grid_width / math.sqrt(12.0)])       # uniform over the staircase step
        res = self.ev.residuals(effects_of(x))
        rss = self.rss(res)
        params = split(cands, x, lambda c, v: c.effects(v))
        stderr = split(cands, se, lambda c, v: {c.name: {p: float(e) for p, e in zip(c.params, v)}})
        fit = Fit(",".join(c.name for c in cands), params, stderr,
                  info_criterion(rss, self.n_eff, self.n_rows, len(x)),
                  rss, int(sol.nfev), x)
        fit.vec = self.normalised(res)
        return fit

    def _least_squares(self, effects_of, z, bounds, scale, w, quick):
        """scipy least_squares on the scaled variables z = x / scale, iteratively reweighted with the
        channel weights at the solution (profile likelihood) until they change by less than 20 %."""
        def fun(z):
            return self.vector(self.ev.residuals(effects_of(z * scale)), w)
        options = {"bounds": bounds, "diff_step": 1e-2, "xtol": 1e-4, "ftol": 1e-6}
        if quick:
            return least_squares(fun, z, max_nfev=5, **options), w
        for _ in range(IRLS_PASSES):
            sol = least_squares(fun, z, max_nfev=30, **options)
            w_new = self.weights(self.ev.residuals(effects_of(sol.x * scale)))
            change = max(abs(math.log(w_new[c] / w[c])) for c in w)
            z, w = sol.x, w_new
            if change < 0.2:
                return sol, w
        return least_squares(fun, z, max_nfev=30, **options), w

    def normalised(self, res: hc.Residuals) -> np.ndarray:
        """Residuals in floor units, channels concatenated (for comparing what two fits explain)."""
        return np.concatenate([np.nan_to_num(res.values[c], nan=1e3) / self.floors[c] for c in self.channels])

    def _grid_refine(self, fixed_effects, cand, x, w, effects_of) -> np.ndarray:
        """The exact missed-step model is a staircase in f: only the pulse-loss sequence matters, and
        every f in an interval gives the same one. Start from the smooth model's least-squares value,
        enumerate the distinct sequences for f in [x/2, 2x], simulate one f per sequence and keep the
        best; its interval is the resolution (self.grid_width)."""
        lo, hi = max(cand.lower[0], 0.5 * x[0], 1e-4), min(cand.upper[0], 2.0 * x[0] + 0.02)
        ctx = self.ev.ctx
        rep = hc.filled(ctx.m.col("wingtip_deg"))
        step = ctx.vehicle.actuators["wingtip"]["step_deg"]
        fs = np.linspace(lo, hi, 2000)
        classes: dict = {}
        for f in fs:
            key = hc.wingtip_true(rep, f, step).tobytes()
            classes.setdefault(key, []).append(f)
        groups = list(classes.values())
        mids = [0.5 * (g[0] + g[-1]) for g in groups]
        costs: dict = {}

        def cost(j):
            if j not in costs:
                res = self.ev.residuals(effects_of(np.array([mids[j]])))
                costs[j] = float(np.sum(self.vector(res, w) ** 2))
            return costs[j]
        stride = max(1, len(groups) // 40)                  # ~40 coarse steps, then every step within ±10 %
        j0 = min(range(0, len(groups), stride), key=cost)
        near = [j for j in range(len(groups)) if 0.9 * mids[j0] <= mids[j] <= 1.1 * mids[j0]]
        j = min(near + [j0], key=cost)
        self.grid_evaluations = len(costs)
        self.grid_width = groups[j][-1] - groups[j][0] + (fs[1] - fs[0])
        best = np.array([mids[j]])
        return best


def observable(ctx: hc.Context, ev: Evaluator) -> dict:
    """Which candidates this dataset can show at all, with the reason when not."""
    m = ctx.m
    out = {}
    depth = m.col("depth_m")
    span = float(np.nanmax(depth) - np.nanmin(depth)) if m.has("depth_m") else 0.0
    temp = m.col("temperature_c")
    t_span = float(np.nanmax(temp) - np.nanmin(temp)) if m.has("temperature_c") else 0.0
    pairs = len(ev.basis.pairs)
    duration = float(m.t[-1] - m.t[0])
    wing = m.col("wingtip_deg")
    compass_limit = DETECT_SIGMA * ev.basis.compass_sd_deg()
    for c in CANDIDATES:
        reason = None
        if c.name == "hull_compressibility" and span < 20.0:
            reason = f"depth range {span:.0f} m < 20 m"
        elif c.name == "thermal_expansion" and t_span < 1.0:
            reason = ("no temperature variation measured" if not m.has("temperature_c")
                      else f"temperature range {t_span:.1f} °C < 1 °C")
        elif c.name == "ocean_current" and pairs < 1:
            reason = "no dive between two GPS fixes"
        elif c.name == "compass_bias" and pairs < 2:
            reason = f"{pairs} dive(s) between GPS fixes (< 2: the bias and the current are not separable)"
        elif c.name == "compass_bias" and compass_limit > c.spec.detectable["deg"]:
            reason = (f"the dives' tracks through the water tell a compass bias from a current only above "
                      f"{compass_limit:.0f}° ({DETECT_SIGMA:g} σ; the library detects from "
                      f"{c.spec.detectable['deg']:g}°): they fly one way, where a bias is a cross current")
        elif c.name == "cg_lateral_offset" and not m.has("roll_deg"):
            reason = "roll not measured"
        elif c.name == "battery_position_bias" and not m.has("battery_mm"):
            reason = "battery position not measured"
        elif c.name == "pump_volume_bias" and not m.has("pump_cc"):
            reason = "pump not measured"
        elif c.name == "drag_growth" and duration < 3600.0:
            reason = "record shorter than 1 h"
        elif c.name == "pressure_sensor_offset" and ctx.seg.count()["surface"] == 0:
            reason = "no surface segment"
        elif c.name == "pitch_sensor_bias" and not m.has("pitch_deg"):
            reason = "pitch not measured"
        elif c.name == "wingtip_missed_steps" and (not ctx.vehicle.wingtip or not m.has("wingtip_deg")
                                                   or float(np.nanmax(wing) - np.nanmin(wing)) < 1.0):
            reason = "wingtips not moved"
        out[c.name] = reason
    return out
