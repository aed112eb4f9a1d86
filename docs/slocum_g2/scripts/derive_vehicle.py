"""The derived numbers of config/vehicles/slocum_g2_shallow.yaml, and the checks of that file.

1. Hydrodynamic K-coefficients from gliderflight's parameterisation and the peer's Cd0.
2. Trim masses from the peer's pitch relation: BG from T2, the CG offset from T3, and the pitch
   moment K_M that reproduces T1 in the 6-DOF steady glide (root finding on glider_sim.engine.steady).
3. Steady glides of the file against the peer's relation, the steady model and the comet data.
4. The lateral CG offset behind comet's −10° roll, and the turn it causes without the rudder.
5. The proposed rudder (derivation.md §5) prototyped on the engine as a library: the kernel's own
   right-hand side plus the rudder's generalised force, I⁻¹[ΔF; ΔT]; steady spirals solved for
   (u, v, w, φ, θ, ψ̇) as glider_sim.engine.steady does. K_q3 is fitted so that the rudder-held spiral of
   comet-2019-218-00-034 (δ = 0.202 rad) turns as measured; the heading-hold fin of 154/156 is
   then a prediction.

No engine file is changed: this only calls glider_sim functions.

    .venv/bin/python docs/slocum_g2/scripts/derive_vehicle.py     -> results/derive_vehicle.md
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import comet
import numpy as np
from scipy.optimize import brentq, least_squares, root

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.steady import _state, solve_steady, uniform_profile
from glider_sim.engine.vehicle import load_vehicle, parse_vehicle

ROOT = Path(__file__).resolve().parents[3]
VEHICLE = ROOT / "config" / "vehicles" / "slocum_g2_shallow.yaml"
RHO = 1024.0
DEPTH = 20.0
# m_battpos that levels the glider at dV = 0
NEUTRAL_IN = comet.PEER["T3"] / -comet.PEER["T2_per_m"] / 0.0256
BATT_YO_IN = 0.405                  # d_/c_pitch_value of yo10.ma, the battery during every yo
BATT_YO_MM = (BATT_YO_IN - NEUTRAL_IN) * 25.4                       # the vehicle's battery_mm for it
PUMP = 230.0                        # |m_ballast_pumped| in steady flight (229.3-230.5 cc medians)
# the measured spiral and heading-hold fins (results/rudder.md)
SPIRAL = {"dive": math.radians(0.912), "climb": math.radians(0.275)}
SPIRAL_FIN = 0.202
HOLD_FIN = {"dive": -0.135, "climb": +0.132}     # mean of 154 and 156
ROLL_TRIM_DEG = -10.3                            # steady-flight roll, all three segments

RUDDER = {"area_m2": 0.012, "lift_slope_per_rad": 2 * math.pi * 3.0 / (2 + math.sqrt(3.0 ** 2 + 4)),
          "aspect_ratio": 3.0, "x_m": -1.0, "z_m": -0.17, "stall_rad": math.radians(20.0)}


def vehicle(**hydro):
    v = load_vehicle(VEHICLE)
    if not hydro:
        return v
    raw = copy.deepcopy(v.raw)
    raw["hydrodynamics"].update(hydro)
    return parse_vehicle(raw, VEHICLE)


def peer_tan(vb_cc, bp_in):
    """The peer's relation; m_battpos in inches, converted as glidertrim does (2.56 cm per inch)."""
    return comet.PEER["T1_per_m3"] * vb_cc * 1e-6 + comet.PEER["T2_per_m"] * bp_in * 0.0256 + comet.PEER["T3"]


# ---- the rudder as a generalised force on top of the kernel ------------------------------------

