"""Hand-eye results as robot-software snippets, each with a reader for the round trip.

* ``ros2-static`` — the ``ros2 run tf2_ros static_transform_publisher`` argument line.
* ``ros2-launch`` — a Python launch file starting that publisher.
* ``urdf-joint`` — a ``<joint type="fixed">`` with ``origin xyz`` (m) and ``rpy`` (rad).
* ``moveit`` — the launch file the MoveIt Calibration GUI saves ("Save camera pose"):
  ROS 1 XML starting ``tf2_ros static_transform_publisher`` with the positional
  ``x y z qx qy qz qw frame child``.
* ``moveit-yaml`` — calibkit's YAML (``frame_id``, ``child_frame_id``, ``translation`` m,
  ``rotation`` quaternion xyzw), what ``--to moveit`` wrote before.
"""

from __future__ import annotations

import re

import numpy as np

from calibkit.errors import InputError

__all__ = ["EXPORT_FORMATS", "check_frame_name", "export_transform", "parse_export"]


EXPORT_FORMATS = ("ros2-static", "ros2-launch", "urdf-joint", "moveit", "moveit-yaml")


def _rpy_xyz(T: np.ndarray) -> np.ndarray:
    """URDF / ROS rpy: fixed-axis roll (x), pitch (y), yaw (z) — extrinsic 'xyz', radians."""
    from calibkit.geometry import euler_from_matrix

    return euler_from_matrix(T[:3, :3], "xyz", degrees=False)


#: A ROS frame name: names of letters, digits and underscores, not starting with a digit,
#: joined by "/" (tf2 namespaces); what ROS 2, URDF and MoveIt all accept unquoted.
FRAME_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")
MAX_FRAME_NAME = 256


def check_frame_name(name: object, what: str = "frame") -> str:
    """``name`` when it is a valid ROS frame name; an :class:`InputError` otherwise.

    Frame names go into shell lines, Python launch files, URDF XML and YAML: a name such
    as ``$(touch x)`` or ``a"/><b`` is refused here, and every emitter quotes in its own
    language as well."""
    if not isinstance(name, str):
        raise InputError(f"{what} name must be a string, got {type(name).__name__} {name!r}")
    if not name:
        raise InputError(f"{what} name is empty")
    if len(name) > MAX_FRAME_NAME or not FRAME_NAME.fullmatch(name):
        shown = name if len(name) <= 60 else name[:57] + "..."
        raise InputError(
            f"{what} name {shown!r} is not a valid ROS frame name (letters, digits and '_', not "
            "starting with a digit, '/' between namespaces; e.g. tool0, camera_color_optical_frame)"
        )
    return name


