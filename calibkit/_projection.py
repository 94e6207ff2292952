"""Board-point projection through a camera model, with analytic Jacobians, vectorised.

The intrinsics solver (and the image-input hand-eye refinement) evaluates, at every
Gauss–Newton step, each corner's pixel and its derivatives with respect to the camera's
intrinsics and its view's pose. Those derivatives are written out in closed form (numpy
over all corners at once; the distortion models and their derivatives are the camera's
own, :func:`calibkit.camera._model.brown_distortion` and ``kannala_brandt_distortion``): for 14 000 corners they cost ~5 ms, where the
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

from typing import Any

import numpy as np

from calibkit.camera._model import brown_distortion, kannala_brandt_distortion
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
        out: tuple[Any, ...]
        if model == "fisheye":
            out = kannala_brandt_distortion(k[4:8], x, y, jacobians=jacobians)
        else:
            d = np.zeros(8)
            d[: len(k) - 4] = k[4:]
            out = brown_distortion(d, x, y, jacobian=jacobians, coefficients=jacobians)
            if jacobians:  # the 2x2 packed; plumb_bob: only 5 coefficients are parameters
                J = np.stack(out[2], axis=-1).reshape(-1, 2, 2)
                out = (out[0], out[1], J, out[3][..., : len(k) - 4])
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
