"""Intrinsic calibration (Zhang): closed-form initialisation, robust refinement with exact
derivatives, outlier rejection, uncertainty, coverage and cross-validation.

1. Homographies per view (normalised DLT), Zhang's closed form for K from the
   absolute-conic constraints (zero skew imposed), extrinsics from each H.
2. Levenberg–Marquardt on the reprojection error of every corner over the
   intrinsics and all board poses. Jacobians are analytic (``calibkit._projection``,
   held equal to casadi's automatic derivatives by the tests); a Huber loss (IRLS)
   limits the pull of bad corners. It stops once a step is known to have landed within
   0.01σ of the optimum
   (``_landed``).
3. Iterative rejection: corners whose residual exceeds ``corner_threshold_sigma``
   times the robust noise estimate (Rayleigh median; never below
   ``corner_threshold_floor_px``), and whole views whose RMS
   exceeds ``view_threshold_ratio`` times the median view RMS, until nothing changes.
4. Variance components (``view_weights``): corner noise differs several-fold between
   views (near, sharp boards against far, tilted ones), so the inliers are refitted
   with each view weighted by 1/σ_v² of its own residuals (shrunk towards the pooled σ),
   re-estimated until no σ_v moves by 5 % (one or two refits). On rendered sets this halved the intrinsics error of hard sets and lowered
   it on clean ones (benchmarks/intrinsics_accuracy.py).
5. Covariance ``s² (JᵀWJ)⁻¹`` at the optimum (s² = weighted SSR / dof); 1σ of every
   parameter; projection uncertainty over the image; k-fold cross-validation of
   the focal length; coverage grid and view-tilt checks; a model check (would k3,
   or dropping it, change the fit?).

``calibrate_opencv`` runs ``cv2.calibrateCamera`` on the same observations: the
cross-check the tests compare against.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, overload

import numpy as np

from calibkit._blas import single_threaded_blas
from calibkit._projection import project
from calibkit._stats import median, median_axis1
from calibkit.camera import CameraModel
from calibkit.detect import ViewObservation
from calibkit.errors import ConvergenceError, DegenerateError, InputError
from calibkit.geometry import (
    homography_dlt,
    nearest_rotation,
    rotvec_from_matrix,
    transform_from_rotvec,
)
from calibkit.results import (
    CornerResiduals,
    Coverage,
    CrossValidation,
    IntrinsicsResult,
    ModelCheck,
    ProjectionUncertainty,
    RejectedCorner,
    RejectedView,
    ViewFit,
)

__all__ = [
    "CalibrationOptions",
    "IntrinsicsResult",
    "calibrate",
    "calibrate_opencv",
    "homography_dlt",
    "zhang_initial",
]

log = logging.getLogger(__name__)

MODEL_PARAMS = {
    "plumb_bob": ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"],
    "rational": ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
    "fisheye": ["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"],
}


# --------------------------------------------------------------------------- closed form


def _poses_from_homographies(K: np.ndarray, Hs: Sequence[np.ndarray]) -> list[np.ndarray]:
    """``T_cam_target`` of each board from its homography (board plane z = 0) and ``K``."""
    G = np.linalg.inv(K) @ np.asarray(Hs)  # (V, 3, 3): columns h1, h2, h3 up to scale
    h1, h2, h3 = G[:, :, 0], G[:, :, 1], G[:, :, 2]
    lam = 1.0 / np.linalg.norm(h1, axis=1)
    lam = np.where(lam * h3[:, 2] < 0, -lam, lam)  # the board in front of the camera
    r1, r2 = lam[:, None] * h1, lam[:, None] * h2
    R = nearest_rotation(np.stack([r1, r2, np.cross(r1, r2)], axis=2))
    T = np.tile(np.eye(4), (len(G), 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = lam[:, None] * h3
    return list(T)


def _focal_only(Hs: Sequence[np.ndarray]) -> np.ndarray | None:
    """Camera matrix with centred principal point and fx = fy from homographies in
    centred, normalised pixel coordinates: h1ᵀ ω h2 = 0 and h1ᵀ ω h1 = h2ᵀ ω h2 with
    ω = diag(1, 1, f²) give linear equations in 1/f². None when they have no positive solution."""
    A, b = [], []
    for H in Hs:
        h1, h2 = H[:, 0], H[:, 1]
        # (h1x h2x + h1y h2y) + f² h1z h2z = 0  →  (h1x h2x + h1y h2y) w + h1z h2z = 0, w = 1/f²
        A.append(h1[0] * h2[0] + h1[1] * h2[1])
        b.append(-h1[2] * h2[2])
        A.append(h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2)
        b.append(-(h1[2] ** 2 - h2[2] ** 2))
    a, bb = np.array(A), np.array(b)
    w = float(a @ bb / (a @ a)) if a @ a > 0 else 0.0
    if not w > 0:
        return None
    f = 1.0 / np.sqrt(w)
    return np.array([[f, 0, 0], [0, f, 0], [0, 0, 1.0]])


def _zhang_closed_form(Hs: Sequence[np.ndarray]) -> np.ndarray | None:
    """Zhang's camera matrix (zero skew imposed) from the absolute-conic constraints of the
    homographies in normalised pixels; None when it has no valid or plausible solution
    (square-ish pixels, principal point near the centre)."""

    def vij(H: np.ndarray, i: int, j: int) -> np.ndarray:
        hi, hj = H[:, i], H[:, j]
        return np.array(
            [
                hi[0] * hj[0],
                hi[0] * hj[1] + hi[1] * hj[0],
                hi[1] * hj[1],
                hi[2] * hj[0] + hi[0] * hj[2],
                hi[2] * hj[1] + hi[1] * hj[2],
                hi[2] * hj[2],
            ]
        )

    rows = []
    for H in Hs:
        rows.append(vij(H, 0, 1))
        rows.append(vij(H, 0, 0) - vij(H, 1, 1))
    rows.append(np.array([0.0, 1.0, 0, 0, 0, 0]) * 10.0)  # zero skew
    _, sv, Vt = np.linalg.svd(np.array(rows))
    B11, B12, B22, B13, B23, B33 = Vt[-1]
    den = B11 * B22 - B12**2
    if not (abs(den) > 1e-15 and B11 != 0 and sv[-2] > 1e-9 * sv[0]):
        return None
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    if not (lam / B11 > 0 and lam * B11 / den > 0):
        return None
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / den)
    u0 = -B13 * alpha**2 / lam
    # A closed form distorted by a strong lens, or from few views, can be far off;
    # keep it only if plausible (square-ish pixels, principal point near the centre).
    if 0.7 < beta / alpha < 1.4 and abs(u0) < 0.3 and abs(v0) < 0.3:
        return np.array([[alpha, 0, u0], [0, beta, v0], [0, 0, 1.0]])
    return None


def zhang_initial(
    views: Sequence[ViewObservation], image_size: tuple[int, int]
) -> tuple[list[tuple[np.ndarray, list[np.ndarray]]], list[float]]:
    """Closed-form starting points: Zhang's camera matrix (zero skew) and, as a second
    candidate, a centred principal point with one focal length fitted to the same
    homographies (robust when few or similar views make Zhang's estimate wander).

    Returns
    -------
    candidates : list of (K (3, 3), list of ``T_cam_target``), Zhang's first when plausible.
    tilts_deg : angle between each board normal and the optical axis (from a nominal
        camera, before solving).

    Raises
    ------
    DegenerateError
        Fewer than 3 views, or all boards nearly parallel to the image plane.
    """
    if len(views) < 3:
        raise DegenerateError(
            f"Zhang calibration needs at least 3 views with the board, got {len(views)}; record more views"
        )
    w, h = image_size
    # Work in normalised pixels for conditioning.
    s = 2.0 / (w + h)
    N = np.array([[s, 0, -s * (w - 1) / 2], [0, s, -s * (h - 1) / 2], [0, 0, 1]])
    K_nominal = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1]])  # f ≈ (w+h)/2 px, centred
    Hs = [N @ homography_dlt(v.object_points[:, :2], v.image_points) for v in views]
    tilts = [
        float(np.degrees(np.arccos(np.clip(abs(T[2, 2]), 0, 1))))
        for T in _poses_from_homographies(K_nominal, Hs)
    ]
    if max(tilts) < 3.0:
        raise DegenerateError(
            f"the boards are nearly parallel to the image plane in all {len(views)} views (largest tilt {max(tilts):.1f}°): "
            "focal length cannot be separated from distance; tilt the board 20–45° about both of its axes in different views"
        )

    Kz = _zhang_closed_form(Hs)
    Kns = [] if Kz is None else [Kz]
    Kf = _focal_only(Hs)
    if Kf is not None:
        Kns.append(Kf)
    if not Kns:
        if max(tilts) < 10.0:
            raise DegenerateError(
                f"the boards are nearly parallel to the image plane in all {len(views)} views (largest tilt "
                f"{max(tilts):.1f}°): focal length cannot be separated from distance; tilt the board 20–45° "
                "about both of its axes in different views"
            )
        # Strong distortion bends the homographies too much for the closed forms: start from
        # a few nominal focal lengths (centred principal point) and let the refinement choose.
        Kns = [np.diag([f, f, 1.0]) for f in (0.5, 0.8, 1.2, 2.0)]
    out = []
    for Kn in Kns:
        K = np.linalg.inv(N) @ Kn
        K /= K[2, 2]
        K[0, 1] = 0.0
        out.append((K, _poses_from_homographies(Kn, Hs)))
    return out, tilts


# --------------------------------------------------------------------------- residuals


class _Evaluator:
    """The projection of a fixed set of n board points (``X``, each in view ``view``)
    and its analytic Jacobians (:func:`calibkit._projection.project`)."""

    def __init__(self, model: str, X: np.ndarray, view: np.ndarray) -> None:
        self.model = model
        self.X = np.asarray(X, dtype=float).reshape(-1, 3)
        self.view = np.asarray(view)

    def residual_uv(self, k: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Projections (n, 2) with the views' poses (V, 6)."""
        return project(self.model, k, poses, self.view, self.X)[0]

    def full(self, k: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Projections (n, 2), d/dk (n, 2, nk), d/dpose (n, 2, 6)."""
        uv, Jk, Jp = project(self.model, k, poses, self.view, self.X, jacobians=True)
        return uv, Jk, Jp


# --------------------------------------------------------------------------- options and result


@dataclass(frozen=True)
class CalibrationOptions:
    """What to estimate and how robustly.

    ``fix_k3`` / ``zero_tangential`` / ``fix_aspect`` (fx = fy) /
    ``fix_principal_point`` hold those parameters at their initial value (0 for
    distortion, the closed-form estimate for the principal point).
    """

    model: str = "plumb_bob"
    fix_k3: bool = False
    zero_tangential: bool = False
    fix_aspect: bool = False
    fix_principal_point: bool = False
    huber_px: float = 1.0
    corner_threshold_sigma: float = 5.0
    corner_threshold_floor_px: float = 0.5
    view_threshold_ratio: float = 3.0
    view_threshold_floor_px: float = 0.5
    max_view_outlier_fraction: float = 0.3
    min_points_per_view: int = 6
    max_rejection_rounds: int = 6
    max_iterations: int = 100
    view_weights: bool = True  # weight each view by its own corner noise (variance components)
    cross_validation_folds: int = 5
    coverage_grid: tuple[int, int] = (8, 6)
    model_check: bool = True


# --------------------------------------------------------------------------- refinement


@dataclass
class _Problem:
    model: str
    k_full: np.ndarray  # initial/current full intrinsics vector
    free: np.ndarray  # bool mask of free intrinsics (after ties)
    tie_fy: bool
    views: list[ViewObservation]
    masks: list[np.ndarray]  # per view: inlier corners
    aspect: float = 1.0  # fy / fx when tie_fy
    view_sigma: np.ndarray | None = None  # per view: corner noise σ (px) weighting it; None: 1


def _k_from_x(prob: _Problem, xk: np.ndarray) -> np.ndarray:
    k = prob.k_full.copy()
    k[prob.free] = xk
    if prob.tie_fy:
        k[1] = k[0] * prob.aspect
    return k


def _dk_dx(prob: _Problem) -> np.ndarray:
    nk = prob.k_full.size
    idx = np.nonzero(prob.free)[0]
    P = np.zeros((nk, idx.size))
    P[idx, np.arange(idx.size)] = 1.0
    if prob.tie_fy:
        P[1, int(np.nonzero(idx == 0)[0][0])] = prob.aspect
    return P


@dataclass
class _Points:
    """The inlier corners of a problem, flattened: views are contiguous segments."""

    X: np.ndarray  # (n, 3) board points, m
    obs: np.ndarray  # (n, 2) observed pixels
    view: np.ndarray  # (n,) index into the problem's views
    point: np.ndarray  # (n,) index into that view's points
    starts: np.ndarray  # (n_views,) first row of each view's segment
    n_views: int
    w: np.ndarray  # (n,) weight of each corner's residual, 1 / σ² of its view


def _points(prob: _Problem) -> _Points:
    X, obs, vid, pid = [], [], [], []
    for i, (v, m) in enumerate(zip(prob.views, prob.masks, strict=True)):
        sel = np.nonzero(m)[0]
        X.append(v.object_points[sel])
        obs.append(v.image_points[sel])
        vid.append(np.full(sel.size, i))
        pid.append(sel)
    view = np.concatenate(vid)
    counts = np.bincount(view, minlength=len(prob.views))
    if np.any(counts == 0):
        raise DegenerateError("a view has no inlier corners left")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    vs = np.ones(len(prob.views)) if prob.view_sigma is None else np.asarray(prob.view_sigma)
    return _Points(
        np.concatenate(X),
        np.concatenate(obs),
        view,
        np.concatenate(pid),
        starts,
        len(prob.views),
        1.0 / vs[view] ** 2,
    )


def _residuals(
    ev: _Evaluator, prob: _Problem, pts: _Points, xk: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Residuals (n, 2) px at intrinsics ``xk`` (free part) and per-view poses (V, 6)."""
    return ev.residual_uv(_k_from_x(prob, xk), poses) - pts.obs


@dataclass
class _Blocks:
    """Per-view blocks of the normal equations over [free intrinsics x, 6 pose parameters
    per view]: the pose columns of a point touch only its own view, so ``JᵀWJ`` is an
    arrow matrix and each view contributes ``kk``, ``kp``, ``pp`` and ``gk``, ``gp``."""

    kk: np.ndarray  # (V, nkf, nkf)
    kp: np.ndarray  # (V, nkf, 6)
    pp: np.ndarray  # (V, 6, 6)
    gk: np.ndarray  # (V, nkf)  Jᵀ W r, intrinsics part
    gp: np.ndarray  # (V, 6)
    rr: np.ndarray  # (V,) Σ W r² per view

    def assemble(self) -> tuple[np.ndarray, np.ndarray]:
        V, nkf = self.kk.shape[0], self.kk.shape[1]
        A = np.zeros((nkf + 6 * V, nkf + 6 * V))
        g = np.zeros(nkf + 6 * V)
        A[:nkf, :nkf] = self.kk.sum(axis=0)
        g[:nkf] = self.gk.sum(axis=0)
        for v in range(V):
            c = nkf + 6 * v
            A[:nkf, c : c + 6] = self.kp[v]
            A[c : c + 6, :nkf] = self.kp[v].T
            A[c : c + 6, c : c + 6] = self.pp[v]
            g[c : c + 6] = self.gp[v]
        return A, g


def _blocks(
    ev: _Evaluator,
    prob: _Problem,
    pts: _Points,
    xk: np.ndarray,
    poses: np.ndarray,
    w: np.ndarray | None,
) -> tuple[np.ndarray, _Blocks]:
    """Residuals (n, 2) and the per-view blocks of the (weighted) normal equations."""
    uv, Jk, Jp = ev.full(_k_from_x(prob, xk), poses)
    r = uv - pts.obs
    Jx = Jk @ _dk_dx(prob)  # (n, 2, nkf)
    if w is not None:
        sw = np.sqrt(w)[:, None, None]
        Jx, Jp, rw = Jx * sw, Jp * sw, r * sw[:, :, 0]
    else:
        rw = r
    # Each view's rows of [Jx | Jp] are contiguous: one (2 n_v x (nkf + 6)) product per view.
    nkf, V = Jx.shape[2], pts.n_views
    J = np.concatenate([Jx, Jp], axis=2).reshape(-1, nkf + 6)
    rv = rw.reshape(-1)
    bounds = np.append(pts.starts, len(r)) * 2
    M = np.empty((V, nkf + 6, nkf + 6))
    gv = np.empty((V, nkf + 6))
    for v in range(V):
        Jv, rvv = J[bounds[v] : bounds[v + 1]], rv[bounds[v] : bounds[v + 1]]
        M[v] = Jv.T @ Jv
        gv[v] = Jv.T @ rvv
    return r, _Blocks(
        kk=M[:, :nkf, :nkf],
        kp=M[:, :nkf, nkf:],
        pp=M[:, nkf:, nkf:],
        gk=gv[:, :nkf],
        gp=gv[:, nkf:],
        rr=np.add.reduceat(np.sum(rw * rw, axis=1), pts.starts),
    )


def _normal_equations(
    ev: _Evaluator,
    prob: _Problem,
    pts: _Points,
    xk: np.ndarray,
    poses: np.ndarray,
    w: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Residuals (n, 2), ``JᵀWJ`` and ``JᵀWr`` over [free intrinsics, 6 per view]."""
    r, b = _blocks(ev, prob, pts, xk, poses, w)
    A, g = b.assemble()
    return r, A, g


def _evaluate(prob: _Problem, k: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, _Points]:
    """Residuals (n, 2) at full intrinsics ``k``."""
    pts = _points(prob)
    ev = _Evaluator(prob.model, pts.X, pts.view)
    return _residuals(ev, prob, pts, k[prob.free], poses), pts


def _evaluate_blocks(
    prob: _Problem, k: np.ndarray, poses: np.ndarray
) -> tuple[np.ndarray, _Blocks, _Points]:
    """Residuals (n, 2) and the per-view normal-equation blocks at ``k`` (weighted by the
    views' noise when the problem has it; no robust loss)."""
    pts = _points(prob)
    ev = _Evaluator(prob.model, pts.X, pts.view)
    r, b = _blocks(ev, prob, pts, k[prob.free], poses, pts.w)
    return r, b, pts


# Marquardt damping starts small (the problem is nearly linear once started: with 1e-3 and
# slow decrease, the correlated distortion terms crept for 10 iterations instead of 3);
# iterations stop when a step has landed at the optimum (``_landed``; χ² is the cost in
# units of the residual variance).
_LM_LAMBDA0 = 1e-7
_LM_DOWN = 10.0
_LM_TOL_CHI2 = 1e-4


def _landed(c_old: float, c_new: float, predicted: float, m: int) -> bool:
    """Whether a Gauss–Newton step from cost ``c_old`` to ``c_new`` (``m`` residuals),
    whose quadratic model predicted a decrease ``predicted``, ended at the optimum.

    True when the step gained nothing (Δχ² < _LM_TOL_CHI2), or when the model predicted
    its gain well: the point left from the optimum is then ~3 |1 - ρ| · |step| (in σ,
    |step| = √Δχ²), required below 0.01σ — another Jacobian would only confirm it."""
    gain = (c_old - c_new) * m / max(c_new, 1e-300)
    if gain < _LM_TOL_CHI2:
        return gain > -_LM_TOL_CHI2
    rho = (c_old - c_new) / predicted if predicted > 0 else 0.0
    return gain < 10.0 and 3.0 * abs(1.0 - rho) * np.sqrt(gain) < 0.01


def _lm(
    prob: _Problem,
    xk: np.ndarray,
    poses: np.ndarray,
    *,
    huber_px: float,
    max_iter: int,
    prior: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Levenberg–Marquardt with Huber IRLS weights on each corner's 2D residual.

    ``prior`` = (cost before, predicted decrease) when the start is the result of a
    Gauss–Newton step the caller took: if the start's cost confirms the prediction
    (``_landed``), it is returned without a Jacobian."""

    pts = _points(prob)

    def weights(r: np.ndarray) -> np.ndarray:
        e = np.linalg.norm(r, axis=1)
        return pts.w * np.where(e <= huber_px, 1.0, huber_px / np.maximum(e, 1e-300))

    def cost(r: np.ndarray) -> float:
        e = np.linalg.norm(r, axis=1)
        h = np.where(e <= huber_px, 0.5 * e**2, huber_px * (e - 0.5 * huber_px))
        return float(np.sum(pts.w * h))

    ev = _Evaluator(prob.model, pts.X, pts.view)
    nkf = xk.size
    x = np.concatenate([xk, poses.reshape(-1)])
    r = _residuals(ev, prob, pts, x[:nkf], x[nkf:].reshape(-1, 6))
    c = cost(r)
    lam = _LM_LAMBDA0
    it = 0
    m = r.size  # residual count: Δχ² of a step ≈ Δcost · m / cost
    converged = prior is not None and np.isfinite(c) and _landed(prior[0], c, prior[1], m)
    while it < max_iter and not converged:
        it += 1
        _, A, g = _normal_equations(ev, prob, pts, x[:nkf], x[nkf:].reshape(-1, 6), weights(r))
        D = np.diag(np.maximum(np.diag(A), 1e-12))
        improved = False
        step = np.zeros_like(x)
        for _ in range(12):
            try:
                step = -np.linalg.solve(A + lam * D, g)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            predicted = -(g @ step + 0.5 * step @ A @ step)  # decrease of the quadratic model
            if predicted * m < _LM_TOL_CHI2 * max(c, 1e-300):
                converged = True  # at the optimum up to rounding: nothing left to gain
                break
            xn = x + step
            rn = _residuals(ev, prob, pts, xn[:nkf], xn[nkf:].reshape(-1, 6))
            cn = cost(rn)
            if np.isfinite(cn) and cn <= c:
                converged = _landed(c, cn, predicted, m)
                x, r, c = xn, rn, cn
                lam = max(lam / _LM_DOWN, 1e-15)
                improved = True
                break
            lam *= 5
        if not improved or np.linalg.norm(step) < 1e-12 * (1 + np.linalg.norm(x)):
            break
    if not np.isfinite(c):
        raise ConvergenceError("intrinsics refinement diverged (non-finite reprojection error)")
    return x[:nkf], x[nkf:].reshape(-1, 6), {"iterations": it, "cost": c}


def _initial_k(model: str, K: np.ndarray) -> np.ndarray:
    k = np.zeros(len(MODEL_PARAMS[model]))
    k[:4] = [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]
    return k


def _free_mask(model: str, opts: CalibrationOptions, *, stage: int) -> np.ndarray:
    names = MODEL_PARAMS[model]
    free = np.ones(len(names), dtype=bool)
    if opts.fix_aspect:
        free[1] = False
    if opts.fix_principal_point:
        free[2:4] = False
    if model != "fisheye":
        if opts.zero_tangential:
            free[6:8] = False
        if opts.fix_k3:
            free[8] = False
        if stage == 1:  # first pass: k1, k2 only
            free[6:] = False
    elif stage == 1:
        free[6:] = False
    return free


def _solve(
    views: list[ViewObservation],
    masks: list[np.ndarray],
    model: str,
    opts: CalibrationOptions,
    k0: np.ndarray,
    poses0: np.ndarray,
    *,
    stages: tuple[int, ...] = (2,),
    max_iter: int | None = None,
    view_sigma: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, _Problem, dict[str, Any]]:
    """LM from (k0, poses0); stage 1 frees only k1, k2 of the distortion, stage 2 all;
    residuals weighted by 1 / ``view_sigma``² of their view when given."""
    k = k0.copy()
    poses = poses0.copy()
    info: dict[str, Any] = {}
    for stage in stages:
        prob = _Problem(
            model=model,
            k_full=k.copy(),
            free=_free_mask(model, opts, stage=stage),
            tie_fy=opts.fix_aspect,
            views=views,
            masks=masks,
            aspect=k[1] / k[0] if opts.fix_aspect else 1.0,
            view_sigma=view_sigma,
        )
        xk, poses, info = _lm(
            prob,
            k[prob.free],
            poses,
            huber_px=opts.huber_px,
            max_iter=max_iter or opts.max_iterations,
        )
        k = _k_from_x(prob, xk)
    return k, poses, prob, info


#: Noise inflation of a residual minus the median of its 8 neighbours' (Gaussian noise).
DETREND_INFLATION = float(np.sqrt(1 + np.pi / 16))


def _view_noise(r: np.ndarray, pts: _Points, prior_dof: float = 10.0) -> np.ndarray:
    """Per-view corner noise σ (px per coordinate) from residuals: each view's sum of
    squares over its 2 n - 6 degrees of freedom, shrunk towards the pooled σ with
    ``prior_dof`` pseudo-observations (a view of 12 corners does not get a weight from 18
    residuals alone). The residuals are first detrended (:func:`_detrended`, rescaled by
    the √(1 + π/2k) the neighbours' median adds): a smooth residual field is model error,
    not corner noise, and must not down-weight the close, wide views that carry the
    distortion."""
    r = _detrended(r, pts) / DETREND_INFLATION
    ss = np.bincount(pts.view, weights=np.sum(r**2, axis=1), minlength=pts.n_views)
    dof = np.maximum(2 * np.bincount(pts.view, minlength=pts.n_views) - 6, 1)
    pooled = ss.sum() / dof.sum()
    return np.sqrt((ss + prior_dof * pooled) / (dof + prior_dof))


def _camera_from_k(
    model: str, k: np.ndarray, size: tuple[int, int], name: str = "camera"
) -> CameraModel:
    K = np.array([[k[0], 0.0, k[2]], [0.0, k[1], k[3]], [0.0, 0.0, 1.0]])
    return CameraModel(K=K, dist=k[4:], model=model, width=size[0], height=size[1], name=name)


def _pose6(T: np.ndarray) -> np.ndarray:
    return np.concatenate([rotvec_from_matrix(T[:3, :3]), T[:3, 3]])


def _T(p6: np.ndarray) -> np.ndarray:
    """``T`` from a 6-vector [rotation vector (rad), translation (m)]."""
    return transform_from_rotvec(p6[:3], p6[3:])


# --------------------------------------------------------------------------- the steps


@dataclass
class _Fit:
    """What the steps of :func:`calibrate` hand on: the usable views with their inlier
    masks, which of them are still in (``active``), the intrinsics ``k``, every usable
    view's pose (``poses``, 6 each) and what has been rejected so far."""

    usable: list[ViewObservation]
    masks: list[np.ndarray]
    k: np.ndarray
    poses: np.ndarray
    active: list[int]
    rejected_views: list[RejectedView]
    rejected_corners: list[RejectedCorner] = field(default_factory=list)
    flagged_kept: dict[str, RejectedView] = field(default_factory=dict)
    prob: _Problem | None = None
    view_sigma: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def views(self) -> list[ViewObservation]:
        return [self.usable[i] for i in self.active]

    @property
    def view_masks(self) -> list[np.ndarray]:
        return [self.masks[i] for i in self.active]


def _usable_views(
    views: Sequence[ViewObservation], opts: CalibrationOptions
) -> tuple[list[ViewObservation], list[RejectedView]]:
    """Views with enough points to take part, and the others as rejections."""
    need = max(opts.min_points_per_view, 4)
    usable = [v for v in views if v.n_points >= need]
    rejected = [
        RejectedView(v.name, None, f"only {v.n_points} points (need {opts.min_points_per_view})")
        for v in views
        if v.n_points < need
    ]
    if len(usable) < 3:
        raise DegenerateError(
            f"{len(usable)} usable view(s) with the target (need at least 3); record more views with the whole board visible"
        )
    return usable, rejected


def _initial_fit(
    usable: list[ViewObservation], image_size: tuple[int, int], opts: CalibrationOptions
) -> tuple[np.ndarray, np.ndarray]:
    """Intrinsics and poses from the closed-form starts, each refined once (k1, k2 free);
    the lowest cost wins."""
    starts, _ = zhang_initial(usable, image_size)
    masks = [np.ones(v.n_points, dtype=bool) for v in usable]
    # The detector's own corner noise (lattice third differences), when it measured it.
    lattice = [v.lattice_rms_px for v in usable if v.lattice_rms_px is not None]
    noise = median(lattice) if lattice else float("nan")
    n_corners = sum(v.n_points for v in usable)
    best = None
    for K0, poses_T in starts:
        p0 = np.array([_pose6(T) for T in poses_T])
        try:
            kc, pc, _, info = _solve(
                usable, masks, opts.model, opts, _initial_k(opts.model, K0), p0, stages=(1,)
            )
        except ConvergenceError:
            continue
        if best is None or info["cost"] < best[2]:
            best = (kc, pc, info["cost"])
        # A start that already fits the corners to twice the detector's noise (the fit's σ
        # is ~1.3x the lattice estimate) leaves no room for a better minimum: skip the rest.
        if np.sqrt(info["cost"] / n_corners) <= 2 * noise:
            break
    if best is None:
        raise ConvergenceError("intrinsics refinement diverged from every closed-form start")
    return best[0], best[1]


def _rejection_round(fit: _Fit, opts: CalibrationOptions) -> tuple[bool, float]:
    """Refit the active views, then reject corners beyond the robust threshold and views
    that stand out. Returns whether anything changed and the largest residual kept (px)."""
    k, P, prob, _ = _solve(
        fit.views, fit.view_masks, opts.model, opts, fit.k, fit.poses[fit.active]
    )
    fit.k, fit.prob = k, prob
    fit.poses[fit.active] = P
    r, pts = _evaluate(prob, k, P)
    va, pa = pts.view, pts.point
    e = np.linalg.norm(r, axis=1)
    sigma = median(e) / float(np.sqrt(2 * np.log(2)))
    thr = max(opts.corner_threshold_sigma * sigma, opts.corner_threshold_floor_px)
    # A corner is an outlier when it is far off *and* off the residual field of its
    # neighbours on the board: a model still short at the periphery (wide fisheye views)
    # leaves a smooth field there that is no reason to drop corners.
    # The threshold also scales with the noise of the corner's own neighbourhood (its
    # board neighbours in the view): close views of a wide lens have noisier corners.
    dv, local = _detrended(r, pts, with_scale=True)
    de = np.linalg.norm(dv, axis=1)
    sigma_d = median(de) / float(np.sqrt(2 * np.log(2)))
    thr_d = max(opts.corner_threshold_sigma * sigma_d, opts.corner_threshold_floor_px)
    thr_j = np.maximum(thr, opts.corner_threshold_sigma * local)
    out = np.nonzero((e > thr_j) & (de > thr_d))[0]
    for j in out:
        vi = fit.active[va[j]]
        fit.masks[vi][pa[j]] = False
        fit.rejected_corners.append(
            RejectedCorner(fit.usable[vi].name, int(fit.usable[vi].ids[pa[j]]), float(e[j]))
        )
    keep = np.ones(len(e), bool)
    keep[out] = False  # judge views on the corners that survive this round
    n = len(fit.active)

    def rms(x: np.ndarray) -> np.ndarray:
        return np.array(
            [np.sqrt(np.mean(x[(va == i) & keep] ** 2)) if np.any((va == i) & keep) else np.inf for i in range(n)]
        )  # fmt: skip

    dropped = _drop_views(fit, rms(e), opts, rms(de))
    return bool(out.size) or dropped, float(np.max(e[keep]))


@overload
def _detrended(
    r: np.ndarray, pts: _Points, k: int = ..., *, with_scale: Literal[False] = ...
) -> np.ndarray: ...
@overload
def _detrended(
    r: np.ndarray, pts: _Points, k: int = ..., *, with_scale: Literal[True]
) -> tuple[np.ndarray, np.ndarray]: ...
def _detrended(
    r: np.ndarray, pts: _Points, k: int = 8, *, with_scale: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Each corner's residual minus the coordinate-wise median residual of its ``k``
    nearest neighbours on the board in the same view (itself excluded): what a smooth
    residual field (a model short at the periphery, a slightly bent board) does not
    explain. Views with fewer than k + 1 corners keep their residuals. ``with_scale``:
    also the neighbours' noise σ per corner (median residual norm / 1.1774, px)."""
    out = r.copy()
    e = np.linalg.norm(r, axis=1)
    scale = np.zeros(len(r))
    rows_all, nb_all = [], []
    for i in range(pts.n_views):
        rows = np.flatnonzero(pts.view == i)
        if len(rows) <= k:
            continue
        rows_all.append(rows)
        nb_all.append(rows[_board_neighbours(pts.X[rows, :2].tobytes(), k)])
    if rows_all:
        rows, nb = np.concatenate(rows_all), np.concatenate(nb_all)
        out[rows] = r[rows] - median_axis1(r[nb])
        scale[rows] = median_axis1(e[nb]) / float(np.sqrt(2 * np.log(2)))
    return (out, scale) if with_scale else out


@functools.lru_cache(maxsize=256)
def _board_neighbours(board_xy: bytes, k: int) -> np.ndarray:
    """Indices (n, k) of each point's k nearest points (itself excluded) among the board
    coordinates ``board_xy`` (the bytes of an (n, 2) float array). Memoised: the views
    of a board mostly hold the same corners, and every rejection round asks again."""
    B = np.frombuffer(board_xy).reshape(-1, 2)
    d2 = np.sum((B[:, None, :] - B[None, :, :]) ** 2, axis=2)  # a board has < 10^4 corners
    np.fill_diagonal(d2, np.inf)
    nb = np.argpartition(d2, k - 1, axis=1)[:, :k]
    nb.setflags(write=False)
    return nb


def _drop_views(
    fit: _Fit,
    view_rms: np.ndarray,
    opts: CalibrationOptions,
    detrended_rms: np.ndarray | None = None,
) -> bool:
    """Drop active views whose RMS stands out (and, given ``detrended_rms``, whose residuals
    a smooth field does not explain either: a close, image-filling view of a wide lens has
    larger but smooth residuals and is the most informative one), that have too few
    inliers left or too large a share of outliers — unless fewer than 3 views would remain:
    then they are kept and listed in ``flagged_kept``. Returns whether views were dropped."""
    med = median(view_rms)
    med_d = median(detrended_rms) if detrended_rms is not None else 0.0
    reasons = {}
    for i, vi in enumerate(fit.active):
        m_i = fit.masks[vi]
        rough = detrended_rms is None or detrended_rms[i] > max(
            opts.view_threshold_ratio * med_d, opts.view_threshold_floor_px
        )
        if (
            view_rms[i] > max(opts.view_threshold_ratio * med, opts.view_threshold_floor_px)
            and rough
        ):
            reasons[i] = (
                f"view RMS {view_rms[i]:.3f} px > {opts.view_threshold_ratio:g} x median {med:.3f} px"
            )
        elif 1 - m_i.mean() > opts.max_view_outlier_fraction:
            reasons[i] = (
                f"{100 * (1 - m_i.mean()):.0f} % of its corners are outliers (> "
                f"{100 * opts.max_view_outlier_fraction:.0f} %): an inconsistent view"
            )
        elif m_i.sum() < opts.min_points_per_view:
            reasons[i] = f"only {int(m_i.sum())} inlier points left"
    if not reasons:
        return False
    judged = {
        i: RejectedView(fit.usable[fit.active[i]].name, float(view_rms[i]), why)
        for i, why in reasons.items()
    }
    if len(fit.active) - len(reasons) < 3:
        fit.flagged_kept.update({r.name: r for r in judged.values()})
        return False
    fit.rejected_views.extend(judged[i] for i in sorted(judged))
    fit.active = [a for j, a in enumerate(fit.active) if j not in reasons]
    return True


def _final_fit(
    fit: _Fit, opts: CalibrationOptions, changed: bool, max_kept_px: float
) -> np.ndarray:
    """The least-squares fit the covariance assumes: a plain polish on the inliers, or,
    with view weights, refits with each view weighted by 1/σ² of its own residuals
    (variance components) until no view's σ moves by 5 %. Returns the active poses."""
    plain = dataclasses.replace(opts, huber_px=1e6)
    vs, ms = fit.views, fit.view_masks
    P = fit.poses[fit.active]
    assert fit.prob is not None
    if len(fit.prob.views) != len(vs):  # the last allowed round dropped views: refit them
        fit.k, P, fit.prob, _ = _solve(vs, ms, opts.model, opts, fit.k, P)
    if not opts.view_weights:
        # When every inlier residual is inside the Huber threshold the robust optimum
        # already is the least-squares one.
        if changed or max_kept_px > opts.huber_px:
            fit.k, P, fit.prob, _ = _solve(vs, ms, opts.model, plain, fit.k, P)
        return P
    # Corner noise differs by 4x between near, sharp boards and far, tilted ones: each
    # view's corners are weighted by 1/σ² of that view's own residuals (one or two refits).
    for _ in range(3):
        r_, pts_ = _evaluate(fit.prob, fit.k, P)
        new_sigma = _view_noise(r_, pts_)
        if fit.view_sigma is not None and np.max(np.abs(new_sigma / fit.view_sigma - 1)) < 0.05:
            break
        fit.view_sigma = new_sigma
        fit.k, P, fit.prob, _ = _solve(
            vs, ms, opts.model, plain, fit.k, P, view_sigma=fit.view_sigma
        )
    return P


@dataclass
class _Covariance:
    """The fit at its optimum: residuals, normal-equation blocks, covariances."""

    e2: np.ndarray  # (n, 2) px
    pts: _Points
    blocks: _Blocks
    cov_x: np.ndarray  # free intrinsics + 6 per view
    cov_k: np.ndarray  # full intrinsics vector
    ssr: float
    dof: int


def _covariance(prob: _Problem, k: np.ndarray, P: np.ndarray) -> _Covariance:
    """``s² (JᵀWJ)⁻¹`` at the optimum, s² the weighted SSR over the degrees of freedom."""
    e2, blocks, pts = _evaluate_blocks(prob, k, P)
    JtJ, _ = blocks.assemble()
    m, n = 2 * e2.shape[0], JtJ.shape[0]
    dof = m - n
    if dof <= 0:
        raise DegenerateError(f"{m // 2} points cannot determine {n} parameters; record more views")
    s2 = float(blocks.rr.sum()) / dof  # weighted: ≈ 1 when the views' σ are right
    try:
        cov_x = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        raise DegenerateError(
            "the normal equations are singular: the views do not determine every parameter"
        ) from None
    nkf = int(prob.free.sum())
    Pm = _dk_dx(prob)
    return _Covariance(
        e2, pts, blocks, cov_x, Pm @ cov_x[:nkf, :nkf] @ Pm.T, float(np.sum(e2**2)), dof
    )


def _view_fits(
    vs: list[ViewObservation],
    va: np.ndarray,
    e: np.ndarray,
    P: np.ndarray,
    view_sigma: np.ndarray | None,
) -> tuple[ViewFit, ...]:
    out = []
    for i, v in enumerate(vs):
        sel = va == i
        T = _T(P[i])
        out.append(
            ViewFit(
                name=v.name,
                rms_px=float(np.sqrt(np.mean(e[sel] ** 2))),
                n_points=int(sel.sum()),
                method=v.method,
                sigma_px=None if view_sigma is None else float(view_sigma[i]),
                tilt_deg=float(np.degrees(np.arccos(np.clip(abs(T[2, 2]), 0, 1)))),
                T_cam_target=T,
            )
        )
    return tuple(out)


# --------------------------------------------------------------------------- public API


@single_threaded_blas
def calibrate(
    views: Sequence[ViewObservation],
    image_size: tuple[int, int],
    *,
    options: CalibrationOptions | None = None,
    camera_name: str = "camera",
    progress: Callable[[str], None] | None = None,
) -> IntrinsicsResult:
    """Calibrate a camera from target observations.

    Parameters
    ----------
    views : sequence of ViewObservation
        One per image (at least 3 with enough non-collinear points).
    image_size : (width, height)
        Pixels.

    Returns
    -------
    IntrinsicsResult
        Views that the rejection flags but that cannot go without leaving fewer than 3
        are kept, listed in ``flagged_views_kept`` and named in a warning.

    Raises
    ------
    DegenerateError
        Fewer than 3 usable views, all boards frontal, more parameters than points.
    ConvergenceError
        The refinement diverged from every start.
    """
    opts = options or CalibrationOptions()
    if opts.model not in MODEL_PARAMS:
        raise InputError(f"unknown model {opts.model!r}; use plumb_bob, rational or fisheye")
    if opts.max_rejection_rounds < 1:
        raise InputError("max_rejection_rounds must be at least 1 (the first round is the fit)")
    say = progress or (lambda s: None)
    usable, rejected = _usable_views(views, opts)
    say("closed-form initialisation")
    k, poses = _initial_fit(usable, image_size, opts)
    fit = _Fit(usable, [np.ones(v.n_points, dtype=bool) for v in usable], k, poses,
               list(range(len(usable))), rejected)  # fmt: skip
    say("refinement")
    for round_ in range(opts.max_rejection_rounds):
        changed, max_kept_px = _rejection_round(fit, opts)
        if not changed:
            break
        log.info("rejection round %d: %d corners, %d views rejected so far",
                 round_ + 1, len(fit.rejected_corners), len(fit.rejected_views))  # fmt: skip
    k_eq, P_eq = fit.k.copy(), fit.poses[fit.active].copy()
    P = _final_fit(fit, opts, changed, max_kept_px)
    assert fit.prob is not None
    cov = _covariance(fit.prob, fit.k, P)
    if opts.view_weights and fit.view_sigma is not None:
        P, cov = _check_view_weights(fit, opts, cov, P, k_eq, P_eq)
    return _assemble(fit, P, cov, image_size, opts, camera_name, say)


#: χ²₄ 99.9 %: the bound on how far the view weights may move (fx, fy, cx, cy), in units
#: of the weighted fit's own covariance, before they are judged to fit model error.
VIEW_WEIGHT_SHIFT_CHI2 = 18.47


def _check_view_weights(
    fit: _Fit,
    opts: CalibrationOptions,
    cov: _Covariance,
    P: np.ndarray,
    k_eq: np.ndarray,
    P_eq: np.ndarray,
) -> tuple[np.ndarray, _Covariance]:
    """Per-view noise weights are right when the views differ in corner noise only. When
    they move the focal lengths and principal point beyond the weighted fit's own
    uncertainty, the views disagree systematically (a model short of the lens — wide
    fisheye peripheries — or a bent board) and the weights would hand the answer to the
    sharpest views: calibrate with equal weights instead, and say so."""
    d = (fit.k - k_eq)[:4]
    C = cov.cov_k[:4, :4]
    try:
        m2 = float(d @ np.linalg.solve(C, d))
    except np.linalg.LinAlgError:
        return P, cov
    if not m2 > VIEW_WEIGHT_SHIFT_CHI2:
        return P, cov
    vs = fit.view_sigma
    assert vs is not None
    sig = np.sqrt(np.diag(C))
    j = int(np.argmax(np.abs(d) / sig))
    name = ("fx", "fy", "cx", "cy")[j]
    fit.notes.append(
        f"per-view noise weights (σ {vs.min():.2f}–{vs.max():.2f} px) moved {name} by "
        f"{d[j]:+.2f} px ({abs(d[j]) / sig[j]:.1f}σ): the views disagree beyond their corner "
        "noise (model error, not noise) — calibrated with equal weights, as OpenCV does"
    )
    fit.view_sigma = None
    plain = dataclasses.replace(opts, huber_px=1e6)
    fit.k, P, fit.prob, _ = _solve(fit.views, fit.view_masks, opts.model, plain, k_eq, P_eq)
    return P, _covariance(fit.prob, fit.k, P)


def _assemble(
    fit: _Fit,
    P: np.ndarray,
    cov: _Covariance,
    image_size: tuple[int, int],
    opts: CalibrationOptions,
    camera_name: str,
    say: Callable[[str], None],
) -> IntrinsicsResult:
    """The result of a finished fit, with its analyses: coverage, projection
    uncertainty, cross-validation, model check and warnings."""
    prob, k, vs, ms = fit.prob, fit.k, fit.views, fit.view_masks
    assert prob is not None
    e = np.linalg.norm(cov.e2, axis=1)
    names = MODEL_PARAMS[opts.model]
    std = {nm: float(np.sqrt(max(cov.cov_k[i, i], 0.0))) for i, nm in enumerate(names)}
    camera = _camera_from_k(opts.model, k, image_size, camera_name)
    per_view = _view_fits(vs, cov.pts.view, e, P, fit.view_sigma)
    image_points = np.concatenate([v.image_points[mm] for v, mm in zip(vs, ms, strict=True)])
    rms_px, n_points = float(np.sqrt(np.mean(e**2))), int(cov.e2.shape[0])
    say("coverage and checks")
    cv = None
    if opts.cross_validation_folds >= 2 and len(vs) >= 4:
        say("cross-validation")
        cv = _cross_validate(prob, cov.blocks, k, P, opts.cross_validation_folds)
    mc = None
    if opts.model_check and opts.model == "plumb_bob":
        say("model check")
        mc = _model_check(vs, ms, opts, *_k3_start(prob, k, P, cov.cov_x, opts),
                          rms_px, n_points, k, std, fit.view_sigma)  # fmt: skip
    coverage = _coverage(image_points, image_size, opts)
    flagged = tuple(fit.flagged_kept.values())
    scale = _validated_scale(cv, std)
    wider = _wider_model_note(vs, ms, opts, camera, k, P, cv)
    return IntrinsicsResult(
        camera=camera,
        rms_px=rms_px,
        sigma_px=float(np.sqrt(cov.ssr / cov.dof)),  # per-coordinate corner noise σ̂ (all views)
        n_points=n_points,
        param_names=tuple(names),
        params=k,
        std=std,
        covariance=cov.cov_k,
        per_view=per_view,
        rejected_views=tuple(fit.rejected_views),
        flagged_views_kept=flagged,
        rejected_corners=tuple(fit.rejected_corners),
        coverage=coverage,
        cross_validation=cv,
        model_check=mc,
        projection_uncertainty=_projection_uncertainty(camera, k, cov.cov_k, per_view),
        warnings=(*fit.notes, *_warnings(camera, coverage, per_view, fit.rejected_views, flagged, mc, cv, std, rms_px), *wider),
        options=dataclasses.asdict(opts),
        residuals=CornerResiduals(cov.pts.view, cov.pts.point, cov.e2, image_points),
        sigma_scale=scale,
    )  # fmt: skip


#: A pinhole calibration whose horizontal field of view is at least this (deg) is also
#: tried with the fisheye model, on the same corners, to compare held-out RMS.
WIDE_FOV_DEG = 100.0
#: The fisheye model is suggested when its held-out RMS is below this share of the fit's.
WIDER_MODEL_GAIN = 0.8


def _wider_model_note(
    vs: list[ViewObservation],
    ms: list[np.ndarray],
    opts: CalibrationOptions,
    camera: CameraModel,
    k: np.ndarray,
    P: np.ndarray,
    cv: CrossValidation | None,
) -> tuple[str, ...]:
    """On a wide lens calibrated with a pinhole model, the held-out RMS of the fisheye
    (Kannala–Brandt) model on the same corners and folds; a note suggesting it when it is
    clearly lower (a plumb-bob fit of a 120° lens can look fine on its own views and
    predict new ones at twice the error)."""
    from calibkit.camera import field_of_view_deg

    if cv is None or opts.model == "fisheye" or not opts.model_check:
        return ()
    try:
        hfov, vfov = field_of_view_deg(camera)
    except (InputError, ValueError, np.linalg.LinAlgError):
        return ()
    # a pinhole fit of a wide lens may fold over before the image edge (no field of view)
    if np.isfinite(hfov) and max(hfov, vfov) < WIDE_FOV_DEG:
        return ()
    hfov = hfov if np.isfinite(hfov) else float("nan")
    k0 = np.array([k[0], k[1], k[2], k[3], 0.0, 0.0, 0.0, 0.0])
    fe = dataclasses.replace(opts, model="fisheye", huber_px=1e6)
    try:
        kf, Pf, prob, _ = _solve(vs, ms, "fisheye", fe, k0, P, stages=(1, 2), max_iter=50)
        cov = _covariance(prob, kf, Pf)
        held = _cross_validate(prob, cov.blocks, kf, Pf, cv.folds).heldout_rms_px
    except (np.linalg.LinAlgError, InputError, ValueError):
        return ()
    if not held < WIDER_MODEL_GAIN * cv.heldout_rms_px:
        return ()
    return (
        f"wider model: a {'wide' if not np.isfinite(hfov) else f'{hfov:.0f}°'} lens; with --model fisheye the held-out corners reproject "
        f"at {held:.3f} px RMS against {cv.heldout_rms_px:.3f} px with {opts.model}: "
        "recalibrate with --model fisheye",
    )


#: (σ_jackknife / σ_formal)² above which the cross-validation says the formal σ is too
#: small: χ²₄ 95 % / 4 (5 folds give the jackknife variance 4 degrees of freedom).
CV_SCALE_SIGNIFICANT = 2.372


def _validated_scale(cv: CrossValidation | None, std: dict[str, float]) -> float:
    """How much larger than the formal σ the spread of the fold estimates of fx and fy is:
    the grouped-jackknife σ = s · (k − 1) / √k (s: their std over k folds) over the formal
    σ; 1 unless significant (real data carries systematic error the formal covariance does
    not see; on data that is only noisy this is 1)."""
    if cv is None or cv.folds < 3 or len(cv.fx_px) < 3:
        return 1.0
    k = len(cv.fx_px)
    ratios = []
    for s_cv, name in ((cv.fx_std_px, "fx"), (cv.fy_std_px, "fy")):
        if np.isfinite(s_cv) and std.get(name, 0) > 0:
            ratios.append(s_cv * (k - 1) / np.sqrt(k) / std[name])
    r = max(ratios, default=1.0)
    return float(r) if r * r > CV_SCALE_SIGNIFICANT else 1.0


def _k3_start(
    prob: _Problem, k: np.ndarray, P: np.ndarray, cov_x: np.ndarray, opts: CalibrationOptions
) -> tuple[np.ndarray, np.ndarray]:
    """Warm start of the model check: with k3 free, the optimum with k3 held at 0 to
    first order — every parameter moved along its covariance with k3 (a Gauss–Newton
    step on the constraint)."""
    if opts.fix_k3 or not prob.free[8]:
        return k, P
    nkf = int(prob.free.sum())
    i3 = int(np.count_nonzero(prob.free[:8]))
    x = np.concatenate([k[prob.free], P.reshape(-1)])
    x = x - cov_x[:, i3] * (x[i3] / cov_x[i3, i3])
    k_alt = _k_from_x(prob, x[:nkf])
    k_alt[8] = 0.0
    return k_alt, x[nkf:].reshape(-1, 6)


def _coverage(
    image_points: np.ndarray, size: tuple[int, int], opts: CalibrationOptions
) -> Coverage:
    gx, gy = opts.coverage_grid
    w, h = size
    H, _, _ = np.histogram2d(
        image_points[:, 1], image_points[:, 0], bins=(gy, gx), range=((0, h), (0, w))
    )
    border = np.concatenate([H[0], H[-1], H[1:-1, 0], H[1:-1, -1]])
    return Coverage(
        grid_cols_rows=(int(gx), int(gy)),
        counts=H.astype(int),
        empty_fraction=float(np.mean(H == 0)),
        border_empty_fraction=float(np.mean(border == 0)),
    )


def _projection_uncertainty(
    cam: CameraModel, k: np.ndarray, cov_k: np.ndarray, per_view: Sequence[ViewFit]
) -> ProjectionUncertainty:
    """1σ of the projection of a point at the median board distance, over a pixel grid,
    from the intrinsics covariance (camera frame held fixed)."""
    d = median([v.T_cam_target[2, 3] for v in per_view])
    w, h = cam.size
    us, vs_ = np.linspace(0, w - 1, 9), np.linspace(0, h - 1, 7)
    grid = np.stack(np.meshgrid(us, vs_), axis=-1).reshape(-1, 2)
    P = cam.unproject(grid, d)
    ok = np.isfinite(P).all(axis=1)
    eps = 1e-6 * np.maximum(np.abs(k), 1.0)
    Jp = np.zeros((grid.shape[0], 2, k.size))
    for i in range(k.size):
        kp, km = k.copy(), k.copy()
        kp[i] += eps[i]
        km[i] -= eps[i]
        up = _camera_from_k(cam.model, kp, cam.size).project(P[ok])
        um = _camera_from_k(cam.model, km, cam.size).project(P[ok])
        Jp[ok, :, i] = (up - um) / (2 * eps[i])
    sig = np.full(grid.shape[0], np.nan)
    sig[ok] = np.sqrt(np.einsum("nij,jk,nik->n", Jp[ok], cov_k, Jp[ok]))

    def nanmax(a: np.ndarray) -> float:
        return float(np.max(a[np.isfinite(a)])) if np.any(np.isfinite(a)) else float("nan")

    # the image corners; a lens wider than 180° sees them beyond 90° off axis, where no point
    # at a depth exists: then the outermost border points that do
    g2 = sig.reshape(len(vs_), len(us))
    corners = nanmax(sig[[0, 8, -9, -1]])
    if not np.isfinite(corners):
        corners = nanmax(np.concatenate([g2[0], g2[-1], g2[:, 0], g2[:, -1]]))

    return ProjectionUncertainty(
        distance_m=d,
        centre_px=float(sig[len(sig) // 2]),
        max_px=nanmax(sig),
        corners_px=corners,
        grid_px=sig.reshape(len(vs_), len(us)),
    )


def _cross_validate(
    prob: _Problem, b: _Blocks, k: np.ndarray, P: np.ndarray, folds: int
) -> CrossValidation:
    """k-fold cross-validation over views (view i is held out in fold i mod k): each
    fold's intrinsics refitted to the training views (plain least squares), each held-out
    view's pose fitted to those intrinsics, then its corners projected.

    The refits start from one Gauss–Newton step off the optimum of all views, taken with
    the training views' normal equations (poses eliminated by their Schur complements):
    there the training views' gradient is minus the held-out views', and the step lands
    on the training optimum to ~1e-3 px in fx on ordinary sets, so the training cost
    usually confirms it (``_landed``) and no Jacobian is needed; otherwise LM refits (a
    rational lens on a wide-angle set moved a further 0.07 px). ``heldout_rms_px`` is the
    RMS distance of the held-out corners.
    """
    n = len(prob.views)
    folds = min(folds, n)
    idx = np.arange(n)
    pp_inv = np.linalg.inv(b.pp)  # (V, 6, 6)
    W = np.einsum("vkp,vpq->vkq", b.kp, pp_inv)
    S = b.kk - np.einsum("vkq,vlq->vkl", W, b.kp)  # per-view Schur complements
    s = b.gk - np.einsum("vkq,vq->vk", W, b.gp)
    xk = k[prob.free]

    def pose_step(views: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """The poses' first-order response to an intrinsics step ``dx``, for ``views``."""
        g = b.gp[views] + np.einsum("vkp,k->vp", b.kp[views], dx)
        return -np.einsum("vpq,vq->vp", pp_inv[views], g)

    fx, fy, held = [], [], []
    for f in range(folds):
        test = idx[f::folds]
        train = idx[idx % folds != f]  # (np.setdiff1d would import numpy.ma: 10 ms)
        if len(train) < 3:
            continue
        try:
            dx = -np.linalg.solve(S[train].sum(axis=0), s[train].sum(axis=0))
        except np.linalg.LinAlgError:
            dx = np.zeros_like(xk)  # let the refit find its way
        # The step's predicted decrease of the training cost (Schur-reduced model).
        gpv = b.gp[train]
        predicted = 0.5 * float(-s[train].sum(axis=0) @ dx) + 0.5 * float(
            np.einsum("vp,vpq,vq->", gpv, pp_inv[train], gpv)
        )
        tp = dataclasses.replace(
            prob,
            views=[prob.views[i] for i in train],
            masks=[prob.masks[i] for i in train],
            view_sigma=None if prob.view_sigma is None else prob.view_sigma[train],
        )
        try:
            xf, _, _ = _lm(
                tp,
                xk + dx,
                P[train] + pose_step(train, dx),
                huber_px=1e6,
                max_iter=30,
                prior=(0.5 * float(b.rr[train].sum()), predicted),
            )
        except ConvergenceError:
            continue
        kf = _k_from_x(prob, xf)
        fx.append(kf[0])
        fy.append(kf[1])
        # Held-out poses: the linearised response to the fold's intrinsics, then refined.
        r2 = _heldout_residuals(prob, kf, test, P[test] + pose_step(test, kf[prob.free] - xk))
        if r2 is not None:
            held.append(r2)
    all_held = np.concatenate(held) if held else np.array([np.nan])
    return CrossValidation(
        folds=folds,
        fx_px=tuple(float(v) for v in fx),
        fy_px=tuple(float(v) for v in fy),
        fx_std_px=float(np.std(fx, ddof=1)) if len(fx) > 1 else float("nan"),
        fy_std_px=float(np.std(fy, ddof=1)) if len(fy) > 1 else float("nan"),
        heldout_rms_px=float(np.sqrt(np.mean(all_held))),
    )


def _heldout_residuals(
    prob: _Problem, k: np.ndarray, test: np.ndarray, P0: np.ndarray
) -> np.ndarray | None:
    """Squared residuals (px²) of the ``test`` views' corners with their poses refitted
    (from ``P0``) to fixed intrinsics ``k``; None when the refit diverges."""
    hp = _Problem(
        model=prob.model,
        k_full=k,
        free=np.zeros(k.size, dtype=bool),
        tie_fy=False,
        views=[prob.views[i] for i in test],
        masks=[prob.masks[i] for i in test],
    )
    try:
        _, Pt, _ = _lm(hp, np.zeros(0), P0, huber_px=1e6, max_iter=30)
    except ConvergenceError:
        return None
    r, _ = _evaluate(hp, k, Pt)
    return np.sum(r**2, axis=1)


def _model_check(
    vs: list[ViewObservation],
    ms: list[np.ndarray],
    opts: CalibrationOptions,
    k: np.ndarray,
    P: np.ndarray,
    rms_px: float,
    n_points: int,
    params: np.ndarray,
    std: dict[str, float],
    view_sigma: np.ndarray | None = None,
) -> ModelCheck:
    """Refit with k3 toggled, starting from (k, P), and compare the residual σ (an
    F-test-like comparison) with the fit's ``rms_px`` over ``n_points`` corners."""
    alt = dataclasses.replace(opts, fix_k3=not opts.fix_k3, huber_px=1e6)
    k_alt = k.copy()
    if opts.fix_k3 is False:
        k_alt[8] = 0.0
    ka, Pa, prob, _ = _solve(vs, ms, opts.model, alt, k_alt, P, max_iter=30, view_sigma=view_sigma)
    r, _ = _evaluate(prob, ka, Pa)
    dof = 2 * r.shape[0] - (int(prob.free.sum()) + 6 * len(vs))
    rms_alt = float(np.sqrt(np.mean(np.sum(r**2, axis=1))))
    compared = "k3 free" if opts.fix_k3 else "k3 fixed at 0"
    ssr, ssr_alt = rms_px**2 * n_points * 2, rms_alt**2 * n_points * 2
    if opts.fix_k3:
        f_stat = float((ssr - ssr_alt) / (ssr_alt / max(dof, 1)))
        needed = f_stat > 25 and rms_alt < 0.97 * rms_px
        verdict = "k3 needed: refit without --fix-k3" if needed else "k3 not needed"
        return ModelCheck(compared, rms_px, rms_alt, f_stat, None, verdict)
    k3, s3 = params[8], std["k3"]
    ratio = float(abs(k3) / s3) if s3 > 0 else float("inf")
    verdict = (
        "k3 significant: keep it"
        if abs(k3) > 3 * s3
        else "k3 not significant (|k3| < 3σ): --fix-k3 gives a steadier model"
    )
    return ModelCheck(compared, rms_px, rms_alt, None, ratio, verdict)


def _warnings(
    camera: CameraModel,
    cov: Coverage,
    per_view: Sequence[ViewFit],
    rejected_views: Sequence[RejectedView],
    flagged: Sequence[RejectedView],
    mc: ModelCheck | None,
    cv: CrossValidation | None,
    std: dict[str, float],
    rms_px: float,
) -> tuple[str, ...]:
    """What a user should know about a calibration, in order of the pipeline."""
    from calibkit.camera import camera_checks

    w = [f"camera check: {c}" for c in camera_checks(camera)]
    if cov.empty_fraction > 0.25:
        w.append(
            f"corners leave {100 * cov.empty_fraction:.0f} % of the image grid empty: distortion is extrapolated there; add views with the board near the edges and corners"
        )
    elif cov.border_empty_fraction > 0.4:
        w.append(
            f"{100 * cov.border_empty_fraction:.0f} % of the border cells have no corner: add views with the board at the image edges"
        )
    tilts = [v.tilt_deg for v in per_view]
    if tilts and max(tilts) < 20.0:
        w.append(
            f"largest board tilt is {max(tilts):.0f}°: focal length and distance are poorly separated; add views tilted 30–45°"
        )
    if rejected_views:
        w.append(
            f"{len(rejected_views)} view(s) rejected: " + ", ".join(v.name for v in rejected_views)
        )
    if flagged:
        w.append(
            f"{len(flagged)} view(s) flagged as outliers were kept, because rejecting them would leave fewer "
            "than 3 views: "
            + "; ".join(f"{v.name} ({v.reason})" for v in flagged)
            + "; record more views so that a bad one can be dropped"
        )
    if len(per_view) < 8:
        w.append(f"only {len(per_view)} views used; 15–30 give a well-determined camera")
    if mc is not None and mc.verdict.startswith("k3 needed"):
        w.append(
            f"model check: {mc.verdict} (RMS {mc.rms_px:.3f} -> {mc.alternative_rms_px:.3f} px)"
        )
    if (
        cv is not None
        and np.isfinite(cv.fx_std_px)
        and cv.fx_std_px > 5 * max(std["fx"], 1e-9) * np.sqrt(max(cv.folds - 1, 1))
    ):
        w.append(
            f"cross-validation: fx varies by {cv.fx_std_px:.2f} px across folds, far more than its 1σ {std['fx']:.2f} px: some views disagree"
        )
    if cv is not None and cv.heldout_rms_px > 2 * rms_px:
        w.append(
            f"cross-validation: held-out corners reproject at {cv.heldout_rms_px:.3f} px RMS, "
            f"{cv.heldout_rms_px / rms_px:.1f}x the fit's {rms_px:.3f} px: the model does not "
            "predict views it was not fitted to (too many distortion terms for the views' coverage, "
            "or views that disagree); try a simpler model or add views that fill the image"
        )
    return tuple(w)


def calibrate_opencv(
    views: Sequence[ViewObservation],
    image_size: tuple[int, int],
    *,
    model: str = "plumb_bob",
    flags: int = 0,
    criteria: tuple[int, int, float] | None = None,
) -> tuple[CameraModel, float, list[np.ndarray]]:
    """``cv2.calibrateCamera`` (or ``cv2.fisheye.calibrate``) on the same observations.

    Returns the camera, OpenCV's RMS (px) and the board poses ``T_cam_target``.
    """
    import cv2

    obj = [v.object_points.astype(np.float32).reshape(-1, 1, 3) for v in views]
    img = [v.image_points.astype(np.float32).reshape(-1, 1, 2) for v in views]
    if model == "fisheye":
        K = np.zeros((3, 3))
        D = np.zeros((4, 1))
        crit = criteria or (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        rms, K, D, rvecs, tvecs = cv2.fisheye.calibrate(
            obj,
            img,
            image_size,
            K,
            D,
            flags=flags | cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC,
            criteria=crit,
        )
        dist = D.ravel()
    else:
        if model == "rational":
            flags |= cv2.CALIB_RATIONAL_MODEL
        crit = criteria or (
            cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS,
            30,
            np.finfo(float).eps,
        )
        rms, K, D, rvecs, tvecs = cv2.calibrateCamera(
            obj, img, image_size, None, None, flags=flags, criteria=crit
        )
        dist = D.ravel()[: 8 if model == "rational" else 5]
    cam = CameraModel(K=K, dist=dist, model=model, width=image_size[0], height=image_size[1])
    poses = [_T(np.concatenate([r.ravel(), t.ravel()])) for r, t in zip(rvecs, tvecs, strict=True)]
    return cam, float(rms), poses
