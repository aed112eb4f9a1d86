"""Vehicle description: YAML -> validated parameters -> the dynamics kernel's parameter vector."""
from __future__ import annotations

import copy
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from glider_sim.config import ConfigError, Section, load_yaml
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.actuators import parse_actuators
from glider_sim.engine.effects import parse_effects
from glider_sim.engine.priors import parse_priors

HYDRO_KEYS = ("K_D0", "K_D", "K_beta", "K_L0", "K_L", "K_MR", "K_q1", "K_M0", "K_M", "K_q2", "K_MY", "K_q3")
TOP_KEYS = {"name", "description", "reference_density_kgm3", "neutral_volume_m3", "max_depth_m", "hull",
            "masses", "added_mass", "hydrodynamics", "pump_position_m", "wingtips", "rudder",
            "antenna_position_m", "seabed_contact", "surface", "actuators", "effects", "sensors", "priors",
            "logging", "deployment"}   # deployment: the trim and calibration `glider-sim gap` wrote
LOGGED_COLUMNS = ("depth_m", "pitch_deg", "roll_deg", "heading_deg", "pump_cc", "battery_mm", "wingtip_deg",
                  "roll_mass_mm", "rudder_deg", "altitude_m")   # columns a `logging:` entry may map


@dataclass
class PointMass:
    name: str
    mass_kg: float
    position_m: np.ndarray


@dataclass
class Vehicle:
    """A parsed vehicle. `raw` keeps the YAML mapping so that tools can write an updated copy."""
    name: str
    source: str
    raw: dict
    reference_density: float
    max_depth_m: float
    length_m: float
    diameter_m: float
    hull: PointMass
    hull_inertia: np.ndarray
    fixed: list[PointMass]
    battery: PointMass
    roll_mass: PointMass | None
    added_mass: np.ndarray                 # surge, sway, heave [kg]
    added_inertia: np.ndarray              # roll, pitch, yaw [kg m^2]
    hydro: dict[str, float]
    pump_position: np.ndarray
    antenna_position: np.ndarray
    neutral_volume_m3: float
    wingtip: dict = field(default_factory=dict)
    rudder: dict = field(default_factory=dict)         # geometry of the rudder (kernel terms), if any
    contact: dict = field(default_factory=dict)
    surface: dict = field(default_factory=dict)
    actuators: dict = field(default_factory=dict)      # name -> settings (engine.actuators), checked
    effects: dict = field(default_factory=dict)        # name -> parameters (engine.effects), checked
    priors: dict = field(default_factory=dict)         # name -> glider_sim.engine.priors.Prior
    logging: dict = field(default_factory=dict)        # column -> (channel, scale, offset), see _logging

    @property
    def total_mass(self) -> float:
        return (self.hull.mass_kg + sum(m.mass_kg for m in self.fixed) + self.battery.mass_kg
                + (self.roll_mass.mass_kg if self.roll_mass else 0.0))

    def battery_mm_for_cg_shift(self, cg_shift_mm: float) -> float:
        """Battery offset that moves the whole-vehicle CG by cg_shift_mm (m_total·Δx_G = m_p·Δx_p)."""
        return cg_shift_mm * self.total_mass / self.battery.mass_kg

    def sensors_section(self) -> Section:
        return Section(self.raw.get("sensors"), self.source, "sensors")

    def with_effects(self, effects: dict) -> "Vehicle":
        """A copy whose YAML `effects:` mapping is replaced."""
        raw = copy.deepcopy(self.raw)
        raw["effects"] = copy.deepcopy(effects)
        return parse_vehicle(raw, self.source)

    def param_vector(self, g: float = 9.81) -> np.ndarray:
        """Kernel parameters with every effect off (glider_sim.engine.effects switches them on)."""
        P = np.zeros(dyn.NPARAM)
        P[dyn.Param.G] = g
        P[dyn.Param.MASS] = self.total_mass
        fixed_moment = self.hull.mass_kg * self.hull.position_m
        J = np.diag(self.hull_inertia) + np.diag(self.added_inertia)
        for pm in [self.hull] + self.fixed:
            r = pm.position_m
            J += pm.mass_kg * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
            if pm is not self.hull:
                fixed_moment = fixed_moment + pm.mass_kg * r
        P[dyn.Param.FM_X:dyn.Param.FM_Z + 1] = fixed_moment
        P[dyn.Param.J_XX:dyn.Param.J_ZZ + 1] = J.ravel()
        P[dyn.Param.MF1:dyn.Param.MF3 + 1] = self.added_mass
        P[dyn.Param.MP] = self.battery.mass_kg
        P[dyn.Param.RP_X:dyn.Param.RP_Z + 1] = self.battery.position_m
        if self.roll_mass is not None:
            P[dyn.Param.MT] = self.roll_mass.mass_kg
            P[dyn.Param.RT_X:dyn.Param.RT_Z + 1] = self.roll_mass.position_m
        P[dyn.Param.V0] = self.neutral_volume_m3
        P[dyn.Param.T_REF] = 10.0
        P[dyn.Param.RPUMP_X:dyn.Param.RPUMP_Z + 1] = self.pump_position
        for key, value in self.hydro.items():
            P[dyn.HYDRO_INDEX[key]] = value
        if self.wingtip:
            a0 = self.wingtip["lift_slope_2d_per_rad"]
            ar = self.wingtip["aspect_ratio"]
            P[dyn.Param.TIP_AREA] = self.wingtip["area_m2"]
            P[dyn.Param.TIP_ARM] = self.wingtip["arm_m"]
            P[dyn.Param.TIP_SLOPE] = a0 / (1.0 + a0 / (math.pi * ar))   # finite span (Prandtl lifting line)
            P[dyn.Param.TIP_AR] = ar
            P[dyn.Param.TIP_STALL] = math.radians(self.wingtip["stall_deg"])
        if self.rudder:
            P[dyn.Param.RUD_AREA] = self.rudder["area_m2"]
            P[dyn.Param.RUD_SLOPE] = self.rudder["lift_slope_per_rad"]
            P[dyn.Param.RUD_AR] = self.rudder["aspect_ratio"]
            P[dyn.Param.RUD_X], _, P[dyn.Param.RUD_Z] = self.rudder["position_m"]
            P[dyn.Param.RUD_STALL] = math.radians(self.rudder["stall_deg"])
        P[dyn.Param.HULL_L] = self.length_m
        P[dyn.Param.HULL_D] = self.diameter_m
        P[dyn.Param.SURF_HEAVE_DAMP] = self.surface["heave_damping_ns_per_m"]
        P[dyn.Param.SURF_ROT_DAMP] = self.surface["roll_pitch_damping_nms"]
        P[dyn.Param.REST_CLEAR] = self.contact["rest_clearance_m"]
        P[dyn.Param.MU_S] = self.contact["static_friction"]
        P[dyn.Param.MU_K] = self.contact["kinetic_friction"]
        return P


