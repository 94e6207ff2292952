"""Kinematic calibration: the arm's real DH / modified-DH parameters identified together with
the hand-eye transforms, from the stations a hand-eye calibration records (joint values +
board pose per station).

Unknowns: X and Z (the hand-eye pair, as small motions of a hand-eye solution with the
nominal table) and, per joint, the errors ``Δθ`` (offset), ``Δd``, ``Δa``, ``Δα`` of its
row. Residuals: per station the rotation vector (rad) and translation (m) of the measured
board pose against the one predicted through the chain ``X⁻¹ · FK(q; table + Δ)⁻¹ · Z``
(eye-in-hand; eye-to-hand with ``FK⁻¹``), weighted by 1/σ of each group, the two σ
re-estimated from the residuals. Jacobians: central differences on a vectorised FK.

**Identifiability first.** At the start (nominal table, hand-eye X and Z) the weighted
Jacobian's columns are taken in order — X and Z first, then every joint's Δθ, Δd, Δa, Δα —
and a parameter is kept only if its column adds a direction the kept ones do not span
(Gram–Schmidt residual above 1e-6 of its norm): structural dependencies (the base joint's
Δd and Δθ absorbed by Z for eye-in-hand, the last joint's by X, consecutive parallel axes'
Δd with each other) are fixed at nominal with the parameter that absorbs them named. Of the
rest, a parameter whose 1σ would exceed what the stations can resolve (0.2° or 2 mm) is
also fixed (pose advice: the stations do not excite it). Never is a parameter reported
that the data cannot see.

**Position-only stations** (``setup="tracker"``: a laser tracker's reflector, or any
point on the flange measured in a fixed frame, one 3-D position per station): the unknowns
are the tracker's pose ``T_tracker_base`` (6), the point's offset on the flange (3) and the
row errors; the residual is the position (m). One point measures no orientation, so the
last joint's row (and whatever moves the point as a constant offset on the flange does) is
absorbed by the tool point: the identifiability test names those parameters.

Not modelled: Hayati's β for near-parallel consecutive axes (the DH a/d of such pairs are
ill-conditioned: the identifiability test fixes them instead), joint compliance, gear
backlash.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from calibkit.errors import DegenerateError, InputError
from calibkit.geometry import invert_transform, rotvec_from_matrix, transform_from_rotvec

__all__ = [
    "DELTA_NAMES",
    "KinematicCalibration",
    "calibrate_kinematics",
    "cluster_folds",
    "effective_truth",
    "fk_with_deltas",
    "heldout_errors",
    "nominal_handeye",
    "session_errors",
    "tracker_start",
]

#: The four errors per joint row, in this order (rad, m, m, rad).
DELTA_NAMES = ("dtheta", "dd", "da", "dalpha")
#: Resolution limits: a parameter whose 1σ exceeds these is not identified by the stations.
MAX_SIGMA = {"dtheta": np.radians(0.2), "dd": 2e-3, "da": 2e-3, "dalpha": np.radians(0.2)}


def fk_with_deltas(table: Any, delta: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``T_base_ee`` (n, 4, 4) of the table with row errors ``delta`` (n_joints, 4:
    Δθ, Δd, Δa, Δα) at joint values ``Q`` (n, n_joints), vectorised over the stations."""
    Q = np.atleast_2d(np.asarray(Q, float))
    n = len(Q)
    T = np.broadcast_to(table.T_base_link0, (n, 4, 4)).copy()
    for i, j in enumerate(table.joints):
        dth, dd, da, dal = delta[i]
        prism = j.type == "prismatic"
        th = j.theta_offset + dth + (0.0 if prism else Q[:, i])
        d = j.d + dd + (Q[:, i] if prism else 0.0)
        a, al = j.a + da, j.alpha + dal
        ct, st = np.cos(th) * np.ones(n), np.sin(th) * np.ones(n)
        ca, sa = np.cos(al), np.sin(al)
        A = np.zeros((n, 4, 4))
        A[:, 3, 3] = 1.0
        if table.convention == "dh":
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        else:
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 3] = ct, -st, a
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st * ca, ct * ca, -sa, -sa * d
            A[:, 2, 0], A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = st * sa, ct * sa, ca, ca * d
        T = T @ A
    return T @ table.T_flange


