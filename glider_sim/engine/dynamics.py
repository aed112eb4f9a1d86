"""6-DOF glider dynamics kernel (numba): Leonard/Graver/Bhatta form as used by Zhou 2012 §2.5.

State x (12): north, east, down [m, NED]; roll, pitch, heading [rad, ZYX];
u, v, w [m/s, body FRD, relative to the water]; p, q, r [rad/s].
Integrating the water-relative velocity with body-fixed Kirchhoff momenta is the
irrotational-current formulation (Fossen 2011 §10.3; Nakamura 2013 Eqs. 11-12).

Inputs u_in (Input): pump displacement [m^3, + buoyant], battery offsets x and y [m], roll-mass
offset y [m], wingtip deflection [rad, + rolls to starboard], rudder deflection [rad, + turns to
starboard] (all true values), built by kernel_inputs.

The parameter vector P is indexed by Param (from the ordered tuple PARAM_NAMES); glider_sim.engine.vehicle
fills it and the effects library changes it.
"""
from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit

from glider_sim.engine.frames import rotation
from glider_sim.profile import PROF_CE, PROF_CN, PROF_PRES, PROF_RHO, PROF_TEMP  # noqa: F401

# ---- parameter vector and input layouts --------------------------------------------------
# One ordered tuple of names each; glider_sim.engine.vehicle fills the parameters, kernel_inputs the inputs.
PARAM_NAMES = (
    "G",                                        # gravity [m/s^2]
    "MASS",                                     # total rigid mass [kg]
    "FM_X", "FM_Y", "FM_Z",                     # first mass moment of the fixed masses about the CB [kg m]
    "J_XX", "J_XY", "J_XZ", "J_YX", "J_YY", "J_YZ", "J_ZX", "J_ZY", "J_ZZ",   # J_s + J_added - sum m r^r^
    "MF1", "MF2", "MF3",                        # added masses [kg]
    "MP", "RP_X", "RP_Y", "RP_Z",               # pitch battery mass and neutral position
    "MT", "RT_X", "RT_Y", "RT_Z",               # roll mass and neutral position
    "V0",                                       # neutral displaced volume [m^3]
    "EPS",                                      # hull compressibility [1/Pa]
    "ALPHA_T", "T_REF",                         # thermal expansion [1/K], reference temperature [C]
    "RPUMP_X", "RPUMP_Y", "RPUMP_Z",            # pump position [m]
    "KD0", "KD", "KBETA", "KL0", "KL",          # stream-frame forces (Zhou 2012 Table 2.3)
    "KMR", "KQ1", "KM0", "KM", "KQ2", "KMY", "KQ3",   # moments and rate damping
    "KPP", "KQQ", "KRR",                        # quadratic rate damping [N m s^2]
    "DRAG_GROWTH",                              # fractional K_D0 growth per second
    "TIP_AREA", "TIP_ARM", "TIP_SLOPE", "TIP_AR", "TIP_STALL",   # deflectable wingtips
    "RUD_AREA", "RUD_SLOPE", "RUD_AR", "RUD_X", "RUD_Z", "RUD_STALL",   # rudder: area, lift slope, aspect
                                                # ratio, centre of pressure x and z [m], stall [rad]
    "CUR_N", "CUR_E", "SHEAR_N", "SHEAR_E",     # ocean_current effect [m/s, 1/s]
    "HULL_L", "HULL_D",                         # hull length and diameter [m]
    "SURF_HEAVE_DAMP", "SURF_ROT_DAMP",         # wave-making damping at the surface
    "REST_CLEAR", "MU_S", "MU_K",               # seabed contact
)
Param = IntEnum("Param", PARAM_NAMES, start=0)
NPARAM = len(Param)
# vehicle YAML `hydrodynamics:` key -> kernel parameter (Nam et al. 2017 Sec. 2.3 coefficients)
HYDRO_INDEX = {"K_D0": Param.KD0, "K_D": Param.KD, "K_beta": Param.KBETA, "K_L0": Param.KL0, "K_L": Param.KL,
               "K_MR": Param.KMR, "K_q1": Param.KQ1, "K_M0": Param.KM0, "K_M": Param.KM, "K_q2": Param.KQ2,
               "K_MY": Param.KMY, "K_q3": Param.KQ3, "K_pp": Param.KPP, "K_qq": Param.KQQ, "K_rr": Param.KRR}

INPUT_NAMES = (
    "PUMP_M3",                                  # pump displacement [m^3, + buoyant]
    "BATTERY_X_M", "BATTERY_Y_M",               # battery offsets from neutral [m]
    "ROLL_MASS_Y_M",                            # roll-mass offset [m]
    "WINGTIP_RAD",                              # wingtip deflection [rad, + rolls to starboard]
    "RUDDER_RAD",                               # rudder deflection [rad, + turns to starboard]
)
Input = IntEnum("Input", INPUT_NAMES, start=0)
NINPUT = len(Input)
DEG = math.pi / 180.0


