"""Readers and writers for the formats other tools use.

Cameras (behind :func:`calibkit.camera.load_camera` / ``save_camera``): Kalibr camchain
(pinhole radtan / equidistant), mrcal ``.cameramodel`` text (PINHOLE, OPENCV4/5/8), ViSP
camera XML (``perspectiveProjWith/WithoutDistortion``). Poses: ViSP ``vpPoseVector`` YAML
(``rows: 6, cols: 1, data: [[tx], [ty], [tz], [tux], [tuy], [tuz]]`` — metres and θu, the
pose ``aMb`` of frame b in frame a), TUM, KITTI, 4x4 text matrices, MoveIt Calibration
``pose_samples.json`` and CamOdoCal ``TransformPairsInput.yml`` (read). Transform exports
of a hand-eye result: ROS 2 static transform (CLI line, launch snippet), URDF fixed joint,
MoveIt YAML — each with a reader for the round trip. A conversion that would change the
model is refused with the reason, never approximated silently.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.errors import InputError

__all__ = [
    "EXPORT_FORMATS",
    "camera_from_kalibr",
    "camera_from_mrcal_text",
    "camera_to_kalibr",
    "camera_to_mrcal_text",
    "export_transform",
    "parse_export",
    "read_visp_pose_vector",
]


def read_visp_pose_vector(path: str | os.PathLike[str]) -> np.ndarray:
    """A ViSP ``vpPoseVector`` YAML file as a 4x4 transform (translation m, rotation from θu)."""
    from calibkit.geometry import transform_from_rotvec
    from calibkit.io import read_yaml

    p = Path(path)
    doc = read_yaml(p)
    if not isinstance(doc, dict) or "data" not in doc:
        raise InputError(f"{p}: not a ViSP pose vector (expected rows: 6, cols: 1, data: [...])")
    try:
        v = np.asarray(doc["data"], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{p}: pose vector data is not numeric") from None
    if v.size != 6 or int(doc.get("rows", 6)) != 6:
        raise InputError(f"{p}: a pose vector has 6 values [tx ty tz tux tuy tuz], got {v.size}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{p}: pose vector contains NaN")
    return transform_from_rotvec(v[3:], v[:3])


# --------------------------------------------------------------------------- transform exports

EXPORT_FORMATS = ("ros2-static", "ros2-launch", "urdf-joint", "moveit")


def _rpy_xyz(T: np.ndarray) -> np.ndarray:
    """URDF / ROS rpy: fixed-axis roll (x), pitch (y), yaw (z) — extrinsic 'xyz', radians."""
    from calibkit.geometry import euler_from_matrix

    return euler_from_matrix(T[:3, :3], "xyz", degrees=False)


def export_transform(T_parent_child: np.ndarray, fmt: str, *, parent: str, child: str) -> str:
    """Text of ``T_parent_child`` in a robot-software format.

    * ``ros2-static`` — the ``ros2 run tf2_ros static_transform_publisher`` argument line
      (``--x … --qx … --frame-id parent --child-frame-id child``; quaternion, no Euler ambiguity).
    * ``ros2-launch`` — a Python launch-file snippet starting that publisher.
    * ``urdf-joint`` — ``<joint type="fixed">`` with ``origin xyz`` (m) and ``rpy`` (rad).
    * ``moveit`` — MoveIt-calibration-style YAML (``frame_id``, ``child_frame_id``,
      ``translation`` m, ``rotation`` quaternion xyzw).
    """
    from calibkit.geometry import check_transform, quat_xyzw_from_matrix

    T = check_transform(T_parent_child, source=f"{parent} -> {child}")
    t = T[:3, 3]
    q = quat_xyzw_from_matrix(T[:3, :3])
    f = "{:.17g}".format
    if fmt == "ros2-static":
        return (
            "ros2 run tf2_ros static_transform_publisher "
            f"--x {f(t[0])} --y {f(t[1])} --z {f(t[2])} --qx {f(q[0])} --qy {f(q[1])} --qz {f(q[2])} --qw {f(q[3])} "
            f"--frame-id {parent} --child-frame-id {child}\n"
        )
    if fmt == "ros2-launch":
        args = ", ".join(
            f"'{a}'"
            for a in [
                "--x",
                f(t[0]),
                "--y",
                f(t[1]),
                "--z",
                f(t[2]),
                "--qx",
                f(q[0]),
                "--qy",
                f(q[1]),
                "--qz",
                f(q[2]),
                "--qw",
                f(q[3]),
                "--frame-id",
                parent,
                "--child-frame-id",
                child,
            ]
        )
        return (
            "# ROS 2 launch snippet written by calibkit: publishes T_" + f"{parent}_{child}\n"
            "from launch import LaunchDescription\n"
            "from launch_ros.actions import Node\n\n\n"
            "def generate_launch_description():\n"
            "    return LaunchDescription([\n"
            f"        Node(package='tf2_ros', executable='static_transform_publisher', name='calibkit_{child}',\n"
            f"             arguments=[{args}]),\n"
            "    ])\n"
        )
    if fmt == "urdf-joint":
        rpy = _rpy_xyz(T)
        return (
            f'<joint name="{parent}_to_{child}" type="fixed">\n'
            f'  <parent link="{parent}"/>\n'
            f'  <child link="{child}"/>\n'
            f'  <origin xyz="{f(t[0])} {f(t[1])} {f(t[2])}" rpy="{f(rpy[0])} {f(rpy[1])} {f(rpy[2])}"/>\n'
            "</joint>\n"
        )
    if fmt == "moveit":
        return (
            "# MoveIt-calibration-style transform written by calibkit (translation in m, rotation quaternion x y z w)\n"
            f"frame_id: {parent}\nchild_frame_id: {child}\n"
            f"translation: {{x: {f(t[0])}, y: {f(t[1])}, z: {f(t[2])}}}\n"
            f"rotation: {{x: {f(q[0])}, y: {f(q[1])}, z: {f(q[2])}, w: {f(q[3])}}}\n"
        )
    raise InputError(f"unknown export format {fmt!r}; use one of {', '.join(EXPORT_FORMATS)}")


def parse_export(text: str, fmt: str) -> tuple[np.ndarray, str, str]:
    """Read back an :func:`export_transform` text: (T_parent_child, parent, child)."""
    import re
    import shlex

    from calibkit.geometry import make_transform, matrix_from_euler, matrix_from_quat_xyzw

    if fmt in ("ros2-static", "ros2-launch"):
        if fmt == "ros2-launch":
            m = re.search(r"arguments=\[(.*?)\]", text, re.S)
            if not m:
                raise InputError("no arguments=[...] in the launch snippet")
            tokens = [a.strip().strip("'\"") for a in m.group(1).split(",")]
        else:
            tokens = shlex.split(text)
        kv = {
            tokens[i][2:]: tokens[i + 1]
            for i in range(len(tokens) - 1)
            if tokens[i].startswith("--")
        }
        t = [float(kv[k]) for k in ("x", "y", "z")]
        q = [float(kv[k]) for k in ("qx", "qy", "qz", "qw")]
        return make_transform(matrix_from_quat_xyzw(q), t), kv["frame-id"], kv["child-frame-id"]
    if fmt == "urdf-joint":
        import xml.etree.ElementTree as ET

        j = ET.fromstring(text)
        o = j.find("origin")
        p, c = j.find("parent"), j.find("child")
        if o is None or p is None or c is None:
            raise InputError("URDF joint without origin, parent or child")
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
        return (
            make_transform(matrix_from_euler(rpy, "xyz", degrees=False), xyz),
            str(p.get("link")),
            str(c.get("link")),
        )
    if fmt == "moveit":
        from calibkit.io import parse_yaml_text

        d = parse_yaml_text(text)
        t = [float(d["translation"][k]) for k in "xyz"]
        q = [float(d["rotation"][k]) for k in "xyzw"]
        return (
            make_transform(matrix_from_quat_xyzw(q), t),
            str(d["frame_id"]),
            str(d["child_frame_id"]),
        )
    raise InputError(f"unknown export format {fmt!r}; use one of {', '.join(EXPORT_FORMATS)}")


# --------------------------------------------------------------------------- Kalibr camchain

_KALIBR_DIST = {"plumb_bob": "radtan", "fisheye": "equidistant"}


def camera_from_kalibr(doc: dict[str, Any], *, source: str, camera: str | None = None) -> Any:
    """A :class:`~calibkit.camera.CameraModel` from a Kalibr ``camchain.yaml`` mapping.

    ``pinhole`` with ``radtan`` (k1 k2 r1 r2 → plumb_bob with k3 = 0) or ``equidistant``
    (k1..k4 → fisheye). With several cameras, ``camera`` (e.g. ``cam1``) must say which.
    """
    from calibkit.camera import CameraModel

    cams = sorted(k for k, v in doc.items() if isinstance(v, dict) and "intrinsics" in v)
    if not cams:
        raise InputError(f"{source}: no camera (camN with intrinsics) in this Kalibr file")
    if camera is None:
        if len(cams) > 1:
            raise InputError(
                f"{source}: {len(cams)} cameras ({', '.join(cams)}); choose one with --camera-name"
            )
        camera = cams[0]
    if camera not in cams:
        raise InputError(f"{source}: no camera {camera!r}; cameras: {', '.join(cams)}")
    c = doc[camera]
    if c.get("camera_model", "pinhole") != "pinhole":
        raise InputError(
            f"{source}: {camera}: camera_model {c.get('camera_model')!r} is not supported (pinhole only)"
        )
    fu, fv, pu, pv = (float(v) for v in c["intrinsics"])
    dm = str(c.get("distortion_model", "radtan"))
    d = [float(v) for v in c.get("distortion_coeffs", [])]
    if dm == "radtan":
        model, dist = "plumb_bob", [*d[:4], 0.0]
    elif dm in ("equidistant", "equi"):
        model, dist = "fisheye", d[:4]
    else:
        raise InputError(
            f"{source}: {camera}: distortion_model {dm!r} is not supported (radtan, equidistant)"
        )
    w, h = (int(v) for v in c["resolution"])
    K = np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])
    return CameraModel(K=K, dist=np.array(dist), model=model, width=w, height=h, name=camera)


def camera_to_kalibr(cam: Any, *, name: str = "cam0") -> dict[str, Any]:
    """Kalibr camchain mapping for one camera; refuses what Kalibr's models cannot hold."""
    if cam.model == "rational":
        raise InputError(
            "Kalibr has no 8-coefficient rational model: refit with plumb_bob (radtan) to export"
        )
    if cam.model == "plumb_bob" and abs(cam.dist[4]) > 0:
        raise InputError(
            f"Kalibr radtan has no k3 (this camera has k3 = {cam.dist[4]:.4g}): refit with --fix-k3 to export"
        )
    if abs(cam.K[0, 1]) > 0:
        raise InputError("Kalibr intrinsics cannot hold a skewed camera matrix")
    d = list(cam.dist[:4])
    return {
        name: {
            "camera_model": "pinhole",
            "intrinsics": [cam.fx, cam.fy, cam.cx, cam.cy],
            "distortion_model": _KALIBR_DIST[cam.model],
            "distortion_coeffs": [float(v) for v in d],
            "resolution": [cam.width, cam.height],
        }
    }


