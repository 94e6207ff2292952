"""``calibkit inspect``: pretty-print any calibkit file with units, and check it."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import click
import numpy as np

from calibkit.errors import InputError


def _fmt_matrix(M: np.ndarray, fmt: str = "{:12.6f}") -> list[str]:
    return ["  [" + " ".join(fmt.format(v) for v in row) + " ]" for row in np.atleast_2d(M)]


def describe_camera(path: Path, fmt: str | None = None) -> tuple[list[str], list[str]]:
    from calibkit.camera import camera_checks, field_of_view_deg, load_camera_document

    cam, doc = load_camera_document(path, fmt=fmt)
    names = {
        "plumb_bob": ["k1", "k2", "p1", "p2", "k3"],
        "rational": ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
        "fisheye": ["k1", "k2", "k3", "k4"],
    }[cam.model]
    hfov, vfov = field_of_view_deg(cam)
    lines = [
        f"camera file: {path}",
        f"  name:              {cam.name}",
        f"  image size:        {cam.width} x {cam.height} px",
        f"  fx, fy:            {cam.fx:.4f}, {cam.fy:.4f} px",
        f"  cx, cy:            {cam.cx:.4f}, {cam.cy:.4f} px",
        f"  skew:              {cam.K[0, 1]:.4g} px",
        f"  distortion model:  {cam.model}",
        "  distortion:        "
        + ", ".join(f"{n}={v:.6g}" for n, v in zip(names, cam.dist, strict=True)),
        f"  field of view:     {hfov:.2f} x {vfov:.2f} deg (horizontal x vertical)",
    ]
    if "rms_px" in doc:
        lines.append(f"  reprojection RMS:  {float(doc['rms_px']):.4f} px")
    std = doc.get("std")
    if isinstance(std, Mapping):
        parts = [f"{k}={float(v):.4g}" for k, v in std.items() if isinstance(v, (int, float))]
        if parts:
            lines.append("  1-sigma:           " + ", ".join(parts))
    if "calibkit_version" in doc:
        lines.append(f"  written by:        calibkit {doc['calibkit_version']}")
    return lines, camera_checks(cam)


def describe_poses(path: Path, fmt: str | None = None) -> tuple[list[str], list[str]]:
    from calibkit.geometry import rotation_angle
    from calibkit.pose_io import read_pose_file

    table = read_pose_file(path, fmt or "csv")
    T = table.T
    t_mm = 1000.0 * T[:, :3, 3]
    ang = np.degrees(rotation_angle(T[:, :3, :3]))
    lines = [
        f"pose table: {path}",
        f"  poses:             {len(table)}"
        + (" (with ids)" if table.ids else " (no id column: rows join by order)"),
        "  translation range: "
        + ", ".join(
            f"{a} {lo:.1f}..{hi:.1f} mm"
            for a, lo, hi in zip("xyz", t_mm.min(0), t_mm.max(0), strict=True)
        ),
        f"  rotation angle:    {ang.min():.2f}..{ang.max():.2f} deg",
        "  first pose (translation mm, rotation matrix):",
    ]
    lines += _fmt_matrix(np.hstack([T[0, :3, :3], t_mm[0][:, None]]), "{:12.6f}")
    warns = []
    if len(table) > 1 and np.allclose(T, T[0], atol=1e-12):
        warns.append("all poses are identical")
    from calibkit.errors import InputError
    from calibkit.handeye import check_pose_scale

    try:  # the unit check hand-eye makes: millimetres in metre columns, or the reverse
        check_pose_scale(T, "the poses", str(path))
    except InputError as exc:
        warns.append(str(exc).removeprefix(f"{path}: "))
    return lines, warns


def describe_robot(path: Path, fmt: str | None = None) -> tuple[list[str], list[str]]:
    from calibkit.cli.kinematics import table_lines
    from calibkit.kinematics import Robot, load_robot_table

    table = load_robot_table(path)
    lines = [f"robot table: {path}", *table_lines(table)]
    q0 = np.zeros(table.n_joints)
    T = Robot(table).fk(q0, check_limits=False)
    lines.append(
        "flange at zero joint values: " + ", ".join(f"{v:.3f}" for v in 1000 * T[:3, 3]) + " mm"
    )
    warns = []
    if not table.source:
        warns.append("no 'source:' stated: say where the table was published")
    return lines, warns


def _num(d: object, *keys: str) -> float | None:
    """``d[k1][k2]…`` as a finite float, or None (summaries are optional and unchecked)."""
    for k in keys:
        if not isinstance(d, Mapping) or k not in d:
            return None
        d = d[k]
    try:
        v = float(d)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def _nums(d: object, key: str, n: int) -> list[float] | None:
    v = d.get(key) if isinstance(d, Mapping) else None
    if not isinstance(v, (list, tuple)) or len(v) != n:
        return None
    out = [_num({"v": x}, "v") for x in v]
    return None if any(x is None for x in out) else out  # type: ignore[return-value]


def describe_handeye(path: Path, fmt: str | None = None) -> tuple[list[str], list[str]]:
    from calibkit.geometry import euler_from_matrix
    from calibkit.handeye import frame_names, handeye_document, read_handeye_file

    setup, X, _ = read_handeye_file(path)  # validated: rigid, agreeing forms, plausible size
    xn, zn = frame_names(setup)
    doc = handeye_document(path)
    # the fixed transform (the board's) is optional: a mount measured or exported elsewhere
    Z = read_handeye_file(path, fixed=True)[1] if zn in doc else None
    lines = [
        f"hand-eye result: {path}",
        f"  setup: {setup}" + (f" ({doc['description']})" if doc.get("description") else ""),
    ]
    if doc.get("method"):
        lines.append(f"  method: {doc['method']}")
    for name, T in ((xn, X), (zn, Z)):
        if T is None:
            continue
        ypr = euler_from_matrix(T[:3, :3], "ZYX", degrees=True)
        lines.append(
            f"  {name}: translation {', '.join(f'{v * 1000:.2f}' for v in T[:3, 3])} mm; yaw/pitch/roll (ZYX) {', '.join(f'{v:.3f}' for v in ypr)} deg"
        )
    u = doc.get("uncertainty_1sigma")
    ut, ur = _nums(u, "translation_mm", 3), _nums(u, "rotation_deg", 3)
    if ut and ur:
        lines.append(
            f"  1-sigma: translation {', '.join(f'{v:.2f}' for v in ut)} mm, rotation {', '.join(f'{v:.3f}' for v in ur)} deg"
        )
    rt, rr = _num(doc, "residual_rms", "translation_mm"), _num(doc, "residual_rms", "rotation_deg")
    if rt is not None and rr is not None:
        n = len(doc["stations"]) if isinstance(doc.get("stations"), list) else 0
        lines.append(f"  residual RMS: {rt:.2f} mm, {rr:.3f} deg over {n} stations")
    vm = _num(doc, "verification", "position_mm", "median")
    vr = _num(doc, "verification", "rotation_deg", "median")
    vx = _num(doc, "verification", "position_mm", "max")
    if vm is not None and vr is not None and vx is not None:
        lines.append(f"  leave-one-out: median {vm:.2f} mm / {vr:.3f} deg, max {vx:.2f} mm")
    w = doc.get("warnings")
    warns = [str(x) for x in w] if isinstance(w, list) else []
    ex = doc.get("excluded_stations")
    for e in ex if isinstance(ex, list) else []:
        if isinstance(e, Mapping):
            warns.append(f"station {e.get('id')} excluded: {e.get('reason')}")
    return lines, warns


#: file family → describer (see :func:`calibkit.formats.detect_file`).
DESCRIBERS: dict[str, Callable[[Path, str | None], tuple[list[str], list[str]]]] = {
    "camera": describe_camera,
    "poses": describe_poses,
    "robot": describe_robot,
    "handeye": describe_handeye,
}


@click.command(
    epilog="""\b
