"""The whole model-gap workflow: load, segment, hindcast, calibrate, locate, search, add, show."""
from __future__ import annotations

import copy
import math
import time
from pathlib import Path

import numpy as np

from ..vehicle import Vehicle
from . import hindcast as hc
from .data import Measured, load_measured
from .locate import locate, residual_shape
from .search import (AMBIGUITY_COS, AMBIGUITY_IC, CALIBRATION, CANDIDATE, CANDIDATES, DETECT_SIGMA, EXPLAIN_MIN, IC_THRESHOLD,
                     UNITS, Evaluator, Search, calibrate, noise_floor, observable, parse_calibrate, progress)
from .segment import segment

MAX_EFFECTS = 4
SCREEN_KEEP = 3           # candidates fully fitted per round, after screening


def gap_size(rmse: dict, floors: dict) -> dict:
    """Per-channel gap: the RMS above the floor, sqrt(max(RMS² − floor², 0))."""
    return {c: math.sqrt(max(v ** 2 - floors[c] ** 2, 0.0)) for c, v in rmse.items() if c in floors}


def run_gap(measured: str | Path | Measured, vehicle: Vehicle, calibrate_names: str | tuple | None = None,
            show_progress: bool = False) -> dict:
    """Run steps 1-7 except writing files; returns the result mapping (see `report.write`)."""
    t_start = time.perf_counter()
    names = parse_calibrate(calibrate_names) if isinstance(calibrate_names, (str, type(None))) else tuple(calibrate_names)
    m = measured if isinstance(measured, Measured) else load_measured(measured)
    seg = segment(m)
    ctx = hc.make_context(m, vehicle, seg)
    ev = Evaluator(ctx)
    res_input = ev.residuals({}, full=True)
    run_input = ev.last_full_run
    calibration = calibrate(ev, names, noise_floor(ctx), show_progress)
    # the floor's high-frequency part comes from the baseline the search starts from
    floors = noise_floor(ctx, ev.residuals({}, full=True) if names else res_input, ev.basis)
    search = Search(ev, floors, show_progress)
    obs = observable(ctx, ev)
    accepted: list = []
    effects: dict = {}
    log: list = []
    ambiguous: list = []
    cur = ev.residuals(effects)
    while len(accepted) < MAX_EFFECTS:
        gaps = search.gap_channels(cur)
        if not gaps:
            break
        cur_rss, w = search.rss(cur), search.weights(cur)
        cur_excess = search.excess(cur)
        trials = []
        todo = [c for c in CANDIDATES if c.name not in effects and obs[c.name] is None]
        def judge(cand, fit):
            d_ic = sum(search.n_eff[c] * math.log(max(fit.rss[c], 1e-300) / max(cur_rss[c], 1e-300))
                       for c in search.channels) + len(cand.params) * math.log(sum(search.n_eff.values()))
            new_excess = {c: max(fit.rss[c] / search.n_rows[c] - floors[c] ** 2, 0.0) for c in search.channels}
            explained = {c: 1.0 - new_excess[c] / cur_excess[c] for c in gaps if cur_excess[c] > 0}
            p = fit.params[cand.name]
            # Wald statistic of the fitted magnitudes (a reference point such as t_ref_c is not one)
            z = math.sqrt(sum((p[k] / fit.stderr[cand.name][k]) ** 2 if fit.stderr[cand.name][k] > 0 else math.inf
                              for k in cand.magnitudes))
            flight_gaps = [c for c in gaps if c != "position"]
            # dead reckoning depends on the flight model: explain the flight channels first
            target = [c for c in explained if c in flight_gaps] if flight_gaps else list(explained)
            passes = (d_ic < -IC_THRESHOLD and max((explained[c] for c in target), default=0.0) >= EXPLAIN_MIN
                      and z >= DETECT_SIGMA)
            return {"name": cand.name, "fit": fit, "delta_ic": d_ic, "explained": explained, "z": z,
                    "passes": passes}
        # screening: a short least-squares run for every candidate, then full fits of the best few
        screened = []
        for cand in progress(todo, f"screen round {len(accepted) + 1}", enabled=show_progress):
            fit = search.fit(effects, [cand], weights=w, quick=True)
            if fit.ok:
                screened.append(judge(cand, fit))
        screened.sort(key=lambda t: t["delta_ic"])
        # discrete candidates skip the cut: their smooth screening model misses the step pattern
        keep = screened[:SCREEN_KEEP] + [t for t in screened[SCREEN_KEEP:] if CANDIDATE[t["name"]].discrete]
        rest = [t for t in screened if t not in keep]
        trials = []
        for t in progress(keep, f"fit round {len(accepted) + 1}", enabled=show_progress):
            fit = search.fit(effects, [CANDIDATE[t["name"]]], weights=w)
            if fit.ok:
                trials.append(judge(CANDIDATE[t["name"]], fit))
        trials += [dict(t, passes=False, screened_out=True) for t in rest]
        log.append([{k: (v if k != "fit" else {"params": v.params[t["name"]], "nfev": v.nfev}) for k, v in t.items()}
                    for t in trials])
        good = sorted([t for t in trials if t["passes"]], key=lambda t: t["delta_ic"])
        if not good:
            break
        best = good[0]
        # any other candidate that fits about as well (passing or not) means the data do not separate them
        base_vec = search.normalised(cur)

        def same_change(a, b):
            da, db = a["fit"].vec - base_vec, b["fit"].vec - base_vec
            return float(da @ db) / (np.linalg.norm(da) * np.linalg.norm(db) + 1e-300) > AMBIGUITY_COS
        alternatives = [t for t in trials if t is not best and not t.get("screened_out")
                        and t["delta_ic"] - best["delta_ic"] < AMBIGUITY_IC and same_change(best, t)]
        cand = CANDIDATE[best["name"]]
        accepted.append((cand, best, alternatives))
        if alternatives:
            ambiguous.append({"chosen": cand.name, "equivalent": [a["name"] for a in alternatives],
                              "delta_ic": {t["name"]: t["delta_ic"] for t in [best] + alternatives},
                              "params": {t["name"]: t["fit"].params[t["name"]] for t in [best] + alternatives}})
        effects.update(best["fit"].params)
        if len(accepted) > 1:                       # joint refit of everything named so far
            cands = [a[0] for a in accepted if not a[0].discrete]
            held = {a[0].name: effects[a[0].name] for a in accepted if a[0].discrete}
            joint = None
            if cands:
                x0 = np.concatenate([[effects[c.name][p] for p in c.params] for c in cands])
                joint = search.fit(held, cands, x0=x0)
            if joint is not None and joint.ok:
                joint.params.update(held)
                effects = dict(joint.params)
                for a in accepted:
                    if a[0].discrete:
                        continue
                    a[1]["fit"].params[a[0].name] = joint.params[a[0].name]
                    se = joint.stderr[a[0].name]
                    if all(math.isfinite(v) for v in se.values()):
                        a[1]["fit"].stderr[a[0].name] = se
                    else:       # entangled with an ambiguous pair: keep the stderr given the others
                        a[1]["fit"].stderr_conditional = True
        ev.reference(effects)
        search.refresh(effects)
        cur = ev.residuals(effects)
    res_cal = ev.residuals({}, full=True) if names else res_input
    res_after = ev.residuals(effects, full=True)
    run_after = ev.last_full_run
    before, after = res_input.rmse(), res_after.rmse()
    gap_b, gap_a = gap_size(before, floors), gap_size(after, floors)
    tot_b = sum((g / floors[c]) ** 2 for c, g in gap_b.items())
    tot_a = sum((gap_a.get(c, 0.0) / floors[c]) ** 2 for c in gap_b)
    shrink = 1.0 - math.sqrt(tot_a / tot_b) if tot_b > 0 else 0.0
    remaining = [c for c in search.gap_channels(res_after)]
    gap_channels_before = search.gap_channels(res_input)
    named = []
    for cand, best, alts in accepted:
        fit = best["fit"]
        if alts:
            continue                   # reported under "ambiguous", not named
        named.append({"name": cand.name, "params": fit.params[cand.name], "stderr": fit.stderr[cand.name],
                      "stderr_conditional": bool(getattr(fit, "stderr_conditional", False)),
                      "evidence": {"delta_ic": best["delta_ic"], "explained_fraction": best["explained"],
                                   "min_z": best["z"]},
                      "equivalent_alternatives": [{"name": a["name"], "params": a["fit"].params[a["name"]],
                                                   "delta_ic": a["delta_ic"]} for a in alts]})
    shapes = [residual_shape(ctx, res_after, c, run_after) for c in remaining if c != "position"]
    if not named and not search.gap_channels(res_cal):
        verdict = "no significant gap: the model matches the data within the noise floor; no effect named"
    elif remaining:
        verdict = ("unexplained residual on " + ", ".join(remaining) +
                   (" after naming " + ", ".join(n["name"] for n in named) if named else "") +
                   ": no effect in the library explains it (see residual_shape)")
    else:
        verdict = "named " + ", ".join(n["name"] for n in named) if named else "nothing named"
    if ambiguous:
        verdict += ("; ambiguous (not separable on this data, the best fit is in the updated vehicle): " +
                    "; ".join(f"{a['chosen']} ≈ {', '.join(a['equivalent'])}" for a in ambiguous))
    updated = updated_vehicle_raw(vehicle, effects, calibration)
    return {
        "named_effects": named, "rmse_before": before, "rmse_after": after,
        "rmse_after_calibration": res_cal.rmse() if names else None,
        "gap_before": gap_b, "gap_after": gap_a, "gap_shrink": shrink,
        "diverged_fraction_before": res_input.diverged_fraction(), "diverged_fraction_after": res_after.diverged_fraction(),
        "gap_shrink_per_channel": {c: (1.0 - gap_a.get(c, 0.0) / g if g > 0 else None) for c, g in gap_b.items()},
        "noise_floor": floors, "units": dict(UNITS),
        "calibration": calibration, "updated_vehicle": updated, "verdict": verdict,
        "unexplained_channels": remaining, "gap_channels_before": gap_channels_before, "residual_shape": shapes, "ambiguous": ambiguous,
        "not_testable": {k: v for k, v in obs.items() if v is not None},
        "unmeasured_inputs": [c for c in ("pump_cc", "battery_mm", "wingtip_deg", "roll_mass_mm")
                              if not m.has(c) and (c != "wingtip_deg" or vehicle.wingtip)],
        "locate_before": locate(ctx, res_input, run_input), "locate_after": locate(ctx, res_after, run_after),
        "segments": seg.count(), "search_log": log,
        "model_evaluations": ctx.evaluations, "simulated_s": ctx.seconds_simulated,
        "seconds": time.perf_counter() - t_start,
        "_ctx": ctx, "_res_before": res_input, "_res_after": res_after, "_effects": effects,
        "_table_before": hc.hindcast_table(ctx, run_input, hc.model_spec(vehicle, {})),
        "_table_after": hc.hindcast_table(ctx, run_after, ev.spec(effects)),
    }


def updated_vehicle_raw(vehicle: Vehicle, effects: dict, calibration: dict) -> dict:
    """The input vehicle YAML mapping with calibrated values written and the named effects enabled."""
    raw = copy.deepcopy(vehicle.raw)
    for name, value in calibration.items():
        path = CALIBRATION[name][1]
        node = raw
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = float(value)
    eff = dict(raw.get("effects") or {})
    for name, params in effects.items():
        eff[name] = {k: float(v) for k, v in params.items()}
    if eff:
        raw["effects"] = eff
    return raw