def _point_mass(sec: Section, name: str, position_key: str = "position_m") -> PointMass:
    sec.unknown_keys({"mass_kg", position_key, "inertia_kgm2", "name", "note"})
    return PointMass(sec.string("name", name), sec.number("mass_kg", positive=True),
                     np.array(sec.vector(position_key, 3)))


def parse_vehicle(data: dict, source: str | Path) -> Vehicle:
    """Validate a vehicle mapping; every problem raises ConfigError naming the file and field."""
    root = Section(data, source)
    root.unknown_keys(TOP_KEYS)
    hull_geom = root.section("hull")
    hull_geom.unknown_keys({"length_m", "diameter_m"})
    masses = root.section("masses")
    masses.unknown_keys({"hull", "fixed", "battery", "roll_mass"})
    hull_sec = masses.section("hull")
    hull = _point_mass(hull_sec, "hull")
    fixed_list = masses.data.get("fixed", [])
    if not isinstance(fixed_list, list):
        raise masses.error("fixed", "must be a list of point masses")
    fixed = [_point_mass(Section(item, source, f"masses.fixed[{i}]"), f"fixed{i}")
             for i, item in enumerate(fixed_list)]
    battery = _point_mass(masses.section("battery"), "battery", "neutral_position_m")
    roll_mass = (_point_mass(masses.section("roll_mass"), "roll_mass", "neutral_position_m")
                 if masses.has("roll_mass") else None)
    added = root.section("added_mass")
    added.unknown_keys({"surge_kg", "sway_kg", "heave_kg", "roll_kgm2", "pitch_kgm2", "yaw_kgm2"})
    hydro_sec = root.section("hydrodynamics")
    hydro_sec.unknown_keys(set(dyn.HYDRO_INDEX))
    hydro = {k: hydro_sec.number(k) for k in HYDRO_KEYS}
    for k in ("K_pp", "K_qq", "K_rr"):
        hydro[k] = hydro_sec.number(k, 0.0, min=0.0)
    if hydro["K_D0"] <= 0:
        raise hydro_sec.error("K_D0", "parasitic drag must be > 0")
    rho_ref = root.number("reference_density_kgm3", min=900.0, max=1100.0)
    length = hull_geom.number("length_m", positive=True)
    diameter = hull_geom.number("diameter_m", positive=True)
    wingtip = {}
    if root.has("wingtips"):
        ws = root.section("wingtips")
        ws.unknown_keys({"area_m2", "arm_m", "lift_slope_2d_per_rad", "aspect_ratio", "stall_deg"})
        wingtip = {"area_m2": ws.number("area_m2", positive=True), "arm_m": ws.number("arm_m", positive=True),
                   "lift_slope_2d_per_rad": ws.number("lift_slope_2d_per_rad", positive=True),
                   "aspect_ratio": ws.number("aspect_ratio", positive=True),
                   "stall_deg": ws.number("stall_deg", 12.0, positive=True)}
    rudder = _rudder(root.section("rudder")) if root.has("rudder") else {}
    cs = root.section("seabed_contact", required=False)
    cs.unknown_keys({"rest_clearance_m", "static_friction", "kinetic_friction"})
    contact = {"rest_clearance_m": cs.number("rest_clearance_m", 0.5 * diameter, positive=True),
               "static_friction": cs.number("static_friction", 0.5, min=0.0),
               "kinetic_friction": cs.number("kinetic_friction", 0.4, min=0.0)}
    ss = root.section("surface", required=False)
    ss.unknown_keys({"heave_damping_ns_per_m", "roll_pitch_damping_nms"})
    surface = {"heave_damping_ns_per_m": ss.number("heave_damping_ns_per_m", 500.0, min=0.0),
               "roll_pitch_damping_nms": ss.number("roll_pitch_damping_nms", 20.0, min=0.0)}
    vehicle = Vehicle(
        name=root.string("name"), source=str(source), raw=data, reference_density=rho_ref,
        max_depth_m=root.number("max_depth_m", positive=True), length_m=length, diameter_m=diameter,
        hull=hull, hull_inertia=np.array(hull_sec.vector("inertia_kgm2", 3)), fixed=fixed,
        battery=battery, roll_mass=roll_mass,
        added_mass=np.array([added.number("surge_kg", min=0.0), added.number("sway_kg", min=0.0),
                             added.number("heave_kg", min=0.0)]),
        added_inertia=np.array([added.number("roll_kgm2", min=0.0), added.number("pitch_kgm2", min=0.0),
                                added.number("yaw_kgm2", min=0.0)]),
        hydro=hydro, pump_position=np.array(root.vector("pump_position_m", 3)),
        antenna_position=np.array(root.vector("antenna_position_m", 3)),
        neutral_volume_m3=0.0, wingtip=wingtip, rudder=rudder, contact=contact, surface=surface)
    vehicle.neutral_volume_m3 = root.number("neutral_volume_m3", vehicle.total_mass / rho_ref, positive=True)
    # parse the sub-configs now so that a bad field fails at load time, naming the file
    vehicle.actuators = parse_actuators(Section(data.get("actuators"), source, "actuators"))
    vehicle.effects = parse_effects(Section(data.get("effects"), source, "effects"))
    vehicle.priors = parse_priors(root.section("priors", required=False), vehicle)
    root.section("deployment", required=False)               # a mapping, kept in raw, not used by the model
    vehicle.logging = _logging(root.section("logging", required=False))
    return vehicle


