"""Vibrating platforms: a camera jittering about its nominal pose with an IMU on the
bracket, the localised points of static targets seen from it, and stream datasets."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.camera import CameraModel
from calibkit.datasets import Layout
from calibkit.errors import InputError
from calibkit.geometry import invert_transform, make_transform, matrix_from_rotvec
from calibkit.synthetic.scenes import (
    OCCLUSION_LEVELS,
    SCENE_CAMERA,
    SCENE_T_EE_CAM,
    render_scene_frame,
    transform_entry,
    write_boxes_csv,
    write_handeye_truth,
    write_rgbd_frame,
)

# --------------------------------------------------------------------------- vibrating platforms

#: Vibration of the camera mount per level: attitude amplitude (deg) and translation
#: amplitude (mm) of the strongest mode, per axis, before the burst envelope (which
#: ranges from 0.35 in calm phases to about 2 in bursts).
VIBRATION_LEVELS: dict[str, tuple[float, float]] = {
    "none": (0.0, 0.0),
    "slight": (0.15, 0.3),
    "moderate": (0.6, 1.0),
    "severe": (1.5, 2.5),
}

#: The IMU on the camera bracket (RealSense D435i-like): axes permuted against the optical
#: frame, 12 mm beside it. ``T_imu_cam`` maps camera-frame points into the IMU frame.
STREAM_T_IMU_CAM = make_transform(
    np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.012, -0.004, 0.002]
)

GRAVITY_M_S2 = 9.80665


def _envelope(t: np.ndarray, rng: np.random.Generator, rate_hz: float = 0.45) -> np.ndarray:
    """Burst envelope: 0.35 between bursts, raised-cosine bumps of 0.3–1.2 s at random times."""
    e = np.full_like(t, 0.35)
    span = t[-1] - t[0] if len(t) > 1 else 1.0
    for _ in range(rng.poisson(rate_hz * span) + 1):
        c, w, h = rng.uniform(t[0], t[-1]), rng.uniform(0.3, 1.2), rng.uniform(0.8, 1.7)
        m = np.abs(t - c) < w / 2
        e[m] += h * 0.5 * (1 + np.cos(2 * np.pi * (t[m] - c) / w))
    return e


@dataclass(frozen=True)
class VibrationModel:
    """Smooth jitter of the camera about its nominal pose: a sum of mount modes with random
    phases under a burst envelope; evaluated at any time (so IMU and camera sample the same
    motion)."""

    freqs_hz: np.ndarray  # (m,)
    rot_amp_rad: np.ndarray  # (m, 3)
    trans_amp_m: np.ndarray  # (m, 3)
    phases: np.ndarray  # (2, m, 3)
    env_t: np.ndarray
    env: np.ndarray

    def _e(self, t: np.ndarray) -> np.ndarray:
        return np.interp(t, self.env_t, self.env)

    def offsets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotation vectors (n, 3) rad and translations (n, 3) m of the jitter at ``t``."""
        arg = 2 * np.pi * self.freqs_hz[None, :, None] * t[:, None, None]
        e = self._e(t)[:, None]
        rot = np.sum(self.rot_amp_rad[None] * np.sin(arg + self.phases[0][None]), axis=1) * e
        tr = np.sum(self.trans_amp_m[None] * np.sin(arg + self.phases[1][None]), axis=1) * e
        return rot, tr


def vibration_model(level: str, rng: np.random.Generator, duration_s: float) -> VibrationModel:
    if level not in VIBRATION_LEVELS:
        raise InputError(
            f"unknown vibration level {level!r}; use one of {', '.join(VIBRATION_LEVELS)}"
        )
    a_deg, t_mm = VIBRATION_LEVELS[level]
    freqs = np.array([rng.uniform(4.5, 6.5), rng.uniform(7.5, 9.5), rng.uniform(11.0, 14.0)])
    scale = np.array([1.0, 0.55, 0.3])[:, None] * rng.uniform(0.6, 1.0, (3, 3))
    env_t = np.linspace(-1.0, duration_s + 1.0, max(int((duration_s + 2) * 200), 2))
    return VibrationModel(
        freqs,
        np.radians(a_deg) * scale,
        1e-3 * t_mm * scale,
        rng.uniform(0, 2 * np.pi, (2, 3, 3)),
        env_t,
        _envelope(env_t, rng),
    )


