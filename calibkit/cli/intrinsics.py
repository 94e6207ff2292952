"""``calibkit intrinsics``, ``calibkit target`` and ``calibkit synth``."""

from __future__ import annotations

from pathlib import Path

import click

from calibkit.errors import DegenerateError, InputError


@click.command(
    epilog="""\b
Examples:
  calibkit intrinsics --target targets/checkerboard_9x6_25mm.yaml --images shots/ -o camera.yaml
  calibkit intrinsics --target targets/charuco_12x9_30mm_22mm_5x5_100.yaml --images 'cal/*.png' \\
      -o camera.yaml --model rational --report reports/cam0
  calibkit intrinsics --target board.yaml --images shots/ -o camera.yaml --fix-k3 --zero-tangential
"""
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
    "--corner-threshold",
    type=float,
    default=5.0,
    show_default=True,
    help="Reject corners beyond this many σ̂ (never below 0.5 px).",
)
@click.option(
    "--view-threshold",
    type=float,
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
    "--max-edge-width",
    type=float,
    default=6.0,
    show_default=True,
    help="Reject images whose edge width (px, ≈2.5 σ of blur) exceeds this.",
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
@click.option("-j", "--jobs", type=int, default=0, help="Detection threads (0 = one per core).")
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
    report_dir,
    camera_name,
    jobs,
) -> None:
    """Calibrate a camera (Zhang) from images of a target.

    Detects the target in every image (in parallel), initialises in closed form,
    refines every intrinsic and board pose on the reprojection error with a robust
    loss, rejects outlier corners and views (listed in the output), weights each view
    by its own corner noise, and writes the camera with 1σ uncertainties, per-view
    errors, coverage and checks.
    """
    import sys

    from calibkit.camera import save_camera
    from calibkit.detect import DetectOptions, detect_images, list_images
    from calibkit.intrinsics import CalibrationOptions, calibrate
    from calibkit.io import atomic_dir, provenance
    from calibkit.targets import load_target

    spec = load_target(target_path)
    files = list_images(images)
    if out.suffix.lower() not in (".yaml", ".yml", ".json", ".xml"):
        raise InputError(f"{out}: camera files end in .yaml, .yml, .json or .xml")
    bar = obj.progress(len(files), "detecting")
    det = detect_images(
        files,
        spec,
        options=DetectOptions(max_edge_width_px=max_edge_width),
        n_jobs=jobs or None,
        progress=bar.update,
    )
    bar.close()
    mismatch = [f for f in det.failures if "inner corners, the spec says" in f.reason]
    if mismatch and not any(not v.local_ids for v in det.views):
        f = mismatch[0]
        raise InputError(
            f"{target_path}: wrong board size: in image {f.name} {f.reason}; fix inner_corners (inner corners, not squares)"
        )
    if not det.views:
        reasons = "; ".join(f"{f.name}: {f.reason}" for f in det.failures[:3])
        hint = ""
        if spec.type == "checkerboard" and all("not found" in f.reason for f in det.failures):
            hint = f" — check inner_corners {list(spec.inner_corners or ())} in {target_path} (inner corners, not squares)"
        raise DegenerateError(
            f"target not found in any of the {len(files)} images ({reasons}{'; …' if len(det.failures) > 3 else ''}){hint}"
        )
    opts = CalibrationOptions(
        model=model,
        fix_k3=fix_k3,
        zero_tangential=zero_tangential,
        fix_aspect=fix_aspect,
        fix_principal_point=fix_principal_point,
        corner_threshold_sigma=corner_threshold,
        view_threshold_ratio=view_threshold,
        view_weights=not no_view_weights,
    )
    size = det.image_size
    assert size is not None  # there are views
    try:
        res = calibrate(
            det.views,
            size,
            options=opts,
            camera_name=camera_name,
            progress=obj.info if obj.verbose else None,
        )
    except DegenerateError as exc:
        n_fail = len(det.failures)
        why = ""
        if det.failures:
            # The commonest reason, with an example: enough to know what to fix.
            by_reason: dict[str, list[str]] = {}
            for f in det.failures:
                by_reason.setdefault(f.reason, []).append(f.name)
            reason, names = max(by_reason.items(), key=lambda kv: len(kv[1]))
            why = (
                f" — {names[0]}: {reason}"
                if len(names) == 1
                else f" — {len(names)} of them, first {names[0]}: {reason}"
            )
        raise DegenerateError(
            f"{exc} ({len(det.views)} of {len(files)} images usable, {n_fail} failed detection){why}"
        ) from None
    extra = {
        **res.to_dict(),
        "detection_failures": [{"image": f.name, "reason": f.reason} for f in det.failures],
        "target": spec.to_dict(),
        **provenance([target_path]),
    }
    if report_dir is not None:
        from calibkit.report import intrinsics_report

        with atomic_dir(report_dir) as tmp:
            intrinsics_report(res, det, tmp, command=" ".join(sys.argv))
    save_camera(out, res.camera, extra=extra)
    cam = res.camera
    s = res.std
    click.echo(
        f"camera {cam.width}x{cam.height}, model {cam.model}: {len(res.per_view)} views, {res.n_points} corners"
    )
    click.echo(f"  fx = {cam.fx:.3f} ± {s['fx']:.3f} px   fy = {cam.fy:.3f} ± {s['fy']:.3f} px")
    click.echo(
        f"  cx = {cam.cx:.3f} ± {s['cx']:.3f} px   cy = {cam.cy:.3f} ± {s['cy']:.3f} px   (1σ)"
    )
    names = res.param_names[4:]
    click.echo(
        "  distortion: "
        + ", ".join(f"{n}={v:.5g}±{s[n]:.2g}" for n, v in zip(names, cam.dist, strict=True))
    )
    click.echo(f"  reprojection RMS {res.rms_px:.4f} px; corner noise {res.sigma_px:.4f} px")
    if res.cross_validation:
        cv = res.cross_validation
        click.echo(
            f"  cross-validation: fx spread {cv['fx_std_px']:.3f} px over {cv['folds']} folds, held-out RMS {cv['heldout_rms_px']:.4f} px"
        )
    for f in det.failures:
        click.echo(f"  image {f.name}: not used: {f.reason}")
    for v in res.rejected_views:
        click.echo(f"  view {v['name']}: rejected: {v['reason']}")
    if res.rejected_corners:
        click.echo(f"  {len(res.rejected_corners)} outlier corners rejected")
    for w in res.warnings:
        click.echo(f"  WARNING: {w}")
    click.echo(f"wrote {out}" + (f" and report {report_dir}/report.html" if report_dir else ""))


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
@click.option("--dpi", type=int, default=300, show_default=True, help="Resolution of PNG output.")
@click.pass_obj
def target_render(obj, spec_path: Path, out: Path, dpi: int) -> None:
    """Render SPEC at true scale, with a scale bar and the spec in the margin."""
    from calibkit.targets import load_target, render_target

    info = render_target(load_target(spec_path), out, dpi=dpi)
    pw, ph = info["page_size_mm"]
    click.echo(f"wrote {out}: page {pw:.1f} x {ph:.1f} mm; print at 100 % and check the scale bar")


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
    type=click.Choice(["clean", "clutter", "hard"]),
    default="clean",
    show_default=True,
    help="clean: good views of a 720p camera; clutter: the same in a cluttered scene; "
    "hard: wide-angle lens, defocus, glare, partial boards, clutter.",
)
@click.option(
    "--views",
    "n_views",
    type=click.IntRange(3, 500),
    help="Number of views (default from the preset).",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.pass_obj
def synth_intrinsics(
    obj, out_dir: Path, target_path: Path | None, preset: str, n_views: int | None, seed: int
) -> None:
    """Render board images through a known camera and write the truth."""
    import numpy as np

    from calibkit.io import atomic_dir
    from calibkit.synthetic import make_intrinsics_dataset
    from calibkit.targets import TargetSpec, load_target

    spec = (
        load_target(target_path)
        if target_path
        else TargetSpec(
            type="checkerboard",
            name="checkerboard_9x6_25mm",
            inner_corners=(9, 6),
            square_size_m=0.025,
        )
    )
    obj.info(f"rendering {preset} set")
    with atomic_dir(out_dir) as tmp:
        truth = make_intrinsics_dataset(
            tmp, spec, np.random.default_rng(seed), preset=preset, n_views=n_views
        )
    click.echo(f"wrote {len(truth['views'])} views to {out_dir} (truth in {out_dir}/truth.yaml)")
