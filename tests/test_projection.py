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
    uv, Jk, Jp = project("fisheye", k, poses, np.zeros(2, int), X, jacobians=True)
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
