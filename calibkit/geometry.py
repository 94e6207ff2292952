"""Rigid transforms and rotations, named by frames.

Conventions (see ``../shared/CONVENTIONS.md``):

* ``T_a_b`` is a 4x4 homogeneous matrix mapping points from frame ``b`` into
  frame ``a``: ``p_a = T_a_b @ p_b``; ``T_a_c = T_a_b @ T_b_c``.
* Quaternions are ``[x, y, z, w]`` (scalar last, ROS/scipy order). Functions
  returning quaternions return the canonical sign ``w >= 0``.
* Translations are metres, angles radians, unless a name says otherwise
  (``*_deg``, ``*_mm``).

Every function is vectorised over leading axes: a stack of rotations has shape
``(..., 3, 3)``, of transforms ``(..., 4, 4)``, of quaternions ``(..., 4)``.
Only numpy is imported at module load; scipy is used lazily for the general
matrix-to-Euler decomposition.
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt

from calibkit.errors import CalibkitWarning, DegenerateError, InputError, where

__all__ = [
    "ROTATION_ATOL",
    "average_rotations",
    "average_transforms",
    "check_quaternion_xyzw",
    "check_rotation",
    "check_transform",
    "compose",
    "euler_from_matrix",
    "homography_dlt",
    "invert_transform",
    "make_transform",
    "matrix_from_euler",
    "matrix_from_quat_xyzw",
    "matrix_from_rotvec",
    "nearest_rotation",
    "quat_xyzw_from_matrix",
    "rotation_angle",
    "rotation_distance_deg",
    "rotvec_from_matrix",
    "skew",
    "transform_distance",
    "transform_from_quat_xyzw",
    "transform_from_rotvec",
    "transform_points",
    "translation_distance_mm",
]

#: Tolerance on ``max |RᵀR − I|`` and ``|det R − 1|`` for rotations read from outside.
ROTATION_ATOL = 1e-6
#: Up to this deviation a rotation read from outside is what printed precision leaves (a
#: matrix printed to 6 decimals deviates by ~1e-6): it is re-orthonormalised (SVD, the
#: nearest rotation) with a warning; beyond it, refused.
ROTATION_REPAIR_TOL = 1e-4
#: A quaternion whose norm is off by more than this is an error, not a rounding issue.
QUAT_NORM_ERROR = 1e-3
#: Below this the norm is accepted silently; between the two it is renormalised with a warning.
QUAT_NORM_SILENT = 1e-6


# --------------------------------------------------------------------------- validation


def _as_float_array(x: npt.ArrayLike, what: str, source: str | None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where(source)}{what} is not numeric: {exc}") from None
    return a


def _require_finite(a: np.ndarray, what: str, source: str | None) -> None:
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))
        first = tuple(int(i) for i in bad[0])
        raise InputError(
            f"{where(source)}{what} contains NaN or infinite values ({len(bad)} entries, "
            f"first at index {first})"
        )


def rotation_deviation(R: npt.ArrayLike) -> tuple[float, float]:
    """How far ``R`` is from a rotation.

    Returns
    -------
    orth : float
        ``max |RᵀR − I|`` over the stack.
    det_err : float
        ``max |det R − 1|`` over the stack.
    """
    R = np.asarray(R, dtype=float)
    eye = np.eye(3)
    RtR = np.swapaxes(R, -1, -2) @ R
    orth = float(np.max(np.abs(RtR - eye))) if R.size else 0.0
    det_err = float(np.max(np.abs(np.linalg.det(R) - 1.0))) if R.size else 0.0
    return orth, det_err


def check_rotation(
    R: npt.ArrayLike, *, source: str | None = None, atol: float = ROTATION_ATOL, repair: bool = True
) -> np.ndarray:
    """Validate rotation matrices read from outside.

    Parameters
    ----------
    R : array-like, shape (..., 3, 3)
        Candidate rotation matrices.
    source : str, optional
        Where the matrix came from (file, row); used in the error message.
    atol : float
        Tolerance on ``max |RᵀR − I|`` and ``|det R − 1|``.
    repair : bool
        Re-orthonormalise to the nearest rotation (SVD): silently below ``atol``, with a
        :class:`~calibkit.errors.CalibkitWarning` up to :data:`ROTATION_REPAIR_TOL`
        (printed precision) instead of refusing.

    Returns
    -------
    np.ndarray, shape (..., 3, 3)
        The matrices as float arrays (unchanged unless repaired).

    Raises
    ------
    InputError
        Wrong shape, non-finite entries, not orthonormal or a reflection. The
        message states the measured deviation (published calibration matrices
        often contain typos; the size of the deviation tells a typo from rounding).
    """
    a = _as_float_array(R, "rotation matrix", source)
    if a.ndim < 2 or a.shape[-2:] != (3, 3):
        raise InputError(
            f"{where(source)}expected rotation matrix with shape (..., 3, 3), got shape {a.shape}"
        )
    _require_finite(a, "rotation matrix", source)
    orth, det_err = rotation_deviation(a)
    det = np.linalg.det(a)
    if np.any(det < 0):
        raise InputError(
            f"{where(source)}matrix is a reflection, not a rotation (det = {float(np.min(det)):.6g})"
        )
    if repair and 1e-10 < max(orth, det_err) <= atol:
        # what printing to ~7 digits leaves: the nearest rotation, silently (as unit
        # quaternions are renormalised), so every later product stays a rotation
        U, _, Vt = np.linalg.svd(a)
        return U @ Vt
    if orth > atol or det_err > atol:
        if repair and max(orth, det_err) <= ROTATION_REPAIR_TOL:
            warnings.warn(
                f"{where(source)}rotation matrix off orthonormal by {max(orth, det_err):.3g} (printed "
                f"precision); re-orthonormalised to the nearest rotation",
                CalibkitWarning,
                stacklevel=2,
            )
            U, _, Vt = np.linalg.svd(a)
            return U @ Vt
        raise InputError(
            f"{where(source)}rotation matrix is not orthonormal: max |RᵀR − I| = {orth:.3g}, "
            f"|det − 1| = {det_err:.3g} (tolerance {atol:g}"
            + (
                f"; up to {ROTATION_REPAIR_TOL:g} is re-orthonormalised as printed precision)"
                if repair
                else ")"
            )
        )
    return a


def check_transform(
    T: npt.ArrayLike, *, source: str | None = None, atol: float = ROTATION_ATOL, repair: bool = True
) -> np.ndarray:
    """Validate rigid transforms read from outside.

    Parameters
    ----------
    T : array-like, shape (..., 4, 4)
        Homogeneous transforms.
    source : str, optional
        Where they came from; used in the error message.
    atol : float
        Tolerance for the rotation block and the bottom row ``[0, 0, 0, 1]``.

    Returns
    -------
    np.ndarray, shape (..., 4, 4)

    Raises
    ------
    InputError
        Wrong shape, NaN, a bottom row other than ``[0 0 0 1]`` or a rotation
        block that is not a rotation (with the measured deviation).
    """
    a = _as_float_array(T, "transform", source)
    if a.ndim < 2 or a.shape[-2:] != (4, 4):
        raise InputError(
            f"{where(source)}expected homogeneous transform with shape (..., 4, 4), "
            f"got shape {a.shape}"
        )
    _require_finite(a, "transform", source)
    bottom = a[..., 3, :]
    dev = float(np.max(np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])))) if a.size else 0.0
    if dev > atol:
        raise InputError(
            f"{where(source)}transform is not rigid: bottom row must be [0 0 0 1] "
            f"(max deviation {dev:.3g})"
        )
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CalibkitWarning)
            rot = a[..., :3, :3]
            R = check_rotation(rot, source=None, atol=atol, repair=repair)
    except InputError as exc:
        raise InputError(f"{where(source)}transform is not rigid: {exc}") from None
    for w in caught:
        warnings.warn(f"{where(source)}{w.message}", CalibkitWarning, stacklevel=2)
    if R is not rot:
        a = a.copy()
        a[..., :3, :3] = R
    return a


def check_quaternion_xyzw(
    q: npt.ArrayLike,
    *,
    source: str | None = None,
    error_tol: float = QUAT_NORM_ERROR,
    silent_tol: float = QUAT_NORM_SILENT,
) -> np.ndarray:
    """Validate and normalise quaternions ``[x, y, z, w]`` read from outside.

    A norm off by more than ``error_tol`` (1e-3) is an error; between
    ``silent_tol`` (1e-6) and ``error_tol`` the quaternion is renormalised and a
    :class:`~calibkit.errors.CalibkitWarning` is issued.

    Parameters
    ----------
    q : array-like, shape (..., 4)
        Quaternions, scalar last.

    Returns
    -------
    np.ndarray, shape (..., 4)
        Unit quaternions (sign unchanged).
    """
    a = _as_float_array(q, "quaternion", source)
    if a.ndim < 1 or a.shape[-1] != 4:
        raise InputError(f"{where(source)}expected quaternion [x, y, z, w], got shape {a.shape}")
    _require_finite(a, "quaternion", source)
    norm = np.linalg.norm(a, axis=-1)
    off = np.abs(norm - 1.0)
    worst = float(np.max(off)) if off.size else 0.0
    if worst > error_tol:
        raise InputError(
            f"{where(source)}quaternion is not unit: norm {float(norm.flat[int(np.argmax(off))]):.6g} "
            f"(|norm − 1| = {worst:.3g} > {error_tol:g}); quaternions are [x, y, z, w]"
        )
    if worst > silent_tol:
        warnings.warn(
            f"{where(source)}quaternion norm off by {worst:.3g}; renormalised",
            CalibkitWarning,
            stacklevel=2,
        )
    return a / norm[..., None]


# --------------------------------------------------------------------------- construction


def make_transform(R: npt.ArrayLike, t: npt.ArrayLike) -> np.ndarray:
    """Build ``T_a_b`` from its rotation ``R_a_b`` (..., 3, 3) and translation ``t_a_b`` (..., 3) in m."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros((*shape, 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def transform_from_quat_xyzw(quat_xyzw: npt.ArrayLike, t: npt.ArrayLike) -> np.ndarray:
    """``T`` from a unit quaternion ``[x, y, z, w]`` (..., 4) and a translation (..., 3) in m.

    Rotation first, translation second, as in :func:`make_transform` and
    :func:`transform_from_rotvec`. The order of calibkit 0.1 (translation first) is
    still accepted — the shapes tell them apart — with a ``DeprecationWarning``.
    """
    q, tr = np.asarray(quat_xyzw, dtype=float), np.asarray(t, dtype=float)
    if q.shape[-1:] == (3,) and tr.shape[-1:] == (4,):
        warnings.warn(
            "transform_from_quat_xyzw(t, q) is deprecated: pass the quaternion first, "
            "transform_from_quat_xyzw(quat_xyzw, t)",
            DeprecationWarning,
            stacklevel=2,
        )
        q, tr = tr, q
    return make_transform(matrix_from_quat_xyzw(q), tr)