def kernel_inputs(pump_cc, battery_mm, battery_y_mm=0.0, roll_mass_mm=0.0, wingtip_deg=0.0,
                  rudder_deg=0.0) -> tuple:
    """u_in in Input order from the true actuator positions in their reading units (cc, mm, deg);
    floats give one input vector, arrays one per row."""
    return (pump_cc * 1e-6, battery_mm * 1e-3, battery_y_mm * 1e-3, roll_mass_mm * 1e-3, wingtip_deg * DEG,
            rudder_deg * DEG)


N_SLICES = 8                  # hull slices for the free-surface buoyancy integral
FREE, RESTING = 0, 1          # contact modes

# info vector written by advance(); INFO_STEPS counts its substeps, and a caller that sets INFO_STEP_LIMIT
# (> 0) has advance() return as soon as the count passes it (a step budget)
INFO_TOUCHDOWNS, INFO_TD_VZ, INFO_TD_SPEED, INFO_NORMAL_N, INFO_SUBMERGED = 0, 1, 2, 3, 4
INFO_STEPS, INFO_STEP_LIMIT = 5, 6
NINFO = 7
# beyond these the state is no glider's motion but an explicit step that diverged: advance() sets it to NaN
# and returns (its step control, 2/λ with λ ∝ speed, would otherwise shrink the substep towards zero)
BLOWN_UP_SPEED = 30.0         # m/s through the water
BLOWN_UP_RATE = 30.0          # rad/s, |p| + |q| + |r|


@njit(cache=True)
def profile_at(prof, dz, depth):
    """Every row of the uniform depth tables prof[k, i] at depth (profile_value of each row)."""
    out = np.empty(prof.shape[0])
    for row in range(prof.shape[0]):
        out[row] = profile_value(prof, dz, depth, row)
    return out


# profile rows: glider_sim.profile (re-exported here for the kernel's callers)


@njit(cache=True)
def profile_value(prof, dz, depth, row):
    """Linear interpolation in the uniform depth table prof[row, i] at depth (clamped to the table)."""
    n = prof.shape[1]
    s = depth / dz
    if s <= 0.0:
        return prof[row, 0]
    i = int(s)
    if i >= n - 1:
        return prof[row, n - 1]
    f = s - i
    return prof[row, i] * (1.0 - f) + prof[row, i + 1] * f


@njit(cache=True)
def seabed_at(sb_n, sb_e, sb_d, north, east):
    """Bilinear seabed depth on a (north, east) grid, clamped at the edges."""
    nn, ne = sb_n.shape[0], sb_e.shape[0]
    if nn == 1 and ne == 1:
        return sb_d[0, 0]
    i = min(max(np.searchsorted(sb_n, north) - 1, 0), max(nn - 2, 0))
    j = min(max(np.searchsorted(sb_e, east) - 1, 0), max(ne - 2, 0))
    fi = 0.0 if nn == 1 else min(max((north - sb_n[i]) / (sb_n[i + 1] - sb_n[i]), 0.0), 1.0)
    fj = 0.0 if ne == 1 else min(max((east - sb_e[j]) / (sb_e[j + 1] - sb_e[j]), 0.0), 1.0)
    i1 = min(i + 1, nn - 1)
    j1 = min(j + 1, ne - 1)
    return ((1 - fi) * (1 - fj) * sb_d[i, j] + (1 - fi) * fj * sb_d[i, j1]
            + fi * (1 - fj) * sb_d[i1, j] + fi * fj * sb_d[i1, j1])


@njit(cache=True)
def cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def matvec(R, v):
    return np.array([R[0, 0] * v[0] + R[0, 1] * v[1] + R[0, 2] * v[2],
                     R[1, 0] * v[0] + R[1, 1] * v[1] + R[1, 2] * v[2],
                     R[2, 0] * v[0] + R[2, 1] * v[1] + R[2, 2] * v[2]])


@njit(cache=True)
def water_current(P, prof, dz, depth):
    """Current over ground (NED) at depth: environment profile plus the ocean_current effect."""
    return (profile_value(prof, dz, depth, PROF_CN) + P[Param.CUR_N] + P[Param.SHEAR_N] * depth,
            profile_value(prof, dz, depth, PROF_CE) + P[Param.CUR_E] + P[Param.SHEAR_E] * depth)


@njit(cache=True)
def displaced_volume(P, pressure_pa, temp_c, pump_m3):
    """V0·(1 − ε p)·(1 + α (T − T_ref)) + ΔV_pump: hull compressibility and thermal expansion
    (effects library; Nakamura 2013 §I notes both are large at 3000 m) plus the buoyancy engine."""
    thermal = 1.0 + P[Param.ALPHA_T] * (temp_c - P[Param.T_REF])
    return P[Param.V0] * (1.0 - P[Param.EPS] * pressure_pa) * thermal + pump_m3


@njit(cache=True)
def segment_fraction(centre_depth, radius):
    """Submerged area fraction of a circular section whose centre is at centre_depth (circle segment)."""
    if centre_depth >= radius:
        return 1.0
    if centre_depth <= -radius:
        return 0.0
    a = 2.0 * math.acos(-centre_depth / radius)
    return (a - math.sin(a)) / (2.0 * math.pi)