def rudder_loads(x, delta, P, rho, rud=RUDDER):
    """Body-frame force and moment about the CB of the rudder deflection δ (derivation.md §5):
    side-force increment ΔY = −q S_r a_r [sat(δ + β_r) − sat(β_r)], induced-drag increment
    ΔX = −q S_r a_r²/(π A_r) [sat(δ + β_r)² − sat(β_r)²], applied at r_r = (x_r, 0, z_r);
    β_r = atan((v + r x_r − p z_r)/u) is the local sideslip at the rudder, q = ½ρV²."""
    u, v, w, p, r = x[6], x[7], x[8], x[9], x[11]
    V2 = u * u + v * v + w * w
    qd = 0.5 * rho * V2 * rud["area_m2"]
    br = math.atan2(v + r * rud["x_m"] - p * rud["z_m"], max(u, 1e-6))
    s = rud["stall_rad"]

    def sat(a):
        return min(max(a, -s), s)
    a1, a0 = sat(delta + br), sat(br)
    dY = -qd * rud["lift_slope_per_rad"] * (a1 - a0)
    dX = -qd * rud["lift_slope_per_rad"] ** 2 / (math.pi * rud["aspect_ratio"]) * (a1 * a1 - a0 * a0)
    F = np.array([dX, dY, 0.0])
    rr = np.array([rud["x_m"], 0.0, rud["z_m"]])
    T = np.cross(rr, F)
    return F, T


def steady_turn(v, pump_cc, battery_mm, delta, y_cg_mm, K_q3=None, rud=RUDDER):
    """Steady spiral with the rudder: zero body accelerations of kernel + rudder. Continuation from
    the symmetric glide (glider_sim.engine.steady) along (y_G, δ) → (frac·y_G, frac·δ)."""
    P0 = v.param_vector()
    if K_q3 is not None:
        P0[dyn.KQ3] = K_q3
    prof, dz = uniform_profile(RHO, max_depth_m=DEPTH + 20.0, g=P0[dyn.G])
    u_in = np.array([pump_cc * 1e-6, battery_mm * 1e-3, 0.0, 0.0, 0.0])
    I6, _ = dyn.generalized_inertia(u_in, P0)

    def resid(z, frac):
        P = P0.copy()
        P[dyn.FM_Y] += P[dyn.MASS] * y_cg_mm * 1e-3 * frac          # the cg_lateral_offset effect
        x = _state(z, DEPTH)
        acc = dyn.rhs(0.0, x, u_in, P, prof, dz)[6:12]
        if delta != 0.0:
            F, T = rudder_loads(x, delta * frac, P, RHO, rud)
            acc = acc + np.linalg.solve(I6, np.concatenate([F, T]))
        return acc
    base = solve_steady(v, pump_cc, battery_mm, density=RHO, depth_m=DEPTH, params=P0)
    z = np.array([*base.body_velocity_mps, math.radians(base.roll_deg), math.radians(base.pitch_deg),
                  math.radians(base.turn_rate_deg_s)])
    for frac in np.linspace(0.1, 1.0, 10) if (delta != 0.0 or y_cg_mm != 0.0) else []:
        sol = root(resid, z, args=(frac,), method="hybr", options={"xtol": 1e-12})
        if not sol.success or np.max(np.abs(resid(sol.x, frac))) > 1e-8:
            raise RuntimeError(f"no steady turn at δ={delta}, y={y_cg_mm}: {sol.message}")
        z = sol.x
    u, vv, w, phi, theta, psidot = z
    V = math.sqrt(u * u + vv * vv + w * w)
    return {"phi_deg": math.degrees(phi), "theta_deg": math.degrees(theta), "r": psidot, "U": V,
            "beta_deg": math.degrees(math.asin(vv / V)), "z": z}


