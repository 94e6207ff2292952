"""``calibkit handeye`` and ``calibkit synth handeye``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click
import numpy as np

from calibkit.cli._options import (
    force_option,
    positive,
    resolve_robot,
    robot_file,
    robot_frame_options,
)
from calibkit.errors import InputError


def station_options(which: str, *, target_note: str = "") -> Any:
    """The station inputs of ``handeye`` and ``handeye verify``: robot poses or a joint log
    with its robot, and board poses or board images with camera and target."""

    def deco(f: Any) -> Any:
        opts: list[Any] = [
            click.option("--robot-poses", type=click.Path(dir_okay=False, path_type=Path),
                         help=f"T_base_ee {which} (pose CSV with an id column)."),
            click.option("--joints", "joints_csv", type=click.Path(dir_okay=False, path_type=Path),
                         help="Joint log (q1_deg…, id) instead of --robot-poses; needs --robot."),
            click.option("--robot", "robot_name",
                         help="Robot for --joints: a shipped name, a table file or a URDF."),
            robot_frame_options,
            click.option("--target-poses", type=click.Path(dir_okay=False, path_type=Path),
                         help=f"T_cam_target {which} (pose CSV with ids)."),
            click.option("--images", help=f"Board images {which} (folder or glob; file stems are the station ids)."),
            click.option("--camera", "camera_path", type=click.Path(dir_okay=False, path_type=Path),
                         help="Camera file (with --images)."),
            click.option("--target", "target_path", type=click.Path(dir_okay=False, path_type=Path),
                         help=f"Target spec (with --images{target_note})."),
        ]  # fmt: skip
        for o in reversed(opts):
            f = o(f)
        return f

    return deco


@click.group(
    invoke_without_command=True,
    subcommand_metavar="[verify ARGS]...",
    epilog="""\b
Examples:
  calibkit handeye --setup eye-in-hand --robot-poses robot.csv --target-poses board.csv -o handeye.yaml
  calibkit handeye --setup eye-to-hand --robot-poses robot.csv --images shots/ \\
      --camera camera.yaml --target targets/charuco_12x9_30mm_22mm_5x5_100.yaml -o handeye.yaml
  calibkit handeye --setup eye-in-hand --joints joints.csv --robot rm65b --target-poses board.csv -o he.yaml
  calibkit handeye ... --method park        # OpenCV's Park-Martin, for comparison
  calibkit handeye ... --report reports/he --rerun he.rrd
  calibkit handeye verify handeye.yaml --robot-poses new.csv --images new/ --camera c.yaml --target t.yaml