# --------------------------------------------------------------------------- mrcal .cameramodel

_MRCAL = {
    "LENSMODEL_PINHOLE": 0,
    "LENSMODEL_OPENCV4": 4,
    "LENSMODEL_OPENCV5": 5,
    "LENSMODEL_OPENCV8": 8,
}


def _strip_comment(line: str) -> str:
    """``line`` without a ``#`` comment (a ``#`` inside quotes is kept)."""
    quote = ""
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line


def camera_from_mrcal_text(text: str, *, source: str) -> Any:
    """Parse mrcal's ``.cameramodel`` text (a Python-literal dict with ``#`` comments) for
    LENSMODEL_PINHOLE / OPENCV4 / OPENCV5 / OPENCV8. No mrcal dependency."""
    import ast

    from calibkit.camera import CameraModel

    body = "\n".join(_strip_comment(line) for line in text.splitlines())
    try:
        d = ast.literal_eval(body.strip())
    except (ValueError, SyntaxError) as exc:
        raise InputError(
            f"{source}: not an mrcal .cameramodel (cannot parse: {exc.__class__.__name__})"
        ) from None
    if not isinstance(d, dict) or "lensmodel" not in d or "intrinsics" not in d:
        raise InputError(f"{source}: an mrcal .cameramodel needs 'lensmodel' and 'intrinsics'")
    lm = str(d["lensmodel"])
    if lm not in _MRCAL:
        raise InputError(f"{source}: lensmodel {lm} is not supported ({', '.join(_MRCAL)})")
    v = [float(x) for x in d["intrinsics"]]
    n = _MRCAL[lm]
    if len(v) != 4 + n:
        raise InputError(f"{source}: {lm} has {4 + n} intrinsics, got {len(v)}")
    K = np.array([[v[0], 0.0, v[2]], [0.0, v[1], v[3]], [0.0, 0.0, 1.0]])
    dist = np.array(v[4:] + [0.0] * (5 - n)) if n < 8 else np.array(v[4:])
    w, h = (int(x) for x in d.get("imagersize", [0, 0]))
    return CameraModel(
        K=K,
        dist=dist,
        model="rational" if n == 8 else "plumb_bob",
        width=w,
        height=h,
        name=Path(source).stem,
    )


