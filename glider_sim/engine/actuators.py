"""Actuator emulators: buoyancy pump, lead-screw battery, wingtip stepper, roll mass, rudder.

Every class shares one interface: ``command(target)`` sets a target (NaN/inf raise ValueError,
out-of-range targets are clamped and ``last_command_clamped`` is set);
``step(dt, depth_m, pressure_pa)`` advances the state by dt seconds; ``position`` is what the
vehicle's own controller believes and ``actual`` is the true physical position; ``velocity``,
``power_w`` (the mean over the last step) and ``energy_j`` (cumulative); ``is_idle``; ``stuck``,
for fault injection; and ``reset(position)``.
``step`` runs about 15,000 times per simulated 4 h, so it uses plain scalar Python (no numpy).
Each actuator is a dataclass whose configuration fields (`setting`) are its YAML keys, written once.

Sources: Nam et al. 2017 (buoyancy engine Eqs. 8-10, lead screw Eq. 11); Zhou 2012 thesis
(deflectable wingtips on a miniature geared stepper; ARTM roll trim mass with ±6 cm travel);
Nakamura et al. 2013 (Tsukuyomi: volume increase 10 cc/min at depth by pump, reduction
200 cc/s by valve; use these to calibrate the pump parameters of a deep vehicle).
Unit note: Nam Eqs. 9 and 11 write D*omega and omega*L_lead. With D and L_lead given per
revolution and omega in rad/s, both use omega/(2*pi) (rev/s) here, so the units stay consistent.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields
from typing import ClassVar

from glider_sim.config import Section
from glider_sim.engine.effects import resolve_effects

TWO_PI = 2.0 * math.pi
M3_TO_CC = 1e6
REQUIRED = object()


def setting(default=REQUIRED, *, length: int | None = None, **checks):
    """A configuration field, read from the actuator's YAML section under its own name: a number with
    Section.number's checks (min, max, positive), or a list of `length` numbers."""
    meta = {"setting": True, "length": length, "checks": checks}
    return field(metadata=meta) if default is REQUIRED else field(default=default, metadata=meta)


def state(default=0.0):
    """A state field (not configuration)."""
    return field(init=False, default=default, repr=False)


def _finite(x: float, what: str) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite, got {x!r}")
    return x


@dataclass(eq=False, slots=True)
class Actuator:
    """Shared state and configuration parsing; the settings min_<UNIT> and max_<UNIT> are the limits."""
    name: ClassVar[str] = ""
    UNIT: ClassVar[str] = ""             # the unit of position, cc, mm or deg
    velocity: float = state()
    power_w: float = state()
    energy_j: float = state()
    stuck: bool = state(False)
    last_command_clamped: bool = state(False)

    @classmethod
    def settings(cls) -> list:
        return [f for f in fields(cls) if f.metadata.get("setting")]

    @classmethod
    def read_settings(cls, section: Section) -> dict:
        """The checked settings of a YAML section; errors name the file and the field."""
        section.unknown_keys({f.name for f in cls.settings()})
        values = {}
        for f in cls.settings():
            default = None if f.default is MISSING else f.default      # None: required
            if f.metadata["length"]:
                values[f.name] = tuple(section.vector(f.name, f.metadata["length"]))
            else:
                values[f.name] = section.number(f.name, default, **f.metadata["checks"])
        lo_key, hi_key = f"min_{cls.UNIT}", f"max_{cls.UNIT}"
        if values[hi_key] <= values[lo_key]:
            raise section.error(hi_key, f"must be > {lo_key} ({values[lo_key]}), got {values[hi_key]}")
        cls.check(section, values)
        return values

    @classmethod
    def check(cls, section: Section, values: dict) -> None:
        """Further checks across settings (raise section.error)."""

    @classmethod
    def from_config(cls, section: Section) -> "Actuator":
        return cls(**cls.read_settings(section))


