"""Steps 6-8: write DIR/vehicle_updated.yaml, DIR/report.md with PNG plots, and the JSON summary."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import yaml

from glider_sim.gap import hindcast as hc
from glider_sim.gap.cost import too_stiff
from glider_sim.gap.flight_model import hindcast_products

PUBLIC_KEYS = ("named_effects", "rmse_before", "rmse_after", "rmse_after_calibration", "gap_before",
               "gap_after", "gap_shrink", "gap_shrink_per_channel", "diverged_fraction_before",
               "diverged_fraction_after", "noise_floor", "input_history_spread", "gap_floor", "units",
               "calibration", "updated_vehicle", "verdict", "flies", "flight",
               "unexplained_channels", "gap_channels_before", "residual_shape", "ambiguous", "not_testable",
               "unmeasured_inputs", "segments", "model_evaluations", "simulated_s", "seconds", "cost",
               "locate_before", "locate_after", "flight_model")


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def summary(result: dict, out_dir: str | Path | None = None) -> dict:
    """The JSON object of `--json` (updated_vehicle is the path of the YAML written, if any)."""
    out = {k: result.get(k) for k in PUBLIC_KEYS}
    if out_dir is not None:
        out["updated_vehicle"] = str(Path(out_dir) / "vehicle_updated.yaml")
        out["report"] = str(Path(out_dir) / "report.md")
    return _clean(out)


def flight_model_summary(result: dict) -> dict:
    """The flight products' model (the pitch-driven steady glide: fast, and independent of the 6-DOF)
    with its vertical water velocity RMS and means, or why it could not be run."""
    ctx: hc.Context = result["_ctx"]
    products, sources = hindcast_products(ctx.m, ctx.vehicle, "steady")
    if products is None:
        return sources["flight_model"]
    st = products.stats()
    return {"model": products.name, "w_water_rms_mps": st["all"]["rms_mps"],
            "w_water_mean_dive_mps": st["dive"]["mean_mps"],
            "w_water_mean_climb_mps": st["climb"]["mean_mps"],
            "neutral_volume_m3": products.params.volume, "K_D0": products.params.K_D0}


def write(result: dict, out_dir: str | Path, title: str = "Model-gap report") -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.setdefault("flight_model", flight_model_summary(result))
    with open(out / "vehicle_updated.yaml", "w") as fh:
        fh.write(f"# written by glider-sim gap: {result['verdict']}\n")
        yaml.safe_dump(_clean(result["updated_vehicle"]), fh, sort_keys=False)
    plots = _plots(result, out)
    (out / "report.md").write_text(_markdown(result, plots, title))
    with open(out / "summary.json", "w") as fh:
        json.dump(summary(result, out), fh, indent=1)
    return summary(result, out)


def _fmt(v, unit=""):
    if v is None:
        return "–"
    if isinstance(v, float):
        a = abs(v)
        s = f"{v:.3g}" if (a >= 1e-3 or a == 0) else f"{v:.3e}"
        return s + (f" {unit}" if unit else "")
    return str(v)


def _markdown(r: dict, plots: list, title: str) -> str:
    ctx: hc.Context = r["_ctx"]
    m = ctx.m
    U = r["units"]
    L = [f"# {title}", "", f"**Verdict:** {r['verdict']}", ""]
    L += flight_lines(r.get("flight"))
    fmod = r.get("flight_model") or {}
    if "model" in fmod:
        L += [f"**Flight products** (speed through water, angle of attack, vertical water velocity): "
              f"{fmod['model']}; w_water RMS {_fmt(fmod['w_water_rms_mps'], 'm/s')}, mean on dives "
              f"{_fmt(fmod['w_water_mean_dive_mps'], 'm/s')}, on climbs "
              f"{_fmt(fmod['w_water_mean_climb_mps'], 'm/s')}.",
              ""]
    elif fmod:
        L += [f"**Flight products**: the pitch-driven model was not run ({fmod.get('not_used')}).", ""]
    L += ["## Data", "",
          f"- source: `{m.source}` ({m.meta.get('source', '')})",
          f"- {len(m.t)} rows at {m.dt:.3g} s, {(m.t[-1] - m.t[0]) / 3600:.2f} h; GPS fixes: {len(m.fix_t)}",
          "- segments: " + ", ".join(f"{k} {v}" for k, v in r["segments"].items()),
          f"- hindcast windows: {len(ctx.windows.starts)} (≤ {hc.WINDOW_S:.0f} s, re-initialised from the "
          f"measured depth and heading; dynamic channels use steady rows only)",
          "- channels measured: " + ", ".join(c for c in ("depth_m", "pitch_deg", "roll_deg", "heading_deg",
                                                          "pump_cc", "battery_mm", "wingtip_deg",
                                                          "roll_mass_mm",
                                                          "density_kgm3", "temperature_c", "speed_mps",
                                                          "altitude_m") if m.has(c)),
          ""]
    if r["calibration"]:
        L += calibration_table(r["calibration"], ctx.vehicle)
    L += ["## Named effects", ""]
    if r["named_effects"]:
        L += ["| effect | parameters (± 1σ) | ΔIC | residual explained |", "|---|---|---|---|"]
        for n in r["named_effects"]:
            ps = ", ".join(f"{k} = {_fmt(v)}" + (f" ± {_fmt(n['stderr'][k])}" if k in n["stderr"] else "")
                           for k, v in n["params"].items() if k in n["stderr"])
            ex = ", ".join(f"{c} {100 * v:.0f}%" for c, v in n["evidence"]["explained_fraction"].items())
            L.append(f"| `{n['name']}` | {ps} | {n['evidence']['delta_ic']:.1f} | {ex} |")
            for a in n["equivalent_alternatives"]:
                L.append(f"| ↳ equivalent: `{a['name']}` | {a['params']} | {a['delta_ic']:.1f} | "
                         "not separable on this data |")
        L.append("")
    else:
        L += ["None.", ""]
    L += ["## Gap before and after", "",
          "| channel | noise floor | with input spread, before / after | RMSE before | RMSE after "
          "| gap shrink |",
          "|---|---|---|---|---|---|"]
    gf = r["gap_floor"]
    for c, v in r["rmse_before"].items():
        s = r["gap_shrink_per_channel"].get(c)
        L.append(f"| {c} [{U.get(c, '')}] | {_fmt(r['noise_floor'].get(c))} | {_fmt(gf['before'].get(c))} / "
                 f"{_fmt(gf['after'].get(c))} | {_fmt(v)} | {_fmt(r['rmse_after'].get(c))} | "
                 f"{'–' if s is None else f'{100 * s:.0f}%'} |")
    L += ["", "A gap is the RMS above the noise floor and the model's input spread in quadrature (the spread "
              "of its replay over the input histories the log cannot tell apart: when between two rows an "
              "actuator moved, and a stepper's missed-pulse phase).",
          "", f"Total gap shrink (RMS above that floor, in noise-floor units, over all channels): "
              f"**{100 * r['gap_shrink']:.0f}%**.", ""]
    if r["diverged_fraction_before"] or r["diverged_fraction_after"]:
        L += [f"Hindcast rows lost to a diverging model (window abandoned, RMSE over the rest): before "
              f"{100 * r['diverged_fraction_before']:.0f}%, after {100 * r['diverged_fraction_after']:.0f}%.",
              ""]
    if r.get("rmse_after_calibration"):
        after_cal = ", ".join(f"{c} {_fmt(v)}" for c, v in r["rmse_after_calibration"].items())
        L += ["RMSE after calibration only: " + after_cal, ""]
    L += ["## Where the model and the data disagree (before)", "",
          "Depth and heading are analysed as rates (per minute). Correlations are Pearson's r.", ""]
    L += _locate_table(r["locate_before"])
    if r["residual_shape"]:
        L += ["## Unexplained residual: its shape", "",
              "Sparse fit (orthogonal matching pursuit) on generic terms; standardised regressors.", ""]
        for s in r["residual_shape"]:
            terms = ", ".join(f"{t['coefficient']:+.3g}·{t['term']}" for t in s["terms"])
            L.append(f"- **{s['channel']}**{' rate' if s.get('unit') else ''}: {terms} "
                     f"(explains {100 * s['explained']:.0f}% of its variance)")
        L.append("")
    if r["ambiguous"]:
        L += ["## Ambiguity", ""]
        for a in r["ambiguous"]:
            equivalent = ", ".join(f"`{e}`" for e in a["equivalent"])
            L.append(f"- `{a['chosen']}` and {equivalent} explain the data about "
                     f"equally well (ΔIC {a['delta_ic']}); the data do not separate them.")
        L.append("")
    if r["unmeasured_inputs"]:
        L += ["## Inputs not measured", "", "Held at neutral (0) in the hindcast: " +
              ", ".join(f"`{c}`" for c in r["unmeasured_inputs"]) +
              ". A gap they cause may be mistaken for an effect.", ""]
    if r["not_testable"]:
        L += ["## Effects this dataset cannot show", ""]
        L += [f"- `{k}`: {v}" for k, v in r["not_testable"].items()]
        L.append("")
    L += ["## Search log", "", "ΔIC of the best candidates in each greedy round (negative = better).", ""]
    for i, rnd in enumerate(r["search_log"], 1):
        top = sorted(rnd, key=lambda t: t["delta_ic"])[:5]
        ranked = (f"`{t['name']}` {t['delta_ic']:.1f}" + (" ✓" if t["passes"] else "") for t in top)
        L.append(f"- round {i}: " + "; ".join(ranked))
    L += ["", f"{r['model_evaluations']} model evaluations ({r['simulated_s'] / 3600:.1f} h simulated) "
              f"in {r['seconds']:.1f} s.", ""]
    if r.get("cost"):
        L += cost_lines(r["cost"])
    if plots:
        L += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    return "\n".join(L)


def cost_lines(cost: dict) -> list[str]:
    """The report's cost section: evaluations, simulated and wall seconds, the slowest run and the runs the
    step budget stopped (gap.cost)."""
    L = ["## Cost", "", f"- {cost['model_evaluations']} model evaluations, "
         f"{cost['simulated_s']:,.0f} s simulated, {cost['wall_s']:.1f} s wall "
         f"({cost['kernel_wall_s']:.1f} s in the kernel, {cost['kernel_steps']:,} substeps, "
         f"{cost['steps_per_simulated_s']:.2f} per simulated second; budget {cost['step_budget_per_s']:g})"]
    s = cost["slowest_run"]
    if s:
        L.append(f"- slowest run: {s['run']} run of {s['windows']} windows, {s['wall_s']:.2f} s wall, "
                 f"{s['steps']:,} substeps; heaviest window {s['heaviest_window']} "
                 f"({s['heaviest_window_phase']}, t = {s['heaviest_window_t_s']:,.0f} s, "
                 f"{s['heaviest_window_steps']:,} substeps)")
    n = cost["budget_stopped_runs"]
    L.append(f"- runs stopped by the step budget: {n}" if n else "- no run reached the step budget")
    L += [f"  - {stop['run']} run: {too_stiff(stop)} ({stop['phase']})" for stop in cost["budget_stopped"]]
    return L + [""]


def flight_lines(f: dict | None) -> list[str]:
    """The flight check (glider_sim.gap.flight_check) as a short section."""
    if not f:
        return []
    means = (("dives", "w_water_mean_dive_mps"), ("climbs", "w_water_mean_climb_mps"))
    w = [f"{k} {_fmt(f[key], 'm/s')}" for k, key in means if f[key] is not None]
    return ["## Does the model fly?", "",
            f"- {'yes' if f['flies'] else '**no**'}: depth-rate RMSE {_fmt(f['depth_rate_rmse_mps'], 'm/s')} "
            f"(allowed {_fmt(f['depth_rate_allowed_mps'], 'm/s')}; measured depth rate "
            f"{_fmt(f['measured_depth_rate_rms_mps'], 'm/s')} RMS), "
            f"pitch RMSE {_fmt(f['pitch_rmse_deg'], '°')} "
            f"(allowed {_fmt(f['pitch_allowed_deg'], '°')}), over {f['rows']} steady rows of the calibrated "
            "6-DOF hindcast",
            *pitch_floor_line(f),
            f"- modelled speed through water {_fmt(f['speed_model_mps'], 'm/s')} (mean)"
            + (f", measured {_fmt(f['speed_measured_mps'], 'm/s')}" if f["speed_measured_mps"] is not None
               else ""),
            "- mean vertical water velocity (measured − modelled depth rate, + up): " + ", ".join(w), ""]


def pitch_floor_line(f: dict) -> list[str]:
    """The pitch against the data's own noise floor (flight_check.pitch_noise_floor), where it was found."""
    floor = f.get("pitch_noise_floor_deg")
    if floor is None or not math.isfinite(floor) or f.get("pitch_rmse_deg") is None:
        return []
    means = [f.get("pitch_mean_dive_deg"), f.get("pitch_mean_climb_deg")]
    return [f"- pitch RMSE {_fmt(f['pitch_rmse_deg'], '°')} against the pitch noise floor {_fmt(floor, '°')} "
            "(the measured pitch about its own smooth fit per steady run, and the hindcast resolution): "
            f"{'within' if f.get('pitch_within_floor') else '**not within**'}; mean misfit on dives / climbs "
            + " / ".join("–" if v is None else _fmt(v, "°") for v in means)]


