"""``calibkit fk`` and ``calibkit robot``: forward kinematics and robot tables."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from calibkit.cli._options import Real, resolve_robot, robot_file, robot_frame_options
from calibkit.errors import InputError


def _parse_joints(text: str, n: int, deg: bool, types: list[str] | None = None) -> np.ndarray:
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise InputError(
            f"--joints {text!r}: expected comma-separated numbers, e.g. 0,90,90,0,0,0"
        ) from None
    if len(vals) != n:
        raise InputError(f"--joints: the robot has {n} joints, got {len(vals)} values")
    q = np.array(vals)
    if not deg:
        return q
    revolute = np.array([t == "revolute" for t in (types or ["revolute"] * n)])
    return np.where(revolute, np.deg2rad(q), q / 1000.0)  # --deg: degrees and millimetres


def _pose_lines(T: np.ndarray) -> list[str]:
    from calibkit.geometry import euler_from_matrix, quat_xyzw_from_matrix

    q = quat_xyzw_from_matrix(T[:3, :3])
    ypr = euler_from_matrix(T[:3, :3], "ZYX", degrees=True)
    lines = ["T_base_ee (rotation | translation m):"]
    lines += ["  [" + " ".join(f"{v:10.6f}" for v in row) + " ]" for row in T]
    lines.append("translation_mm: " + ", ".join(f"{v:.3f}" for v in 1000 * T[:3, 3]))
    lines.append("quaternion_xyzw: " + ", ".join(f"{v:.9f}" for v in q))
    lines.append("yaw_pitch_roll_deg (ZYX intrinsic): " + ", ".join(f"{v:.4f}" for v in ypr))
    return lines


@click.command(
    epilog="""\b
Examples:
  calibkit fk --robot rm65b --joints 0,90,90,0,0,0 --deg
  calibkit fk --robot panda --joints 0,-0.785,0,-2.356,0,1.571,0.785 --json
  calibkit fk --robot ur5e --joints-csv joints.csv -o robot_poses.csv
  calibkit fk --robot my_arm.yaml --joints 0,0,0,0,0,0 --no-limits --frame tool
  calibkit fk --robot ur5_robot.urdf --base-frame base_link --tip-frame tool0 --joints 0,-90,0,0,0,0 --deg
