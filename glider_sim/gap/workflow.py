"""The whole model-gap workflow, step by step: 1 align and segment, 2 hindcast, 3 calibrate, 4 locate,
5 search the effect library, 6 report (written by gap.report)."""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from glider_sim.config import ConfigError
from glider_sim.engine.actuators import ACTUATOR_COLUMNS
from glider_sim.engine.priors import CALIBRATABLE, keep_class_priors, write_calibration
from glider_sim.engine.vehicle import Vehicle
from glider_sim.gap import flight_check
from glider_sim.gap import hindcast as hc
from glider_sim.gap.calibrate import CONFLICT_Z, calibrate, parse_calibrate
from glider_sim.gap.cost import verdict_note
from glider_sim.gap.data import Measured, load_measured
from glider_sim.gap.flight_model import estimate_trim, pitch_gain_moment, static_pitch_per_battery
from glider_sim.gap.locate import locate, residual_shape
from glider_sim.gap.search import (
    AMBIGUITY_COS,
    AMBIGUITY_IC,
    CANDIDATE,
    CANDIDATES,
    DETECT_SIGMA,
    EXPLAIN_MIN,
    IC_THRESHOLD,
    UNITS,
    Evaluator,
    Search,
    input_history_spread,
    noise_floor,
    observable,
    progress,
    with_spread,
)
from glider_sim.gap.segment import segment

MAX_EFFECTS = 4
TRIM_HOURS = 1.0          # the trim is estimated on the record's first hour (a pilot trims on first dives)
SCREEN_KEEP = 3           # candidates fully fitted per round, after screening


def gap_size(rmse: dict, floors: dict) -> dict:
    """Per-channel gap: the RMS above the floor, sqrt(max(RMS² − floor², 0))."""
    return {c: math.sqrt(max(v ** 2 - floors[c] ** 2, 0.0)) for c, v in rmse.items() if c in floors}


@dataclass
class Found:
    """What the search named: (candidate, its winning trial, equivalent alternatives) per round, the
    effects mapping fitted, the per-round log and the ambiguous pairs."""
    accepted: list = field(default_factory=list)
    effects: dict = field(default_factory=dict)
    log: list = field(default_factory=list)
    ambiguous: list = field(default_factory=list)