def rejected_lines(cal: dict) -> list[str]:
    """One line per prior the data rejected: 'trim: data reject the prior, neutral volume 0.0716 → 0.0728'."""
    out = []
    for name, e in cal.get("rejected", {}).items():
        kind = "trim" if name in cal.get("trim", {}) else "calibration"
        spread = f"{100 * e['prior_sd']:.0f} %" if e["dist"] == "lognormal" else _fmt(e["prior_sd"])
        wide = f"{100 * e['widened_sd']:.0f} %" if e["dist"] == "lognormal" else _fmt(e["widened_sd"])
        out.append(f"{kind}: data reject the prior, {name} {e['prior']:.5g} → {e['value']:.5g} "
                   f"(prior ± {spread}, the data's own estimate {e['data']:.5g} ± {_fmt(e['data_sd'])}, "
                   f"{e['distance']:.1f} combined sd away; prior widened to ± {wide})")
    return out


def trim_estimate_line(cal: dict) -> list[str]:
    """The trim the calibration started from when the workflow estimated it (workflow.pilot_trim)."""
    e = cal.get("trim_estimate")
    if not e:
        return []
    where = "the whole record" if e["whole_record"] else f"the first {e['hours']:.2f} h"
    return [f"trim estimated on {where} ({e['rows']} steady rows, {e['dives']} dives, {e['climbs']} climbs; "
            "the pitch fit and vertical-velocity balance of flight_model.estimate_trim, K_M from the "
            "pitch fit's T1 by flight_model.pitch_gain_moment): "
            + ", ".join(f"{n} {v:.6g} ± {e['stderr'][n]:.2g}" for n, v in e["values"].items())
            + "; the calibration starts from " + ", ".join(e["start"])]


