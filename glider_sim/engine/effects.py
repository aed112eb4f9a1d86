"""Effect library: small named physical terms switched on from a vehicle's `effects:` mapping.

Each effect is one function registered with its parameter names; the physics lives in the docstring
and in the kernel term it sets. The model-gap workflow searches this same registry.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from glider_sim.config import ConfigError, Section
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.priors import apply_calibration

REQUIRED = object()
INF = math.inf


@dataclass(frozen=True)
class EffectParam:
    """One effect parameter: its default in a vehicle YAML (REQUIRED: none), the range a YAML value must
    lie in ([lo, hi)), and what the model-gap search needs: `scale`, a typical detectable size (None: not
    fitted, held at its default), the fit `bounds`, and the `prior`, the value before the data, where the
    fit starts (a measured column's name: its mean). A `reference` point is not a magnitude, so it is not
    tested against zero."""
    default: float | object = REQUIRED
    scale: float | None = None
    bounds: tuple[float, float] = (-INF, INF)
    prior: float | str = 0.0
    valid: tuple[float, float] = (-INF, INF)
    reference: bool = False


@dataclass
class EffectTargets:
    """What effects change: kernel parameters, the reported-to-true offsets of the pump and battery, the
    sensor errors (reading = true + error) and the wingtip stepper's missed-step fraction."""
    params: np.ndarray
    offsets: dict = field(default_factory=lambda: {"pump_cc": 0.0, "battery_mm": 0.0})
    depth_offset_m: float = 0.0
    pitch_bias_rad: float = 0.0
    heading_bias_rad: float = 0.0
    wingtip_missed_step_fraction: float = 0.0


@dataclass
class EffectSpec:
    """A registered effect. `kind`: 'dynamic' effects change the simulated trajectory, 'analytic' ones act
    on the outputs only (sensor errors, the current), so the search need not re-simulate. `discrete`:
    the exact model is a staircase in the parameter (the search refines it on a grid). `detectable`: the
    magnitude above which the model-gap workflow names it on the hidden-effect test mission (a parameter,
    or speed_mps for a current); `positive`: only positive magnitudes are physical."""
    name: str
    params: dict[str, EffectParam]
    apply: Callable
    doc: str
    kind: str
    detectable: dict[str, float]
    discrete: bool = False
    positive: bool = False

    @property
    def defaults(self) -> dict[str, float]:
        return {k: p.default for k, p in self.params.items() if p.default is not REQUIRED}

    @property
    def fitted(self) -> tuple[str, ...]:
        """The parameters the search fits (those with a scale)."""
        return tuple(k for k, p in self.params.items() if p.scale is not None)


REGISTRY: dict[str, EffectSpec] = {}


def effect(name: str, kind: str, detectable: dict[str, float], discrete: bool = False, positive: bool = False,
           **params: EffectParam):
    """Register the decorated function fn(targets, **params) as the effect `name`; its docstring is the
    physics and its source (see EffectSpec for the other fields)."""
    if kind not in ("dynamic", "analytic"):
        raise ValueError(f"effect {name}: kind must be 'dynamic' or 'analytic', got {kind!r}")

    def register(fn):
        REGISTRY[name] = EffectSpec(name, params, fn, (fn.__doc__ or "").strip(), kind, dict(detectable),
                                    discrete, positive)
        return fn
    return register


@effect("hull_compressibility", "dynamic", {"epsilon_per_pa": 1.0e-10},
        epsilon_per_pa=EffectParam(scale=1e-10, bounds=(-5e-9, 5e-9)))
def _hull_compressibility(t: EffectTargets, epsilon_per_pa):
    """Displaced volume V0·(1 − ε·p): the pressure hull shrinks with depth (Nakamura 2013 §I, 'large')."""
    t.params[dyn.Param.EPS] = epsilon_per_pa


@effect("thermal_expansion", "dynamic", {"alpha_per_k": 8.0e-5},
        alpha_per_k=EffectParam(scale=2e-5, bounds=(-1e-3, 1e-3)),
        t_ref_c=EffectParam(scale=5.0, bounds=(-5.0, 40.0), prior="temperature_c", reference=True))
def _thermal_expansion(t: EffectTargets, alpha_per_k, t_ref_c):
    """Displaced volume V0·(1 + α·(T − T_ref)) with the in-situ temperature T (volumetric expansion)."""
    t.params[dyn.Param.ALPHA_T] = alpha_per_k
    t.params[dyn.Param.T_REF] = t_ref_c


@effect("ocean_current", "analytic", {"speed_mps": 0.08},
        east_mps=EffectParam(scale=0.05, bounds=(-2.0, 2.0)),
        north_mps=EffectParam(scale=0.05, bounds=(-2.0, 2.0)),
        shear_east_per_m=EffectParam(0.0), shear_north_per_m=EffectParam(0.0))
def _ocean_current(t: EffectTargets, east_mps, north_mps, shear_east_per_m, shear_north_per_m):
    """Current over ground c(z) = c0 + s·z (z depth); forces act on the water-relative velocity
    (Nakamura 2013 Eqs. 11-12)."""
    t.params[dyn.Param.CUR_E] = east_mps
    t.params[dyn.Param.CUR_N] = north_mps
    t.params[dyn.Param.SHEAR_E] = shear_east_per_m
    t.params[dyn.Param.SHEAR_N] = shear_north_per_m


@effect("cg_lateral_offset", "dynamic", {"y_mm": 0.5}, y_mm=EffectParam(scale=1.0, bounds=(-50.0, 50.0)))
def _cg_lateral_offset(t: EffectTargets, y_mm):
    """Fixed lateral CG offset y: gravity moment m·g·y·cosθ·cosφ gives a roll bias (Zhou 2012: 2-5° seen)."""
    t.params[dyn.Param.FM_Y] += t.params[dyn.Param.MASS] * y_mm * 1e-3


@effect("battery_position_bias", "dynamic", {"mm": 0.5}, mm=EffectParam(scale=1.0, bounds=(-50.0, 50.0)))
def _battery_position_bias(t: EffectTargets, mm):
    """True battery position = reported + bias (mis-calibrated position sensor)."""
    t.offsets["battery_mm"] += mm


@effect("pump_volume_bias", "dynamic", {"cc": 5.0}, cc=EffectParam(scale=10.0, bounds=(-500.0, 500.0)))
def _pump_volume_bias(t: EffectTargets, cc):
    """True displacement = reported + bias (mis-calibrated piston/bladder volume)."""
    t.offsets["pump_cc"] += cc


@effect("drag_growth", "dynamic", {"cd0_fraction_per_day": 1.0}, positive=True,
        cd0_fraction_per_day=EffectParam(scale=0.2, bounds=(-0.9, 50.0)))
def _drag_growth(t: EffectTargets, cd0_fraction_per_day):
    """Parasitic drag K_D0·(1 + f·t): linear growth with deployment time (biofouling)."""
    t.params[dyn.Param.DRAG_GROWTH] = cd0_fraction_per_day / 86400.0


@effect("net_mass_error", "dynamic", {"g": 10.0}, g=EffectParam(scale=10.0, bounds=(-2000.0, 2000.0)))
def _net_mass_error(t: EffectTargets, g):
    """Mis-ballasting: true mass = nominal + g grams, at the centre of buoyancy."""
    t.params[dyn.Param.MASS] += g * 1e-3


@effect("pressure_sensor_offset", "analytic", {"m": 0.15}, m=EffectParam(scale=0.1, bounds=(-20.0, 20.0)))
def _pressure_sensor_offset(t: EffectTargets, m):
    """Depth reading = true depth + offset (pressure transducer zero error)."""
    t.depth_offset_m += m


@effect("pitch_sensor_bias", "analytic", {"deg": 0.5}, deg=EffectParam(scale=0.5, bounds=(-20.0, 20.0)))
def _pitch_sensor_bias(t: EffectTargets, deg):
    """Pitch reading = true pitch + bias (attitude sensor mounting error)."""
    t.pitch_bias_rad += math.radians(deg)


@effect("compass_bias", "analytic", {"deg": 15.0}, deg=EffectParam(scale=2.0, bounds=(-45.0, 45.0)))
def _compass_bias(t: EffectTargets, deg):
    """Heading reading = true heading + bias (uncompensated magnetic deviation)."""
    t.heading_bias_rad += math.radians(deg)


@effect("wingtip_missed_steps", "dynamic", {"fraction": 0.1}, discrete=True, positive=True,
        fraction=EffectParam(scale=0.1, bounds=(0.0, 0.95), prior=0.05, valid=(0.0, 1.0)))
def _wingtip_missed_steps(t: EffectTargets, fraction):
    """A fraction of stepper steps is lost; open-loop step counting does not see it (Zhou 2012 DWM)."""
    t.wingtip_missed_step_fraction = fraction


def parse_effects(section: Section) -> dict[str, dict[str, float]]:
    """Validate an `effects:` mapping: known names, known parameter names, finite numbers in range."""
    out = {}
    for name in section.data:
        if name not in REGISTRY:
            raise section.error(str(name), f"is not a known effect (known: {', '.join(sorted(REGISTRY))})")
        spec = REGISTRY[name]
        sub = section.section(name)
        sub.unknown_keys(set(spec.params))
        values = {}
        for pname, param in spec.params.items():
            value = sub.number(pname, None if param.default is REQUIRED else param.default)
            lo, hi = param.valid
            if not lo <= value < hi:
                raise sub.error(pname, f"must be in [{lo}, {hi}), got {value}")
            values[pname] = value
        out[name] = values
    return out


def apply_effects(effects: dict[str, dict[str, float]], targets: EffectTargets) -> EffectTargets:
    for name, values in effects.items():
        REGISTRY[name].apply(targets, **values)
    return targets


def resolve_effects(vehicle, effects: dict | None = None, calibration: dict | None = None) -> EffectTargets:
    """The vehicle's kernel parameters with its own effects, then `calibration` (engine.priors: name ->
    value) and then `effects` on top; an effect in `effects` replaces the vehicle's own of that name."""
    t = EffectTargets(vehicle.param_vector())
    extra = effects or {}
    apply_effects({k: v for k, v in vehicle.effects.items() if k not in extra}, t)
    if calibration:
        apply_calibration(vehicle, calibration, t)
    return apply_effects(extra, t)


__all__ = ["REGISTRY", "EffectParam", "EffectTargets", "parse_effects", "apply_effects", "resolve_effects",
           "ConfigError"]