def run_gap(measured: str | Path | Measured, vehicle: Vehicle, calibrate_names: str | tuple | None = None,
            show_progress: bool = False, cache_dir: str | Path | None = None,
            trim: dict | None = None) -> dict:
    """Run the steps except writing files; returns the result mapping (see `report.write`). `trim`: the
    deployment's trim values the calibration starts from (glider_sim.gap.calibrate.start_point)."""
    t_start = time.perf_counter()
    names = (parse_calibrate(calibrate_names) if isinstance(calibrate_names, (str, type(None)))
             else tuple(calibrate_names))
    # 1. align and segment
    m = measured if isinstance(measured, Measured) else load_measured(measured, vehicle, cache_dir)
    seg = segment(m)
    ctx = hc.make_context(m, vehicle, seg)
    ev = Evaluator(ctx)                                                               # 2. hindcast
    res_input = ev.residuals({}, full=True)
    run_input = ev.last_full_run
    spread_before = input_history_spread(ev, {})
    estimated = pilot_trim(m, vehicle, seg) if names and trim is None else None
    if estimated:
        trim = {n: estimated["values"][n] for n in estimated["start"]}
    calibration = calibrate(ev, names, noise_floor(ctx), show_progress, trim,     # 3. calibrate
                            estimated["stderr"] if estimated else None)
    if estimated and calibration:
        calibration["trim_estimate"] = estimated
    # the floor's high-frequency part comes from the baseline the search starts from
    res_cal = ev.residuals({}, full=True) if names else res_input
    run_cal = ev.last_full_run if names else run_input
    floors = noise_floor(ctx, res_cal, ev.basis)
    # a calibrated model that does not fly gets no effect named on top (flight_check); an uncalibrated one
    # is searched (the library's trim effects are its calibration) and judged with what was named
    flight = flight_check.check(ctx, run_cal, res_cal, with_spread(floors, spread_before))
    search = Search(ev, floors, show_progress)
    obs = observable(ctx, ev)
    obs.update(covered(vehicle, calibration))
    searched = flight["flies"] or not names
    found = search_library(ev, search, obs, floors, show_progress) if searched else Found()  # 5. search
    res_after = ev.residuals(found.effects, full=True)
    run_after = ev.last_full_run
    before, after = res_input.rmse(), res_after.rmse()
    # a gap is what lies above the floor and the spread of the model's replay over the input histories
    # the log admits (the search itself judges against the noise floor alone)
    spread_after = input_history_spread(ev, found.effects)
    if found.effects:
        flight = flight_check.check(ctx, run_after, res_after, with_spread(floors, spread_after))
    floor_b, floor_a = with_spread(floors, spread_before), with_spread(floors, spread_after)
    gap_b, gap_a = gap_size(before, floor_b), gap_size(after, floor_a)
    remaining = search.gap_channels(res_after, floor_a)
    named = named_effects(found.accepted) if flight["flies"] else []
    return {                                                                          # 4. locate, 6. report
        "named_effects": named, "rmse_before": before, "rmse_after": after,
        "rmse_after_calibration": res_cal.rmse() if names else None,
        "gap_before": gap_b, "gap_after": gap_a, "gap_shrink": gap_shrink(gap_b, gap_a, floors),
        "diverged_fraction_before": res_input.diverged_fraction(),
        "diverged_fraction_after": res_after.diverged_fraction(),
        "gap_shrink_per_channel": {c: (1.0 - gap_a.get(c, 0.0) / g if g > 0 else None)
                                   for c, g in gap_b.items()},
        "noise_floor": floors, "input_history_spread": {"before": spread_before, "after": spread_after},
        "gap_floor": {"before": floor_b, "after": floor_a}, "units": dict(UNITS),
        "calibration": calibration,
        "updated_vehicle": updated_vehicle_raw(vehicle, found.effects, calibration, m.source,
                                               flight["flies"]),
        "verdict": (verdict(named, remaining, bool(search.gap_channels(res_cal, floor_b)), found.ambiguous)
                    if flight["flies"] else flight_check.verdict(flight, bool(names)))
        + verdict_note(ctx.cost.stopped),
        "flies": flight["flies"], "flight": flight,
        "unexplained_channels": remaining, "gap_channels_before": search.gap_channels(res_input, floor_b),
        "residual_shape": [residual_shape(ctx, res_after, c, run_after) for c in remaining
                           if c != "position"],
        "ambiguous": found.ambiguous,
        "not_testable": {k: v for k, v in obs.items() if v is not None},
        "unmeasured_inputs": [ACTUATOR_COLUMNS[a] for a in vehicle.actuators
                              if not m.has(ACTUATOR_COLUMNS[a])],
        "locate_before": locate(ctx, res_input, run_input), "locate_after": locate(ctx, res_after, run_after),
        "segments": seg.count(), "search_log": found.log,
        "observer_phases": sorted({str(p) for p in ctx.seg.phase[ctx.yaw_gain > 0]}),  # turn-rate observer on
        "model_evaluations": ctx.evaluations, "simulated_s": ctx.seconds_simulated,
        "seconds": time.perf_counter() - t_start,
        "cost": ctx.cost.summary(time.perf_counter() - t_start),
        "_ctx": ctx, "_res_before": res_input, "_res_after": res_after, "_effects": found.effects,
        "_table_before": hc.hindcast_table(ctx, run_input, hc.model_spec(vehicle, {})),
        "_table_after": hc.hindcast_table(ctx, run_after, ev.spec(found.effects)),
    }