def calibration_lines(cal: dict) -> list[str]:
    """One line per calibrated parameter: prior -> posterior ± sd, or why it is held at its prior; first
    the priors the data rejected and the deployment's trim."""
    out = trim_estimate_line(cal) + rejected_lines(cal)
    if cal.get("trim"):
        out.append("trim of this deployment: " + ", ".join(f"{n} {_fmt(v)}" for n, v in cal["trim"].items()))
    for name in cal["values"]:
        p = cal["prior"][name]
        spread = f"{100 * p['sd']:.0f} %" if p["dist"] == "lognormal" else _fmt(p["sd"])
        head = f"{name}: prior {_fmt(p['value'])} ± {spread}"
        if name in cal["held"]:
            out.append(f"{head}; {cal['held'][name]}")
        else:
            flag = " (AT ITS BOUND)" if name in cal["at_bound"] else ""
            out.append(f"{head} -> {_fmt(cal['values'][name])} ± {_fmt(cal['posterior_sd'][name])}{flag}")
    for c in cal["correlations"]:
        out.append(f"posterior correlation {c['a']} ~ {c['b']}: {c['rho']:+.2f}")
    return out


def calibration_table(cal: dict, vehicle) -> list[str]:
    L = ["## Calibration (`--calibrate`, MAP with the vehicle's priors)", ""]
    rej = rejected_lines(cal)
    L += ([f"- {line}" for line in rej] + [""]) if rej else ["The data reject none of the priors.", ""]
    L += [line + "." for line in trim_estimate_line(cal)] + ([""] if cal.get("trim_estimate") else [])
    if cal.get("trim"):
        L += ["Trim of this deployment (written under `deployment:` in vehicle_updated.yaml; the priors stay "
              "the class's): " + ", ".join(f"{n} {_fmt(v)}" for n, v in cal["trim"].items()), ""]
    L += ["| parameter | prior (± 1σ) | posterior (± 1σ) | note |", "|---|---|---|---|"]
    for name in cal["values"]:
        p = cal["prior"][name]
        spread = f"{100 * p['sd']:.0f} %" if p["dist"] == "lognormal" else _fmt(p["sd"])
        if name in cal["held"]:
            L.append(f"| {name} | {_fmt(p['value'])} ± {spread} | – | {cal['held'][name]} |")
        else:
            note = "**at its bound**" if name in cal["at_bound"] else ""
            L.append(f"| {name} | {_fmt(p['value'])} ± {spread} | {_fmt(cal['values'][name])} ± "
                     f"{_fmt(cal['posterior_sd'][name])} | {note} |")
    L.append("")
    if cal["correlations"]:
        L += ["Posterior correlations beyond ±0.9: " + ", ".join(
            f"{c['a']} ~ {c['b']} {c['rho']:+.2f}" for c in cal["correlations"]), ""]
    source = {n: vehicle.priors[n].source for n in cal["values"] if n in vehicle.priors}
    L += ["Prior sources: " + "; ".join(f"{n}: {s}" for n, s in source.items()), ""]
    return L


