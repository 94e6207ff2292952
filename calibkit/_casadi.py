"""Small casadi expression helpers: the automatic-derivative reference the tests hold the
closed-form Jacobians (calibkit._projection, the hand-eye reprojection chain) to."""

from __future__ import annotations

from typing import Any


def rotation_from_rotvec(v: Any) -> Any:
    """Rodrigues' formula as a casadi SX 3x3 expression of a rotation vector ``v`` (rad).

    A tiny ``1e-24`` under the square root keeps the expression and its derivatives
    finite at ``v = 0`` (the rotations met in practice are never exactly zero).
    """
    import casadi as ca

    th2 = ca.dot(v, v)
    th = ca.sqrt(th2 + 1e-24)
    K = ca.vertcat(
        ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0)
    )
    return ca.SX.eye(3) + (ca.sin(th) / th) * K + ((1 - ca.cos(th)) / (th2 + 1e-24)) * (K @ K)
