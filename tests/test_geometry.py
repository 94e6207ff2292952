"""Geometry: round trips (property tests), validation messages, distances, averaging."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from calibkit import geometry as g
from calibkit.errors import CalibkitWarning, DegenerateError, InputError

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
quat = arrays(np.float64, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 1e-3)
vec3 = arrays(np.float64, 3, elements=st.floats(-10, 10, allow_nan=False))
angle = st.floats(0.0, np.pi, allow_nan=False)


def _unit(v):
    return v / np.linalg.norm(v)


@given(quat)
def test_quat_matrix_round_trip(q):
    q = _unit(q)
    R = g.matrix_from_quat_xyzw(q)
    assert g.rotation_deviation(R)[0] < 1e-12
    q2 = g.quat_xyzw_from_matrix(R)
    assert q2[3] >= 0
    # Same rotation up to the sign of the quaternion.
    assert min(np.abs(q2 - q).max(), np.abs(q2 + q).max()) < 1e-9


@given(quat)
def test_quaternion_sign_flip_is_same_rotation(q):
    q = _unit(q)
    assert np.allclose(g.matrix_from_quat_xyzw(q), g.matrix_from_quat_xyzw(-q), atol=1e-14)


@given(arrays(np.float64, 3, elements=finite).filter(lambda v: np.linalg.norm(v) > 1e-6), angle)
def test_rotvec_round_trip_all_angles(axis, theta):
    rv = _unit(axis) * theta
    R = g.matrix_from_rotvec(rv)
    rv2 = g.rotvec_from_matrix(R)
    assert abs(np.linalg.norm(rv2) - theta) < 1e-9
    if theta < np.pi - 1e-6:
        assert np.allclose(rv2, rv, atol=1e-8)
    else:  # at 180°, axis and its opposite are the same rotation
        assert np.allclose(g.matrix_from_rotvec(rv2), R, atol=1e-9)


@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3])
def test_near_180_degrees(eps):
    axis = _unit(np.array([0.3, -0.5, 0.8]))
    theta = np.pi - eps
    R = g.matrix_from_rotvec(axis * theta)
    assert abs(g.rotation_angle(R) - theta) < 1e-8
    q = g.quat_xyzw_from_matrix(R)
    assert np.allclose(g.matrix_from_quat_xyzw(q), R, atol=1e-12)
    rv = g.rotvec_from_matrix(R)
    assert np.allclose(g.matrix_from_rotvec(rv), R, atol=1e-9)


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-8, 1e-5])
def test_tiny_angles(theta):
    rv = np.array([0.0, 0.0, theta])
    R = g.matrix_from_rotvec(rv)
    assert np.allclose(g.rotvec_from_matrix(R), rv, atol=1e-15)


@given(quat, vec3, quat, vec3)
def test_compose_invert(q1, t1, q2, t2):
    T_a_b = g.transform_from_quat_xyzw(t1, _unit(q1))
    T_b_c = g.transform_from_quat_xyzw(t2, _unit(q2))
    T_a_c = g.compose(T_a_b, T_b_c)
    assert np.allclose(g.compose(g.invert_transform(T_a_b), T_a_c), T_b_c, atol=1e-9)
    assert np.allclose(g.compose(T_a_b, g.invert_transform(T_a_b)), np.eye(4), atol=1e-12)
    p_c = np.array([0.1, -0.2, 0.3])
    assert np.allclose(
        g.transform_points(T_a_c, p_c), g.transform_points(T_a_b, g.transform_points(T_b_c, p_c))
    )


@given(quat, quat)
def test_rotation_distance_symmetric_and_matches_angle(q1, q2):
    R1, R2 = g.matrix_from_quat_xyzw(_unit(q1)), g.matrix_from_quat_xyzw(_unit(q2))
    d12 = g.rotation_distance_deg(R1, R2)
    assert abs(d12 - g.rotation_distance_deg(R2, R1)) < 1e-7
    assert 0 <= d12 <= 180 + 1e-9
    # Quaternion formula: angle = 2 acos |<q1, q2>|
    dot = abs(float(np.dot(_unit(q1), _unit(q2))))
    assert abs(d12 - np.degrees(2 * np.arccos(min(1.0, dot)))) < 1e-4


def test_distances_units():
    T1 = g.make_transform(np.eye(3), [0.0, 0.0, 0.0])
    T2 = g.make_transform(g.matrix_from_rotvec([0, 0, np.deg2rad(30)]), [0.003, 0.004, 0.0])
    mm, deg = g.transform_distance(T1, T2)
    assert mm == pytest.approx(5.0)
    assert deg == pytest.approx(30.0)


@pytest.mark.parametrize("seq", ["ZYX", "XYZ", "zyx", "xyz", "ZXZ", "zxz", "YXY", "XZX", "yzy"])
@given(e=arrays(np.float64, 3, elements=st.floats(-np.pi, np.pi, allow_nan=False)))
@settings(max_examples=30)
def test_euler_round_trip_matches_scipy(seq, e):
    from scipy.spatial.transform import Rotation

    R = g.matrix_from_euler(e, seq, degrees=False)
    assert np.allclose(R, Rotation.from_euler(seq, e).as_matrix(), atol=1e-12)
    e2 = g.euler_from_matrix(R, seq, degrees=False)
    # Within ~1e-7 rad of gimbal lock the decomposition fixes the third angle at 0
    # and the rebuilt matrix is off by up to ~2e-7; far below any calibration error.
    assert np.allclose(g.matrix_from_euler(e2, seq, degrees=False), R, atol=5e-7)


def test_euler_zyx_is_yaw_pitch_roll():
    yaw, pitch, roll = 30.0, -20.0, 10.0
    R = g.matrix_from_euler([yaw, pitch, roll], "ZYX", degrees=True)
    Rz = g.matrix_from_rotvec([0, 0, np.deg2rad(yaw)])
    Ry = g.matrix_from_rotvec([0, np.deg2rad(pitch), 0])
    Rx = g.matrix_from_rotvec([np.deg2rad(roll), 0, 0])
    assert np.allclose(R, Rz @ Ry @ Rx)


@pytest.mark.parametrize("seq", ["ZZX", "ABC", "ZyX", "XY", 3])
def test_bad_euler_sequence(seq):
    with pytest.raises(InputError, match="Euler sequence"):
        g.matrix_from_euler([0, 0, 0], seq, degrees=True)


def test_check_rotation_reports_deviation():
    R = g.matrix_from_rotvec([0.1, 0.2, 0.3])
    R_typo = R.copy()
    R_typo[0, 1] += 0.01  # a transcription typo
    with pytest.raises(InputError, match=r"not orthonormal: max \|RᵀR − I\| = 0\.0"):
        g.check_rotation(R_typo, source="cal.yaml")
    with pytest.raises(InputError, match="reflection"):
        g.check_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match=r"shape \(\.\.\., 3, 3\), got shape \(3, 4\)"):
        g.check_rotation(np.zeros((3, 4)))
    with pytest.raises(InputError, match="NaN"):
        g.check_rotation(np.full((3, 3), np.nan))
    # Rounded to 7 decimals is fine (within 1e-6).
    g.check_rotation(np.round(R, 7))


def test_check_transform():
    T = g.transform_from_rotvec([0.1, 0.2, 0.3], [1, 2, 3])
    assert g.check_transform(T) is not None
    bad = T.copy()
    bad[3, 0] = 0.5
    with pytest.raises(InputError, match="bottom row"):
        g.check_transform(bad, source="x.csv: line 3")
    scaled = T.copy()
    scaled[:3, :3] *= 1.01
    with pytest.raises(InputError, match="x.csv: line 3: transform is not rigid"):
        g.check_transform(scaled, source="x.csv: line 3")


def test_check_quaternion():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    assert np.allclose(g.check_quaternion_xyzw(q), q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g.check_quaternion_xyzw(q * (1 + 5e-7))  # silent
    with pytest.warns(CalibkitWarning, match="renormalised"):
        out = g.check_quaternion_xyzw(q * (1 + 5e-4))
    assert np.linalg.norm(out) == pytest.approx(1.0)
    with pytest.raises(InputError, match="not unit: norm 1.1"):
        g.check_quaternion_xyzw(q * 1.1, source="p.csv")


def test_nearest_rotation():
    R = g.matrix_from_rotvec([0.4, -0.1, 0.2])
    noisy = R + 1e-3 * np.random.default_rng(0).standard_normal((3, 3))
    P = g.nearest_rotation(noisy)
    assert g.rotation_deviation(P)[0] < 1e-12
    assert g.rotation_distance_deg(P, R) < 0.2


def test_average_rotations_recovers_mean(rng):
    R0 = g.matrix_from_rotvec([0.3, -0.2, 1.0])
    noise = g.matrix_from_rotvec(0.01 * rng.standard_normal((2000, 3)))
    Rs = R0 @ noise
    Ravg = g.average_rotations(Rs)
    # Each axis noise 0.01 rad: the mean's error is ~0.01/sqrt(2000) rad per axis.
    assert g.rotation_distance_deg(Ravg, R0) < np.degrees(5 * 0.01 / np.sqrt(2000) * np.sqrt(3))


def test_average_rotations_weights_and_signs():
    Ra = g.matrix_from_rotvec([0, 0, 0.0])
    Rb = g.matrix_from_rotvec([0, 0, 0.2])
    avg = g.average_rotations(np.stack([Ra, Rb]), weights=[1, 1])
    assert g.rotation_distance_deg(avg, g.matrix_from_rotvec([0, 0, 0.1])) < 1e-9
    avg_w = g.average_rotations(np.stack([Ra, Rb]), weights=[1, 0])
    assert g.rotation_distance_deg(avg_w, Ra) < 1e-9
    with pytest.raises(InputError, match="weights"):
        g.average_rotations(np.stack([Ra, Rb]), weights=[1, -1])
    with pytest.raises(DegenerateError, match="not unique"):
        g.average_rotations(np.stack([Ra, g.matrix_from_rotvec([0, 0, np.pi])]))


def test_average_transforms():
    T1 = g.transform_from_rotvec([0, 0, 0.0], [0, 0, 0])
    T2 = g.transform_from_rotvec([0, 0, 0.2], [1, 2, 3])
    avg = g.average_transforms(np.stack([T1, T2]))
    assert np.allclose(avg[:3, 3], [0.5, 1.0, 1.5])
    assert g.rotation_distance_deg(avg[:3, :3], g.matrix_from_rotvec([0, 0, 0.1])) < 1e-9


def test_vectorised_shapes(rng):
    rv = rng.standard_normal((5, 7, 3))
    R = g.matrix_from_rotvec(rv)
    assert R.shape == (5, 7, 3, 3)
    assert g.quat_xyzw_from_matrix(R).shape == (5, 7, 4)
    T = g.make_transform(R, rng.standard_normal((5, 7, 3)))
    assert g.invert_transform(T).shape == (5, 7, 4, 4)
    assert np.allclose(T @ g.invert_transform(T), np.eye(4), atol=1e-12)
