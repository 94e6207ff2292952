"""Dynamic platforms: IMU attitude compensation, IMU/camera time alignment, an adaptive
sliding window and a constant-velocity Kalman filter over localised points.

The chain for one frame ``i`` (eye-in-hand; eye-to-hand and camera-only are special cases
with ``T_base_cam_nominal`` fixed or the identity)::

    p_base_raw(i)  = T_base_cam_nominal(i) · p_cam(i)                   (robot pose only)
    R_world_cam(i) = R_world_imu(t_i) · R_imu_cam                        (IMU attitude)
    R_world_base   ≈ mean_j R_world_cam(j) · R_base_cam_nominal(j)ᵀ      (centred window)
    p_base_comp(i) = R_world_baseᵀ · R_world_cam(i) · p_cam(i) + t_base_cam_nominal(i)

The robot reports where the camera *should* be; the IMU on the camera bracket measures
how the camera is actually turned. The unknown constant ``R_world_base`` (the IMU's yaw
reference, its mounting) is the chordal mean over a window of ``reference_window_s``
seconds centred on each frame, which also absorbs slow yaw drift; the jitter itself is
zero-mean about the nominal pose. Translational jitter is not observable from attitude and
remains.

Adaptive window: the motion intensity of a frame is
``δᵢ = max(‖aᵢ‖/θ_a, ‖ωᵢ‖/θ_ω)`` (``a`` = specific force minus gravity, rotated with the
attitude; both as the RMS over the IMU samples within half a frame period of the frame
time), the weight ``αᵢ = exp(−λ δᵢ)``, and the fused point the α-weighted mean of the last
``K`` points of the track. The Kalman filter has a constant-velocity state
``(x, y, z, vx, vy, vz)`` with white-noise acceleration (spectral density ``q``, m²/s³) and
isotropic measurement noise ``r`` (m); it takes variable ``dt`` (dropped frames), gates
measurements by their normalised innovation, and resets after ``reset_after`` frames without
an accepted measurement (target lost).

Time alignment: IMU time ``t_imu`` is mapped to camera time by ``t_cam = t_imu +
time_offset_s``; attitudes are interpolated by slerp, rates linearly. Frames whose
neighbouring IMU samples are more than ``max_gap_s`` apart (``imu_gap``), or that lie outside
the IMU stream (``outside_imu``), are flagged and not compensated — never extrapolated.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from calibkit.errors import InputError
from calibkit.tracking import NOISE_TERMS

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "STAGES",
    "STAGE_LABELS",
    "FusionOptions",
    "FusionParams",
    "ImuStream",
    "Stage",
    "align_imu",
    "attitude_from_imu",
    "compensate",
    "cv_kalman",
    "fuse_points",
    "motion_weights",
    "sliding_window",
    "stage_points",
]

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class ImuStream:
    """IMU samples on the IMU clock: ``t_s`` (n,) strictly increasing, ``acc`` (n, 3) specific
    force m/s² and ``gyro`` (n, 3) rad/s in the IMU frame, ``quat_xyzw`` (n, 4) attitude
    ``R_world_imu`` when the IMU reports one (else None)."""

    t_s: np.ndarray
    acc: np.ndarray
    gyro: np.ndarray
    quat_xyzw: np.ndarray | None = None
    source: str = ""


def check_monotonic(
    t: np.ndarray, source: str, what: str, *, strict: bool, lines: Sequence[int] | None = None
) -> None:
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0 if strict else d < 0)
    if bad.size:
        i = int(bad[0]) + 1
        where = f"line {lines[i]}" if lines is not None else f"sample {i}"
        raise InputError(
            f"{source}: {what} timestamps are not {'strictly increasing' if strict else 'monotonic'} "
            f"at {where} ({t[i - 1]:.6f} s then {t[i]:.6f} s)"
        )


def attitude_from_imu(
    imu: ImuStream, *, gain: float = 0.001, bias_s: float | None = None
) -> np.ndarray:
    """Attitude ``R_world_imu`` as quaternions (n, 4) [x, y, z, w] from gyro and accelerometer:
    a complementary filter — the gyro (bias = mean rate over the first ``bias_s`` seconds,
    default the whole stream, valid when the platform only vibrates about a pose) integrated
    per sample with mid-interval rates, roll and pitch pulled towards gravity from the
    accelerometer by ``gain`` per sample (0.001: a time constant of 5 s at 200 Hz, long
    against vibration, whose accelerations would otherwise tilt the estimate). Yaw is
    relative to the first sample; a residual bias is a linear drift, which the centred
    reference window of :func:`compensate` removes."""
    t = imu.t_s
    sel = np.ones(len(t), bool) if bias_s is None else (t - t[0]) <= bias_s
    bias = np.mean(imu.gyro[sel], axis=0)
    w = imu.gyro - bias
    q = np.empty((len(t), 4))
    # initial roll/pitch from the first accelerometer samples (gravity)
    f0 = np.mean(imu.acc[: max(1, min(20, len(t)))], axis=0)
    qw, qx, qy, qz = _quat_from_two(f0 / (np.linalg.norm(f0) + 1e-12))
    dts = np.diff(t, prepend=t[0])
    acc = imu.acc
    wm = np.vstack([w[:1], 0.5 * (w[1:] + w[:-1])])  # mid-interval rates: no half-sample lag
    for k in range(len(t)):
        dt = dts[k]
        wx, wy, wz = wm[k]
        # integrate: q ⊗ exp(w dt / 2)
        ang = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
        if ang > 0:
            s = math.sin(ang / 2) / (ang / dt)
            c = math.cos(ang / 2)
            dx, dy, dz = wx * s, wy * s, wz * s
            qw, qx, qy, qz = (
                qw * c - qx * dx - qy * dy - qz * dz,
                qw * dx + qx * c + qy * dz - qz * dy,
                qw * dy - qx * dz + qy * c + qz * dx,
                qw * dz + qx * dy - qy * dx + qz * c,
            )
        # gravity correction: measured up direction (body) vs predicted up (body)
        ax, ay, az = acc[k]
        na = math.sqrt(ax * ax + ay * ay + az * az)
        if gain > 0 and abs(na - GRAVITY_M_S2) < 0.3 * GRAVITY_M_S2:
            ax, ay, az = ax / na, ay / na, az / na
            # predicted world z axis in the body frame: third row of R(q)
            ux = 2 * (qx * qz - qw * qy)
            uy = 2 * (qy * qz + qw * qx)
            uz = 1 - 2 * (qx * qx + qy * qy)
            # rotation (body frame) taking the prediction towards the measurement
            ex, ey, ez = uy * az - uz * ay, uz * ax - ux * az, ux * ay - uy * ax
            ex, ey, ez = -gain * ex / 2, -gain * ey / 2, -gain * ez / 2
            qw, qx, qy, qz = (
                qw - qx * ex - qy * ey - qz * ez,
                qx + qw * ex + qy * ez - qz * ey,
                qy + qw * ey - qx * ez + qz * ex,
                qz + qw * ez + qx * ey - qy * ex,
            )
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
        q[k] = (qx, qy, qz, qw)
    return q


def _quat_from_two(up_body: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the rotation R_world_imu whose world z maps to ``up_body`` in the body."""
    # R^T e_z = up_body  ->  R maps up_body to e_z
    a = up_body
    b = np.array([0.0, 0.0, 1.0])
    c = np.cross(a, b)
    d = float(a @ b)
    if d < -0.999999:
        return 0.0, 1.0, 0.0, 0.0
    w = 1.0 + d
    n = math.sqrt(w * w + float(c @ c))
    return w / n, c[0] / n, c[1] / n, c[2] / n


