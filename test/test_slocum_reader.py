"""The Slocum mission-file reader: the shipped comet 2019 missions parse as written, and every kind of
file the emulation cannot fly is refused with an error naming the file, the line and the field."""
import os
from pathlib import Path

import pytest

from glider_control.slocum.reader import MissionError, ddmm_to_deg, deg_to_ddmm, read_mission

DATA = Path(__file__).parent / "data" / "slocum"
SHARED = Path(os.environ.get("GLIDER_SIM_SHARED", Path(__file__).resolve().parents[2] / "shared"))
COMET = SHARED / "data" / "slocum" / "comet2019"


def test_small_mission_reads_mi_and_ma_files():
    m = read_mission(DATA / "missions" / "small.mi")
    assert [b.name for b in m.behaviors] == ["abend", "surface", "goto_list", "yo", "prepare_to_dive",
                                             "sensors_in"]
    assert m.sensors["u_cycle_time"].value == 4.0 and m.sensors["u_cycle_time"].unit == "sec"
    surface, goto, yo = m.behaviors[1], m.behaviors[2], m.behaviors[3]
    assert surface.args["start_when"].value == 1.0                  # from the .mi file
    assert surface.args["gps_wait_time"].value == 120.0             # from surfac10.ma
    assert surface.args["gps_wait_time"].path.endswith("surfac10.ma")
    assert yo.args["d_target_depth"].value == 20.0 and yo.args["d_target_depth"].unit == "m"
    # 725.000 5420.000 = 7 deg 25.0' E, 54 deg 20.0' N (lon first)
    assert goto.waypoints[0] == pytest.approx((54 + 20 / 60, 7 + 25 / 60))
    assert goto.waypoints[1] == pytest.approx((54 + 21 / 60, 7 + 25 / 60))


def test_ddmm_round_trip():
    assert ddmm_to_deg(5433.5) == pytest.approx(54.558333333)
    assert ddmm_to_deg(-713.0) == pytest.approx(-7.216666667)
    assert deg_to_ddmm(ddmm_to_deg(725.8)) == pytest.approx(725.8)


@pytest.mark.parametrize("mission,where,field", [
    ("bad_behavior.mi", "bad_behavior.mi:14", "behavior"),      # unknown behaviour
    ("missing_ma.mi", "missing_ma.mi:18", "args_from_file"),     # mafiles/yo17.ma does not exist
    ("bad_arg.mi", "bad_arg.mi:22", "b_arg"),                    # no (unit)
    ("bad_value.mi", "bad_value.mi:22", "wait_time"),            # value not a number
    ("bad_waypoint.mi", "goto_l11.ma:13", "waypoint latitude"),  # 71 minutes
    ("bad_enum.mi", "bad_enum.mi:21", "start_when"),             # heading idle is not emulated
])
def test_refused_with_file_line_and_field(mission, where, field):
    with pytest.raises(MissionError) as exc:
        read_mission(DATA / "missions" / mission)
    assert exc.value.field == field
    assert f"{exc.value.path}:{exc.value.line}".endswith(where)
    assert str(exc.value).startswith(str(exc.value.path)) and f": {field}: " in str(exc.value)


def test_waypoint_count_must_match(tmp_path):
    (tmp_path / "missions").mkdir()
    (tmp_path / "mafiles").mkdir()
    text = (DATA / "mafiles" / "goto_l10.ma").read_text()
    text = text.replace("num_waypoints(nodim) 2", "num_waypoints(nodim) 3")
    (tmp_path / "mafiles" / "goto_l10.ma").write_text(text)
    (tmp_path / "missions" / "m.mi").write_text("behavior: goto_list\n  b_arg: args_from_file(enum) 10\n")
    with pytest.raises(MissionError, match=r"goto_l10.ma:7: num_waypoints: says 3, the waypoints sec"):
        read_mission(tmp_path / "missions" / "m.mi")


@pytest.mark.skipif(not COMET.is_dir(), reason="comet 2019 data not present")
def test_shipped_comet_missions_parse():
    nsb3 = read_mission(COMET / "nsb3" / "missions" / "nsb3.mi")
    assert [b.name for b in nsb3.behaviors][:6] == ["abend", "surface", "surface", "surface", "goto_list",
                                                    "yo"]
    goto = nsb3.behaviors[4]
    assert goto.waypoints == [pytest.approx((54 + 33.5 / 60, 7 + 13 / 60)),
                              pytest.approx((54.3, 7 + 25.8 / 60))]
    assert nsb3.behaviors[3].args["when_secs"].value == 10800.0              # surfac10.ma
    spiral = read_mission(COMET / "spiral" / "missions" / "spiral.mi")
    sh = next(b for b in spiral.behaviors if b.name == "set_heading")
    assert sh.args["use_heading"].value == 4 and sh.args["heading_value"].value == 0.2