@njit(cache=True)
def emerged_slices(P, depth, theta):
    """Per-slice emerged volume fractions of the hull near the surface (sum = emerged share)."""
    d = np.zeros(N_SLICES)
    half = 0.5 * P[Param.HULL_L]
    if depth > half + P[Param.HULL_D]:
        return d
    st = math.sin(theta)
    for i in range(N_SLICES):
        x = -half + (i + 0.5) * P[Param.HULL_L] / N_SLICES
        d[i] = (1.0 - segment_fraction(depth - x * st, 0.5 * P[Param.HULL_D])) / N_SLICES
    return d


@njit(cache=True)
def stream_loads(P, t, alpha, beta, V2, p, q, r):
    """Drag, side force and lift, and the roll, pitch and yaw moments, in the stream frame (Zhou 2012
    §2.5.3 Eqs. 2.30-2.35, Table 2.3; Bhatta form): D = (K_D0(1 + f·t) + K_D α²)V², SF = K_β β V²,
    L = (K_L0 + K_L α)V², M = (K_M0 + K_M α + K_q2 q)V², ... with α → sin α cos α and α² → sin²α,
    which are bounded through 90°; f is the drag_growth effect."""
    sa, ca = math.sin(alpha), math.cos(alpha)
    a_lin = sa * ca                            # = alpha + O(alpha^3)
    a_sq = sa * sa                             # = alpha^2 + O(alpha^4)
    drag = (P[Param.KD0] * (1.0 + P[Param.DRAG_GROWTH] * t) + P[Param.KD] * a_sq) * V2
    side = P[Param.KBETA] * beta * V2
    lift = (P[Param.KL0] + P[Param.KL] * a_lin) * V2
    m1 = (P[Param.KMR] * beta + P[Param.KQ1] * p) * V2
    m2 = (P[Param.KM0] + P[Param.KM] * a_lin + P[Param.KQ2] * q) * V2
    m3 = (P[Param.KMY] * beta + P[Param.KQ3] * r) * V2
    return drag, side, lift, m1, m2, m3


@njit(cache=True)
def rudder_loads(P, u, v, p, r, V2, delta, rho):
    """Side force and induced drag of the deflected rudder, as increments over the undeflected fin (whose
    weathercock and damping are in K_beta, K_MY, K_q3): a low-aspect-ratio lifting surface at
    r_r = (x_r, 0, z_r) (control-surface lift ½ρV²S·C_L, Fossen 2011; docs/slocum_g2/derivation.md §5.2):
    β_r = atan2(v + r x_r − p z_r, u), ΔY = −q S a [sat(δ + β_r) − sat(β_r)],
    ΔX = −q S a²/(π A) [sat(δ + β_r)² − sat(β_r)²], q = ½ρV². Returns (ΔX, ΔY) in the body frame;
    δ > 0 (trailing edge to starboard) pushes the tail to port and turns the glider to starboard."""
    stall = P[Param.RUD_STALL]
    beta_r = math.atan2(v + r * P[Param.RUD_X] - p * P[Param.RUD_Z], u)
    a0 = min(max(beta_r, -stall), stall)
    a1 = min(max(beta_r + delta, -stall), stall)
    qs = 0.5 * rho * V2 * P[Param.RUD_AREA]
    slope = P[Param.RUD_SLOPE]
    d_side = -qs * slope * (a1 - a0)
    d_axial = -qs * slope * slope / (math.pi * P[Param.RUD_AR]) * (a1 * a1 - a0 * a0)
    return d_axial, d_side


