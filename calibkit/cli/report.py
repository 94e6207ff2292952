"""``calibkit report`` (a measured error table) and ``calibkit evaluate`` (a harness run)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from calibkit.cli._options import (
    Choice,
    Real,
    box_filter,
    box_filter_options,
    estimator_options,
    estimator_params,
    force_option,
)
from calibkit.errors import InputError


def parse_limits(spec: str | None, option: str) -> dict[str, float]:
    """``x=1,y=2,z=4,3d=5`` → {axis: limit mm}."""
    if not spec:
        return {}
    out: dict[str, float] = {}
    for part in spec.split(","):
        key, sep, val = part.partition("=")
        key = key.strip().lower()
        if not sep or key not in ("x", "y", "z", "3d"):
            raise InputError(
                f"{option}: expected axis=limit pairs like x=1,y=2,z=4,3d=5; got {part!r}"
            )
        try:
            v = float(val)
        except ValueError:
            raise InputError(f"{option}: {val!r} is not a number (in {part!r})") from None
        if not v > 0:
            raise InputError(f"{option}: limits must be positive, got {part!r}")
        out[key] = v
    return out


def _split(spec: str | None) -> list[str]:
    return [s.strip() for s in spec.split(",") if s.strip()] if spec else []


def _limit_options(f: Any) -> Any:
    for stat in reversed(("rmse", "mae", "max")):
        f = click.option(
            f"--max-{stat}-mm",
            f"max_{stat}",
            metavar="AXIS=MM,…",
            help=f"Fail (exit 3) when a group's {stat.upper() if stat != 'max' else 'max |error|'} exceeds the limit, e.g. x=1,y=2,z=4,3d=5.",
        )(f)
    return f


def _common_report_options(f: Any) -> Any:
    f = click.option("--title", default=None, help="Report title.")(f)
    f = click.option(
        "--rerun",
        "rerun_path",
        type=click.Path(dir_okay=False, path_type=Path),
        help="Also write a Rerun recording (.rrd) of truth and predictions.",
    )(f)
    f = click.option(
        "--object-size-mm",
        type=Real(min=0, min_open=True),
        help="Object size (e.g. fruit diameter) for relative errors in %.",
    )(f)
    f = click.option(
        "-o",
        "--out",
        "out_dir",
        required=True,
        type=click.Path(file_okay=False, path_type=Path),
        help="Report folder (created; an existing one is updated file by file, and must hold "
        "only calibkit's own files unless --force).",
    )(f)
    return force_option(_limit_options(f))


def _plan(obj: Any, inputs: list[Any], out_dir: Path, rerun_path: Path | None, force: bool) -> Any:
    """The report folder and recording, checked before anything is computed."""
    plan = obj.outputs(inputs, force=force)
    plan.folder(out_dir)
    plan.file(rerun_path, suffixes=(".rrd",), what="Rerun recordings")
    return plan


def _write(
    obj: Any,
    plan: Any,
    data: Any,
    out_dir: Path,
    *,
    by: list[str],
    verdict_by: list[str] | None = None,
    verdict_where: dict[str, str] | None = None,
    target_col: str | None,
    object_size_mm: float | None,
    limits: dict[str, dict[str, float]],
    title: str,
    rerun_path: Path | None,
    sweep: Any = None,
) -> Any:
    """Compute the error report of ``data`` and write it into ``out_dir``."""
    from calibkit.render.errors import write_error_report
    from calibkit.report import error_report

    report = error_report(
        data, by=by, verdict_by=verdict_by, verdict_where=verdict_where,
        object_size_mm=object_size_mm, limits_mm=limits, target_col=target_col,
    )  # fmt: skip
    with plan.writing() as outs:
        rr = None if rerun_path is None else outs.path(rerun_path)
        folder = outs.folder(out_dir)
        write_error_report(report, folder, title=title, command=obj.command, rerun_path=rr,
                           provenance=obj.provenance([data.source]))  # fmt: skip
        if sweep is not None:
            from calibkit.render.sweep import write_sweep

            write_sweep(folder, sweep)
    return report


def _limits(
    max_rmse: str | None, max_mae: str | None, max_max: str | None
) -> dict[str, dict[str, float]]:
    out = {}
    for stat, spec, opt in (
        ("rmse", max_rmse, "--max-rmse-mm"),
        ("mae", max_mae, "--max-mae-mm"),
        ("max_abs", max_max, "--max-max-mm"),
    ):
        lim = parse_limits(spec, opt)
        if lim:
            out[stat] = lim
    return out


@click.command(
    epilog="""\b
