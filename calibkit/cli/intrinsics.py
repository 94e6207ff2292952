"""``calibkit intrinsics``, ``calibkit target`` and ``calibkit synth``."""

from __future__ import annotations

from pathlib import Path

import click

from calibkit.cli._options import Command, Real, force_option


@click.command(
    cls=Command,
    legacy_flags={
        "--corner-threshold": "--corner-threshold-sigma",
        "--view-threshold": "--view-threshold-ratio",
        "--max-edge-width": "--max-edge-width-px",
    },
    epilog="""\b
Examples:
  calibkit intrinsics --target targets/checkerboard_9x6_25mm.yaml --images shots/ -o camera.yaml
  calibkit intrinsics --target targets/charuco_12x9_30mm_22mm_5x5_100.yaml --images 'cal/*.png' \\
      -o camera.yaml --model rational --report reports/cam0
  calibkit intrinsics --target board.yaml --images shots/ -o camera.yaml --fix-k3 --zero-tangential
""",
)
@click.option(
    "--target",
    "target_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Target spec YAML (see targets/).",
)
@click.option("--images", required=True, help="Folder of images or a quoted glob pattern.")
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera file to write (.yaml ROS/calibkit, .json, .xml OpenCV).",
)
@click.option(
    "--model",
    type=click.Choice(["plumb_bob", "rational", "fisheye"]),
    default="plumb_bob",
    show_default=True,
    help="Distortion model.",
)
@click.option("--fix-k3", is_flag=True, help="Hold k3 at 0 (plumb_bob / rational).")
@click.option("--zero-tangential", is_flag=True, help="Hold p1 = p2 = 0.")
@click.option("--fix-aspect", is_flag=True, help="Estimate one focal length (fx = fy).")
@click.option(
    "--fix-principal-point", is_flag=True, help="Hold cx, cy at the closed-form estimate."
)
@click.option(
    "--corner-threshold-sigma",
    "corner_threshold",
    type=Real(min=0, min_open=True),
    default=5.0,
    show_default=True,
    help="Reject corners beyond this many σ̂ (never below 0.5 px).",
)
@click.option(
    "--view-threshold-ratio",
    "view_threshold",
    type=Real(min=1),
    default=3.0,
    show_default=True,
    help="Reject views whose RMS exceeds this many times the median view RMS.",
)
@click.option(
    "--no-view-weights",
    is_flag=True,
    help="Weight every corner alike (as OpenCV does) instead of by its view's own noise.",
)
@click.option(
    "--max-edge-width-px",
    "max_edge_width",
    type=Real(min=0, min_open=True),
    default=6.0,
    show_default=True,
    help="Reject images whose edge width (px, ≈2.5 σ of blur) exceeds this.",
)
@click.option(
    "--detector",
    type=click.Choice(["auto", "classic", "sb"]),
    default="auto",
    show_default=True,
    help="Checkerboards: auto = findChessboardCorners, then the sector detector "
    "(findChessboardCornersSB) where it fails or fits the lattice poorly, then a partial "
    "board; classic = findChessboardCorners only (what a plain OpenCV script finds, faster "
    "on images where the board is hard to find); sb = the sector detector only.",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write a report folder (Markdown, HTML, plots).",
)
@click.option(
    "--name",
    "camera_name",
    default="camera",
    show_default=True,
    help="camera_name written to the file.",
)
@click.option(
    "-j",
    "--jobs",
    type=click.IntRange(min=0),
    default=0,
    help="Detection threads (0 = one per core).",
)
@click.option(
    "--max-pixels",
    type=Real(min=0, min_open=True),
    default=25e6,
    show_default=True,
    help="Refuse images with more pixels than this (read from the file header; decoding a "
    "huge image takes minutes and gigabytes).",
)
@force_option
@click.pass_obj
def intrinsics(
    obj,
    target_path,
    images,
    out,
    model,
    fix_k3,
    zero_tangential,
    fix_aspect,
    fix_principal_point,
    corner_threshold,
    view_threshold,
    no_view_weights,
    max_edge_width,
    detector,
    report_dir,
    camera_name,
    jobs,
    max_pixels,
    force,
) -> None:
    """Calibrate a camera (Zhang) from images of a target.

    Detects the target in every image (in parallel), initialises in closed form,
    refines every intrinsic and board pose on the reprojection error with a robust
    loss, rejects outlier corners and views (listed in the output), weights each view
    by its own corner noise, and writes the camera with 1σ uncertainties, per-view
    errors, coverage and checks.
    """
    from calibkit.detect import DetectOptions
    from calibkit.intrinsics import CalibrationOptions
    from calibkit.render.files import write_camera_result
    from calibkit.render.text import intrinsics_lines
    from calibkit.workflows import calibrate_from_images, image_inputs

    plan = obj.outputs([target_path, *image_inputs(images)], force=force)
    plan.file(out, suffixes=(".yaml", ".yml", ".json", ".xml"), what="camera files")
    plan.folder(report_dir)
    opts = CalibrationOptions(
        model=model, fix_k3=fix_k3, zero_tangential=zero_tangential, fix_aspect=fix_aspect,
        fix_principal_point=fix_principal_point, corner_threshold_sigma=corner_threshold,
        view_threshold_ratio=view_threshold, view_weights=not no_view_weights,
    )  # fmt: skip
    detect = DetectOptions(
        max_edge_width_px=max_edge_width, max_pixels=max_pixels, detector=detector
    )
    with obj.progress(None, "detecting") as bar:
        run = calibrate_from_images(
            target_path, images, options=opts, detect_options=detect,
            camera_name=camera_name, jobs=jobs or None, progress=bar,
            say=obj.info if obj.verbose else None,
        )  # fmt: skip
    prov = obj.provenance([target_path, *run.images])
    with plan.writing() as outs:
        if report_dir is not None:
            from calibkit.render.intrinsics import write_intrinsics_report

            write_intrinsics_report(
                run.result,
                run.detection,
                outs.folder(report_dir),
                command=obj.command,
                provenance=prov,
            )
        write_camera_result(
            outs.path(out), run.result, detection=run.detection, target=run.target, provenance=prov
        )
    obj.summary(intrinsics_lines(run.result, run.detection, out=out, report_dir=report_dir))


