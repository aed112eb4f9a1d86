"""The model and what the data hand the kernel: the parameter vector with its effects, the water column,
the seabed, the actuator inputs, and the rows the fits use (settled, unsteady, the measured turn rate)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.effects import resolve_effects
from glider_sim.engine.simulator import PROFILE_DZ_M
from glider_sim.engine.steady import flown_settings, least_damped_oscillation
from glider_sim.engine.vehicle import Vehicle
from glider_sim.gap.data import Measured
from glider_sim.gap.segment import Segments

TURN_SMOOTH_S = 10.0       # the measured heading rate is smoothed over this


@dataclass
class ModelSpec:
    """A vehicle plus effects resolved into what the hindcast needs: kernel parameters, actuator
    reported-to-true maps and sensor offsets, all through the effect registry's own apply functions."""
    P: np.ndarray
    pump_offset_cc: float = 0.0
    battery_offset_mm: float = 0.0
    wingtip_loss: float = 0.0
    depth_offset_m: float = 0.0
    pitch_bias_deg: float = 0.0
    compass_bias_deg: float = 0.0
    current_en: tuple = (0.0, 0.0, 0.0, 0.0)      # east, north, shear east, shear north
    wingtip_smooth: bool = False                  # missed steps as the mean loss (1 − f) per step
    pitch_drives: bool = False                    # longitudinal model: the true pitch drives the glide
    # input histories the log cannot tell apart (search.input_history_spread): the missed-pulse
    # accumulator's value at the start, and the inputs read this fraction of a logging interval later
    wingtip_phase: float = 0.0
    input_shift: float = 0.0

    @property
    def dynamic_key(self) -> tuple:
        """What changes the simulated trajectory (sensor offsets and the current do not: see module doc)."""
        P = self.P.copy()
        P[[dyn.Param.CUR_E, dyn.Param.CUR_N, dyn.Param.SHEAR_E, dyn.Param.SHEAR_N]] = 0.0
        return (P.tobytes(), self.pump_offset_cc, self.battery_offset_mm, self.wingtip_loss,
                self.wingtip_smooth, self.pitch_bias_deg if self.pitch_drives else 0.0, self.wingtip_phase,
                self.input_shift)


def model_spec(vehicle: Vehicle, effects: dict, calibration: dict | None = None) -> ModelSpec:
    """Kernel parameters of `vehicle` (its own effects, then the `calibration` values, engine.priors) with
    `effects` applied through the effect registry."""
    t = resolve_effects(vehicle, effects, calibration)
    P = t.params
    cur = (P[dyn.Param.CUR_E], P[dyn.Param.CUR_N], P[dyn.Param.SHEAR_E], P[dyn.Param.SHEAR_N])
    return ModelSpec(P, t.offsets["pump_cc"], t.offsets["battery_mm"], t.wingtip_missed_step_fraction,
                     t.depth_offset_m, math.degrees(t.pitch_bias_rad), math.degrees(t.heading_bias_rad), cur)


def environment_profile(m: Measured, vehicle: Vehicle, max_depth_m: float) -> tuple[np.ndarray, float]:
    """Kernel profile table from the measured CTD: density and temperature binned by depth (5 m),
    hydrostatic pressure p(z) = ∫ρ g dz; the vehicle's reference density where density is not measured."""
    n = int(math.ceil(max_depth_m / PROFILE_DZ_M)) + 1
    z = np.arange(n) * PROFILE_DZ_M
    depth = m.col("depth_m")

    def binned(name, default):
        v = m.col(name)
        ok = np.isfinite(v) & np.isfinite(depth)
        if ok.sum() < 3:
            return np.full(n, default)
        idx = np.clip(np.round(depth[ok] / PROFILE_DZ_M).astype(int), 0, n - 1)
        sums, counts = np.bincount(idx, v[ok], n), np.bincount(idx, None, n)
        have = counts > 0
        return np.interp(z, z[have], sums[have] / counts[have])
    prof = np.zeros((5, n))
    prof[dyn.PROF_RHO] = binned("density_kgm3", vehicle.reference_density)
    prof[dyn.PROF_TEMP] = binned("temperature_c", 10.0)
    g = 9.81
    prof[dyn.PROF_PRES] = cumulative_trapezoid(prof[dyn.PROF_RHO] * g, dx=PROFILE_DZ_M, initial=0.0)
    return prof, PROFILE_DZ_M