@njit(cache=True)
def external_loads(t, x, u_in, P, prof, dz):
    """Gravity, buoyancy, hydrodynamic, wingtip and surface loads in the body frame.

    Returns (F, T, submerged_fraction, rho); T is about the centre of buoyancy (body origin).
    """
    phi, theta = x[3], x[4]
    # R^T e3, the gravity direction in the body frame: the last row of rotation(phi, theta, psi)
    # (Zhou 2012 Eq. 2.5), which does not depend on the heading
    st = math.sin(theta)
    ct = math.cos(theta)
    k0, k1, k2 = -st, ct * math.sin(phi), ct * math.cos(phi)
    depth = max(x[2], 0.0)
    rho, pres = profile_value(prof, dz, depth, PROF_RHO), profile_value(prof, dz, depth, PROF_PRES)
    g = P[Param.G]

    # masses and buoyancy (Zhou 2012 eqs. 2.36, 2.39: m0 g R^T e3 and sum r_i x m_i g R^T e3)
    fm0 = (P[Param.FM_X] + P[Param.MP] * (P[Param.RP_X] + u_in[Input.BATTERY_X_M])
           + P[Param.MT] * P[Param.RT_X])
    fm1 = (P[Param.FM_Y] + P[Param.MP] * (P[Param.RP_Y] + u_in[Input.BATTERY_Y_M])
           + P[Param.MT] * (P[Param.RT_Y] + u_in[Input.ROLL_MASS_Y_M]))
    fm2 = P[Param.FM_Z] + P[Param.MP] * P[Param.RP_Z] + P[Param.MT] * P[Param.RT_Z]
    vol = displaced_volume(P, pres, profile_value(prof, dz, depth, PROF_TEMP), u_in[Input.PUMP_M3])
    emerged = emerged_slices(P, x[2], theta)
    emerged_share = emerged.sum()
    sub = 1.0 - emerged_share
    fg = (P[Param.MASS] - rho * vol * sub) * g
    F = np.empty(3)
    F[0], F[1], F[2] = fg * k0, fg * k1, fg * k2
    T = np.empty(3)                               # g fm × k, less the pump's displacement acting at the pump
    pg = rho * g * u_in[Input.PUMP_M3]
    rx, ry, rz = P[Param.RPUMP_X], P[Param.RPUMP_Y], P[Param.RPUMP_Z]
    T[0] = g * (fm1 * k2 - fm2 * k1) - pg * (ry * k2 - rz * k1)
    T[1] = g * (fm2 * k0 - fm0 * k2) - pg * (rz * k0 - rx * k2)
    T[2] = g * (fm0 * k1 - fm1 * k0) - pg * (rx * k1 - ry * k0)
    if emerged_share > 0.0:
        # lost buoyancy of each emerged slice acts at that slice: restoring trim at the surface
        arm = 0.0
        for i in range(N_SLICES):
            arm += emerged[i] * (-0.5 * P[Param.HULL_L] + (i + 0.5) * P[Param.HULL_L] / N_SLICES)
        lost = rho * vol * g * arm
        T[1] += -lost * k2
        T[2] += lost * k1

    # hydrodynamics in the stream frame (Zhou 2012 §2.5.3, Table 2.3; Bhatta form)
    u, v, w = x[6], x[7], x[8]
    p, q, r = x[9], x[10], x[11]
    V2 = u * u + v * v + w * w
    if V2 > 1e-12:
        Vs = math.sqrt(V2)
        alpha = math.atan2(w, u)
        beta = math.asin(min(max(v / Vs, -1.0), 1.0))
        sa, ca = math.sin(alpha), math.cos(alpha)
        sb, cb = math.sin(beta), math.cos(beta)
        drag, side, lift, m1, m2, m3 = stream_loads(P, t, alpha, beta, V2, p, q, r)
        # R_BW maps stream-frame (-D, SF, -L) and moments into the body frame (Zhou eq. 2.6-2.9)
        f1, f2, f3 = -drag, side, -lift
        F[0] += sub * (ca * cb * f1 - ca * sb * f2 - sa * f3)
        F[1] += sub * (sb * f1 + cb * f2)
        F[2] += sub * (sa * cb * f1 - sa * sb * f2 + ca * f3)
        T[0] += sub * (ca * cb * m1 - ca * sb * m2 - sa * m3)
        T[1] += sub * (sb * m1 + cb * m2)
        T[2] += sub * (sa * cb * m1 - sa * sb * m2 + ca * m3)

        # deflectable wingtips (Zhou 2012 §3.2, DWM): antisymmetric NACA0012 tip lift increments
        delta = u_in[Input.WINGTIP_RAD]
        if P[Param.TIP_AREA] > 0.0 and delta != 0.0:
            qS = 0.5 * rho * V2 * P[Param.TIP_AREA] * sub
            stall = P[Param.TIP_STALL]
            a0 = min(max(alpha, -stall), stall)
            aL = min(max(alpha + delta, -stall), stall)
            aR = min(max(alpha - delta, -stall), stall)
            dL_left = qS * P[Param.TIP_SLOPE] * (aL - a0)
            dL_right = qS * P[Param.TIP_SLOPE] * (aR - a0)
            k_ind = P[Param.TIP_SLOPE] ** 2 / (math.pi * P[Param.TIP_AR])   # induced drag C_L^2/(pi AR)
            dD_left = qS * k_ind * (aL * aL - a0 * a0)
            dD_right = qS * k_ind * (aR * aR - a0 * a0)
            T[0] += P[Param.TIP_ARM] * (dL_left - dL_right) * ca
            T[2] += -P[Param.TIP_ARM] * (dD_left - dD_right)
            F[2] -= (dL_left + dL_right) * ca
            F[0] -= dD_left + dD_right

        # rudder: force at its centre of pressure, moment r_r × ΔF = (−z_r ΔY, z_r ΔX, x_r ΔY)
        delta_r = u_in[Input.RUDDER_RAD]
        if P[Param.RUD_AREA] > 0.0 and delta_r != 0.0:
            d_axial, d_side = rudder_loads(P, u, v, p, r, V2, delta_r, rho)
            F[0] += sub * d_axial
            F[1] += sub * d_side
            T[0] -= sub * P[Param.RUD_Z] * d_side
            T[1] += sub * P[Param.RUD_Z] * d_axial
            T[2] += sub * P[Param.RUD_X] * d_side

    # quadratic viscous rate damping, dominant near zero speed (Nakamura 2013 §VI, Figs. 29-33)
    T[0] -= P[Param.KPP] * abs(p) * p
    T[1] -= P[Param.KQQ] * abs(q) * q
    T[2] -= P[Param.KRR] * abs(r) * r

    # wave-making damping while the hull pierces the surface (estimated, see vehicle YAML)
    if emerged_share > 0.0:
        ws = min(1.0, emerged_share / 0.02)
        w_down = k0 * u + k1 * v + k2 * w
        fd = ws * P[Param.SURF_HEAVE_DAMP] * w_down
        F[0] -= fd * k0
        F[1] -= fd * k1
        F[2] -= fd * k2
        T[0] -= ws * P[Param.SURF_ROT_DAMP] * p
        T[1] -= ws * P[Param.SURF_ROT_DAMP] * q
    return F, T, sub, rho


