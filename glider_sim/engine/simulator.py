"""The engine: vehicle + actuators + environment + effects + sensors around the dynamics kernel."""
from __future__ import annotations

import math

import numpy as np

from glider_sim.config import Section
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.actuators import build_actuators
from glider_sim.engine.effects import resolve_effects
from glider_sim.engine.environment import Environment
from glider_sim.engine.frames import rotation, wrap_2pi
from glider_sim.engine.sensors import SensorSuite
from glider_sim.engine.state import VehicleState
from glider_sim.engine.vehicle import Vehicle

PROFILE_DZ_M = 5.0
REST_STRIDE_S = 60.0       # step length while resting on the seabed with idle actuators


def kernel_profile(env: Environment, max_depth_m: float) -> tuple[np.ndarray, float]:
    """Environment tables resampled on a uniform depth grid for O(1) lookup in the kernel."""
    tab = env.profile_tables(max_depth_m)
    n = int(math.ceil(max_depth_m / PROFILE_DZ_M)) + 1
    z = np.arange(n) * PROFILE_DZ_M
    prof = np.zeros((5, n))
    for row, key in ((dyn.PROF_RHO, "rho"), (dyn.PROF_TEMP, "temp_c"), (dyn.PROF_PRES, "pressure_pa"),
                     (dyn.PROF_CN, "cur_north"), (dyn.PROF_CE, "cur_east")):
        prof[row] = np.interp(z, tab["z"], tab[key])
    return prof, PROFILE_DZ_M


