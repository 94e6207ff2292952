"""Reports: renderings of result objects as Markdown, self-contained HTML and PNG plots.

A report folder holds ``report.md``, ``report.html`` (images embedded, opens
offline), the PNG plots the Markdown links to, and machine-readable tables.
Plots use matplotlib's Agg backend (headless); every axis label carries its unit.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Report", "handeye_report", "intrinsics_report"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass
class Report:
    """A report under construction: a title, sections of Markdown and figures."""

    title: str
    blocks: list[tuple[str, Any]] = field(
        default_factory=list
    )  # ("md", text) | ("img", (file, caption))

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("md", f"{'#' * level} {text}\n"))

    def text(self, md: str) -> None:
        self.blocks.append(("md", md.rstrip() + "\n"))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        def cell(v: Any) -> str:
            if isinstance(v, float):
                return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.6g}"
            return str(v).replace("|", "\\|")

        lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
        lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
        self.blocks.append(("md", "\n".join(lines) + "\n"))

    def figure(self, file: str, caption: str) -> None:
        self.blocks.append(("img", (file, caption)))

    def markdown(self) -> str:
        out = [f"# {self.title}\n"]
        for kind, v in self.blocks:
            out.append(v if kind == "md" else f"![{v[1]}]({v[0]})\n\n*{v[1]}*\n")
        return "\n".join(out)

    def html(self, folder: Path) -> str:
        """Self-contained HTML: the Markdown subset used here, images inlined as data URIs."""
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for kind, v in self.blocks:
            if kind == "img":
                data = base64.b64encode((folder / v[0]).read_bytes()).decode()
                body.append(
                    f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(v[1])}"><figcaption>{html.escape(v[1])}</figcaption></figure>'
                )
            else:
                body.append(_md_to_html(v))
        css = (
            "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
            "th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}img{max-width:100%}"
            "figure{margin:1.5em 0}figcaption{color:#555;font-size:90%}code{background:#f5f5f5;padding:0 3px}"
            ".warn{color:#a40}"
        )
        return f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{html.escape(self.title)}</title><style>{css}</style></head><body>{"".join(body)}</body></html>\n'

    def write(self, folder: Path) -> None:
        from calibkit.io import atomic_write

        with atomic_write(folder / "report.md") as fh:
            fh.write(self.markdown())
        with atomic_write(folder / "report.html") as fh:
            fh.write(self.html(folder))


def _inline(s: str) -> str:
    s = html.escape(s)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)
    return s


def _md_to_html(md: str) -> str:
    out: list[str] = []
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#"):
            level = len(ln) - len(ln.lstrip("#"))
            out.append(f"<h{level}>{_inline(ln[level:].strip())}</h{level}>")
        elif ln.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(
                    [
                        c.strip().replace("\\|", "|")
                        for c in lines[i].strip().strip("|").split(" | ")
                    ]
                )
                i += 1
            head, body = rows[0], rows[2:]
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>")
            out += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body]
            out.append("</table>")
            continue
        elif ln.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(f"<li>{_inline(lines[i][2:])}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
            continue
        elif ln.strip():
            out.append(f"<p>{_inline(ln)}</p>")
        i += 1
    return "\n".join(out)


# --------------------------------------------------------------------------- intrinsics


def intrinsics_report(result: Any, detection: Any, folder: Path, *, command: str = "") -> None:
    """Write the intrinsics report into ``folder`` (which must exist).

    Files: ``report.md``, ``report.html``, ``per_view_error.png``,
    ``residuals.png``, ``coverage.png``, ``uncertainty.png``,
    ``undistorted_sample.png``, ``per_view.csv``.
    """
    import csv

    import cv2

    from calibkit.io import atomic_path, atomic_write

    plt = _plt()
    cam = result.camera
    w, h = cam.size
    rep = Report("calibkit intrinsics report")
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Camera")
    rows = [
        (n, float(result.params[i]), result.std[n], "px" if i < 4 else "")
        for i, n in enumerate(result.param_names)
    ]
    rep.table(["parameter", "value", "1σ", "unit"], rows)
    rep.text(
        f"Model `{cam.model}`, image {w} x {h} px. Reprojection RMS **{result.rms_px:.4f} px** over {result.n_points} corners "
        f"in {len(result.per_view)} views; corner noise σ̂ = {result.sigma_px:.4f} px per coordinate."
    )
    cv = result.cross_validation
    if cv:
        rep.text(
            f"{cv['folds']}-fold cross-validation: fx spread (std) {cv['fx_std_px']:.3f} px, fy {cv['fy_std_px']:.3f} px; "
            f"held-out reprojection RMS {cv['heldout_rms_px']:.4f} px."
        )
    mc = result.model_check
    if mc:
        rep.text(
            f"Model check ({mc['compared']}): RMS {mc['rms_px']:.4f} → {mc['alternative_rms_px']:.4f} px; verdict: **{mc['verdict']}**."
        )
    pu = result.projection_uncertainty
    if pu:
        rep.text(
            f"Projection uncertainty (1σ, point at {pu['distance_m']:.2f} m, camera frame fixed): centre {pu['centre_px']:.3f} px, "
            f"image corners {pu['corners_px']:.3f} px, worst {pu['max_px']:.3f} px."
        )
    rep.heading("Warnings")
    rep.text("\n".join(f"- {x}" for x in result.warnings) if result.warnings else "None.")
    rep.heading("Views")
    rep.table(
        ["view", "RMS px", "points", "method", "tilt deg"],
        [
            (
                v["name"],
                v["rms_px"],
                v["n_points"],
                v["method"],
                result.tilts_deg.get(v["name"], float("nan")),
            )
            for v in result.per_view
        ],
    )
    rejected = [(f.name, f.reason) for f in detection.failures] + [
        (v["name"], v["reason"]) for v in result.rejected_views
    ]
    rep.heading("Rejected images and views")
    rep.table(["image", "reason"], rejected) if rejected else rep.text("None.")
    rep.text(f"{len(result.rejected_corners)} single corners rejected as outliers.")

    # per-view error bars
    fig, ax = plt.subplots(figsize=(max(6, 0.35 * len(result.per_view) + 2), 3.6), dpi=110)
    names = [v["name"] for v in result.per_view]
    vals = [v["rms_px"] for v in result.per_view]
    ax.bar(range(len(vals)), vals, color="#4a7ab5")
    ax.axhline(result.rms_px, color="k", ls="--", lw=1, label=f"overall {result.rms_px:.3f} px")
    ax.set_xticks(range(len(vals)), names, rotation=70, fontsize=7)
    ax.set_ylabel("reprojection RMS [px]")
    ax.set_title("Per-view reprojection error")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, folder / "per_view_error.png", atomic_path)
    rep.figure("per_view_error.png", "Per-view reprojection RMS (px)")

    # residual arrows
    res = result.residuals
    pts, e = res["image_points"], res["residual_px"]
    scale = 0.1 * min(w, h) / max(float(np.percentile(np.linalg.norm(e, axis=1), 99)), 1e-6)
    fig, ax = plt.subplots(figsize=(8, 8 * h / w + 0.6), dpi=110)
    ax.quiver(
        pts[:, 0],
        pts[:, 1],
        e[:, 0],
        e[:, 1],
        np.linalg.norm(e, axis=1),
        angles="xy",
        scale_units="xy",
        scale=1 / scale,
        cmap="viridis",
        width=0.002,
    )
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"Reprojection residuals (arrows x{scale:.0f})")
    fig.tight_layout()
    _save(fig, folder / "residuals.png", atomic_path)
    rep.figure(
        "residuals.png",
        "Residual of every corner, magnified; systematic swirls mean a wrong distortion model",
    )

    # coverage
    counts = np.array(result.coverage["counts"])
    fig, ax = plt.subplots(figsize=(7, 7 * h / w + 0.8), dpi=110)
    im = ax.imshow(counts, extent=(0, w, h, 0), cmap="magma", interpolation="nearest")
    for (r, c), n in np.ndenumerate(counts):
        gx, gy = result.coverage["grid_cols_rows"]
        ax.text(
            (c + 0.5) * w / gx,
            (r + 0.5) * h / gy,
            str(n),
            ha="center",
            va="center",
            color="w" if n < counts.max() / 2 else "k",
            fontsize=7,
        )
    fig.colorbar(im, ax=ax, label="corners per cell")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"Coverage: {100 * result.coverage['empty_fraction']:.0f} % of cells empty")
    fig.tight_layout()
    _save(fig, folder / "coverage.png", atomic_path)
    rep.figure("coverage.png", "Where the corners fell in the image (inliers)")

    if pu:
        grid = pu["grid_px"]
        fig, ax = plt.subplots(figsize=(7, 7 * h / w + 0.8), dpi=110)
        im = ax.imshow(grid, extent=(0, w, h, 0), cmap="viridis", interpolation="bilinear")
        fig.colorbar(im, ax=ax, label="1σ projection uncertainty [px]")
        ax.set_xlabel("u [px]")
        ax.set_ylabel("v [px]")
        ax.set_title(f"Projection uncertainty at {pu['distance_m']:.2f} m")
        fig.tight_layout()
        _save(fig, folder / "uncertainty.png", atomic_path)
        rep.figure("uncertainty.png", "1σ projection uncertainty from the intrinsics covariance")

    sample = next((v for v in detection.views if v.path), None)
    if sample is not None:
        img = cv2.imread(sample.path, cv2.IMREAD_GRAYSCALE)
        if img is not None and img.shape == (h, w):
            und = cam.undistort_image(img)
            both = np.hstack([img, np.full((h, 8), 255, np.uint8), und])
            scale_img = min(1.0, 1600 / both.shape[1])
            both = cv2.resize(both, None, fx=scale_img, fy=scale_img, interpolation=cv2.INTER_AREA)
            with atomic_path(folder / "undistorted_sample.png") as tmp:
                cv2.imwrite(str(tmp), both)
            rep.figure(
                "undistorted_sample.png",
                f"{sample.name}: as captured (left) and undistorted (right); straight edges must look straight",
            )

    with atomic_write(folder / "per_view.csv", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["view", "rms_px", "n_points", "method", "tilt_deg"])
        for v in result.per_view:
            wr.writerow(
                [
                    v["name"],
                    f"{v['rms_px']:.6f}",
                    v["n_points"],
                    v["method"],
                    f"{result.tilts_deg.get(v['name'], float('nan')):.3f}",
                ]
            )
    rep.write(folder)


def _save(fig: Any, path: Path, atomic_path: Any) -> None:
    plt = _plt()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


# --------------------------------------------------------------------------- hand-eye


def handeye_report(result: Any, folder: Path, *, command: str = "") -> None:
    """Write the hand-eye report: ``report.md``, ``report.html``, ``residuals.png``,
    ``verification.png`` and ``stations.csv``."""
    import csv

    from calibkit.geometry import euler_from_matrix
    from calibkit.io import atomic_path, atomic_write

    plt = _plt()
    xn, zn = result.names
    rep = Report(f"calibkit hand-eye report ({result.setup})")
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Result")
    rows = []
    for name, T in ((xn, result.X), (zn, result.Z)):
        ypr = euler_from_matrix(T[:3, :3], "ZYX", degrees=True)
        rows.append((name, *(float(v) for v in 1000 * T[:3, 3]), *(float(v) for v in ypr)))
    rep.table(["transform", "x mm", "y mm", "z mm", "yaw deg", "pitch deg", "roll deg"], rows)
    if result.std_translation_mm:
        rep.text(
            f"1σ of {xn}: translation {', '.join(f'{v:.3f}' for v in result.std_translation_mm)} mm, "
            f"rotation {', '.join(f'{v:.4f}' for v in result.std_rotation_deg)} deg (method `{result.method}`)."
        )
    if result.noise:
        rep.text(
            "Noise estimated from the residuals: "
            + ", ".join(f"{k} = {v:.4g}" for k, v in result.noise.items())
            + "."
        )
    rep.text(
        f"Residual RMS over {len(result.residuals)} stations: {result.rms_translation_mm:.3f} mm, {result.rms_rotation_deg:.4f} deg."
    )
    v = result.verification
    if v:
        rep.text(
            f"Leave-one-out (board pose predicted through the chain): median {v['position_mm']['median']:.3f} mm / "
            f"{v['rotation_deg']['median']:.4f} deg, max {v['position_mm']['max']:.3f} mm / {v['rotation_deg']['max']:.4f} deg."
        )
    rep.heading("Warnings")
    rep.text("\n".join(f"- {w}" for w in result.warnings) if result.warnings else "None.")
    rep.heading("Excluded stations")
    if result.excluded:
        rep.table(
            ["station", "reason", "angle mismatch deg", "pitch mismatch mm"],
            [
                (
                    e["id"],
                    e["reason"],
                    e["median_angle_mismatch_deg"],
                    e["median_pitch_mismatch_mm"],
                )
                for e in result.excluded
            ],
        )
    else:
        rep.text("None.")
    ids = [r["id"] for r in result.residuals]
    fig, axes = plt.subplots(2, 1, figsize=(max(6, 0.35 * len(ids) + 2), 5), dpi=110, sharex=True)
    axes[0].bar(range(len(ids)), [r["translation_mm"] for r in result.residuals], color="#4a7ab5")
    axes[0].set_ylabel("translation [mm]")
    axes[1].bar(range(len(ids)), [r["rotation_deg"] for r in result.residuals], color="#b5764a")
    axes[1].set_ylabel("rotation [deg]")
    axes[1].set_xticks(range(len(ids)), ids, rotation=70, fontsize=7)
    axes[0].set_title(f"Per-station residual of {zn} (chain vs fixed transform)")
    fig.tight_layout()
    _save(fig, folder / "residuals.png", atomic_path)
    rep.figure(
        "residuals.png",
        "Per-station residuals; a station far above the others has a wrong pose or detection",
    )
    if v:
        vs = v["stations"]
        fig, ax = plt.subplots(figsize=(max(6, 0.35 * len(vs) + 2), 3.5), dpi=110)
        ax.bar(range(len(vs)), [s["position_mm"] for s in vs], color="#5a9a5a")
        ax.set_xticks(range(len(vs)), [s["id"] for s in vs], rotation=70, fontsize=7)
        ax.set_ylabel("held-out board position error [mm]")
        ax.set_title("Leave-one-out verification")
        fig.tight_layout()
        _save(fig, folder / "verification.png", atomic_path)
        rep.figure("verification.png", "Each station predicted from all the others")
    with atomic_write(folder / "stations.csv", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["station", "residual_translation_mm", "residual_rotation_deg"])
        for r in result.residuals:
            wr.writerow([r["id"], f"{r['translation_mm']:.6f}", f"{r['rotation_deg']:.6f}"])
    rep.write(folder)