@dataclass(eq=False, slots=True)
class LinearActuator(Actuator):
    """Shared state and motion for continuously positioned, rate-limited actuators.

    Motion starts when |target - position| > deadband. Once started, it runs exactly to the
    target (hysteresis: it neither chatters nor overshoots). The target is clamped to the
    limits, so the position never leaves them. ``actual`` equals ``position`` (closed-loop
    feedback, e.g. a potentiometer on the piston or screw).
    """
    lo: float = state()
    hi: float = state()
    deadband: float = state()
    position: float = state()
    target: float = state()
    _moving: bool = state(False)

    def __post_init__(self) -> None:
        unit = self.UNIT                   # settings min_<unit>, max_<unit>, deadband_<unit>
        self.lo, self.hi = getattr(self, "min_" + unit), getattr(self, "max_" + unit)
        self.deadband = getattr(self, "deadband_" + unit)
        self.derive()
        self.reset(min(max(0.0, self.lo), self.hi))

    def derive(self) -> None:
        """Quantities derived from the settings."""

    @property
    def actual(self) -> float:
        return self.position

    @property
    def is_idle(self) -> bool:
        return not self._moving

    def reset(self, position: float) -> None:
        position = _finite(position, f"{self.name} reset position")
        if not self.lo <= position <= self.hi:
            raise ValueError(f"{self.name} reset position {position} outside [{self.lo}, {self.hi}]")
        self.position = self.target = position
        self.velocity = self.power_w = 0.0
        self._moving = False

    def command(self, target: float) -> float:
        target = _finite(target, f"{self.name} command")
        clamped = min(max(target, self.lo), self.hi)
        self.last_command_clamped = clamped != target
        self.target = clamped
        if abs(clamped - self.position) > self.deadband:
            self._moving = True
        return clamped

    def _advance(self, dt: float, rate: float, power: float) -> None:
        """Move toward the target at `rate` (unit/s, >= 0), drawing `power` W while trying."""
        err = self.target - self.position
        if not self._moving or err == 0.0:
            self._moving = False
            self.velocity = self.power_w = 0.0
            return
        if self.stuck or rate <= 0.0:  # jammed, or the pump stalls: power is drawn, nothing moves
            self.velocity = 0.0
            self.power_w = power
            self.energy_j += power * dt
            return
        t_move = abs(err) / rate
        if t_move <= dt:               # it arrives inside this step: stop exactly at the target
            self.position = self.target
            self._moving = False
        else:
            t_move = dt
            self.position += rate * dt if err > 0.0 else -rate * dt
        self.velocity = (rate if err > 0.0 else -rate) * t_move / dt
        energy = power * t_move
        self.energy_j += energy
        self.power_w = energy / dt


def _check_dt(dt: float) -> None:
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt!r}")