def masses_agree(t, vehicle: Vehicle) -> bool:
    """False where the pitch fit's battery gain T2 rejects the vehicle's static one, −m_battery/Σ m z
    (beyond CONFLICT_Z standard errors): the masses, and so the righting moment that pitch_gain_moment
    takes from the vehicle file, are not this glider's, and a K_M fitted to T1 would stand in for their
    error. Where the battery does not move (T2 not fitted) there is nothing to test them on."""
    if not t.t2_fitted:
        return True
    return abs(t.pitch_fit["T2"] - static_pitch_per_battery(vehicle)) <= CONFLICT_Z * t.pitch_stderr["T2"]


def pilot_trim(m: Measured, vehicle: Vehicle, seg) -> dict | None:
    """The deployment's trim as a pilot finds it from the first dives: flight_model.estimate_trim on the
    steady dive and climb rows of the record's first TRIM_HOURS (the whole record if those hold too few).
    Returns its values and standard errors (with K_M, the pitch-moment slope that reproduces the pitch
    fit's pump-to-pitch gain T1 in the 6-DOF steady glide, flight_model.pitch_gain_moment, where the
    vehicle's masses agree with the pitch fit's battery gain: masses_agree), the values the
    calibration starts from (`start`: the ones with a prior in the vehicle file, so calibratable here), the
    pitch fit and the rows and dives used;
    None if the record has no steady dives and climbs at all."""
    first = m.t <= m.t[0] + 3600.0 * TRIM_HOURS
    for rows in (first, None):
        try:
            t = estimate_trim(m, vehicle, rows=rows)
            break
        except ConfigError:
            continue
    else:
        return None
    legs = {}
    for p in ("dive", "climb"):          # the dives (climbs) with at least one row used
        phase = seg.phase == p
        leg = np.cumsum(np.diff(phase.astype(int), prepend=0) == 1)
        legs[p] = len(np.unique(leg[t.pitch_rows & phase]))
    used = m.t[t.pitch_rows]
    values, stderr = dict(t.values), dict(t.stderr)
    if "K_M" in vehicle.priors and masses_agree(t, vehicle):   # T1 measures the pitch-moment slope
        pump = float(np.nanmedian(np.abs(m.col("pump_cc")[t.pitch_rows])))
        try:
            values["K_M"], stderr["K_M"] = pitch_gain_moment(vehicle, t.pitch_fit["T1"],
                                                             t.pitch_stderr["T1"], pump, t.density_kgm3,
                                                             t.values["neutral_volume_m3"])
        except ConfigError:
            pass                         # no K_M reproduces T1: the calibration starts K_M at its prior
    def floats(d):
        return {k: float(v) for k, v in d.items()}
    return {"values": floats(values), "stderr": floats(stderr),
            "start": [n for n in values if n in vehicle.priors],
            "pitch_fit": floats(t.pitch_fit), "pitch_stderr": floats(t.pitch_stderr),
            "t2_fitted": bool(t.t2_fitted), "rows": int(t.pitch_rows.sum()),
            "dives": legs["dive"], "climbs": legs["climb"], "hours": float((used[-1] - m.t[0]) / 3600.0),
            "whole_record": rows is None, "density_kgm3": float(t.density_kgm3),
            "w_rms_mps": float(t.w_rms_mps), "pitch_rms_deg": float(t.pitch_rms_deg)}


def covered(vehicle: Vehicle, calibration: dict) -> dict:
    """Library effects the search leaves out: those the vehicle already carries (their size is a calibration
    matter) and those a calibrated parameter makes redundant (a trim mismatch is calibrated, not named)."""
    out = {name: "carried by the vehicle file" for name in vehicle.effects}
    for name in calibration.get("values", {}):
        for effect in CALIBRATABLE[name].covers:
            out[effect] = f"calibrated as {name}"
    return out


