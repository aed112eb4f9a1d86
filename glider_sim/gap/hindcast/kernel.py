"""The kernel loop: windows over the record, the numba runs that chain them, the context of a data set,
full and fit runs (`simulate`), and the steady longitudinal model."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange
from scipy.integrate import cumulative_trapezoid
from scipy.optimize.elementwise import find_root

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.frames import rotation
from glider_sim.engine.vehicle import Vehicle
from glider_sim.gap.cost import STEP_BUDGET_PER_S, RunCost
from glider_sim.gap.data import Measured
from glider_sim.gap.hindcast.inputs import (
    ModelSpec,
    environment_profile,
    filled,
    finite_or_zero,
    kernel_inputs,
    measured_turn_rate,
    observed_phases,
    running_mean,
    seabed_depth,
    settled_rows,
)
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


ARITHMETIC = (ZeroDivisionError, FloatingPointError)      # the kernel's failures on a model it cannot fly


O_SPEED, O_MODE, O_UH, O_DCHI, O_AOA, O_ZDOT = 6, 7, 8, 9, 10, 11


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
def turn_rate(x):
    """Euler heading rate ψ̇ = (q sinφ + r cosφ)/cosθ (Fossen 2011 Eq. 2.29)."""
    return (x[10] * math.sin(x[3]) + x[11] * math.cos(x[3])) / math.cos(x[4])


@njit(cache=True)
def observe_turn_rate(x, measured_rate, washed, gain, washout):
    """Turn-rate observer with washout, as a yaw damper with washout (Stevens & Lewis 2003, Aircraft Control
    and Simulation §4.7): the part of the turn-rate error ψ̇ − ψ̇_measured faster than the washout (the error
    less its low-passed value `washed[0]`, updated by `washout`) is relaxed by `gain`, about the vertical
    axis only, Δω = Δψ̇ (−sinθ, cosθ sinφ, cosθ cosφ) (Fossen 2011 Eq. 2.29), so that φ̇ and θ̇ are left as
    they are. A steady turn-rate error passes the washout, so steady residuals are unchanged; a lightly
    damped lateral oscillation that an onboard controller damped between the logged rows (which a replay of
    the logged inputs cannot phase) is damped."""
    error = turn_rate(x) - measured_rate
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
                    observe_turn_rate(x, turn_rate[i], washed, gain,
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
    depth = filled(m.col("depth_m"))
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
        x[3] = math.radians(finite_or_zero(m.col("roll_deg")[i]))
        x[4] = math.radians(finite_or_zero(m.col("pitch_deg")[i]))
        x[5] = math.radians(finite_or_zero(m.col("heading_deg")[i]))
        j = min(i + 1, len(m.t) - 1)
        zdot = (self.depth_ref[j] - self.depth_ref[max(j - 1, 0)]) / m.dt
        sp = m.col("speed_mps")[i]
        x[6] = sp if np.isfinite(sp) else min(max(abs(zdot) / max(abs(math.sin(x[4])), 0.15), 0.05), 1.0)
        return x


def make_context(m: Measured, vehicle: Vehicle, seg: Segments, window_s: float = WINDOW_S) -> Context:
    ref = running_mean(filled(m.col("depth_m")))
    max_depth = max(float(np.nanmax(ref)) * 1.25 + 50.0, 100.0)
    prof, dz = environment_profile(m, vehicle, max_depth)
    observed = np.isin(seg.phase, list(observed_phases(m, vehicle, seg))) & m.has("heading_deg")
    windows = make_windows(m, seg, window_s)
    return Context(m, vehicle, seg, windows, prof, dz, seabed_depth(m),
                   vehicle.length_m + 2.0, ref, settled_rows(m), measured_turn_rate(m),
                   np.where(observed, YAW_DAMPING, 0.0),
                   longitudinal=not m.has("battery_mm") and m.has("pitch_deg"),
                   cost=RunCost(windows.starts, m.t))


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
            x_init[w, 5] = math.radians(finite_or_zero(m.col("heading_deg")[s]))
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
    theta = np.radians(filled(m.col("pitch_deg")) - spec.pitch_bias_deg)
    zdot, speed = steady_longitudinal(theta, buoy, P, m.t - m.t[0])
    r = 0
    for s, n in zip(windows.starts, windows.lengths):
        i = np.arange(s, s + n)
        rate = np.nan_to_num(zdot[i])
        z = depth[s] + cumulative_trapezoid(rate, m.t[i], initial=0.0)
        out[r:r + n, 2] = np.where(np.isfinite(zdot[i]), z, np.nan)
        out[r:r + n, 3] = np.radians(filled(m.col("roll_deg"))[i])
        out[r:r + n, 4] = theta[i]
        out[r:r + n, 5] = np.radians(filled(m.col("heading_deg"))[i])
        out[r:r + n, O_SPEED] = speed[i]
        out[r:r + n, O_UH] = np.sqrt(np.maximum(speed[i] ** 2 - zdot[i] ** 2, 0.0))
        out[r:r + n, O_AOA] = theta[i] - np.arcsin(np.clip(-zdot[i] / np.maximum(speed[i], 1e-9), -1.0, 1.0))
        out[r:r + n, O_ZDOT] = zdot[i]
        r += n
    return True
