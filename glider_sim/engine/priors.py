"""Calibratable vehicle parameters and their priors: the vehicle YAML's `priors:` block.

Each calibratable parameter is named once here, with how it sets the kernel (on the same EffectTargets the
effect library changes), where a calibrated value is written back into the vehicle YAML, and which library
effects it makes redundant: a trim parameter that is calibrated is not searched for again as a bias.

A prior is a value (default: the vehicle file's own), a 1σ spread and its distribution: `normal` (sd in the
parameter's unit) or `lognormal` (sd of ln|value|, a fractional spread; the sign is kept), with its source.
The MAP calibration (glider_sim.gap.calibrate) fits z = (θ − μ)/σ, or (ln|θ| − ln|μ|)/σ, with the prior
residual z.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

from glider_sim.config import ConfigError, Section
from glider_sim.engine import dynamics as dyn

K = dyn.Param


@dataclass(frozen=True)
class Prior:
    value: float
    sd: float
    dist: str            # 'normal' or 'lognormal'
    source: str

    def z(self, theta: float) -> float:
        """Prior residual (θ − μ)/σ, or (ln|θ| − ln|μ|)/σ for a lognormal prior."""
        if self.dist == "lognormal":
            return (math.log(abs(theta)) - math.log(abs(self.value))) / self.sd
        return (theta - self.value) / self.sd

    def theta(self, z: float) -> float:
        """The parameter at prior residual z (the inverse of `z`)."""
        if self.dist == "lognormal":
            return math.copysign(abs(self.value) * math.exp(self.sd * z), self.value)
        return self.value + self.sd * z

    def theta_sd(self, z: float, z_sd: float) -> float:
        """Standard deviation of θ for a standard deviation z_sd of z (linearised at z)."""
        if self.dist == "lognormal":
            return abs(self.theta(z)) * self.sd * z_sd
        return self.sd * z_sd


@dataclass(frozen=True)
class Calibratable:
    """A vehicle parameter the calibration may fit. `get(vehicle)`: its value in the vehicle file;
    `apply(targets, value, vehicle)`: set it in the kernel parameters; `write(raw, value, vehicle)`: put a
    calibrated value into the vehicle's YAML mapping; `covers`: library effects it makes redundant;
    `needs`: measured columns without which the data cannot show it; `bounds`: the physical range."""
    name: str
    unit: str
    doc: str
    get: Callable
    apply: Callable
    write: Callable
    covers: tuple = ()
    needs: tuple = ()
    bounds: tuple = (-math.inf, math.inf)


def _set_path(raw: dict, path: tuple, value: float) -> None:
    node = raw
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(key, str) else node[key]
    node[path[-1]] = float(value)


def _hydro(name: str, doc: str, needs: tuple = (), bounds=(-math.inf, math.inf)) -> Calibratable:
    idx = dyn.HYDRO_INDEX[name]

    def apply(t, v, vehicle):
        t.params[idx] = v
    return Calibratable(name, "", doc, lambda vehicle: vehicle.hydro[name], apply,
                        lambda raw, v, vehicle: _set_path(raw, ("hydrodynamics", name), v), needs=needs,
                        bounds=bounds)


def _cg_offset(axis: int, name: str, doc: str, covers: tuple, needs: tuple) -> Calibratable:
    """A whole-vehicle CG offset along body axis 1 (y) or 2 (z) in mm: first mass moment M·offset
    (Zhou 2012 Eq. 2.39), written back as a shift of the hull mass M·offset/m_hull."""
    def apply(t, v, vehicle):
        t.params[K.FM_X + axis] += t.params[K.MASS] * v * 1e-3

    def write(raw, v, vehicle):
        pos = list(raw["masses"]["hull"]["position_m"])
        pos[axis] = float(pos[axis]) + vehicle.total_mass * v * 1e-3 / vehicle.hull.mass_kg
        raw["masses"]["hull"]["position_m"] = pos
    return Calibratable(name, "mm", doc, lambda vehicle: 0.0, apply, write, covers, needs, (-50.0, 50.0))


def _volume_apply(t, v, vehicle):
    t.params[K.V0] = v


def _battery_apply(t, v, vehicle):
    t.params[K.RP_X] = v


def _compressibility_apply(t, v, vehicle):
    t.params[K.EPS] = v


def _rudder_apply(t, v, vehicle):
    t.params[K.RUD_AREA] = v


def _battery_write(raw, v, vehicle):
    pos = list(raw["masses"]["battery"]["neutral_position_m"])
    pos[0] = float(v)
    raw["masses"]["battery"]["neutral_position_m"] = pos


CALIBRATABLE = {c.name: c for c in [
    _hydro("K_D0", "parasitic drag (Zhou 2012 Eq. 2.33)", bounds=(1e-3, math.inf)),
    _hydro("K_D", "induced drag", bounds=(0.0, math.inf)),
    _hydro("K_L", "lift slope", bounds=(1.0, math.inf)),
    _hydro("K_M", "pitch-moment slope"),
    _hydro("K_M0", "pitch moment at zero angle of attack"),
    _hydro("K_beta", "side force per sideslip", needs=("heading_deg",)),
    _hydro("K_MY", "yaw moment per sideslip (weathercock)", needs=("heading_deg",)),
    _hydro("K_MR", "roll moment per sideslip", needs=("roll_deg",)),
    _hydro("K_q2", "pitch damping"),
    _hydro("K_q3", "yaw damping (sets the turn rate per rudder or roll)", needs=("heading_deg",),
           bounds=(-math.inf, 0.0)),
    Calibratable("neutral_volume_m3", "m^3", "displaced volume at zero pump and pressure (ballasting)",
                 lambda vehicle: vehicle.neutral_volume_m3, _volume_apply,
                 lambda raw, v, vehicle: _set_path(raw, ("neutral_volume_m3",), v),
                 covers=("net_mass_error", "pump_volume_bias"), bounds=(1e-4, math.inf)),
    Calibratable("battery_neutral_position_m", "m", "pitch battery position at battery_mm = 0 (pitch trim)",
                 lambda vehicle: float(vehicle.battery.position_m[0]), _battery_apply, _battery_write,
                 covers=("battery_position_bias",)),
    _cg_offset(1, "cg_y_mm", "lateral CG offset, + starboard (roll trim)", ("cg_lateral_offset",),
               ("roll_deg",)),
    _cg_offset(2, "cg_z_mm", "vertical CG offset, + down (pitch and roll stiffness)", (), ()),
    Calibratable("compressibility_per_pa", "1/Pa", "hull compressibility ε: V0 (1 − ε p)",
                 lambda vehicle: vehicle.effects.get("hull_compressibility", {}).get("epsilon_per_pa", 0.0),
                 _compressibility_apply,
                 lambda raw, v, vehicle: _set_path(raw, ("effects", "hull_compressibility",
                                                         "epsilon_per_pa"), v),
                 covers=("hull_compressibility",), bounds=(-5e-9, 5e-9)),
    Calibratable("rudder_area_m2", "m^2", "rudder area (its turn-rate gain)",
                 lambda vehicle: vehicle.rudder.get("area_m2", 0.0), _rudder_apply,
                 lambda raw, v, vehicle: _set_path(raw, ("rudder", "area_m2"), v), needs=("rudder_deg",),
                 bounds=(0.0, 1.0)),
]}


def parse_priors(section: Section, vehicle) -> dict[str, Prior]:
    """The `priors:` block: {name: {value (default: the vehicle's), sd, dist, source}}; names are the
    keys of CALIBRATABLE."""
    out = {}
    for name in section.data:
        if name not in CALIBRATABLE:
            raise section.error(str(name), f"is not a calibratable parameter "
                                           f"(known: {', '.join(CALIBRATABLE)})")
        sub = section.section(name)
        sub.unknown_keys({"value", "sd", "dist", "source"})
        cal = CALIBRATABLE[name]
        value = sub.number("value", cal.get(vehicle))
        dist = sub.string("dist", "normal", choices=("normal", "lognormal"))
        if dist == "lognormal" and value == 0.0:
            raise sub.error("dist", "a lognormal prior needs a non-zero value")
        lo, hi = cal.bounds
        if not lo <= value <= hi:
            raise sub.error("value", f"must be in [{lo}, {hi}], got {value}")
        out[name] = Prior(value, sub.number("sd", positive=True), dist, sub.string("source"))
    return out


def override_sd(priors: dict[str, Prior], items: list[str] | None) -> dict[str, Prior]:
    """`--prior NAME=SD` (repeatable): the vehicle file's prior of NAME with a new spread SD (in the
    parameter's unit; a fraction for a lognormal prior), e.g. for another glider of the same class whose
    trim the file's own glider does not tell."""
    out = dict(priors)
    for item in items or ():
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in priors:
            raise ConfigError("--prior", name or item, f"expected NAME=SD with NAME one of the vehicle's "
                                                       f"priors ({', '.join(priors)})")
        try:
            sd = float(text)
        except ValueError:
            sd = math.nan
        if not sd > 0.0 or not math.isfinite(sd):
            raise ConfigError("--prior", name, f"SD must be a positive number, got {text!r}")
        out[name] = replace(priors[name], sd=sd, source=f"{priors[name].source}; sd {sd:g} set by --prior")
    return out


def apply_calibration(vehicle, values: dict[str, float], targets) -> None:
    """Set calibrated values (name -> value) in `targets` (glider_sim.engine.effects.EffectTargets)."""
    for name, value in values.items():
        CALIBRATABLE[name].apply(targets, value, vehicle)


def write_calibration(raw: dict, vehicle, values: dict[str, float]) -> None:
    """Write calibrated values into a vehicle YAML mapping (raw), each where the vehicle file keeps it."""
    for name, value in values.items():
        CALIBRATABLE[name].write(raw, value, vehicle)


def keep_class_priors(raw: dict, vehicle) -> None:
    """Pin each prior's mean in a vehicle YAML mapping (raw) to the vehicle file's class value: a written
    calibration changes the vehicle's own values, which a prior without `value` would otherwise follow, and
    the next deployment starts from the class priors, not from this one's calibration."""
    for name, entry in (raw.get("priors") or {}).items():
        if isinstance(entry, dict) and name in vehicle.priors:
            entry.setdefault("value", float(vehicle.priors[name].value))