@dataclass(eq=False, slots=True)
class BuoyancyPump(LinearActuator):
    """Buoyancy engine in cc displaced relative to neutral, + = more buoyant (Nam et al. 2017).

    ``pressure_pa`` passed to step() is the pressure the pump works against: sea pressure
    relative to the ~1 atm hull interior (gauge). ``pressure_loss_pa`` adds line and valve losses.
    """
    name: ClassVar[str] = "pump"
    UNIT: ClassVar[str] = "cc"
    min_cc: float = setting()
    max_cc: float = setting()
    piston_area_m2: float = setting(positive=True)
    pump_displacement_m3_per_rev: float = setting(positive=True)
    motor_speed_rad_s: float = setting(positive=True)
    leak_coeff_m3_per_s_per_pa: float = setting(min=0.0)
    retract_quartic: tuple = setting(length=5)
    motor_efficiency: float = setting(positive=True, max=1.0)
    valve_power_w: float = setting(min=0.0)
    pressure_loss_pa: float = setting(0.0, min=0.0)
    deadband_cc: float = setting(0.5, min=0.0)
    _q_theory: float = state()

    def derive(self) -> None:
        if len(self.retract_quartic) != 5:
            raise ValueError("retract_quartic needs 5 coefficients a1..a5")
        # Theoretical (leak-free) pump flow D*omega, m3/s (Nam Eq. 9 first term; omega in rev/s).
        self._q_theory = self.pump_displacement_m3_per_rev * self.motor_speed_rad_s / TWO_PI

    def pump_out_rate_cc_s(self, pressure_pa: float) -> float:
        """Volume rate when pumping out: q = D*omega - K_leak*P (Nam Eq. 9), 0 if q <= 0."""
        q = self._q_theory - self.leak_coeff_m3_per_s_per_pa * (pressure_pa + self.pressure_loss_pa)
        return q * M3_TO_CC if q > 0.0 else 0.0
    def piston_out_speed_m_s(self, pressure_pa: float) -> float:
        """Forward piston speed v_f = q/A (Nam Eq. 8, friction neglected)."""
        return self.pump_out_rate_cc_s(pressure_pa) / M3_TO_CC / self.piston_area_m2

    def retract_speed_m_s(self, depth_m: float) -> float:
        """Backward piston speed with the valve open, v_b(z) = a1 z^4 + ... + a5 (Nam Eq. 10), >= 0."""
        a1, a2, a3, a4, a5 = self.retract_quartic
        z = depth_m
        v = (((a1 * z + a2) * z + a3) * z + a4) * z + a5
        return v if v > 0.0 else 0.0

    def retract_rate_cc_s(self, depth_m: float) -> float:
        """Volume rate when retracting, A*v_b(z) (Nam Eqs. 8 and 10)."""
        return self.piston_area_m2 * self.retract_speed_m_s(depth_m) * M3_TO_CC

    def pump_power_w(self, pressure_pa: float) -> float:
        """Electrical power while pumping: P*(D*omega)/eta = (P*q + K_leak*P^2)/eta.

        P*q is the useful P*dV work (Nam Eqs. 8-9). K_leak*P^2 is the shaft work lost to
        internal leakage: the shaft displaces D*omega whatever the leak. eta is the motor and
        drive efficiency. While stalled (q <= 0) the pump still draws this power.
        """
        p = pressure_pa + self.pressure_loss_pa
        return p * self._q_theory / self.motor_efficiency if p > 0.0 else 0.0

    def step(self, dt: float, depth_m: float, pressure_pa: float) -> None:
        _check_dt(dt)
        if self.target > self.position:   # forward stroke: pump out against the pressure
            self._advance(dt, self.pump_out_rate_cc_s(pressure_pa), self.pump_power_w(pressure_pa))
        else:                              # backward stroke: valve open, the sea pushes the piston in
            self._advance(dt, self.retract_rate_cc_s(depth_m), self.valve_power_w)


@dataclass(eq=False, slots=True)
class Servo(LinearActuator):
    """A position servo that runs at `speed_mm_s` and draws `motor_power_w` while it runs."""

    def step(self, dt: float, depth_m: float, pressure_pa: float) -> None:
        _check_dt(dt)
        self._advance(dt, self.speed_mm_s, self.motor_power_w)


@dataclass(eq=False, slots=True)
class LeadScrewBattery(Servo):
    """Pitch battery on a lead screw, in mm from neutral, + = forward (Nam et al. 2017 Eq. 11)."""
    name: ClassVar[str] = "battery"
    UNIT: ClassVar[str] = "mm"
    min_mm: float = setting()
    max_mm: float = setting()
    motor_speed_rad_s: float = setting(positive=True)
    screw_lead_m: float = setting(positive=True)
    gear_ratio: float = setting(positive=True)
    motor_power_w: float = setting(min=0.0)
    deadband_mm: float = setting(0.5, min=0.0)
    speed_mm_s: float = state()

    def derive(self) -> None:
        # Carriage speed v = omega*L_lead/n (Nam Eq. 11; omega in rev/s, L_lead in m/rev), in mm/s.
        self.speed_mm_s = self.motor_speed_rad_s / TWO_PI * self.screw_lead_m / self.gear_ratio * 1e3


