"""Stages of ``calibkit demo``: each runs on synthetic data and returns a summary line.

Stages share a :class:`DemoContext`: the intrinsics stage leaves the calibrated camera and
its truth there, the hand-eye stage the estimated ``T_ee_cam`` and its truth, so that the
localisation stage runs through the *calibrated* chain and its error in the robot base
frame includes every calibration error before it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from calibkit.camera import CameraModel
from calibkit.results import ErrorData

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class DemoContext:
    """What the demo's stages hand on, filled in stage by stage (errors vs the truth:
    intrinsics ``(error px, 1σ px)`` per parameter; hand-eye mm / deg; localisation
    RMSE per method and axis, mm; fusion RMSE per stage id, mm)."""

    camera_truth: CameraModel | None = None
    camera: CameraModel | None = None
    intrinsics: dict[str, tuple[float, float]] = field(default_factory=dict)
    intrinsics_rms_px: float = float("nan")
    T_ee_cam: np.ndarray | None = None
    T_ee_cam_truth: np.ndarray | None = None
    handeye_error_mm: float = float("nan")
    handeye_error_deg: float = float("nan")
    handeye_excluded: tuple[str, ...] = ()
    errors: ErrorData | None = None
    ideal_sphere_rmse_mm: float | None = None
    metrics: pd.DataFrame | None = None
    report: Path | None = None
    fusion: pd.Series | None = None


#: Estimators compared in the demo's localisation stage.
DEMO_METHODS = ("center", "median", "weighted_centroid", "sphere")


def stage_camera(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """Project random points through a distorted camera, lift them back with their
    depth, and report the worst 3D error; writes the camera to ``camera.yaml``."""
    from calibkit.camera import CameraModel, save_camera

    rng = np.random.default_rng(seed)
    cam = CameraModel(
        K=np.array([[615.0, 0.0, 320.5], [0.0, 615.0, 240.5], [0.0, 0.0, 1.0]]),
        dist=np.array([-0.12, 0.05, 4e-4, -3e-4, -0.01]),
        model="plumb_bob",
        width=640,
        height=480,
        name="demo_rgbd",
    )
    n = 10_000
    z = rng.uniform(0.3, 2.0, n)
    uv_true = np.column_stack([rng.uniform(0, 639, n), rng.uniform(0, 479, n)])
    p = cam.unproject(uv_true, z)
    uv = cam.project(p)
    p_back = cam.unproject(uv, p[:, 2])
    err = float(np.nanmax(np.linalg.norm(p_back - p, axis=1)))
    save_camera(out_dir / "camera.yaml", cam)
    return f"{n} points, worst round-trip error {err * 1e3:.2e} mm (camera.yaml written)"


def stage_kinematics(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """Forward kinematics of the shipped RM65-B table through pinocchio: the zero pose
    against its published height, and the table against its standard-DH twin."""
    from calibkit.kinematics import Robot, load_robot

    rng = np.random.default_rng(seed)
    robot = load_robot("rm65b")
    z_mm = 1000.0 * robot.fk(np.zeros(robot.n_joints))[2, 3]
    Q = robot.random_configurations(1000, rng)
    twin = Robot(robot.table.to_dh())
    diff_m = float(np.abs(robot.fk_many(Q)[:, :3, 3] - twin.fk_many(Q)[:, :3, 3]).max())
    return (
        f"RM65-B flange at zero joints {z_mm:.1f} mm above the base (published 850.5); "
        f"MD-H vs DH twin over 1000 poses: max {diff_m * 1e3:.1e} mm"
    )


def stage_intrinsics(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """Render 14 checkerboard views through a known 640x480 camera, calibrate from the
    images, and compare with the truth (error in units of the reported 1σ)."""
    from calibkit.camera import CameraModel, save_camera
    from calibkit.detect import detect_images, list_images
    from calibkit.intrinsics import calibrate
    from calibkit.io import atomic_dir
    from calibkit.render.intrinsics import write_intrinsics_report
    from calibkit.synthetic import (
        DEFAULT_INTRINSICS_TARGET,
        IntrinsicsPreset,
        make_intrinsics_dataset,
    )

    truth_cam = CameraModel(
        K=np.array([[612.0, 0.0, 321.4], [0.0, 611.2, 238.9], [0.0, 0.0, 1.0]]),
        dist=np.array([-0.11, 0.07, 3e-4, -2e-4, -0.01]),
        model="plumb_bob",
        width=640,
        height=480,
        name="demo_rgbd",
    )
    spec = DEFAULT_INTRINSICS_TARGET
    data = out_dir / "intrinsics_data"
    with atomic_dir(data) as tmp:
        make_intrinsics_dataset(
            tmp,
            spec,
            np.random.default_rng(seed),
            preset=IntrinsicsPreset(camera=truth_cam, n_views=14, distance_m=(0.3, 0.6)),
        )
    det = detect_images(list_images(data / "images"), spec)
    assert det.image_size is not None
    res = calibrate(det.views, det.image_size, camera_name="demo_rgbd")
    save_camera(out_dir / "camera_calibrated.yaml", res.camera, extra=res.file_fields())
    with atomic_dir(out_dir / "intrinsics_report") as tmp:
        write_intrinsics_report(res, det, tmp)
    errs = {
        k: (getattr(res.camera, k) - getattr(truth_cam, k)) / res.std[k]
        for k in ("fx", "fy", "cx", "cy")
    }
    ctx.camera_truth = truth_cam
    ctx.camera = res.camera
    ctx.intrinsics = {
        k: (getattr(res.camera, k) - getattr(truth_cam, k), res.std[k])
        for k in ("fx", "fy", "cx", "cy")
    }
    ctx.intrinsics_rms_px = res.rms_px
    worst = max(errs, key=lambda k: abs(errs[k]))
    return (
        f"{len(res.per_view)} views, RMS {res.rms_px:.3f} px; fx error {res.camera.fx - truth_cam.fx:+.2f} px "
        f"(1σ {res.std['fx']:.2f}); worst of fx/fy/cx/cy {worst} at {abs(errs[worst]):.1f}σ"
    )


def stage_handeye(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """15 eye-in-hand stations with noisy board poses and two corrupted robot poses:
    solve, exclude the bad stations, compare T_ee_cam with the truth."""
    from calibkit.geometry import make_transform, matrix_from_rotvec, transform_distance
    from calibkit.handeye import Station, calibrate_handeye
    from calibkit.render.files import write_handeye_result
    from calibkit.synthetic import HANDEYE_REGIMES, synth_handeye_stations

    rng = np.random.default_rng(seed)
    nz = HANDEYE_REGIMES["camera-noise"]
    st, truth = synth_handeye_stations(
        "eye-in-hand", 15, rng, robot_noise=nz["robot"], camera_noise=nz["camera"]
    )
    for k in (4, 11):  # a wrong joint log at two stations: 5 deg / 20 mm
        s = st[k]
        st[k] = Station(
            s.id,
            s.T_base_ee
            @ make_transform(
                matrix_from_rotvec(np.radians(5) * np.array([0.6, 0.0, 0.8])),
                [0.0115, -0.0115, 0.0115],
            ),
            s.T_cam_target,
        )
    res = calibrate_handeye(st, setup="eye-in-hand")
    write_handeye_result(out_dir / "handeye.yaml", res)
    mm, deg = transform_distance(res.X, truth["X"])
    ctx.T_ee_cam = res.camera_pose.T
    ctx.T_ee_cam_truth = truth["X"]
    ctx.handeye_error_mm, ctx.handeye_error_deg = float(mm), float(deg)
    ctx.handeye_excluded = tuple(e.id for e in res.excluded)
    assert res.verification is not None
    loo = res.verification.position_mm.median
    return (
        f"T_ee_cam error {float(mm):.2f} mm / {float(deg):.3f} deg (1σ {np.linalg.norm(res.std_translation_mm or [0]):.2f} mm); "
        f"excluded {', '.join(e.id for e in res.excluded) or 'none'} (corrupted: st04, st11); leave-one-out {loo:.2f} mm"
    )


def stage_localize(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """An eye-in-hand RGB-D dataset of occluded spheres rendered through the *true*
    camera and mount; every object located through the *calibrated* camera and hand-eye
    with each estimator of :data:`DEMO_METHODS`, compared in the base frame."""
    from calibkit.evaluate import evaluate_dataset
    from calibkit.io import atomic_dir
    from calibkit.synthetic import SCENE_CAMERA, SCENE_T_EE_CAM, make_scene_dataset

    # Without the calibration stages (library use), the scene's own camera and mount.
    cam_true = ctx.camera_truth or SCENE_CAMERA
    X_true = SCENE_T_EE_CAM if ctx.T_ee_cam_truth is None else ctx.T_ee_cam_truth
    data_dir = out_dir / "scene_data"
    with atomic_dir(data_dir) as tmp:
        info = make_scene_dataset(
            tmp, cam_true, np.random.default_rng(seed + 7), n_frames=16, T_ee_cam=X_true
        )
    cam = ctx.camera or cam_true
    X = X_true if ctx.T_ee_cam is None else ctx.T_ee_cam
    data = evaluate_dataset(data_dir, DEMO_METHODS, camera=cam, T_ee_cam=X)
    ideal = evaluate_dataset(data_dir, ["sphere"], camera=cam_true, T_ee_cam=X_true)
    ctx.errors = data
    e = (
        ideal.df[["pred_x", "pred_y", "pred_z"]].to_numpy()
        - ideal.df[["true_x", "true_y", "true_z"]].to_numpy()
    )
    ctx.ideal_sphere_rmse_mm = 1000 * float(np.sqrt(np.mean(np.sum(e * e, axis=1))))
    n = int((data.df["method"] == "sphere").sum())
    return (
        f"{info['frames']} frames, {info['objects']} objects behind occluders; "
        f"{n} located by the sphere fit (base frame, through the calibrated camera and hand-eye)"
    )


#: The demo's requirement on its own estimator (a fruit gripper's tolerance): RMSE per
#: axis in the base frame, mm, for the sphere fit through the calibrated chain.
DEMO_LIMIT_MM = {"x": 5.0, "y": 5.0, "z": 5.0}


def stage_report(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """The error report of the localisation stage: per method and occlusion level."""
    from calibkit.io import atomic_dir
    from calibkit.render.errors import write_error_report
    from calibkit.report import error_report

    data = ctx.errors
    if data is None:
        raise RuntimeError("the report stage needs the localisation stage first")
    from dataclasses import replace

    # the demo works in a temporary folder renamed at the end: name the data as it will be
    data = replace(data, source="../scene_data")
    summary = error_report(
        data, by=["method", "occlusion"], object_size_mm=75.0, seed=seed,
        limits_mm={"rmse": dict(DEMO_LIMIT_MM)}, verdict_by=["method"],
        verdict_where={"method": "sphere"},
    )  # fmt: skip
    with atomic_dir(out_dir / "report") as tmp:
        write_error_report(
            summary,
            tmp,
            title="calibkit demo: localisation of occluded fruit in the robot base frame",
            command="calibkit demo",
        )
    t = summary.metrics
    from calibkit.metrics import grouped_rows

    ctx.metrics = grouped_rows(t, ["method"], ["method", "occlusion"])
    ctx.report = out_dir / "report" / "report.html"
    verdict = "PASS" if summary.passed else "FAIL"
    return f"{len(t)} metric rows, 4 plots; {ctx.report}; verdict {verdict} (sphere RMSE ≤ 5 mm per axis)"


def stage_fusion(*, out_dir: Path, seed: int, ctx: DemoContext) -> str:
    """A 30 s stream from a severely vibrating eye-in-hand camera with a 200 Hz IMU: raw
    per-frame points vs the uniform window vs IMU compensation + adaptive window + Kalman."""
    from calibkit.synthetic import vibration_stage_errors

    t = vibration_stage_errors("severe", np.random.default_rng(seed + 11), duration_s=30.0)
    s = t.set_index("stage_id")["rmse_mm"]
    ctx.fusion = s
    return (
        f"{int(t['n'].iloc[0])} frames: RMSE raw {s['raw']:.1f} mm, window {s['window']:.1f} mm, "
        f"IMU window {s['imu-window']:.1f} mm, + Kalman {s['kalman']:.1f} mm"
    )


def summary_lines(ctx: DemoContext) -> list[str]:
    """The closing summary table: calibration errors vs truth, localisation RMSE per axis."""
    out = []
    if ctx.intrinsics:
        i = ctx.intrinsics
        out.append(
            "  intrinsics   "
            + "  ".join(
                f"{k} {i[k][0]:+.2f} px (1σ {i[k][1]:.2f})" for k in ("fx", "fy", "cx", "cy")
            )
            + f"  RMS {ctx.intrinsics_rms_px:.3f} px"
        )
    if ctx.T_ee_cam is not None:
        out.append(
            f"  hand-eye     T_ee_cam {ctx.handeye_error_mm:.2f} mm / {ctx.handeye_error_deg:.3f} deg off the truth; "
            f"excluded {', '.join(ctx.handeye_excluded) or 'none'}"
        )
    if ctx.metrics is not None:
        out.append("  localisation RMSE vs true centres, base frame [mm]:")
        out.append(f"    {'method':<18} {'n':>4} {'x':>7} {'y':>7} {'z':>7} {'3D':>7}")
        for m, g in ctx.metrics.groupby("method", sort=False, observed=True):
            r = {row["axis"]: row for _, row in g.iterrows()}
            out.append(
                f"    {m!s:<18} {int(r['x']['n']):>4} "
                + " ".join(f"{r[a]['rmse_mm']:>7.2f}" for a in ("x", "y", "z", "3d"))
            )
        if ctx.ideal_sphere_rmse_mm is not None:
            out.append(
                f"    (sphere with the true camera and hand-eye: 3D RMSE {ctx.ideal_sphere_rmse_mm:.2f} mm — the rest is calibration error)"
            )
    if ctx.fusion is not None:
        f = ctx.fusion
        out.append(
            f"  vibration    severe, 3D RMSE: raw {f['raw']:.1f} mm -> IMU + Kalman "
            f"{f['kalman']:.1f} mm"
        )
    return out
