"""Steady glide and steady spiral solved directly from the 6-DOF equations (no time simulation).

A steady spiral has constant body velocity and a body rate ω = ψ̇·Rᵀe3 (Zhou 2012 §2.7; reference §7);
the unknowns (u, v, w, φ, θ, ψ̇) make the six momentum derivatives zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.differentiate import jacobian
from scipy.optimize import least_squares, root

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.effects import resolve_effects
from glider_sim.engine.frames import rotation
from glider_sim.engine.vehicle import Vehicle


def uniform_profile(rho: float, temp_c: float = 10.0, max_depth_m: float = 100.0, g: float = 9.81,
                    dz: float = 10.0) -> tuple[np.ndarray, float]:
    """Kernel profile table for a uniform water column (hydrostatic pressure ρ g z)."""
    n = max(2, int(math.ceil(max_depth_m / dz)) + 1)
    z = np.arange(n) * dz
    prof = np.zeros((5, n))
    prof[dyn.PROF_RHO] = rho
    prof[dyn.PROF_TEMP] = temp_c
    prof[dyn.PROF_PRES] = rho * g * z
    return prof, dz


@dataclass
class SteadyResult:
    speed_mps: float
    pitch_deg: float
    roll_deg: float
    aoa_deg: float
    sideslip_deg: float
    glide_angle_deg: float          # path angle to the horizontal, magnitude
    vertical_speed_mps: float       # depth rate, + descending (Zhou 2012 Table 2.5 convention)
    horizontal_speed_mps: float
    turn_rate_deg_s: float
    turn_radius_m: float | None
    turn_direction: str | None      # 'starboard' (clockwise from above) or 'port'
    lift_n: float
    drag_n: float
    net_buoyancy_n: float           # + buoyant
    body_velocity_mps: tuple
    body_rates_radps: tuple

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _state(z: np.ndarray, depth: float) -> np.ndarray:
    u, v, w, phi, theta, psidot = z
    k = np.array([-math.sin(theta), math.cos(theta) * math.sin(phi), math.cos(theta) * math.cos(phi)])
    x = np.zeros(12)
    x[2] = depth
    x[3], x[4] = phi, theta
    x[6:9] = u, v, w
    x[9:12] = psidot * k
    return x


def solve_steady(vehicle: Vehicle, pump_cc: float, battery_mm: float, roll_mass_mm: float = 0.0,
                 battery_y_mm: float = 0.0, wingtip_deg: float = 0.0, density: float | None = None,
                 depth_m: float = 50.0, params: np.ndarray | None = None,
                 rudder_deg: float = 0.0) -> SteadyResult:
    """Steady flight for fixed actuator settings; raises RuntimeError when no equilibrium is found.
    `params`: the kernel parameter vector (default: the vehicle's, with its own effects)."""
    rho = vehicle.reference_density if density is None else density
    P = resolve_effects(vehicle).params if params is None else params
    prof, dz = uniform_profile(rho, max_depth_m=depth_m + 20.0, g=P[dyn.Param.G])
    full = np.array(dyn.kernel_inputs(pump_cc, battery_mm, battery_y_mm, roll_mass_mm, wingtip_deg,
                                      rudder_deg))
    lateral = [dyn.Input.BATTERY_Y_M, dyn.Input.ROLL_MASS_Y_M, dyn.Input.WINGTIP_RAD, dyn.Input.RUDDER_RAD]

    def inputs(scale: float) -> np.ndarray:
        u = full.copy()
        u[lateral] *= scale
        return u

    def residual(z, u_in):
        return dyn.rhs(0.0, _state(z, depth_m), u_in, P, prof, dz)[6:12]

    x0 = _state(np.zeros(6), depth_m)
    F, _, _, _ = dyn.external_loads(0.0, x0, inputs(0.0), P, prof, dz)
    net_down = F[2]                                  # at rest and level: weight minus buoyancy
    if abs(net_down) < 1e-9:
        raise RuntimeError("vehicle is neutrally buoyant: no steady glide")
    sign = 1.0 if net_down > 0 else -1.0             # +1 dives, -1 climbs
    gamma = math.radians(30.0)
    speed = math.sqrt(abs(net_down) * math.sin(gamma) / P[dyn.Param.KD0])
    alpha = sign * math.radians(2.0)
    z = np.array([speed * math.cos(alpha), 0.0, speed * math.sin(alpha),
                  0.0, -sign * (gamma - abs(alpha)), 0.0])
    steps = [0.0] + ([s for s in np.linspace(0.1, 1.0, 10)] if np.any(full[lateral] != 0.0) else [])
    for scale in steps:                              # continuation from the symmetric glide
        sol = root(residual, z, args=(inputs(scale),), method="hybr", options={"xtol": 1e-12})
        if not sol.success or np.max(np.abs(residual(sol.x, inputs(scale)))) > 1e-8:
            raise RuntimeError(f"no steady flight found ({sol.message})")
        z = sol.x
    return _describe(z, inputs(1.0), P, prof, dz, depth_m)


def _describe(z, u_in, P, prof, dz, depth_m) -> SteadyResult:
    u, v, w, phi, theta, psidot = z
    x = _state(z, depth_m)
    R = rotation(phi, theta, 0.0)
    vel_earth = R @ x[6:9]
    horizontal = math.hypot(vel_earth[0], vel_earth[1])
    speed = math.sqrt(u * u + v * v + w * w)
    alpha = math.atan2(w, u)
    beta = math.asin(v / speed)
    drag, _, lift, _, _, _ = dyn.stream_loads(P, 0.0, alpha, beta, speed * speed, *x[9:12])
    x_rest = x.copy()
    x_rest[6:12] = 0.0
    F, _, _, _ = dyn.external_loads(0.0, x_rest, u_in, P, prof, dz)
    turning = abs(psidot) > 1e-7
    return SteadyResult(
        speed_mps=speed, pitch_deg=math.degrees(theta), roll_deg=math.degrees(phi),
        aoa_deg=math.degrees(alpha), sideslip_deg=math.degrees(beta),
        glide_angle_deg=abs(math.degrees(math.atan2(vel_earth[2], horizontal))),
        vertical_speed_mps=float(vel_earth[2]), horizontal_speed_mps=horizontal,
        turn_rate_deg_s=math.degrees(psidot),
        turn_radius_m=horizontal / abs(psidot) if turning else None,
        turn_direction=("starboard" if psidot > 0 else "port") if turning else None,
        lift_n=lift, drag_n=drag, net_buoyancy_n=float(-(R @ F)[2]),
        body_velocity_mps=(u, v, w), body_rates_radps=tuple(x[9:12]))


@dataclass
class Mode:
    """An oscillatory mode of the linearised flight: eigenvalue σ ± iω."""
    growth_per_s: float             # σ (> 0 grows)
    frequency_rad_s: float          # ω
    damping_ratio: float            # ζ = −σ/|λ|


def least_damped_oscillation(vehicle: Vehicle, pump_cc: float, battery_mm: float,
                             density: float | None = None, depth_m: float = 50.0,
                             params: np.ndarray | None = None) -> Mode | None:
    """The oscillatory mode with the smallest damping ratio of the steady glide at these settings (eigenvalues
    of the 6-DOF equations linearised in φ, θ, u, v, w, p, q, r by central differences, scipy.differentiate;
    position and heading are neutral), or None when every mode is real. RuntimeError as solve_steady."""
    rho = vehicle.reference_density if density is None else density
    P = resolve_effects(vehicle).params if params is None else params
    prof, dz = uniform_profile(rho, max_depth_m=depth_m + 20.0, g=P[dyn.Param.G])
    steady = solve_steady(vehicle, pump_cc, battery_mm, density=rho, depth_m=depth_m, params=P)
    x0 = np.zeros(12)
    x0[2] = depth_m
    x0[3], x0[4] = math.radians(steady.roll_deg), math.radians(steady.pitch_deg)
    x0[6:9], x0[9:12] = steady.body_velocity_mps, steady.body_rates_radps
    u_in = np.array(dyn.kernel_inputs(pump_cc, battery_mm))
    idx = [3, 4, 6, 7, 8, 9, 10, 11]

    def f(z):                                  # vectorised over trailing axes, as scipy.differentiate asks
        out = np.empty(z.shape)
        for k in np.ndindex(z.shape[1:]):
            x = x0.copy()
            x[idx] = z[(slice(None),) + k]
            out[(slice(None),) + k] = dyn.rhs(0.0, x, u_in, P, prof, dz)[idx]
        return out
    J = jacobian(f, x0[idx], initial_step=1e-4).df
    lam = np.linalg.eigvals(J)
    lam = lam[lam.imag > 1e-9]
    if not len(lam):
        return None
    zeta = -lam.real / np.abs(lam)
    k = int(np.argmin(zeta))
    return Mode(float(lam[k].real), float(lam[k].imag), float(zeta[k]))


def flown_settings(vehicle: Vehicle, pitch_deg: float, depth_rate_mps: float, density: float | None = None,
                   params: np.ndarray | None = None) -> tuple[float, float] | None:
    """Pump (cc) and battery (mm) of the steady glide that pitches `pitch_deg` and descends at
    `depth_rate_mps` (+ down): the measured flight in this vehicle's terms, whatever its trim and ballast
    (scipy.optimize.least_squares within the actuators' travel widened by half of it either way); None if
    that travel does not reach it within 0.1 deg and 1 % of the depth rate."""
    if not (math.isfinite(pitch_deg) and math.isfinite(depth_rate_mps)):
        return None
    bounds = []
    for name, unit, default in (("pump", "cc", 250.0), ("battery", "mm", 20.0)):
        travel = vehicle.actuators.get(name, {})
        lo, hi = float(travel.get(f"min_{unit}", -default)), float(travel.get(f"max_{unit}", default))
        bounds.append((lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo)))
    (p_lo, p_hi), (b_lo, b_hi) = bounds

    def mismatch(z):
        try:
            r = solve_steady(vehicle, z[0], z[1], density=density, params=params)
        except RuntimeError:
            return np.array([1e3, 1e3])
        return np.array([r.pitch_deg - pitch_deg, 100.0 * (r.vertical_speed_mps - depth_rate_mps)])
    start = [0.5 * (p_hi if depth_rate_mps < 0.0 else p_lo), 0.5 * (b_lo + b_hi)]
    sol = least_squares(mismatch, start, bounds=([p_lo, b_lo], [p_hi, b_hi]), x_scale=[50.0, 5.0],
                        diff_step=1e-3)
    if abs(sol.fun[0]) > 0.1 or abs(sol.fun[1]) > max(abs(depth_rate_mps), 0.01):
        return None
    return float(sol.x[0]), float(sol.x[1])
