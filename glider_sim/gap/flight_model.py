"""Pitch-driven flight model: a deployment's trim from its steady segments, and the flight products
(speed through water, angle of attack, vertical water velocity) of a 2-DOF model driven by the measured
pitch, buoyancy and density, calibrated by the vertical-velocity balance.

This is the model oceanographers take flight products from (Merckelbach, Smeed & Griffiths 2010 JTECH 27;
Merckelbach, Berger, Krahmann, Dengler & Carpenter 2019 JTECH 36, "A dynamic flight model for Slocum
gliders"; their gliderflight package), written here with scipy. The 6-DOF hindcast (glider_sim.gap.hindcast)
stays for what only it can give: the attitude dynamics, the turns and the effect search.

Forces are the vehicle file's own coefficients, which are K = ½ρ_ref S C at its reference density, scaled to
the in-situ density: lift L = (ρ/ρ_ref) K_L α U², drag D = (ρ/ρ_ref)(K_D0 + K_D α²) U² (Zhou 2012 Eq. 2.33;
the gliderflight form q S (a_w + a_h) α and q S (Cd0 + Cd1 α²)). Net buoyancy
B = g (ρ (V_g (1 − ε p) + V_b) − m_g) with V_g the neutral volume (neutral_volume_m3), ε the hull
compressibility, p the pressure and V_b the pumped volume (Merckelbach et al. 2019 Eq. 2).

API (part B of issue 22 starts its calibration from estimate_trim):

    estimate_trim(m: Measured, vehicle: Vehicle, fit_compressibility: bool = False,
                  rows: np.ndarray | None = None) -> Trim
        The deployment's trim from its steady dive and climb rows, as gliderflight's glidertrim makes it:
        the pitch fit tan θ = T1·V_b + T2·b_p + T3 (V_b pumped volume m³, b_p = battery_mm/1000 m; T2 is
        held at the vehicle's static value −m_battery/(Σ m z) when the battery does not move in those rows)
        and the vertical-velocity balance of the steady model, which fits V_g (at the vehicle's mass), K_D0
        and, if asked, ε. `rows` (bool mask) restricts the rows (e.g. a calibration half).
        Trim.values / Trim.stderr: {neutral_volume_m3, battery_neutral_position_m, K_D0[,
        compressibility_per_pa]} in glider_sim.engine.priors.CALIBRATABLE names and units; Trim.pitch_fit:
        {T1, T2, T3} with Trim.pitch_stderr; Trim.pitch_rows / ballast_rows: the data rows used;
        Trim.apply(vehicle) -> a Vehicle with the trim written in.

    flight_products(m, vehicle, model="dynamic", calibrate_rows=None, params=None) -> Products
        speed_mps, angle_of_attack_deg (the kernel's FRD sign: + diving), vertical_water_velocity_mps
        (+ up) per row of m, from the steady or dynamic model calibrated on `calibrate_rows` (default: every
        dive and climb row below MIN_DEPTH_M), or run with `params` (FlightParams, e.g. another
        deployment's Products.params) as given; Products.stats(rows) gives the w_water RMS and its mean
        on dives and on climbs.

Standard errors scale the least-squares covariance by n/n_eff, n_eff = n (1 − r₁)/(1 + r₁) with r₁ the
residuals' lag-1 autocorrelation (an AR(1) residual; consecutive rows are not independent).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, least_squares
from scipy.optimize.elementwise import find_root

from glider_sim.config import ConfigError
from glider_sim.engine.dynamics import HYDRO_INDEX, Param
from glider_sim.engine.effects import resolve_effects
from glider_sim.engine.priors import write_calibration
from glider_sim.engine.steady import solve_steady
from glider_sim.engine.vehicle import Vehicle, parse_vehicle
from glider_sim.gap.data import Measured
from glider_sim.gap.hindcast import FLIGHT_PRODUCTS, filled, settled_rows
from glider_sim.gap.segment import segment

G = 9.81
MIN_DEPTH_M = 5.0          # rows shallower than this are left out (surface waves, the pump's surface moves)
SURFACE_M = 0.5            # at or above this depth the glider is at the surface: the dynamic model is at rest
MIN_PITCH_DEG = 11.0       # glidertrim's pitch-fit selection (|θ| > 11°)
AOA_MAX_RAD = 0.35         # steady angle of attack searched in [0, 20°]
T2_REL_SE = 0.1            # T2 is fitted where the data give it within 10 % (else the vehicle's static value)


# ---- the data a pitch-driven model needs ---------------------------------------------------------

@dataclass
class FlightData:
    """The measured rows as a pitch-driven model sees them (SI units; + up for vertical rates)."""
    t: np.ndarray
    depth: np.ndarray          # m, + down
    pitch: np.ndarray          # rad, + nose up
    pumped: np.ndarray         # V_b, m³ (+ buoyant)
    battery: np.ndarray        # b_p, m (battery_mm / 1000, + forward)
    rho: np.ndarray            # in-situ density, kg/m³
    pressure: np.ndarray       # Pa, hydrostatic from the depth and the mean density
    dhdt: np.ndarray           # measured vertical rate −dz/dt, m/s (+ up)
    dive: np.ndarray           # bool: dive rows (glider_sim.gap.segment)
    climb: np.ndarray          # bool: climb rows
    steady: np.ndarray         # bool: rows whose actuators have been still (hindcast.settled_rows)


def flight_data(m: Measured, vehicle: Vehicle) -> FlightData:
    """FlightData of a record; a clear error names the column the model cannot do without."""
    for c in ("depth_m", "pitch_deg", "pump_cc"):
        if not m.has(c):
            raise ConfigError(m.source, c, "the pitch-driven flight model needs this column")
    depth = filled(m.col("depth_m"))
    rho = filled(m.col("density_kgm3"), vehicle.reference_density)
    seg = segment(m)
    dhdt = -np.gradient(depth, m.t) if len(m.t) > 1 else np.zeros(len(m.t))
    pressure = float(np.mean(rho)) * G * np.maximum(depth, 0.0)     # hydrostatic: m_depth is a pressure
    return FlightData(m.t, depth, np.radians(filled(m.col("pitch_deg"))), filled(m.col("pump_cc")) * 1e-6,
                      filled(m.col("battery_mm")) * 1e-3, rho, pressure, dhdt, seg.phase == "dive",
                      seg.phase == "climb", settled_rows(m))


def in_flight(d: FlightData) -> np.ndarray:
    """Dive and climb rows below MIN_DEPTH_M: the rows the vertical-velocity balance is judged on."""
    return (d.dive | d.climb) & (d.depth > MIN_DEPTH_M)


def steady_rows(d: FlightData) -> np.ndarray:
    """Steady nose-first glides: in flight, actuators settled, |θ| > MIN_PITCH_DEG, nose down in dives and
    up in climbs (glidertrim's selection, with the settling the steady model assumes)."""
    big = np.abs(d.pitch) > math.radians(MIN_PITCH_DEG)
    nose_first = (d.dive & (d.pitch < 0)) | (d.climb & (d.pitch > 0))
    return in_flight(d) & d.steady & big & nose_first


# ---- physical parameters -------------------------------------------------------------------------

@dataclass
class FlightParams:
    """What the 2-DOF models need of a vehicle: mass, neutral volume, compressibility, lift and drag
    coefficients at the reference density, and the added masses along and across the hull."""
    mass: float
    volume: float              # V_g, m³ at zero pump and pressure
    epsilon: float             # 1/Pa
    K_D0: float
    K_D: float
    K_L: float
    rho_ref: float
    added_surge: float         # kg, along the hull (gliderflight k1·m_g)
    added_heave: float         # kg, across it (gliderflight k2·m_g)

    @classmethod
    def of(cls, vehicle: Vehicle) -> "FlightParams":
        h = vehicle.hydro
        eps = vehicle.effects.get("hull_compressibility", {}).get("epsilon_per_pa", 0.0)
        return cls(vehicle.total_mass, vehicle.neutral_volume_m3, eps, h["K_D0"], h["K_D"], h["K_L"],
                   vehicle.reference_density, float(vehicle.added_mass[0]), float(vehicle.added_mass[2]))

    def buoyancy(self, d: FlightData) -> np.ndarray:
        """Net buoyancy B = g (ρ (V_g (1 − ε p) + V_b) − m_g), N (Merckelbach et al. 2019 Eq. 2)."""
        return G * (d.rho * (self.volume * (1.0 - self.epsilon * d.pressure) + d.pumped) - self.mass)


# ---- steady model --------------------------------------------------------------------------------

def steady_glide(pitch: np.ndarray, buoyancy: np.ndarray, rho: np.ndarray,
                 p: FlightParams) -> tuple[np.ndarray, np.ndarray]:
    """Steady glide at the measured pitch (Merckelbach et al. 2019 §2a, gliderflight's
    SteadyStateGliderModel): the glide angle γ = θ + α_gf, tan|γ| = D/L gives |α| from
    |α| K_L tan(|θ| + |α|) = K_D0 + K_D α² (density cancels), and |B| sin|γ| = D gives U.
    Returns (U m/s, α rad in the kernel's FRD sign: + diving); U = α = 0 where no glide exists: the
    buoyancy pushes against the pitch (gliderflight sets U = 0 there too) or no |α| ≤ 20° balances the
    pitch (|θ| of a few degrees, where the quasi-steady coefficients do not hold)."""
    th = np.abs(pitch)

    def mismatch(a, th):
        return a * p.K_L * np.tan(th + a) - (p.K_D0 + p.K_D * a * a)
    hi = np.minimum(AOA_MAX_RAD, 0.5 * math.pi - th - 1e-6)
    root = find_root(mismatch, (np.zeros_like(th), hi), args=(th,))
    a = np.where(root.success, root.x, 0.0)
    drag = (rho / p.rho_ref) * (p.K_D0 + p.K_D * a * a)
    U = np.sqrt(np.abs(buoyancy) * np.sin(th + a) / drag)
    glide = root.success & (np.sign(buoyancy) == np.sign(pitch))
    return np.where(glide, U, 0.0), np.where(glide, -np.sign(pitch) * a, 0.0)


def steady_w(d: FlightData, p: FlightParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(U, α, modelled vertical rate w = U sin γ, + up) of the steady model on every row."""
    U, alpha = steady_glide(d.pitch, p.buoyancy(d), d.rho, p)
    return U, alpha, U * np.sin(d.pitch - alpha)


# ---- dynamic model -------------------------------------------------------------------------------

def dynamic_glide(d: FlightData, p: FlightParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2-DOF unsteady glide (Merckelbach et al. 2019 §2b, gliderflight's DynamicGliderModel): horizontal
    and vertical velocity (u, w) of a body of mass m_g with added masses along (m₁) and across (m₃) the
    hull at the measured pitch θ, (m_g I + m₁ e₁e₁ᵀ + m₃ e₃e₃ᵀ) d(u, w)/dt = lift + drag + (0, B), with
    e₁ = (cos θ, sin θ), e₃ = (−sin θ, cos θ); the pitch, buoyancy and density are interpolated linearly
    between rows. Each stretch below SURFACE_M starts at rest at the surface row before it (the glider
    floats there) and is integrated with scipy's RK45 (rtol 1e-3, gliderflight's tolerance).
    Returns (U, α in the kernel's FRD sign, w + up) per row; 0 at the surface."""
    n = len(d.t)
    U, alpha, w_out = np.zeros(n), np.zeros(n), np.zeros(n)
    under = d.depth > SURFACE_M
    edges = np.flatnonzero(np.diff(np.concatenate([[0], under.astype(np.int8), [0]])))
    B, scale = p.buoyancy(d), d.rho / p.rho_ref
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a < 3:
            continue
        a = max(a - 1, 0)                    # from the last surface row, at rest
        u, w = _integrate(d.t[a:b], d.pitch[a:b], B[a:b], scale[a:b], p)
        U[a:b] = np.hypot(u, w)
        alpha[a:b] = np.where(U[a:b] > 1e-6, d.pitch[a:b] - np.arctan2(w, u), 0.0)
        w_out[a:b] = w
    U[~under], alpha[~under], w_out[~under] = 0.0, 0.0, 0.0
    return U, alpha, w_out


def _integrate(t: np.ndarray, pitch: np.ndarray, B: np.ndarray, scale: np.ndarray,
               p: FlightParams) -> np.ndarray:
    """(u, w) of dynamic_glide on one stretch of rows (uniform t), from rest."""
    t0, dt, last = float(t[0]), float(t[1] - t[0]), len(t) - 1
    m, m1, m3, kl, kd0, kd = p.mass, p.added_surge, p.added_heave, p.K_L, p.K_D0, p.K_D
    pitch, B, scale = pitch.tolist(), B.tolist(), scale.tolist()      # scalar access is faster on lists

    def rhs(time, y):
        k = min(max((time - t0) / dt, 0.0), last - 1e-9)
        i = int(k)
        f = k - i
        th = pitch[i] + f * (pitch[i + 1] - pitch[i])
        b = B[i] + f * (B[i + 1] - B[i])
        s = scale[i] + f * (scale[i + 1] - scale[i])
        u, w = y
        U2 = u * u + w * w
        gamma = math.atan2(w, u)
        a = gamma - th                       # gliderflight's sign: α < 0 diving
        lift = s * kl * a * U2
        drag = s * (kd0 + kd * a * a) * U2
        cg, sg = math.cos(gamma), math.sin(gamma)
        fx = -cg * drag + sg * lift
        fz = -cg * lift - sg * drag + b
        c, sn = math.cos(th), math.sin(th)
        # (m I + m1 e1 e1ᵀ + m3 e3 e3ᵀ)⁻¹ by its 2 × 2 inverse
        a11 = m + m1 * c * c + m3 * sn * sn
        a22 = m + m1 * sn * sn + m3 * c * c
        a12 = (m1 - m3) * c * sn
        det = a11 * a22 - a12 * a12
        return ((a22 * fx - a12 * fz) / det, (a11 * fz - a12 * fx) / det)
    sol = solve_ivp(rhs, (t0, float(t[-1])), (0.0, 0.0), t_eval=t, method="RK45", rtol=1e-3, atol=1e-4,
                    max_step=dt)
    if not sol.success or sol.y.shape[1] != len(t):
        raise ArithmeticError(f"the dynamic flight model did not integrate: {sol.message}")
    return sol.y


MODELS = {"steady": steady_w, "dynamic": dynamic_glide}
MODEL_NAMES = {"steady": "pitch-driven steady glide (2-DOF, Merckelbach et al. 2019 §2a)",
               "dynamic": "pitch-driven dynamic glide (2-DOF with added mass, Merckelbach et al. 2019 §2b)"}


# ---- calibration: the vertical-velocity balance ----------------------------------------------------

def _n_eff_factor(r: np.ndarray) -> float:
    """n/n_eff for AR(1) residuals: (1 + r₁)/(1 − r₁), r₁ the lag-1 autocorrelation (≥ 1)."""
    if len(r) < 3 or not np.std(r) > 0:
        return 1.0
    r1 = float(np.corrcoef(r[:-1], r[1:])[0, 1])
    r1 = min(max(r1, 0.0), 0.98)
    return (1.0 + r1) / (1.0 - r1)


# the fitted parameters' units in the fit: a step of one changes w by about a millimetre per second
FIT_SCALE = {"volume": 5e-6, "K_D0": 0.05, "epsilon": 5e-11}


def calibrate(d: FlightData, p: FlightParams, rows: np.ndarray, model: str = "steady",
              names: tuple = ("volume", "K_D0")) -> tuple[FlightParams, dict, float]:
    """Least squares of w_water = dhdt − w_model over `rows` (the vertical-velocity balance, Merckelbach et
    al. 2019 §3; glidertrim and gliderflight's Calibrate minimise the same), fitting `names` of
    FlightParams. Returns (the fitted parameters, their standard errors, the residual RMS)."""
    if int(rows.sum()) < 2 * len(names) + 5:
        raise ValueError(f"{int(rows.sum())} rows for the vertical-velocity balance: too few to fit "
                         f"{', '.join(names)}")
    fun = MODELS[model]
    x0 = np.array([getattr(p, k) / FIT_SCALE[k] for k in names])

    def params(x):
        q = copy.copy(p)
        for k, v in zip(names, x):
            setattr(q, k, float(v) * FIT_SCALE[k])
        return q

    def residual(x):
        q = params(x)
        if q.K_D0 <= 0.0:
            return np.full(int(rows.sum()), 1.0)
        return (d.dhdt - fun(d, q)[2])[rows]
    if model == "steady":
        lo = np.array([0.0 if k != "epsilon" else -1e2 for k in names])
        sol = least_squares(residual, x0, x_scale="jac", bounds=(lo, np.inf))
        x, r, J = sol.x, sol.fun, sol.jac
    else:
        x, r, J = _chord(residual, x0)
    dof = max(len(r) - len(names), 1)
    cov = np.linalg.pinv(J.T @ J) * float(r @ r) / dof * _n_eff_factor(r)
    se = {k: float(math.sqrt(max(cov[j, j], 0.0))) * FIT_SCALE[k] for j, k in enumerate(names)}
    return params(x), se, float(np.sqrt(np.mean(r ** 2)))


def _chord(residual, x0: np.ndarray, iterations: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Newton with the Jacobian of the start (the chord method, Kelley 1995, Iterative Methods for
    Linear and Nonlinear Equations §5.4): a dynamic model costs one integration per residual, and from the
    steady trim its residuals are nearly linear in the parameters. x is in FIT_SCALE units, and so is the
    finite-difference step (one unit: larger than the integrator's tolerance makes the residuals jitter).
    Stops when a step is below 0.01 unit. Returns (x, residual at x, Jacobian)."""
    r = residual(x0)
    J = np.column_stack([residual(x0 + np.eye(len(x0))[j]) - r for j in range(len(x0))])
    x = x0.copy()
    for _ in range(iterations):
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        x_new = x + step
        r_new = residual(x_new)
        if r_new @ r_new > r @ r:            # no better: keep the last point
            break
        x, r = x_new, r_new
        if np.all(np.abs(step) < 0.01):
            break
    return x, r, J


# ---- trim ----------------------------------------------------------------------------------------

def static_pitch_per_battery(vehicle: Vehicle) -> float:
    """T2 of a vehicle from its masses: moving the battery Δx forward turns the CG by m_b Δx about the
    CB, tan θ changes by −m_b Δx / (Σ m_i z_i) (static moment balance, Zhou 2012 Eq. 2.39), per m."""
    masses = [vehicle.hull, *vehicle.fixed, vehicle.battery] + ([vehicle.roll_mass] if vehicle.roll_mass
                                                                else [])
    fm_z = sum(pm.mass_kg * float(pm.position_m[2]) for pm in masses)
    if not fm_z > 0.0:
        raise ConfigError(vehicle.source, "masses", "the CG is not below the CB: no static pitch per "
                                                    "battery travel")
    return -vehicle.battery.mass_kg / fm_z


PITCH_GAIN_DEPTH_M = 20.0   # the 6-DOF steady glides of pitch_gain_moment are solved here (T1 ~ depth-free)
K_M_RANGE = (-400.0, 100.0)  # kg/rad: the root search's bracket (the G2's class value is about -70)


def pitch_gain_moment(vehicle: Vehicle, T1: float, T1_sd: float, pump_cc: float, density: float,
                      neutral_volume_m3: float | None = None) -> tuple:
    """The pitch-moment slope K_M whose 6-DOF steady glides reproduce a deployment's pump-to-pitch gain T1
    (glidertrim's tan θ = T1·V_b + T2·b_p + T3), and its standard error from T1's. The static moment
    balance of a steady glide, tan θ = [ρ x_p ΔV + (K_M + m_f3 − m_f1) α U²/g − fm_x] / fm_z (Zhou 2012
    Eq. 2.39 with the hydrodynamic pitch moment of Eq. 2.33), makes T1 the pump arm's moment plus the
    hydrodynamic moment's change with the angle of attack the pumped volume sets: with the pump arm and the
    masses fixed by the vehicle file, K_M is what T1 measures (the slope between ±pump_cc, as
    docs/slocum_g2/scripts/derive_vehicle.py derives the class value; scipy.optimize.brentq), solved at
    the deployment's ballast `neutral_volume_m3` (default: the vehicle's) in its water `density`. Raises
    ConfigError naming the pitch fit when no K_M in K_M_RANGE reproduces T1."""

    P = resolve_effects(vehicle).params.copy()
    if neutral_volume_m3 is not None:
        P[Param.V0] = neutral_volume_m3

    def gain(k_m: float) -> float:
        P[HYDRO_INDEX["K_M"]] = k_m
        up, dn = (solve_steady(vehicle, s * pump_cc, 0.0, density=density, depth_m=PITCH_GAIN_DEPTH_M,
                               params=P) for s in (1.0, -1.0))
        return (math.tan(math.radians(up.pitch_deg)) - math.tan(math.radians(dn.pitch_deg))) / (
            2e-6 * pump_cc)
    lo, hi = K_M_RANGE
    try:
        k_m = brentq(lambda k: gain(k) - T1, lo, hi, xtol=0.05)
    except (ValueError, RuntimeError) as exc:
        raise ConfigError(vehicle.source, "pitch_fit.T1",
                          f"no K_M in {K_M_RANGE} kg/rad reproduces T1 = {T1:.0f} /m³ in the steady glide "
                          f"({exc})") from exc
    step = 2.0
    slope = (gain(k_m + step) - gain(k_m - step)) / (2 * step)          # dT1/dK_M
    return float(k_m), float(abs(T1_sd / slope)) if slope else math.inf


def level_battery_x(vehicle: Vehicle) -> float:
    """Battery x (body frame, m) that puts the CG under the CB with the other masses as they are."""
    others = [vehicle.hull, *vehicle.fixed] + ([vehicle.roll_mass] if vehicle.roll_mass else [])
    return -sum(pm.mass_kg * float(pm.position_m[0]) for pm in others) / vehicle.battery.mass_kg


@dataclass
class Trim:
    """A deployment's trim (see the module docstring)."""
    values: dict                     # CALIBRATABLE name -> value
    stderr: dict                     # CALIBRATABLE name -> standard error
    pitch_fit: dict                  # T1 (/m³), T2 (/m), T3
    pitch_stderr: dict
    t2_fitted: bool                  # False: T2 held at the vehicle's static value
    pitch_rows: np.ndarray           # bool per data row
    ballast_rows: np.ndarray
    mass_kg: float
    density_kgm3: float              # median in-situ density of the ballast rows
    w_rms_mps: float                 # the vertical-velocity balance's residual RMS
    pitch_rms_deg: float
    params: FlightParams = field(repr=False, default=None)

    @property
    def neutral_density_kgm3(self) -> float:
        """The glider's density m_g / V_g at the surface (glidertrim's 'glider density')."""
        return self.mass_kg / self.values["neutral_volume_m3"]

    def weight_change_g(self, density_kgm3: float | None = None) -> float:
        """Mass to add (g; negative: remove) for neutral buoyancy at `density_kgm3` (default: the
        deployment's), as glidertrim reports: (ρ − m_g/V_g)·V_g."""
        rho = self.density_kgm3 if density_kgm3 is None else density_kgm3
        return 1e3 * (rho - self.neutral_density_kgm3) * self.values["neutral_volume_m3"]

    def apply(self, vehicle: Vehicle) -> Vehicle:
        """A copy of `vehicle` with this trim written where the vehicle file keeps each value."""
        raw = copy.deepcopy(vehicle.raw)
        write_calibration(raw, vehicle, self.values)
        return parse_vehicle(raw, vehicle.source)


def estimate_trim(m: Measured, vehicle: Vehicle, fit_compressibility: bool = False,
                  rows: np.ndarray | None = None) -> Trim:
    """The deployment's trim from its steady dive and climb rows (see the module docstring)."""
    d = flight_data(m, vehicle)
    sel = steady_rows(d) & (True if rows is None else np.asarray(rows, bool))
    if sel.sum() < 20 or not (sel & d.dive).any() or not (sel & d.climb).any():
        raise ConfigError(m.source, "pitch_deg", f"{int(sel.sum())} steady dive/climb rows: the trim needs "
                                                 "steady dives and climbs below 5 m")
    # pitch fit, tan θ = T1 V_b + T2 b_p + T3 (glidertrim estimate_pitch_relation); T2 held at the
    # vehicle's static value where the battery moves too little in these rows to give it within T2_REL_SE
    y = np.tan(d.pitch[sel])
    X = np.column_stack([d.pumped[sel], d.battery[sel], np.ones(int(sel.sum()))])
    coef, se, cov = _pitch_fit(X, y, [0, 1, 2])
    t2_static = static_pitch_per_battery(vehicle)
    t2_fitted = bool(se[1] < T2_REL_SE * abs(t2_static))
    if not t2_fitted:
        sub, sub_se, sub_cov = _pitch_fit(X[:, [0, 2]], y - t2_static * X[:, 1], [0, 1])
        coef, se = np.array([sub[0], t2_static, sub[1]]), np.array([sub_se[0], 0.0, sub_se[1]])
        cov = np.zeros((3, 3))
        cov[np.ix_([0, 2], [0, 2])] = sub_cov
    T1, T2, T3 = (float(c) for c in coef)
    level = -T3 / T2                                    # b_p that levels the glider at V_b = 0
    # the level battery position in the body frame is the vehicle's; its reading is `level`
    battery_neutral = level_battery_x(vehicle) - level
    var_level = (se[2] / T2) ** 2 + (T3 * se[1] / T2 ** 2) ** 2
    var_level += 2 * (-1 / T2) * (T3 / T2 ** 2) * cov[1, 2]
    # vertical-velocity balance (glidertrim calibrate): V_g at the vehicle's mass, K_D0, optionally ε
    p0 = FlightParams.of(vehicle)
    # from the glider neutral at the rows' median density and pressure: a start in other water (the last
    # deployment's ballast) can leave every dive or climb without a glide, where the residual is flat
    rho, pres = float(np.median(d.rho[sel])), float(np.median(d.pressure[sel]))
    p0.volume = p0.mass / rho / (1.0 - p0.epsilon * pres)
    names = ("volume", "K_D0", "epsilon") if fit_compressibility else ("volume", "K_D0")
    p, psd, w_rms = calibrate(d, p0, sel, "steady", names)
    values = {"neutral_volume_m3": p.volume, "battery_neutral_position_m": battery_neutral, "K_D0": p.K_D0}
    stderr = {"neutral_volume_m3": psd["volume"], "battery_neutral_position_m": math.sqrt(max(var_level, 0)),
              "K_D0": psd["K_D0"]}
    if fit_compressibility:
        values["compressibility_per_pa"] = p.epsilon
        stderr["compressibility_per_pa"] = psd["epsilon"]
    return Trim(values, stderr, {"T1": T1, "T2": T2, "T3": T3},
                {"T1": float(se[0]), "T2": float(se[1]), "T3": float(se[2])}, t2_fitted, sel, sel,
                p.mass, float(np.median(d.rho[sel])), w_rms,
                float(np.degrees(np.sqrt(np.mean((np.arctan(X @ coef) - d.pitch[sel]) ** 2)))), p)


def _pitch_fit(X: np.ndarray, y: np.ndarray, cols: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares y = X c: (c, standard errors, covariance), inflated for autocorrelated rows."""
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    cov = np.linalg.pinv(X.T @ X) * float(r @ r) / max(len(r) - len(cols), 1) * _n_eff_factor(r)
    return coef, np.sqrt(np.maximum(np.diag(cov), 0.0)), cov


# ---- flight products -----------------------------------------------------------------------------

@dataclass
class Products:
    """Flight products per row of a record, and where they come from."""
    model: str                       # 'steady' or 'dynamic'
    name: str                        # MODEL_NAMES[model]
    speed_mps: np.ndarray
    angle_of_attack_deg: np.ndarray
    vertical_water_velocity_mps: np.ndarray     # w_water = dhdt − w_model, + up
    params: FlightParams
    stderr: dict
    calibrate_rows: np.ndarray
    data: FlightData = field(repr=False, default=None)

    def stats(self, rows: np.ndarray | None = None) -> dict:
        """w_water RMS and its mean (m/s) over in-flight `rows` (default: every in-flight row), on dives,
        on climbs and on both."""
        d = self.data
        base = in_flight(d) & (True if rows is None else np.asarray(rows, bool))
        out = {}
        for key, sel in (("all", base), ("dive", base & d.dive), ("climb", base & d.climb)):
            w = self.vertical_water_velocity_mps[sel]
            out[key] = {"rows": int(sel.sum()),
                        "rms_mps": float(np.sqrt(np.mean(w ** 2))) if len(w) else None,
                        "mean_mps": float(np.mean(w)) if len(w) else None}
        return out

    def summary(self) -> dict:
        """Model name, its calibrated parameters and the w_water figures, for reports and sidecars."""
        p = self.params
        return {"model": self.model, "name": self.name,
                "parameters": {"neutral_volume_m3": p.volume, "K_D0": p.K_D0,
                               "compressibility_per_pa": p.epsilon, "mass_kg": p.mass, "K_D": p.K_D,
                               "K_L": p.K_L},
                "stderr": self.stderr, "calibration_rows": int(self.calibrate_rows.sum()),
                "w_water": self.stats()}


def flight_products(m: Measured, vehicle: Vehicle, model: str = "dynamic",
                    calibrate_rows: np.ndarray | None = None, params: FlightParams | None = None) -> Products:
    """Speed through water, angle of attack and vertical water velocity of the pitch-driven `model`,
    calibrated by the vertical-velocity balance on `calibrate_rows` (default: every in-flight row) from the
    steady trim (estimate_trim's V_g and K_D0), or with `params` as given (no calibration)."""
    if model not in MODELS:
        raise ValueError(f"unknown flight model {model!r} (known: {', '.join(MODELS)})")
    d = flight_data(m, vehicle)
    cal = in_flight(d) & (True if calibrate_rows is None else np.asarray(calibrate_rows, bool))
    stderr: dict = {}
    if params is None:
        trim = estimate_trim(m, vehicle, rows=calibrate_rows)
        params = trim.params
        stderr = {"volume": trim.stderr["neutral_volume_m3"], "K_D0": trim.stderr["K_D0"]}
        if model == "dynamic":
            params, stderr, _ = calibrate(d, params, cal, "dynamic")
    U, alpha, w = MODELS[model](d, params)
    return Products(model, MODEL_NAMES[model], U, np.degrees(alpha), d.dhdt - w, params, stderr, cal, d)


SIX_DOF = "6-DOF hindcast (glider_sim.gap.hindcast: windows driven by the measured actuators)"


def hindcast_products(m: Measured, vehicle: Vehicle, model: str = "dynamic") -> tuple[Products | None, dict]:
    """What `glider-sim hindcast` writes as its flight columns: the calibrated pitch-driven `model` where the
    data allow it, else the 6-DOF run's; returns (products or None, {"columns": column -> source,
    "flight_model": Products.summary() or {"not_used": why}})."""
    try:
        products = flight_products(m, vehicle, model)
    except (ConfigError, ValueError, ArithmeticError) as exc:
        return None, {"columns": {c: SIX_DOF for c in FLIGHT_PRODUCTS},
                      "flight_model": {"not_used": str(exc)}}
    source = f"{products.name}, calibrated by the vertical-velocity balance (glider_sim.gap.flight_model)"
    return products, {"columns": {c: source for c in FLIGHT_PRODUCTS}, "flight_model": products.summary()}
