"""Board-point projection through a camera model, with analytic Jacobians, vectorised.

The intrinsics solver (and the image-input hand-eye refinement) evaluates, at every
Gauss–Newton step, each corner's pixel and its derivatives with respect to the camera's
intrinsics and its view's pose. Those derivatives are written out here in closed form
(numpy over all corners at once): for 14 000 corners they cost ~5 ms, where the
point-wise casadi graph this replaced took ~20 ms. ``tests/test_projection.py`` holds
them equal to casadi's automatic derivatives of the same expressions (to 1e-9 relative).

Parameter vectors follow :data:`calibkit.intrinsics.MODEL_PARAMS`:

- ``plumb_bob``: fx, fy, cx, cy, k1, k2, p1, p2, k3
- ``rational``: the same, then k4, k5, k6 (denominator 1 + k4 r² + k5 r⁴ + k6 r⁶)
- ``fisheye`` (Kannala–Brandt / OpenCV fisheye): fx, fy, cx, cy, k1, k2, k3, k4

A pose is ``[rotation vector (rad), translation]`` mapping board points into the camera
frame (``T_cam_board``); with ``view`` each point picks its row of ``poses``.
"""

from __future__ import annotations

import numpy as np

from calibkit.geometry import matrix_from_rotvec, skew


def left_jacobian(rvec: np.ndarray) -> np.ndarray:
    """SO(3) left Jacobians (V, 3, 3): ``d(R(ω) X)/dω = -[R(ω) X]× J_l(ω)``."""
    th = np.linalg.norm(rvec, axis=1)
    small = th < 1e-5
    t = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(t)) / t**2)
    b = np.where(small, 1.0 / 6.0 - th**2 / 120.0, (t - np.sin(t)) / t**3)
    W = skew(rvec)
    return np.eye(3) + a[:, None, None] * W + b[:, None, None] * (W @ W)


def _pinhole_distortion(
    model: str, k: np.ndarray, x: np.ndarray, y: np.ndarray, jacobians: bool
) -> tuple[np.ndarray, ...]:
    """Distorted normalised coordinates and, with ``jacobians``, d(xd, yd)/d(x, y)
    (n, 2, 2) and d(xd, yd)/d(distortion coefficients) (n, 2, nd)."""
    k1, k2, p1, p2, k3 = k[4:9]
    r2 = x * x + y * y
    num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    if model == "rational":
        k4, k5, k6 = k[9:12]
        den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    else:
        den = np.ones_like(r2)
    rad = num / den
    xy = x * y
    xd = x * rad + 2 * p1 * xy + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * xy
    if not jacobians:
        return xd, yd
    dnum = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d num / d r²
    if model == "rational":
        dden = k4 + r2 * (2 * k5 + 3 * k6 * r2)
        drad = (dnum * den - num * dden) / den**2
    else:
        drad = dnum
    Jd = np.empty((len(x), 2, 2))
    Jd[:, 0, 0] = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x
    Jd[:, 0, 1] = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
    Jd[:, 1, 0] = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
    Jd[:, 1, 1] = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x
    nd = len(k) - 4
    Jc = np.empty((len(x), 2, nd))
    r4 = r2 * r2
    powers = (r2, r4, r4 * r2)
    for col, p in zip((0, 1, 4), powers, strict=True):  # k1, k2, k3: d rad = r^2i / den
        Jc[:, 0, col] = x * p / den
        Jc[:, 1, col] = y * p / den
    Jc[:, 0, 2], Jc[:, 1, 2] = 2 * xy, r2 + 2 * y * y  # p1
    Jc[:, 0, 3], Jc[:, 1, 3] = r2 + 2 * x * x, 2 * xy  # p2
    if model == "rational":
        for col, p in zip((5, 6, 7), powers, strict=True):  # k4..k6: d rad = -rad r^2i / den
            Jc[:, 0, col] = -x * rad * p / den
            Jc[:, 1, col] = -y * rad * p / den
    return xd, yd, Jd, Jc


