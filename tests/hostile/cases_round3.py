"""Hostile inputs, round 3 (issue 32): special files as outputs, odd URDFs, pose streams,
stereo files, options that said nothing, and what was left from round 2. Each case builds
its input from scratch; the run must end in one line (exit 2), nothing written.

Outputs written through onto devices and pipes (exit 0) are in
tests/test_outputs_special.py, CSV injection in tests/test_csv_injection.py.
"""

from __future__ import annotations

import math
import os
import socket
import stat
from pathlib import Path

from hostile.harness import Base, add, case, cp, write

TARGETS = Path(__file__).resolve().parents[2] / "targets"
FK_JOINTS = "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n0,10,20,0,30,0\n"

# --------------------------------------------------------------------------- 1. special outputs


@case("fk", "data-loss", "block device")
def c_fk_out_block_device(d: Path, b: Base) -> list[str]:
    j = write(d, "j.csv", FK_JOINTS)
    blk = d / "blk"
    if os.geteuid() == 0:
        os.mknod(blk, 0o600 | stat.S_IFBLK, os.makedev(7, 201))
        return ["fk", "--robot", "rm65b", "--joints-csv", str(j), "-o", str(blk)]
    return ["fk", "--robot", "rm65b", "--joints-csv", str(j), "-o", "/dev/loop0"]


_SOCKETS: list[socket.socket] = []  # kept open while the case runs


@case("convert", "data-loss", "socket")
def c_convert_out_socket(d: Path, b: Base) -> list[str]:
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(d / "sock"))
    _SOCKETS.append(s)
    return ["convert", str(b.camera), str(d / "sock"), "--to", "ros"]


# --------------------------------------------------------------------------- 3. URDFs


def _urdf(
    d: Path,
    n: int = 3,
    *,
    kind: str = "revolute",
    extra: str = "",
    rpy: str = "0 0 0",
    axis: str = "0 0 1",
    tip_joint: str = "tj",
) -> Path:
    out = ['<robot name="arm">', '<link name="base_link"/>']
    for i in range(n):
        par = "base_link" if i == 0 else f"l{i - 1}"
        out.append(
            f'<link name="l{i}"/><joint name="j{i}" type="{kind if i == 1 else "revolute"}">'
            f'<parent link="{par}"/><child link="l{i}"/><origin xyz="0 0.01 0.1" rpy="{rpy}"/>'
            f'<axis xyz="{axis if i == 1 else "0 0 1"}"/>'
            '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
            f"{extra if i == 2 else ''}</joint>"
        )
    out.append(
        f'<link name="tool0"/><joint name="{tip_joint}" type="fixed"><parent link="l{n - 1}"/>'
        '<child link="tool0"/></joint></robot>'
    )
    return write(d, "arm.urdf", "\n".join(out))


for cid, kw, words in [
    ("urdf_planar_joint", {"kind": "planar"}, "planar"),
    ("urdf_floating_joint", {"kind": "floating"}, "floating"),
    ("urdf_axis_zero", {"axis": "0 0 0"}, "no direction"),
    ("urdf_mimic_on_chain", {"extra": '<mimic joint="j1" multiplier="2"/>'}, "mimics j1"),
    ("urdf_origin_1e300", {"rpy": "1e300 0 1e300"}, "beyond any robot"),
    ("urdf_nameless_joint", {"tip_joint": ""}, "without a name"),
]:
    add(
        "fk",
        "traceback",
        cid,
        lambda d, b, kw=kw: ["fk", "--robot", str(_urdf(d, **kw)), "--joints", "0,0,0"],
        words,
    )
    add(
        "robot",
        "traceback",
        cid,
        lambda d, b, kw=kw: ["robot", "convert", str(_urdf(d, **kw)), str(d / "t.yaml")],
        words,
    )

add(
    "robot",
    "hang",
    "urdf_10000_joints",
    lambda d, b: ["robot", "convert", str(_urdf(d, 10000)), str(d / "t.yaml")],
    "at most 1000",
)
add(
    "fk",
    "hang",
    "urdf_300_joint_chain",
    lambda d, b: ["fk", "--robot", str(_urdf(d, 300)), "--joints", "0"],
    "at most 256",
)
add(
    "robot",
    "traceback",
    "urdf_no_such_tip_lists_links",
    lambda d, b: ["robot", "check", "ur5", "--urdf", str(_urdf(d)), "--tip-frame", "j1"],
    "no such link; links: base_link, l0",
)

# --------------------------------------------------------------------------- 4. pose streams


def _stream(d: Path, name: str, t: list[float]) -> Path:
    rows = []
    for k, tk in enumerate(t):
        a = 0.3 * math.sin(0.7 * k)
        rows.append(f"{tk} 0.4 0.1 0.5 0 0 {math.sin(a / 2):.9f} {math.cos(a / 2):.9f}")
    return write(d, name, "\n".join(rows) + "\n")


def _streams(d: Path, t_robot: list[float], t_board: list[float], *extra: str) -> list[str]:
    return [
        "handeye",
        "stream",
        "--setup",
        "eye-in-hand",
        "--robot-stream",
        str(_stream(d, "robot.tum", t_robot)),
        "--target-stream",
        str(_stream(d, "board.tum", t_board)),
        "-o",
        str(d / "he.yaml"),
        *extra,
    ]