class Simulator:
    """Deterministic, ROS-free glider simulation.

    `step(dt)` advances actuators (zero-order hold over the step) and then the 6-DOF kernel.
    Actuator commands go through `command(name, value)`; sensors are read with `sample_sensors()`.
    """

    def __init__(self, vehicle: Vehicle, environment: Environment | None = None, seed: int = 0,
                 h_max: float = 0.5, h_surface: float = 0.2):
        self.vehicle = vehicle
        if environment is None:    # default water column: constant density at which the vehicle is neutral
            environment = Environment.from_config(Section(
                {"density": {"kind": "constant", "value_kgm3": vehicle.reference_density}}, "<defaults>",
                "environment"))
        self.env = environment
        targets = resolve_effects(vehicle)
        self.actuators = build_actuators(vehicle, targets)
        self.sensors = SensorSuite.from_config(vehicle.sensors_section(), self.env, seed)
        self.effects = vehicle.effects
        self.params = targets.params
        self.offsets = targets.offsets
        self.sensors.pressure.depth_offset_m = targets.depth_offset_m
        self.sensors.imu.pitch_bias_rad = targets.pitch_bias_rad
        self.sensors.compass.heading_bias_rad = targets.heading_bias_rad
        self.h_max, self.h_surface = h_max, h_surface
        max_depth = 1.25 * vehicle.max_depth_m + 50.0
        self.prof, self.dz = kernel_profile(self.env, max_depth)
        sb = self.env.seabed_tables()
        self.sb_n, self.sb_e, self.sb_d = (np.ascontiguousarray(sb[k], dtype=float)
                                           for k in ("north", "east", "depth"))
        self.lateral_battery = vehicle.roll_mass is None   # 'roll_mass' actuator moves the battery sideways
        self._order = [self.actuators[k] for k in ("pump", "battery", "roll_mass", "wingtip", "rudder")
                       if k in self.actuators]
        self.u_in = np.zeros(dyn.NINPUT)
        self.external: dict[str, float] | None = None   # actuator positions supplied from outside
        self.info = np.zeros(dyn.NINFO)
        self.t = 0.0
        self.x = np.zeros(12)
        self.mode = dyn.FREE
        self._vel_earth = np.zeros(3)
        self._specific_force = np.array([0.0, 0.0, -self.params[dyn.Param.G]])
        self._sensor_t = 0.0
        self._accel_t = 0.0
        self.surface_zone_m = vehicle.length_m + 2.0
        self.field = getattr(self.env, "field", None)    # re-sampled along the track (glider_sim.ocean)
        if self.field is not None:
            self._prof_static = self.prof.copy()
            self._next_refresh = 0.0

    # ---- set-up -------------------------------------------------------------------
    def reset(self, north_m=0.0, east_m=0.0, depth_m=0.0, heading_deg=0.0, pitch_deg=0.0, roll_deg=0.0,
              speed_mps=0.0, actuators: dict | None = None) -> None:
        """Place the vehicle; `speed_mps` is along the body x axis through the water."""
        self.x[:] = 0.0
        self.x[0:3] = north_m, east_m, depth_m
        self.x[3:6] = math.radians(roll_deg), math.radians(pitch_deg), math.radians(heading_deg)
        self.x[6] = speed_mps
        self.mode = dyn.FREE
        self.info[:] = 0.0
        self.t = 0.0
        self._sensor_t = 0.0
        self._accel_t = 0.0
        for name, value in (actuators or {}).items():
            self.actuators[name].reset(value)
        self._update_inputs()
        if self.field is not None:
            self.refresh_environment()
        self._vel_earth = self._earth_velocity()

    def refresh_environment(self) -> None:
        """Re-fill the kernel's depth profiles from the field at the vehicle's position and time."""
        self.field.fill_profile(self.prof, self._prof_static, self.dz, float(self.x[0]), float(self.x[1]),
                                self.t)
        self._next_refresh = self.t + self.field.refresh_s

    def command(self, name: str, value: float) -> float:
        """Set an actuator target; returns the accepted (clamped) value. NaN/inf raise ValueError."""
        return self.actuators[name].command(value)

    # ---- stepping -------------------------------------------------------------------
    def drop_weight(self, mass_kg: float) -> None:
        """Release an emergency weight carried at the centre of buoyancy: the rigid mass falls by
        mass_kg (no moment change). Non-positive or non-finite values raise ValueError."""
        if not (math.isfinite(mass_kg) and 0.0 < mass_kg < self.params[dyn.Param.MASS]):
            raise ValueError(f"drop weight must be a positive mass below the vehicle's, got {mass_kg!r}")
        self.params[dyn.Param.MASS] -= mass_kg

    def set_external_actuators(self, actual: dict[str, float]) -> None:
        """Drive the dynamics with true actuator positions from outside (e.g. the ROS actuator
        nodes) instead of the internal emulators; effects' reported-to-true offsets still apply."""
        self.external = dict(actual)
        self._update_inputs()

    def _update_inputs(self) -> None:
        if self.external is None:
            actual = {name: act.actual for name, act in self.actuators.items()}
        else:
            actual = self.external
        lateral = actual.get("roll_mass", 0.0)
        self.u_in[:] = dyn.kernel_inputs(actual.get("pump", 0.0) + self.offsets["pump_cc"],
                                         actual.get("battery", 0.0) + self.offsets["battery_mm"],
                                         battery_y_mm=lateral if self.lateral_battery else 0.0,
                                         roll_mass_mm=0.0 if self.lateral_battery else lateral,
                                         wingtip_deg=actual.get("wingtip", 0.0),
                                         rudder_deg=actual.get("rudder", 0.0))

    def _earth_velocity(self) -> np.ndarray:
        R = rotation(self.x[3], self.x[4], self.x[5])
        cn, ce = dyn.water_current(self.params, self.prof, self.dz, max(self.x[2], 0.0))
        return R @ self.x[6:9] + np.array([cn, ce, 0.0])

    @property
    def actuators_idle(self) -> bool:
        return all(a.is_idle for a in self._order)

    def step(self, dt: float) -> None:
        """Advance the simulation by dt seconds."""
        depth = self.x[2]
        if self.external is None:
            pressure = self.env.pressure_pa(depth if depth > 0.0 else 0.0)
            for act in self._order:
                act.step(dt, depth, pressure)
            self._update_inputs()
        if self.field is not None and self.t >= self._next_refresh - 1e-9:
            self.refresh_environment()
        h = self.h_surface if depth < self.surface_zone_m else self.h_max
        self.mode = dyn.advance(self.x, self.mode, self.t, dt, h, self.u_in, self.params, self.prof,
                                self.dz, self.sb_n, self.sb_e, self.sb_d, self.info)
        self.t += dt
        if not np.all(np.isfinite(self.x)):
            raise FloatingPointError(f"simulation diverged at t = {self.t:.1f} s: state {self.x}")

    def run(self, duration_s: float, dt: float = 1.0, callback=None) -> None:
        """Step for duration_s; resting on the seabed with idle actuators takes long strides."""
        t_end = self.t + duration_s
        while self.t < t_end - 1e-9:
            step = dt
            if self.mode == dyn.RESTING and self.actuators_idle:
                step = REST_STRIDE_S
            step = min(step, t_end - self.t)
            self.step(step)
            if callback is not None:
                callback(self)

    # ---- outputs ----------------------------------------------------------------------
    @property
    def on_seabed(self) -> bool:
        return self.mode == dyn.RESTING

    @property
    def touchdown_vertical_speed(self) -> float:
        """Descent rate at the last touchdown [m/s]."""
        return float(self.info[dyn.INFO_TD_VZ])

    def state(self) -> VehicleState:
        x = self.x
        R = rotation(x[3], x[4], x[5])
        vel = self._earth_velocity()
        ant = self.vehicle.antenna_position
        return VehicleState(
            t=self.t, north_m=x[0], east_m=x[1], depth_m=x[2], roll_rad=x[3], pitch_rad=x[4],
            heading_rad=wrap_2pi(x[5]), u_mps=x[6], v_mps=x[7], w_mps=x[8], p_radps=x[9],
            q_radps=x[10], r_radps=x[11], vel_north_mps=vel[0], vel_east_mps=vel[1], vel_down_mps=vel[2],
            specific_force_body=self._specific_force_now(R, vel), on_seabed=self.on_seabed,
            antenna_depth_m=float(x[2] + R[2] @ ant),
            seabed_depth_m=float(dyn.seabed_at(self.sb_n, self.sb_e, self.sb_d, x[0], x[1])))

    def _specific_force_now(self, R: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Accelerometer reading Rᵀ(a − g e3) from the earth velocity change since the last call."""
        dt = self.t - self._accel_t
        if dt > 0:
            acc = (vel - self._vel_earth) / dt
            self._specific_force = R.T @ (acc - np.array([0.0, 0.0, self.params[dyn.Param.G]]))
            self._vel_earth = vel
            self._accel_t = self.t
        return self._specific_force

    def sample_sensors(self) -> dict:
        """Sensor readings now; the GPS acquisition timer uses the time since the last sample."""
        dt = self.t - self._sensor_t
        self._sensor_t = self.t
        return self.sensors.sample(self.state(), dt)

    def actuator_positions(self) -> dict[str, float]:
        """Reported actuator positions (what the vehicle's controller sees)."""
        return {name: act.position for name, act in self.actuators.items()}

    def power_w(self) -> float:
        return sum(a.power_w for a in self._order)