"""
)
@click.option(
    "--robot",
    "robot_name",
    required=True,
    help="Shipped robot name (calibkit robot list), a table file (.yaml/.csv) or a URDF (.urdf).",
)
@robot_frame_options
@click.option(
    "--joints",
    help="Joint values, comma-separated (rad and m; with --deg degrees and mm for prismatic joints).",
)
@click.option("--deg", is_flag=True, help="--joints are in degrees (revolute) and mm (prismatic).")
@click.option(
    "--joints-csv",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Joint log: columns q1_deg..qN_deg or q1_rad..qN_rad, optional id.",
)
@click.option(
    "-o",
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Pose CSV to write (with --joints-csv).",
)
@click.option(
    "--frame",
    type=click.Choice(["ee", "tool"]),
    default="ee",
    show_default=True,
    help="Flange (ee) or tool centre point.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the pose as JSON.")
@click.option("--quat", is_flag=True, help="Print only x_m,y_m,z_m,qx,qy,qz,qw.")
@click.option("--no-limits", is_flag=True, help="Allow joint values outside the table's limits.")
@click.pass_obj
def fk(
    obj,
    robot_name,
    base_frame,
    tip_frame,
    joints,
    deg,
    joints_csv,
    out,
    frame,
    as_json,
    quat,
    no_limits,
) -> None:
    """Forward kinematics: joint values -> T_base_ee (the flange pose in the base frame).

    One configuration prints the pose; a joint log (--joints-csv) becomes a
    pose CSV (x_m,y_m,z_m,qx,qy,qz,qw with the log's ids), the robot-pose input
    of calibkit handeye.
    """
    if (joints is None) == (joints_csv is None):
        raise InputError("give exactly one of --joints or --joints-csv")
    if joints_csv is not None and out is None:
        raise InputError("--joints-csv needs -o/--out for the pose CSV")
    obj.outputs([joints_csv, robot_file(robot_name)]).file(out)
    robot = resolve_robot(robot_name, base_frame, tip_frame)
    if joints_csv is not None:
        from calibkit.io import PoseTable, write_poses_csv

        log = robot.read_joint_log(joints_csv)  # as the table's controller block says
        T = robot.fk_many(
            robot.check_joints(log.q, check_limits=not no_limits, source=str(joints_csv)),
            frame=frame,
            check_limits=False,
        )
        write_poses_csv(out, PoseTable(T=T, ids=log.ids, name=f"T_base_{frame}"))
        obj.info(f"wrote {len(T)} poses T_base_{frame} to {out}")
        return
    q = _parse_joints(joints, robot.n_joints, deg, [j.type for j in robot.table.joints])
    T = robot.fk(robot.table.table_joints(q), frame=frame, check_limits=not no_limits)
    from calibkit.geometry import quat_xyzw_from_matrix

    if as_json:
        click.echo(
            json.dumps(
                {
                    "robot": robot.name,
                    "frame": f"T_base_{frame}",
                    "joints_rad": q.tolist(),
                    "matrix": T.tolist(),
                    "translation_m": T[:3, 3].tolist(),
                    "quaternion_xyzw": quat_xyzw_from_matrix(T[:3, :3]).tolist(),
                },
                indent=2,
            )
        )
    elif quat:
        click.echo("x_m,y_m,z_m,qx,qy,qz,qw")
        click.echo(",".join(f"{v:.12g}" for v in [*T[:3, 3], *quat_xyzw_from_matrix(T[:3, :3])]))
    else:
        for line in _pose_lines(T):
            click.echo(line.replace("T_base_ee", f"T_base_{frame}"))


@click.group(
    epilog="""\b
Examples:
  calibkit robot list
  calibkit robot show rm65b
  calibkit robot show ur5 --unit mm --angle-unit deg
  calibkit robot check panda --urdf panda.urdf
  calibkit robot convert ur5 ur5_mdh.yaml --to mdh
"""
)
def robot() -> None:
    """Robot tables: list the shipped ones, show, convert DH <-> MD-H, check against a URDF."""


@robot.command("list", epilog="\b\nExample:\n  calibkit robot list")
def robot_list() -> None:
    """List the robots shipped with calibkit."""
    from calibkit.kinematics import load_robot, robot_names

    for name in robot_names():
        r = load_robot(name)
        src = " ".join(r.table.source.split())
        click.echo(f"{name:8s} {r.n_joints} joints, {r.table.convention:3s}  {r.table.description}")
        click.echo(f"         source: {src[:150] + ('…' if len(src) > 150 else '')}")


def table_lines(table, length_unit: str = "mm", angle_unit: str = "deg") -> list[str]:
    from calibkit.kinematics import ANGLE_UNITS, LENGTH_UNITS

    L = 1 / LENGTH_UNITS[length_unit]
    A = 1 / ANGLE_UNITS[angle_unit]
    conv = (
        "modified DH (Craig): RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)"
        if table.convention == "mdh"
        else "standard DH: RotZ(theta_i) TransZ(d_i) TransX(a_i) RotX(alpha_i)"
    )
    lines = [f"robot: {table.name}  {table.description}", f"convention: {conv}"]
    a_name = "a_{i-1}" if table.convention == "mdh" else "a_i"
    al_name = "alpha_{i-1}" if table.convention == "mdh" else "alpha_i"
    hdr = f"  {'joint':14s} {'type':9s} {a_name + ' ' + length_unit:>12s} {al_name + ' ' + angle_unit:>15s} {'d ' + length_unit:>10s} {'offset ' + angle_unit:>11s}   limits"
    lines.append(hdr)
    for j in table.joints:
        qs, qu = (A, angle_unit) if j.type == "revolute" else (L, length_unit)
        lim = (
            "none"
            if j.lower is None and j.upper is None
            else f"[{'-inf' if j.lower is None else f'{j.lower * qs:.4g}'}, {'inf' if j.upper is None else f'{j.upper * qs:.4g}'}] {qu}"
        )
        lines.append(
            f"  {j.name:14s} {j.type:9s} {j.a * L:12.4f} {j.alpha * A:15.4f} {j.d * L:10.4f} {j.theta_offset * A:11.4f}   {lim}"
        )
    for label, T in (
        ("T_base_link0", table.T_base_link0),
        ("T_flange", table.T_flange),
        ("T_ee_tool", table.T_ee_tool),
    ):
        if T is not None and not np.allclose(T, np.eye(4)):
            from calibkit.geometry import euler_from_matrix

            rpy = euler_from_matrix(T[:3, :3], "xyz", degrees=True)
            lines.append(
                f"  {label}: translation {', '.join(f'{v * L:.4f}' for v in T[:3, 3])} {length_unit}, rpy (xyz fixed) {', '.join(f'{v:.4f}' for v in rpy)} deg"
            )
    if table.source:
        lines.append(f"source: {' '.join(table.source.split())}")
    return lines


@robot.command(
    "show",
    epilog="\b\nExamples:\n  calibkit robot show rm65b\n  calibkit robot show panda --unit m --angle-unit rad\n"
    "  calibkit robot show scara5 --yaml > my_scara.yaml   # a table file to edit",
)
@click.argument("name")
@robot_frame_options
@click.option(
    "--unit", "length_unit", type=click.Choice(["mm", "m"]), default="mm", show_default=True
)
@click.option("--angle-unit", type=click.Choice(["deg", "rad"]), default="deg", show_default=True)
@click.option(
    "--yaml",
    "as_yaml",
    is_flag=True,
    help="Print the table file (kind: robot) in these units instead, ready to copy and edit.",
)
def robot_show(
    name: str, base_frame, tip_frame, length_unit: str, angle_unit: str, as_yaml: bool
) -> None:
    """Print a robot's table with units and its source (a URDF: its modified-DH table)."""
    table = resolve_robot(name, base_frame, tip_frame).table
    if as_yaml:
        from calibkit.io import dump_yaml

        click.echo(
            dump_yaml(table.to_dict(length_unit=length_unit, angle_unit=angle_unit)), nl=False
        )
        return
    for line in table_lines(table, length_unit, angle_unit):
        click.echo(line)


@robot.command(
    "convert",
    epilog="\b\nExamples:\n  calibkit robot convert ur5 ur5_mdh.yaml --to mdh\n  calibkit robot convert arm.csv arm.yaml\n"
    "  calibkit robot convert ur5_robot.urdf ur5_dh.yaml --to dh --base-frame base_link --tip-frame tool0",
)
@click.argument("name")
@click.argument("dst", type=click.Path(dir_okay=False, path_type=Path))
@robot_frame_options
@click.option(
    "--to",
    "to",
    type=click.Choice(["dh", "mdh", "same"]),
    default="same",
    show_default=True,
    help="Convention of the output (same kinematics, different frames).",
)
@click.option(
    "--unit", "length_unit", type=click.Choice(["mm", "m"]), default="m", show_default=True
)
@click.option("--angle-unit", type=click.Choice(["deg", "rad"]), default="rad", show_default=True)
@click.option(
    "-n",
    "n_check",
    type=click.IntRange(10, 100000),
    default=1000,
    show_default=True,
    help="With a URDF: random configurations the table is proved on.",
)
@click.pass_obj
def robot_convert(
    obj,
    name: str,
    dst: Path,
    base_frame,
    tip_frame,
    to: str,
    length_unit: str,
    angle_unit: str,
    n_check: int,
) -> None:
    """Write a robot table as YAML, optionally converted between DH and modified DH.

    From a URDF: the DH (--to dh) or modified-DH (--to mdh, also for --to same) table of
    its serial chain, with the fixed base and flange transforms the table cannot absorb,
    proved by the largest FK difference over -n random configurations (printed)."""
    from calibkit.io import write_yaml

    src = robot_file(name)
    obj.outputs([src]).file(dst, suffixes=(".yaml", ".yml"), what="robot tables")
    if name.lower().endswith(".urdf"):
        from calibkit.kinematics import rounding_note, table_from_urdf
        from calibkit.urdf import urdf_chain

        chain = urdf_chain(name, base=base_frame, tip=tip_frame)
        table, proof = table_from_urdf(
            chain, convention="dh" if to == "dh" else "mdh", n_check=n_check
        )
        rounding_note(chain, table)
        click.echo(
            f"{chain.base} -> {chain.tip}: {chain.n_joints} joints ({_names(chain.joint_names)}); "
            f"largest FK difference over {proof.n} random configurations: "
            f"{proof.max_position_m:.2e} m, {proof.max_rotation_rad:.2e} rad"
        )
        if proof.max_position_m > 1e-9 or proof.max_rotation_rad > 1e-9:
            raise InputError(
                f"{name}: the table does not reproduce the URDF to 1e-9 (see above); nothing written"
            )
    else:
        table = resolve_robot(name, base_frame, tip_frame).table
    if to == "dh":
        table = table.to_dh()
    elif to == "mdh":
        table = table.to_mdh()
    write_yaml(
        dst,
        {**table.to_dict(length_unit=length_unit, angle_unit=angle_unit), **obj.provenance([src])},
    )
    obj.info(f"wrote {table.name} ({table.convention}) to {dst}")


def _param_list(spec: str) -> list[str]:
    """``--params dtheta,dd``: the names, each once; an empty list is refused (it would
    otherwise mean every parameter)."""
    names = [p.strip() for p in spec.split(",") if p.strip()]
    if not names:
        raise InputError(f"--params {spec!r}: names no parameter; give e.g. dtheta,dd,da,dalpha")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"--params names {dup[0]} twice")
    return names