""",
)
@click.option(
    "--setup",
    type=click.Choice(["eye-in-hand", "eye-to-hand"]),
    help="Camera on the flange (eye-in-hand) or fixed (eye-to-hand).  [required]",
)
@station_options("per station")
@click.option(
    "--method",
    type=click.Choice(
        ["refine", "azb", "lsq", "tsai", "cv-tsai", "park", "horaud", "andreff", "daniilidis"]
    ),
    default=None,
    help="Solver: refine (reprojection of every corner; the default with --images), azb (joint "
    "AX=ZB maximum likelihood; the default with poses), lsq, tsai, or OpenCV's cv-tsai, park, "
    "horaud, andreff, daniilidis.",
)
@click.option(
    "-j",
    "--jobs",
    type=click.IntRange(min=0),
    default=0,
    help="Detection threads with --images (0 = one per core).",
)
@click.option(
    "--no-outlier-rejection",
    is_flag=True,
    help="Keep stations that fail the screw-invariant consensus test.",
)
@click.option(
    "-o",
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Result YAML (kind: handeye).  [required]",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write a report folder (Markdown, HTML, residual plots).",
)
@click.option(
    "--rerun",
    "rerun_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write a Rerun recording (.rrd) of base, flange, camera and board frames.",
)
@click.option(
    "--max-residual-mm",
    type=positive(),
    default=25.0,
    show_default=True,
    help="Refuse a solution whose RMS translation residual exceeds this: a convention or unit "
    "mistake, not noise (the error says which mistake fits).",
)
@click.option(
    "--max-residual-deg",
    type=positive(),
    default=3.0,
    show_default=True,
    help="The same for the RMS rotation residual.",
)
@force_option
@click.pass_context
def handeye(
    ctx,
    setup,
    robot_poses,
    joints_csv,
    robot_name,
    base_frame,
    tip_frame,
    target_poses,
    images,
    camera_path,
    target_path,
    method,
    jobs,
    no_outlier_rejection,
    out,
    report_dir,
    rerun_path,
    max_residual_mm,
    max_residual_deg,
    force,
) -> None:
    """Hand-eye calibration from robot poses and board poses (or board images).

    eye-in-hand solves T_ee_cam (and the fixed T_base_target); eye-to-hand solves
    T_base_cam (and T_ee_target). Stations are matched by id (image file stem),
    inconsistent stations are excluded and listed, and every station is verified
    by leave-one-out prediction of its board pose. `calibkit handeye verify` checks a
    result on new stations.
    """
    if ctx.invoked_subcommand is not None:
        return
    obj = ctx.obj
    for name, value in (("--setup", setup), ("-o' / '--out", out)):
        if value is None:
            raise click.UsageError(f"Missing option '{name}'.", ctx)
    from calibkit.render.files import write_handeye_result
    from calibkit.render.text import handeye_lines
    from calibkit.workflows import handeye_from_inputs, image_inputs

    inputs = [
        robot_poses,
        joints_csv,
        robot_file(robot_name),
        target_poses,
        camera_path,
        target_path,
        *image_inputs(images),
    ]
    plan = obj.outputs(inputs, force=force)
    plan.file(out)
    plan.folder(report_dir)
    plan.file(rerun_path, suffixes=(".rrd",), what="Rerun recordings")
    with obj.progress(None, "detecting") as bar:
        run = handeye_from_inputs(
            setup, robot_poses=robot_poses, joints=joints_csv, robot=resolve_robot(robot_name, base_frame, tip_frame),
            target_poses=target_poses, images=images, camera=camera_path, target=target_path,
            method=method, reject_outliers=not no_outlier_rejection, jobs=jobs or None, progress=bar,
            max_residual=(max_residual_mm, max_residual_deg),
        )  # fmt: skip
    prov = obj.provenance(run.inputs)
    with plan.writing() as outs:
        if report_dir is not None:
            from calibkit.render.handeye import write_handeye_report

            write_handeye_report(
                run.result, outs.folder(report_dir), command=obj.command, provenance=prov
            )
        if rerun_path is not None:
            from calibkit.render.rerun import record_handeye

            record_handeye(outs.path(rerun_path), run.result, run.stations)
        write_handeye_result(outs.path(out), run.result, dropped=run.dropped, provenance=prov)
    obj.summary(handeye_lines(run.result, run.dropped, out=out))


@handeye.command(
    "stream",
    epilog="""\b
Examples:
  calibkit handeye stream --setup eye-in-hand --robot-stream robot.tum --target-stream board.tum -o handeye.yaml
  calibkit handeye stream --setup eye-to-hand --robot-stream robot.csv --target-stream board.csv \\
      --offset-s 0.035 --mode all -o handeye.yaml