@dataclass(frozen=True)
class KinematicCalibration:
    """The result: the corrected table, the identified errors with 1σ (``deltas`` /
    ``sigma`` by ``jointname.dtheta`` etc., SI), the fixed parameters with the reason, X and
    Z, the Jacobian's condition number over the identified set, the station residual RMS
    (mm, deg) with the nominal table and with the calibrated one, and the noise levels.
    For ``setup="tracker"``, X is ``T_ee_tool`` (the measured point at its origin), Z
    ``T_tracker_base``, and the rotation RMS is NaN."""

    table: Any
    setup: str
    X: np.ndarray
    Z: np.ndarray
    deltas: dict[str, float]
    sigma: dict[str, float]
    fixed: dict[str, str]
    condition: float
    rms_nominal: tuple[float, float]
    rms_calibrated: tuple[float, float]
    noise: dict[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


class _Problem:
    """Board-pose stations (6-D residuals). Parameters: X (6: rotation vector, translation
    as a motion of X0), Z (6), then the row errors."""

    he_names: tuple[str, ...] = (
        "X.rx", "X.ry", "X.rz", "X.tx", "X.ty", "X.tz",
        "Z.rx", "Z.ry", "Z.rz", "Z.tx", "Z.ty", "Z.tz",
    )  # fmt: skip
    #: residual components per station, and columns → noise group (rotation rad, translation m)
    width = 6
    groups: tuple[tuple[slice, int], ...] = ((slice(0, 3), 0), (slice(3, 6), 1))
    #: starting noise levels, one per group
    sig0: tuple[float, ...] = (float(np.radians(0.05)), 0.5e-3)

    def __init__(
        self, setup: str, table: Any, Q: np.ndarray, N: np.ndarray, X0: np.ndarray, Z0: np.ndarray
    ):
        self.setup, self.table, self.Q, self.N, self.X0, self.Z0 = setup, table, Q, N, X0, Z0
        self.nj = len(table.joints)
        self.n_he = len(self.he_names)
        self.n_par = self.n_he + 4 * self.nj

    def names(self) -> list[str]:
        return list(self.he_names) + [
            f"{j.name}.{d}" for j in self.table.joints for d in DELTA_NAMES
        ]

    def split(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            self.X0 @ transform_from_rotvec(p[0:3], p[3:6]),
            self.Z0 @ transform_from_rotvec(p[6:9], p[9:12]),
            p[12:].reshape(self.nj, 4),
        )

    def residuals(self, p: np.ndarray) -> np.ndarray:
        """(n, 6): rotation vector (rad) and translation (m) of N_pred⁻¹ · N."""
        X, Z, delta = self.split(p)
        M = fk_with_deltas(self.table, delta, self.Q)
        if self.setup == "eye-to-hand":
            M = invert_transform(M)
        E = invert_transform(invert_transform(X) @ invert_transform(M) @ Z) @ self.N
        return np.concatenate([rotvec_from_matrix(E[:, :3, :3]), E[:, :3, 3]], axis=1)

    def position_mm(self, r: np.ndarray) -> np.ndarray:
        """Per station, the position error (mm) of residuals ``r``."""
        return 1000 * np.linalg.norm(r[:, 3:6], axis=1)

    def rms(self, r: np.ndarray) -> tuple[float, float]:
        """Residual RMS: position (mm), rotation (deg; NaN without orientations)."""
        return (
            float(np.sqrt(np.mean(self.position_mm(r) ** 2))),
            float(np.degrees(np.sqrt(np.mean(np.sum(r[:, :3] ** 2, axis=1))))),
        )

    def weights(self, r: np.ndarray, sig: Sequence[float]) -> np.ndarray:
        w = np.empty(r.shape[1])
        for cols, g in self.groups:
            w[cols] = 1 / sig[g]
        return np.tile(w, len(r))

    def jacobian(self, p: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """d residuals / d p[cols], (rows · n, len(cols)), by central differences."""
        J = np.empty((self.N.shape[0] * self.width, len(cols)))
        for k, c in enumerate(cols):
            h = 1e-7
            e = np.zeros_like(p)
            e[c] = h
            J[:, k] = ((self.residuals(p + e) - self.residuals(p - e)) / (2 * h)).ravel()
        return J


class _PointProblem(_Problem):
    """Position-only stations (module docstring): ``N`` (n, 3) the point in the tracker
    frame, X0 ``T_ee_tool`` (the point is its origin), Z0 ``T_tracker_base``. Parameters:
    the tool point (3, flange frame, m, added to X0's), the tracker pose (6), the row
    errors."""

    he_names = ("tool.x", "tool.y", "tool.z", "tracker.rx", "tracker.ry", "tracker.rz",
                "tracker.tx", "tracker.ty", "tracker.tz")  # fmt: skip
    width = 3
    groups = ((slice(0, 3), 0),)
    sig0 = (0.2e-3,)

    def split(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X = self.X0.copy()
        X[:3, 3] = self.X0[:3, 3] + p[0:3]
        return X, self.Z0 @ transform_from_rotvec(p[3:6], p[6:9]), p[9:].reshape(self.nj, 4)

    def residuals(self, p: np.ndarray) -> np.ndarray:
        """(n, 3): predicted minus measured position (m, tracker frame)."""
        X, Z, delta = self.split(p)
        M = fk_with_deltas(self.table, delta, self.Q)
        return (Z[:3, :3] @ (M[:, :3, :3] @ X[:3, 3] + M[:, :3, 3]).T).T + Z[:3, 3] - self.N

    def position_mm(self, r: np.ndarray) -> np.ndarray:
        return 1000 * np.linalg.norm(r, axis=1)

    def rms(self, r: np.ndarray) -> tuple[float, float]:
        return float(np.sqrt(np.mean(self.position_mm(r) ** 2))), float("nan")


#: The owners named when a parameter is absorbed (prefix of the hand-eye / tracker names).
_OWNERS = {"X": "X", "Z": "Z", "tool": "the tool point", "tracker": "the tracker pose"}


def _problem(
    setup: str, table: Any, Q: np.ndarray, N: np.ndarray, X0: np.ndarray, Z0: np.ndarray
) -> _Problem:
    if setup == "tracker":
        return _PointProblem(setup, table, Q, N, X0, Z0)
    return _Problem(setup, table, Q, N, X0, Z0)


def _identifiable(
    prob: _Problem, p: np.ndarray, sig: Sequence[float], wanted: Sequence[int]
) -> tuple[list[int], dict[int, str], float]:
    """The identifiable parameters (the hand-eye or tracker ones always), the fixed ones
    with the reason, and the condition number of the kept, column-scaled Jacobian (module
    docstring)."""
    names = prob.names()
    J = prob.jacobian(p, np.arange(prob.n_par)) * prob.weights(prob.residuals(p), sig)[:, None]
    norms = np.linalg.norm(J, axis=0)
    keep = list(range(prob.n_he))
    fixed: dict[int, str] = {}
    Qb = np.linalg.qr(J[:, keep] / np.maximum(norms[keep], 1e-300))[0]
    for c in range(prob.n_he, prob.n_par):
        if c not in wanted:
            fixed[c] = "not asked for"
            continue
        if norms[c] < 1e-12:
            fixed[c] = "no effect on any station (the stations do not move it)"
            continue
        v = J[:, c] / norms[c]
        res = v - Qb @ (Qb.T @ v)
        if np.linalg.norm(res) < 1e-6:
            # which kept parameters absorb it: the largest coefficients of its projection
            coef, *_ = np.linalg.lstsq(J[:, keep] / np.maximum(norms[keep], 1e-300), v, rcond=None)
            top = [keep[i] for i in np.argsort(-np.abs(coef))[:2] if abs(coef[i]) > 0.05]
            owner = sorted(
                {_OWNERS[names[t].split(".")[0]] if t < prob.n_he else names[t] for t in top}
            )
            fixed[c] = "not identifiable: absorbed by " + " and ".join(owner)
            continue
        keep.append(c)
        Qb = np.column_stack([Qb, res / np.linalg.norm(res)])
    Js = J[:, keep] / np.maximum(norms[keep], 1e-300)
    s = np.linalg.svd(Js, compute_uv=False)
    return keep, fixed, float(s[0] / s[-1])


def _solve(
    prob: _Problem, p: np.ndarray, cols: list[int], sig: Sequence[float], iters: int = 20
) -> np.ndarray:
    """Gauss–Newton with Levenberg damping on the parameters ``cols``."""
    lam = 1e-6
    cols_a = np.asarray(cols)

    def cost(q: np.ndarray) -> float:
        r = prob.residuals(q)
        return float(np.sum((r.ravel() * prob.weights(r, sig)) ** 2))

    c0 = cost(p)
    for _ in range(iters):
        r = prob.residuals(p)
        w = prob.weights(r, sig)
        J = prob.jacobian(p, cols_a) * w[:, None]
        g = J.T @ (r.ravel() * w)
        H = J.T @ J
        while True:
            try:
                step = -np.linalg.solve(H + lam * np.diag(np.diag(H)), g)
            except np.linalg.LinAlgError:
                lam *= 10
                if lam > 1e6:  # singular at every damping: stop where we are
                    c1 = np.inf
                    break
                continue
            q = p.copy()
            q[cols_a] += step
            c1 = cost(q)
            if c1 <= c0 or lam > 1e6:
                break
            lam *= 10
        if c1 > c0:
            break
        gain, p, c0 = c0 - c1, q, c1
        lam = max(lam / 10, 1e-9)
        if gain < 1e-10 * c0:
            break
    return p


def _sigmas(
    prob: _Problem, p: np.ndarray, cols: list[int], sig: Sequence[float]
) -> tuple[tuple[float, ...], np.ndarray]:
    """Noise levels re-estimated from the residuals (per group, over its share of the
    redundancy) and the covariance of the parameters ``cols``."""
    r = prob.residuals(p)
    w = prob.weights(r, sig)
    J = prob.jacobian(p, np.asarray(cols)) * w[:, None]
    cov = np.linalg.pinv(J.T @ J)
    h = np.einsum("ij,jk,ik->i", J, cov, J).reshape(len(r), -1)
    new = []
    for g, k in prob.groups:
        red = float(np.sum(1 - h[:, g]))
        new.append(
            max(sig[k] * np.sqrt(float(np.sum((r[:, g] / sig[k]) ** 2)) / max(red, 0.5)), 1e-7)
        )
    return tuple(new), cov


def _handeye_only(prob: _Problem) -> tuple[np.ndarray, tuple[float, ...]]:
    """X and Z (or the tool point and the tracker pose) alone with the nominal table, the
    noise levels re-estimated: parameters, σ."""
    p = np.zeros(prob.n_par)
    sig: tuple[float, ...] = prob.sig0
    for _ in range(3):
        p = _solve(prob, p, list(range(prob.n_he)), sig)
        sig, _ = _sigmas(prob, p, list(range(prob.n_he)), sig)
    return p, sig


def calibrate_kinematics(
    setup: str,
    table: Any,
    Q: np.ndarray,
    T_cam_target: np.ndarray,
    X0: np.ndarray,
    Z0: np.ndarray,
    *,
    params: Sequence[str] = DELTA_NAMES,
) -> KinematicCalibration:
    """Identify the table's row errors with X and Z (module docstring). ``Q`` (n, n_joints)
    rad / m, ``T_cam_target`` (n, 4, 4), X0 / Z0 a hand-eye solution with the nominal
    table; ``params``: which of :data:`DELTA_NAMES` to consider. With ``setup="tracker"``
    the measurements are positions (n, 3) m in the tracker frame, X0 ``T_ee_tool`` and Z0
    ``T_tracker_base`` (:func:`tracker_start`)."""
    Q = np.asarray(Q, float)
    N = np.asarray(T_cam_target, float)
    nj = len(table.joints)
    if Q.shape != (len(N), nj):
        raise InputError(
            f"joint values {Q.shape} do not match {len(N)} stations of a {nj}-joint robot"
        )
    prob = _problem(setup, table, Q, N, X0, Z0)
    bad = [x for x in params if x not in DELTA_NAMES]
    if bad:
        raise InputError(
            f"unknown kinematic parameter(s) {', '.join(bad)}; use {', '.join(DELTA_NAMES)}"
        )
    he = prob.n_he
    wanted = [he + 4 * i + DELTA_NAMES.index(x) for i in range(nj) for x in params]
    p, sig = _handeye_only(prob)  # the nominal table's hand-eye: the reference and the start
    rms_nom = prob.rms(prob.residuals(p))
    keep, fixed, cond = _identifiable(prob, p, sig, wanted)
    if prob.width * len(N) <= len(keep) + he // 2:
        with_what = "the tool point and the tracker pose" if setup == "tracker" else "X and Z"
        raise DegenerateError(
            f"{len(N)} stations cannot identify {len(keep) - he} kinematic parameters with {with_what}: record more stations"
        )
    names = prob.names()
    for _round in range(3):  # identify, drop what the stations cannot resolve, repeat
        for _ in range(3):
            p = _solve(prob, p, keep, sig)
            sig, cov = _sigmas(prob, p, keep, sig)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
        weak = [
            c for k, c in enumerate(keep) if c >= he and std[k] > MAX_SIGMA[names[c].split(".")[1]]
        ]
        if not weak:
            break
        for c in weak:
            kind = names[c].split(".")[1]
            unit = "deg" if kind in ("dtheta", "dalpha") else "mm"
            s = np.degrees(std[keep.index(c)]) if unit == "deg" else 1000 * std[keep.index(c)]
            fixed[c] = (
                f"not resolved by these stations (1σ would be {s:.2g} {unit}): vary the joints more"
            )
            p[c] = 0.0
        keep = [c for c in keep if c not in weak]
    rms_cal = prob.rms(prob.residuals(p))
    X, Z, delta = prob.split(p)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    deltas = {names[c]: float(p[c]) for c in keep if c >= he}
    sigma = {names[c]: float(std[k]) for k, c in enumerate(keep) if c >= he}
    _, _, cond = _identifiable(prob, p, sig, [c for c in keep if c >= he])
    warnings = []
    asked = [c for c in wanted if c not in fixed or fixed[c] != "not asked for"]
    unresolved = [names[c] for c, why in fixed.items() if why.startswith("not resolved")]
    if setup == "tracker":
        tool = [names[c] for c, why in sorted(fixed.items()) if "the tool point" in why]
        if tool:
            warnings.append(
                f"position-only stations measure no orientation: {', '.join(tool)} move the measured point "
                "as a constant offset on the flange and are absorbed by the tool point (the flange's "
                "orientation is not calibrated; measure board poses or 3 reflectors for it)"
            )
    if unresolved:
        warnings.append(
            f"{len(unresolved)} of {len(asked)} kinematic parameters not resolved by these stations ({', '.join(unresolved[:6])}{'…' if len(unresolved) > 6 else ''}): record stations that move those joints over more of their range"
        )
    if setup == "tracker":
        noise = {"sigma_position_mm": 1000 * sig[0]}
    else:
        noise = {"sigma_rot_deg": float(np.degrees(sig[0])), "sigma_trans_mm": 1000 * sig[1]}
    return KinematicCalibration(
        table=corrected_table(table, delta), setup=setup, X=X, Z=Z, deltas=deltas, sigma=sigma,
        fixed={names[c]: why for c, why in sorted(fixed.items()) if why != "not asked for"},
        condition=cond, rms_nominal=rms_nom, rms_calibrated=rms_cal, noise=noise,
        warnings=tuple(warnings),
    )  # fmt: skip


def corrected_table(table: Any, delta: np.ndarray) -> Any:
    """The table with its row errors applied (same convention, base and flange)."""
    joints = tuple(
        replace(j, theta_offset=j.theta_offset + dth, d=j.d + dd, a=j.a + da, alpha=j.alpha + dal)
        for j, (dth, dd, da, dal) in zip(table.joints, delta, strict=True)
    )
    return replace(
        table,
        joints=joints,
        source=f"{table.source} — calibrated by calibkit (kinematic calibration)".strip(" —"),
    )


def cluster_folds(Q: np.ndarray, folds: int) -> list[np.ndarray]:
    """Stations grouped into ``folds`` regions of joint space (k-means on the joint values
    scaled by each joint's spread, deterministic farthest-point start): leaving a whole
    region out tests the table where no station constrained it, as a second session does."""
    Q = np.asarray(Q, float)
    spread = Q.std(axis=0)
    Y = Q[:, spread > 1e-9] / spread[spread > 1e-9]
    centres = [Y[int(np.argmin(np.linalg.norm(Y - Y.mean(axis=0), axis=1)))]]
    for _ in range(1, folds):
        d = np.min([np.linalg.norm(Y - c, axis=1) for c in centres], axis=0)
        centres.append(Y[int(np.argmax(d))])
    C = np.array(centres)
    label = np.zeros(len(Y), int)
    for _ in range(50):
        label = np.argmin(np.linalg.norm(Y[:, None, :] - C[None], axis=2), axis=1)
        newC = np.array(
            [Y[label == k].mean(axis=0) if np.any(label == k) else C[k] for k in range(len(C))]
        )
        if np.allclose(newC, C):
            break
        C = newC
    return [np.nonzero(label == k)[0] for k in range(len(C)) if np.any(label == k)]


def heldout_errors(
    setup: str,
    table: Any,
    Q: np.ndarray,
    N: np.ndarray,
    X0: np.ndarray,
    Z0: np.ndarray,
    *,
    folds: int = 5,
    by: str = "stations",
) -> tuple[float, float]:
    """k-fold held-out board-position (or tracker-point) error (RMS, mm): each fold's
    stations predicted through the chain fitted on the others, with the nominal table
    (hand-eye only) and with the calibrated table. ``by="stations"``: every k-th station
    per fold (the stations' own distribution, flattering when they sample joint space
    sparsely); ``by="cluster"``: each fold a region of joint space (:func:`cluster_folds`),
    the extrapolation a new task asks for."""
    n = len(N)
    idx = np.arange(n)
    if by == "cluster":
        tests = cluster_folds(Q, folds)
    elif by == "stations":
        tests = [idx[idx % folds == f] for f in range(folds)]
    else:
        raise ValueError(f"unknown fold kind {by!r}")
    need = 12 if setup != "tracker" else 8
    e_nom: list[float] = []
    e_cal: list[float] = []
    for test in tests:
        train = np.setdiff1d(idx, test)
        if len(test) == 0 or len(train) < need:
            continue
        res = calibrate_kinematics(setup, table, Q[train], N[train], X0, Z0)
        he = _problem(setup, table, Q[train], N[train], X0, Z0)
        Xn, Zn, _ = he.split(_handeye_only(he)[0])
        for (X, Z, tab), out in (((Xn, Zn, table), e_nom), ((res.X, res.Z, res.table), e_cal)):
            t = _problem(setup, tab, Q[test], N[test], X, Z)
            out.extend(t.position_mm(t.residuals(np.zeros(t.n_par))))
    if not e_nom:
        return float("nan"), float("nan")
    return float(np.sqrt(np.mean(np.square(e_nom)))), float(np.sqrt(np.mean(np.square(e_cal))))


def effective_truth(
    table: Any,
    truth: Mapping[str, Any],
    X0: np.ndarray,
    Z0: np.ndarray,
    identified: Sequence[str],
) -> dict[str, float]:
    """What the identified parameters should come out as for a synthetic arm ``truth``
    (:func:`calibkit.synthetic.kinematic.synth_kinematic_stations`: its true row errors
    ``delta``, X, Z, joint values ``Q_true``, board poses ``N`` (or tracker points ``P``),
    ``setup``), X0 and Z0 being the start the calibration took: the true values of the kept
    parameters plus the fixed ones expressed in them (J_fixed = J_kept C, linearised at the
    truth) — an identified Δd that absorbs its parallel neighbours' is compared with their
    sum."""
    setup = truth["setup"]
    meas = truth["P"] if setup == "tracker" else truth["N"]
    prob = _problem(setup, table, truth["Q_true"], meas, X0, Z0)
    dZ = invert_transform(Z0) @ truth["Z"]
    delta = np.asarray(truth["delta"]).ravel()
    z = np.concatenate([rotvec_from_matrix(dZ[:3, :3]), dZ[:3, 3]])
    if setup == "tracker":
        head = np.concatenate([truth["X"][:3, 3] - X0[:3, 3], z])
    else:
        dX = invert_transform(X0) @ truth["X"]
        head = np.concatenate([rotvec_from_matrix(dX[:3, :3]), dX[:3, 3], z])
    p_true = np.concatenate([head, delta])
    names = prob.names()
    kept = list(range(prob.n_he)) + [names.index(k) for k in identified]
    fixed = [c for c in range(prob.n_par) if c not in kept]
    J = prob.jacobian(p_true, np.arange(prob.n_par))
    C, *_ = np.linalg.lstsq(J[:, kept], J[:, fixed], rcond=None)
    eff = p_true[kept] + C @ p_true[fixed]
    return {k: float(v) for k, v in zip(identified, eff[prob.n_he :], strict=True)}


def nominal_handeye(
    robot: Any, Q: np.ndarray, N: np.ndarray, setup: str
) -> tuple[np.ndarray, np.ndarray]:
    """X and Z by calibkit's hand-eye solver with the robot's nominal table: the start of
    :func:`calibrate_kinematics` (for ``setup="tracker"``, :func:`tracker_start`)."""
    if setup == "tracker":
        return tracker_start(robot.table, Q, N)
    from calibkit.handeye import Station, calibrate_handeye

    Tbe = robot.fk_many(Q, check_limits=False)
    he = calibrate_handeye(
        [Station(f"s{i:03d}", Tbe[i], N[i]) for i in range(len(N))], setup=setup, verify=False
    )
    return he.camera_pose.T, he.target_pose.T


def tracker_start(table: Any, Q: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``T_ee_tool`` (the measured point's offset on the flange, identity rotation) and
    ``T_tracker_base`` from the nominal table: alternating a rigid fit of the predicted
    points onto the measured ones and a linear least-squares solve of the offset, from the
    flange origin. Refuses stations whose points do not span 3-D (the tracker pose is then
    not determined)."""
    from calibkit.geometry import make_transform, rigid_fit

    P = np.asarray(P, float)
    Pc = P - P.mean(axis=0)
    sv = np.linalg.svd(Pc, compute_uv=False)
    if len(P) < 4 or sv[2] < 1e-3 * sv[0]:
        raise DegenerateError(
            "the measured points are collinear or coplanar: the tracker's pose is not determined; "
            "record stations spread in all three directions"
        )
    M = fk_with_deltas(table, np.zeros((len(table.joints), 4)), Q)
    tool = np.zeros(3)
    T = np.eye(4)
    for _ in range(200):
        A = M[:, :3, :3] @ tool + M[:, :3, 3]
        T = rigid_fit(A, P)
        G = np.einsum("ij,njk->nik", T[:3, :3], M[:, :3, :3]).reshape(-1, 3)
        b = (P - (T[:3, :3] @ M[:, :3, 3].T).T - T[:3, 3]).ravel()
        new = np.linalg.lstsq(G, b, rcond=None)[0]
        if np.linalg.norm(new - tool) < 1e-9:
            tool = new
            break
        tool = new
    return make_transform(np.eye(3), tool), T


def session_errors(
    setup: str,
    table: Any,
    result: KinematicCalibration,
    X0: np.ndarray,
    Q: np.ndarray,
    N: np.ndarray,
) -> tuple[float, float]:
    """Board-position (or tracker-point) RMS (mm) on another session's stations, with the
    nominal table (and the nominal hand-eye X0) and with the calibrated one (and its X):
    the mount (or tool point) stays, the fixed transform (board in the base, the base in
    the camera, the tracker's pose) is refitted on the session, as a new session places it
    anew."""
    from calibkit.geometry import average_transforms, rigid_fit

    out = []
    for tab, X in ((table, X0), (result.table, result.X)):
        M = fk_with_deltas(tab, np.zeros((len(tab.joints), 4)), Q)
        if setup == "tracker":
            Z = rigid_fit(M[:, :3, :3] @ X[:3, 3] + M[:, :3, 3], N)
        else:
            if setup == "eye-to-hand":
                M = invert_transform(M)
            Z = average_transforms(M @ X @ N)
        prob = _problem(setup, tab, Q, N, X, Z)
        r = prob.residuals(np.zeros(prob.n_par))
        out.append(float(np.sqrt(np.mean(prob.position_mm(r) ** 2))))
    return out[0], out[1]