def camera_to_mrcal_text(cam: Any) -> str:
    """mrcal ``.cameramodel`` text (identity extrinsics), OPENCV5 or OPENCV8."""
    if cam.model == "fisheye":
        raise InputError(
            "mrcal's OpenCV lens models have no Kannala-Brandt fisheye here: export refused"
        )
    if abs(cam.K[0, 1]) > 0:
        raise InputError("mrcal intrinsics cannot hold a skewed camera matrix")
    lm = "LENSMODEL_OPENCV8" if cam.model == "rational" else "LENSMODEL_OPENCV5"
    intr = [cam.fx, cam.fy, cam.cx, cam.cy, *cam.dist]
    return (
        "# generated by calibkit\n{\n"
        f"    'lensmodel':  '{lm}',\n"
        f"    'intrinsics': [ {', '.join(repr(float(x)) for x in intr)} ],\n"
        "    'extrinsics': [ 0.0, 0.0, 0.0, 0.0, 0.0, 0.0 ],\n"
        f"    'imagersize': [ {cam.width}, {cam.height} ],\n"
        "}\n"
    )


# --------------------------------------------------------------------------- ViSP camera XML

_VISP_WITH = "perspectiveProjWithDistortion"
_VISP_WITHOUT = "perspectiveProjWithoutDistortion"