T100 = [0.05 * k for k in range(100)]
for cid, tr, tb, extra, words in [
    ("stream_nan_time", [*T100[:5], math.nan, *T100[6:]], T100, (), "finite"),
    ("stream_inf_time", [*T100[:5], math.inf, *T100[6:]], T100, (), "finite"),
    ("stream_one_row", T100[:1], T100, (), "at least 3"),
    ("stream_apart", T100, [t + 1000 for t in T100], (), "do not overlap"),
    ("stream_offset_1e9", T100, T100, ("--offset-s", "1e9"), "do not overlap"),
    ("stream_offset_nan", T100, T100, ("--offset-s", "nan"), "finite"),
]:
    add(
        "handeye",
        "wrong-number" if "offset" in cid or "apart" in cid else "traceback",
        cid,
        lambda d, b, tr=tr, tb=tb, e=extra: _streams(d, tr, tb, *e),
        words,
    )

# --------------------------------------------------------------------------- 5. stereo files

_K = "[700, 0, 640, 0, 701, 360, 0, 0, 1]"
_D = "[-0.1, 0.02, 0.001, -0.001, 0.003]"


def _stereo(d: Path, R: str, T: str) -> list[str]:
    text = (
        "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\n"
        + "".join(
            f"K{i}: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: {_K}\n"
            f"D{i}: !!opencv-matrix\n  rows: 1\n  cols: 5\n  dt: d\n  data: {_D}\n"
            for i in (1, 2)
        )
        + f"R: {R}\nT: {T}\n"
    )
    p = write(d, "stereo.yml", text)
    return ["convert", str(p), str(d / "out.yml"), "--to", "opencv-stereo"]


def _mat(rows: int, cols: int, data: str) -> str:
    return f"!!opencv-matrix\n  rows: {rows}\n  cols: {cols}\n  dt: d\n  data: [{data}]"


for cid, R, T, words in [
    ("stereo_T_two_numbers", _mat(3, 3, "1,0,0,0,1,0,0,0,1"), _mat(2, 1, "-0.06, 0"), "T has 2"),
    ("stereo_R_2x2", _mat(2, 2, "1,0,0,1"), _mat(3, 1, "-0.06,0,0"), "R has 4"),
    ("stereo_T_text", _mat(3, 3, "1,0,0,0,1,0,0,0,1"), '"left"', "not a matrix of numbers"),
    ("stereo_baseline_60m", _mat(3, 3, "1,0,0,0,1,0,0,0,1"), _mat(3, 1, "-60,0,0"), "millimetres"),
    ("stereo_baseline_0", _mat(3, 3, "1,0,0,0,1,0,0,0,1"), _mat(3, 1, "0,0,0"), "at one place"),
]:
    add(
        "convert",
        "wrong-number" if "baseline" in cid else "traceback",
        cid,
        lambda d, b, R=R, T=T: _stereo(d, R, T),
        words,
    )


def _camchain(d: Path, T: str) -> list[str]:
    cam = (
        "  camera_model: pinhole\n  intrinsics: [700.0, 701.0, 640.0, 360.0]\n"
        "  distortion_model: radtan\n  distortion_coeffs: [-0.1, 0.02, 0.001, -0.001]\n"
        "  resolution: [1280, 720]\n  rostopic: /cam0/image_raw\n"
    )
    p = write(d, "camchain.yaml", f"cam0:\n{cam}cam1:\n{cam}  T_cn_cnm1: {T}\n")
    return ["convert", str(p), str(d / "out.yml"), "--to", "opencv-stereo"]


for cid, T, words in [
    ("camchain_T_3x4", "[[1,0,0,0.05],[0,1,0,0],[0,0,1,0]]", "shape"),
    ("camchain_T_scalar", "0.06", "scalar"),
    ("camchain_T_text", "identity", "not a matrix of numbers"),
    ("camchain_T_mm", "[[1,0,0,-50],[0,1,0,0],[0,0,1,0],[0,0,0,1]]", "millimetres"),
]:
    add("convert", "traceback", cid, lambda d, b, T=T: _camchain(d, T), words)

# --------------------------------------------------------------------------- 6. options


def _sweep(d: Path, b: Base, spec: str) -> list[str]:
    return [
        "evaluate",
        str(b.scene),
        "--method",
        "weighted_centroid",
        "--sweep",
        spec,
        "-o",
        str(d / "sweep"),
    ]


for cid, spec, words in [
    ("sweep_twice", "sigma_frac=0.1,sigma_frac=0.2", "twice"),
    ("sweep_sigma_zero", "sigma_frac=0", "outside its range"),
    ("sweep_ratio_3", "min_valid_ratio=3", "outside its range"),
    ("sweep_negative_radius", "radius_mm=-5", "outside its range"),
    ("sweep_step_underflow", "sigma_frac=0.1:0.2:1e-320", "at most 1001"),
    ("sweep_unused_parameter", "radius_mm=20:40:10", "does not use"),
]:
    add("evaluate", "option", cid, lambda d, b, s=spec: _sweep(d, b, s), words)