@njit(cache=True)
def generalized_inertia(u_in, P):
    """6x6 I = [[M, C], [C^T, J]] with point masses at their current positions (Zhou eqs. 2.21-2.31)."""
    rp = np.array([P[Param.RP_X] + u_in[Input.BATTERY_X_M], P[Param.RP_Y] + u_in[Input.BATTERY_Y_M],
                   P[Param.RP_Z]])
    rt = np.array([P[Param.RT_X], P[Param.RT_Y] + u_in[Input.ROLL_MASS_Y_M], P[Param.RT_Z]])
    fm = np.empty(3)
    for a in range(3):
        fm[a] = P[Param.FM_X + a] + P[Param.MP] * rp[a] + P[Param.MT] * rt[a]
    I6 = np.zeros((6, 6))
    I6[0, 0] = P[Param.MASS] + P[Param.MF1]
    I6[1, 1] = P[Param.MASS] + P[Param.MF2]
    I6[2, 2] = P[Param.MASS] + P[Param.MF3]
    # C = -sum m r^ ;  D = C^T
    I6[0, 4] = fm[2]
    I6[0, 5] = -fm[1]
    I6[1, 3] = -fm[2]
    I6[1, 5] = fm[0]
    I6[2, 3] = fm[1]
    I6[2, 4] = -fm[0]
    for a in range(3):
        for b in range(3):
            I6[3 + b, a] = I6[a, 3 + b]
            I6[3 + a, 3 + b] = P[Param.J_XX + 3 * a + b]
    _add_point_inertia(I6, P[Param.MP], rp)
    _add_point_inertia(I6, P[Param.MT], rt)
    return I6, fm


@njit(cache=True)
def _add_point_inertia(I6, m, rr):
    """Point-mass inertia about the CB: -m r^ r^ = m ((r.r) I - r r^T) (Zhou eq. 2.27-2.30)."""
    rr2 = rr[0] ** 2 + rr[1] ** 2 + rr[2] ** 2
    for a in range(3):
        for b in range(3):
            I6[3 + a, 3 + b] += m * ((rr2 if a == b else 0.0) - rr[a] * rr[b])


@njit(cache=True)
def solve6(A, b):
    """Gaussian elimination with partial pivoting for the 6x6 inertia system."""
    A = A.copy()
    b = b.copy()
    n = 6
    for c in range(n):
        piv = c
        for rr in range(c + 1, n):
            if abs(A[rr, c]) > abs(A[piv, c]):
                piv = rr
        if piv != c:
            for k in range(n):
                A[c, k], A[piv, k] = A[piv, k], A[c, k]
            b[c], b[piv] = b[piv], b[c]
        for rr in range(c + 1, n):
            f = A[rr, c] / A[c, c]
            for k in range(c, n):
                A[rr, k] -= f * A[c, k]
            b[rr] -= f * b[c]
    xs = np.zeros(n)
    for c in range(n - 1, -1, -1):
        s = b[c]
        for k in range(c + 1, n):
            s -= A[c, k] * xs[k]
        xs[c] = s / A[c, c]
    return xs


@njit(cache=True)
def rhs(t, x, u_in, P, prof, dz):
    """dx/dt: Zhou 2012 eqs. 2.36-2.41 (momenta) and 2.10-2.14 (kinematics)."""
    return rhs_split(t, x, u_in, P, prof, dz, np.zeros((6, 6)), np.zeros(6))


@njit(cache=True)
def rhs_split(t, x, u_in, P, prof, dz, B, y_ref):
    """dx/dt less the stiff linear damping B·([v; ω] − y_ref), which advance() treats implicitly."""
    return _rhs_split(t, x, u_in, P, prof, dz, B, y_ref, generalized_inertia(u_in, P)[0])