Examples:
  calibkit inspect camera.yaml        # K, distortion, field of view, checks
  calibkit inspect left_intrinsics.yml
  calibkit inspect robot_poses.csv    # pose table: count, ranges in mm/deg
"""
)
@click.argument("path", type=click.Path(path_type=Path))
@click.option("--strict", is_flag=True, help="Exit 2 when a check raises a warning.")
def inspect(path: Path, strict: bool) -> None:
    """Print PATH with units and run plausibility checks on it.

    Reads camera files (ROS / OpenCV / JSON / RealSense), pose tables (.csv)
    and the calibkit result files of each workflow.
    """
    from calibkit.formats import detect_file

    kind = detect_file(path)
    if kind.family not in DESCRIBERS:
        raise InputError(
            f"{path}: unknown kind {kind.family!r}; this calibkit reads: {', '.join(sorted(DESCRIBERS))}"
        )
    lines, warns = DESCRIBERS[kind.family](path, kind.fmt)
    for line in lines:
        click.echo(line)
    if warns:
        click.echo("checks:")
        for w in warns:
            click.echo(f"  WARNING: {w}")
    else:
        click.echo("checks: ok")
    if strict and warns:
        more = f" (and {len(warns) - 1} more)" if len(warns) > 1 else ""
        raise InputError(
            f"{path}: check failed (--strict): {' '.join(str(warns[0]).split())}{more}"
        )