def gap_shrink(gap_before: dict, gap_after: dict, floors: dict) -> float:
    """1 − (total gap after / before), each the root sum of squares of the channel gaps in floor units."""
    tot_b = sum((g / floors[c]) ** 2 for c, g in gap_before.items())
    tot_a = sum((gap_after.get(c, 0.0) / floors[c]) ** 2 for c in gap_before)
    return 1.0 - math.sqrt(tot_a / tot_b) if tot_b > 0 else 0.0


def search_library(ev: Evaluator, search: Search, obs: dict, floors: dict,
                   show_progress: bool = False) -> Found:
    """Step 5: the greedy search. Each round fits every testable candidate not yet named, names the best
    that passes (unless another explains the data as well the same way: ambiguous), refits all named
    jointly, and starts again from the new reference run."""
    found = Found()
    cur = ev.residuals(found.effects)
    while len(found.accepted) < MAX_EFFECTS:
        gaps = search.gap_channels(cur)
        if not gaps:
            break
        todo = [c for c in CANDIDATES if c.name not in found.effects and obs[c.name] is None]
        trials = search_round(search, found.effects, cur, gaps, todo, floors, len(found.accepted) + 1,
                              show_progress)

        def best_passing(key):
            ranked = sorted([t for t in trials if t[key]], key=lambda t: t["delta_ic"])
            return next((t for t in ranked if confirmed_outside_fit(ev, found.effects, t, floors)), None)
        # nothing explains the flight gap: the flight channels have priority, not a veto
        best = best_passing("passes") or best_passing("passes_any_channel")
        found.log.append([{k: (v if k != "fit" else {"params": v.params[t["name"]], "nfev": v.nfev})
                           for k, v in t.items()} for t in trials])     # with explained_outside_fit
        if best is None:
            break
        alternatives = equivalent_alternatives(search, cur, trials, best)
        cand = CANDIDATE[best["name"]]
        found.accepted.append((cand, best, alternatives))
        if alternatives:
            found.ambiguous.append({"chosen": cand.name, "equivalent": [a["name"] for a in alternatives],
                                    "delta_ic": {t["name"]: t["delta_ic"] for t in [best] + alternatives},
                                    "params": {t["name"]: t["fit"].params[t["name"]]
                                               for t in [best] + alternatives}})
        found.effects.update(best["fit"].params)
        if len(found.accepted) > 1:
            found.effects = joint_refit(search, found.accepted, found.effects)
        ev.reference(found.effects)
        search.refresh(found.effects)
        cur = ev.residuals(found.effects)
    return found


def search_round(search: Search, effects: dict, cur, gaps: list, todo: list, floors: dict, number: int,
                 show_progress: bool) -> list:
    """One round: a short least-squares screening of every candidate, then full fits of the best
    SCREEN_KEEP (and of every discrete one: its smooth screening model misses the step pattern)."""
    w = search.weights(cur)
    context = (search.rss(cur), search.excess(cur), gaps, floors)
    screened = []
    for cand in progress(todo, f"screen round {number}", enabled=show_progress):
        fit = search.fit(effects, [cand], weights=w, quick=True)
        if fit.ok:
            screened.append(judge(search, cand, fit, *context))
    screened.sort(key=lambda t: t["delta_ic"])
    keep = screened[:SCREEN_KEEP] + [t for t in screened[SCREEN_KEEP:] if CANDIDATE[t["name"]].discrete]
    trials = []
    for t in progress(keep, f"fit round {number}", enabled=show_progress):
        fit = search.fit(effects, [CANDIDATE[t["name"]]], weights=w)
        if fit.ok:
            trials.append(judge(search, CANDIDATE[t["name"]], fit, *context))
    return trials + [dict(t, passes=False, passes_any_channel=False, screened_out=True)
                     for t in screened if t not in keep]


