"""``calibkit convert``: camera files and pose tables between formats."""

from __future__ import annotations

from pathlib import Path

import click

CAMERA_HELP = "ros (camera_info YAML), opencv (FileStorage YAML/XML), json, realsense (SDK JSON), kalibr (camchain YAML), mrcal (.cameramodel), visp (ViSP camera XML)"
POSE_HELP = "csv (calibkit pose CSV; --to quat|matrix|euler picks its form), tum, kitti, matrix4x4, visp-pose (θu YAML), moveit-samples and camodocal (read only)"


@click.command(
    epilog="""\b
Examples:
  calibkit convert camera.yaml camera.xml                 # ROS YAML -> OpenCV XML
  calibkit convert camera.yaml cv.yaml --to opencv        # OpenCV FileStorage YAML
  calibkit convert rs.json camera.yaml                    # RealSense intrinsics -> ROS
  calibkit convert camchain.yaml cam1.yaml --camera-name cam1   # Kalibr -> ROS
  calibkit convert stereo.yml right.yaml --camera-name right    # OpenCV K1 D1 K2 D2 R T
  calibkit convert camchain.yaml stereo.yml --to opencv-stereo  # Kalibr cam0, cam1 -> K1 D1 K2 D2 R T
  calibkit convert camera.yaml camera.cameramodel         # ROS -> mrcal
  calibkit convert camera.yaml camchain.yaml --to kalibr --rostopic /cam0/image_raw
  calibkit convert poses.csv poses_T.csv --to matrix      # quaternion -> 4x4 rows
  calibkit convert poses.csv rpy.csv --to euler --euler-seq ZYX --angle-unit deg
  calibkit convert poses_mm.csv poses.csv --unit mm       # unlabelled x,y,z in mm
  calibkit convert franka_camera.xml camera.yaml          # ViSP camera XML -> ROS
  calibkit convert traj.txt traj.csv --from tum           # TUM trajectory -> pose CSV (ids = timestamps)
  calibkit convert poses.csv poses.txt --to kitti         # also matrix4x4, tum
  calibkit convert pose_samples.json robot.csv --part robot   # MoveIt Calibration samples
  calibkit convert TransformPairsInput.yml t1.csv --part T1   # CamOdoCal pairs
  calibkit convert rPe_1.yaml pose.csv                    # ViSP vpPoseVector (θu) -> CSV
"""
)
@click.argument("src", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("dst", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--from",
    "from_",
    metavar="FMT",
    help=f"Input format. Cameras: {CAMERA_HELP}. Poses: {POSE_HELP}. Default: from the extension and content.",
)
@click.option(
    "--to",
    "to",
    metavar="FMT",
    help=f"Output format. Cameras: {CAMERA_HELP}; opencv-stereo: both cameras of a stereo "
    "file (OpenCV K1 D1 K2 D2 R T, or a Kalibr camchain's cam0 and cam1) as an OpenCV "
    f"stereo file. Poses: {POSE_HELP}.",
)
@click.option(
    "--euler-seq",
    default="ZYX",
    show_default=True,
    help="Euler sequence for --to euler (upper case intrinsic, lower case extrinsic).",
)
@click.option(
    "--angle-unit",
    type=click.Choice(["deg", "rad"]),
    default="deg",
    show_default=True,
    help="Angle unit for --to euler.",
)
@click.option(
    "--unit",
    type=click.Choice(["m", "mm", "cm"]),
    default=None,
    help="Translation unit of an input pose table whose columns do not state it.",
)
@click.option(
    "--camera-name",
    help="Which camera of a multi-camera file (Kalibr camchain: cam0, cam1, ...; OpenCV stereo: left, right; ViSP: <name>).",
)
@click.option(
    "--ids",
    "ids_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Text file of one id per pose (e.g. image stems) for a pose file without ids (4x4 matrices, KITTI).",
)
@click.option(
    "--rostopic",
    metavar="TOPIC",
    help="Image topic a Kalibr camchain names (kalibr_calibrate_imu_camera needs it)  "
    "[default: /cam0/image_raw].",
)
@click.option(
    "--part",
    help="Which pose set of a paired file: robot | target (MoveIt pose_samples.json), T1 | T2 (CamOdoCal).",
)
@click.pass_obj
def convert(
    obj,
    src: Path,
    dst: Path,
    from_: str | None,
    to: str | None,
    euler_seq: str,
    angle_unit: str,
    unit: str | None,
    camera_name: str | None,
    ids_path: Path | None,
    rostopic: str | None,
    part: str | None,
) -> None:
    """Convert SRC to DST.

    Camera files convert between ROS camera_info, OpenCV FileStorage, calibkit
    JSON, RealSense intrinsics, Kalibr camchain, mrcal .cameramodel and ViSP XML;
    a conversion that would change the projection is refused with the reason.
    Poses convert between the calibkit CSV (quaternion, 4x4 or Euler form), TUM,
    KITTI, 4x4 text matrices and ViSP θu; MoveIt and CamOdoCal pair files are read.
    Lengths are metres.
    """
    from calibkit.workflows import convert_file

    obj.outputs([src, ids_path]).file(dst)
    result = convert_file(
        src, dst, from_=from_, to=to, euler_seq=euler_seq, degrees=angle_unit == "deg",
        unit=unit, camera_name=camera_name, part=part, provenance=obj.provenance([src]),
        rostopic=rostopic, ids=ids_path,
    )  # fmt: skip
    obj.info(result.summary)
