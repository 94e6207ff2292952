"""``calibkit convert``: camera files and pose tables between formats."""

from __future__ import annotations

from pathlib import Path

import click

from calibkit.errors import InputError

CAMERA_HELP = "ros (camera_info YAML), opencv (FileStorage YAML/XML), json, realsense (SDK JSON), kalibr (camchain YAML), mrcal (.cameramodel)"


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
"""
)
@click.argument("src", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("dst", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--from",
    "from_",
    metavar="FMT",
    help=f"Input camera format: {CAMERA_HELP}. Default: from the extension and content.",
)
@click.option(
    "--to",
    "to",
    metavar="FMT",
    help=f"Output format. Cameras: {CAMERA_HELP}. Pose tables (.csv): quat, matrix, euler.",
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
    "--camera-name", help="Which camera of a multi-camera file (Kalibr camchain: cam0, cam1, ...)."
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
) -> None:
    """Convert SRC to DST.

    Camera files (YAML/XML/JSON) convert between ROS camera_info, OpenCV
    FileStorage, calibkit JSON and RealSense intrinsics. Pose tables (.csv)
    convert between the quaternion (x_m,y_m,z_m,qx,qy,qz,qw), 4x4 matrix
    (m00..m33) and Euler (euler_SEQ_k_UNIT) forms; output is always metres.
    """
    if not src.exists():
        raise InputError(f"{src}: file not found")
    if src.suffix.lower() == ".csv" or dst.suffix.lower() == ".csv":
        from calibkit.io import POSE_FORMS, read_poses_csv, write_poses_csv

        if src.suffix.lower() != dst.suffix.lower():
            raise InputError(f"pose tables convert CSV to CSV; got {src.name} -> {dst.name}")
        form = to or "quat"
        if form not in POSE_FORMS:
            raise InputError(
                f"--to {form!r} is not a pose-table form; use one of {', '.join(POSE_FORMS)}"
            )
        table = read_poses_csv(src, unit=unit)
        write_poses_csv(dst, table, form=form, euler_seq=euler_seq, degrees=angle_unit == "deg")
        obj.info(f"wrote {len(table)} poses ({form} form, metres) to {dst}")
        return
    from calibkit.camera import load_camera_document, save_camera

    camera, _ = load_camera_document(src, fmt=from_, camera_name=camera_name)
    save_camera(dst, camera, fmt=to)
    obj.info(f"wrote {camera.model} camera {camera.width}x{camera.height} to {dst}")
