"""Streams of a vibrating picking platform built independently of calibkit's own vibration
model (:mod:`calibkit.synthetic.vibration`): the effects of issue 18 A, drawn at random within
their ranges, with the truth an oracle needs.

Each stream (60 s, 5 static targets 0.4–0.8 m ahead): camera 15–30 fps, IMU 200–500 Hz; the
arm sweeps slowly (2–5 cm/s along a random horizontal direction, reversing every 8–15 s,
and ±2–4° of yaw), so the nominal pose changes every frame; vibration of 3 tones of 3–15 Hz
with random phases and per-axis amplitudes ~0.5° (moderate) or ~1.5° (severe) per tone,
bursts of 0.4–1.2 s where it triples; the camera rotates about a pivot 3–8 cm behind it
(lever-arm translation) plus 0.2–0.8 mm translational jitter at 6–20 Hz. Detections: noise
σ = 1 mm + 1.2 mm·z² (z in m, per axis) plus motion blur 3–6 mm per rad/s of angular rate;
1.5 % gross outliers of 3–8 cm; 3 % missed. IMU: attitude noise 0.02°, yaw drift
0.4°/min, unknown world yaw, gyro bias 0.003 rad/s and noise 0.004 rad/s, accelerometer
bias 0.04 m/s² and noise 0.05 m/s².
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from calibkit.fusion import ImuStream
from calibkit.geometry import invert_transform, make_transform

__all__ = ["LEVEL_DEG", "T_IMU_CAM", "platform_stream"]

LEVEL_DEG = {"moderate": 0.5, "severe": 1.5}
T_IMU_CAM = make_transform(
    Rotation.from_euler("xyz", [-90, 0, -90], degrees=True).as_matrix(), [0.015, -0.005, 0.0]
)


def platform_stream(
    level: str, rng: np.random.Generator, duration: float, *, n_targets: int = 5
) -> dict:
    """One stream: ``rows`` (frame, t_s, target index, p_cam (3,) m, true 1σ per axis m,
    true base position (3,) m, gross outlier) per detection, the true and nominal camera poses per frame
    (``Tf``, ``Tn``: T_base_cam), the IMU stream, the frame rate. ``level``: moderate or
    severe (amplitude per tone ~0.5° / ~1.5°)."""
    fps, imu_hz = rng.uniform(15, 30), rng.uniform(200, 500)
    amp = np.radians(LEVEL_DEG[level])
    tones = [
        (rng.uniform(3, 15), rng.uniform(0, 2 * np.pi, 3), amp * rng.uniform(0.6, 1.4, 3))
        for _ in range(3)
    ]
    bursts = [(rng.uniform(0, duration), rng.uniform(0.4, 1.2)) for _ in range(int(duration / 6))]
    jit = (rng.uniform(6, 20, 3), rng.uniform(0, 2 * np.pi, 3), 1e-3 * rng.uniform(0.2, 0.8, 3))
    pivot = np.array([0.0, 0.0, -rng.uniform(0.03, 0.08)])  # behind the camera, camera frame
    sweep_dir = rng.normal(size=2)
    sweep_dir /= np.linalg.norm(sweep_dir)
    v, period = rng.uniform(0.02, 0.05), rng.uniform(8, 15)
    yaw_amp = np.radians(rng.uniform(2, 4))
    R0 = Rotation.from_euler(
        "xyz", [180 + rng.uniform(15, 30), 0, rng.uniform(-180, 180)], degrees=True
    ).as_matrix()
    p0 = np.array([0.45, 0.0, 0.75])

    def envelope(t: np.ndarray) -> np.ndarray:
        e = np.ones_like(t)
        for c, w in bursts:
            m = np.abs(t - c) < w / 2
            e[m] += 2.0 * 0.5 * (1 + np.cos(2 * np.pi * (t[m] - c) / w))  # up to 3x
        return e

    def nominal(t: np.ndarray) -> np.ndarray:
        s = v * period / np.pi * np.sin(np.pi * t / period)  # back and forth, |speed| <= v
        T = np.tile(np.eye(4), (len(t), 1, 1))
        yaw = yaw_amp * np.sin(2 * np.pi * t / (2 * period))
        T[:, :3, :3] = Rotation.from_rotvec(np.outer(yaw, [0, 0, 1])).as_matrix() @ R0
        T[:, :3, 3] = p0 + np.outer(s, [sweep_dir[0], sweep_dir[1], 0.0])
        return T

    def true_pose(t: np.ndarray) -> np.ndarray:
        rv = np.zeros((len(t), 3))
        for f, ph, a in tones:
            rv += a * np.sin(2 * np.pi * f * t[:, None] + ph)
        rv *= envelope(t)[:, None]
        dR = Rotation.from_rotvec(rv).as_matrix()
        f, ph, a = jit
        dt = a * np.sin(2 * np.pi * f * t[:, None] + ph)
        D = np.tile(np.eye(4), (len(t), 1, 1))
        D[:, :3, :3] = dR
        D[:, :3, 3] = pivot - np.einsum("nij,j->ni", dR, pivot) + dt  # rotation about the pivot
        return nominal(t) @ D

    t_f = np.arange(0, duration, 1 / fps)
    t_i = np.arange(-0.5, duration + 0.5, 1 / imu_hz)
    h = 1e-4
    T_ci = invert_transform(T_IMU_CAM)
    Ti = true_pose(t_i) @ T_ci
    Tm, Tp = true_pose(t_i - h) @ T_ci, true_pose(t_i + h) @ T_ci
    omega = Rotation.from_matrix(
        np.einsum("nji,njk->nik", Tm[:, :3, :3], Tp[:, :3, :3])
    ).as_rotvec() / (2 * h)
    acc_w = (Tp[:, :3, 3] - 2 * Ti[:, :3, 3] + Tm[:, :3, 3]) / h**2
    f_body = np.einsum("nji,nj->ni", Ti[:, :3, :3], acc_w + np.array([0.0, 0.0, 9.80665]))
    n = len(t_i)
    gyro = omega + rng.normal(0, 0.003, 3) + rng.normal(0, 0.004, (n, 3))
    acc = f_body + rng.normal(0, 0.04, 3) + rng.normal(0, 0.05, (n, 3))
    yaw0 = rng.uniform(-np.pi, np.pi)
    drift = Rotation.from_rotvec(np.outer(np.radians(0.4 / 60) * t_i + yaw0, [0, 0, 1])).as_matrix()
    att = (
        drift
        @ Ti[:, :3, :3]
        @ Rotation.from_rotvec(rng.normal(0, np.radians(0.02), (n, 3))).as_matrix()
    )
    imu = ImuStream(t_i, acc, gyro, Rotation.from_matrix(att).as_quat())
    # targets and detections
    Tf, Tn = true_pose(t_f), nominal(t_f)
    ahead = np.column_stack(
        [
            rng.uniform(-0.15, 0.15, n_targets),
            rng.uniform(-0.1, 0.1, n_targets),
            rng.uniform(0.4, 0.8, n_targets),
        ]
    )
    targets = np.einsum("ij,nj->ni", Tn[0, :3, :3], ahead) + Tn[0, :3, 3]
    w_cam = np.array([np.interp(t_f, t_i, (omega @ T_IMU_CAM[:3, :3])[:, k]) for k in range(3)]).T
    blur = rng.uniform(3, 6) * 1e-3
    rows = []
    for k, tf in enumerate(t_f):
        Tinv = invert_transform(Tf[k])
        for j, X in enumerate(targets):
            if rng.random() < 0.03:
                continue
            p = Tinv[:3, :3] @ X + Tinv[:3, 3]
            sig = 1e-3 + 1.2e-3 * p[2] ** 2 + blur * np.linalg.norm(w_cam[k])
            q = p + rng.normal(0, sig, 3)
            gross = bool(rng.random() < 0.015)
            if gross:
                d = rng.normal(size=3)
                q = p + rng.uniform(0.03, 0.08) * d / np.linalg.norm(d)
            rows.append((f"f{k:05d}", tf, j, q, sig, X, gross))
    return {"rows": rows, "Tf": Tf, "Tn": Tn, "imu": imu, "fps": fps}