def vibration_stream(
    level: str,
    rng: np.random.Generator,
    *,
    duration_s: float = 10.0,
    fps: float = 30.0,
    imu_hz: float = 200.0,
    T_base_cam_nominal: np.ndarray | None = None,
    T_imu_cam: np.ndarray = STREAM_T_IMU_CAM,
    gyro_noise: float = 0.004,
    gyro_bias: float = 0.003,
    acc_noise: float = 0.04,
    acc_bias: float = 0.04,
    attitude_noise_deg: float = 0.02,
    imu_clock_offset_s: float = 0.0,
) -> dict[str, Any]:
    """A camera on a vibrating mount, its IMU at ``imu_hz`` and frame times at ``fps``.

    The true camera pose is ``T_base_cam(t) = T_base_cam_nominal · Exp(jitter(t))`` (the
    robot reports only the nominal pose). The base frame is gravity-aligned (z up). The
    IMU (rigid on the bracket, ``T_imu_cam``) reports gyro (rad/s, body frame) and
    specific force (m/s², body frame, gravity included) with bias and white noise, and an
    onboard attitude estimate: ``R_world_imu`` with a random yaw reference, noise
    ``attitude_noise_deg`` and a slow yaw drift. IMU timestamps are on the IMU clock:
    ``t_imu = t_true − imu_clock_offset_s``.

    Returns a dict: ``t_frames`` (n,), ``T_base_cam_true`` (n, 4, 4),
    ``T_base_cam_nominal`` (4, 4), ``imu`` (dict of arrays ``t_s, acc, gyro, quat_xyzw``),
    ``T_imu_cam``, ``imu_clock_offset_s``, ``R_world_base`` and the model.
    """
    from scipy.spatial.transform import Rotation

    if T_base_cam_nominal is None:
        # 0.7 m above the working area, looking down and forward 25°
        R = matrix_from_rotvec([np.pi, 0.0, 0.0]) @ matrix_from_rotvec([np.radians(25), 0.0, 0.0])
        T_base_cam_nominal = make_transform(R, [0.45, 0.0, 0.75])
    model = vibration_model(level, rng, duration_s)
    Rn, tn = T_base_cam_nominal[:3, :3], T_base_cam_nominal[:3, 3]

    def pose(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rv, tr = model.offsets(t)
        Rc = Rn @ Rotation.from_rotvec(rv).as_matrix()
        return Rc, tn[None] + tr @ Rn.T

    t_frames = np.arange(0.0, duration_s, 1.0 / fps)
    Rf, pf = pose(t_frames)
    T_true = np.tile(np.eye(4), (len(t_frames), 1, 1))
    T_true[:, :3, :3] = Rf
    T_true[:, :3, 3] = pf
    # IMU: orientation and position of the IMU frame; rates by central differences (h = 0.1 ms).
    t_imu = np.arange(-0.5, duration_s + 0.5, 1.0 / imu_hz)
    T_cam_imu = invert_transform(T_imu_cam)
    h = 1e-4

    def imu_pose(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Rc, pc = pose(t)
        return Rc @ T_cam_imu[:3, :3], pc + np.einsum("nij,j->ni", Rc, T_cam_imu[:3, 3])

    R0, p0 = imu_pose(t_imu)
    Rm, pm = imu_pose(t_imu - h)
    Rp, pp = imu_pose(t_imu + h)
    omega = Rotation.from_matrix(np.einsum("nji,njk->nik", Rm, Rp)).as_rotvec() / (2 * h)
    acc_w = (pp - 2 * p0 + pm) / (h * h)
    g_w = np.array([0.0, 0.0, -GRAVITY_M_S2])
    f_body = np.einsum("nji,nj->ni", R0, acc_w - g_w)
    n = len(t_imu)
    gyro = omega + rng.normal(0, gyro_bias, 3) + rng.normal(0, gyro_noise, (n, 3))
    acc = f_body + rng.normal(0, acc_bias, 3) + rng.normal(0, acc_noise, (n, 3))
    yaw0 = rng.uniform(-np.pi, np.pi)
    R_world_base = Rotation.from_rotvec([0.0, 0.0, yaw0]).as_matrix()
    drift = Rotation.from_rotvec(
        np.outer(np.radians(0.1 / 60.0) * (t_imu - t_imu[0]), [0.0, 0.0, 1.0])
    ).as_matrix()
    noise = Rotation.from_rotvec(rng.normal(0, np.radians(attitude_noise_deg), (n, 3))).as_matrix()
    R_att = drift @ (R_world_base @ R0) @ noise
    return {
        "t_frames": t_frames,
        "T_base_cam_true": T_true,
        "T_base_cam_nominal": T_base_cam_nominal,
        "imu": {
            "t_s": t_imu - imu_clock_offset_s,
            "acc": acc,
            "gyro": gyro,
            "quat_xyzw": Rotation.from_matrix(R_att).as_quat(),
            "omega_true": omega,
            "acc_lin_true": np.einsum("nji,nj->ni", R0, acc_w),
        },
        "T_imu_cam": T_imu_cam,
        "imu_clock_offset_s": imu_clock_offset_s,
        "R_world_base": R_world_base,
        "model": model,
    }


def vibration_points(
    stream: dict[str, Any],
    targets_base: np.ndarray,
    rng: np.random.Generator,
    *,
    sigma_m: float = 0.002,
    blur_gain: float = 0.5,
    theta_a: float = 1.0,
    theta_w: float = 5.0,
    outlier_fraction: float = 0.01,
    drop_fraction: float = 0.02,
    loss: tuple[float, float] | None = None,
) -> dict[str, np.ndarray]:
    """Per-frame localised points of static targets seen from the vibrating camera of
    :func:`vibration_stream` — the localisation stage's output without rendering.

    Measurement model: the true camera-frame centre plus isotropic noise of σ =
    ``sigma_m · (1 + blur_gain · δ)``, δ the true motion intensity (motion blur and rolling
    shutter degrade depth and detection as the camera moves), 30 mm outliers in
    ``outlier_fraction`` of the rows, ``drop_fraction`` of the frames missing, and no
    detections during ``loss`` = (start, duration) s (target lost behind a leaf).

    Returns arrays over rows: ``frame`` (index), ``t_s``, ``target``, ``p_cam`` (n, 3),
    ``truth_base`` (n, 3), ``truth_cam`` (n, 3).
    """
    t = stream["t_frames"]
    T = stream["T_base_cam_true"]
    imu = stream["imu"]
    # true motion intensity at the frame times (true rates, nearest IMU sample)
    from calibkit.fusion import motion_weights

    ti = imu["t_s"] + stream["imu_clock_offset_s"]  # IMU clock -> true time
    k = np.clip(np.searchsorted(ti, t), 0, len(ti) - 1)
    delta, _ = motion_weights(
        np.linalg.norm(imu["acc_lin_true"][k], axis=1),
        np.linalg.norm(imu["omega_true"][k], axis=1),
        theta_a=theta_a,
        theta_w=theta_w,
    )
    keep = rng.random(len(t)) >= drop_fraction
    if loss is not None:
        keep &= ~((t >= loss[0]) & (t < loss[0] + loss[1]))
    rows: dict[str, list[Any]] = {
        k_: [] for k_ in ("frame", "t_s", "target", "p_cam", "truth_base", "truth_cam")
    }
    Tinv = np.linalg.inv(T)
    for j, c in enumerate(np.asarray(targets_base, float).reshape(-1, 3)):
        pc = np.einsum("nij,j->ni", Tinv[:, :3, :3], c) + Tinv[:, :3, 3]
        sig = sigma_m * (1 + blur_gain * delta)
        meas = pc + rng.normal(size=pc.shape) * sig[:, None]
        out = rng.random(len(t)) < outlier_fraction
        d = rng.normal(size=(int(out.sum()), 3))
        meas[out] += 0.03 * d / np.linalg.norm(d, axis=1, keepdims=True)
        idx = np.flatnonzero(keep)
        rows["frame"].append(idx)
        rows["t_s"].append(t[idx])
        rows["target"].append(np.full(len(idx), j))
        rows["p_cam"].append(meas[idx])
        rows["truth_base"].append(np.tile(c, (len(idx), 1)))
        rows["truth_cam"].append(pc[idx])
    order = np.lexsort((np.concatenate(rows["target"]), np.concatenate(rows["t_s"])))
    return {k_: np.concatenate(v)[order] for k_, v in rows.items()}


def make_vibration_dataset(
    out_dir: str | Path,
    level: str,
    rng: np.random.Generator,
    *,
    duration_s: float = 10.0,
    fps: float = 30.0,
    imu_hz: float = 200.0,
    n_targets: int = 3,
    occlusion: str = "slight",
    render: bool = True,
    camera: CameraModel | None = None,
    attitude: bool = True,
    imu_clock_offset_s: float = 0.0,
    object_size_m: float | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A vibrating eye-in-hand stream of static fruit (60-84 mm, or ``object_size_m``
    ± 5 % each: the radii are in ``vibration.yaml``), with IMU and ground truth.

    Files: ``imu.csv`` (see :func:`calibkit.datasets.read_imu_csv`), ``frames.csv`` (``frame,
    t_s``), ``robot_poses.csv`` (nominal ``T_base_ee`` per frame — what the robot reports),
    ``handeye_truth.yaml`` (``T_ee_cam``), ``T_imu_cam.yaml``, ``truth.csv`` (per frame and
    target: centre in the true camera frame and in the base frame, m), ``camera.yaml``.
    ``render=True`` adds RGB-D frames (``rgb/``, ``depth/``, ``labels/``, ``boxes.csv``) to
    run the localisation on; ``render=False`` writes ``points.csv`` directly (localisation
    output with the noise model of :func:`vibration_points`), for long streams.
    """
    from calibkit.datasets import write_imu_csv
    from calibkit.fusion import ImuStream
    from calibkit.io import provenance as made

    prov = dict(provenance) if provenance is not None else made()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cam = camera if camera is not None else SCENE_CAMERA
    st = vibration_stream(
        level, rng, duration_s=duration_s, fps=fps, imu_hz=imu_hz, imu_clock_offset_s=imu_clock_offset_s
    )  # fmt: skip
    c_base, radii, occl = _static_targets(
        cam, st["T_base_cam_nominal"], n_targets, occlusion, rng, object_size_m
    )
    names = [f"frame_{i:05d}" for i in range(len(st["t_frames"]))]
    if render:
        truth_rows = _render_stream(out, cam, st, names, c_base, radii, occl, rng)
    else:
        truth_rows = _point_stream(out, st, names, c_base, rng)
    _write_stream_truth(out, st, names, truth_rows)
    i = st["imu"]
    imu = ImuStream(i["t_s"], i["acc"], i["gyro"], i["quat_xyzw"])
    write_imu_csv(out / Layout.IMU, imu, attitude=attitude)
    _write_stream_meta(out, cam, st, {"kind": "vibration_truth", "level": level, "fps": fps, "imu_hz": imu_hz,
                       "duration_s": duration_s, "imu_clock_offset_s": imu_clock_offset_s,
                       "targets_base_m": c_base.tolist(), "radii_m": radii.tolist()}, prov)  # fmt: skip
    return {"frames": len(names), "targets": n_targets, "imu_samples": len(i["t_s"])}


def _static_targets(
    cam: CameraModel,
    Tn: np.ndarray,
    n: int,
    occlusion: str,
    rng: np.random.Generator,
    object_size_m: float | None = None,
) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float, float]]]:
    """Static fruit in front of the nominal camera, spread across the image: centres in
    the base frame (n, 3) m, radii (n,) m (60-84 mm fruit, or ``object_size_m`` ± 5 %) and
    one occluder (hidden share, gap, angle) each."""
    W, H = cam.size
    uv = np.column_stack([rng.uniform(0.25, 0.75, n) * W, rng.uniform(0.25, 0.75, n) * H])
    uv = uv[np.argsort(uv[:, 0])]
    z = rng.uniform(0.55, 0.8, n)
    c_base = cam.unproject(uv, z) @ Tn[:3, :3].T + Tn[:3, 3]
    radii = (
        rng.uniform(0.03, 0.042, n)
        if object_size_m is None
        else object_size_m / 2 * rng.uniform(0.95, 1.05, n)
    )
    lo, hi = OCCLUSION_LEVELS[occlusion]
    occl = [
        (rng.uniform(lo, hi), rng.uniform(0.02, 0.06), rng.uniform(0, 2 * np.pi)) for _ in range(n)
    ]
    return c_base, radii, occl


def _fmt(v: np.ndarray) -> list[str]:
    return [f"{x:.6f}" for x in v]


def _render_stream(
    out: Path,
    cam: CameraModel,
    st: dict[str, Any],
    names: list[str],
    c_base: np.ndarray,
    radii: np.ndarray,
    occl: list[tuple[float, float, float]],
    rng: np.random.Generator,
) -> list[list[Any]]:
    """RGB-D frames of the targets from the true (vibrating) camera; the truth rows."""
    for sub in (Layout.RGB, Layout.DEPTH, Layout.LABELS):
        (out / sub).mkdir(exist_ok=True)
    t = st["t_frames"]
    Tinv = np.linalg.inv(st["T_base_cam_true"])
    rows_b, truth_rows = [], []
    for i, name in enumerate(names):
        cc = c_base @ Tinv[i, :3, :3].T + Tinv[i, :3, 3]
        fr = render_scene_frame(
            cam, rng, layout={"centres_cam": cc, "radii": radii, "occluders": occl}
        )
        for k, j, b in write_rgbd_frame(out, name, fr, 0.001, cam.size):
            rows_b.append((name, k, b))
            truth_rows.append([name, f"{t[i]:.6f}", k, j, *_fmt(cc[j]), *_fmt(c_base[j])])
    write_boxes_csv(out, rows_b)
    return truth_rows


def _point_stream(
    out: Path, st: dict[str, Any], names: list[str], c_base: np.ndarray, rng: np.random.Generator
) -> list[list[Any]]:
    """``points.csv`` with the noise model of :func:`vibration_points`; the truth rows."""
    from calibkit.io import atomic_write, csv_text

    pts = vibration_points(st, c_base, rng)
    rows = zip(pts["frame"], pts["t_s"], pts["target"], pts["p_cam"], pts["truth_cam"], pts["truth_base"], strict=True)  # fmt: skip
    points, truth_rows = [], []
    for f, ts, tg, p, pc, pb in rows:
        points.append([names[f], f"{ts:.6f}", tg, *_fmt(p), "ok", ""])
        truth_rows.append([names[f], f"{ts:.6f}", tg, tg, *_fmt(pc), *_fmt(pb)])
    with atomic_write(out / Layout.POINTS, newline="") as fh:
        fh.write(
            csv_text(
                ["frame", "t_s", "box", "x_cam_m", "y_cam_m", "z_cam_m", "status", "reason"], points
            )
        )
    return truth_rows


def _write_stream_truth(
    out: Path, st: dict[str, Any], names: list[str], truth_rows: list[list[Any]]
) -> None:
    """``truth.csv``, ``frames.csv`` and the nominal robot poses of every frame."""
    from calibkit.io import PoseTable, atomic_write, csv_text, write_poses_csv

    header = ["frame", "t_s", "box", "target", "x_cam_m", "y_cam_m", "z_cam_m", "x_base_m", "y_base_m", "z_base_m"]  # fmt: skip
    with atomic_write(out / Layout.TRUTH, newline="") as fh:
        fh.write(csv_text(header, truth_rows))
    t = st["t_frames"]
    with atomic_write(out / Layout.FRAMES, newline="") as fh:
        fh.write("frame,t_s\n")
        fh.writelines(f"{n},{ti:.6f}\n" for n, ti in zip(names, t, strict=True))
    T_base_ee = st["T_base_cam_nominal"] @ invert_transform(SCENE_T_EE_CAM)
    write_poses_csv(out / Layout.ROBOT_POSES, PoseTable(np.tile(T_base_ee, (len(t), 1, 1)), tuple(names), "T_base_ee"))  # fmt: skip


def _write_stream_meta(
    out: Path,
    cam: CameraModel,
    st: dict[str, Any],
    vibration: dict[str, Any],
    prov: Mapping[str, Any],
) -> None:
    """The true mount, ``T_imu_cam``, the camera and the vibration settings."""
    from calibkit.camera import save_camera
    from calibkit.io import write_yaml

    write_handeye_truth(out / Layout.HANDEYE_TRUTH, SCENE_T_EE_CAM, prov)
    T_ic = transform_entry(st["T_imu_cam"])
    write_yaml(
        out / Layout.T_IMU_CAM,
        {"kind": "transform", "name": "T_imu_cam", "T_imu_cam": T_ic, **prov},
    )
    save_camera(out / Layout.CAMERA, cam, extra={"depth_scale_m_per_unit": 0.001, **prov})
    write_yaml(out / Layout.VIBRATION, {**vibration, **prov})


def vibration_stage_errors(
    level: str,
    rng: np.random.Generator,
    *,
    duration_s: float = 20.0,
    attitude: bool = True,
    params: Any = None,
) -> Any:
    """A points-only vibrating stream (one static target 0.65 m ahead of the camera) fused
    with :func:`calibkit.fusion.fuse_points` and scored by
    :func:`calibkit.evaluate.stage_errors` — the per-stage comparison used by the demo, the
    accuracy benchmark and the tests. ``attitude=False`` drops the IMU's own attitude (the
    gyro is integrated)."""
    import pandas as pd

    from calibkit.evaluate import stage_errors
    from calibkit.fusion import ImuStream, fuse_points

    st = vibration_stream(level, rng, duration_s=duration_s)
    Tn = st["T_base_cam_nominal"]
    target = (Tn[:3, :3] @ np.array([0.02, -0.01, 0.65]) + Tn[:3, 3])[None]
    pts = vibration_points(st, target, rng)
    i = st["imu"]
    imu = ImuStream(i["t_s"], i["acc"], i["gyro"], i["quat_xyzw"] if attitude else None)
    n = len(pts["t_s"])
    df = fuse_points(
        pts["frame"].astype(str), pts["t_s"], pts["p_cam"], np.tile(Tn, (n, 1, 1)),
        imu=imu, T_imu_cam=st["T_imu_cam"], params=params,
    )  # fmt: skip
    truth = pd.DataFrame({"frame": pts["frame"].astype(str), "target": pts["target"].astype(str)})
    truth[["x", "y", "z"]] = pts["truth_base"]
    return stage_errors(df, truth)
