"""The learned pose prior (lift/pose_prior.py): conventions, symmetry, provenance."""

import numpy as np
import pytest

from humanimation.lift import pose_prior as PP
from humanimation.skeleton import JOINT_INDEX as J
from humanimation.skeleton import NUM_JOINTS


def _standing(forearm_fwd=1.0, shank_back=0.0):
    """One frame, camera frame, a body facing the camera (-z) 4 m away: right = -x, up = -y,
    forward = -z.  The right forearm leaves the elbow with forward component ``forearm_fwd``
    (negative: behind), the right shank with backward component ``shank_back``."""
    X = np.zeros((1, NUM_JOINTS, 3))
    pts = {"head": (0, -0.75, 3.97), "neck": (0, -0.55, 4.0), "chest": (0, -0.38, 4.0),
           "right_shoulder": (-0.19, -0.55, 4.0), "left_shoulder": (0.19, -0.55, 4.0),
           "abdomen": (0, 0.0, 4.0), "right_hip": (-0.1, 0.05, 3.97), "left_hip": (0.1, 0.05, 3.97),
           "right_elbow": (-0.2, -0.27, 4.0), "left_elbow": (0.2, -0.27, 4.0),
           "left_wrist": (0.2, -0.2, 3.76), "right_knee": (-0.1, 0.45, 3.97), "left_knee": (0.1, 0.45, 3.97),
           "left_ankle": (0.1, 0.87, 3.99)}
    for n, p in pts.items():
        X[0, J[n]] = p
    f = np.clip(forearm_fwd, -1, 1)
    X[0, J["right_wrist"]] = X[0, J["right_elbow"]] + 0.25 * np.array([0, np.sqrt(1 - f * f), -f])
    b = np.clip(shank_back, -1, 1)
    X[0, J["right_ankle"]] = X[0, J["right_knee"]] + 0.42 * np.array([0, np.sqrt(1 - b * b), b])
    return X


def test_angles_round_trip_and_poles_away_from_hanging_limbs():
    rng = np.random.default_rng(0)
    c = rng.normal(size=(100, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    a = PP.angles(c)
    np.testing.assert_allclose(PP._unit_from_angles(a[:, 0], a[:, 1]), c, atol=1e-12)
    # straight down (right, up, forward) = (0, -1, 0) is elevation 0, azimuth 0; forward is azimuth +90 deg
    np.testing.assert_allclose(PP.angles(np.array([0.0, -1.0, 0.0])), [0, 0], atol=1e-12)
    np.testing.assert_allclose(PP.angles(np.array([0.0, 0.0, 1.0])), [0, np.pi / 2], atol=1e-12)


def test_elbows_and_knees_bend_the_anatomical_way():
    X = _standing()
    wrist = J["right_wrist"]
    fwd = PP.costs(wrist, _standing(forearm_fwd=0.8)[:, None, wrist], X)[0, 0]
    back = PP.costs(wrist, _standing(forearm_fwd=-0.8)[:, None, wrist], X)[0, 0]
    assert back - fwd > 1.0                       # a forearm bent forward, not backward
    ankle = J["right_ankle"]
    bent = PP.costs(ankle, _standing(shank_back=0.6)[:, None, ankle], X)[0, 0]
    hyper = PP.costs(ankle, _standing(shank_back=-0.6)[:, None, ankle], X)[0, 0]
    assert hyper - bent > 1.0                     # a knee bends backward (shank behind), not forward
    # costs are bounded by the density floor
    assert max(fwd, back, bent, hyper) <= -PP.WEIGHT * np.log(PP.FLOOR) + 1e-9


def test_left_and_right_share_one_mirrored_table():
    X = _standing(forearm_fwd=0.5)
    M = X.copy()
    M[..., 0] *= -1                               # mirror the body across its sagittal plane
    swap = {n: n.replace("right_", "tmp_").replace("left_", "right_").replace("tmp_", "left_") for n in J}
    Mirrored = M.copy()
    for n, m in swap.items():
        Mirrored[:, J[m]] = M[:, J[n]]
    c_right = PP.costs(J["right_wrist"], X[:, None, J["right_wrist"]], X)
    c_left = PP.costs(J["left_wrist"], Mirrored[:, None, J["left_wrist"]], Mirrored)
    np.testing.assert_allclose(c_left, c_right, atol=1e-9)


def test_pairs_are_charged_on_their_lower_joint():
    X = _standing()
    for upper in ("right_elbow", "left_knee"):
        assert np.all(PP.costs(J[upper], X[:, None, J[upper]], X) == 0.0)
    # an unseen forearm: the upper arm's own density instead of nothing
    wrist = J["right_wrist"]
    cand = np.full((1, 2, 3), np.nan)
    c = PP.costs(wrist, cand, X)
    assert np.all(c > 0) and c[0, 0] == c[0, 1]
    for no_table in ("right_hip", "head"):
        assert np.all(PP.costs(J[no_table], X[:, None, J[no_table]], X) == 0.0)
    assert np.all(PP.costs(J["neck"], X[:, None, J["neck"]], X) > 0)      # its own table


def test_shipped_tables_are_rebuilt_from_the_shared_clips():
    from humanimation.errors import InputError
    from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir
    try:
        paths = sorted((shared_data_dir() / "mocap" / "asfamc").glob("*.amc"))
    except InputError:
        pytest.skip("shared data not present")
    if len(paths) != 3:
        pytest.skip("shared ASF/AMC clips not present")
    built = PP.build([load_mapped_clip(p).joints_world[::4] for p in paths])
    shipped = PP.tables()
    assert sorted(built) == sorted(shipped) == ["abdomen", "ankle", "elbow", "knee", "neck", "wrist"]
    for k in built:
        assert built[k].shape == shipped[k].shape
        np.testing.assert_allclose(built[k], shipped[k], atol=1e-5)


def test_the_table_is_read_by_linear_interpolation_periodic_in_azimuth():
    """_log_density at cell centres is the cell's value; half-way across the azimuth seam
    (azimuth pi) the mean of the first and last cells; below the first elevation cell
    centre, the first cell's value (clamped)."""
    table = PP.tables()["elbow"]                       # (E, A): one bone (the upper arm)
    step = np.radians(PP.GRID_DEG)
    el, az = PP._grid_axes(PP.GRID_DEG)

    def at(e, a):
        return PP._log_density(PP._unit_from_angles(np.array([e]), np.array([a])), "elbow")[0]

    i, k = 7, 11
    assert at(el[i], az[k]) == pytest.approx(table[i, k], abs=1e-9)
    assert at(el[i] + step / 2, az[k]) == pytest.approx(0.5 * (table[i, k] + table[i + 1, k]), abs=1e-9)
    assert at(el[i], np.pi - 1e-12) == pytest.approx(0.5 * (table[i, 0] + table[i, -1]), abs=1e-6)
    assert at(-np.pi / 2 + 1e-9, az[k]) == pytest.approx(table[0, k], abs=1e-6)
    # NaN features stay NaN
    assert np.isnan(PP._log_density(np.full((2, 3), np.nan), "elbow")).all()