@njit(cache=True)
def _rhs_split(t, x, u_in, P, prof, dz, B, y_ref, I6):
    """rhs_split with the generalized inertia I6 given (it depends on the inputs only: advance() builds it
    once per call)."""
    dx = np.empty(12)
    vel = x[6:9]
    om = x[9:12]
    Pm = np.empty(3)
    Lm = np.empty(3)
    for a in range(3):
        Pm[a] = I6[a, 0] * vel[0] + I6[a, 1] * vel[1] + I6[a, 2] * vel[2] + \
            I6[a, 3] * om[0] + I6[a, 4] * om[1] + I6[a, 5] * om[2]
        Lm[a] = I6[3 + a, 0] * vel[0] + I6[3 + a, 1] * vel[1] + I6[3 + a, 2] * vel[2] + \
            I6[3 + a, 3] * om[0] + I6[3 + a, 4] * om[1] + I6[3 + a, 5] * om[2]
    F, T, sub, rho = external_loads(t, x, u_in, P, prof, dz)
    force = np.empty(6)
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        force[a] = (Pm[b] * om[c] - Pm[c] * om[b]) + F[a]                       # eq. 2.36: P × ω + F
        force[3 + a] = ((Lm[b] * om[c] - Lm[c] * om[b]) + (Pm[b] * vel[c] - Pm[c] * vel[b])) + T[a]
        # eq. 2.39: L × ω + P × v + T (P × v carries the Munk moment)
    for a in range(6):
        for b in range(6):
            force[a] -= B[a, b] * (x[6 + b] - y_ref[b])
    acc = solve6(I6, force)
    phi, theta, psi = x[3], x[4], x[5]
    R = rotation(phi, theta, psi)
    cn, ce = water_current(P, prof, dz, max(x[2], 0.0))
    dx[0] = R[0, 0] * vel[0] + R[0, 1] * vel[1] + R[0, 2] * vel[2] + cn
    dx[1] = R[1, 0] * vel[0] + R[1, 1] * vel[1] + R[1, 2] * vel[2] + ce
    dx[2] = R[2, 0] * vel[0] + R[2, 1] * vel[1] + R[2, 2] * vel[2]
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    dx[3] = om[0] + (om[1] * sf + om[2] * cf) * math.tan(theta)
    dx[4] = om[1] * cf - om[2] * sf
    dx[5] = (om[1] * sf + om[2] * cf) / ct
    dx[6:12] = acc
    return dx


@njit(cache=True)
def _set_rest(x, P, prof, dz, seabed):
    """Place the vehicle lying level on the seabed, at rest over ground."""
    x[2] = seabed - P[Param.REST_CLEAR]
    x[3] = 0.0
    x[4] = 0.0
    x[9] = 0.0
    x[10] = 0.0
    x[11] = 0.0
    cn, ce = water_current(P, prof, dz, x[2])
    R = rotation(0.0, 0.0, x[5])
    # body velocity relative to water = R^T (0 - current)
    for a in range(3):
        x[6 + a] = -(R[0, a] * cn + R[1, a] * ce)


@njit(cache=True)
def net_weight_in_water(t, x, u_in, P, prof, dz):
    """Net downward static load (N, earth frame) at the attitude of x, with the hull still in the water
    (no hydrodynamic load): > 0 presses the hull on the bottom, <= 0 lifts it off (as in advance's
    resting branch)."""
    still = x.copy()
    still[6:12] = 0.0
    F = external_loads(t, still, u_in, P, prof, dz)[0]
    R = rotation(x[3], x[4], x[5])
    return R[2, 0] * F[0] + R[2, 1] * F[1] + R[2, 2] * F[2]


@njit(cache=True)
def pivot_on_seabed(x, P, penetration):
    """Unilateral bottom contact of a hull that is not landing: lift it out of the bottom and remove
    the downward part of its velocity (an inelastic normal impact; the tangential motion is kept)."""
    x[2] -= penetration
    R = rotation(x[3], x[4], x[5])
    down = R[2, 0] * x[6] + R[2, 1] * x[7] + R[2, 2] * x[8]
    if down > 0.0:
        for a in range(3):
            x[6 + a] -= down * R[2, a]


@njit(cache=True)
def lowest_point_depth(x, P):
    """Depth of the lowest point of a cylindrical hull of length L and diameter D."""
    return (x[2] + 0.5 * P[Param.HULL_L] * abs(math.sin(x[4]))
            + 0.5 * P[Param.HULL_D] * math.cos(x[4]) * math.cos(x[3]))


@njit(cache=True)
def stiff_damping(x, P):
    """Linear damping B (generalised force = B·[v; ω]) treated implicitly by advance():
    body-rate damping K_q V² (Zhou Table 2.3) plus the linearised quadratic K|ω| (Nakamura §VI),
    and while the hull pierces the surface the wave-making heave and roll/pitch damping.
    These are the stiff modes: Tsukuyomi's roll damping decays at ~10-22 /s (K'p = -0.05)."""
    B = np.zeros((6, 6))
    V2 = x[6] * x[6] + x[7] * x[7] + x[8] * x[8]
    emerged = emerged_slices(P, x[2], x[4]).sum()
    sub = 1.0 - emerged
    B[3, 3] = P[Param.KQ1] * V2 * sub - P[Param.KPP] * abs(x[9])
    B[4, 4] = P[Param.KQ2] * V2 * sub - P[Param.KQQ] * abs(x[10])
    B[5, 5] = P[Param.KQ3] * V2 * sub - P[Param.KRR] * abs(x[11])
    if emerged > 0.0:
        ws = min(1.0, emerged / 0.02)
        R = rotation(x[3], x[4], x[5])
        for a in range(3):
            for b in range(3):
                B[a, b] -= ws * P[Param.SURF_HEAVE_DAMP] * R[2, a] * R[2, b]
        B[3, 3] -= ws * P[Param.SURF_ROT_DAMP]
        B[4, 4] -= ws * P[Param.SURF_ROT_DAMP]
    return B