Examples:
  calibkit report errors.csv -o reports/field_trial          # true_x..z, pred_x..z in mm
  calibkit report trial.csv -o reports/t --group-by occlusion,method --object-size-mm 75
  calibkit report t.csv -o r --truth-cols gt_x,gt_y,gt_z --pred-cols x,y,z --unit m
  calibkit report t.csv -o r --target-col target_id             # 5 trials per target
  calibkit report t.csv -o r --max-rmse-mm x=1,y=2,z=4          # exit 3 when a limit is exceeded
"""
)
@click.argument("table", type=click.Path(path_type=Path))
@_common_report_options
@click.option(
    "--unit",
    type=click.Choice(["mm", "m", "cm"]),
    default=None,
    help="Length unit of columns without one in their name  [default: mm].",
)
@click.option("--truth-cols", metavar="X,Y,Z", help="Truth columns (default true_x,true_y,true_z).")
@click.option(
    "--pred-cols", metavar="X,Y,Z", help="Prediction columns (default pred_x,pred_y,pred_z)."
)
@click.option("--group-by", metavar="COL,…", help="Group the statistics by these columns.")
@click.option(
    "--target-col", help="Column naming the target of repeated trials (accuracy vs repeatability)."
)
@click.pass_obj
def report(
    obj,
    table,
    out_dir,
    object_size_mm,
    rerun_path,
    title,
    max_rmse,
    max_mae,
    max_max,
    unit,
    truth_cols,
    pred_cols,
    group_by,
    target_col,
    force,
) -> None:
    """Error statistics and a report (Markdown, HTML, CSV, plots) of a table of true
    and predicted 3D points. Rows with empty or NaN cells are excluded and counted."""
    from calibkit.evaluate import read_error_table

    plan = _plan(obj, [table], out_dir, rerun_path, force)
    tc, pc = _split(truth_cols) or None, _split(pred_cols) or None
    data = read_error_table(table, unit=unit, truth_cols=tc, pred_cols=pc)
    by = _split(group_by)
    limits = _limits(max_rmse, max_mae, max_max)
    for note in data.notes:
        obj.info(f"calibkit: note: {note}")
    summary = _write(
        obj,
        plan,
        data,
        out_dir,
        by=by,
        target_col=target_col,
        object_size_mm=object_size_mm,
        limits=limits,
        title=title or f"Localisation errors: {table.name}",
        rerun_path=rerun_path,
    )
    from calibkit.render.text import error_report_lines

    obj.summary(error_report_lines(summary, by, out_dir))
    if not summary.passed:
        raise click.exceptions.Exit(3)


@click.command(
    epilog="""\b
Examples:
  calibkit synth scene --out data/scene --frames 24
  calibkit evaluate data/scene -o reports/scene                      # every estimator side by side
  calibkit evaluate data/scene --method sphere,weighted_centroid -o reports/s --detector color
  calibkit evaluate data/scene_eih --camera camera.yaml --handeye handeye.yaml -o reports/base
  calibkit evaluate data/scene --method sphere --max-rmse-mm 3d=10 -o reports/ci   # exit 3 on failure