""",
)
@click.option("--setup", type=click.Choice(["eye-in-hand", "eye-to-hand"]), required=True)
@click.option("--robot-stream", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="T_base_ee over time: a TUM file, or a pose CSV whose id is the time in s.")  # fmt: skip
@click.option("--target-stream", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="T_cam_target over time (camera clock), the same formats.")  # fmt: skip
@click.option(
    "--robot-format",
    metavar="FORMAT",
    help="Format of --robot-stream when its name does not say (tum, csv, …; see calibkit convert --help).",
)
@click.option("--target-format", metavar="FORMAT", help="Format of --target-stream, likewise.")
@click.option("--offset-s", default="auto", show_default=True, metavar="S|auto",
              help="t_robot = t_camera + S; auto: from the angular rates of the two streams.")  # fmt: skip
@click.option("--mode", type=click.Choice(["still", "all"]), default="still", show_default=True,
              help="still: one station per still segment of the robot; all: every board pose, "
              "the robot pose interpolated at it.")  # fmt: skip
@click.option(
    "--method",
    type=click.Choice(["azb", "lsq", "tsai", "cv-tsai", "park", "horaud", "andreff", "daniilidis"]),
    default=None,
)
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Result YAML (kind: handeye).")  # fmt: skip
@click.pass_obj
def handeye_stream(
    obj,
    setup,
    robot_stream,
    target_stream,
    robot_format,
    target_format,
    offset_s,
    mode,
    method,
    out,
) -> None:
    """Hand-eye from time-stamped pose streams recorded while the robot moves: align the two
    clocks (from the angular rates), take the still segments (or every board pose) as
    stations, then solve as calibkit handeye does."""
    from calibkit.render.files import write_handeye_result
    from calibkit.render.text import handeye_lines
    from calibkit.workflows import handeye_from_streams

    plan = obj.outputs([robot_stream, target_stream])
    plan.file(out)
    if offset_s == "auto":
        off = None
    else:
        try:
            off = float(offset_s)
        except ValueError:
            raise InputError(f"--offset-s: expected seconds or 'auto', got {offset_s!r}") from None
    run, ss = handeye_from_streams(
        setup,
        robot_stream,
        target_stream,
        offset_s=off,
        mode=mode,
        method=method,
        robot_format=robot_format,
        target_format=target_format,
    )
    unc = ss.uncertainty
    stream = {
        "clock_offset_s": ss.offset_s,
        "clock_offset_estimated": ss.estimated,
        "rate_correlation": None if not ss.estimated else ss.correlation,
        "mode": mode,
        "note": "t_robot = t_camera + clock_offset_s; the validated 1σ include the spread "
        "under a white + random-walk board-pose error fitted to the residuals (drift shared "
        "by neighbouring stations) and the clock offset's σ",
        **(unc.to_dict() if unc is not None else {}),
    }
    with plan.writing() as outs:
        write_handeye_result(
            outs.path(out),
            run.result,
            provenance=obj.provenance(run.inputs),
            extra={"stream": stream},
        )
    how = f"estimated (rate correlation {ss.correlation:.2f})" if ss.estimated else "given"
    off_sigma = unc.offset_sigma_s if unc is not None else None
    sig = (
        f" ± {1000 * off_sigma:.1f} ms"
        if off_sigma is not None and math.isfinite(off_sigma)
        else ""
    )
    obj.summary([f"clock offset t_robot = t_camera {ss.offset_s:+.4f} s{sig} ({how}); {len(ss.stations)} stations ({mode})",
                 *handeye_lines(run.result, (), out=out)])  # fmt: skip


@handeye.command(
    "verify",
    epilog="""\b
Examples:
  calibkit handeye verify handeye.yaml --robot-poses new_robot.csv --target-poses new_board.csv
  calibkit handeye verify he.yaml --robot-poses r.csv --images new/ --camera c.yaml --target t.yaml \\
      --max-rms-mm 3 --max-rms-deg 1 -o verify.csv     # exit 3 when a limit is exceeded
  calibkit handeye verify he.yaml --joints j.csv --robot rm65b --images new/ ... --board-moved