@click.group(
    epilog="\b\nExamples:\n  calibkit target render targets/charuco_12x9_30mm_22mm_5x5_100.yaml -o board.pdf\n  calibkit target show targets/checkerboard_9x6_25mm.yaml"
)
def target() -> None:
    """Calibration targets: render printable boards, show a spec."""


@target.command(
    "render",
    epilog="\b\nExamples:\n  calibkit target render targets/checkerboard_9x6_25mm.yaml -o board.pdf\n  calibkit target render targets/aruco_marker_100mm_4x4_50_id0.yaml -o marker.png --dpi 600",
)
@click.argument("spec_path", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Output .png, .svg or .pdf.",
)
@click.option(
    "--dpi",
    type=click.IntRange(72, 2400),
    default=300,
    show_default=True,
    help="Resolution of PNG output (72 to 2400 dpi; PNG pages up to 150 million pixels).",
)
@click.pass_obj
def target_render(obj, spec_path: Path, out: Path, dpi: int) -> None:
    """Render SPEC at true scale, with a scale bar and the spec in the margin."""
    from calibkit.targets import load_target, paper_for, render_target

    obj.outputs([spec_path]).file(out, suffixes=(".png", ".svg", ".pdf"), what="printable targets")
    info = render_target(load_target(spec_path), out, dpi=dpi)
    pw, ph = info["page_size_mm"]
    obj.summary(
        [
            f"wrote {out}: page {pw:.1f} x {ph:.1f} mm, fits {paper_for(pw, ph)}; print at 100 % "
            "(no fit-to-page) and check the scale bar"
        ]
    )


@target.command(
    "show", epilog="\b\nExample:\n  calibkit target show targets/charuco_5x7_40mm_20mm_6x6_250.yaml"
)
@click.argument("spec_path", type=click.Path(dir_okay=False, path_type=Path))
def target_show(spec_path: Path) -> None:
    """Print a target spec with its derived sizes."""
    from calibkit.targets import load_target

    s = load_target(spec_path)
    for k, v in s.to_dict().items():
        click.echo(f"{k}: {v}")
    w, h = s.size_m()
    click.echo(f"pattern size: {w * 1000:.1f} x {h * 1000:.1f} mm, {s.n_points} points")


@click.command(
    "intrinsics",
    epilog="\b\nExamples:\n  calibkit synth intrinsics --out data/synth_cam\n  calibkit synth intrinsics --out data/hard --preset hard --target targets/charuco_12x9_30mm_22mm_5x5_100.yaml",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder to create (images/, truth.yaml, camera_true.yaml, target.yaml).",
)
@click.option(
    "--target",
    "target_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Target spec (default: the 9x6 25 mm checkerboard).",
)
@click.option(
    "--preset",
    type=click.Choice(["clean", "clutter", "photo", "hard", "fisheye"]),
    default="clean",
    show_default=True,
    help="clean: good views of a 720p camera; clutter: the same in a cluttered scene; "
    "photo: as a real camera delivers them (random defocus, motion blur, vignetting, "
    "signal-dependent noise, JPEG; with --camera at any size); "
    "hard: wide-angle lens, defocus, glare, partial boards, clutter; fisheye: an 800x503 "
    "Kannala-Brandt lens (~160°) with boards close, covering its periphery.",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera to render through (default: the preset's; e.g. the K and distortion a paper prints).",
)
@click.option(
    "--views",
    "n_views",
    type=click.IntRange(3, 500),
    help="Number of views (default from the preset).",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@force_option
@click.pass_obj
def synth_intrinsics(
    obj,
    out_dir: Path,
    target_path: Path | None,
    preset: str,
    camera_path: Path | None,
    n_views: int | None,
    seed: int,
    force: bool,
) -> None:
    """Render board images through a known camera and write the truth."""
    import dataclasses

    import numpy as np

    from calibkit.camera import load_camera
    from calibkit.io import atomic_dir
    from calibkit.synthetic import (
        DEFAULT_INTRINSICS_TARGET,
        INTRINSICS_PRESETS,
        make_intrinsics_dataset,
    )
    from calibkit.targets import load_target

    spec = load_target(target_path) if target_path else DEFAULT_INTRINSICS_TARGET
    p = INTRINSICS_PRESETS[preset]
    if camera_path is not None:
        p = dataclasses.replace(p, camera=load_camera(camera_path))
    with atomic_dir(out_dir, force=force, inputs=[target_path, camera_path]) as tmp:
        obj.info(f"rendering {preset} set")
        truth = make_intrinsics_dataset(
            tmp, spec, np.random.default_rng(seed), preset=p, n_views=n_views,
            provenance=obj.provenance([target_path, camera_path]),
        )  # fmt: skip
    obj.summary([f"wrote {len(truth['views'])} views to {out_dir} (truth in {out_dir}/truth.yaml)"])