def transform_from_rotvec(rvec: npt.ArrayLike, t: npt.ArrayLike) -> np.ndarray:
    """``T`` from an OpenCV-style rotation vector (..., 3) in rad and a translation (..., 3) in m."""
    return make_transform(matrix_from_rotvec(rvec), t)


def invert_transform(T: npt.ArrayLike) -> np.ndarray:
    """Invert rigid transforms: ``T_b_a`` from ``T_a_b``, shape (..., 4, 4)."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    t = T[..., :3, 3]
    return make_transform(Rt, -np.einsum("...ij,...j->...i", Rt, t))


def compose(*Ts: npt.ArrayLike) -> np.ndarray:
    """Compose transforms left to right: ``compose(T_a_b, T_b_c) == T_a_c``."""
    if not Ts:
        return np.eye(4)
    out = np.asarray(Ts[0], dtype=float)
    for T in Ts[1:]:
        out = out @ np.asarray(T, dtype=float)
    return out


def transform_points(T_a_b: npt.ArrayLike, p_b: npt.ArrayLike) -> np.ndarray:
    """Map points (..., 3) in frame b to frame a with ``T_a_b`` (4, 4) or (..., 4, 4)."""
    T = np.asarray(T_a_b, dtype=float)
    p = np.asarray(p_b, dtype=float)
    return np.einsum("...ij,...j->...i", T[..., :3, :3], p) + T[..., :3, 3]


def skew(v: npt.ArrayLike) -> np.ndarray:
    """Skew-symmetric matrix ``[v]x`` (..., 3, 3) with ``[v]x @ w == cross(v, w)``."""
    v = np.asarray(v, dtype=float)
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1] = -v[..., 2]
    S[..., 0, 2] = v[..., 1]
    S[..., 1, 0] = v[..., 2]
    S[..., 1, 2] = -v[..., 0]
    S[..., 2, 0] = -v[..., 1]
    S[..., 2, 1] = v[..., 0]
    return S


def nearest_rotation(M: npt.ArrayLike) -> np.ndarray:
    """The rotation closest to ``M`` (..., 3, 3) in the Frobenius norm (SVD projection onto SO(3))."""
    M = np.asarray(M, dtype=float)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.zeros((*M.shape[:-2], 3, 3))
    D[..., 0, 0] = 1.0
    D[..., 1, 1] = 1.0
    D[..., 2, 2] = d
    return U @ D @ Vt


def rigid_fit(a: npt.ArrayLike, b: npt.ArrayLike) -> np.ndarray:
    """``T`` (4, 4) minimising Σ‖b − (R a + t)‖² over rotations (Kabsch): points ``a``
    (n, 3) in one frame, the same points ``b`` (n, 3) in another; ``T`` maps a's frame
    into b's."""
    a = np.asarray(a, dtype=float).reshape(-1, 3)
    b = np.asarray(b, dtype=float).reshape(-1, 3)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    R = nearest_rotation((b - cb).T @ (a - ca))
    return make_transform(R, cb - R @ ca)


