"""Stages of ``calibkit demo``: each runs on synthetic data and returns a summary line."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def stage_camera(*, out_dir: Path, seed: int) -> str:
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


def stage_kinematics(*, out_dir: Path, seed: int) -> str:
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
