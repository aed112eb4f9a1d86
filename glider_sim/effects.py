"""Effect library: small named physical terms switched on from a vehicle's `effects:` mapping.

Each effect is one function registered with its parameter names; the physics lives in the docstring
and in the kernel term it sets. The model-gap workflow searches this same registry.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import dynamics as dyn
from .config import ConfigError, Section

REQUIRED = object()


@dataclass
class EffectTargets:
    """What an effect may change: kernel parameters, sensors, actuators and reported-to-true offsets."""
    params: np.ndarray
    sensors: object | None = None
    actuators: dict = field(default_factory=dict)
    offsets: dict = field(default_factory=lambda: {"pump_cc": 0.0, "battery_mm": 0.0})


@dataclass
class EffectSpec:
    name: str
    params: dict          # parameter name -> default (REQUIRED when it has none)
    apply: Callable
    doc: str


REGISTRY: dict[str, EffectSpec] = {}


def effect(name: str, **params):
    def register(fn):
        REGISTRY[name] = EffectSpec(name, params, fn, (fn.__doc__ or "").strip())
        return fn
    return register


@effect("hull_compressibility", epsilon_per_pa=REQUIRED)
def _hull_compressibility(t: EffectTargets, epsilon_per_pa):
    """Displaced volume V0·(1 − ε·p): the pressure hull shrinks with depth (Nakamura 2013 §I, 'large')."""
    t.params[dyn.EPS] = epsilon_per_pa


@effect("thermal_expansion", alpha_per_k=REQUIRED, t_ref_c=REQUIRED)
def _thermal_expansion(t: EffectTargets, alpha_per_k, t_ref_c):
    """Displaced volume V0·(1 + α·(T − T_ref)) with the in-situ temperature T (volumetric expansion)."""
    t.params[dyn.ALPHA_T] = alpha_per_k
    t.params[dyn.T_REF] = t_ref_c


@effect("ocean_current", east_mps=REQUIRED, north_mps=REQUIRED, shear_east_per_m=0.0, shear_north_per_m=0.0)
def _ocean_current(t: EffectTargets, east_mps, north_mps, shear_east_per_m, shear_north_per_m):
    """Current over ground c(z) = c0 + s·z (z depth); forces act on the water-relative velocity
    (Nakamura 2013 Eqs. 11-12)."""
    t.params[dyn.CUR_E] = east_mps
    t.params[dyn.CUR_N] = north_mps
    t.params[dyn.SHEAR_E] = shear_east_per_m
    t.params[dyn.SHEAR_N] = shear_north_per_m


@effect("cg_lateral_offset", y_mm=REQUIRED)
def _cg_lateral_offset(t: EffectTargets, y_mm):
    """Fixed lateral CG offset y: gravity moment m·g·y·cosθ·cosφ gives a roll bias (Zhou 2012: 2-5° seen)."""
    t.params[dyn.FM_Y] += t.params[dyn.MASS] * y_mm * 1e-3


@effect("battery_position_bias", mm=REQUIRED)
def _battery_position_bias(t: EffectTargets, mm):
    """True battery position = reported + bias (mis-calibrated position sensor)."""
    t.offsets["battery_mm"] += mm


@effect("pump_volume_bias", cc=REQUIRED)
def _pump_volume_bias(t: EffectTargets, cc):
    """True displacement = reported + bias (mis-calibrated piston/bladder volume)."""
    t.offsets["pump_cc"] += cc


@effect("drag_growth", cd0_fraction_per_day=REQUIRED)
def _drag_growth(t: EffectTargets, cd0_fraction_per_day):
    """Parasitic drag K_D0·(1 + f·t): linear growth with deployment time (biofouling)."""
    t.params[dyn.DRAG_GROWTH] = cd0_fraction_per_day / 86400.0


@effect("net_mass_error", g=REQUIRED)
def _net_mass_error(t: EffectTargets, g):
    """Mis-ballasting: true mass = nominal + g grams, at the centre of buoyancy."""
    t.params[dyn.MASS] += g * 1e-3


@effect("pressure_sensor_offset", m=REQUIRED)
def _pressure_sensor_offset(t: EffectTargets, m):
    """Depth reading = true depth + offset (pressure transducer zero error)."""
    if t.sensors is not None:
        t.sensors.pressure.depth_offset_m += m


@effect("pitch_sensor_bias", deg=REQUIRED)
def _pitch_sensor_bias(t: EffectTargets, deg):
    """Pitch reading = true pitch + bias (attitude sensor mounting error)."""
    if t.sensors is not None:
        t.sensors.imu.pitch_bias_rad += math.radians(deg)


@effect("compass_bias", deg=REQUIRED)
def _compass_bias(t: EffectTargets, deg):
    """Heading reading = true heading + bias (uncompensated magnetic deviation)."""
    if t.sensors is not None:
        t.sensors.compass.heading_bias_rad += math.radians(deg)


@effect("wingtip_missed_steps", fraction=REQUIRED)
def _wingtip_missed_steps(t: EffectTargets, fraction):
    """A fraction of stepper steps is lost; open-loop step counting does not see it (Zhou 2012 DWM)."""
    if not 0.0 <= fraction < 1.0:
        raise ValueError("fraction must be in [0, 1)")
    if "wingtip" in t.actuators:
        t.actuators["wingtip"].missed_step_fraction = fraction


def parse_effects(section: Section) -> dict[str, dict[str, float]]:
    """Validate an `effects:` mapping: known names, known parameter names, finite numbers."""
    out = {}
    for name in section.data:
        if name not in REGISTRY:
            raise section.error(str(name), f"is not a known effect (known: {', '.join(sorted(REGISTRY))})")
        spec = REGISTRY[name]
        sub = section.section(name)
        sub.unknown_keys(set(spec.params))
        values = {}
        for pname, default in spec.params.items():
            values[pname] = sub.number(pname, None if default is REQUIRED else default)
        if name == "wingtip_missed_steps" and not 0.0 <= values["fraction"] < 1.0:
            raise sub.error("fraction", f"must be in [0, 1), got {values['fraction']}")
        out[name] = values
    return out


def apply_effects(effects: dict[str, dict[str, float]], targets: EffectTargets) -> None:
    for name, values in effects.items():
        REGISTRY[name].apply(targets, **values)


__all__ = ["REGISTRY", "EffectTargets", "parse_effects", "apply_effects", "ConfigError"]
