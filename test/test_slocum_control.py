"""The Slocum layered control on synthetic glider variables (no engine): priorities per axis, the
behaviour states and start_when enums, the yo's stops, the surfacing sequence, the current correction."""
import math
import os
from pathlib import Path

import pytest

from glider_control.slocum import control as C
from glider_control.slocum.reader import read_mission

DATA = Path(__file__).parent / "data" / "slocum"
T0 = 1.5e9
SHARED = Path(os.environ.get("GLIDER_SIM_SHARED", Path(__file__).resolve().parents[2] / "shared"))
COMET = SHARED / "data" / "slocum" / "comet2019"
needs_comet = pytest.mark.skipif(not COMET.is_dir(), reason="comet 2019 missions not present")
LIMITS = {"c_ballast_pumped": (-233.0, 233.0), "c_battpos": (-1.21, 1.21)}


def g(t, depth, altitude=math.nan, fix=None, pitch=0.0, heading=0.0):
    return {"m_present_time": T0 + t, "m_depth": depth, "m_altitude": altitude, "m_pitch": pitch,
            "m_roll": 0.0, "m_heading": heading, "m_battpos": 0.405, "m_ballast_pumped": 0.0,
            "m_gps_lat": fix[0] if fix else None, "m_gps_lon": fix[1] if fix else None}


def small(**kw):
    mission = read_mission(DATA / "missions" / "small.mi")
    return C.LayeredControl(mission, T0, 54.33, 7.41, limits=LIMITS, **kw)


def test_prepare_to_dive_then_yo_then_surface_when_stack_idle():
    ctl = small()
    names = [b.name for b in ctl.behaviors]
    c = ctl.cycle(g(0, 0.0))
    st = ctl.states()
    assert st[f"b_{names.index('prepare_to_dive')}_prepare_to_dive_state"] == C.ACTIVE
    assert st[f"b_{names.index('yo')}_yo_state"] == C.WAITING          # pitch is not idle below it
    assert c.c_ballast_pumped == 233.0 and c.c_battpos == 1.21           # surface attitude, clipped
    ctl.cycle(g(4, 0.0, fix=(54.33, 7.41)))                              # the fix completes it
    c = ctl.cycle(g(8, 0.0))
    assert ctl.states()[f"b_{names.index('yo')}_yo_state"] == C.ACTIVE
    assert (c.c_ballast_pumped, c.c_battpos) == (-233.0, 0.405)          # d_bpump -1000 clipped, battpos
    t, depth = 8, 0.0
    turns = []
    last = c.c_ballast_pumped
    while ctl.done is None and t < 20000:                                # a glider moving 0.15 m/s
        t += 4
        depth = max(0.0, depth + (0.6 if last < 0 else -0.6))
        c = ctl.cycle(g(t, depth, altitude=30.0 - depth, fix=(54.33, 7.41) if depth < 0.3 else None))
        if c.c_ballast_pumped is not None and c.c_ballast_pumped != last:
            turns.append(round(depth, 1))
            last = c.c_ballast_pumped
    # 4 half cycles: dive to 20 m, climb to 2 m, dive, climb; then the surface behaviour (stack idle)
    # climbs on (c_bpump_value 1000 -> 233), so the pump does not turn at the last 2 m. The targets are
    # seen at 20.4 m and 1.8 m; the pump reverses one cycle (0.6 m) later, when the next leg starts
    assert turns == [pytest.approx(21.0), pytest.approx(1.2), pytest.approx(21.0)]
    assert ctl.done == "mission complete (surface end_action quit)"
    assert any(e.startswith("surface 1 active") for _, e in ctl.events)


def test_dive_stops_on_altitude_and_on_hover():
    ctl = small()
    ctl.cycle(g(0, 0.0, fix=(54.33, 7.41)))
    yo = next(b for b in ctl.behaviors if b.name == "yo")
    ctl.cycle(g(4, 0.5))
    legs = []
    for k, alt in enumerate((6.0, 5.0, 3.9, 3.8, 3.7)):
        ctl.cycle(g(8 + 4 * k, 10.0 + k, altitude=alt))
        legs.append(yo.leg)
    # d_target_altitude 4 m on m_altitude, the mean of the last 3 good readings (u_alt_reqd_good_in_a_row)
    assert legs == [0, 0, 0, 0, 1]
    ctl2 = small()
    ctl2.cycle(g(0, 0.0, fix=(54.33, 7.41)))
    yo2 = next(b for b in ctl2.behaviors if b.name == "yo")
    for k in range(1, 40):                                               # stuck at 12 m: hovering
        ctl2.cycle(g(4 * k, 12.0, altitude=20.0))
        if yo2.leg == 1:
            break
    assert yo2.leg == 1 and 120.0 < 4 * k <= 140.0                     # d_stop_when_hover_for 120 s