def is_visp_camera_xml(text: str) -> bool:
    head = text[:4000]
    return (
        "<camera>" in head
        and ("<px>" in text or "<model>" in head)
        and "<opencv_storage>" not in head
    )


def camera_from_visp_xml(text: str, *, source: str, camera: str | None = None) -> Any:
    """A ViSP ``vpXmlParserCamera`` file. ``perspectiveProjWithDistortion``: ViSP's
    undistorted→distorted model ``u = u0 + px·x·(1 + kud·r²)`` is plumb-bob with k1 = kud
    (``kdu``, the approximate inverse, is not needed); preferred over
    ``perspectiveProjWithoutDistortion`` when a camera holds both. Several cameras: choose
    one by ``<name>`` with ``camera``."""
    import xml.etree.ElementTree as ET

    from calibkit.camera import CameraModel

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"{source}: malformed XML ({exc})") from None
    cams = root.findall("camera") if root.tag != "camera" else [root]
    if not cams:
        raise InputError(f"{source}: no <camera> element (not a ViSP camera file)")
    names = [(c.findtext("name") or "").strip() for c in cams]
    if camera is not None:
        if camera not in names:
            raise InputError(
                f"{source}: no camera named {camera!r}; the file has: {', '.join(names)}"
            )
        cam_el = cams[names.index(camera)]
    elif len(cams) > 1:
        raise InputError(
            f"{source}: {len(cams)} cameras ({', '.join(names)}); choose one with --camera-name"
        )
    else:
        cam_el = cams[0]
    models = {(m.findtext("type") or "").strip(): m for m in cam_el.findall("model")}
    m = models.get(_VISP_WITH) or models.get(_VISP_WITHOUT)
    if m is None:
        raise InputError(
            f"{source}: no {_VISP_WITH} or {_VISP_WITHOUT} model (found: {', '.join(models) or 'none'})"
        )

    def num(el: Any, tag: str, default: float | None = None) -> float:
        t = el.findtext(tag)
        if t is None:
            if default is not None:
                return default
            raise InputError(f"{source}: <{tag}> missing in the camera model")
        try:
            return float(t)
        except ValueError:
            raise InputError(f"{source}: <{tag}> is not a number: {t!r}") from None

    try:
        w, h = int(num(cam_el, "image_width")), int(num(cam_el, "image_height"))
    except InputError:
        raise InputError(
            f"{source}: image_width / image_height missing (the size the camera was calibrated at)"
        ) from None
    kud = num(m, "kud", 0.0) if m is models.get(_VISP_WITH) else 0.0
    K = np.array(
        [[num(m, "px"), 0.0, num(m, "u0")], [0.0, num(m, "py"), num(m, "v0")], [0.0, 0.0, 1.0]]
    )
    return CameraModel(K=K, dist=np.array([kud, 0.0, 0.0, 0.0, 0.0]), model="plumb_bob", width=w, height=h,
                       name=cam_el.findtext("name") or "camera")  # fmt: skip


