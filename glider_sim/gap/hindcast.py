"""Step 2: hindcast. The 6-DOF kernel driven by the measured actuator positions, in windows that are
re-initialised from the measured state so that model errors do not integrate away.

A *full run* tiles the whole record: consecutive windows are chained (velocity, rates, horizontal
position and seabed contact carry over; depth and heading are re-set from the measurement at every
window start, which starts no transient since neither enters the forces). A *fit run* simulates only
a subset of windows, each started from a reference full run's state at that row with the measured
depth and heading; its first `burn_in_s` is left out of the residuals so that a candidate's new
equilibrium has settled. A flight after a seabed rest starts unchained, from the measured state at the
measured lift-off (LIFTOFF_M).

In a flight phase whose glide has a lightly damped oscillation (observed_phases), a turn-rate observer
with washout (_observe_turn_rate) damps the model's oscillation toward the measured heading rate: the
onboard controller damped it between the logged rows, which an open-loop replay cannot phase. Its
washout passes a steady turn-rate error, so the steady residuals keep their meaning.

Residual channels (model − measured, all in reading space):
  depth          depth change since the window's reference row, less its window mean (the start
                 depth carries no information), m: the depth-rate channel
  pitch, roll    attitude, deg
  heading        heading change since the reference row, less its window mean, deg (turn rate)
  speed          speed through water, m/s (only where measured)
  surface_depth  floating depth at the surface, m (sees the pressure-sensor zero)
  position       displacement between consecutive GPS fixes, east and north (dead reckoning), each pair
                 scaled to a common 10 m uncertainty (σ² = 2σ_gps² + (5 % of the distance flown)²)
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange
from scipy.integrate import cumulative_trapezoid
from scipy.ndimage import maximum_filter1d, minimum_filter1d
from scipy.optimize.elementwise import find_root
from scipy.stats import median_abs_deviation

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.effects import resolve_effects
from glider_sim.engine.frames import rotation, wrap_180, wrap_360
from glider_sim.engine.simulator import PROFILE_DZ_M
from glider_sim.engine.steady import flown_settings, least_damped_oscillation
from glider_sim.engine.vehicle import Vehicle
from glider_sim.gap.cost import STEP_BUDGET_PER_S, RunCost
from glider_sim.gap.data import Measured
from glider_sim.gap.segment import Segments

WINDOW_S = 600.0           # hindcast window length
BURN_IN_S = 60.0           # fit-run windows: rows left out while a candidate's equilibrium settles
H_DEEP, H_SURFACE = 2.0, 0.5   # kernel substeps: deep and fast / near the surface or below 0.35 m/s (the
                               # kernel shortens them further when stability needs it)
# per output row: north, east, depth, roll, pitch, heading, speed through water, contact mode, horizontal
# speed through water, its direction less the heading (rad), angle of attack (rad), depth rate (+ down)
NOUT = 12
# the turn-rate observer's relaxation (/s) and washout (s): on Zhou's linearised climb they damp the 9 s
# oscillation (σ +0.007/s -> the glide's own slowest mode, -0.065/s)
YAW_DAMPING = 0.2
TURN_WASHOUT_S = 15.0
TURN_SMOOTH_S = 10.0       # the measured heading rate is smoothed over this
ARITHMETIC = (ZeroDivisionError, FloatingPointError)      # the kernel's failures on a model it cannot fly
O_SPEED, O_MODE, O_UH, O_DCHI, O_AOA, O_ZDOT = 6, 7, 8, 9, 10, 11
DYNAMIC_CHANNELS = ("depth", "pitch", "roll", "heading", "speed")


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


# ---- environment and inputs from the data -----------------------------------------------------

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


def _filled(v: np.ndarray, default: float = 0.0) -> np.ndarray:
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
    pump, batt = _filled(m.col("pump_cc")), _filled(m.col("battery_mm"))
    roll_mass, wing = _filled(m.col("roll_mass_mm")), _filled(m.col("wingtip_deg"))
    rudder = _filled(m.col("rudder_deg"))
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


# ---- the kernel loop --------------------------------------------------------------------------

@njit(cache=True)
def _flight_outputs(x, mode, out_row):
    """Speed through water, horizontal speed and its direction relative to the heading, angle of attack and
    depth rate through water of state x (water-relative body velocity, Fossen 2011 §10.3); 0 at rest."""
    out_row[O_SPEED] = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8])
    out_row[O_MODE] = mode
    if mode == dyn.RESTING:
        out_row[O_UH] = out_row[O_DCHI] = out_row[O_AOA] = out_row[O_ZDOT] = 0.0
        return
    R = rotation(x[3], x[4], x[5])
    vn = R[0, 0] * x[6] + R[0, 1] * x[7] + R[0, 2] * x[8]
    ve = R[1, 0] * x[6] + R[1, 1] * x[7] + R[1, 2] * x[8]
    out_row[O_UH] = math.sqrt(vn * vn + ve * ve)
    d = math.atan2(ve, vn) - x[5]
    out_row[O_DCHI] = math.atan2(math.sin(d), math.cos(d))
    out_row[O_AOA] = math.atan2(x[8], x[6])
    out_row[O_ZDOT] = R[2, 0] * x[6] + R[2, 1] * x[7] + R[2, 2] * x[8]


@njit(cache=True)
def _turn_rate(x):
    """Euler heading rate ψ̇ = (q sinφ + r cosφ)/cosθ (Fossen 2011 Eq. 2.29)."""
    return (x[10] * math.sin(x[3]) + x[11] * math.cos(x[3])) / math.cos(x[4])


@njit(cache=True)
def _observe_turn_rate(x, measured_rate, washed, gain, washout):
    """Turn-rate observer with washout, as a yaw damper with washout (Stevens & Lewis 2003, Aircraft Control
    and Simulation §4.7): the part of the turn-rate error ψ̇ − ψ̇_measured faster than the washout (the error
    less its low-passed value `washed[0]`, updated by `washout`) is relaxed by `gain`, about the vertical
    axis only, Δω = Δψ̇ (−sinθ, cosθ sinφ, cosθ cosφ) (Fossen 2011 Eq. 2.29), so that φ̇ and θ̇ are left as
    they are. A steady turn-rate error passes the washout, so steady residuals are unchanged; a lightly
    damped lateral oscillation that an onboard controller damped between the logged rows (which a replay of
    the logged inputs cannot phase) is damped."""
    error = _turn_rate(x) - measured_rate
    washed[0] += washout * (error - washed[0])
    d = -gain * (error - washed[0])
    x[9] -= d * math.sin(x[4])
    x[10] += d * math.cos(x[4]) * math.sin(x[3])
    x[11] += d * math.cos(x[4]) * math.cos(x[3])


@njit(cache=True)
def _flyable(x):
    """The kernel can go on from x: finite, not tumbling (|roll| <= 120°, |pitch| <= 86°, rates <= 2 rad/s),
    no faster than 3 m/s, above 100 km."""
    return (np.all(np.isfinite(x)) and abs(x[3]) <= 2.1 and abs(x[4]) <= 1.5
            and x[6] * x[6] + x[7] * x[7] + x[8] * x[8] <= 9.0
            and abs(x[9]) + abs(x[10]) + abs(x[11]) <= 2.0 and x[2] <= 1e5)


@njit(cache=True, parallel=True)
def _run_windows(x_init, chain, starts, lengths, t, U, P, prof, dz, sb_n, sb_e, sb_d, h_deep, h_surf,
                 surf_zone, turn_rate, yaw_gain, budget_per_s, out, steps, stop_t):
    """Run each window from its initial state; out rows are window-major (row offset = cumsum of lengths).
    A chain (a window and the ones that continue it) runs in order; chains are independent, so they
    run in parallel (numba prange): a fit run's windows are all unchained. steps[w] receives the kernel
    substeps of window w; a chain that passes its step budget (budget_per_s × its simulated seconds)
    stops there: stop_t[w] is the time it stopped at in that window (NaN elsewhere)."""
    nw = starts.shape[0]
    first = np.zeros(nw + 1, np.int64)          # row offset of each window
    first[1:] = np.cumsum(lengths)
    heads = np.empty(nw + 1, np.int64)         # first window of each chain, then nw
    n = 0
    for w in range(nw):
        if w == 0 or not chain[w]:
            heads[n] = w
            n += 1
    heads[n] = nw
    ok = np.ones(n, np.bool_)
    for g in prange(n):
        ok[g] = _run_chain(heads[g], heads[g + 1], x_init, chain, starts, lengths, first, t, U, P, prof,
                           dz, sb_n, sb_e, sb_d, h_deep, h_surf, surf_zone, turn_rate, yaw_gain,
                           budget_per_s, out, steps, stop_t)
    return ok.all()


@njit(cache=True)
def _run_chain(w0, w1, x_init, chain, starts, lengths, first, t, U, P, prof, dz, sb_n, sb_e, sb_d, h_deep,
               h_surf, surf_zone, turn_rate, yaw_gain, budget_per_s, out, steps, stop_t):
    """Windows w0..w1-1 in order, each continuing the previous one's state where chained and that state
    is flyable (_flyable), else from its initial state (which may be a measured tumble: the kernel flies
    out of it or diverges, and advance() stops a blow-up at once). The chain's substeps are counted
    against its step budget; past it the chain stops and its remaining rows are NaN, as after a
    divergence."""
    x = np.zeros(12)
    info = np.zeros(dyn.NINFO)
    seconds = 0.0
    for w in range(w0, w1):
        seconds += t[starts[w] + lengths[w] - 1] - t[starts[w]]
    info[dyn.INFO_STEP_LIMIT] = max(budget_per_s * seconds, 1.0) if budget_per_s > 0.0 else 0.0
    washed = np.zeros(1)          # the observer's low-passed turn-rate error
    mode = dyn.FREE
    ok = True
    for w in range(w0, w1):
        i0 = starts[w]
        r = first[w]
        before = info[dyn.INFO_STEPS]
        if chain[w] and _flyable(x):
            x[2] = x_init[w, 2]
            x[5] = x_init[w, 5]
        else:
            x[:] = x_init[w]
            mode = dyn.FREE
            washed[0] = 0.0
        for k in range(lengths[w]):
            i = i0 + k
            out[r, 0:6] = x[0:6]
            _flight_outputs(x, mode, out[r])
            r += 1
            if k == lengths[w] - 1:
                break
            dt = t[i + 1] - t[i]
            slow = x[6] * x[6] + x[7] * x[7] + x[8] * x[8] < 0.1225     # < 0.35 m/s: rotation lightly damped
            h = h_surf if (x[2] < surf_zone or slow) else h_deep
            # the actuators move between the logged rows: first-order hold, each substep driven by the
            # input interpolated at its midpoint
            nsub = max(1, int(math.ceil(dt / h - 1e-9)))
            for j in range(nsub):
                u = U[i] + ((j + 0.5) / nsub) * (U[i + 1] - U[i])
                mode = dyn.advance(x, mode, t[i] + j * dt / nsub, dt / nsub, h, u, P, prof, dz,
                                   sb_n, sb_e, sb_d, info)
                if 0.0 < info[dyn.INFO_STEP_LIMIT] < info[dyn.INFO_STEPS]:
                    break
                if mode != dyn.RESTING and yaw_gain[i] > 0.0:
                    # not below 0.35 m/s, where the flight's own yaw dynamics are weak
                    gain = 0.0 if slow else 1.0 - math.exp(-yaw_gain[i] * dt / nsub)
                    _observe_turn_rate(x, turn_rate[i], washed, gain,
                                       1.0 - math.exp(-dt / nsub / TURN_WASHOUT_S))
            if 0.0 < info[dyn.INFO_STEP_LIMIT] < info[dyn.INFO_STEPS]:
                # over the step budget: this window and the rest of the chain are not simulated
                steps[w] = info[dyn.INFO_STEPS] - before
                stop_t[w] = t[i]
                out[r:first[w1], :] = np.nan
                return False
            if not _flyable(x):
                # diverged, tumbling or faster than 3 m/s: give up on this window
                out[r:first[w + 1], :] = np.nan
                ok = False
                break
        steps[w] = info[dyn.INFO_STEPS] - before
    return ok


@dataclass
class Windows:
    starts: np.ndarray      # first row of each window
    lengths: np.ndarray     # rows (consecutive windows share their boundary row)
    phase: list             # phase of each window
    chain: np.ndarray       # bool: continues the previous window

    def subset(self, idx) -> "Windows":
        idx = np.asarray(idx, int)
        return Windows(self.starts[idx], self.lengths[idx], [self.phase[i] for i in idx],
                       np.zeros(len(idx), bool))

    def rows(self) -> np.ndarray:
        return np.concatenate([np.zeros(0, int)] + [np.arange(s, s + n)
                                                    for s, n in zip(self.starts, self.lengths)])


LIFTOFF_M = 1.0           # a flight after a seabed rest starts where the measured depth has risen this much


def make_windows(m: Measured, seg: Segments, window_s: float = WINDOW_S) -> Windows:
    """Split every segment with data into windows of at most window_s, sharing boundary rows."""
    starts, lengths, phases, chain = [], [], [], []
    prev_end = -1
    per = max(2, int(round(window_s / m.dt)))
    depth = _filled(m.col("depth_m"))
    for s in seg.segments:
        a, b = s.i0, s.i1              # rows a..b-1
        if b - a < 2:
            continue
        if a > 0 and prev_end == a - 1:
            a -= 1                      # share the boundary row with the previous segment
        restart = False
        if phases and phases[-1] == "rest" and prev_end == a:
            lift = a + int(np.argmax(depth[a:b] < depth[a] - LIFTOFF_M))
            if depth[lift] < depth[a] - LIFTOFF_M and lift < b - 2:
                # the rest lasts until the measured lift-off, and the flight starts from the measured state
                # there: a lift-off into a current starts tail first through the water, where the
                # quasi-steady loads (Zhou 2012 §2.5.3) do not hold (see tail_first_rows)
                lengths[-1] += lift - a
                a, prev_end, restart = lift, lift, True
        k = a
        while k < b - 1:
            e = min(k + per, b - 1)
            if b - 1 - e < per // 3:
                e = b - 1
            starts.append(k)
            lengths.append(e - k + 1)
            phases.append(s.phase)
            chain.append(prev_end == k and not restart)
            restart = False
            prev_end = e
            k = e
    return Windows(np.array(starts, int), np.array(lengths, int), phases, np.array(chain, bool))


@dataclass
class Context:
    """Everything a hindcast needs that does not change between model evaluations."""
    m: Measured
    vehicle: Vehicle
    seg: Segments
    windows: Windows
    prof: np.ndarray
    dz: float
    seabed: float
    surf_zone: float
    depth_ref: np.ndarray          # measured depth, locally smoothed (window starts, reference rows)
    settled: np.ndarray            # rows whose actuators have been still for SETTLE_S (steady flight)
    turn_rate: np.ndarray          # measured heading rate from row i to i + 1, rad/s (smoothed over 10 s)
    yaw_gain: np.ndarray           # the turn-rate observer's gain at each row, 1/s (observed_phases)
    longitudinal: bool = False     # no battery position but pitch measured: steady longitudinal model
    evaluations: int = 0
    seconds_simulated: float = 0.0
    cost: RunCost = None           # every kernel run's cost (gap.cost), made by make_context
    step_budget_per_s: float = STEP_BUDGET_PER_S    # kernel substeps per simulated second of a chain

    def meas_state(self, i: int) -> np.ndarray:
        """Initial state from the measurement at row i: depth, attitude; speed from the depth rate
        and pitch (|ż|/|sin θ|, clamped), no angle of attack, no rates."""
        m = self.m
        x = np.zeros(12)
        x[2] = self.depth_ref[i]
        x[3] = math.radians(_nz(m.col("roll_deg")[i]))
        x[4] = math.radians(_nz(m.col("pitch_deg")[i]))
        x[5] = math.radians(_nz(m.col("heading_deg")[i]))
        j = min(i + 1, len(m.t) - 1)
        zdot = (self.depth_ref[j] - self.depth_ref[max(j - 1, 0)]) / m.dt
        sp = m.col("speed_mps")[i]
        x[6] = sp if np.isfinite(sp) else min(max(abs(zdot) / max(abs(math.sin(x[4])), 0.15), 0.05), 1.0)
        return x


def _nz(v: float) -> float:
    return float(v) if np.isfinite(v) else 0.0


def _smoothed(v: np.ndarray, k: int = 5) -> np.ndarray:
    return np.convolve(np.pad(v, (k // 2, k // 2), mode="edge"), np.ones(k) / k, mode="valid")


def measured_turn_rate(m: Measured) -> np.ndarray:
    """Heading rate between consecutive rows, rad/s (0 in the last row), from the unwrapped measured heading
    smoothed over TURN_SMOOTH_S."""
    if len(m.t) < 2:
        return np.zeros(len(m.t))
    k = int(round(TURN_SMOOTH_S / m.dt)) | 1
    heading = _smoothed(np.unwrap(np.radians(_filled(m.col("heading_deg")))), k)
    return np.append(np.diff(heading) / np.diff(m.t), 0.0)


# damping ratio below which a mode keeps > 53 % of its amplitude per period: Zhou's climb has -0.01; every
# other glide seen has >= 0.26 (Zhou's dive, the G2 on comet 2019 and the 2014 files), Tsukuyomi none
LIGHT_DAMPING = 0.1


def observed_phases(m: Measured, vehicle: Vehicle, seg: Segments) -> set:
    """Flight phases where the hindcast runs the turn-rate observer (_observe_turn_rate): those whose measured
    glide (median pitch and depth rate), flown by this vehicle (engine.steady.flown_settings: whatever
    its trim and ballast), has a lightly damped oscillation (least_damped_oscillation, ζ < LIGHT_DAMPING).
    An open-loop replay of inputs logged every few seconds cannot phase such a mode, which the onboard
    controller damped; a well-damped flight needs no observer."""
    out = set()
    density = m.col("density_kgm3")
    rate = np.gradient(_filled(m.col("depth_m")), m.t) if len(m.t) > 1 else np.zeros(len(m.t))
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


def make_context(m: Measured, vehicle: Vehicle, seg: Segments, window_s: float = WINDOW_S) -> Context:
    ref = _smoothed(_filled(m.col("depth_m")))
    max_depth = max(float(np.nanmax(ref)) * 1.25 + 50.0, 100.0)
    prof, dz = environment_profile(m, vehicle, max_depth)
    observed = np.isin(seg.phase, list(observed_phases(m, vehicle, seg))) & m.has("heading_deg")
    windows = make_windows(m, seg, window_s)
    return Context(m, vehicle, seg, windows, prof, dz, seabed_depth(m),
                   vehicle.length_m + 2.0, ref, settled_rows(m), measured_turn_rate(m),
                   np.where(observed, YAW_DAMPING, 0.0),
                   longitudinal=not m.has("battery_mm") and m.has("pitch_deg"),
                   cost=RunCost(windows.starts, m.t))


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
        v = _filled(m.col(c))
        origin = k // 2            # trailing window [i - k, i]
        span = maximum_filter1d(v, k + 1, origin=origin) - minimum_filter1d(v, k + 1, origin=origin)
        out &= span <= tol
    return out & ~unsteady_rows(m) & ~tail_first_rows(m)


def tail_first_rows(m: Measured, min_rate: float = 0.02) -> np.ndarray:
    """Rows where the glider is not gliding nose-first: nose up while descending or nose down while
    ascending (stalled at an inflection, sinking tail first). The quasi-steady hydrodynamic model
    (Zhou 2012 §2.5.3) holds for nose-first glides only, so the dynamic channels skip these rows."""
    depth = _filled(m.col("depth_m"))
    pitch = _filled(m.col("pitch_deg"))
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
        v = _filled(m.col(c))
        if len(v) < k:
            continue

        def pad(a):
            return np.pad(a, (k // 2, k // 2), mode="edge")
        mean = np.convolve(pad(v), np.ones(k) / k, mode="valid")
        hf = np.sqrt(np.convolve(pad((v - mean) ** 2), np.ones(k) / k, mode="valid"))
        bad |= hf > max(UNSTEADY_DEG, 3.0 * float(np.median(hf)))
    return bad


@dataclass
class Run:
    """Simulated output of a set of windows (rows window-major), in true (not reading) units."""
    windows: Windows
    rows: np.ndarray               # data row of each output row
    out: np.ndarray                # (n, NOUT)
    ok: bool = True
    steps: np.ndarray = None       # kernel substeps per window
    stopped: list = field(default_factory=list)    # chains the step budget stopped (_stopped)

    def window_slices(self):
        r = 0
        for n in self.windows.lengths:
            yield slice(r, r + n)
            r += n


def simulate(ctx: Context, spec: ModelSpec, windows: Windows, init: np.ndarray | None = None) -> Run:
    """Run the kernel over `windows`; `init[w]` (12) overrides the measured initial state of unchained
    windows. The run's cost (substeps per window, wall time) and a stop by the step budget are kept in
    the Run and added to ctx.cost."""
    m = ctx.m
    start = time.perf_counter()
    U = kernel_inputs(m, ctx.vehicle, spec)
    if init is None:
        x_init = (np.array([ctx.meas_state(s) for s in windows.starts]) if len(windows.starts)
                  else np.zeros((0, 12)))
    else:
        x_init = init.copy()
        for w, s in enumerate(windows.starts):          # measured depth and heading always
            x_init[w, 2] = ctx.depth_ref[s]
            x_init[w, 5] = math.radians(_nz(m.col("heading_deg")[s]))
    rows = windows.rows()
    out = np.zeros((len(rows), NOUT))
    steps = np.zeros(len(windows.starts))
    stop_t = np.full(len(windows.starts), np.nan)
    sb = np.array([[ctx.seabed]])
    if ctx.longitudinal:
        ok = _run_longitudinal(ctx, spec, windows, U, out)
    else:
        try:
            ok = _run_windows(x_init, windows.chain, windows.starts, windows.lengths, m.t, U, spec.P,
                              ctx.prof, ctx.dz, np.zeros(1), np.zeros(1), sb, H_DEEP, H_SURFACE,
                              ctx.surf_zone, ctx.turn_rate, ctx.yaw_gain, ctx.step_budget_per_s, out, steps,
                              stop_t)
        except (*ARITHMETIC, SystemError) as e:                               # a model that cannot be flown
            # numba's parallel region hands a kernel's ZeroDivisionError on as a SystemError
            if isinstance(e, SystemError) and not isinstance(e.__cause__, ARITHMETIC):
                raise
            out[:] = np.nan
            ok = False
    simulated = float(np.sum((windows.lengths - 1))) * m.dt
    ctx.evaluations += 1
    ctx.seconds_simulated += simulated
    run = Run(windows, rows, out, bool(ok), steps, _stopped(windows, steps, stop_t - m.t[0]))
    if ctx.cost is not None:
        ctx.cost.add(run, simulated, time.perf_counter() - start, full=init is None)
    return run


def _stopped(windows: Windows, steps: np.ndarray, stop_t: np.ndarray) -> list:
    """The chains the step budget stopped: the window (index among `windows`), its phase, the time it stopped
    at (`stop_t`, since the record's start) and the substeps of its chain until then."""
    out = []
    head = 0
    for w in range(len(windows.starts)):
        if not windows.chain[w]:
            head = w
        if np.isfinite(stop_t[w]):
            out.append({"window": w, "phase": windows.phase[w], "t_s": float(stop_t[w]),
                        "steps": int(steps[head:w + 1].sum())})
    return out


AOA_MAX_RAD = 0.35        # steady longitudinal model: angles of attack searched in [0, 20°]


def steady_longitudinal(theta: np.ndarray, buoyancy_n: np.ndarray, P: np.ndarray,
                        t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady glide in the vertical plane driven by the measured pitch, as gliderflight's steady-state
    model (Merckelbach et al. 2019, Eqs. 1-4; Zhou 2012 §2.7): θ = γ + α, tan|γ| = D/L with
    D = (K_D0(1 + f t) + K_D α²)U², L = (K_L0 + K_L α)U², and the net buoyancy B balances them,
    |B| = U²·sqrt(D² + L²)/U². Returns (depth rate ż, speed U); no glide (|θ| < 5° or B·θ < 0) gives NaN."""
    kd0 = P[dyn.Param.KD0] * (1.0 + P[dyn.Param.DRAG_GROWTH] * t)
    sign = np.where(buoyancy_n < 0.0, -1.0, 1.0)            # −1 descends (nose down), +1 climbs

    def coefficients(a, kd0, sign):                          # |α| = a, α = −sign·a
        lift = np.maximum(np.abs(P[dyn.Param.KL0] - sign * P[dyn.Param.KL] * a), 1e-9)
        return kd0 + P[dyn.Param.KD] * a ** 2, lift

    def mismatch(a, theta, kd0, sign):                       # a + |θ| − atan(D/L) = 0
        drag, lift = coefficients(a, kd0, sign)
        return a + np.abs(theta) - np.arctan(drag / lift)
    lo, hi = 0.0, AOA_MAX_RAD
    root = find_root(mismatch, (lo, hi), args=(theta, kd0, sign))
    # no root in [0, AOA_MAX]: the end the mismatch points to (as a bisection would end)
    a = np.where(root.success, root.x, np.where(mismatch(hi, theta, kd0, sign) < 0.0, hi, lo))
    drag, lift = coefficients(a, kd0, sign)
    gamma = sign * np.arctan(drag / lift)
    speed = np.sqrt(np.abs(buoyancy_n) / np.hypot(lift, drag))
    zdot = -speed * np.sin(gamma)
    bad = (np.abs(theta) < math.radians(5.0)) | (np.sign(theta) != sign)
    return np.where(bad, np.nan, zdot), np.where(bad, np.nan, speed)


def _run_longitudinal(ctx: "Context", spec: ModelSpec, windows: "Windows", U: np.ndarray,
                      out: np.ndarray) -> bool:
    """Hindcast without the battery position: the steady longitudinal model driven by the measured
    (true = measured − pitch bias) pitch; net buoyancy B = g(ρ·V − m) with V from the kernel's
    displaced_volume (hull compressibility, thermal expansion, pump). Depth is the integral of ż
    within each window; roll and heading are taken as measured (not modelled)."""
    m, P = ctx.m, spec.P
    depth = ctx.depth_ref
    prof = np.array([dyn.profile_at(ctx.prof, ctx.dz, max(d, 0.0)) for d in depth])
    vol = P[dyn.Param.V0] * (1.0 - P[dyn.Param.EPS] * prof[:, dyn.PROF_PRES]) * \
        (1.0 + P[dyn.Param.ALPHA_T] * (prof[:, dyn.PROF_TEMP] - P[dyn.Param.T_REF])) + U[:, dyn.Input.PUMP_M3]
    buoy = P[dyn.Param.G] * (prof[:, dyn.PROF_RHO] * vol - P[dyn.Param.MASS])
    theta = np.radians(_filled(m.col("pitch_deg")) - spec.pitch_bias_deg)
    zdot, speed = steady_longitudinal(theta, buoy, P, m.t - m.t[0])
    r = 0
    for s, n in zip(windows.starts, windows.lengths):
        i = np.arange(s, s + n)
        rate = np.nan_to_num(zdot[i])
        z = depth[s] + cumulative_trapezoid(rate, m.t[i], initial=0.0)
        out[r:r + n, 2] = np.where(np.isfinite(zdot[i]), z, np.nan)
        out[r:r + n, 3] = np.radians(_filled(m.col("roll_deg"))[i])
        out[r:r + n, 4] = theta[i]
        out[r:r + n, 5] = np.radians(_filled(m.col("heading_deg"))[i])
        out[r:r + n, O_SPEED] = speed[i]
        out[r:r + n, O_UH] = np.sqrt(np.maximum(speed[i] ** 2 - zdot[i] ** 2, 0.0))
        out[r:r + n, O_AOA] = theta[i] - np.arcsin(np.clip(-zdot[i] / np.maximum(speed[i], 1e-9), -1.0, 1.0))
        out[r:r + n, O_ZDOT] = zdot[i]
        r += n
    return True


# ---- residuals ----------------------------------------------------------------------------------

@dataclass
class Residuals:
    """Per-channel residual vectors (model − measured) with the data row of each entry."""
    values: dict = field(default_factory=dict)     # channel -> np.ndarray
    rows: dict = field(default_factory=dict)       # channel -> data rows (position: row of the later fix)
    model: dict = field(default_factory=dict)      # channel -> model values (reading space) for plots
    window: dict = field(default_factory=dict)     # channel -> index of the window each entry comes from

    def rmse(self) -> dict:
        """RMS per channel over the rows the model reached (diverged windows are counted apart)."""
        return {c: float(np.sqrt(np.nanmean(v ** 2))) for c, v in self.values.items() if np.isfinite(v).any()}

    def diverged_fraction(self) -> float:
        n = sum(len(v) for c, v in self.values.items() if c != "position")
        bad = sum(int(np.sum(~np.isfinite(v))) for c, v in self.values.items() if c != "position")
        return bad / n if n else 0.0


def residuals(ctx: Context, run: Run, spec: ModelSpec, burn_in_s: float = 0.0,
              position: "PositionBasis | None" = None) -> Residuals:
    """Model-minus-measured residuals of a run (see the module docstring for the channels)."""
    m = ctx.m
    parts = {c: ([], [], [], []) for c in ("depth", "pitch", "roll", "heading", "speed", "surface_depth")}

    def add(channel, ok, residual, model, rows, window, centre=False, angle=False):
        """Keep the rows `ok` of a window's residual; if `centre` (a change since an arbitrary start), less
        the mean of each unbroken run of kept rows: what an unsettled stretch between two runs (an actuator
        move faster than the logging resolves) did to the integral does not carry over."""
        r = residual[ok]
        values, row_list, models, windows = parts[channel]
        if angle and len(r):
            r = np.degrees(np.unwrap(np.radians(r)))   # a turn error through ±180° is not a 360° jump
        if centre and len(r):
            run = np.concatenate([[0], np.cumsum(np.diff(rows[ok]) > 1)])
            r = r - (np.bincount(run, r) / np.bincount(run))[run]
        values.append(r)
        row_list.append(rows[ok])
        models.append(model[ok])
        windows.append(np.full(int(ok.sum()), window))

    burn = int(round(burn_in_s / m.dt))
    surface_settle = max(burn, int(round(30.0 / m.dt)))     # heave settles after the depth re-set
    depth, heading = m.col("depth_m"), m.col("heading_deg")
    measured = {c: m.col(c + "_deg") for c in ("pitch", "roll")}      # (once: a missing column is made anew)
    speed = m.col("speed_mps")
    for w, sl in enumerate(run.window_slices()):
        phase = run.windows.phase[w]
        if phase == "rest" or (phase == "surface" and ctx.longitudinal):
            continue                    # the steady longitudinal model has no floating state
        n = len(run.rows[sl])
        if n <= burn + 1:
            continue                    # nothing left after the burn-in
        k0 = min(surface_settle if phase == "surface" else burn, n - 1)
        rows, o = run.rows[sl][k0:], run.out[sl][k0:]   # a diverged window keeps its rows, as NaN (penalised)
        if phase == "surface":
            floating = o[:, 2] + spec.depth_offset_m
            add("surface_depth", np.isfinite(depth[rows]), floating - depth[rows], floating, rows, w)
            continue
        steady = ctx.settled[rows] & (ctx.depth_ref[rows] > ctx.surf_zone)
        d_model = o[:, 2] - o[0, 2]
        d_meas = depth[rows] - ctx.depth_ref[rows[0]]
        ok = np.isfinite(d_meas) & steady
        ok[0] = False
        add("depth", ok, d_model - d_meas, ctx.depth_ref[rows[0]] + d_model, rows, w, centre=True)
        for c, col, bias in (("pitch", 4, spec.pitch_bias_deg), ("roll", 3, 0.0)):
            model = np.degrees(o[:, col]) + bias
            v = measured[c][rows]
            add(c, np.isfinite(v) & steady, model - v, model, rows, w)
        h_model = np.degrees(o[:, 5] - o[0, 5])
        hm = heading[rows]
        if np.isfinite(hm[0]):
            dh = wrap_180(hm - hm[0])
            ok = np.isfinite(dh) & steady
            ok[0] = False
            add("heading", ok, wrap_180(h_model - dh), wrap_360(hm[0] + h_model), rows, w, centre=True,
                angle=True)
        sp = speed[rows]
        ok = np.isfinite(sp) & steady
        if ok.any():
            add("speed", ok, o[:, 6] - sp, o[:, 6], rows, w)
    res = Residuals()
    for c, (v, r, mod, win) in parts.items():
        if v and sum(len(a) for a in v):
            res.values[c] = np.concatenate(v)
            res.rows[c] = np.concatenate(r)
            res.model[c] = np.concatenate(mod)
            res.window[c] = np.concatenate(win)
    if position is not None and len(position.pairs):
        pred = position.predict(spec)
        # each dive scaled to a common POSITION_REF_M uncertainty (PositionBasis.sigma)
        scale = POSITION_REF_M / position.sigma()
        res.values["position"] = ((pred - position.gps) * scale[:, None]).ravel()
        res.rows["position"] = np.repeat(position.rows, 2)
        res.model["position"] = pred.ravel()
    return res


# ---- dead reckoning over each dive, between the GPS fixes before and after it ----------------------

DIVE_DEPTH_M = 3.0         # fixes with a dive deeper than this between them bracket a dive
DR_FRACTION = 0.05         # dead-reckoning resolution of the hindcast: 5 % of the distance flown (speed)
POSITION_REF_M = 10.0      # position residuals are expressed at this common uncertainty


@dataclass
class PositionBasis:
    """What the position channel needs from a full run, per dive: the last GPS fix before it and the first
    after it (as glider operators estimate the depth-averaged current), the through-water displacement
    D = ∫ u_h (cos, sin)(ψ_measured + Δχ) dt (north, east) with the modelled horizontal speed u_h and drift
    angle Δχ and the measured heading, the time free T and ∫depth dt Z (both excluding seabed rest). The
    current and the compass bias act analytically: Δ = Rot(−b)·D + c·T + s·Z, because a uniform current
    does not change the water-relative motion (Fossen 2011 §10.3) and a compass bias only rotates the
    measured heading."""
    pairs: np.ndarray              # (k, 2) fix indices
    D: np.ndarray                  # (k, 2)
    T: np.ndarray                  # (k,)
    Z: np.ndarray                  # (k,)
    gps: np.ndarray                # (k, 2) measured displacement north, east
    rows: np.ndarray               # data row of the later fix
    gps_sigma: float = 5.0         # GPS noise per axis, m (robust second differences of the fixes)

    @classmethod
    def empty(cls) -> "PositionBasis":
        return cls(np.zeros((0, 2), int), np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros((0, 2)),
                   np.zeros(0, int))

    def rotated(self, spec: ModelSpec) -> np.ndarray:
        """D with the heading corrected for the compass bias b: ψ_true = ψ_read − b rotates D by −b."""
        b = math.radians(spec.compass_bias_deg)
        c, s = math.cos(b), math.sin(b)
        return np.column_stack([c * self.D[:, 0] + s * self.D[:, 1], -s * self.D[:, 0] + c * self.D[:, 1]])

    def predict(self, spec: ModelSpec) -> np.ndarray:
        ce, cn, se, sn = spec.current_en
        d = self.rotated(spec)
        return np.column_stack([d[:, 0] + cn * self.T + sn * self.Z, d[:, 1] + ce * self.T + se * self.Z])

    def sigma(self) -> np.ndarray:
        """1σ per component of each dive's displacement: σ² = 2σ_gps² + (DR_FRACTION·distance)²."""
        return np.sqrt(2.0 * self.gps_sigma ** 2 + (DR_FRACTION * np.hypot(self.D[:, 0], self.D[:, 1])) ** 2)

    def compass_sd_deg(self) -> float:
        """Standard error of a compass bias fitted beside a uniform current: a bias b turns each dive's
        through-water displacement, ∂Δ/∂b = (D_e, −D_n), and the current's columns are T; when every
        dive flies the same D/T (one track, one speed) a current takes the bias up exactly. inf with
        fewer than two dives."""
        if len(self.T) < 2:
            return math.inf
        w = 1.0 / self.sigma()
        A = np.zeros((2 * len(self.T), 3))
        A[0::2, 0], A[0::2, 1] = w * self.D[:, 1], w * self.T          # north rows: bias, current north
        A[1::2, 0], A[1::2, 2] = -w * self.D[:, 0], w * self.T         # east rows: bias, current east
        info = A.T @ A
        if np.linalg.matrix_rank(info) < 3:
            return math.inf
        return math.degrees(math.sqrt(np.linalg.inv(info)[0, 0]))


def dive_pairs(m: Measured, depth: np.ndarray) -> list[tuple[int, int]]:
    """(last fix before, first fix after) each dive, a stretch of rows deeper than DIVE_DEPTH_M: the
    fixes glider operators difference for the depth-averaged current."""
    if len(m.fix_t) < 2:
        return []
    under = np.nan_to_num(depth, nan=0.0) > DIVE_DEPTH_M
    edges = np.flatnonzero(np.diff(np.concatenate([[0], under.astype(int), [0]])))
    last_before: dict[int, int] = {}           # first fix after a stretch -> last fix before it
    for i0, i1 in zip(edges[::2], edges[1::2] - 1):
        a = int(np.searchsorted(m.fix_t, m.t[i0], side="right")) - 1
        b = int(np.searchsorted(m.fix_t, m.t[i1], side="left"))
        if a >= 0 and b < len(m.fix_t):
            # stretches with no fix between them (yo tops above DIVE_DEPTH_M, or a fix logged late
            # after the dive began) are one dive, from its last fix before the final descent
            last_before[b] = max(a, last_before.get(b, a))
    return sorted((a, b) for b, a in last_before.items())


def position_basis(ctx: Context, full: Run) -> PositionBasis:
    m = ctx.m
    pairs = dive_pairs(m, ctx.depth_ref)
    if not pairs:                                   # (dives the model did not fly through are left out)
        return PositionBasis.empty()
    n = len(m.t)
    out = np.full((n, NOUT), np.nan)
    out[full.rows] = full.out                       # the last run row of each data row (windows share ends)
    psi = np.radians(_filled(m.col("heading_deg"))) + out[:, O_DCHI]
    uh = out[:, O_UH]
    free = (out[:, O_MODE] != dyn.RESTING).astype(float)
    series = np.column_stack([uh * np.cos(psi), uh * np.sin(psi), free, free * ctx.depth_ref])
    good = np.all(np.isfinite(series), axis=1)
    cum = cumulative_trapezoid(np.nan_to_num(series), m.t, axis=0, initial=0.0)
    bad = np.cumsum(~good)
    keep, D, T, Z, G, R = [], [], [], [], [], []
    for a, b in pairs:
        ta, tb = m.fix_t[a], m.fix_t[b]
        ia, ib = np.searchsorted(m.t, ta), min(np.searchsorted(m.t, tb), n - 1)
        if ia >= n or bad[ib] - bad[max(ia - 1, 0)] > 0:
            continue                                # the model did not fly all of this dive
        d = np.array([np.interp(tb, m.t, cum[:, k]) - np.interp(ta, m.t, cum[:, k]) for k in range(4)])
        keep.append((a, b))
        D.append(d[0:2])
        T.append(d[2])
        Z.append(d[3])
        G.append((m.fix_north[b] - m.fix_north[a], m.fix_east[b] - m.fix_east[a]))
        R.append(ib)
    if not keep:
        return PositionBasis.empty()
    gps_sigma = 5.0
    if len(m.fix_north) > 10:
        d2 = np.concatenate([np.diff(m.fix_north, 2), np.diff(m.fix_east, 2)])
        gps_sigma = max(float(median_abs_deviation(d2, scale="normal")) / math.sqrt(6.0), 2.0)
    return PositionBasis(np.array(keep), np.array(D), np.array(T), np.array(Z), np.array(G), np.array(R),
                         gps_sigma)


def dive_currents(ctx: Context, basis: PositionBasis, spec: ModelSpec) -> list[dict]:
    """The depth-averaged current of each dive, c = (GPS displacement − Rot(−b)·D)/T, with its 1σ per
    component (sigma()/T), beside the logger's own estimate where the files carry one (Slocum m_water_vx/vy:
    the first value logged after the dive's closing fix, within 10 min)."""
    m = ctx.m
    rows = []
    d, sigma = basis.rotated(spec), basis.sigma()
    for k, (a, b) in enumerate(basis.pairs):
        c = (basis.gps[k] - d[k]) / basis.T[k]
        sig = sigma[k] / basis.T[k]
        row = {"dive": k + 1, "t_start_s": float(m.fix_t[a]), "t_end_s": float(m.fix_t[b]),
               "duration_s": float(m.fix_t[b] - m.fix_t[a]), "time_free_s": float(basis.T[k]),
               "through_water_m": float(np.hypot(*basis.D[k])), "current_east_mps": float(c[1]),
               "current_north_mps": float(c[0]), "sigma_east_mps": float(sig), "sigma_north_mps": float(sig)}
        for name in ("m_water_vx", "m_water_vy", "m_initial_water_vx", "m_initial_water_vy"):
            t, v = m.logged.get(name, (np.zeros(0), np.zeros(0)))
            after = (t > m.fix_t[b] - 1.0) & (t <= m.fix_t[b] + 600.0) & np.isfinite(v)
            row[name] = float(v[after][0]) if after.any() else math.nan
        rows.append(row)
    return rows


FLIGHT_COLUMNS = ("angle_of_attack_deg", "vertical_water_velocity_mps")
FLIGHT_PRODUCTS = ("speed_mps",) + FLIGHT_COLUMNS      # hindcast_table takes them from a flight model
DIVE_COLUMNS = ("dive", "t_start_s", "t_end_s", "duration_s", "time_free_s", "through_water_m",
                "current_east_mps", "current_north_mps", "sigma_east_mps", "sigma_north_mps",
                "m_water_vx", "m_water_vy", "m_initial_water_vx", "m_initial_water_vy")


def hindcast_table(ctx: Context, run: Run, spec: ModelSpec, products=None) -> list[dict]:
    """The full run as measured-data table rows (reading space), with the products of a flight model:
    speed_mps = modelled speed through water, the angle of attack, and the vertical water velocity
    w = −(measured − modelled depth rate), + up (Merckelbach et al. 2010, §2: w_water = w_measured −
    w_glider). With `products` (glider_sim.gap.flight_model.Products) those three columns are the
    pitch-driven model's, not the 6-DOF run's."""
    m = ctx.m
    # the last run row of each data row (consecutive windows share their boundary row), in row order
    data_rows, first = np.unique(run.rows[::-1], return_index=True)
    o = run.out[len(run.rows) - 1 - first]
    depth_rate = np.gradient(_filled(m.col("depth_m"), np.nan), m.t)[data_rows]      # measured, + down
    cols = {"time_s": m.t[data_rows], "depth_m": o[:, 2] + spec.depth_offset_m,
            "pitch_deg": np.degrees(o[:, 4]) + spec.pitch_bias_deg,
            "roll_deg": np.degrees(o[:, 3]), "heading_deg": wrap_360(np.degrees(o[:, 5])),
            "north_m": o[:, 0], "east_m": o[:, 1], "speed_mps": o[:, O_SPEED],
            "angle_of_attack_deg": np.degrees(o[:, O_AOA]),
            "vertical_water_velocity_mps": np.where(o[:, O_MODE] != dyn.RESTING, -(depth_rate - o[:, O_ZDOT]),
                                                    np.nan)}
    for c in ("pump_cc", "battery_mm", "wingtip_deg", "roll_mass_mm", "rudder_deg", "density_kgm3",
              "temperature_c", "salinity_psu"):
        cols[c] = m.col(c)[data_rows]
    if products is not None:
        for c in FLIGHT_PRODUCTS:
            cols[c] = np.asarray(getattr(products, c))[data_rows]
    names = list(cols)
    return [dict(zip(names, values)) for values in zip(*(cols[c].tolist() for c in names))]
