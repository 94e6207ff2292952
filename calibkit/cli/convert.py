"""``calibkit convert``: camera files and pose tables between formats."""

from __future__ import annotations

from pathlib import Path

import click

from calibkit.errors import InputError

CAMERA_HELP = "ros (camera_info YAML), opencv (FileStorage YAML/XML), json, realsense (SDK JSON), kalibr (camchain YAML), mrcal (.cameramodel), visp (ViSP camera XML)"
POSE_HELP = "csv (calibkit pose CSV; --to quat|matrix|euler picks its form), tum, kitti, matrix4x4, visp-pose (θu YAML), moveit-samples and camodocal (read only)"


@click.command(
    epilog="""\b
Examples:
  calibkit convert camera.yaml camera.xml                 # ROS YAML -> OpenCV XML
  calibkit convert camera.yaml cv.yaml --to opencv        # OpenCV FileStorage YAML
  calibkit convert rs.json camera.yaml                    # RealSense intrinsics -> ROS
  calibkit convert camchain.yaml cam1.yaml --camera-name cam1   # Kalibr -> ROS
  calibkit convert camera.yaml camera.cameramodel         # ROS -> mrcal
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
    help=f"Output format. Cameras: {CAMERA_HELP}. Poses: {POSE_HELP}.",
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
    help="Which camera of a multi-camera file (Kalibr camchain: cam0, cam1, ...; ViSP: <name>).",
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
    if not src.exists():
        raise InputError(f"{src}: file not found")
    from calibkit.formats import POSE_FILE_FORMATS

    src_pose = _pose_format(src, from_)
    to_fmt = to if to not in ("quat", "matrix", "euler") else "csv"
    is_pose_out = to_fmt in ("csv", *POSE_FILE_FORMATS) or dst.suffix.lower() == ".csv"
    dst_pose = _pose_format(dst, to_fmt, output=True) if (src_pose or is_pose_out) else None
    if src_pose or dst_pose:
        from calibkit.formats import read_pose_file, write_pose_file
        from calibkit.io import POSE_FORMS, read_poses_csv, write_poses_csv

        if not src_pose:
            raise InputError(
                f"{src}: cannot tell the pose format; give --from ({', '.join(('csv', *POSE_FILE_FORMATS))})"
            )
        if not dst_pose:
            raise InputError(
                f"{dst}: cannot tell the pose format; give --to ({', '.join(('csv', *POSE_FILE_FORMATS))})"
            )
        table = (
            read_poses_csv(src, unit=unit)
            if src_pose == "csv"
            else read_pose_file(src, src_pose, part=part)
        )
        if dst_pose == "csv":
            form = to if to in POSE_FORMS else "quat"
            write_poses_csv(dst, table, form=form, euler_seq=euler_seq, degrees=angle_unit == "deg")
        else:
            write_pose_file(dst, table, dst_pose)
        obj.info(
            f"wrote {len(table)} poses ({dst_pose}{'' if dst_pose != 'csv' else ', ' + (to if to in POSE_FORMS else 'quat') + ' form'}, metres) to {dst}"
        )
        return
    from calibkit.camera import load_camera_document, save_camera

    camera, _ = load_camera_document(src, fmt=from_, camera_name=camera_name)
    save_camera(dst, camera, fmt=to)
    obj.info(f"wrote {camera.model} camera {camera.width}x{camera.height} to {dst}")


def _pose_format(path: Path, given: str | None, *, output: bool = False) -> str | None:
    """The pose-file format of ``path`` (None: a camera file)."""
    from calibkit.formats import POSE_FILE_FORMATS

    if given in ("csv", *POSE_FILE_FORMATS):
        return given
    if given is not None:
        return None  # a camera format
    ext = path.suffix.lower()
    if ext == ".csv":
        return "csv"
    if ext == ".txt":
        raise InputError(
            f"{path}: a .txt pose file may be TUM, KITTI or 4x4 matrices; say which with --{'to' if output else 'from'} tum|kitti|matrix4x4"
        )
    if output or not path.is_file():
        return None
    head = path.read_text(encoding="utf-8", errors="replace")[:2000]
    if ext == ".json" and head.lstrip().startswith("[["):
        return "moveit-samples"
    if ext in (".yaml", ".yml"):
        if "frameCount" in head and "T1_0" in head:
            return "camodocal"
        if "rows: 6" in head and "cols: 1" in head:
            return "visp-pose"
    return None
