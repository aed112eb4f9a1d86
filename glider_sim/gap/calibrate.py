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
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from ..config import ConfigError
from ..priors import CALIBRATABLE
from .search import Evaluator, Search, progress

HOLD_SD_RATIO = 0.5       # fitted only if the posterior sd is below half the prior sd
CORRELATED = 0.9
Z_LIMIT = 8.0             # no fit beyond 8 prior standard deviations
FD_STEP_Z = 0.05          # finite-difference step of the data Jacobian, in prior sd
IRLS_PASSES = 2
EXCLUDED_CHANNELS = ("position",)   # the current is not calibrated: the search names it


def parse_calibrate(text: str | None) -> tuple:
    """`--calibrate` names: 'auto' (what the vehicle has priors for and the data can identify), or a
    comma-separated list of calibratable parameters (glider_sim.priors.CALIBRATABLE)."""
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


def select_identifiable(J: np.ndarray, names: list) -> tuple[list, dict]:
    """Hold at the prior, one at a time, the parameter the data constrain least, while its posterior sd is
    at least HOLD_SD_RATIO of the prior's; returns (fitted names, {held name: reason})."""
    keep = list(range(len(names)))
    held = {}
    while keep:
        cov = posterior_z(J[:, keep])
        var = np.diag(cov)
        worst = int(np.argmax(var))
        if var[worst] < HOLD_SD_RATIO ** 2:
            break
        i = keep.pop(worst)
        held[names[i]] = (f"held at its prior: the data leave {100 * math.sqrt(var[worst]):.0f} % of its "
                          f"prior sd (fitted only below {100 * HOLD_SD_RATIO:.0f} %)")
    return [names[i] for i in keep], held


class MapFit:
    """The MAP objective in z for a set of parameter names (the others at their values in `base`)."""

    def __init__(self, ev: Evaluator, search: Search, names: list, base: dict):
        self.ev, self.search, self.names, self.base = ev, search, names, dict(base)
        self.priors = {n: ev.ctx.vehicle.priors[n] for n in names}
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


def calibrate(ev: Evaluator, names: tuple, floors: dict, show_progress: bool = False) -> dict:
    """MAP calibration of `names` (see the module docstring); sets ev.calibration to the result and returns
    {values, prior, posterior_sd, fitted, held, correlations, at_bound, start}."""
    if not names:
        return {}
    ctx = ev.ctx
    vehicle = ctx.vehicle
    todo, held = candidates(vehicle, ctx.m, names)
    priors = vehicle.priors
    values = {n: priors[n].value for n in todo + list(held)}
    z0 = np.zeros(len(todo))
    rho = ctx.m.col("density_kgm3")
    start = {}
    if "neutral_volume_m3" in todo and np.any(np.isfinite(rho)):
        # start from the vehicle re-ballasted for the measured water, V0 = m / median(ρ), when the prior
        # allows it within Z_LIMIT (the prior still pulls toward the file's value)
        p = priors["neutral_volume_m3"]
        z = p.z(vehicle.total_mass / float(np.nanmedian(rho)))
        z0[todo.index("neutral_volume_m3")] = float(np.clip(z, -0.95 * Z_LIMIT, 0.95 * Z_LIMIT))
        start["neutral_volume_m3"] = p.theta(z0[todo.index("neutral_volume_m3")])
    search = Search(ev, floors)
    fit = MapFit(ev, search, todo, {})
    w = fit.weights(z0)
    f0 = fit.data(z0, w)
    J0 = fit.jacobian(z0, w, f0) if todo else np.zeros((len(f0), 0))
    fitted, not_identified = select_identifiable(J0, todo)
    held.update(not_identified)
    cols = [todo.index(n) for n in fitted]
    held_at = {n: priors[n].value for n in todo if n not in fitted}          # held parameters: at the prior
    fit = MapFit(ev, search, fitted, held_at)
    z = z0[cols]
    lo, hi = _z_bounds(fitted, priors)
    z = np.clip(z, lo + 1e-9, hi - 1e-9)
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
    sd_z = np.sqrt(np.diag(cov)) if fitted else np.zeros(0)
    values.update(fit.values(z))
    ev.calibration = dict(values)
    ev.reference(())
    posterior_sd = {n: priors[n].theta_sd(float(z[i]), float(sd_z[i])) for i, n in enumerate(fitted)}
    corr = []
    for i in range(len(fitted)):
        for j in range(i + 1, len(fitted)):
            r = cov[i, j] / math.sqrt(cov[i, i] * cov[j, j])
            if abs(r) > CORRELATED:
                corr.append({"a": fitted[i], "b": fitted[j], "rho": float(r)})
    at_bound = [n for i, n in enumerate(fitted) if min(z[i] - lo[i], hi[i] - z[i]) < 1e-6]
    return {"values": {n: float(v) for n, v in values.items()},
            "prior": {n: {"value": priors[n].value, "sd": priors[n].sd, "dist": priors[n].dist}
                      for n in values},
            "posterior_sd": posterior_sd, "fitted": fitted, "held": held, "correlations": corr,
            "at_bound": at_bound, "start": start,
            "z": {n: float(z[i]) for i, n in enumerate(fitted)}}