def _names(names: tuple[str, ...], most: int = 8) -> str:
    """Joint names for a line: all of a short chain, the ends of a long one."""
    if len(names) <= most:
        return ", ".join(names)
    return f"{', '.join(names[: most - 2])}, …, {names[-1]}"


@robot.command(
    "check",
    epilog="\b\nExamples:\n  calibkit robot check panda --urdf panda.urdf\n  calibkit robot check ur5 --urdf ur5_robot.urdf --tip-frame tool0 -n 500",
)
@click.argument("name")
@robot_frame_options
@click.option(
    "--urdf",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="URDF file to compare with (its chain: --base-frame -> --tip-frame).",
)
@click.option(
    "-n",
    "n_configs",
    type=click.IntRange(10, 100000),
    default=200,
    show_default=True,
    help="Random configurations.",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--position-tol-mm", type=Real(min=0, min_open=True), default=1e-3, show_default=True)
@click.option(
    "--rotation-tol-deg",
    type=Real(min=0, min_open=True),
    default=np.rad2deg(1e-6),
    show_default=True,
)
def robot_check(
    name,
    base_frame,
    tip_frame,
    urdf,
    n_configs,
    seed,
    position_tol_mm,
    rotation_tol_deg,
) -> None:
    """Compare a table's forward kinematics with a URDF's.

    The constant offsets between the two base frames and the two flange frames
    are estimated first (URDFs and DH tables rarely put frames in the same place);
    then the worst residual over random configurations is reported. Exit 3 when it
    exceeds the tolerances, unless the URDF printed its right angles rounded (1.5708)
    and the table matches it with them exact: then "consistent with the URDF's rounded
    angles". --base-frame / --tip-frame name the links of the URDF (and of NAME when it
    is a URDF too).
    """
    from calibkit.geometry import euler_from_matrix
    from calibkit.kinematics import compare_with_urdf

    is_urdf = name.lower().endswith(".urdf")
    r = resolve_robot(name, base_frame if is_urdf else None, tip_frame if is_urdf else None)
    c = compare_with_urdf(
        r,
        urdf,
        base_link=base_frame,
        tip_link=tip_frame,
        n=n_configs,
        rng=np.random.default_rng(seed),
    )
    for label, T in (("T_urdfbase_base", c.T_urdfbase_base), ("T_ee_tip", c.T_ee_tip)):
        rpy = euler_from_matrix(T[:3, :3], "xyz", degrees=True)
        click.echo(
            f"{label}: translation {', '.join(f'{v * 1000:.4f}' for v in T[:3, 3])} mm, rpy (xyz fixed) {', '.join(f'{v:.4f}' for v in rpy)} deg"
        )
    click.echo(f"URDF chain {c.base_link} -> {c.tip_link}: joints {', '.join(c.joint_names)}")
    click.echo(
        f"worst residual over {c.n_configurations} configurations: position {c.max_position_error_m * 1000:.3g} mm, rotation {np.rad2deg(c.max_rotation_error_rad):.3g} deg"
    )
    tols = {
        "position_tol_m": position_tol_mm / 1000,
        "rotation_tol_rad": np.deg2rad(rotation_tol_deg),
    }
    ok = c.passed(**tols)
    if c.explained_by_rounding(**tols) and c.max_position_error_exact_m is not None:
        click.echo(
            f"consistent with the URDF's rounded angles ({c.rounded.describe()}): max "
            f"{c.max_position_error_m * 1000:.3g} mm against the angles as printed, "
            f"{c.max_position_error_exact_m * 1000:.2g} mm with them exact"
        )
    click.echo("check: " + ("PASS" if ok else "FAIL"))
    if not ok:
        raise click.exceptions.Exit(3)


@robot.command(
    "calibrate",
    epilog="\b\nExamples:\n"
    "  calibkit synth handeye --setup eye-in-hand --robot ur5e --kinematic-error typical --stations 40 --out data/kin\n"
    "  calibkit robot calibrate ur5e --joints data/kin/joints.csv --target-poses data/kin/target_poses.csv \\\n"
    "      --setup eye-in-hand -o ur5e_calibrated.yaml --urdf ur5e_calibrated.urdf\n"
    "  calibkit synth handeye --setup tracker --robot ur5e --kinematic-error typical --stations 40 --out data/lt\n"
    "  calibkit robot calibrate ur5e --joints data/lt/joints.csv --positions data/lt/positions.csv -o ur5e_lt.yaml",
)
@click.argument("name")
@robot_frame_options
@click.option("--joints", "joints_path", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Joint log per station (q1_deg…, id).")  # fmt: skip
@click.option("--target-poses", "target_path", type=click.Path(dir_okay=False, path_type=Path),
              help="T_cam_target per station (pose CSV with an id column).")  # fmt: skip
@click.option(
    "--images", help="Board images per station instead (folder or glob; image stem = station id)."
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera file (with --images).",
)
@click.option(
    "--target",
    "board_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Target spec (with --images).",
)
@click.option(
    "--positions",
    "positions_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Instead of board poses: one measured point per station (a laser tracker's reflector on "
    "the flange; id,x_mm,y_mm,z_mm in the tracker's frame). The point's offset on the flange and "
    "the tracker's pose are estimated with the table.",
)
@click.option(
    "--unit",
    type=click.Choice(["m", "mm", "cm"]),
    help="Length unit of unlabelled x,y,z columns in --positions / --test-positions.",
)
@click.option(
    "--setup",
    type=click.Choice(["eye-in-hand", "eye-to-hand"]),
    help="Where the camera is (board poses; not with --positions).",
)
@click.option("--params", default="dtheta,dd,da,dalpha", show_default=True,
              help="Which row errors to consider (comma list of dtheta, dd, da, dalpha).")  # fmt: skip
@click.option("--folds", type=click.IntRange(0, 20), default=5, show_default=True,
              help="k-fold held-out check of the absolute accuracy (0: skip).")  # fmt: skip
@click.option(
    "--test-joints",
    type=click.Path(dir_okay=False, path_type=Path),
    help="A second session's joint log: the calibration checked on it (with --test-target-poses).",
)
@click.option(
    "--test-target-poses",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The second session's board poses (T_cam_target, ids as in --test-joints).",
)
@click.option(
    "--test-positions",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The second session's tracker points (with --positions; ids as in --test-joints).",
)
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Corrected robot table (YAML, kind: robot) with the identified errors and their 1σ.")  # fmt: skip
@click.option("--urdf", "urdf_out", type=click.Path(dir_okay=False, path_type=Path),
              help="Also a URDF of the corrected chain (base → flange).")  # fmt: skip
@click.pass_obj
def robot_calibrate(obj, name, base_frame, tip_frame, joints_path, target_path, images, camera_path, board_path, positions_path, unit, setup, params, folds, test_joints, test_target_poses, test_positions, out, urdf_out) -> None:  # fmt: skip
    """Identify the arm's real DH / modified-DH row errors (joint offset, d, a, α) together
    with the hand-eye transforms, from joint logs and board poses (or with a tracker's
    point per station, together with the point's offset and the tracker's pose); only what
    the stations can identify is reported (the rest is fixed, with the reason); held-out
    stations (every k-th, and whole regions of joint space) show the absolute accuracy with
    the nominal and the calibrated table."""
    from calibkit.render.files import kinematic_file_document
    from calibkit.render.text import kinematic_lines
    from calibkit.workflows import calibrate_kinematics_from_files

    src = robot_file(name)
    inputs = [
        src,
        joints_path,
        target_path,
        camera_path,
        board_path,
        test_joints,
        test_target_poses,
        positions_path,
        test_positions,
    ]
    plan = obj.outputs(inputs)
    plan.file(out, suffixes=(".yaml", ".yml"), what="robot tables")
    plan.file(urdf_out, suffixes=(".urdf",), what="URDF files")
    robot = resolve_robot(name, base_frame, tip_frame)
    run = calibrate_kinematics_from_files(
        robot, joints_path, target_path, setup=setup, images=images, camera=camera_path, target=board_path,
        positions=positions_path, unit=unit, params=_param_list(params), folds=folds,
        test_joints=test_joints, test_target_poses=test_target_poses, test_positions=test_positions,
    )  # fmt: skip
    from calibkit.io import dump_yaml

    with plan.writing() as outs:
        outs.path(out).write_text(
            dump_yaml(kinematic_file_document(run, provenance=obj.provenance(inputs)))
        )
        if urdf_out is not None:
            from calibkit.urdf import table_to_urdf

            outs.path(urdf_out).write_text(table_to_urdf(run.result.table))
    obj.summary(kinematic_lines(run, out=out, urdf=urdf_out))


@robot.command(
    "export",
    epilog="\b\nExample:\n  calibkit robot export ur5e_calibrated.yaml --to urdf -o ur5e_calibrated.urdf",
)
@click.argument("name")
@robot_frame_options
@click.option("--to", "to", type=click.Choice(["urdf"]), required=True)
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=Path))
@click.pass_obj
def robot_export(obj, name, base_frame, tip_frame, to, out) -> None:
    """Write a robot table (a shipped one, a table file, a calibrated table) as a URDF of
    its serial chain (base → link0 … → flange [→ tool]), kinematics only."""
    from calibkit.urdf import table_to_urdf

    src = robot_file(name)
    plan = obj.outputs([src])
    plan.file(out, suffixes=(".urdf",), what="URDF files")
    table = resolve_robot(name, base_frame, tip_frame).table
    with plan.writing() as outs:
        outs.path(out).write_text(table_to_urdf(table))
    obj.summary([f"wrote {table.name} ({len(table.joints)} joints) as URDF to {out}"])