# --------------------------------------------------------------------------- conversions


def matrix_from_quat_xyzw(q: npt.ArrayLike) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from quaternions ``[x, y, z, w]`` (..., 4).

    The quaternion is normalised first; use :func:`check_quaternion_xyzw` on
    input from outside to catch non-unit quaternions.
    """
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty((*q.shape[:-1], 3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quat_xyzw_from_matrix(R: npt.ArrayLike) -> np.ndarray:
    """Unit quaternions ``[x, y, z, w]`` (..., 4) with ``w >= 0`` from rotations (..., 3, 3).

    Shepperd's method: the largest of the four diagonal combinations is used as
    pivot, so the result is accurate for every angle including 180°.
    """
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    tr = np.trace(R, axis1=1, axis2=2)
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2], tr], axis=1)
    choice = np.argmax(diag, axis=1)
    q = np.empty((R.shape[0], 4))
    # Case: w largest.
    m = choice == 3
    if np.any(m):
        s = np.sqrt(1.0 + tr[m]) * 2.0
        q[m, 3] = 0.25 * s
        q[m, 0] = (R[m, 2, 1] - R[m, 1, 2]) / s
        q[m, 1] = (R[m, 0, 2] - R[m, 2, 0]) / s
        q[m, 2] = (R[m, 1, 0] - R[m, 0, 1]) / s
    for i in range(3):
        m = choice == i
        if not np.any(m):
            continue
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1.0 + R[m, i, i] - R[m, j, j] - R[m, k, k]) * 2.0
        q[m, i] = 0.25 * s
        q[m, 3] = (R[m, k, j] - R[m, j, k]) / s
        q[m, j] = (R[m, j, i] + R[m, i, j]) / s
        q[m, k] = (R[m, k, i] + R[m, i, k]) / s
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q.reshape(*shape, 4)


def matrix_from_rotvec(rvec: npt.ArrayLike) -> np.ndarray:
    """Rodrigues: rotation matrices (..., 3, 3) from rotation vectors (..., 3) in rad."""
    r = np.asarray(rvec, dtype=float)
    theta = np.linalg.norm(r, axis=-1)
    small = theta < 1e-6
    th = np.where(small, 1.0, theta)
    # sin(t)/t and (1-cos t)/t^2 with Taylor series near 0.
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(th) / th)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(th)) / th**2)
    K = skew(r)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def rotvec_from_quat_xyzw(q: npt.ArrayLike) -> np.ndarray:
    """Rotation vectors (..., 3), angle in [0, π], from quaternions ``[x, y, z, w]``."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., 3:4] < 0, -q, q)
    v = q[..., :3]
    w = q[..., 3]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, w)
    small = n < 1e-8
    scale = np.where(small, 2.0 / np.where(w == 0, 1.0, w), angle / np.where(small, 1.0, n))
    return v * scale[..., None]


