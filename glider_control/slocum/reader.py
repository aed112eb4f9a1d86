"""Reader of Slocum mission files: a `.mi` file (missions/) and the `.ma` files it loads (mafiles/).

Format (Teledyne Webb Research, Slocum Glider Operators Manual, "Mission files" and "mafiles"):
  sensor: NAME(UNIT) VALUE                    sets a glider variable for the mission
  behavior: NAME                              opens a behaviour; its arguments follow
      b_arg: NAME(UNIT) VALUE                 one argument, unit in brackets
      b_arg: args_from_file(enum) N           loads mafiles/<first 6 letters of NAME>NN.ma
A `.ma` file: `behavior_name=NAME`, then `<start:b_arg>` ... `<end:b_arg>` and, for goto_list,
`<start:waypoints>` ... `<end:waypoints>` with one `LON LAT` pair a line in DDMM.mmm (degrees*100 + minutes).
`#` starts a comment anywhere. Anything the emulation cannot fly is refused with a MissionError that names
the file, the line and the field: nothing is skipped silently.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

ARG_RE = re.compile(r"^b_arg:\s*([A-Za-z_]\w*)\s*\(([^()]*)\)\s+(\S+)$")
SENSOR_RE = re.compile(r"^sensor:\s*([A-Za-z_]\w*)\s*\(([^()]*)\)\s+(\S+)$")

# start_when / stop_when enums (Slocum Operators Manual, "Common behaviour arguments"; glidersim behaviors.py)
IMMEDIATELY, STACK_IDLE, PITCH_IDLE, HEADING_IDLE, BPUMP_IDLE, NEVER, WHEN_SECS, WHEN_WPT_DIST = range(8)
EVERY_SECS, NOCOMM_SECS, UTC_TIME = 9, 12, 13
START_WHEN = {IMMEDIATELY: "immediately", STACK_IDLE: "stack idle", PITCH_IDLE: "pitch idle",
              WHEN_SECS: "when_secs", WHEN_WPT_DIST: "when_wpt_dist", EVERY_SECS: "every when_secs",
              NOCOMM_SECS: "no comms for when_secs", UTC_TIME: "at a UTC time"}

# every argument each behaviour accepts; the enum arguments list the values the emulation implements
# (None: any value; the argument only switches a science sensor or logging, which is not emulated)
_WHEN = {"start_when": tuple(START_WHEN), "when_secs": None, "when_wpt_dist": None,
         "when_utc_min": None, "when_utc_hour": None, "when_utc_day": None, "when_utc_month": None}
_CLIMB = {"c_use_bpump": (2,), "c_bpump_value": None, "c_use_pitch": (1, 2, 3), "c_pitch_value": None}
_DIVE = {"d_use_bpump": (2,), "d_bpump_value": None, "d_use_pitch": (1, 2, 3), "d_pitch_value": None}
_UPDOWN = {"target_depth": None, "target_altitude": None, "use_bpump": (2,), "bpump_value": None,
           "use_pitch": (1, 2, 3), "pitch_value": None, "stop_when_hover_for": None,
           "stop_when_stalled_for": None, "start_when": tuple(START_WHEN), "when_secs": None,
           "when_wpt_dist": None}
BEHAVIORS: dict[str, dict] = {
    "abend": {"overtime": None, "samedepth_for": None, "samedepth_for_sample_time": None,
              "max_wpt_distance": None, "stalled_for": None, "remaining_charge_min": None, "overdepth": None},
    "surface": {**_WHEN, **_CLIMB, "end_action": (0, 1, 2), "gps_wait_time": None,
                "keystroke_wait_time": None, "strobe_on": None, "end_wpt_dist": None},
    "goto_list": {"start_when": tuple(START_WHEN), "when_secs": None, "when_wpt_dist": None,
                  "list_stop_when": (NEVER, WHEN_WPT_DIST), "list_when_wpt_dist": None,
                  "initial_wpt": None, "num_waypoints": None, "num_legs_to_run": None},
    "yo": {"start_when": tuple(START_WHEN), "when_secs": None, "when_wpt_dist": None,
           "num_half_cycles_to_do": None, "end_action": (0, 2), **_DIVE, **_CLIMB,
           **{p + k: None for p in ("d_", "c_") for k in ("target_depth", "target_altitude",
                                                          "stop_when_hover_for", "stop_when_stalled_for")}},
    "dive_to": dict(_UPDOWN), "climb_to": dict(_UPDOWN),
    "prepare_to_dive": {"start_when": (IMMEDIATELY, STACK_IDLE), "wait_time": None},
    "sample": {"sensor_type": None, "state_to_sample": None, "sample_time_after_state_change": None,
               "intersample_time": None, "min_depth": None, "max_depth": None, "start_when": None},
    "sensors_in": None,              # any c_<sensor>_on / _time argument: sampling intervals, power only
    "set_heading": {"use_heading": (1, 4), "heading_value": None, "start_when": tuple(START_WHEN),
                    "stop_when": (NEVER,), "when_secs": None, "when_wpt_dist": None},
}


class MissionError(ValueError):
    """A mission file the emulation refuses: `file:line: field: problem`."""

    def __init__(self, path, line: int, field_name: str, problem: str):
        self.path, self.line, self.field = str(path), line, field_name
        super().__init__(f"{path}:{line}: {field_name}: {problem}")


@dataclass
class Arg:
    name: str
    unit: str
    value: float
    path: str
    line: int


@dataclass
class Behavior:
    """One behaviour block: its arguments (the .mi ones, then those of its .ma file) and waypoints as
    (lat, lon) decimal degrees."""
    name: str
    path: str
    line: int
    args: dict[str, Arg] = field(default_factory=dict)
    waypoints: list[tuple[float, float]] = field(default_factory=list)

    def get(self, name: str, default: float) -> float:
        return self.args[name].value if name in self.args else default


@dataclass
class Mission:
    path: str
    sensors: dict[str, Arg]
    behaviors: list[Behavior]


def ddmm_to_deg(v: float) -> float:
    """Slocum/NMEA DDMM.mmm (degrees*100 + minutes) -> decimal degrees."""
    a = abs(v)
    return math.copysign(math.floor(a / 100.0) + (a % 100.0) / 60.0, v)


def deg_to_ddmm(v: float) -> float:
    """Decimal degrees -> Slocum/NMEA DDMM.mmm."""
    a = abs(v)
    d = math.floor(a)
    return math.copysign(100.0 * d + (a - d) * 60.0, v)


def _strip(raw: str) -> str:
    return raw.split("#", 1)[0].strip()


def _number(text: str, path, line: int, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MissionError(path, line, name, f"value {text!r} is not a number") from None
    if not math.isfinite(value):
        raise MissionError(path, line, name, f"value {text!r} is not finite")
    return value


def _arg(text: str, path, line: int, regex=ARG_RE) -> Arg:
    m = regex.match(text)
    if m is None:
        word = text.split(":", 1)[0]
        raise MissionError(path, line, word, f"malformed line {text!r} (expected `{word}: name(unit) value`)")
    name, unit, value = m.groups()
    return Arg(name, unit.strip(), _number(value, path, line, name), str(path), line)


def _waypoint(text: str, path, line: int) -> tuple[float, float]:
    parts = text.split()
    if len(parts) != 2:
        raise MissionError(path, line, "waypoint", f"expected `LON LAT` in DDMM.mmm, got {text!r}")
    lon, lat = (_number(p, path, line, "waypoint") for p in parts)
    for name, v, limit in (("longitude", lon, 180.0), ("latitude", lat, 90.0)):
        if abs(v) % 100.0 >= 60.0 or abs(ddmm_to_deg(v)) > limit:
            raise MissionError(path, line, f"waypoint {name}", f"{v} is not a DDMM.mmm {name}")
    return ddmm_to_deg(lat), ddmm_to_deg(lon)


def _check_args(b: Behavior) -> None:
    known = BEHAVIORS[b.name]
    for a in b.args.values():
        if known is None:
            if not re.fullmatch(r"[cu]_\w+_(on|time)", a.name):
                raise MissionError(a.path, a.line, a.name,
                                   f"not a {b.name} argument (c_/u_<sensor>_on|_time)")
            continue
        if a.name not in known:
            raise MissionError(a.path, a.line, a.name, f"not a {b.name} argument the emulation knows")
        allowed = known[a.name]
        if allowed is not None and a.value not in allowed:
            raise MissionError(a.path, a.line, a.name, f"{b.name} value {a.value:g} is not implemented "
                               f"(implemented: {', '.join(str(v) for v in allowed)})")
    if b.name == "goto_list":
        n = int(b.get("num_waypoints", len(b.waypoints)))
        if n != len(b.waypoints) or n == 0:
            where = b.args.get("num_waypoints")
            raise MissionError(where.path if where else b.path, where.line if where else b.line,
                               "num_waypoints", f"says {n}, the waypoints section has {len(b.waypoints)}")
        first = int(b.get("initial_wpt", -1))
        if not (-2 <= first < n):
            a = b.args["initial_wpt"]
            raise MissionError(a.path, a.line, "initial_wpt",
                               f"{first} is not -2, -1 or a waypoint index < {n}")


def read_mafile(b: Behavior, path: Path, number: int, line: int, mi_path) -> None:
    """Add the arguments and waypoints of `path` (the .ma file of behaviour `b`) to b; its arguments
    replace those of the .mi file."""
    if not path.is_file():
        raise MissionError(mi_path, line, "args_from_file", f"{path} does not exist")
    section = None
    name_seen = False
    for lineno, raw in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        text = _strip(raw)
        if not text:
            continue
        low = text.lower()
        if low.startswith("behavior_name"):
            name = text.split("=", 1)[-1].strip().lower()
            if name != b.name:
                raise MissionError(path, lineno, "behavior_name",
                                   f"{name!r} in the file of a {b.name} behaviour")
            name_seen = True
        elif low in ("<start:b_arg>", "<start:waypoints>"):
            section = low[7:-1]
        elif low in ("<end:b_arg>", "<end:waypoints>"):
            section = None
        elif section == "waypoints":
            b.waypoints.append(_waypoint(text, path, lineno))
        elif low.startswith("b_arg"):
            a = _arg(text, path, lineno)
            b.args[a.name] = a
        else:
            raise MissionError(path, lineno, "line", f"not a b_arg, waypoint or section marker: {text!r}")
    if not name_seen:
        raise MissionError(path, 1, "behavior_name", "missing")


def read_mission(path: str | Path, mafiles: str | Path | None = None) -> Mission:
    """Parse a .mi file; its args_from_file N loads `mafiles/<prefix>NN.ma` (default: ../mafiles beside
    the missions/ folder, else mafiles/ beside the .mi file)."""
    path = Path(path)
    if not path.is_file():
        raise MissionError(path, 0, "<file>", "does not exist")
    if mafiles is None:
        mafiles = path.parent.parent / "mafiles"
        if not mafiles.is_dir():
            mafiles = path.parent / "mafiles"
    mafiles = Path(mafiles)
    sensors: dict[str, Arg] = {}
    behaviors: list[Behavior] = []
    for lineno, raw in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        text = _strip(raw)
        if not text:
            continue
        if text.startswith("sensor:"):
            a = _arg(text, path, lineno, SENSOR_RE)
            sensors[a.name] = a
        elif text.startswith("behavior:"):
            name = text.split(":", 1)[1].strip().lower()
            if name not in BEHAVIORS:
                raise MissionError(path, lineno, "behavior", f"{name!r} is not a behaviour the emulation "
                                   f"implements ({', '.join(BEHAVIORS)})")
            behaviors.append(Behavior(name, str(path), lineno))
        elif text.startswith("b_arg"):
            if not behaviors:
                raise MissionError(path, lineno, "b_arg", "before any behavior: line")
            a = _arg(text, path, lineno)
            b = behaviors[-1]
            if a.name == "args_from_file":
                if a.value >= 0:
                    n = int(a.value)
                    if n != a.value:
                        raise MissionError(path, lineno, "args_from_file", f"{a.value} is not an integer")
                    read_mafile(b, mafiles / f"{b.name[:6]}{n:02d}.ma", n, lineno, path)
            elif a.name not in b.args:          # a .ma file already read wins over later .mi lines
                b.args[a.name] = a
        else:
            raise MissionError(path, lineno, "line", f"not a sensor:, behavior: or b_arg: line: {text!r}")
    if not behaviors:
        raise MissionError(path, 0, "behavior", "the mission has no behaviours")
    for b in behaviors:
        _check_args(b)
    return Mission(str(path), sensors, behaviors)