@njit(cache=True)
def implicit_correction(x, y0, u_in, P, B, h):
    """y1 = y0 + (I − hA)⁻¹ (y_pred − y0), A = I6⁻¹B: L-stable filtering of the stiff damping
    (amplification 1/(1 − hλ)); an equilibrium of the full model stays exactly in place."""
    _implicit_correction(x, y0, B, h, generalized_inertia(u_in, P)[0])


@njit(cache=True)
def _implicit_correction(x, y0, B, h, I6):
    dy = x[6:12] - y0
    b = np.zeros(6)
    for a in range(6):
        for c in range(6):
            b[a] += I6[a, c] * dy[c]
    x[6:12] = y0 + solve6(I6 - h * B, b)


@njit(cache=True)
def stable_substep(x, u_in, P, horizon=0.1):
    """Largest RK4 substep for the modes left explicit (the damping in stiff_damping is implicit):
    translational damping 2 K_D0 V, K_β V, K_L V over m + m_f, and near the surface the waterplane
    heave and pitch springs ω² = ρ g D L/(m + m_f3), ρ g D L³/12/J_yy. RK4 is stable for |λh| <~ 2.8;
    returns 2/λ_max. `horizon`: the substep about to be taken, over which the surface crossing is
    looked ahead."""
    return _stable_substep(x, P, horizon, generalized_inertia(u_in, P)[0])


@njit(cache=True)
def _stable_substep(x, P, horizon, I6):
    V = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8])
    lam = (2.0 * P[Param.KD0] + abs(P[Param.KD])) * V / I6[0, 0]
    lam = max(lam, abs(P[Param.KBETA]) * V / I6[1, 1])
    lam = max(lam, abs(P[Param.KL]) * V / I6[2, 2])
    if x[2] < 0.5 * P[Param.HULL_L] + P[Param.HULL_D]:
        rho_g = P[Param.MASS] / P[Param.V0] * P[Param.G]
        lam = max(lam, math.sqrt(rho_g * P[Param.HULL_D] * P[Param.HULL_L] / I6[2, 2]))
        lam = max(lam, math.sqrt(rho_g * P[Param.HULL_D] * P[Param.HULL_L] ** 3 / 12.0 / I6[4, 4]))
        # while the hull is piercing the surface its wave damping switches on within a substep,
        # faster than the frozen implicit part follows: treat those rates as explicit then
        if _emergence_changing(x, P, max(horizon, 0.1)):
            lam = max(lam, P[Param.SURF_ROT_DAMP] / min(I6[3, 3], I6[4, 4]),
                      P[Param.SURF_HEAVE_DAMP] / I6[2, 2])
    return 2.0 / lam if lam > 0.0 else np.inf


@njit(cache=True)
def _emergence_changing(x, P, tau):
    """The emerged share `tau` seconds ahead (depth and pitch at their current rates) differs
    from now by more than 0.1 % of the hull: the surface crossing is under way. A look-ahead
    shorter than the substep missed a crossing within it, and RK4 blew up on the wave damping
    (a rolling Slocum G2 at the surface, 0.9 kg m² of roll inertia against 500 N m s)."""
    R = rotation(x[3], x[4], x[5])
    z_rate = R[2, 0] * x[6] + R[2, 1] * x[7] + R[2, 2] * x[8]
    pitch_rate = x[10] * math.cos(x[3]) - x[11] * math.sin(x[3])
    now = emerged_slices(P, x[2], x[4]).sum()
    ahead = emerged_slices(P, x[2] + z_rate * tau, x[4] + pitch_rate * tau).sum()
    return abs(ahead - now) > 1e-3