def _fisheye_distortion(
    k: np.ndarray, x: np.ndarray, y: np.ndarray, jacobians: bool
) -> tuple[np.ndarray, ...]:
    """Kannala–Brandt: θ = atan(r), θd = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸),
    (xd, yd) = (x, y) θd / r; the same outputs as :func:`_pinhole_distortion`."""
    k1, k2, k3, k4 = k[4:8]
    r2 = x * x + y * y
    r = np.sqrt(r2 + 1e-24)
    t = np.arctan(r)
    t2 = t * t
    poly = 1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))
    s = t * poly / r  # θd / r
    xd, yd = x * s, y * s
    if not jacobians:
        return xd, yd
    dtd = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))  # d θd / d θ
    # (ds/dr) / r, with its limit 2 (k1 - 1/3) at the optical axis (cancellation there)
    near = r < 1e-4
    rs = np.where(near, 1.0, r)
    q = np.where(near, 2 * (k1 - 1.0 / 3.0), (dtd / (1 + rs * rs) * rs - t * poly) / rs**3)
    Jd = np.empty((len(x), 2, 2))
    Jd[:, 0, 0] = s + x * x * q
    Jd[:, 0, 1] = x * y * q
    Jd[:, 1, 0] = x * y * q
    Jd[:, 1, 1] = s + y * y * q
    Jc = np.empty((len(x), 2, 4))
    tr = t / r
    for col in range(4):
        tr = tr * t2  # θ^(2i+1) / r
        Jc[:, 0, col] = x * tr
        Jc[:, 1, col] = y * tr
    return xd, yd, Jd, Jc


def project(
    model: str,
    k: np.ndarray,
    poses: np.ndarray,
    view: np.ndarray,
    X: np.ndarray,
    *,
    jacobians: bool = False,
) -> tuple[np.ndarray, ...]:
    """Pixels (n, 2) of board points ``X`` (n, 3) seen from ``poses[view]``; with
    ``jacobians`` also d(u, v)/dk (n, 2, nk) and d(u, v)/d(pose) (n, 2, 6), the pose
    columns ordered as the pose vector (rotation vector, then translation).

    Points at or behind the camera plane give non-finite or meaningless pixels, as the
    model does; callers check finiteness."""
    k = np.asarray(k, dtype=float)
    poses = np.asarray(poses, dtype=float).reshape(-1, 6)
    R = matrix_from_rotvec(poses[:, :3])
    RX = np.einsum("nij,nj->ni", R[view], X)
    Xc = RX + poses[view, 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        iz = 1.0 / Xc[:, 2]
        x, y = Xc[:, 0] * iz, Xc[:, 1] * iz
        if model == "fisheye":
            out = _fisheye_distortion(k, x, y, jacobians)
        else:
            out = _pinhole_distortion(model, k, x, y, jacobians)
    fx, fy, cx, cy = k[:4]
    uv = np.stack([fx * out[0] + cx, fy * out[1] + cy], axis=1)
    if not jacobians:
        return (uv,)
    _, _, Jd, Jc = out
    n = len(x)
    Jk = np.zeros((n, 2, len(k)))
    Jk[:, 0, 0], Jk[:, 1, 1] = out[0], out[1]
    Jk[:, 0, 2] = 1.0
    Jk[:, 1, 3] = 1.0
    Jk[:, 0, 4:] = fx * Jc[:, 0]
    Jk[:, 1, 4:] = fy * Jc[:, 1]
    # d(u, v)/d(x, y), then through the perspective division d(x, y)/dXc
    Jxy = Jd * np.array([fx, fy])[None, :, None]
    JX = np.empty((n, 2, 3))
    JX[:, :, 0] = Jxy[:, :, 0] * iz[:, None]
    JX[:, :, 1] = Jxy[:, :, 1] * iz[:, None]
    JX[:, :, 2] = -(Jxy[:, :, 0] * x[:, None] + Jxy[:, :, 1] * y[:, None]) * iz[:, None]
    Jp = np.empty((n, 2, 6))
    Jp[:, :, 3:] = JX
    Jp[:, :, :3] = -np.einsum("nij,njk->nik", JX @ skew(RX), left_jacobian(poses[:, :3])[view])
    return uv, Jk, Jp