add(
    "robot",
    "option",
    "calibrate_params_empty",
    lambda d, b: [
        "robot",
        "calibrate",
        "ur5e",
        "--joints",
        str(write(d, "j.csv", FK_JOINTS)),
        "--target-poses",
        str(cp(b.he / "target_poses.csv", d)),
        "--setup",
        "eye-in-hand",
        "-o",
        str(d / "o.yaml"),
        "--params",
        ",",
    ],
    "no parameter",
)


def _labels(d: Path, b: Base, line: str) -> list[str]:
    lab = d / "labels"
    lab.mkdir()
    for p in sorted((b.scene / "labels").glob("*.txt")):
        (lab / p.name).write_text(line + "\n")
    return [*_localize(d, b, lab), "--min-confidence", "0.5"]


def _localize(d: Path, b: Base, boxes: Path) -> list[str]:
    """``calibkit localize`` on the baseline scene with ``boxes``."""
    scene = b.scene
    return [
        "localize",
        "--camera",
        str(scene / "camera.yaml"),
        "--depth",
        str(scene / "depth"),
        "--boxes",
        str(boxes),
        "-o",
        str(d / "p.csv"),
    ]


add(
    "localize",
    "wrong-number",
    "yolo_confidence_1_7",
    lambda d, b: _labels(d, b, "0 0.5 0.5 0.1 0.1 1.7"),
    "probability",
)
add(
    "localize",
    "wrong-number",
    "yolo_confidence_nan",
    lambda d, b: _labels(d, b, "0 0.5 0.5 0.1 0.1 nan"),
    "probability",
)


def _boxes(d: Path, b: Base, row: str) -> list[str]:
    frame = sorted(p.stem for p in (b.scene / "depth").glob("*.png"))[0]
    p = write(d, "boxes.csv", f"frame,class,x0,y0,x1,y1,conf\n{frame},{row}\n")
    return _localize(d, b, p)


add(
    "localize",
    "wrong-number",
    "boxes_class_fraction",
    lambda d, b: _boxes(d, b, "0.7,100,100,140,140,0.9"),
    "whole number",
)
add(
    "localize",
    "wrong-number",
    "boxes_1e300",
    lambda d, b: _boxes(d, b, "0,-1e300,100,1e300,140,0.9"),
    "beyond",
)


@case("evaluate", "partial", "no depth image")
def c_evaluate_missing_depth_frame(d: Path, b: Base) -> list[str]:
    scene = cp(b.scene, d, "scene")
    for p in scene.rglob("*"):
        p.chmod(0o755 if p.is_dir() else 0o644)
    sorted((scene / "depth").glob("*.png"))[-1].unlink()
    return ["evaluate", str(scene), "-o", str(d / "ev")]


# --------------------------------------------------------------------------- 7. round 2 leftovers

add(
    "target",
    "wrong-number",
    "spec_unknown_key",
    lambda d, b: [
        "target",
        "render",
        str(
            write(
                d,
                "b.yaml",
                "kind: target\ntype: aruco_marker\n"
                "marker_size_m: 0.1\ndictionary: DICT_4X4_50\nid: 7\n",
            )
        ),
        "-o",
        str(d / "b.png"),
    ],
    "marker_id",
)


def _errors(d: Path, rows: list[str], *extra: str) -> list[str]:
    p = write(
        d,
        "errors.csv",
        "target_id,true_x,true_y,true_z,pred_x,pred_y,pred_z\n" + "\n".join(rows) + "\n",
    )
    return ["report", str(p), "-o", str(d / "rep"), *extra]


add(
    "report",
    "traceback",
    "errors_huge_values",
    lambda d, b: _errors(d, [f"t{i},1e308,1e308,1e308,-1e308,-1e308,-1e308" for i in range(6)]),
    "beyond",
)
add(
    "report",
    "wrong-number",
    "errors_mm_as_m",
    lambda d, b: _errors(
        d,
        [f"t{i},{600 + i},{-100 - i},{300 + i},{602 + i},{-99 - i},{301 + i}" for i in range(6)],
        "--unit",
        "m",
    ),
    "millimetres",
)
add(
    "convert",
    "wrong-number",
    "euler_degrees_as_radians",
    lambda d, b: [
        "convert",
        str(
            write(
                d,
                "e.csv",
                "id,x_m,y_m,z_m,euler_ZYX_1_rad,euler_ZYX_2_rad,"
                "euler_ZYX_3_rad\na,0.4,0.1,0.5,90,0,45\n",
            )
        ),
        str(d / "o.csv"),
    ],
    "look like degrees",
)
add(
    "inspect",
    "wrong-number",
    "pose_table_mm_strict",
    lambda d, b: [
        "inspect",
        "--strict",
        str(
            write(
                d,
                "p.csv",
                "id,x_m,y_m,z_m,qx,qy,qz,qw\na,450,-120,600,0,0,0,1\nb,400,-100,650,0,0,0,1\n",
            )
        ),
    ],
    "millimetres",
)