def export_transform(T_parent_child: np.ndarray, fmt: str, *, parent: str, child: str) -> str:
    """Text of ``T_parent_child`` in a robot-software format.

    * ``ros2-static`` — the ``ros2 run tf2_ros static_transform_publisher`` argument line
      (``--x … --qx … --frame-id parent --child-frame-id child``; quaternion, no Euler ambiguity).
    * ``ros2-launch`` — a Python launch-file snippet starting that publisher.
    * ``urdf-joint`` — ``<joint type="fixed">`` with ``origin xyz`` (m) and ``rpy`` (rad).
    * ``moveit`` — the ROS 1 launch file MoveIt Calibration's GUI saves
      (``static_transform_publisher`` with positional ``x y z qx qy qz qw frame child``).
    * ``moveit-yaml`` — YAML (``frame_id``, ``child_frame_id``, ``translation`` m,
      ``rotation`` quaternion xyzw).
    """
    from calibkit.geometry import check_transform, quat_xyzw_from_matrix

    parent = check_frame_name(parent, "parent frame")
    child = check_frame_name(child, "child frame")
    T = check_transform(T_parent_child, source=f"{parent} -> {child}")
    t = T[:3, 3]
    q = quat_xyzw_from_matrix(T[:3, :3])
    f = "{:.17g}".format
    args = [
        *("--x", f(t[0]), "--y", f(t[1]), "--z", f(t[2])),
        *("--qx", f(q[0]), "--qy", f(q[1]), "--qz", f(q[2]), "--qw", f(q[3])),
        *("--frame-id", parent, "--child-frame-id", child),
    ]
    if fmt == "ros2-static":
        import shlex

        return shlex.join(["ros2", "run", "tf2_ros", "static_transform_publisher", *args]) + "\n"
    if fmt == "ros2-launch":
        listed = ", ".join(repr(a) for a in args)
        return (
            f"# ROS 2 launch file written by calibkit: publishes T_{parent}_{child}\n".replace(
                "/", "_"
            )
            + "from launch import LaunchDescription\n"
            "from launch_ros.actions import Node\n\n\n"
            "def generate_launch_description():\n"
            "    return LaunchDescription([\n"
            f"        Node(package='tf2_ros', executable='static_transform_publisher', "
            f"name={_node_name('calibkit_' + child)!r},\n"
            f"             arguments=[{listed}]),\n"
            "    ])\n"
        )
    if fmt == "urdf-joint":
        import xml.etree.ElementTree as ET

        rpy = _rpy_xyz(T)
        joint = ET.Element("joint", name=f"{parent}_to_{child}".replace("/", "_"), type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(
            joint, "origin", xyz=" ".join(f(v) for v in t), rpy=" ".join(f(v) for v in rpy)
        )
        ET.indent(joint, space="  ")
        return ET.tostring(joint, encoding="unicode") + "\n"
    if fmt == "moveit":
        from xml.sax.saxutils import quoteattr

        rpy = _rpy_xyz(T)
        pos = " ".join(f(v) for v in t)
        name = f"T_{parent}_{child}".replace("--", "- -")  # "--" may not appear in an XML comment
        return (
            "<launch>\n"
            f"  <!-- written by calibkit, as MoveIt Calibration's GUI saves a camera pose: {name}"
            " (m; quaternion x y z w; the rpy in this comment is extrinsic XYZ, as in a URDF) -->\n"
            f'  <!-- xyz="{pos}" rpy="{" ".join(f(v) for v in rpy)}" -->\n'
            '  <node pkg="tf2_ros" type="static_transform_publisher" name="camera_link_broadcaster"\n'
            f"      args={quoteattr(f'{pos}   ' + ' '.join(f(v) for v in q) + f' {parent} {child}')} />\n"
            "</launch>\n"
        )
    if fmt == "moveit-yaml":
        import yaml

        doc = {
            "frame_id": parent,
            "child_frame_id": child,
            "translation": {k: float(v) for k, v in zip("xyz", t, strict=True)},
            "rotation": {k: float(v) for k, v in zip("xyzw", q, strict=True)},
        }
        return (
            "# MoveIt-calibration-style transform written by calibkit (translation in m, rotation quaternion x y z w)\n"
            + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=200)
        )
    raise InputError(f"unknown export format {fmt!r}; use one of {', '.join(EXPORT_FORMATS)}")


def parse_export(text: str, fmt: str) -> tuple[np.ndarray, str, str]:
    """Read back an :func:`export_transform` text: (T_parent_child, parent, child)."""
    import shlex

    from calibkit.geometry import make_transform, matrix_from_euler, matrix_from_quat_xyzw

    if fmt in ("ros2-static", "ros2-launch"):
        if fmt == "ros2-launch":
            tokens = _launch_arguments(text)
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
        import xml.etree.ElementTree as ET

        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise InputError(f"MoveIt launch file is not valid XML: {exc}") from None
        node = next(
            (n for n in root.iter("node") if n.get("type") == "static_transform_publisher"), None
        )
        if node is None:
            raise InputError("no static_transform_publisher node in the launch file")
        a = str(node.get("args", "")).split()
        if len(a) != 9:
            raise InputError(
                f"static_transform_publisher args: expected x y z qx qy qz qw frame child, got {len(a)} values"
            )
        return (
            make_transform(
                matrix_from_quat_xyzw([float(v) for v in a[3:7]]), [float(v) for v in a[:3]]
            ),
            a[7],
            a[8],
        )
    if fmt == "moveit-yaml":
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


def _node_name(name: str) -> str:
    """A valid ROS node name: letters, digits and underscores, not starting with a digit
    (``robot1/camera_color_optical_frame`` → ``robot1_camera_color_optical_frame``)."""
    n = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return n if n and not n[0].isdigit() else f"n_{n}"


def _launch_arguments(text: str) -> list[str]:
    """The ``arguments=[...]`` of the Node call in a launch file, read as Python literals
    (the file is parsed, never run)."""
    import ast

    try:
        tree = ast.parse(text)
    except SyntaxError as exc:
        raise InputError(
            f"launch file is not valid Python: {exc.msg} (line {exc.lineno})"
        ) from None
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "arguments":
            try:
                value = ast.literal_eval(node.value)
            except ValueError:
                raise InputError(
                    "the launch file's arguments=[...] is not a list of literals"
                ) from None
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise InputError("the launch file's arguments=[...] is not a list of strings")
            return value
    raise InputError("no arguments=[...] in the launch file")
