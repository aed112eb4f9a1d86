"""glider_sim.engine.frames against scipy's Rotation (an independent implementation) and by hand."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from glider_sim.engine import frames

RNG = np.random.default_rng(13)
ATTITUDES = np.column_stack([RNG.uniform(-math.pi, math.pi, 500), RNG.uniform(-1.5, 1.5, 500),
                             RNG.uniform(0.0, 2 * math.pi, 500)])
ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_FROM_FRD = np.diag([1.0, -1.0, -1.0])


def test_rotation_is_scipys_intrinsic_zyx():
    for roll, pitch, heading in ATTITUDES:
        expected = Rotation.from_euler("ZYX", [heading, pitch, roll]).as_matrix()
        np.testing.assert_allclose(frames.rotation(roll, pitch, heading), expected, atol=1e-14)


def test_quaternion_is_scipys_rotation_of_base_link_in_map():
    for roll, pitch, heading in ATTITUDES:
        r_map_base = ENU_FROM_NED @ frames.rotation(roll, pitch, heading) @ FLU_FROM_FRD
        q = np.array(frames.quaternion_from_euler(roll, pitch, heading))
        ref = Rotation.from_matrix(r_map_base).as_quat()
        assert min(np.abs(q - ref).max(), np.abs(q + ref).max()) < 1e-12      # q and -q are one rotation
        back = frames.euler_from_quaternion(*(2.5 * q))                      # any norm
        np.testing.assert_allclose(back, (roll, pitch, heading), atol=1e-9)


@pytest.mark.parametrize("angle,pi,two_pi", [(math.pi, math.pi, math.pi), (-math.pi, -math.pi, math.pi),
                                              (3 * math.pi / 2, -math.pi / 2, 3 * math.pi / 2),
                                              (-1e-17, -1e-17, 0.0),
                                              (7.0, 7.0 - 2 * math.pi, 7.0 - 2 * math.pi)])
def test_radian_wraps(angle, pi, two_pi):
    assert frames.wrap_pi(angle) == pytest.approx(pi, abs=1e-15)
    assert frames.wrap_2pi(angle) == pytest.approx(two_pi, abs=1e-15)
    assert 0.0 <= frames.wrap_2pi(angle) < 2 * math.pi


def test_degree_wraps_work_on_arrays():
    deg = np.array([-540.0, -180.0, -1.0, 0.0, 180.0, 359.0, 725.0])
    np.testing.assert_array_equal(frames.wrap_180(deg), [-180.0, -180.0, -1.0, 0.0, -180.0, -1.0, 5.0])
    np.testing.assert_array_equal(frames.wrap_360(deg), [180.0, 180.0, 359.0, 0.0, 180.0, 359.0, 5.0])


def test_local_frame_round_trip_and_scale():
    """One minute of latitude is 1852 m on a 6371 km sphere (to 0.1 %); east shrinks with cos(lat0)."""
    north, east = frames.local_from_latlon(34.0 + 1 / 60, 139.5 + 1 / 60, 34.0, 139.5)
    assert north == pytest.approx(1852.0, rel=1e-3)
    assert east == pytest.approx(north * math.cos(math.radians(34.0)), rel=1e-12)
    lat, lon = frames.latlon_from_local(north, east, 34.0, 139.5)
    assert (lat, lon) == (pytest.approx(34.0 + 1 / 60, abs=1e-12), pytest.approx(139.5 + 1 / 60, abs=1e-12))
    n, e = frames.local_from_latlon(np.array([0.0, 0.0]), np.array([179.9, -179.9]), 0.0, 179.95)
    np.testing.assert_allclose(e, [-0.05 * 111194.9, 0.15 * 111194.9], rtol=1e-6)     # across the date line