def rotvec_from_matrix(R: npt.ArrayLike) -> np.ndarray:
    """Rotation vectors (..., 3) in rad, angle in [0, π], from rotations (..., 3, 3)."""
    return rotvec_from_quat_xyzw(quat_xyzw_from_matrix(R))


_AXES = {"x": 0, "y": 1, "z": 2}


def _check_seq(seq: str) -> str:
    if (
        not isinstance(seq, str)
        or len(seq) != 3
        or not (seq.isupper() or seq.islower())
        or any(c.lower() not in _AXES for c in seq)
        or seq[0].lower() == seq[1].lower()
        or seq[1].lower() == seq[2].lower()
    ):
        raise InputError(
            f"Euler sequence {seq!r} is not valid: give three axes from x, y, z with no two "
            "consecutive alike, upper case for intrinsic (e.g. 'ZYX' yaw-pitch-roll) or lower "
            "case for extrinsic (e.g. 'xyz')"
        )
    return seq


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros((*angle.shape, 3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def matrix_from_euler(angles: npt.ArrayLike, seq: str, *, degrees: bool) -> np.ndarray:
    """Rotation matrices from Euler angles with an explicit sequence.

    Parameters
    ----------
    angles : array-like, shape (..., 3)
        Angles in the order of ``seq``.
    seq : str
        Upper case = intrinsic (rotations about the moving axes): ``'ZYX'`` is
        yaw-pitch-roll, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``. Lower case =
        extrinsic (fixed axes): ``'xyz'`` is ``R = Rz(c) @ Ry(b) @ Rx(a)``.
        Same meaning as scipy's ``Rotation.from_euler``.
    degrees : bool
        Required: whether ``angles`` are degrees (True) or radians (False).
    """
    seq = _check_seq(seq)
    a = np.asarray(angles, dtype=float)
    if a.shape[-1:] != (3,):
        raise InputError(f"expected 3 Euler angles for sequence {seq!r}, got shape {a.shape}")
    if degrees:
        a = np.deg2rad(a)
    Rs = [_elementary(_AXES[c.lower()], a[..., k]) for k, c in enumerate(seq)]
    if seq.isupper():  # intrinsic: R = R1 R2 R3
        return Rs[0] @ Rs[1] @ Rs[2]
    return Rs[2] @ Rs[1] @ Rs[0]  # extrinsic: R = R3 R2 R1


def euler_from_matrix(R: npt.ArrayLike, seq: str, *, degrees: bool) -> np.ndarray:
    """Euler angles (..., 3) in the order of ``seq`` from rotations (..., 3, 3).

    Inverse of :func:`matrix_from_euler`. At gimbal lock the third angle is set
    to zero (scipy's choice) and a warning is issued by scipy.
    """
    from scipy.spatial.transform import Rotation

    seq = _check_seq(seq)
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        e = Rotation.from_matrix(flat).as_euler(seq, degrees=degrees)
    return e.reshape(*R.shape[:-2], 3)


# --------------------------------------------------------------------------- distances


def rotation_angle(R: npt.ArrayLike) -> np.ndarray:
    """Rotation angle in rad, in [0, π], of rotations (..., 3, 3); accurate near 0 and π."""
    return np.linalg.norm(rotvec_from_matrix(R), axis=-1)


def rotation_distance_deg(R_a: npt.ArrayLike, R_b: npt.ArrayLike) -> np.ndarray:
    """Geodesic angle between rotations, degrees: the angle of ``R_aᵀ R_b``."""
    Ra = np.asarray(R_a, dtype=float)
    Rb = np.asarray(R_b, dtype=float)
    return np.rad2deg(rotation_angle(np.swapaxes(Ra, -1, -2) @ Rb))


def translation_distance_mm(t_a: npt.ArrayLike, t_b: npt.ArrayLike) -> np.ndarray:
    """Euclidean distance between translations given in metres, returned in millimetres."""
    return 1000.0 * np.linalg.norm(
        np.asarray(t_a, dtype=float) - np.asarray(t_b, dtype=float), axis=-1
    )


def transform_distance(T_a: npt.ArrayLike, T_b: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Translation (mm) and rotation (deg) differences between two transforms of the same frames."""
    Ta = np.asarray(T_a, dtype=float)
    Tb = np.asarray(T_b, dtype=float)
    return (
        translation_distance_mm(Ta[..., :3, 3], Tb[..., :3, 3]),
        rotation_distance_deg(Ta[..., :3, :3], Tb[..., :3, :3]),
    )


# --------------------------------------------------------------------------- averaging


def _weights(n: int, weights: npt.ArrayLike | None) -> np.ndarray:
    if weights is None:
        return np.full(n, 1.0 / n)
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (n,):
        raise InputError(f"expected {n} weights, got {w.shape[0]}")
    if np.any(w < 0) or not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise InputError("weights must be finite, non-negative and not all zero")
    return w / w.sum()


def average_rotations(Rs: npt.ArrayLike, weights: npt.ArrayLike | None = None) -> np.ndarray:
    """Weighted average rotation (3, 3) of a stack (n, 3, 3).

    Markley et al. (2007), "Averaging Quaternions": the eigenvector of the
    largest eigenvalue of ``Σ wᵢ qᵢ qᵢᵀ``. Insensitive to quaternion signs;
    minimises the weighted sum of squared chordal distances.

    Raises
    ------
    DegenerateError
        When the average is not unique (e.g. two rotations 180° apart).
    """
    Rs = np.asarray(Rs, dtype=float).reshape(-1, 3, 3)
    if Rs.shape[0] == 0:
        raise InputError("cannot average an empty set of rotations")
    w = _weights(Rs.shape[0], weights)
    q = quat_xyzw_from_matrix(Rs)
    M = np.einsum("n,ni,nj->ij", w, q, q)
    vals, vecs = np.linalg.eigh(M)
    if vals[-1] - vals[-2] < 1e-12:
        raise DegenerateError(
            "rotation average is not unique: the rotations are spread symmetrically "
            "(e.g. 180° apart); remove outliers or average fewer rotations"
        )
    qm = vecs[:, -1]
    return matrix_from_quat_xyzw(qm)


def average_transforms(Ts: npt.ArrayLike, weights: npt.ArrayLike | None = None) -> np.ndarray:
    """Weighted average pose (4, 4): weighted mean translation and Markley rotation average."""
    Ts = np.asarray(Ts, dtype=float).reshape(-1, 4, 4)
    if Ts.shape[0] == 0:
        raise InputError("cannot average an empty set of transforms")
    w = _weights(Ts.shape[0], weights)
    return make_transform(average_rotations(Ts[:, :3, :3], w), w @ Ts[:, :3, 3])


# --------------------------------------------------------------------------- homographies


def homography_dlt(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Normalised DLT homography ``dst ~ H @ [src, 1]`` from (n, 2) point pairs, n >= 4."""
    src = np.asarray(src, float)
    dst = np.asarray(dst, float)
    if len(src) < 4:
        raise DegenerateError(f"a homography needs at least 4 points, got {len(src)}")

    def norm(p: np.ndarray) -> np.ndarray:
        c = p.mean(axis=0)
        s = np.sqrt(2) / (np.mean(np.linalg.norm(p - c, axis=1)) or 1.0)
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])

    Ts, Td = norm(src), norm(dst)
    a = np.c_[src, np.ones(len(src))] @ Ts.T
    b = np.c_[dst, np.ones(len(dst))] @ Td.T
    n = len(a)
    A = np.zeros((2 * n, 9))
    A[0::2, 0:3] = a
    A[0::2, 6:9] = -b[:, 0:1] * a
    A[1::2, 3:6] = a
    A[1::2, 6:9] = -b[:, 1:2] * a
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    if s[-2] < 1e-12 * s[0]:
        raise DegenerateError("points are collinear: no homography")
    Hn = Vt[-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2]