def seabed_depth(m: Measured) -> float:
    """Seabed depth from the altimeter (depth + range·cosφ·cosθ, median), else none (1e6 m)."""
    alt, depth = m.col("altitude_m"), m.col("depth_m")
    pitch, roll = (np.radians(np.nan_to_num(m.col(c))) for c in ("pitch_deg", "roll_deg"))
    tilt = np.cos(pitch) * np.cos(roll)
    ok = np.isfinite(alt) & (alt > 0.3) & np.isfinite(depth)
    if ok.sum() >= 5:
        return float(np.median(depth[ok] + alt[ok] * tilt[ok]))
    return 1e6


def filled(v: np.ndarray, default: float = 0.0) -> np.ndarray:
    ok = np.isfinite(v)
    if not ok.any():
        return np.full(len(v), default)
    idx = np.arange(len(v))
    return np.interp(idx, idx[ok], v[ok])


def kernel_inputs(m: Measured, vehicle: Vehicle, spec: ModelSpec) -> np.ndarray:
    """u_in at each row: true pump m³ and battery m (reported + effect offsets), lateral battery / roll
    mass m, true wingtip and rudder rad (the kernel loop interpolates between rows, _run_windows).
    Missed wingtip steps: each executed step loses the fraction f, so true = w₀ + (1 − f)(reported − w₀)
    (glider_sim.engine.actuators.WingtipStepper)."""
    pump, batt = filled(m.col("pump_cc")), filled(m.col("battery_mm"))
    roll_mass, wing = filled(m.col("roll_mass_mm")), filled(m.col("wingtip_deg"))
    rudder = filled(m.col("rudder_deg"))
    if spec.wingtip_loss > 0.0 and "wingtip" in vehicle.actuators:
        if spec.wingtip_smooth:        # differentiable mean: every step keeps (1 − f) of its travel
            wing = wing[0] + (1.0 - spec.wingtip_loss) * (wing - wing[0])
        else:
            wing = wingtip_true(wing, spec.wingtip_loss, vehicle.actuators["wingtip"]["step_deg"],
                                spec.wingtip_phase)
    lateral_battery = vehicle.roll_mass is None        # the 'roll_mass' actuator moves the battery sideways
    U = np.column_stack(np.broadcast_arrays(*dyn.kernel_inputs(
        pump + spec.pump_offset_cc, batt + spec.battery_offset_mm,
        battery_y_mm=roll_mass if lateral_battery else 0.0,
        roll_mass_mm=0.0 if lateral_battery else roll_mass,
        wingtip_deg=wing, rudder_deg=rudder)))
    if spec.input_shift:             # every actuator moved that fraction of a logging interval later
        t = m.t - m.t[0]
        later = np.clip(t - spec.input_shift * m.dt, 0.0, t[-1])
        U = np.column_stack([np.interp(later, t, U[:, k]) for k in range(U.shape[1])])
    return U


def wingtip_true(reported: np.ndarray, fraction: float, step_deg: float, phase: float = 0.0) -> np.ndarray:
    """True wingtip deflection from the reported step count, replaying the stepper's deterministic
    missed-pulse accumulator (engine.actuators.WingtipStepper): each executed pulse adds f, and each
    time the sum reaches 1 a pulse is lost; the true position starts at the reported one, the
    accumulator at `phase` (in [0, 1))."""
    steps = np.round(reported / step_deg).astype(np.int64)
    delta = np.diff(steps)
    moves = np.flatnonzero(delta)
    change = np.zeros(len(steps))
    acc = phase
    for i in moves:
        done = int(abs(delta[i]))
        acc += fraction * done
        lost = int(acc + 1e-9)
        acc = max(acc - lost, 0.0)
        change[i + 1] = np.sign(delta[i]) * (done - lost)
    return (steps[0] + np.cumsum(change)) * step_deg


def finite_or_zero(v: float) -> float:
    return float(v) if np.isfinite(v) else 0.0