@dataclass(eq=False, slots=True)
class RollMass(Servo):
    """Lateral roll trim mass in mm, + = starboard: a rate-limited position servo (Zhou 2012 ARTM, ±60 mm)."""
    name: ClassVar[str] = "roll_mass"
    UNIT: ClassVar[str] = "mm"
    min_mm: float = setting()
    max_mm: float = setting()
    speed_mm_s: float = setting(positive=True)
    motor_power_w: float = setting(min=0.0)
    deadband_mm: float = setting(0.5, min=0.0)


@dataclass(eq=False, slots=True)
class Rudder(LinearActuator):
    """Rudder (Slocum `m_fin`) in deg, + = trailing edge to starboard, turns to starboard: a rate-limited
    position servo with limits and a deadband (docs/slocum_g2/derivation.md §5.1; comet 2019 slews at
    >= 3 deg/s between 4.5 s samples)."""
    name: ClassVar[str] = "rudder"
    UNIT: ClassVar[str] = "deg"
    min_deg: float = setting()
    max_deg: float = setting()
    speed_deg_s: float = setting(positive=True)
    motor_power_w: float = setting(min=0.0)
    deadband_deg: float = setting(0.5, min=0.0)

    def step(self, dt: float, depth_m: float, pressure_pa: float) -> None:
        _check_dt(dt)
        self._advance(dt, self.speed_deg_s, self.motor_power_w)


@dataclass(eq=False, slots=True)
class WingtipStepper(Actuator):
    """Deflectable wingtips on an open-loop miniature geared stepper, in deg, + = rolls to starboard
    (Zhou 2012 DWM).

    Deflection is quantised to whole steps and rate-limited (Zhou 2012 §3.2 reconstruction).
    ``position`` is the controller's step count times step_deg; ``actual`` is the true deflection.
    Missed steps are deterministic. Each executed pulse adds ``missed_step_fraction`` to an
    accumulator, and each time it reaches 1 that pulse is lost (the count advances, the tip does
    not). While ``stuck``, every pulse is lost. Pulses against an end stop are lost too, so
    ``actual`` stays within the limits. ``holding_power_w`` (the coil holding current) is drawn
    all the time, so power_w is not 0 at rest unless that is 0.
    """
    name: ClassVar[str] = "wingtip"
    UNIT: ClassVar[str] = "deg"
    step_deg: float = setting(positive=True)
    max_step_rate_hz: float = setting(positive=True)
    min_deg: float = setting()
    max_deg: float = setting()
    step_energy_j: float = setting(min=0.0)
    holding_power_w: float = setting(0.0, min=0.0)
    min_steps: int = state(0)
    max_steps: int = state(0)
    steps_last: int = state(0)
    _count: int = state(0)
    _true: int = state(0)
    _target: int = state(0)
    _carry: float = state()
    _miss_acc: float = state()
    _miss_frac: float = state()

    def __post_init__(self) -> None:
        self.min_steps = math.ceil(self.min_deg / self.step_deg - 1e-9)
        self.max_steps = math.floor(self.max_deg / self.step_deg + 1e-9)
        if self.max_steps < self.min_steps:
            raise ValueError("wingtip limits contain no whole step")
        self.reset(min(max(0, self.min_steps), self.max_steps) * self.step_deg)

    @classmethod
    def check(cls, section: Section, values: dict) -> None:
        step, lo, hi = values["step_deg"], values["min_deg"], values["max_deg"]
        if math.floor(hi / step + 1e-9) < math.ceil(lo / step - 1e-9):
            raise section.error("step_deg", f"{step} deg leaves no whole step within [{lo}, {hi}]")

    position = property(lambda self: self._count * self.step_deg, doc="deg, the controller's step count")
    actual = property(lambda self: self._true * self.step_deg, doc="deg, the true tip deflection")
    target = property(lambda self: self._target * self.step_deg, doc="deg, quantised target")
    is_idle = property(lambda self: self._count == self._target)
    steps_short = property(lambda self: self._count - self._true, doc="counted minus true steps")

    @property
    def missed_step_fraction(self) -> float:
        return self._miss_frac

    @missed_step_fraction.setter
    def missed_step_fraction(self, value: float) -> None:
        value = _finite(value, "missed_step_fraction")
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"missed_step_fraction must be in [0, 1], got {value}")
        self._miss_frac = value

    def reset(self, position: float) -> None:
        n = round(_finite(position, "wingtip reset position") / self.step_deg)
        if not self.min_steps <= n <= self.max_steps:
            raise ValueError(f"wingtip reset position {position} outside [{self.min_deg}, {self.max_deg}]")
        self._count = self._true = self._target = n
        self._carry = self._miss_acc = 0.0
        self.velocity = self.power_w = 0.0
        self.steps_last = 0

    def command(self, target: float) -> float:
        target = _finite(target, "wingtip command")
        n = round(target / self.step_deg)
        clamped = min(max(n, self.min_steps), self.max_steps)
        self.last_command_clamped = clamped != n
        self._target = clamped
        return clamped * self.step_deg

    def step(self, dt: float, depth_m: float, pressure_pa: float) -> None:
        _check_dt(dt)
        need = self._target - self._count
        done = 0
        true_before = self._true
        if need:
            avail = self.max_step_rate_hz * dt + self._carry  # pulses allowed by the rate limit
            n = int(avail + 1e-9)
            todo = need if need > 0 else -need
            if n >= todo:
                done, self._carry = todo, 0.0
            else:
                done, self._carry = n, max(avail - n, 0.0)
            sign = 1 if need > 0 else -1
            self._count += sign * done
            if self.stuck:
                lost = done
            else:  # deterministic missed pulses, per-pulse accumulator in closed form
                acc = self._miss_acc + self._miss_frac * done
                lost = int(acc + 1e-9)
                self._miss_acc = max(acc - lost, 0.0)
            self._true = min(max(self._true + sign * (done - lost), self.min_steps), self.max_steps)
        else:
            self._carry = 0.0
        self.steps_last = done
        self.velocity = (self._true - true_before) * self.step_deg / dt
        energy = done * self.step_energy_j + self.holding_power_w * dt  # per-pulse energy + holding current
        self.energy_j += energy
        self.power_w = energy / dt


