"""Runs a mission on the engine (no ROS): the controller sees the simulated sensors each step and
its commands go to the simulated actuators. Faults can be injected for tests."""
from __future__ import annotations

import math
from dataclasses import dataclass

from glider_control.config import Mission
from glider_control.mission import MissionController, Observation, State
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.scenario import antenna_out, measured_row
from glider_sim.engine.simulator import REST_STRIDE_S, Simulator

FAULTS = ("pump_stuck", "battery_stuck", "roll_mass_stuck", "wingtip_stuck", "sensor_lost", "leak", "abort",
          "bladder_loss")


@dataclass
class Fault:
    """`kind` happens once the vehicle passes `depth_m` on its first dive (or at `t_s`).
    bladder_loss: the oil bladder loses `cc` of displacement (the vehicle gets heavier)."""
    kind: str
    depth_m: float = math.inf
    t_s: float = math.inf
    cc: float = 0.0
    active: bool = False

    def due(self, t: float, depth: float) -> bool:
        return t >= self.t_s or depth >= self.depth_m


def observe(sim: Simulator, sensors_lost: bool = False, leak: bool = False,
            reading: dict | None = None) -> Observation:
    """The controller's view of the simulated vehicle (from `reading`, else a new sensor sample)."""
    r = sim.sample_sensors() if reading is None else reading
    fix = (r["gps"]["lat_deg"], r["gps"]["lon_deg"]) if r["gps"] is not None else None
    nan = math.nan
    return Observation(t=sim.t, depth_m=nan if sensors_lost else r["depth_m"], pitch_rad=r["pitch_rad"],
                       roll_rad=r["roll_rad"], heading_rad=r["heading_rad"], altitude_m=r["altitude_m"],
                       fix=fix,
                       actuators=sim.actuator_positions(), power_w=float(sim.power_w()), leak=leak)


class MissionRunner:
    """Steps the engine with the controller in the loop; keeps rows for plots and the summary."""

    def __init__(self, mission: Mission, faults: list[Fault] | tuple = (), autostart: bool = True,
                 output_period_s: float | None = None, table_period_s: float | None = None, vehicle=None):
        """`table_period_s`: also keep the measured-data table (glider_sim.gap.measured) of the sensor
        readings the controller received, a row every table_period_s plus one at every GPS fix, in `table`.
        `vehicle`: the simulated vehicle when it differs from the one the controller knows
        (mission.scenario.vehicle), e.g. an ensemble member's draw from a calibration posterior."""
        sc = mission.scenario
        self.mission = mission
        self.sim = Simulator(vehicle or sc.vehicle, sc.environment, seed=sc.seed)
        init = dict(sc.initial)
        self.sim.reset(actuators=init.pop("actuators", {}), **init)
        self.controller = MissionController(mission.config, sc.vehicle, autostart=autostart)
        self.faults = list(faults)
        for f in self.faults:
            if f.kind not in FAULTS:
                raise ValueError(f"unknown fault '{f.kind}' (known: {', '.join(FAULTS)})")
        self.period = output_period_s or sc.output_period_s
        self.rows: list[dict] = []
        self.table_period_s = table_period_s
        self.table: list[dict] = []
        self.touchdown_speeds: list[float] = []

    def _inject(self) -> tuple[bool, bool]:
        sim, lost, leak = self.sim, False, False
        for f in self.faults:
            if not f.active and f.due(sim.t, sim.x[2]):
                f.active = True
                if f.kind.endswith("_stuck"):
                    sim.actuators[f.kind[:-6]].stuck = True
                elif f.kind == "abort":
                    self.controller.abort()
                elif f.kind == "bladder_loss":
                    sim.offsets["pump_cc"] -= f.cc
                    sim._update_inputs()
            if f.active:
                lost |= f.kind == "sensor_lost"
                leak |= f.kind == "leak"
        return lost, leak

    def run(self, max_duration_s: float | None = None) -> "MissionRunner":
        sim, ctl = self.sim, self.controller
        dt = self.mission.scenario.dt_s
        t_end = max_duration_s or self.mission.scenario.duration_s
        next_row = next_table = 0.0
        touchdowns, landed_cycle = 0, -1
        while sim.t < t_end - 1e-9 and not ctl.done:
            lost, leak = self._inject()
            reading = sim.sample_sensors()
            commands = ctl.update(observe(sim, lost, leak, reading))
            if self.table_period_s and (reading["gps"] is not None or sim.t >= next_table - 1e-9):
                self.table.append(measured_row(sim, reading))
                if sim.t >= next_table - 1e-9:
                    next_table = sim.t + self.table_period_s
            for name, value in commands.items():
                if name == "drop_weight":
                    sim.drop_weight(value)
                else:
                    sim.command(name, value)
            if sim.t >= next_row - 1e-9:
                self.rows.append(self.row())
                next_row = sim.t + self.period
            step = dt
            if ctl.state == State.SLEEP and sim.on_seabed and sim.actuators_idle:
                step = max(dt, min(REST_STRIDE_S, ctl.wake_time() - sim.t))
            sim.step(min(step, t_end - sim.t))
            if int(sim.info[dyn.INFO_TOUCHDOWNS]) > touchdowns:        # the landing, not later re-contacts
                touchdowns = int(sim.info[dyn.INFO_TOUCHDOWNS])
                if ctl.state in (State.DIVE, State.BRAKE, State.SLEEP) and landed_cycle != ctl.cycle:
                    landed_cycle = ctl.cycle
                    self.touchdown_speeds.append(sim.touchdown_vertical_speed)
        ctl.update(observe(sim))
        self.rows.append(self.row())
        return self

    def row(self) -> dict:
        sim, ctl = self.sim, self.controller
        st = sim.state()
        pos = sim.actuator_positions()
        return {"time_s": sim.t, "depth_m": st.depth_m, "north_m": st.north_m, "east_m": st.east_m,
                "pitch_deg": math.degrees(st.pitch_rad), "roll_deg": math.degrees(st.roll_rad),
                "heading_deg": math.degrees(st.heading_rad), "state": ctl.state,
                "pump_cc": pos.get("pump"), "battery_mm": pos.get("battery"),
                "roll_mass_mm": pos.get("roll_mass"),
                "wingtip_deg": pos.get("wingtip"), "antenna_out": antenna_out(sim),
                "heading_sp_deg": (math.degrees(ctl.heading_sp) % 360.0 if math.isfinite(ctl.heading_sp)
                                   else math.nan),
                "roll_sp_deg": ctl.roll_sp, "on_seabed": sim.on_seabed,
                "dr_north_m": ctl.dr.north_m, "dr_east_m": ctl.dr.east_m}
