"""Step 3: calibration of the vehicle's own parameters, a MAP fit with the priors of its YAML `priors:` block.

The objective stacks the hindcast residuals (each channel weighted to unit variance per effective sample,
as in the search's profile likelihood) and one prior residual per parameter, z = (θ − μ)/σ (lognormal
priors: in ln|θ|), and is minimised with scipy.optimize.least_squares in z. The posterior covariance is
(JᵀJ + I)⁻¹ in z, with J the data Jacobian at the solution (Gaussian approximation, e.g. Tarantola 2005
§3.2.3).

Identifiability: a parameter is fitted only if the data shrink its spread to less than HOLD_SD_RATIO of the
prior's, given the others fitted: from the data Jacobian at the start, (JᵀJ + I)⁻¹ is computed, the
parameter with the largest posterior variance is held at its prior while that is ≥ HOLD_SD_RATIO², and the
check repeats on the rest. Strongly correlated pairs (|ρ| > CORRELATED in the posterior) are reported.
Nothing ends silently at a bound: a fitted value within 1e-6 of a bound is listed in `at_bound`.

Priors describe the vehicle class; the deployment's trim (TRIM: ballast as the neutral volume at its water,
the battery's neutral position, i.e. the pitch offset T3/|T2| of glidertrim's tan θ = T1·ΔV + T2·x_b + T3,
and the roll trim) is where the fit starts (`trim`). Each prior is tested against the data's own estimate
(data_estimate, a fit of it alone with its prior widened); a prior the data reject is widened, the MAP fit
repeated, and that parameter fitted whatever the identifiability rule says: a parameter is held at its
prior only where the data are silent, never where they disagree.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from glider_sim.config import ConfigError
from glider_sim.engine.priors import CALIBRATABLE
from glider_sim.gap.search import Evaluator, Search, progress

HOLD_SD_RATIO = 0.5       # fitted only if the posterior sd is below half the prior sd
CORRELATED = 0.9
Z_LIMIT = 8.0             # no fit beyond 8 prior standard deviations
FD_STEP_Z = 0.05          # finite-difference step of the data Jacobian, in prior sd
IRLS_PASSES = 2
EXCLUDED_CHANNELS = ("position",)   # the current is not calibrated: the search names it
CONFLICT_Z = 3.0          # the data reject a prior when their estimate lies beyond 3 combined sd of it
WIDE_FACTOR = 10.0        # the data's estimate of a parameter: fitted under its prior made this much wider
DATA_NFEV = 12            # ... with at most this many evaluations (one parameter)
SCREEN_Z = 0.5 * CONFLICT_Z   # the linear screen's distance beyond which the conflict is fitted exactly
WIDEN_MAX = 100.0         # a rejected prior is widened at most this much
TRIM = ("neutral_volume_m3", "battery_neutral_position_m", "cg_y_mm")   # set per deployment, not per class
# ... and what a deployment's steady glides measure besides: the pitch-moment slope K_M, from the
# pump-to-pitch gain T1 of the pitch fit (flight_model.pitch_gain_moment). Each is tested against its prior
# before the MAP fit and, where the MAP fit cannot identify it, held at the deployment's value.
DEPLOYMENT = TRIM + ("K_M",)


def parse_calibrate(text: str | None) -> tuple:
    """`--calibrate` names: 'auto' (what the vehicle has priors for and the data can identify), or a
    comma-separated list of calibratable parameters (glider_sim.engine.priors.CALIBRATABLE)."""
    if not text:
        return ()
    names = []
    for name in (n.strip() for n in text.split(",")):
        if not name:
            continue
        if name != "auto" and name not in CALIBRATABLE:
            raise ConfigError("--calibrate", name,
                              f"unknown parameter (known: auto, {', '.join(CALIBRATABLE)})")
        names.append(name)
    return tuple(dict.fromkeys(names))


def candidates(vehicle, m, names: tuple) -> tuple[list, dict]:
    """The parameters to consider and the ones left out with why: 'auto' takes every parameter with a
    prior whose measured inputs are present; named parameters need a prior in the vehicle file."""
    chosen, left_out = [], {}
    wanted = list(vehicle.priors) if "auto" in names else []
    wanted += [n for n in names if n != "auto" and n not in wanted]
    for name in wanted:
        if name not in vehicle.priors:
            raise ConfigError(vehicle.source, f"priors.{name}",
                              "no prior: give value, sd, dist and source to calibrate it")
        missing = [c for c in CALIBRATABLE[name].needs if not m.has(c)]
        if missing:
            left_out[name] = f"held at its prior: {', '.join(missing)} not measured"
        else:
            chosen.append(name)
    return chosen, left_out


def _z_bounds(names: list, priors: dict) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(len(names), -Z_LIMIT), np.full(len(names), Z_LIMIT)
    for i, n in enumerate(names):
        p, (a, b) = priors[n], CALIBRATABLE[n].bounds
        if p.dist == "normal":
            lo[i] = max(lo[i], (a - p.value) / p.sd) if math.isfinite(a) else lo[i]
            hi[i] = min(hi[i], (b - p.value) / p.sd) if math.isfinite(b) else hi[i]
    return lo, hi


def posterior_z(J: np.ndarray) -> np.ndarray:
    """Posterior covariance in prior units, (JᵀJ + I)⁻¹."""
    return np.linalg.inv(J.T @ J + np.eye(J.shape[1]))


def select_identifiable(J: np.ndarray, names: list, always: set = frozenset()) -> tuple[list, dict]:
    """Hold at the prior, one at a time, the parameter the data constrain least, while its posterior sd is
    at least HOLD_SD_RATIO of the prior's; `always`: names never held (their prior is rejected by the data);
    returns (fitted names, {held name: reason})."""
    keep = list(range(len(names)))
    held = {}
    while keep:
        cov = posterior_z(J[:, keep])
        var = np.where([names[i] in always for i in keep], -1.0, np.diag(cov))
        worst = int(np.argmax(var))
        if var[worst] < HOLD_SD_RATIO ** 2:
            break
        i = keep.pop(worst)
        held[names[i]] = (f"held at its prior: the data leave {100 * math.sqrt(var[worst]):.0f} % of its "
                          f"prior sd (fitted only below {100 * HOLD_SD_RATIO:.0f} %)")
    return [names[i] for i in keep], held


class MapFit:
    """The MAP objective in z for a set of parameter names (the others at their values in `base`)."""

    def __init__(self, ev: Evaluator, search: Search, names: list, base: dict, priors: dict | None = None):
        self.ev, self.search, self.names, self.base = ev, search, names, dict(base)
        self.priors = {n: (priors or ev.ctx.vehicle.priors)[n] for n in names}
        self.channels = [c for c in search.channels if c not in EXCLUDED_CHANNELS]

    def values(self, z) -> dict:
        return {**self.base, **{n: self.priors[n].theta(float(v)) for n, v in zip(self.names, z)}}

    def data(self, z, w: dict) -> np.ndarray:
        self.ev.calibration = self.values(z)
        res = self.ev.residuals({})
        return np.concatenate([np.nan_to_num(res.values[c], nan=1e3) * w[c] for c in self.channels])

    def weights(self, z) -> dict:
        self.ev.calibration = self.values(z)
        w = self.search.weights(self.ev.residuals({}))
        return {c: w[c] for c in self.channels}

    def jacobian(self, z, w: dict, f0: np.ndarray | None = None) -> np.ndarray:
        """Forward-difference data Jacobian in z."""
        f0 = self.data(z, w) if f0 is None else f0
        J = np.zeros((len(f0), len(z)))
        for j in range(len(z)):
            zz = np.array(z, float)
            zz[j] += FD_STEP_Z
            J[:, j] = (self.data(zz, w) - f0) / FD_STEP_Z
        return J


def data_estimate(ev: Evaluator, search: Search, name: str, values: dict, prior) -> dict:
    """The data's own estimate of one parameter given the others at `values`: a least-squares fit of it
    alone under its prior made WIDE_FACTOR times wider (the data dominate), from its value in `values`.
    Returns {z_data, sd_data, distance, value}, z and sd in units of `prior` (the data-only sd from the
    Jacobian at the estimate), and the distance of the estimate from the prior in their combined sd,
    d = |z| / √(1 + s²) (a prior-predictive conflict check, Evans & Moshonov 2006, Bayesian Analysis 1(4),
    §3). A parameter the data are silent about has s ≫ 1, so no conflict wherever it lands."""
    wide = replace(prior, sd=prior.sd * WIDE_FACTOR)
    fit = MapFit(ev, search, [name], {k: v for k, v in values.items() if k != name}, {name: wide})
    lo, hi = _z_bounds([name], {name: wide})
    z = np.clip([wide.z(values[name])], lo + 1e-9, hi - 1e-9)
    w = fit.weights(z)
    sol = least_squares(lambda zz: np.concatenate([fit.data(zz, w), zz]), z, bounds=(lo, hi),
                        diff_step=FD_STEP_Z, x_scale=1.0, max_nfev=DATA_NFEV, xtol=1e-3, ftol=1e-4)
    z = sol.x
    w = fit.weights(z)
    f = fit.data(z, w)
    J = fit.jacobian(z, w, f)[:, 0]
    h = float(J @ J)
    theta = wide.theta(float(z[0]))
    zc = prior.z(theta)
    sd = WIDE_FACTOR / math.sqrt(h) if h > 0 else math.inf
    return {"z_data": zc, "sd_data": sd, "distance": abs(zc) / math.sqrt(1.0 + sd * sd) if h > 0 else 0.0,
            "value": theta}


def screened_estimates(ev: Evaluator, search: Search, names: list, values: dict, priors: dict) -> dict:
    """data_estimate of every parameter in `names` linearised at `values`: one forward-difference data
    Jacobian J (len(names) + 2 evaluations instead of a fit each), and per parameter the Gauss-Newton step
    of its fit alone under the widened prior, δ = −(J_j·f + z/W²)/(J_j·J_j + 1/W²) in prior sd (W =
    WIDE_FACTOR), its data-only sd 1/√(J_j·J_j) and the same distance. A screen: the caller fits
    exactly (data_estimate) any parameter the screen puts beyond SCREEN_Z."""
    fit = MapFit(ev, search, names, {}, priors)
    z = np.array([priors[n].z(values[n]) for n in names])
    w = fit.weights(z)
    f = fit.data(z, w)
    J = fit.jacobian(z, w, f)
    out = {}
    for j, n in enumerate(names):
        h = float(J[:, j] @ J[:, j])
        zd = float(z[j] - (J[:, j] @ f + z[j] / WIDE_FACTOR ** 2) / (h + 1.0 / WIDE_FACTOR ** 2))
        sd = 1.0 / math.sqrt(h) if h > 0 else math.inf
        d = abs(zd) / math.sqrt(1.0 + sd * sd) if h > 0 else 0.0
        out[n] = {"z_data": zd, "sd_data": sd, "distance": d, "value": priors[n].theta(zd), "screened": True}
    return out


def widened_sd(conflict: dict) -> float:
    """The factor on a rejected prior's sd: the evidence-maximising prior sd for one Gaussian estimate z
    with sd s, √(z² − s²) (type-II maximum likelihood, e.g. Gelman et al. 2013, BDA3 §5.4), at least 1,
    at most WIDEN_MAX."""
    c = conflict
    return float(np.clip(math.sqrt(max(c["z_data"] ** 2 - c["sd_data"] ** 2, 1.0)), 1.0, WIDEN_MAX))


def start_point(vehicle, m, todo: list, priors: dict, trim: dict | None) -> dict:
    """Where the fit starts, {name: value}: the deployment's trim where given (engineer-supplied or a trim
    estimate's values, by parameter name), else for the neutral volume the vehicle re-ballasted for the
    measured water, V0 = m / median(ρ) (neutral buoyancy, Archimedes)."""
    start = {n: float(v) for n, v in (trim or {}).items() if n in todo}
    unknown = [n for n in (trim or {}) if n not in CALIBRATABLE]
    if unknown:
        raise ConfigError("trim", unknown[0],
                          f"not a calibratable parameter (known: {', '.join(CALIBRATABLE)})")
    rho = m.col("density_kgm3")
    if "neutral_volume_m3" in todo and "neutral_volume_m3" not in start and np.any(np.isfinite(rho)):
        start["neutral_volume_m3"] = vehicle.total_mass / float(np.nanmedian(rho))
    return start


def given_estimate(prior, value: float, sd: float) -> dict:
    """The conflict test of data_estimate for an estimate made outside the MAP objective (the trim estimate
    of the deployment's steady rows, with its standard error): z and s in units of `prior`, the same
    distance d = |z| / √(1 + s²) (Evans & Moshonov 2006, §3). Costs no model evaluation."""
    z = prior.z(value)
    s = abs(prior.z(value + sd) - z) if sd > 0 and math.isfinite(sd) else math.inf
    d = abs(z) / math.sqrt(1.0 + s * s) if math.isfinite(s) else 0.0
    return {"z_data": z, "sd_data": s, "distance": d, "value": float(value)}


def _z_start(names: list, priors: dict, start: dict) -> np.ndarray:
    """Start values in prior units, within 0.95 Z_LIMIT (a start beyond is a conflict the check finds)."""
    return np.array([float(np.clip(priors[n].z(start[n]), -0.95 * Z_LIMIT, 0.95 * Z_LIMIT)) if n in start
                     else 0.0 for n in names])


def _map_fit(ev: Evaluator, search: Search, todo: list, priors: dict, start: dict, hold_at: dict,
             always: set, show_progress: bool) -> dict:
    """One MAP fit of `todo` under `priors` from `start`: identifiability, then IRLS passes of
    least_squares; returns the fit, its z, bounds, posterior covariance in z and the held parameters."""
    z0 = _z_start(todo, priors, start)
    fit = MapFit(ev, search, todo, {}, priors)
    w = fit.weights(z0)
    f0 = fit.data(z0, w)
    J0 = fit.jacobian(z0, w, f0) if todo else np.zeros((len(f0), 0))
    fitted, held = select_identifiable(J0, todo, always)
    held_at = {n: hold_at.get(n, priors[n].value) for n in todo if n not in fitted}
    fit = MapFit(ev, search, fitted, held_at, priors)
    cols = [todo.index(n) for n in fitted]
    lo, hi = _z_bounds(fitted, priors)
    z = np.clip(z0[cols], lo + 1e-9, hi - 1e-9)
    if fitted:
        for _ in progress(range(IRLS_PASSES), "calibrate", enabled=show_progress):
            sol = least_squares(lambda zz: np.concatenate([fit.data(zz, w), zz]), z, bounds=(lo, hi),
                                diff_step=FD_STEP_Z, x_scale=1.0, max_nfev=25, xtol=1e-3, ftol=1e-4)
            z = sol.x
            w_new = fit.weights(z)
            change = max(abs(math.log(w_new[c] / w[c])) for c in w)
            w = w_new
            if change < 0.2:
                break
    f = fit.data(z, w)
    J = fit.jacobian(z, w, f) if fitted else np.zeros((len(f), 0))
    cov = posterior_z(J) if fitted else np.zeros((0, 0))
    return {"fitted": fitted, "held": held, "held_at": held_at, "z": z, "lo": lo, "hi": hi, "fit": fit,
            "cov": cov, "sd_z": np.sqrt(np.diag(cov)) if fitted else np.zeros(0)}


def _reject(conflicts: dict, priors: dict, rejected: dict) -> list:
    """Widen (widened_sd) the priors whose data estimate lies beyond CONFLICT_Z; record each in `rejected`
    (against its class prior, the first time); returns the names widened now."""
    now = []
    for n, c in conflicts.items():
        if c["distance"] > CONFLICT_Z:
            p = priors[n]
            priors[n] = replace(p, sd=p.sd * widened_sd(c))
            entry = rejected.setdefault(n, {"prior": p.value, "prior_sd": p.sd, "dist": p.dist})
            entry.update({"data": c["value"], "data_sd": p.theta_sd(c["z_data"], c["sd_data"]),
                          "distance": c["distance"], "widened_sd": priors[n].sd})
            now.append(n)
    return now


def calibrate(ev: Evaluator, names: tuple, floors: dict, show_progress: bool = False,
              trim: dict | None = None, trim_sd: dict | None = None) -> dict:
    """MAP calibration of `names` (see the module docstring) from the deployment's `trim` ({parameter:
    value}, the start point; see start_point), with prior–data conflict checks (data_estimate; a prior the
    data reject, distance > CONFLICT_Z, is widened by widened_sd and its parameter always fitted):
    1. the TRIM parameters, each given the others at the start (the trim is what a new deployment changes,
       and a tight trim prior would otherwise make the other parameters absorb its error), and K_M where
       the deployment's pitch fit gives it (DEPLOYMENT); a DEPLOYMENT value
       given with its standard error in `trim_sd` (a trim estimate of the data) is tested as it is
       (given_estimate), without a fit of its own;
    2. the MAP fit;
    3. every parameter given the others at the MAP (screened_estimates, then data_estimate for those the
       screen puts beyond SCREEN_Z); if any is rejected, the MAP fit again from there.
    Sets ev.calibration to the result and returns {values, prior (the class priors, unchanged),
    posterior_sd, fitted, held, correlations, at_bound, start, trim (the deployment's trim parameters after
    the fit), conflict (each parameter's distance at the MAP), rejected}."""
    if not names:
        return {}
    ctx = ev.ctx
    vehicle = ctx.vehicle
    todo, held_unmeasured = candidates(vehicle, ctx.m, names)
    class_priors = {n: vehicle.priors[n] for n in todo + list(held_unmeasured)}
    start = start_point(vehicle, ctx.m, todo, class_priors, trim)
    hold_at = {n: v for n, v in (trim or {}).items() if n in todo and n in DEPLOYMENT}   # others: a start
    search = Search(ev, floors)
    priors, rejected = dict(class_priors), {}
    at_start = {**{n: class_priors[n].value for n in todo}, **start}
    sds = {n: float(v) for n, v in (trim_sd or {}).items() if n in start}
    first = {n: given_estimate(priors[n], start[n], sds[n]) if n in sds
             else data_estimate(ev, search, n, at_start, priors[n]) for n in todo
             if n in TRIM or (n in DEPLOYMENT and n in sds)}
    start = {**start, **{n: first[n]["value"] for n in _reject(first, priors, rejected)}}
    r = _map_fit(ev, search, todo, priors, start, hold_at, set(rejected), show_progress)
    at_map = {**{n: priors[n].value for n in todo}, **r["held_at"], **r["fit"].values(r["z"])}
    conflicts = screened_estimates(ev, search, todo, at_map, priors)
    conflicts.update({n: data_estimate(ev, search, n, at_map, priors[n])
                      for n in progress([n for n in todo if conflicts[n]["distance"] > SCREEN_Z],
                                        "prior-data conflict", enabled=show_progress)})
    again = _reject(conflicts, priors, rejected)
    if again:                # the MAP fit again, from there and the data's estimates of the rejected ones
        start_r = {**start, **at_map, **{n: conflicts[n]["value"] for n in again}}
        r = _map_fit(ev, search, todo, priors, start_r, hold_at, set(rejected), show_progress)
    fitted, z, fit = r["fitted"], r["z"], r["fit"]
    cov, sd_z = r["cov"], r["sd_z"]
    values = {n: priors[n].value for n in todo + list(held_unmeasured)}
    values.update(fit.values(z))
    ev.calibration = dict(values)
    ev.reference(())
    held = {**held_unmeasured, **r["held"]}
    for n in r["held"]:
        if n in hold_at:
            held[n] += " (held at the deployment's trim)"
    for n, e in rejected.items():
        e["value"] = float(values[n])
    posterior_sd = {n: priors[n].theta_sd(float(z[i]), float(sd_z[i])) for i, n in enumerate(fitted)}
    corr = []
    for i in range(len(fitted)):
        for j in range(i + 1, len(fitted)):
            rho = cov[i, j] / math.sqrt(cov[i, i] * cov[j, j])
            if abs(rho) > CORRELATED:
                corr.append({"a": fitted[i], "b": fitted[j], "rho": float(rho)})
    at_bound = [n for i, n in enumerate(fitted) if min(z[i] - r["lo"][i], r["hi"][i] - z[i]) < 1e-6]
    return {"values": {n: float(v) for n, v in values.items()},
            "prior": {n: {"value": p.value, "sd": p.sd, "dist": p.dist}
                      for n, p in ((n, class_priors[n]) for n in values)},
            "posterior_sd": posterior_sd, "fitted": fitted, "held": held, "correlations": corr,
            "at_bound": at_bound, "start": start,
            "trim": {n: float(values[n]) for n in TRIM if n in values},
            "conflict": {n: c["distance"] for n, c in conflicts.items()}, "rejected": rejected,
            "conflict_screened": sorted(n for n, c in conflicts.items() if c.get("screened")),
            "z": {n: float(z[i]) for i, n in enumerate(fitted)}}