def _locate_table(loc: dict) -> list:
    L = []
    for c, e in loc.items():
        if c == "position":
            L.append(f"- **position** (GPS pairs {e['pairs']}): RMSE {_fmt(e['rmse'])} m, mean north "
                     f"{_fmt(e['mean_north'])} m, mean east {_fmt(e['mean_east'])} m")
            continue
        unit = e.get("unit", "")
        ph = ", ".join(f"{p} {_fmt(v['rmse'])} (mean {_fmt(v['mean'])})" for p, v in e["by_phase"].items())
        dp = ", ".join(f"{b}: {_fmt(v['mean'])}" for b, v in e["by_depth"].items())
        co = ", ".join(f"{k} {v:+.2f}"
                       for k, v in sorted(e["correlation"].items(), key=lambda kv: -abs(kv[1])))
        name = c + (" rate " + unit if unit else "")
        L.append(f"- **{name}**: RMSE {_fmt(e['rmse'])}, mean {_fmt(e['mean'])}; "
                 f"by phase: {ph}; mean by depth: {dp}; correlation: {co}")
    return L + [""]


def _plots(r: dict, out: Path) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ctx: hc.Context = r["_ctx"]
    m = ctx.m
    names = []
    series = [("depth_m", "depth [m]"), ("pitch_deg", "pitch [deg]"), ("roll_deg", "roll [deg]"),
              ("heading_deg", "heading [deg]")]
    series = [s for s in series if m.has(s[0])]
    fig, axes = plt.subplots(len(series), 1, figsize=(10, 2.2 * len(series)), sharex=True, squeeze=False)
    th = (m.t - m.t[0]) / 3600.0
    for ax, (col, label) in zip(axes[:, 0], series):
        ax.plot(th, m.col(col), ".", ms=1.5, color="0.4", label="measured")
        for key, color, name in (("_table_before", "tab:red", "model before"),
                                 ("_table_after", "tab:blue", "model after")):
            tab = r.get(key)
            if tab:
                tt = (np.array([row["time_s"] for row in tab]) - m.t[0]) / 3600.0
                y = np.array([row[col] for row in tab], float)
                if col == "heading_deg":                  # no lines across the 360/0 wrap
                    y[np.abs(np.diff(y, prepend=y[0])) > 180.0] = np.nan
                ax.plot(tt, y, "-", lw=0.8, color=color, label=name)
        ax.set_ylabel(label)
        if col == "depth_m":
            ax.invert_yaxis()
    axes[0, 0].legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("time [h]")
    fig.suptitle("Measured vs hindcast (windows re-initialised from the measured state)")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.94, hspace=0.12)   # (tight_layout: 0.35 s)
    fig.savefig(out / "hindcast.png", dpi=80)
    plt.close(fig)
    names.append("hindcast.png")
    chans = [c for c in ("depth", "pitch", "roll", "heading", "speed", "surface_depth")
             if c in r["_res_before"].values]
    if chans:
        fig, axes = plt.subplots(len(chans), 2, figsize=(10, 2.0 * len(chans)), squeeze=False)
        for i, c in enumerate(chans):
            for res, color, name in ((r["_res_before"], "tab:red", "before"),
                                     (r["_res_after"], "tab:blue", "after")):
                if c not in res.values:
                    continue
                rows, v = res.rows[c], res.values[c]
                axes[i, 0].plot(v, ctx.depth_ref[rows], ".", ms=1.5, color=color, label=name)
                axes[i, 1].plot((m.t[rows] - m.t[0]) / 3600.0, v, ".", ms=1.5, color=color, label=name)
            axes[i, 0].invert_yaxis()
            axes[i, 0].set_ylabel("depth [m]")
            axes[i, 0].set_xlabel(f"{c} residual [{r['units'][c]}]")
            axes[i, 1].set_ylabel(f"{c} [{r['units'][c]}]")
        axes[0, 1].legend(fontsize=7)
        axes[-1, 1].set_xlabel("time [h]")
        fig.suptitle("Residual (model − measured) vs depth and vs time")
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.05, top=0.95, hspace=0.45, wspace=0.25)
        fig.savefig(out / "residuals.png", dpi=80)
        plt.close(fig)
        names.append("residuals.png")
    return names