def confirmed_outside_fit(ev: Evaluator, effects: dict, trial: dict, floors: dict) -> bool:
    """Cross-validation of a passing candidate on the hindcast windows its fit did not use (a long record
    is fitted on a subset): on the flight channels it explained, it must explain at least EXPLAIN_MIN of
    their excess there too, in the full runs with and without it. An apparent explanation that comes
    from the fit windows alone (a tiny change that a chaotic stretch, e.g. a near-neutral brake, turns
    into a large one) does not carry over. Position-only candidates and records fitted whole pass."""
    channels = [c for c, f in trial["explained"].items() if f >= EXPLAIN_MIN and c in hc.DYNAMIC_CHANNELS]
    if not channels or len(ev.fit_index) == len(ev.ctx.windows.starts):
        return True
    before = ev.residuals(effects, full=True)
    after = ev.residuals({**effects, **trial["fit"].params}, full=True)
    trial["explained_outside_fit"] = {}
    for c in channels:
        outside = [~np.isin(r.window[c], ev.fit_index) for r in (before, after)]
        if not outside[0].any():
            continue
        b, a = (float(np.nanmean(r.values[c][o] ** 2)) - floors[c] ** 2
                for r, o in zip((before, after), outside))
        # no excess there at all: the fit windows' excess was local, so nothing confirms the candidate
        trial["explained_outside_fit"][c] = 1.0 - max(a, 0.0) / b if b > 0 else 0.0
    held = trial["explained_outside_fit"]
    return not held or max(held.values()) >= EXPLAIN_MIN


def judge(search: Search, cand, fit, cur_rss: dict, cur_excess: dict, gaps: list, floors: dict) -> dict:
    """The three tests of a fitted candidate: ΔIC < −IC_THRESHOLD, at least EXPLAIN_MIN of the excess on a
    gap channel explained (the flight channels first: dead reckoning depends on the flight model; a
    candidate that explains only the position passes_any_channel, named when no candidate explains a
    flight gap), and a Wald statistic of its magnitudes of at least DETECT_SIGMA."""
    d_ic = sum(search.n_eff[c] * math.log(max(fit.rss[c], 1e-300) / max(cur_rss[c], 1e-300))
               for c in search.channels) + len(cand.params) * math.log(sum(search.n_eff.values()))
    new_excess = {c: max(fit.rss[c] / search.n_rows[c] - floors[c] ** 2, 0.0) for c in search.channels}
    explained = {c: 1.0 - new_excess[c] / cur_excess[c] for c in gaps if cur_excess[c] > 0}
    p, se = fit.params[cand.name], fit.stderr[cand.name]
    z = math.sqrt(sum((p[k] / se[k]) ** 2 if se[k] > 0 else math.inf for k in cand.magnitudes))
    flight_gaps = [c for c in gaps if c != "position"]
    target = [c for c in explained if c in flight_gaps] if flight_gaps else list(explained)
    strong = d_ic < -IC_THRESHOLD and z >= DETECT_SIGMA
    passes = strong and max((explained[c] for c in target), default=0.0) >= EXPLAIN_MIN
    passes_any = strong and max(explained.values(), default=0.0) >= EXPLAIN_MIN
    return {"name": cand.name, "fit": fit, "delta_ic": d_ic, "explained": explained, "z": z, "passes": passes,
            "passes_any_channel": passes_any}


def equivalent_alternatives(search: Search, cur, trials: list, best: dict) -> list:
    """Other fully fitted candidates (passing or not) within AMBIGUITY_IC of the best that change the
    residuals the same way (cosine > AMBIGUITY_COS): the data do not separate them."""
    base_vec = search.normalised(cur)

    def same_change(a, b):
        da, db = a["fit"].vec - base_vec, b["fit"].vec - base_vec
        return float(da @ db) / (np.linalg.norm(da) * np.linalg.norm(db) + 1e-300) > AMBIGUITY_COS
    return [t for t in trials if t is not best and not t.get("screened_out")
            and t["delta_ic"] - best["delta_ic"] < AMBIGUITY_IC and same_change(best, t)]