def _rudder(sec: Section) -> dict:
    """The rudder's geometry: area, effective aspect ratio, lift slope (default 2πA/(2 + √(A² + 4)), the
    lifting-line slope of an unswept wing, Merckelbach et al. 2019's a_w with Λ = 0), centre of pressure
    and stall angle."""
    sec.unknown_keys({"area_m2", "aspect_ratio", "lift_slope_per_rad", "position_m", "stall_deg"})
    ar = sec.number("aspect_ratio", positive=True)
    slope = 2.0 * math.pi * ar / (2.0 + math.sqrt(ar * ar + 4.0))
    position = sec.vector("position_m", 3)
    if position[1] != 0.0:
        raise sec.error("position_m", "the rudder sits in the plane of symmetry (y = 0)")
    return {"area_m2": sec.number("area_m2", positive=True), "aspect_ratio": ar,
            "lift_slope_per_rad": sec.number("lift_slope_per_rad", slope, positive=True),
            "position_m": tuple(position),
            "stall_deg": sec.number("stall_deg", 20.0, positive=True, max=90.0)}


def _logging(sec: Section) -> dict:
    """`logging: {column: {channel, scale, offset}}`: how a logger's channels map onto measured-data
    columns, column = scale·(channel − offset) (e.g. Slocum m_battpos in inches about its neutral)."""
    sec.unknown_keys(set(LOGGED_COLUMNS))
    out = {}
    for column in sec.data:
        sub = sec.section(column)
        sub.unknown_keys({"channel", "scale", "offset", "note"})
        out[column] = (sub.string("channel"), sub.number("scale", 1.0), sub.number("offset", 0.0))
    return out


def load_vehicle(path: str | Path) -> Vehicle:
    return parse_vehicle(load_yaml(path), path)


CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"


def config_path(relative: str) -> Path:
    """A shipped config file: from the source tree, else from the installed share/glider_sim."""
    candidate = CONFIG_DIR / relative
    if candidate.exists():
        return candidate
    shared = Path(sys.prefix) / "share" / "glider_sim" / "config" / relative
    if shared.exists():
        return shared
    raise ConfigError(relative, "<file>", "no such shipped config file")