@needs_comet
def test_every_when_secs_surface_and_no_comms():
    m = read_mission(COMET / "nsb3" / "missions" / "nsb3.mi")
    ctl = C.LayeredControl(m, T0, 54.33, 7.41, limits=LIMITS, cycle_start=T0 - 10000.0)
    surf9 = ctl.behaviors[3]
    assert surf9.start_when == 9 and surf9.when_secs == 10800.0
    ctl.cycle(g(0, 0.0, fix=(54.33, 7.41)))
    ctl.cycle(g(796, 20.0))
    assert surf9.state == C.WAITING
    c = ctl.cycle(g(804, 20.0, pitch=0.2))
    assert surf9.state == C.ACTIVE and c.c_pitch == pytest.approx(0.43)    # servo on pitch (surfac10.ma)
    assert c.c_ballast_pumped == 233.0
    surf12 = ctl.behaviors[1]
    assert surf12.start_when == 12 and surf12.state == C.WAITING           # 43200 s without comms: not yet


def test_current_correction_aims_upstream():
    ctl = small(avg_speed=0.25, water_v=(0.1, 0.0))
    wpt = (54.33 + math.degrees(1000.0 / 6371000.0), 7.41)               # 1000 m due north
    # 4000 s to go at 0.25 m/s: aim 400 m west of the waypoint
    assert math.degrees(ctl.heading_to(wpt)) == pytest.approx(360 - math.degrees(math.atan(0.4)), abs=0.01)
    ctl.u["u_use_current_correction"] = 0
    assert ctl.heading_to(wpt) == pytest.approx(0.0, abs=1e-6)


def test_abend_samedepth_aborts_and_surfaces():
    ctl = small()
    ctl.cycle(g(0, 0.0, fix=(54.33, 7.41)))
    t = 0
    while ctl.aborted is None and t < 2000:
        t += 4
        c = ctl.cycle(g(t, 15.0, altitude=20.0))
    assert ctl.aborted == "samedepth_for" and 600 < t <= 600 + 2 * 30 + 8     # sampled every 30 s
    assert c.c_ballast_pumped == 233.0 and c.c_fin == 0.0
    ctl.cycle(g(t + 4, 0.2))
    assert ctl.done == "aborted: samedepth_for"


@needs_comet
def test_set_heading_fin_and_utc_start():
    m = read_mission(COMET / "spiral" / "missions" / "spiral.mi")
    ctl = C.LayeredControl(m, T0, 54.33, 7.41, limits=LIMITS)
    ctl.cycle(g(0, 0.0, fix=(54.33, 7.41)))
    c = ctl.cycle(g(4, 10.0))
    assert c.c_fin == 0.2 and c.c_heading is None                        # use_heading 4: C_FIN
    spec = m.behaviors[1]
    spec.args.clear()
    from glider_control.slocum.reader import Arg
    spec.args["when_utc_hour"] = Arg("when_utc_hour", "hr", 12, "x", 0)
    spec.args["when_utc_min"] = Arg("when_utc_min", "min", 30, "x", 0)
    noon = 1566304200.0                                                  # 2019-08-20 12:30:00 UTC
    assert C.utc_due(spec, noon + 30) and not C.utc_due(spec, noon - 1) and not C.utc_due(spec, noon + 61)


def test_the_next_leg_commands_one_cycle_after_the_target_is_seen():
    """The yo's dive_to completes in the cycle that sees the altitude target and climb_to commands from the
    next cycle on, as a Slocum's yo switches its sub-behaviours; the leg index turns at once."""
    ctl = small()
    ctl.cycle(g(0, 0.0, fix=(54.33, 7.41)))
    yo = next(b for b in ctl.behaviors if b.name == "yo")
    pumps = []
    for k, alt in enumerate((9.0, 9.0, 9.0, 3.0, 3.0, 3.0, 3.0)):       # m_altitude: mean of 3 good ones
        c = ctl.cycle(g(4 + 4 * k, 10.0 + k, altitude=alt))
        pumps.append((yo.leg, c.c_ballast_pumped))
    # m_altitude 9, 9, 9, 7, 5, 3 m: the 4 m target is seen in the sixth cycle
    assert pumps[:6] == [(0, -233.0)] * 5 + [(1, -233.0)]               # the dive holds in that cycle
    assert pumps[6] == (1, 233.0)                                       # the climb commands from the next