@dataclass(frozen=True)
class AlignedImu:
    """The IMU at the camera frame times: attitude ``R_world_imu`` (n, 3, 3) (NaN when not
    ``ok``), RMS angular rate (rad/s) and RMS linear acceleration (m/s², gravity removed) over
    ±half a frame period, and a status per frame."""

    R_world_imu: np.ndarray
    omega_rms: np.ndarray
    acc_rms: np.ndarray
    status: np.ndarray  # "ok" | "imu_gap" | "outside_imu"


def _attitude_at(
    slerp: Any, t_imu: np.ndarray, tf: np.ndarray, max_gap_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Attitudes (n, 3, 3) at camera times ``tf`` by slerp between the bracketing IMU
    samples (NaN when flagged) and the status per frame (ok / imu_gap / outside_imu)."""
    n = len(tf)
    status = np.full(n, "ok", dtype=object)
    inside = (tf >= t_imu[0]) & (tf <= t_imu[-1])
    status[~inside] = "outside_imu"
    j = np.clip(np.searchsorted(t_imu, tf, side="right"), 1, len(t_imu) - 1)
    gap = (t_imu[j] - t_imu[j - 1]) > max_gap_s
    status[inside & gap] = "imu_gap"
    ok = status == "ok"
    R = np.full((n, 3, 3), np.nan)
    if ok.any():
        R[ok] = slerp(tf[ok]).as_matrix()
    return R, status


def align_imu(
    imu: ImuStream,
    t_frames: np.ndarray,
    *,
    time_offset_s: float = 0.0,
    max_gap_s: float = 0.05,
    half_window_s: float | None = None,
) -> AlignedImu:
    """Interpolate the IMU to camera times (see the module docstring for the rules)."""
    from scipy.spatial.transform import Rotation, Slerp

    t_imu = imu.t_s + time_offset_s
    tf = np.asarray(t_frames, float)
    if tf.size == 0:
        raise InputError("no frames to align")
    if tf[-1] < t_imu[0] or tf[0] > t_imu[-1]:
        raise InputError(
            f"the camera frames ({tf[0]:.3f}–{tf[-1]:.3f} s) and the IMU stream "
            f"({t_imu[0]:.3f}–{t_imu[-1]:.3f} s after the {time_offset_s:+.3f} s offset) do not overlap in time"
        )
    q = imu.quat_xyzw if imu.quat_xyzw is not None else attitude_from_imu(imu)
    n = len(tf)
    rot = Rotation.from_quat(q)
    R, status = _attitude_at(Slerp(t_imu, rot), t_imu, tf, max_gap_s)
    ok = status == "ok"
    j = np.clip(np.searchsorted(t_imu, tf, side="right"), 1, len(t_imu) - 1)
    # gravity-free acceleration per IMU sample: f - R^T g_up
    Rs = rot.as_matrix()
    a_lin = imu.acc - GRAVITY_M_S2 * Rs[:, 2, :]
    w2 = np.sum(imu.gyro**2, axis=1)
    a2 = np.sum(a_lin**2, axis=1)
    hw = half_window_s
    if hw is None:
        hw = 0.5 * float(np.median(np.diff(tf))) if n > 1 else 0.5 / 30
    c_w = np.concatenate([[0.0], np.cumsum(w2)])
    c_a = np.concatenate([[0.0], np.cumsum(a2)])
    lo = np.searchsorted(t_imu, tf - hw, side="left")
    hi = np.searchsorted(t_imu, tf + hw, side="right")
    cnt = hi - lo
    # at least the two bracketing samples
    empty = cnt < 1
    lo = np.where(empty, j - 1, lo)
    hi = np.where(empty, j + 1, hi)
    cnt = hi - lo
    omega_rms = np.sqrt((c_w[hi] - c_w[lo]) / cnt)
    acc_rms = np.sqrt((c_a[hi] - c_a[lo]) / cnt)
    omega_rms[~ok] = np.nan
    acc_rms[~ok] = np.nan
    return AlignedImu(R, omega_rms, acc_rms, status)


def motion_weights(
    acc_rms: np.ndarray,
    omega_rms: np.ndarray,
    *,
    theta_a: float = 1.0,
    theta_w: float = 5.0,
    lam: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Motion intensity ``δ = max(‖a‖/θ_a, ‖ω‖/θ_ω)`` and weight ``α = exp(−λ δ)``."""
    delta = np.maximum(np.asarray(acc_rms) / theta_a, np.asarray(omega_rms) / theta_w)
    return delta, np.exp(-lam * delta)


def compensate(
    p_cam: np.ndarray,
    T_base_cam_nominal: np.ndarray,
    R_world_imu: np.ndarray,
    R_imu_cam: np.ndarray,
    t_s: np.ndarray,
    *,
    reference_window_s: float = 5.0,
) -> tuple[np.ndarray, np.ndarray]:
    """IMU attitude compensation of camera-frame points (n, 3) → base frame (n, 3).

    ``T_base_cam_nominal`` (n, 4, 4) per point, ``R_world_imu`` (n, 3, 3) at the point's
    time (NaN rows are not compensated and come back NaN). Returns the compensated points
    and the rotation ``R_base_cam`` used per point (n, 3, 3).
    """
    n = len(p_cam)
    ok = np.isfinite(R_world_imu).all(axis=(1, 2)) & np.isfinite(p_cam).all(axis=1)
    R_wc = np.einsum("nij,jk->nik", R_world_imu, R_imu_cam)
    M = np.einsum("nij,nkj->nik", R_wc, T_base_cam_nominal[:, :3, :3])  # R_world_base per frame
    M[~ok] = 0.0
    c = np.concatenate([np.zeros((1, 3, 3)), np.cumsum(M, axis=0)])
    cnt = np.concatenate([[0], np.cumsum(ok)])
    lo = np.searchsorted(t_s, t_s - reference_window_s / 2, side="left")
    hi = np.searchsorted(t_s, t_s + reference_window_s / 2, side="right")
    S = c[hi] - c[lo]
    has = (cnt[hi] - cnt[lo]) > 0
    S[~has] = np.eye(3)
    U, _, Vt = np.linalg.svd(S)
    D = np.ones((n, 3))
    D[:, 2] = np.sign(np.linalg.det(U @ Vt))
    R_wb = np.einsum("nij,nj,njk->nik", U, D, Vt)  # chordal mean projected onto SO(3)
    R_bc = np.einsum("nji,njk->nik", R_wb, R_wc)
    out = np.einsum("nij,nj->ni", R_bc, p_cam) + T_base_cam_nominal[:, :3, 3]
    out[~ok] = np.nan
    R_bc[~ok] = np.nan
    return out, R_bc


def sliding_window(
    points: np.ndarray,
    weights: np.ndarray | None,
    k: int,
    *,
    max_k: int | None = None,
    min_ess: float | None = None,
    robust: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Causal weighted mean of the last ``k`` rows (current included); with ``robust``,
    Tukey-reweighted around the window's median (:func:`_robust_means`).

    Rows with NaN or zero weight do not count. Adaptive length: when a burst of motion
    leaves the last ``k`` rows with too little information — their weights sum to less than
    half of ``k`` typical (median) weights (with inverse-variance weights Σw is the
    precision of the mean), or a few frames dominate (effective sample size
    ``(Σw)² / Σw²`` below ``min_ess``, default k/2) — the window reaches further back, in
    steps of ``k`` up to ``max_k`` rows (default 4k). Returns the means (n, 3; NaN where a
    window holds no valid row) and the window length used per row.
    """
    p = np.asarray(points, float)
    n = len(p)
    w = np.ones(n) if weights is None else np.asarray(weights, float).copy()
    good = np.isfinite(p).all(axis=1) & np.isfinite(w) & (w > 0)
    w[~good] = 0.0
    pw = np.where(good[:, None], p, 0.0) * w[:, None]
    cp = np.concatenate([np.zeros((1, 3)), np.cumsum(pw, axis=0)])
    cw = np.concatenate([[0.0], np.cumsum(w)])
    cw2 = np.concatenate([[0.0], np.cumsum(w * w)])
    idx = np.arange(1, n + 1)
    kmax = max_k if max_k is not None else 4 * k
    need = min_ess if min_ess is not None else k / 2
    length = np.full(n, k)
    if weights is not None and kmax > k and good.any():
        w_typ = float(np.median(w[good]))
        done = np.zeros(n, bool)
        for L in range(k, kmax + 1, k):
            lo = np.maximum(idx - L, 0)
            sw, sw2 = cw[idx] - cw[lo], cw2[idx] - cw2[lo]
            with np.errstate(invalid="ignore", divide="ignore"):
                ess = np.where(sw2 > 0, sw * sw / sw2, 0.0)
            enough = (ess >= need) & (sw >= 0.5 * k * w_typ)
            take = ~done & (enough | (L + k > kmax))
            length[take] = L
            done |= take
    lo = np.maximum(idx - length, 0)
    sw = cw[idx] - cw[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (cp[idx] - cp[lo]) / sw[:, None]
    out[sw <= 1e-300] = np.nan
    if robust:
        out = _robust_means(p, w, good, lo, out)
    return out, np.minimum(length, idx)


#: Tukey biweight constant (95 % efficiency for Gaussian data) and the smallest scale of a
#: window's spread, m (a window of identical points would otherwise reject its own noise).
TUKEY_C = 4.685
ROBUST_SCALE_FLOOR_M = 0.002


def _robust_means(
    p: np.ndarray, w: np.ndarray, good: np.ndarray, lo: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """Each window's mean again, with Tukey biweights on the distance to the window's
    coordinate-wise median (scale: the median distance / 1.538, the median of a 3D
    Gaussian's norm in σ units, floored at 2 mm): a gross outlier gets weight 0 and
    cannot pull the window. All windows at once, padded to the longest."""
    n = len(p)
    if n == 0:
        return out
    idx = np.arange(n)
    L = int((idx - lo).max()) + 1
    j = lo[:, None] + np.arange(L)[None, :]  # (n, L) candidate rows of each window
    inside = (j <= idx[:, None]) & good[np.minimum(j, n - 1)]
    jj = np.minimum(j, n - 1)
    q = np.where(inside[:, :, None], p[jj], np.nan)
    enough = inside.sum(axis=1) >= 3
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(q, axis=1)
        d = np.linalg.norm(q - med[:, None, :], axis=2)
        s = np.maximum(np.nanmedian(d, axis=1) / 1.538, ROBUST_SCALE_FLOOR_M)
    u = d / (TUKEY_C * s[:, None])
    tw = np.where(inside & (u < 1), w[jj] * (1 - u * u) ** 2, 0.0)
    sw = tw.sum(axis=1)
    take = enough & (sw > 0)
    res = out.copy()
    res[take] = np.einsum("nl,nlk->nk", tw[take], np.nan_to_num(q[take])) / sw[take, None]
    return res


@dataclass(frozen=True)
class KalmanOutput:
    state: np.ndarray  # (n, 6) x y z vx vy vz (NaN before initialisation)
    sigma_pos: np.ndarray  # (n,) 1σ of the position per axis, m
    status: np.ndarray  # "update" | "predict" | "gated" | "init" | "reset" | "lost"
    nll: float = 0.0  # innovation negative log-likelihood (gated: at the gate), for tuning q
    P: np.ndarray | None = None  # (n, 2, 2) filtered covariance per axis [pos, vel]
    P_pred: np.ndarray | None = None  # (n, 2, 2) predicted covariance before row i's update
    dt: np.ndarray | None = None  # (n,) s since the previous row (0 at a (re)start)


def cv_kalman(
    t_s: np.ndarray,
    z: np.ndarray,
    *,
    q: float = 0.0005,
    r: float | np.ndarray = 0.01,
    gate: float = 16.27,
    reset_after: int = 15,
    v0: float = 0.5,
    max_coast_s: float = 1.0,
) -> KalmanOutput:
    """Constant-velocity Kalman filter over measurements ``z`` (n, 3) at times ``t_s``.

    Axes are independent with the same noise, so the 2x2 covariance is shared by x, y, z
    (one scalar recursion). ``r``: 1σ per axis of each measurement, m (one value or one per
    row). NaN rows are missing measurements (prediction only). A measurement whose
    normalised innovation squared exceeds ``gate`` (χ²₃ 99.9 %) is rejected; after
    ``reset_after`` consecutive frames without an accepted measurement, or ``max_coast_s``
    seconds, the track is declared lost and the next measurement re-initialises it.
    """
    n = len(t_s)
    X = np.full((n, 6), np.nan)
    sig = np.full(n, np.nan)
    status = np.empty(n, dtype=object)
    Pf = np.full((n, 2, 2), np.nan)
    Pp = np.full((n, 2, 2), np.nan)
    dts = np.zeros(n)
    x = np.zeros(3)
    v = np.zeros(3)
    p11 = p12 = p22 = 0.0
    alive = False
    missed = 0
    t_prev = t_ok = 0.0
    r2s = np.broadcast_to(np.asarray(r, float) ** 2, (n,))
    nll = 0.0
    for i in range(n):
        zi = z[i]
        r2 = float(r2s[i])
        has = bool(np.isfinite(zi).all()) and math.isfinite(r2)
        if alive and t_s[i] - t_ok > max_coast_s:
            alive = False
        if not alive:
            if has:
                x, v = zi.copy(), np.zeros(3)
                p11, p12, p22 = r2, 0.0, v0 * v0
                alive, missed, t_prev, t_ok = True, 0, t_s[i], t_s[i]
                status[i] = "init"
                X[i, :3], X[i, 3:] = x, v
                sig[i] = math.sqrt(p11)
                Pf[i] = Pp[i] = ((p11, p12), (p12, p22))
            else:
                status[i] = "lost"
            continue
        dt = float(t_s[i] - t_prev)
        t_prev = t_s[i]
        dts[i] = dt
        # predict
        x = x + dt * v
        p11, p12, p22 = (
            p11 + 2 * dt * p12 + dt * dt * p22 + q * dt**3 / 3,
            p12 + dt * p22 + q * dt * dt / 2,
            p22 + q * dt,
        )
        Pp[i] = ((p11, p12), (p12, p22))
        st = "predict"
        if has:
            y = zi - x
            s = p11 + r2
            nis = float(y @ y) / s
            nll += 3 * math.log(s) + min(nis, gate)
            if nis <= gate:
                k1, k2 = p11 / s, p12 / s
                x = x + k1 * y
                v = v + k2 * y
                p11, p12, p22 = (1 - k1) * p11, (1 - k1) * p12, p22 - k2 * p12
                missed = 0
                t_ok = t_s[i]
                st = "update"
            else:
                missed += 1
                st = "gated"
        else:
            missed += 1
        if missed >= reset_after:
            alive = False
            status[i] = "reset"
            continue
        status[i] = st
        X[i, :3], X[i, 3:] = x, v
        sig[i] = math.sqrt(p11)
        Pf[i] = ((p11, p12), (p12, p22))
    return KalmanOutput(X, sig, status, nll, Pf, Pp, dts)


#: Process-noise spectral densities tried when the Kalman filter tunes itself, m²/s³ (a
#: decade grid, then quarter decades around the best), and the measurements it tunes on.
Q_GRID_EXPONENTS = tuple(range(-10, 0))
Q_GRID_M2_S3 = tuple(10.0**e for e in Q_GRID_EXPONENTS)
Q_TUNE_ROWS = 2000


def tuned_kalman(
    t_s: np.ndarray, z: np.ndarray, r: np.ndarray, *, q: float | None = None, **kw: Any
) -> tuple[KalmanOutput, float]:
    """:func:`cv_kalman` with its process noise ``q`` chosen by the innovations: the
    value with the smallest innovation negative log-likelihood over the first
    :data:`Q_TUNE_ROWS` rows, on :data:`Q_GRID_M2_S3` and then quarter decades around the
    best (a given ``q`` is used as is). Returns the output and the q used."""
    if q is None:
        sl = slice(0, Q_TUNE_ROWS)
        rr = np.broadcast_to(np.asarray(r, float), (len(t_s),))[sl]

        seen: dict[float, float] = {}

        def nll(k: float) -> float:  # of q = 10^k, each exponent filtered once
            if k not in seen:
                seen[k] = cv_kalman(t_s[sl], z[sl], q=10.0**k, r=rr, **kw).nll
            return seen[k]

        e = min(Q_GRID_EXPONENTS, key=nll)
        q = 10.0 ** min((e - 0.5, e - 0.25, e, e + 0.25, e + 0.5), key=nll)
    return cv_kalman(t_s, z, q=q, r=r, **kw), q


def rts_smooth(out: KalmanOutput) -> np.ndarray:
    """Rauch–Tung–Striebel smoother over one :func:`cv_kalman` run (offline: uses the whole
    stream): the smoothed state (n, 6); each segment between (re)initialisations separately,
    NaN where the filter had no state."""
    assert out.P is not None and out.P_pred is not None and out.dt is not None
    n = len(out.state)
    Xs = out.state.copy()
    live = np.isfinite(out.state).all(axis=1)
    Ps = out.P.copy()
    for i in range(n - 2, -1, -1):
        j = i + 1
        if not (live[i] and live[j]) or out.status[j] in ("init", "lost", "reset"):
            continue
        F = np.array([[1.0, out.dt[j]], [0.0, 1.0]])
        C = out.P[i] @ F.T @ np.linalg.inv(out.P_pred[j])
        for a in range(3):
            xf = np.array([out.state[i, a], out.state[i, 3 + a]])
            xp = F @ xf
            xs = xf + C @ (np.array([Xs[j, a], Xs[j, 3 + a]]) - xp)
            Xs[i, a], Xs[i, 3 + a] = xs
        Ps[i] = out.P[i] + C @ (Ps[j] - out.P_pred[j]) @ C.T
    return Xs


@dataclass(frozen=True)
class FusionOptions:
    """Settings of :func:`fuse_points` (units in the names; ``window`` in frames).

    ``weights`` of the window: ``estimated`` (1/σᵢ² from the noise model the stream's own
    residuals give, :mod:`calibkit.tracking`), ``published`` (α = exp(−λ δ) from the IMU
    motion intensity δ = max(‖a‖/θ_a, ‖ω‖/θ_ω); ``adaptive`` is its calibkit 0.1 name) or
    ``uniform``; ``compensation``: ``imu`` or ``none``; ``lever_arm``: also estimate and
    remove the camera's translation about its vibration pivot; ``filter``: ``cv-kalman`` or
    ``none``, over the per-frame compensated points (``filter_input="frames"``) with the
    estimated noise (or ``r_m``), or over the window's output (``"window"``: the cascade
    vision–IMU papers run; the window mean's σ taken as σ/√length, as if its frames were
    independent, which overlapping windows are not), with a white-acceleration spectral
    density ``q_m2_s3`` (None: tuned from the innovations); ``smooth``: add the offline RTS
    smoother. ``published`` weights run the literature's plain window: the last ``window``
    rows, α-weighted, no robust re-weighting and no lengthening. ``gate`` is the χ²₃ bound on
    the normalised innovation; ``track_gate_m`` seeds tracks, ``min_track`` points confirm
    one.
    """

    window: int = 10
    max_window: int = 40
    weights: str = "estimated"  # "estimated" | "published" | "adaptive" | "uniform"
    compensation: str = "imu"  # "imu" | "none"
    filter: str = "cv-kalman"  # "cv-kalman" | "none"
    filter_input: str = "frames"  # "frames" | "window"
    theta_a_m_s2: float = 1.0
    theta_w_rad_s: float = 5.0
    lambda_: float = 1.0
    time_offset_s: float = 0.0
    max_gap_s: float = 0.05
    reference_window_s: float = 5.0
    q_m2_s3: float | None = None
    r_m: float | None = None
    gate: float = 16.27
    reset_after: int = 15
    track_gate_m: float = 0.15
    robust: bool = True
    lever_arm: bool = True
    smooth: bool = False
    min_track: int = 5
    max_coast_s: float = 1.0

    def __post_init__(self) -> None:
        import math

        positive = ("theta_a_m_s2", "theta_w_rad_s", "max_gap_s", "reference_window_s",
                    "q_m2_s3", "r_m", "gate", "track_gate_m", "max_coast_s")  # fmt: skip
        optional = ("q_m2_s3", "r_m")
        for name in (*positive, "lambda_", "time_offset_s"):
            v = getattr(self, name)
            if v is None and name in optional:
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"FusionOptions.{name} must be a finite number, got {v!r}")
        bad = [n for n in positive if getattr(self, n) is not None and getattr(self, n) <= 0]
        bad += ["lambda_"] if self.lambda_ < 0 else []
        if bad:
            raise InputError(
                f"FusionOptions.{bad[0]} must be positive, got {getattr(self, bad[0])!r}"
            )
        for name in ("window", "max_window", "reset_after", "min_track"):
            if int(getattr(self, name)) < 1:
                raise InputError(
                    f"FusionOptions.{name} must be at least 1, got {getattr(self, name)!r}"
                )
        if self.max_window < self.window:
            raise InputError(
                f"FusionOptions.max_window {self.max_window} is shorter than window {self.window}"
            )
        choices = {"weights": ("estimated", "published", "adaptive", "uniform"),
                   "compensation": ("imu", "none"), "filter": ("cv-kalman", "none"),
                   "filter_input": ("frames", "window")}  # fmt: skip
        for name, ok in choices.items():
            if getattr(self, name) not in ok:
                raise InputError(
                    f"FusionOptions.{name} must be one of {', '.join(ok)}, got {getattr(self, name)!r}"
                )


#: The calibkit 0.1 name of :class:`FusionOptions`.
FusionParams = FusionOptions


@dataclass(frozen=True)
class Stage:
    """A fusion stage: its id (the ``stage`` values of error tables) and what it is."""

    id: str
    label: str
    column: str  # column prefix in fuse_points' output ("" when computed for comparison)


#: The fusion stages in pipeline order, defined once: ids in tables, labels in reports.
STAGES: tuple[Stage, ...] = (
    Stage("raw", "raw per-frame (robot pose only)", "raw"),
    Stage("window", "sliding window (uniform)", ""),
    Stage("imu", "IMU-compensated per-frame", "comp"),
    Stage("imu-window", "IMU-weighted window", "win"),
    Stage("kalman", "IMU + Kalman (estimated noise)", "kf"),
    Stage("smooth", "IMU + Kalman + RTS smoother (offline)", "rts"),
)
STAGE_LABELS = {st.id: st.label for st in STAGES}


def stage_points(df: pd.DataFrame, *, window: int) -> dict[str, np.ndarray]:
    """The points of every stage of a :func:`fuse_points` output, by stage id (n, 3) m;
    the uniform window over the raw points of each track is computed here for comparison.
    Stages the run did not have (no Kalman filter) are left out."""
    raw = df[["raw_x_m", "raw_y_m", "raw_z_m"]].to_numpy()
    uni = np.full_like(raw, np.nan)
    tracks = df["track"].to_numpy()
    for tr in np.unique(tracks[tracks >= 0]):
        rows = np.flatnonzero(tracks == tr)
        uni[rows], _ = sliding_window(raw[rows], None, window)
    out = {}
    for st in STAGES:
        if not st.column:
            out[st.id] = uni
        elif f"{st.column}_x_m" in df.columns:
            out[st.id] = df[[f"{st.column}_{a}_m" for a in "xyz"]].to_numpy()
    return out


def _tracks(t: np.ndarray, frame: np.ndarray, p: np.ndarray, gate: float) -> np.ndarray:
    """Association of points to tracks: one track when no frame has two points; otherwise,
    frame by frame, each point joins the nearest track (distance to the median of the
    track's last 15 points) within ``gate`` or starts a new one."""
    ids = np.full(len(p), -1)
    valid = np.isfinite(p).all(axis=1)
    _, counts = np.unique(frame[valid], return_counts=True)
    if counts.size == 0 or counts.max() <= 1:
        ids[valid] = 0
        return ids
    hist: list[list[np.ndarray]] = []
    order = np.argsort(t, kind="stable")
    i = 0
    while i < len(order):
        j = i
        while j < len(order) and frame[order[j]] == frame[order[i]]:
            j += 1
        centres = [np.median(np.array(h[-15:]), axis=0) for h in hist]
        taken: set[int] = set()
        for r in (r for r in order[i:j] if valid[r]):
            best, bd = -1, gate
            for k, c in enumerate(centres):
                d = float(np.linalg.norm(p[r] - c))
                if d < bd and k not in taken:
                    best, bd = k, d
            if best < 0:
                hist.append([])
                centres.append(p[r])
                best = len(hist) - 1
            hist[best].append(p[r])
            taken.add(best)
            ids[r] = best
        i = j
    return ids


def fuse_points(
    frame: Sequence[str] | np.ndarray,
    t_s: np.ndarray,
    p_cam: np.ndarray,
    T_base_cam_nominal: np.ndarray,
    *,
    imu: ImuStream | None = None,
    T_imu_cam: np.ndarray | None = None,
    params: FusionOptions | None = None,
    track: np.ndarray | None = None,
) -> pd.DataFrame:
    """Fuse per-frame points (one row per located object per frame) into stable base-frame
    positions. Returns one row per input row with: ``track``, the raw base point
    (``raw_*``), the compensated point (``comp_*``), motion intensity ``delta`` and weight
    ``alpha``, the window mean (``win_*``), the filter state (``kf_*``, ``kf_v*``,
    ``kf_sigma_m``), and ``status`` / ``reason``."""
    import pandas as pd

    P = params or FusionOptions()
    t = np.asarray(t_s, float)
    frame_a = np.asarray(list(frame), dtype=object)
    n = len(t)
    if n == 0:
        raise InputError("no points to fuse")
    check_monotonic(t, "points", "frame", strict=False)
    p_cam = np.asarray(p_cam, float).reshape(n, 3)
    Tn = np.asarray(T_base_cam_nominal, float).reshape(n, 4, 4)
    raw = np.einsum("nij,nj->ni", Tn[:, :3, :3], p_cam) + Tn[:, :3, 3]
    status = np.where(np.isfinite(p_cam).all(axis=1), "ok", "no_point").astype(object)
    reason = np.where(status == "ok", "", "no located point in this row").astype(object)
    delta = np.full(n, np.nan)
    alpha = np.ones(n)
    comp = raw.copy()
    R_bc = None
    al = None
    if imu is not None:
        al = align_imu(imu, t, time_offset_s=P.time_offset_s, max_gap_s=P.max_gap_s)
        bad = (al.status != "ok") & (status == "ok")
        status[bad] = al.status[bad]
        reason[bad] = np.where(
            al.status[bad] == "imu_gap",
            f"IMU samples around this frame are more than {P.max_gap_s * 1000:.0f} ms apart",
            "frame time outside the IMU stream (not extrapolated)",
        )
        delta, alpha = motion_weights(
            al.acc_rms, al.omega_rms, theta_a=P.theta_a_m_s2, theta_w=P.theta_w_rad_s, lam=P.lambda_
        )
        if P.compensation == "imu":
            if T_imu_cam is None:
                raise InputError(
                    "IMU compensation needs T_imu_cam (--T-imu-cam, or --T-ee-imu with --handeye)"
                )
            comp, R_bc = compensate(
                p_cam, Tn, al.R_world_imu, np.asarray(T_imu_cam)[:3, :3], t,
                reference_window_s=P.reference_window_s,
            )  # fmt: skip
    elif P.compensation == "imu" or P.weights in ("published", "adaptive"):
        raise InputError(
            "IMU compensation and published weights need an IMU stream (--imu); use --compensation none --weights estimated or uniform without one"
        )
    comp[status != "ok"] = np.nan
    model = _stream_model(t, frame_a, p_cam, Tn, comp, R_bc, al, P, track)
    if model.pivot_applied:
        comp = comp + model.correction
    ids = model.track
    outlier = model.outlier & (status == "ok")
    status[outlier] = "outlier"
    reason[outlier] = [
        f"beyond the χ²₃ 99.9 % gate of every track (σ {1000 * sg:.1f} mm): not used"
        for sg in model.sigma_m[outlier]
    ]
    unassoc = (ids < 0) & (status == "ok")
    status[unassoc] = "unassociated"
    reason[unassoc] = f"in no confirmed track (fewer than {P.min_track} points near it)"
    use = status == "ok"
    win = np.full((n, 3), np.nan)
    win_len = np.zeros(n, int)
    kf = np.full((n, 6), np.nan)
    rts = np.full((n, 6), np.nan)
    kf_sig = np.full(n, np.nan)
    kf_status = np.full(n, "", dtype=object)
    q_used: dict[int, float] = {}
    if P.weights == "estimated":
        w: np.ndarray | None = 1.0 / model.sigma_m**2
    elif P.weights in ("published", "adaptive"):
        w = alpha.copy()
    else:
        w = None
    zin = np.where(use[:, None], comp, np.nan)
    r_meas = np.full(n, P.r_m) if P.r_m is not None else model.sigma_m
    plain = P.weights in ("published", "adaptive")  # the literature's window, as printed
    for tr in np.unique(ids[ids >= 0]):
        rows = np.flatnonzero(ids == tr)
        rows = rows[np.argsort(t[rows], kind="stable")]
        win[rows], win_len[rows] = sliding_window(
            zin[rows], w[rows] if w is not None else None, P.window,
            max_k=P.window if plain else P.max_window, robust=P.robust and not plain,
        )  # fmt: skip
        if P.filter == "cv-kalman":
            z_kf, r_kf = zin[rows], r_meas[rows]
            if P.filter_input == "window":
                z_kf = win[rows]
                if P.r_m is None:
                    r_kf = r_kf / np.sqrt(np.maximum(win_len[rows], 1))
            out, q_used[int(tr)] = tuned_kalman(
                t[rows], z_kf, r_kf, q=P.q_m2_s3, gate=P.gate,
                reset_after=P.reset_after, max_coast_s=P.max_coast_s,
            )  # fmt: skip
            kf[rows], kf_sig[rows], kf_status[rows] = out.state, out.sigma_pos, out.status
            if P.smooth:
                rts[rows] = rts_smooth(out)
    cols: dict[str, Any] = {"frame": frame_a, "t_s": t, "track": ids}
    for name, arr in (("raw", raw), ("comp", comp), ("win", win)):
        for j, a in enumerate("xyz"):
            cols[f"{name}_{a}_m"] = arr[:, j]
    cols["delta"] = delta
    cols["alpha"] = alpha
    cols["sigma_m"] = model.sigma_m
    cols["window_len"] = win_len
    if P.filter == "cv-kalman":
        for j, a in enumerate(["x", "y", "z", "vx", "vy", "vz"]):
            cols[f"kf_{a}_{'m' if j < 3 else 'm_s'}"] = kf[:, j]
        cols["kf_sigma_m"] = kf_sig
        cols["kf_status"] = kf_status
        if P.smooth:
            for j, a in enumerate("xyz"):
                cols[f"rts_{a}_m"] = rts[:, j]
    cols["status"] = status
    cols["reason"] = reason
    df = pd.DataFrame(cols)
    df.attrs["model"] = {
        "tracks": len(np.unique(ids[ids >= 0])),
        "seed_tracks": int(model.n_seed_tracks),
        "noise": dict(zip(NOISE_TERMS, map(float, model.noise), strict=True)),
        "lever_arm_m": [float(x) for x in model.pivot_m],
        "lever_arm_sigma_m": [float(x) if math.isfinite(x) else None for x in model.pivot_sigma_m],
        "lever_arm_applied": bool(model.pivot_applied),
        "q_m2_s3": {str(k): float(v) for k, v in q_used.items()},
        "outliers": int(outlier.sum()),
    }
    return df


def _stream_model(
    t: np.ndarray,
    frame: np.ndarray,
    p_cam: np.ndarray,
    Tn: np.ndarray,
    comp: np.ndarray,
    R_bc: np.ndarray | None,
    al: AlignedImu | None,
    P: FusionOptions,
    track: np.ndarray | None,
) -> Any:
    """Association, noise model and lever arm (:func:`calibkit.tracking.analyse`)."""
    from calibkit.tracking import analyse

    lever = None
    if R_bc is not None and P.lever_arm:
        lever = np.nan_to_num(Tn[:, :3, :3] - R_bc)
    return analyse(
        t, frame, comp, p_cam[:, 2], omega=al.omega_rms if al is not None else None,
        acc=al.acc_rms if al is not None else None, lever=lever, gate_m=P.track_gate_m,
        min_track=P.min_track, track=track,
    )  # fmt: skip


def estimate_time_offset(
    t_s: np.ndarray,
    p_cam: np.ndarray,
    T_base_cam_nominal: np.ndarray,
    imu: ImuStream,
    T_imu_cam: np.ndarray,
    *,
    search_s: float = 0.5,
    max_span_s: float = 60.0,
    params: FusionOptions | None = None,
) -> tuple[float, float]:
    """The IMU clock offset (``t_cam = t_imu + offset``) that best explains the jitter of
    the points: the compensated points' scatter about their running mean is smallest when
    the attitudes line up in time. Coarse grid over ±``search_s`` (5 ms), then a 0.5 ms
    refinement and a parabolic vertex, on the longest track within the first ``max_span_s`` seconds; the target
    must be static or slow. Returns (offset s, residual scatter m)."""
    P = params or FusionOptions()
    t = np.asarray(t_s, float)
    pc_all = np.asarray(p_cam, float)
    Tn_all = np.asarray(T_base_cam_nominal, float)
    ok = np.isfinite(pc_all).all(axis=1) & (t <= t[0] + max_span_s)
    # the longest track (several objects per frame: associate on the raw base points)
    raw = np.einsum("nij,nj->ni", Tn_all[:, :3, :3], pc_all) + Tn_all[:, :3, 3]
    raw[~ok] = np.nan
    ids = _tracks(t, t.astype(object), raw, P.track_gate_m)
    if (ids >= 0).any():
        ok &= ids == np.bincount(ids[ids >= 0]).argmax()
    t, pc, Tn = t[ok], pc_all[ok], Tn_all[ok]
    if len(t) < 30:
        raise InputError(
            f"estimating the IMU time offset needs at least 30 located frames, got {len(t)}"
        )
    from scipy.spatial.transform import Rotation, Slerp

    q = imu.quat_xyzw if imu.quat_xyzw is not None else attitude_from_imu(imu)
    slerp = Slerp(imu.t_s, Rotation.from_quat(q))  # built once; each offset only shifts the times
    R_ic = np.asarray(T_imu_cam)[:3, :3]

    def scatter(off: float) -> float:
        inside = (t >= imu.t_s[0] + off) & (t <= imu.t_s[-1] + off)
        if inside.sum() < 0.5 * len(t):
            return float("inf")
        R_wi, _ = _attitude_at(slerp, imu.t_s, t[inside] - off, P.max_gap_s)
        comp, _ = compensate(
            pc[inside],
            Tn[inside],
            R_wi,
            R_ic,
            t[inside],
            reference_window_s=P.reference_window_s,
        )
        m, _ = sliding_window(comp, None, 15)
        d = comp[7:] - m[7:]
        d = d[np.isfinite(d).all(axis=1)]
        return float(np.sqrt(np.mean(np.sum(d * d, axis=1)))) if len(d) else float("inf")

    grid = np.arange(-search_s, search_s + 1e-9, 0.005)
    vals = np.array([scatter(o) for o in grid])
    best = float(grid[int(np.argmin(vals))])
    fine = np.arange(best - 0.006, best + 0.006 + 1e-9, 0.0005)
    fv = np.array([scatter(o) for o in fine])
    k = int(np.argmin(fv))
    off = float(fine[k])
    if 0 < k < len(fine) - 1 and np.isfinite(fv[k - 1 : k + 2]).all():
        # the scatter is smooth in the offset: the vertex of the parabola through the three
        # samples around the minimum refines the 0.5 ms grid
        a, b, c = fv[k - 1], fv[k], fv[k + 1]
        den = a - 2 * b + c
        if den > 0:
            off += float(np.clip(0.5 * (a - c) / den, -1, 1)) * (fine[1] - fine[0])
    return off, float(fv.min())