"""
)
@click.argument("dataset", type=click.Path(path_type=Path))
@_common_report_options
@click.option(
    "--method",
    "methods",
    default="center,median,roi_median,weighted_centroid,sphere",
    show_default=True,
    help="Estimators to compare (comma-separated).",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera model to localise with (default: the dataset's camera.yaml).",
)
@click.option(
    "--handeye",
    "handeye_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Eye-in-hand result: compare in the base frame via the dataset's robot_poses.csv.",
)
@click.option(
    "--detector",
    type=click.Choice(["labels", "color"]),
    default="labels",
    show_default=True,
    help="Boxes from the dataset's YOLO labels, or the built-in colour detector on rgb/.",
)
@click.option(
    "--truth",
    type=Choice(["centre", "surface", "own"], aliases={"center": "centre"}),
    default="centre",
    show_default=True,
    help="Compare with the object centre, the visible surface point, or the truth each estimator claims.",
)
@click.option(
    "--radius-mm",
    "--object-radius-mm",
    "radius_mm",
    type=Real(min=0, min_open=True, max=1000),
    default=37.5,
    show_default=True,
    help="Object radius prior (sphere; holds within ±30 % of the true radius).",
)
@estimator_options
@box_filter_options
@click.option(
    "--sweep",
    metavar="NAME=START:STOP:STEP,…",
    help="Also run the one --method over a grid of its options (sigma_frac, kappa_mm, roi_shrink, "
    "radius_mm, min_valid_ratio; one or two): sweep.csv, a heat-map and the optimum in the report folder.",
)
@click.pass_obj
def evaluate(
    obj,
    dataset,
    out_dir,
    object_size_mm,
    rerun_path,
    title,
    max_rmse,
    max_mae,
    max_max,
    methods,
    camera_path,
    handeye_path,
    detector,
    truth,
    radius_mm,
    sigma_frac,
    kappa_mm,
    depth_reference,
    roi_shrink,
    min_confidence,
    min_area_px,
    max_depth_m,
    sweep,
    force,
) -> None:
    """Run detector + localisation (+ the frame chain) on a dataset with ground truth,
    several estimators side by side, and write the error report grouped by method and
    occlusion level; a dataset of repeated trials (synth scene --trials) also gets accuracy vs
    repeatability and mean |e| ± SE over targets. On a vibrating stream (synth scene --vibration: imu.csv, frames.csv)
    the points are also fused, and the report compares the stages (raw, window,
    IMU-weighted window, Kalman) per method in the base frame."""
    from calibkit.render.text import error_report_lines
    from calibkit.workflows import evaluate_from_files

    plan = _plan(obj, [dataset, camera_path, handeye_path], out_dir, rerun_path, force)
    with obj.progress(None, "evaluate") as bar:
        run = evaluate_from_files(
            dataset, _split(methods), camera=camera_path, handeye=handeye_path, detector=detector,
            truth=truth, radius_m=radius_mm / 1000, box_filter=box_filter(min_confidence, min_area_px, max_depth_m),
            estimator=estimator_params(sigma_frac, kappa_mm, depth_reference, roi_shrink), sweep=sweep,
            progress=bar,
        )  # fmt: skip
    summary = _write(
        obj, plan, run.data, out_dir, by=run.by, verdict_by=run.verdict_by, verdict_where=run.verdict_where,
        target_col=run.target_col, object_size_mm=object_size_mm, limits=_limits(max_rmse, max_mae, max_max),
        title=title or f"Localisation harness: {dataset.name}", rerun_path=rerun_path, sweep=run.sweep,
    )  # fmt: skip
    obj.summary(error_report_lines(summary, run.by, out_dir, cross=run.stream))
    if run.sweep is not None:
        best = ", ".join(f"{k} = {v:g}" for k, v in run.sweep.best.items())
        lines = [
            f"sweep of {run.sweep.method}: lowest 3D RMSE {run.sweep.best_rmse_mm:.2f} mm at {best} ({out_dir}/sweep.md)"
        ]
        lines += [
            f"  WARNING: {name} = {run.sweep.best[name]:g} is at the edge of the grid: the optimum may "
            "lie beyond it; widen the range"
            for name in run.sweep.on_edge()
        ]
        obj.summary(lines)
    if not summary.passed:
        raise click.exceptions.Exit(3)