def joint_refit(search: Search, accepted: list, effects: dict) -> dict:
    """Refit everything named so far jointly (discrete effects held); returns the new effects mapping
    and updates each accepted trial's parameters and, where finite, standard errors."""
    cands = [a[0] for a in accepted if not a[0].discrete]
    held = {a[0].name: effects[a[0].name] for a in accepted if a[0].discrete}
    if not cands:
        return effects
    joint = search.fit(held, cands,
                       x0=np.concatenate([[effects[c.name][p] for p in c.params] for c in cands]))
    if not joint.ok:
        return effects
    joint.params.update(held)
    for cand, trial, _ in accepted:
        if cand.discrete:
            continue
        trial["fit"].params[cand.name] = joint.params[cand.name]
        se = joint.stderr[cand.name]
        if all(math.isfinite(v) for v in se.values()):
            trial["fit"].stderr[cand.name] = se
        else:       # entangled with an ambiguous pair: keep the stderr given the others
            trial["fit"].stderr_conditional = True
    return dict(joint.params)


def named_effects(accepted: list) -> list:
    """The accepted effects without an equivalent alternative (those are reported as ambiguous)."""
    named = []
    for cand, best, alts in accepted:
        fit = best["fit"]
        if alts:
            continue
        named.append({"name": cand.name, "params": fit.params[cand.name], "stderr": fit.stderr[cand.name],
                      "stderr_conditional": bool(getattr(fit, "stderr_conditional", False)),
                      "evidence": {"delta_ic": best["delta_ic"], "explained_fraction": best["explained"],
                                   "min_z": best["z"]},
                      "equivalent_alternatives": [{"name": a["name"], "params": a["fit"].params[a["name"]],
                                                   "delta_ic": a["delta_ic"]} for a in alts]})
    return named


def verdict(named: list, remaining: list, gap_after_calibration: bool, ambiguous: list) -> str:
    if not named and not gap_after_calibration:
        text = "no significant gap: the model matches the data within the noise floor; no effect named"
    elif remaining:
        text = ("unexplained residual on " + ", ".join(remaining) +
                (" after naming " + ", ".join(n["name"] for n in named) if named else "") +
                ": no effect in the library explains it (see residual_shape)")
    else:
        text = "named " + ", ".join(n["name"] for n in named) if named else "nothing named"
    if ambiguous:
        text += ("; ambiguous (not separable on this data, the best fit is in the updated vehicle): " +
                 "; ".join(f"{a['chosen']} ≈ {', '.join(a['equivalent'])}" for a in ambiguous))
    return text


def updated_vehicle_raw(vehicle: Vehicle, effects: dict, calibration: dict, source: str = "",
                        flies: bool = True) -> dict:
    """The input vehicle YAML mapping with calibrated values written and the named effects enabled; its
    priors unchanged (the class's, keep_class_priors) and the deployment's trim and calibration beside
    them in a `deployment:` block."""
    raw = copy.deepcopy(vehicle.raw)
    write_calibration(raw, vehicle, calibration.get("values", {}))
    keep_class_priors(raw, vehicle)
    if calibration:
        raw["deployment"] = {
            "data": str(source), "flies": bool(flies), "trim": dict(calibration["trim"]),
            **({"trim_estimate": {k: calibration["trim_estimate"][k] for k in ("values", "stderr", "rows",
                                                                               "dives", "climbs", "hours")}}
               if "trim_estimate" in calibration else {}),
            "calibrated": {n: {"value": calibration["values"][n], "sd": calibration["posterior_sd"][n]}
                           for n in calibration["fitted"]},
            "held": sorted(calibration["held"]),
            "priors_rejected": {n: {k: e[k] for k in ("prior", "prior_sd", "data", "data_sd", "widened_sd",
                                                       "value")} for n, e in calibration["rejected"].items()}}
    eff = dict(raw.get("effects") or {})
    for name, params in effects.items():
        eff[name] = {k: float(v) for k, v in params.items()}
    if eff:
        raw["effects"] = eff
    return raw