def running_mean(v: np.ndarray, k: int = 5) -> np.ndarray:
    return np.convolve(np.pad(v, (k // 2, k // 2), mode="edge"), np.ones(k) / k, mode="valid")


def measured_turn_rate(m: Measured) -> np.ndarray:
    """Heading rate between consecutive rows, rad/s (0 in the last row), from the unwrapped measured heading
    smoothed over TURN_SMOOTH_S."""
    if len(m.t) < 2:
        return np.zeros(len(m.t))
    k = int(round(TURN_SMOOTH_S / m.dt)) | 1
    heading = running_mean(np.unwrap(np.radians(filled(m.col("heading_deg")))), k)
    return np.append(np.diff(heading) / np.diff(m.t), 0.0)


# damping ratio below which a mode keeps > 53 % of its amplitude per period: Zhou's climb has -0.01; every
# other glide seen has >= 0.26 (Zhou's dive, the G2 on comet 2019 and the 2014 files), Tsukuyomi none
LIGHT_DAMPING = 0.1


def observed_phases(m: Measured, vehicle: Vehicle, seg: Segments) -> set:
    """Flight phases where the hindcast runs the turn-rate observer (observe_turn_rate): those whose measured
    glide (median pitch and depth rate), flown by this vehicle (engine.steady.flown_settings: whatever
    its trim and ballast), has a lightly damped oscillation (least_damped_oscillation, ζ < LIGHT_DAMPING).
    An open-loop replay of inputs logged every few seconds cannot phase such a mode, which the onboard
    controller damped; a well-damped flight needs no observer."""
    out = set()
    density = m.col("density_kgm3")
    rate = np.gradient(filled(m.col("depth_m")), m.t) if len(m.t) > 1 else np.zeros(len(m.t))
    for phase in ("dive", "climb"):
        rows = seg.phase == phase
        pitch = m.col("pitch_deg")[rows]
        if not np.isfinite(pitch).any():
            continue
        rho = float(np.nanmedian(density[rows])) if np.isfinite(density[rows]).any() else None
        settings = flown_settings(vehicle, float(np.nanmedian(pitch)), float(np.median(rate[rows])), rho)
        if settings is None:            # this vehicle cannot fly the measured glide: nothing to linearise
            continue
        mode = least_damped_oscillation(vehicle, *settings, density=rho)
        if mode is not None and mode.damping_ratio < LIGHT_DAMPING:
            out.add(phase)
    return out


SETTLE_S = 60.0


# actuator moves this large (inflections) unsettle the flight
# (the rudder is a modelled input that a heading autopilot moves all the time: only a hard-over reversal
# counts)
STILL = {"pump_cc": 50.0, "battery_mm": 8.0, "wingtip_deg": 5.0, "roll_mass_mm": 8.0, "rudder_deg": 20.0}


def settled_rows(m: Measured, settle_s: float = SETTLE_S) -> np.ndarray:
    """True where no actuator has moved by more than STILL over the last settle_s and the attitude is
    not oscillating: the dynamic channels compare (nearly) steady flight, since the transient after a
    large move depends on actuator timing finer than the data's sample interval."""
    k = max(1, int(round(settle_s / m.dt)))
    out = np.ones(len(m.t), bool)
    for c, tol in STILL.items():
        v = filled(m.col(c))
        origin = k // 2            # trailing window [i - k, i]
        span = maximum_filter1d(v, k + 1, origin=origin) - minimum_filter1d(v, k + 1, origin=origin)
        out &= span <= tol
    return out & ~unsteady_rows(m) & ~tail_first_rows(m)


def tail_first_rows(m: Measured, min_rate: float = 0.02) -> np.ndarray:
    """Rows where the glider is not gliding nose-first: nose up while descending or nose down while
    ascending (stalled at an inflection, sinking tail first). The quasi-steady hydrodynamic model
    (Zhou 2012 §2.5.3) holds for nose-first glides only, so the dynamic channels skip these rows."""
    depth = filled(m.col("depth_m"))
    pitch = filled(m.col("pitch_deg"))
    rate = np.gradient(depth, m.t) if len(depth) > 1 else np.zeros(len(depth))
    return (np.abs(rate) > min_rate) & (np.sign(pitch) == np.sign(rate)) & (np.abs(pitch) > 3.0)


UNSTEADY_DEG = 0.5


def unsteady_rows(m: Measured, span_s: float = 60.0) -> np.ndarray:
    """Rows inside an attitude oscillation: the 60 s running RMS of roll or pitch about its running
    mean exceeds UNSTEADY_DEG and three times its median over the record. A hindcast started from
    samples cannot reproduce the phase of such an
    oscillation (e.g. a growing lateral mode in climbs, wave action), so the dynamic channels skip it."""
    k = max(3, int(round(span_s / m.dt)) | 1)
    bad = np.zeros(len(m.t), bool)
    for c in ("roll_deg", "pitch_deg"):
        v = filled(m.col(c))
        if len(v) < k:
            continue

        def pad(a):
            return np.pad(a, (k // 2, k // 2), mode="edge")
        mean = np.convolve(pad(v), np.ones(k) / k, mode="valid")
        hf = np.sqrt(np.convolve(pad((v - mean) ** 2), np.ones(k) / k, mode="valid"))
        bad |= hf > max(UNSTEADY_DEG, 3.0 * float(np.median(hf)))
    return bad
