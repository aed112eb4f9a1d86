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
with washout (observe_turn_rate) damps the model's oscillation toward the measured heading rate: the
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

Modules: inputs, kernel, residuals, reckoning and table; their public names are re-exported here."""
from glider_sim.gap.hindcast.inputs import (
    LIGHT_DAMPING,
    SETTLE_S,
    STILL,
    TURN_SMOOTH_S,
    UNSTEADY_DEG,
    ModelSpec,
    environment_profile,
    filled,
    kernel_inputs,
    measured_turn_rate,
    model_spec,
    observed_phases,
    seabed_depth,
    settled_rows,
    tail_first_rows,
    unsteady_rows,
    wingtip_true,
)
from glider_sim.gap.hindcast.kernel import (
    AOA_MAX_RAD,
    ARITHMETIC,
    BURN_IN_S,
    H_DEEP,
    H_SURFACE,
    LIFTOFF_M,
    NOUT,
    O_AOA,
    O_DCHI,
    O_MODE,
    O_SPEED,
    O_UH,
    O_ZDOT,
    TURN_WASHOUT_S,
    WINDOW_S,
    YAW_DAMPING,
    Context,
    Run,
    Windows,
    make_context,
    make_windows,
    observe_turn_rate,
    simulate,
    steady_longitudinal,
    turn_rate,
)
from glider_sim.gap.hindcast.reckoning import (
    DIVE_DEPTH_M,
    DR_FRACTION,
    POSITION_REF_M,
    PositionBasis,
    dive_currents,
    dive_pairs,
    position_basis,
)
from glider_sim.gap.hindcast.residuals import DYNAMIC_CHANNELS, Residuals, residuals
from glider_sim.gap.hindcast.table import DIVE_COLUMNS, FLIGHT_COLUMNS, FLIGHT_PRODUCTS, hindcast_table

__all__ = [
    "AOA_MAX_RAD", "ARITHMETIC", "BURN_IN_S", "Context", "DIVE_COLUMNS", "DIVE_DEPTH_M", "DR_FRACTION",
    "DYNAMIC_CHANNELS", "FLIGHT_COLUMNS", "FLIGHT_PRODUCTS", "H_DEEP", "H_SURFACE", "LIFTOFF_M",
    "LIGHT_DAMPING", "ModelSpec", "NOUT", "O_AOA", "O_DCHI", "O_MODE", "O_SPEED", "O_UH", "O_ZDOT",
    "POSITION_REF_M", "PositionBasis", "Residuals", "Run", "SETTLE_S", "STILL", "TURN_SMOOTH_S",
    "TURN_WASHOUT_S", "UNSTEADY_DEG", "WINDOW_S", "Windows", "YAW_DAMPING", "dive_currents",
    "dive_pairs", "environment_profile", "filled", "hindcast_table", "kernel_inputs", "make_context",
    "make_windows", "measured_turn_rate", "model_spec", "observe_turn_rate", "observed_phases",
    "position_basis", "residuals", "seabed_depth", "settled_rows", "simulate", "steady_longitudinal",
    "tail_first_rows", "turn_rate", "unsteady_rows", "wingtip_true",
]