""",
)
@click.argument("result", type=click.Path(dir_okay=False, path_type=Path))
@station_options(
    "of the new stations", target_note="; positions are then measured at the board centre"
)
@click.option(
    "--board-moved",
    is_flag=True,
    help="The board is not where it was during calibration: compare each station with the "
    "other new stations instead of with the result's fixed board pose.",
)
@click.option(
    "--max-rms-mm", type=positive(), help="Fail (exit 3) when the RMS position error exceeds this."
)
@click.option(
    "--max-rms-deg", type=positive(), help="Fail (exit 3) when the RMS rotation error exceeds this."
)
@click.option(
    "-o", "--out", type=click.Path(dir_okay=False, path_type=Path), help="Per-station errors CSV."
)
@click.option(
    "-j", "--jobs", type=click.IntRange(min=0), default=0, help="Detection threads with --images."
)
@click.pass_obj
def handeye_verify(
    obj, result, robot_poses, joints_csv, robot_name, base_frame, tip_frame, target_poses, images, camera_path,
    target_path, board_moved, max_rms_mm, max_rms_deg, out, jobs,
) -> None:  # fmt: skip
    """Check a hand-eye RESULT on new stations: where the board lands through the result
    against where it is (the result's fixed board pose, or the other new stations with
    --board-moved), per station and as RMS / mean / max in mm and degrees."""
    from calibkit.render.files import write_check_csv
    from calibkit.render.text import handeye_check_lines
    from calibkit.workflows import image_inputs, verify_handeye_from_inputs

    plan = obj.outputs(
        [
            result,
            robot_poses,
            joints_csv,
            robot_file(robot_name),
            target_poses,
            camera_path,
            target_path,
            *image_inputs(images),
        ]
    )
    plan.file(out)
    with obj.progress(None, "detecting") as bar:
        run = verify_handeye_from_inputs(
            result, robot_poses=robot_poses, joints=joints_csv, robot=resolve_robot(robot_name, base_frame, tip_frame),
            target_poses=target_poses,
            images=images, camera=camera_path, target=target_path, board_moved=board_moved,
            max_rms_mm=max_rms_mm, max_rms_deg=max_rms_deg, jobs=jobs or None, progress=bar,
        )  # fmt: skip
    if out is not None:
        with plan.writing() as outs:
            write_check_csv(outs.path(out), run.check)
    obj.summary(handeye_check_lines(run.check, run.dropped, out=out))
    if run.check.passed is False:
        raise click.exceptions.Exit(3)


def _synth_kinematic(obj, out_dir, robot, robot_name, setup, stations, rng, level, force) -> None:  # fmt: skip
    """``synth handeye --kinematic-error``: the dataset and its summary."""
    from calibkit.io import atomic_dir
    from calibkit.synthetic.kinematic import make_kinematic_dataset

    with atomic_dir(out_dir, force=force) as tmp:
        make_kinematic_dataset(tmp, robot, setup, stations, rng, level=level,
                               provenance=obj.provenance([robot_file(robot_name)]))  # fmt: skip
    meas = "positions.csv (tracker, mm)" if setup == "tracker" else "target_poses.csv"
    obj.summary([f"wrote {stations} stations of {robot.name} with {level} kinematic errors to {out_dir} "
                 f"(joints.csv, {meas}, robot_poses.csv from the nominal table; truth in truth.yaml)"])  # fmt: skip


def _pose_summary(truth, out_dir, stations, regime, verify_stations, stream) -> str:  # fmt: skip
    """The summary line of pose-level stations or streams."""
    if stream:
        return f"wrote robot.tum and board.tum ({stations} stops) to {out_dir}; truth in truth.yaml"
    bad = ", ".join(truth["corrupted_stations"]) or "none"
    held = f" and {verify_stations} to {Path(out_dir) / 'verify'}" if verify_stations else ""
    return f"wrote {stations} stations to {out_dir}{held} ({regime}; corrupted: {bad})"


@click.command(
    "handeye",
    epilog="""\b
Examples:
  calibkit synth handeye --setup eye-in-hand --out data/he
  calibkit synth handeye --setup eye-to-hand --out data/he2 --stations 30 --regime robot-noise --corrupt 2
  calibkit synth handeye --setup eye-in-hand --images --robot rm65b --camera d435.yaml \
      --target targets/aruco_marker_100mm_4x4_50_id0.yaml --out data/he_img
  calibkit synth handeye --setup tracker --robot ur5e --kinematic-error typical --stations 40 --out data/lt
