"""A rehearsal of docs/guide.md: every file the guide's commands read, at the paths they
name, from one synthetic rig with known truth (``calibkit synth guide``).

The rig: the clean preset's 1280x720 camera on the flange of a UR5e (eye-in-hand), the
guide's ChArUco board. Everything a user records is written where the guide expects it;
everything a calibration should find is in ``truth/``; what the guide's commands write
(camera.yaml, robot_poses.csv, handeye.yaml, …) is left to them.

==========================  =========  ===============================================
path                        guide      what it is
==========================  =========  ===============================================
targets/*.yaml              §1, §2, §4 the board specs the guide names
rs_intrinsics.txt           §2         ``rs-enumerate-devices -c`` text (factory values)
shots/cam/                  §2         20 ChArUco views for the intrinsics
shots/he/, joints.csv       §3, §4     15 stations of the UR5e (images stNN.png, joints)
my_arm.urdf                 §3         the UR5e chain as a vendor URDF (base_link, tool0)
samples.yaml                §4         the same stations as MoveIt Calibration saves them
kin/                        §4b        40 stations of a UR5e with typical row errors
lt/                         §4b        the same for a laser tracker (tracker.csv, mm)
frames/                     §5         RGB-D frames of fruit seen by the rig's camera
stream/, T_imu_cam.yaml     §5b        a vibrating stream (the rig's mount), IMU log
trial.csv                   §6         a measured table: 10 targets x 3 trials
truth/                                 the camera, mount, board pose and row errors
==========================  =========  ===============================================
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.synthetic.intrinsics import DEFAULT_INTRINSICS_TARGET
from calibkit.targets import TargetSpec

#: the guide's boards, as in the repository's targets/ folder
GUIDE_TARGETS = {
    "charuco_12x9_30mm_22mm_5x5_100": TargetSpec(
        type="charuco",
        name="charuco_12x9_30mm_22mm_5x5_100",
        squares=(12, 9),
        square_size_m=0.030,
        marker_size_m=0.022,
        dictionary="DICT_5X5_100",
    ),
    "checkerboard_9x6_25mm": DEFAULT_INTRINSICS_TARGET,
}

GUIDE_ROBOT = "ur5e"
OCCLUSIONS = ("none", "partial", "heavy")


def _move_contents(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True, exist_ok=True)
    for p in sorted(src.iterdir()):
        shutil.move(str(p), str(dst / p.name))


def rs_enumerate_text(camera: Any, serial: str = "000000000000") -> str:
    """The intrinsics block of ``rs-enumerate-devices -c`` (the layout of librealsense's
    tools/enumerate-devices) for a colour stream with ``camera``'s values and a depth
    stream, as a D435 prints it."""

    def block(name: str, w: int, h: int, fmts: str, K: np.ndarray, model: str, d: Any) -> str:
        coeffs = "  \t".join(f"{v:.9g}" for v in d)
        return (
            f' Intrinsic of "{name}" / {w}x{h} / {{{fmts}}}\n'
            f"  Width:      \t{w}\n  Height:     \t{h}\n"
            f"  PPX:        \t{K[0, 2]:.12g}\n  PPY:        \t{K[1, 2]:.12g}\n"
            f"  Fx:         \t{K[0, 0]:.12g}\n  Fy:         \t{K[1, 1]:.12g}\n"
            f"  Distortion: \t{model}\n  Coeffs:     \t{coeffs}\n\n"
        )

    d5 = np.zeros(5)
    d5[: min(5, len(camera.dist))] = np.asarray(camera.dist)[:5]
    K_depth = np.array([[640.0, 0, 640.0], [0, 640.0, 360.0], [0, 0, 1]])
    return (
        "Device info:\n    Name                          : \tIntel RealSense D435\n"
        f"    Serial Number                 : \t{serial}\n\nIntrinsic Parameters:\n\n"
        + block("Depth", 1280, 720, "Z16", K_depth, "Brown Conrady", np.zeros(5))
        + block(
            "Color",
            camera.width,
            camera.height,
            "YUYV/BGR8/RGBA8/BGRA8/Y16/RGB8",
            np.asarray(camera.K),
            "Brown Conrady",
            d5,
        )
    )


def vendor_urdf(table: Any) -> str:
    """``table``'s chain as a vendor writes it: root link ``base_link``, a ``tool0``
    frame at the flange (a fixed joint, identity), as UR's and most vendors' URDFs."""
    import xml.etree.ElementTree as ET

    from calibkit.urdf import table_to_urdf

    root = ET.fromstring(table_to_urdf(table, name=table.name).split("\n", 1)[1])
    for el in root.iter():
        if el.tag == "link" and el.get("name") == "base":
            el.set("name", "base_link")
        if el.tag == "parent" and el.get("link") == "base":
            el.set("link", "base_link")
    ET.SubElement(root, "link", name="tool0")
    j = ET.SubElement(root, "joint", name="flange_tool0", type="fixed")
    ET.SubElement(j, "parent", link="flange")
    ET.SubElement(j, "child", link="tool0")
    ET.SubElement(j, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def trial_table(rng: np.random.Generator, n_targets: int = 10, n_trials: int = 3) -> str:
    """A measured table as §6 shows it (mm, base frame): each target's true centre
    (a total station's), three trials each, the prediction with a per-occlusion bias
    along the camera ray (-z) and noise growing with occlusion."""
    from calibkit.io import csv_text

    sigma = {"none": 1.2, "partial": 2.0, "heavy": 3.0}
    bias_z = {"none": -0.5, "partial": -2.0, "heavy": -4.0}
    rows = []
    for k in range(n_targets):
        occ = OCCLUSIONS[k % len(OCCLUSIONS)]
        t = rng.uniform([450, -250, 80], [750, 250, 350])
        for trial in range(1, n_trials + 1):
            p = t + np.array([0, 0, bias_z[occ]]) + rng.normal(0, sigma[occ], 3)
            rows.append([f"T{k + 1:02d}", trial, occ, *(f"{v:.1f}" for v in (*t, *p))])
    header = ["target_id", "trial", "occlusion", "true_x", "true_y", "true_z"]
    return csv_text([*header, "pred_x", "pred_y", "pred_z"], rows, lineterminator="\n")


def moveit_samples(
    stations: list[dict[str, Any]], rng: np.random.Generator, *, rot_deg: float, trans_mm: float
) -> str:
    """Stations as MoveIt Calibration's GUI saves them ("Save samples": a YAML list of
    ``effector_wrt_world`` = T_base_ee and ``object_wrt_sensor`` = T_cam_target, 4x4
    row-major, metres), each pose perturbed by ``rot_deg`` / ``trans_mm`` per axis."""
    from calibkit.synthetic.handeye import perturb_pose

    lines = []
    for st in stations:
        Tb = perturb_pose(np.asarray(st["T_base_ee"], float), rng, rot_deg, trans_mm)
        Tc = perturb_pose(np.asarray(st["T_cam_target"], float), rng, rot_deg, trans_mm)
        lines.append("- effector_wrt_world: [" + ", ".join(f"{v:.12g}" for v in Tb.ravel()) + "]")
        lines.append("  object_wrt_sensor: [" + ", ".join(f"{v:.12g}" for v in Tc.ravel()) + "]")
    return "\n".join(lines) + "\n"


def _remount_stream(folder: Path, T_ee_cam: np.ndarray, prov: dict[str, Any]) -> None:
    """Put a vibrating stream's camera on the rig's mount: the camera poses (and so the
    truth) stay, the flange poses become ``T_base_cam · T_ee_cam⁻¹``."""
    from calibkit.geometry import invert_transform
    from calibkit.io import PoseTable, read_poses_csv, write_poses_csv
    from calibkit.synthetic import SCENE_T_EE_CAM
    from calibkit.synthetic.scenes import write_handeye_truth

    poses = read_poses_csv(folder / "robot_poses.csv", name="T_base_ee")
    T = poses.T @ SCENE_T_EE_CAM @ invert_transform(T_ee_cam)
    write_poses_csv(folder / "robot_poses.csv", PoseTable(T=T, ids=poses.ids, name="T_base_ee"))
    write_handeye_truth(folder / "handeye_truth.yaml", T_ee_cam, prov)


def make_guide_rehearsal(
    out_dir: str | Path, rng: np.random.Generator, *, provenance: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write the rehearsal folder (see the module docstring) into ``out_dir`` (an empty
    folder the caller commits); returns the truth: the camera's K (px), the mount
    ``T_ee_cam`` (m) and the board pose ``T_base_target`` (m)."""
    from calibkit.camera import save_camera
    from calibkit.io import write_yaml
    from calibkit.kinematics import load_robot
    from calibkit.synthetic import INTRINSICS_PRESETS, make_intrinsics_dataset, make_scene_dataset
    from calibkit.synthetic.handeye import make_handeye_image_dataset
    from calibkit.synthetic.kinematic import make_kinematic_dataset
    from calibkit.synthetic.vibration import make_vibration_dataset

    out = Path(out_dir)
    prov = provenance or {}
    work, truth = out / ".work", out / "truth"
    work.mkdir()
    truth.mkdir()
    (out / "targets").mkdir()
    for name, spec in GUIDE_TARGETS.items():
        write_yaml(out / "targets" / f"{name}.yaml", spec.to_dict())
    board = GUIDE_TARGETS["charuco_12x9_30mm_22mm_5x5_100"]
    cam = INTRINSICS_PRESETS["clean"].camera
    save_camera(truth / "camera.yaml", cam)
    (out / "rs_intrinsics.txt").write_text(rs_enumerate_text(cam))

    (work / "cam").mkdir()
    make_intrinsics_dataset(work / "cam", board, rng, preset="clean", n_views=20, provenance=prov)
    _move_contents(work / "cam" / "images", out / "shots" / "cam")

    robot = load_robot(GUIDE_ROBOT)
    (work / "he").mkdir()
    he = make_handeye_image_dataset(
        work / "he", "eye-in-hand", 15, rng, camera=cam, spec=board, robot=robot, provenance=prov
    )
    _move_contents(work / "he" / "images", out / "shots" / "he")
    shutil.move(str(work / "he" / "joints.csv"), str(out / "joints.csv"))
    shutil.move(str(work / "he" / "truth.yaml"), str(truth / "handeye.yaml"))
    (out / "my_arm.urdf").write_text(vendor_urdf(robot.table))
    (out / "samples.yaml").write_text(
        moveit_samples(he["stations"], rng, rot_deg=0.05, trans_mm=0.2)
    )

    for sub, setup in (("kin", "eye-in-hand"), ("lt", "tracker")):
        (out / sub).mkdir()
        make_kinematic_dataset(out / sub, robot, setup, 40, rng, level="typical", provenance=prov)
        shutil.move(str(out / sub / "truth.yaml"), str(truth / f"{sub}.yaml"))
        (out / sub / "robot_poses.csv").unlink()  # the nominal FK: the guide computes it
        if setup == "tracker":
            shutil.move(str(out / sub / "positions.csv"), str(out / sub / "tracker.csv"))

    X = np.asarray(he["T_ee_cam"], float)
    (out / "frames").mkdir()
    make_scene_dataset(out / "frames", cam, rng, n_frames=12, T_ee_cam=X, provenance=prov)
    (out / "stream").mkdir()
    make_vibration_dataset(
        out / "stream", "moderate", rng, duration_s=4.0, fps=15.0, camera=cam, provenance=prov
    )  # 60 frames at 1280x720: the render is most of the rehearsal's time
    _remount_stream(out / "stream", X, prov)
    shutil.move(str(out / "stream" / "T_imu_cam.yaml"), str(out / "T_imu_cam.yaml"))
    (out / "trial.csv").write_text(trial_table(rng))
    shutil.rmtree(work)
    summary = {
        "kind": "guide_rehearsal",
        "camera_K_px": np.asarray(cam.K).tolist(),
        "T_ee_cam": X.tolist(),
        "T_base_target": np.asarray(he["T_base_target"], float).tolist(),
    }
    write_yaml(truth / "README.yaml", {**summary, **prov})
    return summary
