"""Real GNSS fixes: which stated covariances are usable, their typical sigma, and the
level frame of geodetic fixes."""

from __future__ import annotations

import numpy as np

from odofuse.core.geodesy import level_m_to_lla
from odofuse.core.gnss_fixes import covariance_sigma_enu_m, fixes_in_level_frame, known_covariance


def test_known_covariance_is_symmetric_positive_definite() -> None:
    """Zeros (NavSatFix COVARIANCE_TYPE_UNKNOWN), a negative variance and an asymmetric
    matrix are not stated covariances; the sigma is the root of the median variance."""
    C = np.stack([np.diag([4.0, 9.0, 16.0]), np.zeros((3, 3)), np.diag([1.0, 1.0, -1.0]),
                  np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                  np.diag([1.0, 1.0, 4.0]), np.diag([16.0, 16.0, 36.0])])
    assert known_covariance(C).tolist() == [True, False, False, False, True, True]
    assert np.allclose(covariance_sigma_enu_m(C), [2.0, 3.0, 4.0])
    assert covariance_sigma_enu_m(np.zeros((2, 3, 3))) is None
    assert covariance_sigma_enu_m(None) is None and known_covariance(None).size == 0


def test_fixes_in_level_frame_invert_to_their_latitude_and_longitude() -> None:
    """Fixes put in the level frame about an origin map back to their own coordinates, and
    the origin itself is at zero."""
    lla = np.array([[49.0, 8.4, 110.0], [49.001, 8.401, 111.0], [48.999, 8.405, 109.0]])
    fixes = fixes_in_level_frame(np.arange(3.0), lla, lla[0])
    assert np.allclose(fixes.p_enu_m[0], 0.0)
    assert np.allclose(level_m_to_lla(fixes.p_enu_m, lla[0]), lla, atol=1e-9)
    assert 70.0 < fixes.p_enu_m[1, 0] < 75.0 and 110.0 < fixes.p_enu_m[1, 1] < 112.0
