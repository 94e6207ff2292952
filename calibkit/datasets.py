"""The on-disk layout of calibkit's datasets, defined once, and the readers and writers
of the files in them.

A **scene** dataset (``calibkit synth scene``; any RGB-D set laid out the same way)::

    camera.yaml          the camera (+ depth_scale_m_per_unit)
    depth/<frame>.png    uint16 depth (or .tif / .npy float metres)
    rgb/<frame>.png      colour images
    labels/<frame>.txt   YOLO boxes
    boxes.csv            frame, box, class, x0, y0, x1, y1 (true visible-part boxes, px)
    truth.csv            per frame and box: centre and visible surface point (m), occlusion
    robot_poses.csv      T_base_ee per frame (eye-in-hand datasets)
    handeye_truth.yaml   the true T_ee_cam (eye-in-hand datasets)

A **stream** dataset (``calibkit synth scene --vibration``) adds ``imu.csv``,
``frames.csv`` (frame, t_s), ``T_imu_cam.yaml``, ``vibration.yaml`` and, for
points-only streams, ``points.csv`` (the localisation output) instead of the images.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.errors import InputError
from calibkit.fusion import ImuStream, check_monotonic

__all__ = [
    "OCCLUSION_ORDER",
    "Layout",
    "LocatedPoints",
    "dataset_camera",
    "is_stream",
    "read_frame_times",
    "read_imu_csv",
    "read_points_csv",
    "read_true_boxes",
    "write_imu_csv",
]


@dataclass(frozen=True)
class Layout:
    """File and folder names of a dataset under ``root``."""

    root: Path

    CAMERA = "camera.yaml"
    DEPTH = "depth"
    RGB = "rgb"
    LABELS = "labels"
    BOXES = "boxes.csv"
    TRUTH = "truth.csv"
    ROBOT_POSES = "robot_poses.csv"
    HANDEYE_TRUTH = "handeye_truth.yaml"
    IMU = "imu.csv"
    FRAMES = "frames.csv"
    T_IMU_CAM = "T_imu_cam.yaml"
    VIBRATION = "vibration.yaml"
    POINTS = "points.csv"

    def __truediv__(self, name: str) -> Path:
        return self.root / name

    def labels(self, frame: str) -> Path:
        return self.root / self.LABELS / f"{frame}.txt"

    def rgb(self, frame: str) -> Path:
        return self.root / self.RGB / f"{frame}.png"


#: Occlusion levels of scene datasets, in the order reports list them.
OCCLUSION_ORDER = ("none", "slight", "moderate", "severe")


def is_stream(root: str | os.PathLike[str]) -> bool:
    """Whether ``root`` is a stream dataset (an IMU and frame times)."""
    lay = Layout(Path(root))
    return (lay / Layout.IMU).is_file() and (lay / Layout.FRAMES).is_file()


def dataset_camera(root: str | os.PathLike[str], camera: Any = None) -> tuple[Any, float]:
    """The camera to localise with (``camera``, else the dataset's ``camera.yaml``) and
    the dataset's depth scale (m per uint16 unit; 1 mm when the file does not say)."""
    from calibkit.camera import load_camera_document

    cam_file = Layout(Path(root)) / Layout.CAMERA
    scale = 0.001
    cam = camera
    if cam_file.is_file():
        own, doc = load_camera_document(cam_file)
        cam = camera if camera is not None else own
        if "depth_scale_m_per_unit" in doc:
            v = doc["depth_scale_m_per_unit"]
            try:
                scale = float(v)
            except (TypeError, ValueError):
                scale = float("nan")
            if not (np.isfinite(scale) and scale > 0):
                raise InputError(
                    f"{cam_file}: depth_scale_m_per_unit must be a positive number (m per depth unit), got {v!r}"
                )
    elif camera is None:
        raise InputError(f"{cam_file}: file not found (give --camera)")
    return cam, scale


def read_true_boxes(root: str | os.PathLike[str]) -> dict[str, dict[int, np.ndarray]]:
    """The dataset's true (visible-part) boxes: ``{frame: {box index: (x0, y0, x1, y1)}}``."""
    from calibkit.io import read_csv_table

    tb = read_csv_table(Layout(Path(root)) / Layout.BOXES)
    out: dict[str, dict[int, np.ndarray]] = {}
    for f, k, b in zip(
        tb.column("frame"), tb.column("box"), tb.floats(["x0", "y0", "x1", "y1"]), strict=True
    ):
        out.setdefault(f, {})[int(k)] = b
    return out


def read_frame_times(path: str | os.PathLike[str]) -> dict[str, float]:
    """``frame, t_s`` rows as ``{frame: t_s}``."""
    from calibkit.io import read_csv_table

    ft = read_csv_table(path)
    if "frame" not in ft.header or "t_s" not in ft.header:
        raise InputError(f"{path}: expected columns frame, t_s; found: {', '.join(ft.header)}")
    out: dict[str, float] = {}
    for name, t, line in zip(ft.column("frame"), ft.floats(["t_s"]).ravel(), ft.lines, strict=True):
        if name in out:
            raise InputError(
                f"{path}: line {line}: frame {name!r} appears twice (each frame has one time)"
            )
        out[name] = float(t)
    return out


#: What an IMU at rest or vibrating on a robot reads: |a| near g = 9.81 m/s² (median over
#: the stream), rates within a MEMS gyro's range (±2000 °/s = 34.9 rad/s).
IMU_ACC_MEDIAN_M_S2 = (4.0, 30.0)
IMU_MAX_RATE_RAD_S = 35.0


def check_imu_units(acc: np.ndarray, gyro: np.ndarray, source: str) -> None:
    """Refuse accelerations in g (median |a| ≈ 1) or rates no gyro measures (deg/s read as
    rad/s on a fast motion): every fused point would be wrong."""
    a = float(np.median(np.linalg.norm(acc, axis=1)))
    lo, hi = IMU_ACC_MEDIAN_M_S2
    if not lo <= a <= hi:
        hint = " — this looks like g: multiply by 9.80665" if 0.5 <= a <= 2.0 else ""
        raise InputError(
            f"{source}: median |a| = {a:.3g}, but an IMU on a robot reads about 9.81 m/s² "
            f"(gravity); ax, ay, az must be in m/s²{hint}"
        )
    w = float(np.abs(gyro).max())
    if w > IMU_MAX_RATE_RAD_S:
        raise InputError(
            f"{source}: an angular rate of {w:.4g} rad/s is beyond any MEMS gyro (±34.9 rad/s = "
            "2000 °/s); wx, wy, wz must be in rad/s (deg/s × π/180)"
        )


# --------------------------------------------------------------------------- IMU


def read_imu_csv(path: str | os.PathLike[str], *, euler_seq: str = "ZYX") -> ImuStream:
    """IMU CSV: ``t_s, ax, ay, az`` (m/s²), ``wx, wy, wz`` (rad/s), optional attitude as
    ``roll_deg, pitch_deg, yaw_deg`` (or ``_rad``; sequence ``euler_seq``, default ZYX:
    ``R = Rz(yaw) Ry(pitch) Rx(roll)``) or ``qx, qy, qz, qw``."""
    from calibkit.geometry import check_quaternion_xyzw, matrix_from_euler, quat_xyzw_from_matrix
    from calibkit.io import read_csv_table

    t = read_csv_table(path)
    need = ["t_s", "ax", "ay", "az", "wx", "wy", "wz"]
    missing = [c for c in need if c not in t.header]
    if missing:
        raise InputError(
            f"{t.source}: missing IMU column(s) {', '.join(missing)}; found: {', '.join(t.header)} "
            "(expected t_s, ax, ay, az in m/s², wx, wy, wz in rad/s)"
        )
    if len(t.rows) < 2:
        raise InputError(f"{t.source}: an IMU stream needs at least 2 samples, got {len(t.rows)}")
    v = t.floats(need)
    check_monotonic(v[:, 0], t.source, "IMU", strict=True, lines=t.lines)
    check_imu_units(v[:, 1:4], v[:, 4:7], t.source)
    q = None
    if all(c in t.header for c in ("qx", "qy", "qz", "qw")):
        q = np.array(
            [check_quaternion_xyzw(r, source=t.source) for r in t.floats(["qx", "qy", "qz", "qw"])]
        )
    else:
        for unit in ("deg", "rad"):
            cols = [f"roll_{unit}", f"pitch_{unit}", f"yaw_{unit}"]
            if all(c in t.header for c in cols):
                rpy = t.floats(cols)
                order = {"Z": 2, "Y": 1, "X": 0}
                ang = rpy[:, [order[c.upper()] for c in euler_seq]]
                q = quat_xyzw_from_matrix(matrix_from_euler(ang, euler_seq, degrees=unit == "deg"))
                break
    return ImuStream(v[:, 0], v[:, 1:4], v[:, 4:7], q, t.source)


def write_imu_csv(path: Path, imu: ImuStream, *, attitude: bool = True) -> None:
    """An IMU stream as :func:`read_imu_csv` reads it (attitude as ZYX degrees)."""
    from calibkit.geometry import euler_from_matrix, matrix_from_quat_xyzw
    from calibkit.io import atomic_write

    cols = ["t_s", "ax", "ay", "az", "wx", "wy", "wz"]
    vals = [imu.t_s[:, None], imu.acc, imu.gyro]
    if attitude and imu.quat_xyzw is not None:
        ypr = euler_from_matrix(matrix_from_quat_xyzw(imu.quat_xyzw), "ZYX", degrees=True)
        cols += ["roll_deg", "pitch_deg", "yaw_deg"]
        vals.append(ypr[:, ::-1])
    M = np.hstack(vals)
    with atomic_write(path, newline="") as fh:
        fh.write("# IMU on the camera bracket: t_s on the IMU clock; specific force ax..az m/s^2 and rates wx..wz rad/s in the IMU frame"
                 + ("; attitude R_world_imu as ZYX yaw-pitch-roll, degrees" if len(cols) > 7 else "") + "\n")  # fmt: skip
        fh.write(",".join(cols) + "\n")
        np.savetxt(fh, M, delimiter=",", fmt="%.9g")


# --------------------------------------------------------------------------- localised points


@dataclass(frozen=True)
class LocatedPoints:
    """Rows of a localisation output: frame, time (s), camera-frame point (m; NaN for
    rejected rows) and the box index when the file has one."""

    frame: tuple[str, ...]
    t_s: np.ndarray
    p_cam: np.ndarray
    box: tuple[str, ...] | None
    source: str


def read_points_csv(
    path: str | os.PathLike[str], *, frames: str | os.PathLike[str] | None = None
) -> LocatedPoints:
    """The output of ``calibkit localize`` (``frame, [t_s], x_cam_m, y_cam_m, z_cam_m,
    [status]``): rows whose status is not ``ok`` get NaN points. Frame times come from a
    ``t_s`` column or, failing that, from ``frames`` (``frame, t_s``)."""
    from calibkit.io import read_csv_table

    tab = read_csv_table(path)
    need = ["frame", "x_cam_m", "y_cam_m", "z_cam_m"]
    missing = [c for c in need if c not in tab.header]
    if missing:
        raise InputError(
            f"{path}: missing column(s) {', '.join(missing)}; found: {', '.join(tab.header)}"
        )
    if not tab.rows:
        raise InputError(f"{path}: no rows")
    frame = tab.column("frame")
    if "t_s" in tab.header:
        t = tab.floats(["t_s"]).ravel()
        if frames is not None:  # two sources of frame times: they must agree
            tmap = read_frame_times(frames)
            for f, ts, line in zip(frame, t, tab.lines, strict=True):
                if f in tmap and abs(tmap[f] - ts) > 1e-6:
                    raise InputError(
                        f"{path}: line {line}: frame {f} at t_s {ts:.6f} but {frames} says {tmap[f]:.6f}; "
                        "give one source of frame times"
                    )
    elif frames is not None:
        tmap = read_frame_times(frames)
        miss = [f for f in frame if f not in tmap]
        if miss:
            raise InputError(f"{frames}: no timestamp for frame {miss[0]}")
        t = np.array([tmap[f] for f in frame])
    else:
        raise InputError(f"{path}: no t_s column; give the frame timestamps with --frames")
    p_cam = tab.floats(need[1:], allow_empty=True)  # rejected rows have empty coordinates
    if "status" in tab.header:
        p_cam[np.array(tab.column("status")) != "ok"] = np.nan
    box = tuple(tab.column("box")) if "box" in tab.header else None
    if box is not None:
        seen: dict[tuple[str, str], int] = {}
        for key, line in zip(zip(frame, box, strict=True), tab.lines, strict=True):
            if key in seen:
                raise InputError(
                    f"{path}: line {line}: frame {key[0]!r}, box {key[1]} repeats line {seen[key]}"
                )
            seen[key] = line
    _check_point_range(p_cam, tab.source)
    return LocatedPoints(tuple(frame), t, p_cam, box, tab.source)


#: Farthest a localised point may be from the camera (m): beyond any RGB-D sensor.
MAX_POINT_RANGE_M = 20.0


def _check_point_range(p_cam: np.ndarray, source: str) -> None:
    """Refuse camera-frame points no RGB-D sensor sees (millimetres in ``*_m`` columns)."""
    r = np.linalg.norm(p_cam, axis=1)
    r = r[np.isfinite(r)]
    if r.size and float(np.median(r)) > MAX_POINT_RANGE_M:
        raise InputError(
            f"{source}: the points lie a median {float(np.median(r)):.4g} m from the camera, beyond "
            f"any RGB-D sensor ({MAX_POINT_RANGE_M:g} m): x_cam_m, y_cam_m, z_cam_m must be metres "
            "(these look like millimetres)"
        )