def camera_to_visp_xml(cam: Any) -> str:
    """ViSP camera XML with both models. Only plumb-bob with k1 alone (and fx, fy, cx, cy)
    is representable; ``kdu`` (ViSP's distorted→undistorted approximation) is fitted by
    least squares over the image. Anything else is refused with the reason."""
    from xml.sax.saxutils import escape

    if cam.model != "plumb_bob" or np.any(np.abs(cam.dist[1:]) > 0):
        raise InputError(
            f"ViSP's perspectiveProjWithDistortion has one radial term (kud = k1); this {cam.model} camera has "
            f"coefficients {np.round(cam.dist, 6).tolist()}: converting would change the projection"
        )
    kud = float(cam.dist[0])
    kdu = 0.0
    if kud != 0.0:
        # distorted normalised radii over the image, undistorted radii from the exact model
        uu, vv = np.meshgrid(np.linspace(0, cam.width - 1, 40), np.linspace(0, cam.height - 1, 30))
        xd = (uu.ravel() - cam.cx) / cam.fx
        yd = (vv.ravel() - cam.cy) / cam.fy
        und = cam.undistort_normalized(np.column_stack([xd, yd]))
        ok = np.isfinite(und).all(axis=1)
        rd2 = (xd**2 + yd**2)[ok]
        # ViSP: x_u = x_d (1 + kdu r_d²)  ->  least squares on x_u / x_d - 1 = kdu r_d²
        ratio = np.linalg.norm(und[ok], axis=1) / np.maximum(np.sqrt(rd2), 1e-12) - 1.0
        kdu = float(np.sum(ratio * rd2) / np.sum(rd2 * rd2))

    def model(t: str, extra: str) -> str:
        return (f"    <model>\n      <type>{t}</type>\n      <px>{cam.fx!r}</px>\n      <py>{cam.fy!r}</py>\n"
                f"      <u0>{cam.cx!r}</u0>\n      <v0>{cam.cy!r}</v0>\n{extra}    </model>\n")  # fmt: skip

    return (
        '<?xml version="1.0"?>\n<root>\n  <!-- written by calibkit: ViSP vpXmlParserCamera format -->\n  <camera>\n'
        f"    <name>{escape(cam.name)}</name>\n    <image_width>{cam.width}</image_width>\n    <image_height>{cam.height}</image_height>\n"
        + model(_VISP_WITHOUT, "")
        + model(_VISP_WITH, f"      <kud>{kud!r}</kud>\n      <kdu>{kdu!r}</kdu>\n")
        + "  </camera>\n</root>\n"
    )


# --------------------------------------------------------------------------- trajectories

#: Pose-file formats besides the calibkit CSV (see :func:`read_pose_file`).
POSE_FILE_FORMATS = ("tum", "kitti", "matrix4x4", "visp-pose", "moveit-samples", "camodocal")


def _numeric_lines(path: Path) -> list[tuple[int, list[float]]]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file") from None
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].replace(",", " ").split()
        if not s:
            continue
        try:
            out.append((lineno, [float(v) for v in s]))
        except ValueError:
            raise InputError(
                f"{path}: line {lineno}: not all numbers: {line.strip()[:60]!r}"
            ) from None
    if not out:
        raise InputError(f"{path}: no poses (empty file)")
    return out


