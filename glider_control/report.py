"""Mission summary and plots, from an engine run or from a recorded mission bag.

The summary lists the states with their times, the energy per phase and each surfacing's GPS fix
against the watch circle. Plots: the depth-time profile coloured by state, and a plan view of the
track with the watch circle and the GPS fixes. Bags are read with mcap-ros2-support's pure-Python
decoder, so no ROS installation is needed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from glider_control.config import MissionConfig
from glider_sim.engine.frames import local_from_latlon

STATE_COLOURS = {"PRE_DIVE": "tab:gray", "DIVE": "tab:blue", "BRAKE": "tab:purple", "SLEEP": "tab:brown",
                 "ASCEND": "tab:green", "SURFACE": "tab:orange", "COMPLETE": "black",
                 "EMERGENCY_ASCENT": "tab:red", "IDLE": "tab:gray"}


@dataclass
class MissionTrack:
    transitions: list[tuple[float, str]]            # (t, state, with ': reason' for an emergency)
    t: list[float]
    depth_m: list[float]
    north_m: list[float]                             # about the watch-circle centre
    east_m: list[float]
    fixes: list[tuple[float, float, float]]          # (t, north, east) about the watch-circle centre
    energy_wh: dict[str, float] = field(default_factory=dict)
    reason: str = ""


def state_at(track: MissionTrack, t: float) -> str:
    state = track.transitions[0][1] if track.transitions else "IDLE"
    for t0, s in track.transitions:
        if t0 > t:
            break
        state = s
    return state.split(":")[0]


def from_runner(runner) -> MissionTrack:
    """The track of an engine run (glider_control.runner.MissionRunner)."""
    ctl, env, cfg = runner.controller, runner.sim.env, runner.controller.cfg
    cn, ce = _centre(env, cfg)
    rows = runner.rows
    return MissionTrack(
        transitions=[(e["t"], e["state"] + (f": {e['note']}" if e["state"] == "EMERGENCY_ASCENT" else ""))
                     for e in ctl.events if e["transition"]],
        t=[r["time_s"] for r in rows], depth_m=[r["depth_m"] for r in rows],
        north_m=[r["north_m"] - cn for r in rows], east_m=[r["east_m"] - ce for r in rows],
        fixes=list(ctl.fixes), energy_wh={k: v / 3600.0 for k, v in ctl.energy_j.items()}, reason=ctl.reason)


def _centre(env, cfg: MissionConfig) -> tuple[float, float]:
    """The watch-circle centre in the simulation's map frame."""
    return env.to_local(cfg.circle_lat_deg, cfg.circle_lon_deg)


def from_bag(bag: str | Path, cfg: MissionConfig, env) -> MissionTrack:
    """The track recorded in a mission bag: /glider/mission/state, /glider/mission/diagnostics,
    /glider/odom (map ENU) and /glider/gps/fix."""
    path = Path(bag)
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    cn, ce = _centre(env, cfg)
    track = MissionTrack([], [], [], [], [], [])
    topics = ["/glider/mission/state", "/glider/mission/diagnostics", "/glider/odom", "/glider/gps/fix"]
    for file in files:
        with open(file, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages(topics=topics):
                t = message.log_time / 1e9
                if channel.topic == "/glider/mission/state":
                    track.transitions.append((t, msg.data))
                elif channel.topic == "/glider/mission/diagnostics":
                    values = {kv.key: kv.value for s in msg.status for kv in s.values}
                    track.energy_wh = {k[len("energy_"):-len("_wh")]: float(v) for k, v in values.items()
                                       if k.startswith("energy_") and k.endswith("_wh")}
                    track.reason = values.get("reason", "")
                elif channel.topic == "/glider/odom":
                    p = msg.pose.pose.position
                    track.t.append(t)
                    track.depth_m.append(-p.z)
                    track.north_m.append(p.y - cn)
                    track.east_m.append(p.x - ce)
                else:
                    track.fixes.append((t, *local_from_latlon(msg.latitude, msg.longitude,
                                                              cfg.circle_lat_deg, cfg.circle_lon_deg)))
    return track


def surfacings(track: MissionTrack, radius_m: float) -> list[dict]:
    """The first GPS fix after each arrival at the surface (the launch fix included)."""
    arrivals = [t for t,
                s in track.transitions if s.split(":")[0] in ("PRE_DIVE", "SURFACE", "EMERGENCY_ASCENT")]
    out = []
    for i, t0 in enumerate(arrivals):
        t1 = arrivals[i + 1] if i + 1 < len(arrivals) else math.inf
        fix = next((f for f in track.fixes if t0 <= f[0] < t1), None)
        if fix is not None:
            d = math.hypot(fix[1], fix[2])
            out.append({"t": fix[0], "north_m": fix[1], "east_m": fix[2], "distance_m": d,
                        "inside": d <= radius_m})
    return out


def summary(track: MissionTrack, cfg: MissionConfig) -> str:
    lines = [f"{'t [h]':>7}  state", *(f"{t / 3600:7.2f}  {s}" for t, s in track.transitions)]
    total = sum(track.energy_wh.values())
    lines.append("energy per phase [Wh]: " + ", ".join(f"{k} {v:.2f}" for k, v in track.energy_wh.items())
                 + f"; total {total:.1f}")
    lines.append(f"surfacings against the {cfg.circle_radius_m:.0f} m watch circle "
                 f"({cfg.circle_lat_deg:.4f}, {cfg.circle_lon_deg:.4f}):")
    for s in surfacings(track, cfg.circle_radius_m):
        lines.append(f"  t {s['t'] / 3600:6.2f} h  north {s['north_m']:7.0f} m  east {s['east_m']:7.0f} m  "
                     f"{s['distance_m']:6.0f} m from centre  {'inside' if s['inside'] else 'OUTSIDE'}")
    if track.reason:
        lines.append(f"ended by: {track.reason}")
    return "\n".join(lines)


def plot(track: MissionTrack, cfg: MissionConfig, out_dir: str | Path) -> list[Path]:
    """depth_profile.png (coloured by state) and plan_view.png (track, watch circle, GPS fixes)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    states = [state_at(track, t) for t in track.t]
    fig, ax = plt.subplots(figsize=(10, 4))
    for name in dict.fromkeys(states):
        ts = [t / 3600 if s == name else math.nan for t, s in zip(track.t, states)]
        ax.plot(ts, track.depth_m, ".", ms=1.5, color=STATE_COLOURS.get(name, "k"), label=name)
    ax.invert_yaxis()
    ax.set(xlabel="time [h]", ylabel="depth [m]", title="Depth profile by mission state")
    ax.legend(markerscale=6, fontsize=8, loc="lower right")
    depth_png = out_dir / "depth_profile.png"
    fig.savefig(depth_png, dpi=120, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(track.east_m, track.north_m, lw=0.8, color="tab:blue", label="track")
    circle = plt.Circle((0, 0), cfg.circle_radius_m, fill=False, ls="--", color="tab:red",
                        label="watch circle")
    ax.add_patch(circle)
    fixes = surfacings(track, cfg.circle_radius_m)
    ax.plot([f["east_m"] for f in fixes], [f["north_m"] for f in fixes], "o", color="tab:orange",
            label="surfacing fixes")
    ax.set(xlabel="east [m]", ylabel="north [m]", title="Plan view", aspect="equal")
    ax.legend(fontsize=8)
    plan_png = out_dir / "plan_view.png"
    fig.savefig(plan_png, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return [depth_png, plan_png]
