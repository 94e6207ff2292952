"""``calibkit fuse``: per-frame localised points + IMU → stable base-frame target positions."""

from __future__ import annotations

from pathlib import Path

import click

from calibkit.cli._options import Command, Real, force_option
from calibkit.errors import InputError


def _opt_path(name: str, help: str):
    return click.option(name, type=click.Path(dir_okay=False, path_type=Path), help=help)


def _numbers(option: str, text: str | None) -> list[float] | None:
    """``0.8,2.0`` → [0.8, 2.0]; None stays None."""
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"{option} {text!r}: give comma-separated numbers, e.g. 0.8,2.0") from None


class TimeOffset(click.ParamType):
    """Seconds (finite, within ±1 h) or ``auto``."""

    name = "S|auto"

    def convert(self, value, param, ctx):
        import math

        if isinstance(value, (int, float)) or str(value).strip().lower() != "auto":
            try:
                v = float(value)
            except ValueError:
                self.fail(f"{value!r} is neither a number of seconds nor 'auto'.", param, ctx)
            if not math.isfinite(v) or abs(v) > 3600:
                self.fail(f"{value!r} is not a finite offset within ±3600 s.", param, ctx)
            return v
        return "auto"


@click.command(
    cls=Command,
    legacy_flags={
        "--imu-time-offset": "--imu-time-offset-s",
        "--theta-a": "--theta-a-m-s2",
        "--theta-w": "--theta-w-rad-s",
        "--q": "--q-m2-s3",
    },
    epilog="""\b
Examples:
  calibkit synth scene --out data/vib --vibration severe --duration-s 20 --points-only
  calibkit fuse --points data/vib/points.csv --imu data/vib/imu.csv --T-imu-cam data/vib/T_imu_cam.yaml \\
      --handeye he.yaml --robot-poses data/vib/robot_poses.csv -o fused.csv
  calibkit fuse ... --truth data/vib/truth.csv --report reports/fuse    # per-stage errors vs truth
  calibkit fuse ... --truth data/vib/truth.csv --object-size-mm 45 --motion-bins 0.8,2.0
  calibkit fuse ... --weights uniform --compensation none --filter none # a plain sliding window
  calibkit fuse ... --imu-time-offset-s 0.012    # IMU clock 12 ms behind the camera clock
""",
)
@click.option(
    "--points",
    "points_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Localisation output (calibkit localize): frame, [t_s], x_cam_m, y_cam_m, z_cam_m, status.",
)
@_opt_path("--frames", "Frame timestamps (frame, t_s) when the points have no t_s column.")
@_opt_path(
    "--imu",
    "IMU CSV: t_s, ax, ay, az (m/s²), wx, wy, wz (rad/s), optional roll_deg, pitch_deg, yaw_deg or qx..qw.",
)
@_opt_path("--T-imu-cam", "T_imu_cam (YAML: matrix, or translation_m + quaternion_xyzw).")
@_opt_path("--T-ee-imu", "T_ee_imu instead of --T-imu-cam (IMU on the flange; needs --handeye).")
@_opt_path("--handeye", "Eye-in-hand result (T_ee_cam): fuse in the robot base frame.")
@_opt_path("--robot-poses", "Nominal T_base_ee per frame (ids = frame names), with --handeye.")
@click.option(
    "--imu-time-offset-s",
    "imu_time_offset",
    type=TimeOffset(),
    default="0",
    show_default=True,
    metavar="S|auto",
    help="Seconds added to IMU timestamps to put them on the camera clock; 'auto' estimates it "
    "(within ±0.5 s) from the jitter of the points.",
)
@click.option(
    "--max-imu-gap-ms",
    type=Real(min=0, min_open=True),
    default=50.0,
    show_default=True,
    help="Frames between IMU samples further apart than this are flagged imu_gap.",
)
@click.option(
    "--window",
    type=click.IntRange(min=1),
    default=10,
    show_default=True,
    help="Sliding window: last K frames of a track.",
)
@click.option(
    "--max-window",
    type=click.IntRange(min=1),
    default=None,
    help="Longest window when motion bursts leave too few effective frames  [default: 40, "
    "or --window when longer].",
)
@click.option(
    "--weights",
    type=click.Choice(["estimated", "published", "adaptive", "uniform"]),
    default="estimated",
    show_default=True,
    help="Window weights: 1/σ² from the noise model fitted to the stream's own residuals "
    "(σ = c0 + c_z·z² + c_ω·‖ω‖ + c_a·‖a‖), the published α = exp(−λ δ) of the IMU motion "
    "intensity in the published plain window (the last --window frames, no robust "
    "re-weighting, no lengthening; adaptive: its old name), or equal weights.",
)
@click.option(
    "--lever-arm/--no-lever-arm",
    default=True,
    show_default=True,
    help="Estimate the camera's translation about its vibration pivot and remove it "
    "(applied only when significant).",
)
@click.option(
    "--smooth",
    is_flag=True,
    help="Add an offline RTS smoother after the Kalman filter (recorded streams).",
)
@click.option(
    "--compensation",
    type=click.Choice(["imu", "none"]),
    default="imu",
    show_default=True,
    help="IMU attitude compensation of camera-frame points.",
)
@click.option(
    "--filter",
    "filter_",
    type=click.Choice(["cv-kalman", "none"]),
    default="cv-kalman",
    show_default=True,
)
@click.option(
    "--filter-input",
    type=click.Choice(["frames", "window"]),
    default="frames",
    show_default=True,
    help="What the Kalman filter takes: the per-frame compensated points, or the sliding "
    "window's output (the cascade vision-IMU papers run; overlapping windows are not "
    "independent measurements, so its σ is optimistic).",
)
@click.option(
    "--theta-a-m-s2",
    "theta_a",
    type=Real(min=0, min_open=True),
    default=1.0,
    show_default=True,
    help="θ_a of the motion intensity, m/s².",
)
@click.option(
    "--theta-w-rad-s",
    "theta_w",
    type=Real(min=0, min_open=True),
    default=5.0,
    show_default=True,
    help="θ_ω of the motion intensity, rad/s.",
)
@click.option(
    "--lambda",
    "lam",
    type=Real(min=0),
    default=1.0,
    show_default=True,
    help="λ of the weights exp(−λ δ).",
)
@click.option(
    "--q-m2-s3",
    "q",
    type=Real(min=0, min_open=True),
    default=None,
    help="Kalman process noise: white-acceleration spectral density, m²/s³  [default: tuned "
    "per track from the innovations].",
)
@click.option(
    "--r-mm",
    type=Real(min=0, min_open=True),
    default=None,
    help="Kalman measurement noise (1σ per axis of a point), mm  [default: the estimated "
    "noise model, per point].",
)
@click.option(
    "--reset-after",
    type=click.IntRange(min=1),
    default=15,
    show_default=True,
    help="Frames without an accepted measurement before a track is lost.",
)
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Fused points CSV.",
)
@_opt_path(
    "--truth",
    "Ground truth (truth.csv of calibkit synth scene --vibration): adds per-stage errors, "
    "overall and per motion-intensity bin.",
)
@click.option(
    "--motion-bins",
    metavar="D1,D2,…",
    help="Ascending thresholds on the motion intensity δ that cut the per-bin errors  "
    "[default: 0.8,2.0 → slight < 0.8 ≤ moderate < 2.0 ≤ severe].",
)
@click.option(
    "--motion-labels",
    metavar="NAME,…",
    help="Names of the motion bins (one more than thresholds)  [default: slight,moderate,severe "
    "for the default bins, else the δ ranges].",
)
@click.option(
    "--object-size-mm",
    type=Real(min=0, min_open=True, max=10000),
    help="Object size: errors also as a percentage of it (relative error).",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Report folder (Markdown, HTML, plots).",
)
@_opt_path("--rerun", "Rerun recording (.rrd) of raw and fused points.")
@force_option
@click.pass_obj
def fuse(
    obj,
    points_path,
    frames,
    imu,
    t_imu_cam,
    t_ee_imu,
    handeye,
    robot_poses,
    imu_time_offset,
    max_imu_gap_ms,
    window,
    max_window,
    weights,
    lever_arm,
    smooth,
    compensation,
    filter_,
    filter_input,
    theta_a,
    theta_w,
    lam,
    q,
    r_mm,
    reset_after,
    out,
    truth,
    motion_bins,
    motion_labels,
    object_size_mm,
    report_dir,
    rerun,
    force,
) -> None:
    """Fuse a stream of per-frame localised points into stable target positions: IMU attitude
    (and lever-arm) compensation, association of detections to targets, a noise model
    learned from the stream's own residuals, a robust inverse-variance sliding window, and
    a constant-velocity Kalman filter per track tuned from its innovations (--smooth: plus
    an RTS smoother). Outliers and frames the IMU cannot cover are flagged."""
    from calibkit.fusion import FusionOptions
    from calibkit.render.files import write_fused_csv
    from calibkit.render.text import fusion_lines
    from calibkit.workflows import fuse_from_files

    inputs = [points_path, frames, imu, t_imu_cam, t_ee_imu, handeye, robot_poses, truth]
    plan = obj.outputs(inputs, force=force)
    plan.file(out)
    plan.folder(report_dir)
    plan.file(rerun, suffixes=(".rrd",), what="Rerun recordings")
    if max_window is not None and max_window < window:
        raise InputError(f"--max-window {max_window} is shorter than --window {window}")
    opts = FusionOptions(
        window=window, max_window=max_window or max(40, window), weights=weights, compensation=compensation,
        filter=filter_, filter_input=filter_input, theta_a_m_s2=theta_a, theta_w_rad_s=theta_w, lambda_=lam,
        max_gap_s=max_imu_gap_ms / 1000, q_m2_s3=q, r_m=r_mm / 1000 if r_mm is not None else None,
        reset_after=reset_after, lever_arm=lever_arm, smooth=smooth,
    )  # fmt: skip
    result = fuse_from_files(
        points_path, frames=frames, imu=imu, T_imu_cam=t_imu_cam, T_ee_imu=t_ee_imu, handeye=handeye,
        robot_poses=robot_poses, imu_time_offset_s=imu_time_offset, options=opts, truth=truth,
        object_size_mm=object_size_mm, motion_bins=_numbers("--motion-bins", motion_bins),
        motion_labels=motion_labels.split(",") if motion_labels is not None else None,
    )  # fmt: skip
    with plan.writing() as outs:
        write_fused_csv(outs.path(out), result)
        if rerun is not None:
            from calibkit.render.rerun import record_fusion

            record_fusion(outs.path(rerun), result.rows, frame=result.frame)
        if report_dir is not None:
            from calibkit.render.fusion import write_fusion_report

            write_fusion_report(result, outs.folder(report_dir), command=obj.command,
                                provenance=obj.provenance(inputs))  # fmt: skip
    obj.summary(fusion_lines(result, out=out, report_dir=report_dir))