""",
)
@click.option(
    "--setup",
    type=click.Choice(["eye-in-hand", "eye-to-hand", "tracker"]),
    required=True,
    help="tracker (with --kinematic-error): a laser tracker measures a reflector on the flange, "
    "one position per station (positions.csv, mm) instead of a board pose.",
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--stations", type=click.IntRange(3, 1000), default=15, show_default=True)
@click.option(
    "--regime",
    type=click.Choice(["camera-noise", "robot-noise", "none"]),
    default="camera-noise",
    show_default=True,
    help="camera-noise: precise arm, noisy board poses; robot-noise: the reverse.",
)
@click.option(
    "--corrupt",
    type=click.IntRange(0, 100),
    default=0,
    show_default=True,
    help="Stations whose robot pose is corrupted by 5° / 20 mm (a wrong joint log).",
)
@click.option(
    "--images",
    "render_images",
    is_flag=True,
    help="Render the board image of every station (images/stNN.png) instead of writing "
    "board poses: a rehearsal of calibkit handeye --images.",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera to render through (with --images; default: a 1280x720 RealSense-class camera).",
)
@click.option(
    "--target",
    "target_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Board to render (with --images; default: ChArUco 7x5, 40 mm squares, DICT_5X5_100).",
)
@click.option(
    "--robot",
    "robot_name",
    help="With --images: a shipped robot, a table file or a URDF; the stations are placed within its "
    "reach and joints.csv (q1_deg…) is written, robot_poses.csv being its forward kinematics.",
)
@robot_frame_options
@click.option(
    "--distance-m",
    metavar="MIN,MAX",
    help="Camera-to-board distance range with --images, m (default 0.35,0.7; with --robot from its reach).",
)
@click.option(
    "--verify-stations",
    type=click.IntRange(0, 1000),
    default=0,
    show_default=True,
    help="Also write this many new stations of the same X and Z into verify/ (ids v00…), "
    "for calibkit handeye verify.",
)
@click.option(
    "--kinematic-error",
    type=click.Choice(["low", "typical", "high"]),
    help="With --robot (poses, no --images): the arm's real table differs from the nominal one "
    "(typical: joint offsets 0.1-0.5°, lengths 0.2-1 mm; plus encoder noise): writes joints.csv, "
    "target_poses.csv and truth.yaml with the true row errors, for calibkit robot calibrate.",
)
@click.option(
    "--mount",
    "mount_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The true camera mount (T_ee_cam eye-in-hand, T_base_cam eye-to-hand) from a hand-eye "
    "file, e.g. the one a paper prints: a rehearsal of that rig (pose-level stations).",
)
@click.option(
    "--stream",
    is_flag=True,
    help="Write time-stamped streams instead (robot.tum 200 Hz, board.tum 20 Hz, a pause at "
    "each of --stations stops): a rehearsal of calibkit handeye stream.",
)
@click.option(
    "--offset-s",
    "offset_s",
    type=float,
    default=0.0,
    show_default=True,
    help="With --stream: the robot clock ahead of the camera's by this much (s, within ±0.5).",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@force_option
@click.pass_obj
def synth_handeye(
    obj, setup, out_dir, stations, regime, corrupt, render_images, camera_path, target_path,
    robot_name, base_frame, tip_frame, distance_m, verify_stations, kinematic_error, mount_path,
    stream, offset_s, seed, force,
) -> None:  # fmt: skip
    """Write robot_poses.csv and target_poses.csv with a known X and Z (truth.yaml); with
    --images, the station images instead of the board poses; with --kinematic-error, the
    joint log of an arm whose real kinematics differ from its table."""
    rng = np.random.default_rng(seed)
    stream_offset_s = offset_s if stream else None
    if offset_s and not stream:
        raise InputError("--offset-s goes with --stream")
    if setup == "tracker" and kinematic_error is None:
        raise InputError(
            "--setup tracker writes tracker stations of a kinematic calibration: add --kinematic-error and --robot"
        )
    if kinematic_error is not None:
        if render_images or not robot_name:
            raise InputError(
                "--kinematic-error writes pose-level stations of a --robot (not with --images)"
            )
        robot = resolve_robot(robot_name, base_frame, tip_frame)
        _synth_kinematic(
            obj, out_dir, robot, robot_name, setup, stations, rng, kinematic_error, force
        )
        return
    if (mount_path is not None or stream_offset_s is not None) and (
        render_images or kinematic_error is not None
    ):
        raise InputError(
            "--mount and --stream apply to pose-level stations (not --images, --kinematic-error)"
        )
    if not render_images:
        extra = [n for n, v in (("--camera", camera_path), ("--target", target_path), ("--robot", robot_name), ("--base-frame", base_frame), ("--tip-frame", tip_frame), ("--distance-m", distance_m)) if v]  # fmt: skip
        if extra:
            raise InputError(f"{', '.join(extra)} apply to --images (rendered stations)")
        from calibkit.workflows import synth_handeye_poses

        truth = synth_handeye_poses(
            out_dir, setup, stations, rng, regime=regime, corrupt=corrupt, n_verify=verify_stations,
            mount=mount_path, stream_offset_s=stream_offset_s, force=force,
            provenance=obj.provenance([mount_path]),
        )  # fmt: skip
        obj.summary([_pose_summary(truth, out_dir, stations, regime, verify_stations, stream)])
        return
    from calibkit.workflows import synth_handeye_images

    truth = synth_handeye_images(
        out_dir, setup, stations, rng, camera=camera_path, target=target_path,
        robot=resolve_robot(robot_name, base_frame, tip_frame),
        distance_m=distance_m, regime=regime, corrupt=corrupt, n_verify=verify_stations, force=force,
        provenance=obj.provenance([camera_path, target_path, robot_file(robot_name)]),
    )  # fmt: skip
    bad = ", ".join(truth["corrupted_stations"]) or "none"
    joints = " and joints.csv" if truth.get("robot") else ""
    held = f" and {verify_stations} more to {Path(out_dir) / 'verify'}" if verify_stations else ""
    obj.summary(
        [
            f"wrote {stations} station images{joints} to {out_dir}{held} ({setup}, {regime}; corrupted: {bad}; truth in truth.yaml)"
        ]
    )