def read_pose_file(path: str | os.PathLike[str], fmt: str, *, part: str | None = None) -> Any:
    """Poses from another tool's file as a :class:`calibkit.io.PoseTable` (metres).

    * ``tum``: ``timestamp tx ty tz qx qy qz qw`` per line (TUM RGB-D / ORB-SLAM); ids are the timestamps.
    * ``kitti``: 12 numbers per line, the 3x4 ``[R | t]`` row-major; ids are line indices.
    * ``matrix4x4``: 16 numbers per line, or blocks of four lines of 4 numbers.
    * ``visp-pose``: one ViSP ``vpPoseVector`` YAML (θu).
    * ``moveit-samples``: MoveIt Calibration's ``pose_samples.json``, a list of
      ``[T_base_ee, T_cam_target]`` 4x4 pairs; ``part`` = ``robot`` or ``target``.
    * ``camodocal``: CamOdoCal ``TransformPairsInput.yml`` (``T1_i``, ``T2_i``);
      ``part`` = ``T1`` or ``T2``.
    """
    from calibkit.geometry import check_transform, transform_from_quat_xyzw
    from calibkit.io import PoseTable

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    src = str(p)
    if fmt == "visp-pose":
        return PoseTable(read_visp_pose_vector(p)[None], (p.stem,), source=src)
    if fmt == "moveit-samples":
        import json

        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
            arr = np.asarray(doc, dtype=float)
        except (json.JSONDecodeError, ValueError, TypeError):
            raise InputError(
                f"{p}: not a MoveIt pose_samples.json (a list of [T_base_ee, T_cam_target] 4x4 pairs)"
            ) from None
        if arr.ndim != 4 or arr.shape[1:] != (2, 4, 4):
            raise InputError(
                f"{p}: expected a list of pairs of 4x4 matrices, got shape {arr.shape}"
            )
        if part not in ("robot", "target"):
            raise InputError(
                f"{p}: a MoveIt sample file holds two pose sets; choose --part robot (T_base_ee) or --part target (T_cam_target)"
            )
        T = arr[:, 0 if part == "robot" else 1]
        for k, M in enumerate(T):
            check_transform(M, source=f"{src}, sample {k}")
        return PoseTable(
            T,
            tuple(f"{k:02d}" for k in range(len(T))),
            "T_base_ee" if part == "robot" else "T_cam_target",
            source=src,
        )
    if fmt == "camodocal":
        import cv2

        try:
            fs = cv2.FileStorage(src, cv2.FILE_STORAGE_READ)
        except (cv2.error, SystemError):  # truncated or malformed
            raise InputError(f"{p}: not a readable OpenCV FileStorage file (truncated?)") from None
        try:
            n_node = fs.getNode("frameCount")
            if n_node.empty():
                raise InputError(f"{p}: no frameCount (not a CamOdoCal TransformPairsInput file)")
            if part not in ("T1", "T2"):
                raise InputError(
                    f"{p}: a CamOdoCal pair file holds two pose sets; choose --part T1 or --part T2"
                )
            n = int(n_node.real())
            mats: list[np.ndarray] = []
            for i in range(n):
                m = fs.getNode(f"{part}_{i}").mat()
                if m is None or m.shape != (4, 4):
                    raise InputError(f"{p}: {part}_{i} missing or not 4x4 (file truncated?)")
                mats.append(check_transform(m, source=f"{src}, {part}_{i}"))
        finally:
            fs.release()
        return PoseTable(np.array(mats), tuple(f"{i:02d}" for i in range(n)), part, source=src)
    rows = _numeric_lines(p)
    if fmt == "tum":
        bad = [ln for ln, v in rows if len(v) != 8]
        if bad:
            raise InputError(
                f"{p}: line {bad[0]}: TUM poses have 8 numbers (timestamp tx ty tz qx qy qz qw)"
            )
        from calibkit.geometry import check_quaternion_xyzw

        T = np.array(
            [
                transform_from_quat_xyzw(v[1:4], check_quaternion_xyzw(v[4:], source=f"{src}:{ln}"))
                for ln, v in rows
            ]
        )
        ids = tuple(f"{v[0]:.6f}" for _, v in rows)  # seconds, µs resolution
        return PoseTable(T, ids, source=src)
    if fmt == "kitti":
        bad = [ln for ln, v in rows if len(v) != 12]
        if bad:
            raise InputError(
                f"{p}: line {bad[0]}: KITTI poses have 12 numbers (3x4 [R | t] row-major)"
            )
        T = np.tile(np.eye(4), (len(rows), 1, 1))
        T[:, :3, :] = np.array([v for _, v in rows]).reshape(-1, 3, 4)
        for (ln, _), M in zip(rows, T, strict=True):
            check_transform(M, source=f"{src}:{ln}")
        return PoseTable(T, tuple(str(i) for i in range(len(T))), source=src)
    if fmt == "matrix4x4":
        if all(len(v) == 16 for _, v in rows):
            M = np.array([v for _, v in rows]).reshape(-1, 4, 4)
            lines = [ln for ln, _ in rows]
        elif all(len(v) == 4 for _, v in rows) and len(rows) % 4 == 0:
            M = np.array([v for _, v in rows]).reshape(-1, 4, 4)
            lines = [rows[4 * k][0] for k in range(len(M))]
        else:
            raise InputError(
                f"{p}: 4x4 matrices are 16 numbers per line or blocks of 4 lines of 4 numbers (line counts do not fit)"
            )
        for ln, Mi in zip(lines, M, strict=True):
            if not np.allclose(Mi[3], [0, 0, 0, 1], atol=1e-9):
                raise InputError(
                    f"{p}: matrix at line {ln}: last row is {Mi[3].tolist()}, not [0, 0, 0, 1]"
                )
            check_transform(Mi, source=f"{src}:{ln}")
        return PoseTable(M, tuple(str(i) for i in range(len(M))), source=src)
    raise InputError(f"unknown pose format {fmt!r}; use one of csv, {', '.join(POSE_FILE_FORMATS)}")