@njit(cache=True)
def advance(x, mode, t, dt, h_max, u_in, P, prof, dz, sb_n, sb_e, sb_d, info):
    """Advance by dt with substeps of at most h_max: RK4 on the model less its stiff linear damping,
    then an implicit correction for that damping (implicit_correction); substeps are shortened if the
    explicit part needs it (stable_substep). Hybrid seabed contact.

    Contact is a constraint, not a penalty spring, so no contact stiffness enters the integrator:
    touchdown is an inelastic impact that leaves the hull level on the bottom; while resting, the
    normal force is the net downward load, Coulomb friction holds or resists sliding, and the
    vehicle lifts off as soon as the net vertical load points up. Resting substeps cost one load
    evaluation and no integration.
    A state that has left every glider's envelope (BLOWN_UP_SPEED, BLOWN_UP_RATE) is an explicit step
    that diverged: x becomes NaN at once. info[INFO_STEPS] counts the substeps; with
    info[INFO_STEP_LIMIT] > 0, advance() returns when the count passes it (the caller's step budget).
    Returns the new mode; x is updated in place.
    """
    nsub = max(1, int(math.ceil(dt / h_max - 1e-9)))
    h_nom = dt / nsub
    done = 0.0
    I6 = generalized_inertia(u_in, P)[0]         # the inputs are held over dt
    xs = np.empty(12)                             # RK4 stage state
    while dt - done > 1e-9 * dt:
        left = dt - done
        h = min(h_nom, left)
        if left - h < 1e-9 * dt:
            h = left                                # last substep closes the interval exactly
        tt = t + done
        info[INFO_STEPS] += 1.0
        if 0.0 < info[INFO_STEP_LIMIT] < info[INFO_STEPS]:
            return mode                             # over the caller's step budget: x stays where it got
        if mode == FREE:
            if not (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] <= BLOWN_UP_SPEED * BLOWN_UP_SPEED
                    and abs(x[9]) + abs(x[10]) + abs(x[11]) <= BLOWN_UP_RATE):
                x[:] = np.nan                       # diverged (or already NaN): nothing left to integrate
                return mode
            hs = _stable_substep(x, P, h, I6)
            if hs < h:
                h = left / math.ceil(left / hs)     # equal stable substeps over what is left
            # RK4 on the model less its stiff damping (frozen at the step start), then an implicit
            # correction of the velocity increment for that damping
            B = stiff_damping(x, P)
            y0 = x[6:12].copy()
            k1 = _rhs_split(tt, x, u_in, P, prof, dz, B, y0, I6)
            for i in range(12):
                xs[i] = x[i] + 0.5 * h * k1[i]
            k2 = _rhs_split(tt + 0.5 * h, xs, u_in, P, prof, dz, B, y0, I6)
            for i in range(12):
                xs[i] = x[i] + 0.5 * h * k2[i]
            k3 = _rhs_split(tt + 0.5 * h, xs, u_in, P, prof, dz, B, y0, I6)
            for i in range(12):
                xs[i] = x[i] + h * k3[i]
            k4 = _rhs_split(tt + h, xs, u_in, P, prof, dz, B, y0, I6)
            vz = k1[2]
            for i in range(12):
                x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            _implicit_correction(x, y0, B, h, I6)
            seabed = seabed_at(sb_n, sb_e, sb_d, x[0], x[1])
            low = lowest_point_depth(x, P)
            if low >= seabed and (k4[2] < 0.0 or net_weight_in_water(tt + h, x, u_in, P, prof, dz) <= 0.0):
                # rising, or buoyant (the lift-off pivot on the tail): no penetration, no landing
                pivot_on_seabed(x, P, low - seabed)
            elif low >= seabed:
                info[INFO_TOUCHDOWNS] += 1.0
                info[INFO_TD_VZ] = vz
                info[INFO_TD_SPEED] = math.sqrt(k1[0] ** 2 + k1[1] ** 2 + k1[2] ** 2)
                _set_rest(x, P, prof, dz, seabed)
                mode = RESTING
        else:
            F, T, sub, rho = external_loads(tt, x, u_in, P, prof, dz)
            R = rotation(x[3], x[4], x[5])
            fe = matvec(R, F)
            normal = fe[2]
            info[INFO_NORMAL_N] = max(normal, 0.0)
            if normal <= 0.0:
                mode = FREE                         # buoyant: lift off from rest
                done += h
                continue
            # over-ground horizontal velocity while on the bottom
            cn, ce = water_current(P, prof, dz, x[2])
            ve = matvec(R, x[6:9])
            vn, vE = ve[0] + cn, ve[1] + ce
            speed = math.sqrt(vn * vn + vE * vE)
            fh = math.sqrt(fe[0] ** 2 + fe[1] ** 2)
            if speed < 1e-6 and fh <= P[Param.MU_S] * normal:
                done += h
                continue                            # static friction holds: nothing moves
            meff = P[Param.MASS] + P[Param.MF1]
            if speed > 1e-6:
                an = (fe[0] - P[Param.MU_K] * normal * vn / speed) / meff
                ae = (fe[1] - P[Param.MU_K] * normal * vE / speed) / meff
            else:
                an = fe[0] * (1.0 - P[Param.MU_K] * normal / fh) / meff
                ae = fe[1] * (1.0 - P[Param.MU_K] * normal / fh) / meff
            nvn, nve = vn + an * h, vE + ae * h
            if speed > 1e-6 and nvn * vn + nve * vE < 0.0:
                nvn, nve = 0.0, 0.0                 # friction stops the slide, it cannot reverse it
            x[0] += 0.5 * (vn + nvn) * h
            x[1] += 0.5 * (vE + nve) * h
            seabed = seabed_at(sb_n, sb_e, sb_d, x[0], x[1])
            x[2] = seabed - P[Param.REST_CLEAR]
            cn, ce = water_current(P, prof, dz, x[2])
            for a in range(3):
                x[6 + a] = R[0, a] * (nvn - cn) + R[1, a] * (nve - ce)
        done += h
    return mode
