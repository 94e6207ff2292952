"""The analytic projection Jacobians (calibkit._projection) against casadi's automatic
derivatives of the same camera models, and against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from calibkit._projection import project

MODELS = {
    "plumb_bob": [900.0, 905.0, 640.0, 360.0, -0.2, 0.1, 1e-3, -2e-3, -0.03],
    "rational": [900.0, 905.0, 640.0, 360.0, -0.2, 0.1, 1e-3, -2e-3, -0.03, 0.05, -0.02, 0.01],
    "fisheye": [290.0, 289.0, 400.0, 250.0, 0.02, -0.01, 0.004, -0.001],
}


def casadi_projection(model: str, k, pose, X):
    """The projection written as a casadi graph, with its automatic Jacobians."""
    import casadi as ca

    from calibkit._casadi import rotation_from_rotvec

    ks = ca.SX.sym("k", len(k))
    ps = ca.SX.sym("p", 6)
    Xs = ca.SX.sym("X", 3)
    Xc = rotation_from_rotvec(ps[0:3]) @ Xs + ps[3:6]
    x, y = Xc[0] / Xc[2], Xc[1] / Xc[2]
    if model == "fisheye":
        r = ca.sqrt(x * x + y * y)
        t = ca.atan(r)
        t2 = t * t
        td = t * (1 + t2 * (ks[4] + t2 * (ks[5] + t2 * (ks[6] + t2 * ks[7]))))
        xd, yd = x * td / r, y * td / r
    else:
        r2 = x * x + y * y
        rad = 1 + r2 * (ks[4] + r2 * (ks[5] + r2 * ks[8]))
        if model == "rational":
            rad = rad / (1 + r2 * (ks[9] + r2 * (ks[10] + r2 * ks[11])))
        xd = x * rad + 2 * ks[6] * x * y + ks[7] * (r2 + 2 * x * x)
        yd = y * rad + ks[6] * (r2 + 2 * y * y) + 2 * ks[7] * x * y
    uv = ca.vertcat(ks[0] * xd + ks[2], ks[1] * yd + ks[3])
    f = ca.Function("f", [ks, ps, Xs], [uv, ca.jacobian(uv, ks), ca.jacobian(uv, ps)])
    out = [f(k, p, x_) for p, x_ in zip(pose, X, strict=True)]
    return (np.array([np.asarray(o[i]) for o in out]) for i in range(3))


@pytest.mark.parametrize("model", sorted(MODELS))
def test_jacobians_match_casadi_autodiff(model):
    rng = np.random.default_rng(3)
    k = np.array(MODELS[model])
    V, n = 6, 300
    poses = np.c_[rng.normal(0, 0.6, (V, 3)), rng.normal(0, 0.1, (V, 2)), rng.uniform(0.4, 1.2, V)]
    poses[0, :3] = [2e-7, -1e-7, 0.0]  # the small-angle branch of the left Jacobian
    view = rng.integers(0, V, n)
    X = np.c_[rng.uniform(-0.3, 0.3, (n, 2)), np.zeros(n)]
    uv, Jk, Jp = project(model, k, poses, view, X, jacobians=True)
    uv0, Jk0, Jp0 = casadi_projection(model, k, poses[view], X)
    assert np.abs(uv - uv0[:, :, 0]).max() < 1e-9
    assert np.abs(Jk - Jk0).max() < 1e-9 * np.abs(Jk0).max()
    assert np.abs(Jp - Jp0).max() < 1e-8 * np.abs(Jp0).max()
    # residual-only evaluation gives the same pixels
    assert np.array_equal(project(model, k, poses, view, X)[0], uv)


def test_fisheye_jacobian_finite_at_the_optical_axis():
    """A corner on the optical axis (r = 0): the closed form has a 0/0 there, the limit
    must be used (finite differences agree)."""
    k = np.array(MODELS["fisheye"])
    poses = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
    X = np.array([[0.0, 0.0, 0.0], [1e-9, 0.0, 0.0]])
    _, Jk, Jp = project("fisheye", k, poses, np.zeros(2, int), X, jacobians=True)
    assert np.all(np.isfinite(Jp)) and np.all(np.isfinite(Jk))
    h = 1e-6
    for j in range(6):
        d = np.zeros(6)
        d[j] = h
        fd = (
            project("fisheye", k, poses + d, np.zeros(2, int), X)[0]
            - project("fisheye", k, poses - d, np.zeros(2, int), X)[0]
        ) / (2 * h)
        assert np.allclose(Jp[:, :, j], fd, atol=1e-4 * 290)


def casadi_handeye_reprojection(setup: str):
    """The hand-eye reprojection chain of calibkit.handeye._reprojection as a casadi graph."""
    import casadi as ca

    from calibkit._casadi import rotation_from_rotvec as rot

    p = ca.SX.sym("p", 18)
    Rb, tb = ca.SX.sym("Rb", 3, 3), ca.SX.sym("tb", 3)
    Rx0, tx0 = ca.SX.sym("Rx0", 3, 3), ca.SX.sym("tx0", 3)
    Rz0, tz0 = ca.SX.sym("Rz0", 3, 3), ca.SX.sym("tz0", 3)
    P, kk = ca.SX.sym("P", 3), ca.SX.sym("k", 4)
    Rx, tx = Rx0 @ rot(p[0:3]), Rx0 @ p[3:6] + tx0
    Rz, tz = Rz0 @ rot(p[6:9]), Rz0 @ p[9:12] + tz0
    Rm, tm = Rb @ rot(p[12:15]), Rb @ p[15:18] + tb
    if setup == "eye-in-hand":
        R1, t1 = Rm.T @ Rz, Rm.T @ (tz - tm)
    else:
        R1, t1 = Rm @ Rz, Rm @ tz + tm
    c = Rx.T @ (R1 @ P + t1 - tx)
    uv = ca.vertcat(kk[0] * c[0] / c[2] + kk[2], kk[1] * c[1] / c[2] + kk[3])
    return ca.Function("f", [p, Rb, tb, Rx0, tx0, Rz0, tz0, P, kk], [uv, ca.jacobian(uv, p)])


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_handeye_reprojection_jacobian_matches_casadi(setup):
    from calibkit.geometry import invert_transform, make_transform, matrix_from_rotvec
    from calibkit.handeye import _reprojection

    rng = np.random.default_rng(5 if setup == "eye-in-hand" else 6)
    n, m = 7, 60
    X0 = make_transform(matrix_from_rotvec([0.1, -0.2, 1.4]), [0.03, -0.05, 0.08])
    Tbe = make_transform(matrix_from_rotvec(rng.normal(0, 0.8, (n, 3))), rng.normal(0, 0.3, (n, 3)))
    # a board 0.6 m in front of the camera at station 0: Z = M X N
    N = make_transform(matrix_from_rotvec(rng.normal(0, 0.2, 3)), [0.02, -0.03, 0.6])
    M0 = Tbe[0] if setup == "eye-in-hand" else invert_transform(Tbe[0])
    Z0 = M0 @ X0 @ N
    x = rng.normal(0, 0.02, 12 + 6 * n)
    st = np.sort(rng.integers(0, n, m))
    P = np.c_[rng.uniform(-0.1, 0.1, (m, 2)), np.zeros(m)]
    kk = np.array([910.0, 908.0, 640.0, 360.0])
    uv, J = _reprojection(setup, x, st, Tbe, X0, Z0, P, kk, jacobian=True)
    f = casadi_handeye_reprojection(setup)
    for j in range(m):
        i = st[j]
        p = np.r_[x[:12], x[12 + 6 * i : 18 + 6 * i]]
        u0, J0 = f(
            p, Tbe[i, :3, :3], Tbe[i, :3, 3], X0[:3, :3], X0[:3, 3], Z0[:3, :3], Z0[:3, 3], P[j], kk
        )
        assert np.allclose(uv[j], np.asarray(u0).ravel(), atol=1e-8)
        J0 = np.asarray(J0)
        assert np.abs(J[j] - J0).max() < 1e-8 * np.abs(J0).max(), (j, np.abs(J[j] - J0).max())