def write_pose_file(path: str | os.PathLike[str], table: Any, fmt: str) -> None:
    """Write a pose table as ``tum`` (ids must be timestamps), ``kitti``, ``matrix4x4`` (blocks
    of 4 lines) or ``visp-pose`` (exactly one pose; θu). The MoveIt and CamOdoCal pair files
    are read-only here (they pair two pose sets)."""
    from calibkit.geometry import quat_xyzw_from_matrix, rotvec_from_matrix
    from calibkit.io import atomic_write

    T = np.asarray(table.T, float).reshape(-1, 4, 4)
    p = Path(path)
    if fmt == "tum":
        try:
            ts = [float(i) for i in table.ids] if table.ids is not None else None
        except ValueError:
            ts = None
        if ts is None:
            raise InputError(
                f"{p}: TUM files need a timestamp per pose; the table's ids are not numbers (give a CSV whose id column holds the times in s)"
            )
        q = quat_xyzw_from_matrix(T[:, :3, :3])
        with atomic_write(p) as fh:
            fh.write(
                "# timestamp tx ty tz qx qy qz qw  (TUM; metres, quaternion [x, y, z, w]; written by calibkit)\n"
            )
            for t, M, qq in zip(ts, T, q, strict=True):
                fh.write(f"{t:.6f} " + " ".join(f"{v:.12g}" for v in (*M[:3, 3], *qq)) + "\n")
    elif fmt == "kitti":
        with atomic_write(p) as fh:
            for M in T:
                fh.write(" ".join(f"{v:.12e}" for v in M[:3, :].ravel()) + "\n")
    elif fmt == "matrix4x4":
        with atomic_write(p) as fh:
            fh.write(
                "# 4x4 homogeneous transforms, metres, one block of 4 rows per pose (written by calibkit)\n"
            )
            for M in T:
                fh.write("\n".join(" ".join(f"{v: .12g}" for v in row) for row in M) + "\n\n")
    elif fmt == "visp-pose":
        if len(T) != 1:
            raise InputError(
                f"{p}: a ViSP vpPoseVector file holds one pose; the table has {len(T)} (write them one per file)"
            )
        v = [float(x) for x in (*T[0, :3, 3], *rotvec_from_matrix(T[0, :3, :3]))]
        with atomic_write(p) as fh:
            fh.write("rows: 6\ncols: 1\ndata:\n" + "".join(f"  - [{x!r}]\n" for x in v))
    elif fmt in ("moveit-samples", "camodocal"):
        raise InputError(
            f"{fmt} files pair two pose sets; calibkit reads them but writes pose tables (CSV) instead"
        )
    else:
        raise InputError(
            f"unknown pose format {fmt!r}; use one of csv, tum, kitti, matrix4x4, visp-pose"
        )