def main() -> None:
    L = ["# Derived values and checks of config/vehicles/slocum_g2_shallow.yaml", "",
         "Generated by `docs/slocum_g2/scripts/derive_vehicle.py`.", ""]
    # 1. K coefficients
    aw = comet.aw_estimate()
    cd1 = comet.cd1_estimate()
    qS = 0.5 * RHO * comet.GF["S_m2"]
    L += ["## 1. Hydrodynamic coefficients (K = ½ρSC, ρ = 1024 kg/m³, S = 0.1 m²)", "",
          f"- a_w = 2πA/(2 + √(A²(1 + tan²Λ) + 4)) = {aw:.4f} /rad (A = 7, Λ = 43°); "
          f"a_w + a_h = {aw + 3.8:.4f} /rad",
          f"- Cd1 = a_w²/(π e A) + 9.7 = {cd1 - 9.7:.4f} + 9.7 = {cd1:.4f} /rad²",
          f"- K_L = {qS * (aw + 3.8):.2f} kg/m/rad; K_D = {qS * cd1:.2f} kg/m/rad²; "
          f"K_D0 = {qS * comet.PEER['Cd0']:.3f} kg/m "
          f"(peer Cd0 {comet.PEER['Cd0']:.4f}); with Cd0 0.19-0.20 (our fit on these files) "
          f"K_D0 = {qS * 0.19:.2f}-{qS * 0.201:.2f}",
          f"- hull side-force slope a_h·½ρS = {qS * 3.8:.1f} kg/m/rad", ""]
    # 2. trim masses
    T2_true = comet.PEER["T2_per_m"] * 0.0256 / 0.0254
    m_b = 9.4
    fm_z = m_b / -T2_true
    fm_x0 = -comet.PEER["T3"] * fm_z
    v = vehicle()
    L += ["## 2. Trim", "",
          "Static moment balance about the CB in a steady glide (φ = 0, small α): "
          "tan θ = [ρ x_p ΔV + (K_M + m_f3 − m_f1) α V²/g − fm_x] / fm_z, so per unit of battery travel "
          "T2 = −m_b/fm_z and at ΔV = 0 T3 = −fm_x0/fm_z.", "",
          f"- T2 per true metre = {comet.PEER['T2_per_m']:.3f} × 2.56/2.54 = {T2_true:.3f} /m "
          "(glidertrim converts inches with 2.56 cm)",
          f"- m_b = {m_b} kg (Zhou Table 2.2) → fm_z = m_b/|T2| = {fm_z:.4f} kg m, "
          f"BG = {1e3 * fm_z / v.total_mass:.2f} mm",
          f"- fm_x0 = −T3·fm_z = {fm_x0:.4f} kg m (CG {1e3 * -fm_x0 / v.total_mass:.2f} mm aft of the CB "
          "at m_battpos = 0): "
          f"the battery's neutral position (CG under the CB) is m_battpos = T3/|T2| = {NEUTRAL_IN:.4f} in "
          f"(glidertrim units), {NEUTRAL_IN * 25.4:.2f} mm forward of m_battpos = 0; the yo's 0.405 in is "
          f"battery_mm = {BATT_YO_MM:+.3f}",
          f"- battery at 0.40 m + {NEUTRAL_IN * 25.4:.2f} mm = {0.40 + NEUTRAL_IN * 0.0254:.5f} m "
          "at neutral; fixed mass 8.0 kg at "
          f"z = fm_z/8 = {fm_z / 8:.6f} m, x = −m_b·{0.40 + NEUTRAL_IN * 0.0254:.5f}/8 = "
          f"{-m_b * (0.40 + NEUTRAL_IN * 0.0254) / 8:.5f} m", ""]
    P = v.param_vector()
    L.append("- check, the file's parameter vector (battery at neutral): "
             f"fm_x = {P[dyn.FM_X] + P[dyn.MP] * P[dyn.RP_X]:.5f}, fm_z = "
             f"{P[dyn.FM_Z] + P[dyn.MP] * P[dyn.RP_Z]:.4f} kg m, total mass {P[dyn.MASS]:.2f} kg")

    def slope(km):
        vv = vehicle(K_M=km)
        up = solve_steady(vv, +PUMP, BATT_YO_MM, density=RHO, depth_m=DEPTH)
        dn = solve_steady(vv, -PUMP, BATT_YO_MM, density=RHO, depth_m=DEPTH)
        return ((math.tan(math.radians(up.pitch_deg)) - math.tan(math.radians(dn.pitch_deg)))
                / (2 * PUMP * 1e-6))
    target = comet.PEER["T1_per_m3"]
    km = brentq(lambda k: slope(k) - target, -150.0, 60.0, xtol=0.05)
    km_data = brentq(lambda k: slope(k) - 2061.0, -150.0, 60.0, xtol=0.05)
    munk = v.added_mass[2] - v.added_mass[0]
    L += [f"- K_M reproducing T1 = {target:.0f} /m³ between ±{PUMP:.0f} cc (6-DOF steady glides, ρ {RHO}, "
          f"{DEPTH:.0f} m, battery {BATT_YO_MM:.2f} mm): **K_M = {km:.1f} kg/rad** "
          "(total with the Munk moment "
          f"m_f3 − m_f1 = {munk:.1f}: {km + munk:+.1f}); for our T1 on these files (2061 /m³): "
          f"K_M = {km_data:.1f}",
          f"- the file holds K_M = {v.hydro['K_M']:.1f}", ""]
    # 3. steady glides of the file
    L += ["## 3. Steady glides of the file (glider-sim steady, effects off, ρ 1024, 20 m, "
          f"m_battpos 0.405 in = battery {BATT_YO_MM:+.3f} mm)", "",
          "| pump cc | pitch deg | peer relation deg | measured pitch deg (median, 3 segments) | U m/s | "
          "w m/s | α deg | "
          "steady model w (peer) m/s | measured w m/s (median) |", "|---|---|---|---|---|---|---|---|---|"]
    meas = {"dive": (-25.50, -25.60, -25.90), "climb": (26.80, 25.20, 24.70)}
    meas_w = {"dive": (0.137, 0.160, 0.162), "climb": (-0.169, -0.130, -0.128)}
    for pc, ph in ((-PUMP, "dive"), (PUMP, "climb")):
        s = solve_steady(v, pc, BATT_YO_MM, density=RHO, depth_m=DEPTH)
        th = math.radians(s.pitch_deg)
        U, a = comet.steady_flight(np.array([th]), np.array([RHO]), np.array([pc]),
                                   np.array([DEPTH * RHO * 9.81]), eps=0.0)
        wm = float(-U[0] * math.sin(th + math.copysign(a[0], th)))
        L.append(f"| {pc:+.0f} | {s.pitch_deg:+.2f} | "
                 f"{math.degrees(math.atan(peer_tan(pc, BATT_YO_IN))):+.2f} | "
                 f"{np.median(meas[ph]):+.2f} | {s.speed_mps:.3f} | {s.vertical_speed_mps:+.3f} | "
                 f"{s.aoa_deg:+.2f} | "
                 f"{wm:+.3f} | {np.median(meas_w[ph]):+.3f} |")
    L += ["", "(The steady model column is comet.steady_flight at the 6-DOF pitch, without compressibility, "
          "as the 6-DOF here; the measured w includes compressibility and the in-situ density.)", ""]
    # 4. roll trim
    def roll_of(y):
        s = steady_turn(v, -PUMP, BATT_YO_MM, 0.0, y)
        return s["phi_deg"]
    y_dive = brentq(lambda y: roll_of(y) - ROLL_TRIM_DEG, -3.0, 0.0, xtol=1e-4)
    L += ["## 4. Roll trim", "",
          f"- lateral CG offset that gives φ = {ROLL_TRIM_DEG}° in the steady dive: y_G = {y_dive:.3f} mm "
          "(static estimate −fm_z tan 10.3°/m = "
          f"{-fm_z * math.tan(math.radians(10.3)) / v.total_mass * 1e3:.3f} mm)", "",
          "| phase | rudder | K_q3 | roll deg | turn rate deg/s | sideslip deg | measured deg/s |",
          "|---|---|---|---|---|---|---|"]
    for pc, ph in ((-PUMP, "dive"), (PUMP, "climb")):
        s = steady_turn(v, pc, BATT_YO_MM, 0.0, y_dive)
        L.append(f"| {ph} | 0 | {v.hydro['K_q3']:.0f} | {s['phi_deg']:+.2f} | {math.degrees(s['r']):+.3f} | "
                 f"{s['beta_deg']:+.2f} | (held by the fin in 154/156) |")
    # 5. rudder prototype: first with the file's lateral coefficients, then fitted to the four turn numbers
    rud = RUDDER
    kyd = -0.5 * RHO * rud["area_m2"] * rud["lift_slope_per_rad"]
    L += ["", "## 5. The rudder on the kernel (prototype)", "",
          f"Rudder: S_r = {rud['area_m2']} m², a_r = {rud['lift_slope_per_rad']:.3f} /rad (A = 3), at x = "
          f"{rud['x_m']} m, z = {rud['z_m']} m: K_Yδ = −½ρS_r a_r = {kyd:.2f} kg/m/rad, K_Nδ = x_r K_Yδ = "
          f"{rud['x_m'] * kyd:.2f} kg/rad, K_Kδ = −z_r K_Yδ = {-rud['z_m'] * kyd:.2f} kg/rad; "
          f"y_G = {y_dive:.3f} mm.", "",
          "Four measured numbers: the spiral of 034 (δ = 0.202 rad: r = +0.912 deg/s diving, "
          "+0.275 deg/s climbing) "
          "and the heading-hold fins of 154/156 (r = 0 at δ = −0.135 rad diving, +0.132 rad climbing).", "",
          "| lateral set | K_q3 | K_MY | K_beta | phase | spiral r deg/s (meas.) | spiral roll deg | "
          "hold δ rad (meas.) | "
          "small-δ gain r/(U²δ) |", "|---|---|---|---|---|---|---|---|---|"]

    def turn_numbers(kq3, kmy, kb):
        vv = vehicle(K_q3=kq3, K_MY=kmy, K_beta=kb)
        out = {}
        for pc, ph in ((-PUMP, "dive"), (PUMP, "climb")):
            sp = steady_turn(vv, pc, BATT_YO_MM, SPIRAL_FIN, y_dive)
            hold = steady_turn(vv, pc, BATT_YO_MM, HOLD_FIN[ph], y_dive)
            s0 = steady_turn(vv, pc, BATT_YO_MM, 0.0, 0.0)
            s1 = steady_turn(vv, pc, BATT_YO_MM, 0.05, 0.0)
            out[ph] = (sp, hold, (s1["r"] - s0["r"]) / 0.05 / s1["U"] ** 2, vv)
        return out

    def hold_fin(vv, pc):
        return brentq(lambda d: steady_turn(vv, pc, BATT_YO_MM, d, y_dive)["r"], -0.35, 0.35, xtol=1e-4)

    def rows(label, kq3, kmy, kb):
        nums = turn_numbers(kq3, kmy, kb)
        for pc, ph in ((-PUMP, "dive"), (PUMP, "climb")):
            sp, hold, gain, vv = nums[ph]
            try:
                dh = f"{hold_fin(vv, pc):+.3f}"
            except ValueError:
                dh = "none in ±0.35"
            L.append(f"| {label} | {kq3:.0f} | {kmy:.1f} | {kb:.0f} | {ph} | {math.degrees(sp['r']):+.3f} "
                     f"({math.degrees(SPIRAL[ph]):+.3f}) | {sp['phi_deg']:+.2f} | {dh} "
                     f"({HOLD_FIN[ph]:+.3f}) | {gain:.3f} |")
    rows("file (estimates)", v.hydro["K_q3"], v.hydro["K_MY"], v.hydro["K_beta"])

    def resid(x):
        kq3, kmy, kb = -math.exp(x[0]), x[1], -math.exp(x[2])
        try:
            nums = turn_numbers(kq3, kmy, kb)
        except RuntimeError:
            return [1e3] * 4
        out = []
        for ph in ("dive", "climb"):
            sp, hold, gain, vv = nums[ph]
            out += [(sp["r"] - SPIRAL[ph]) / math.radians(0.05), hold["r"] / math.radians(0.05)]
        return out
    x0 = [math.log(-v.hydro["K_q3"]), 40.0, math.log(-v.hydro["K_beta"])]
    sol = least_squares(resid, x0, x_scale=[0.3, 10.0, 0.3], max_nfev=60,
                        bounds=([math.log(50.0), 0.0, math.log(20.0)],
                                [math.log(3000.0), 200.0, math.log(600.0)]))
    kq3, kmy, kb = -math.exp(sol.x[0]), sol.x[1], -math.exp(sol.x[2])
    rows("fitted to the 4 numbers", kq3, kmy, kb)
    rms = math.sqrt(float(np.mean(np.square(sol.fun)))) * 0.05
    L += ["", f"Least-squares fit of (K_q3, K_MY, K_beta) to the four numbers: RMS misfit {rms:.3f} deg/s "
          f"(residuals {', '.join(f'{0.05 * r:+.3f}' for r in sol.fun)} deg/s: spiral dive, hold dive, "
          "spiral climb, "
          f"hold climb). Munk yaw term m_f2 − m_f1 = {v.added_mass[1] - v.added_mass[0]:.1f} kg/rad, "
          "so the fitted net "
          f"weathercock stiffness K_MY − (m_f2 − m_f1) = {kmy - (v.added_mass[1] - v.added_mass[0]):+.1f} "
          "kg/rad. The "
          "roll-induced, dive/climb-antisymmetric turn (±0.4 deg/s in the data, to starboard when diving "
          "port-down) is "
          "not reproduced by this lateral model; see derivation.md §5.4.", ""]
    text = "\n".join(L) + "\n"
    p = comet.write_result("derive_vehicle.md", text)
    print(text)
    print(f"wrote {p}")


if __name__ == "__main__":
    main()