ACTUATOR_TYPES = {"pump": BuoyancyPump, "battery": LeadScrewBattery,
                  "wingtip": WingtipStepper, "roll_mass": RollMass, "rudder": Rudder}
# the measured-data column of each actuator's reported position: <name>_<unit> (pump_cc, rudder_deg, ...)
ACTUATOR_COLUMNS = {name: f"{name}_{cls.UNIT}" for name, cls in ACTUATOR_TYPES.items()}


def parse_actuators(section: Section) -> dict[str, dict]:
    """The checked settings of the actuators present under the keys pump, battery, wingtip, roll_mass and
    rudder (all optional): {name: {setting: value}}."""
    section.unknown_keys(set(ACTUATOR_TYPES))
    return {key: cls.read_settings(section.section(key))
            for key, cls in ACTUATOR_TYPES.items() if section.has(key)}


def actuators_from_config(section: Section) -> dict:
    """New actuators from an `actuators:` section (no effects applied)."""
    return {name: ACTUATOR_TYPES[name](**values) for name, values in parse_actuators(section).items()}


def build_actuators(vehicle, targets=None) -> dict:
    """New actuators of `vehicle` (Vehicle.actuators), with its effects on them (the wingtip's missed
    steps; `targets`: its resolved effects, computed when not given). Serves the simulator and the
    actuator nodes alike."""
    if targets is None:
        targets = resolve_effects(vehicle)
    acts = {name: ACTUATOR_TYPES[name](**values) for name, values in vehicle.actuators.items()}
    if "wingtip" in acts:
        acts["wingtip"].missed_step_fraction = targets.wingtip_missed_step_fraction
    return acts
