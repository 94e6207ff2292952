"""Readers and writers for formats other tools use (more in the interoperability work).

* ViSP ``vpPoseVector`` YAML: ``rows: 6, cols: 1, data: [[tx], [ty], [tz], [tux], [tuy], [tuz]]``
  — metres and θu (axis × angle, rad); the pose ``aMb`` of frame b in frame a.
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
