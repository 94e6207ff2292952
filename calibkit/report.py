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

    def table(
        self, header: Sequence[str], rows: Sequence[Sequence[Any]], *, decimals: int | None = None
    ) -> None:
        """A Markdown table; floats with 4 significant digits, or ``decimals`` fixed."""

        def cell(v: Any) -> str:
            if isinstance(v, float):
                if decimals is not None:
                    return f"{v:.{decimals}f}"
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
        ["view", "RMS px", "noise σ px/coord (weight 1/σ²)", "points", "method", "tilt deg"],
        [
            (
                v["name"],
                v["rms_px"],
                v.get("sigma_px", float("nan")),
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
        wr.writerow(["view", "rms_px", "sigma_px", "n_points", "method", "tilt_deg"])
        for v in result.per_view:
            wr.writerow(
                [
                    v["name"],
                    f"{v['rms_px']:.6f}",
                    f"{v.get('sigma_px', float('nan')):.6f}",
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


# --------------------------------------------------------------------------- localisation errors

#: Most points drawn in one scatter plot; larger tables are sampled (stated in the caption).
MAX_PLOT_POINTS = 5000
_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


def _mm_columns(table: Any) -> Any:
    """Metrics table in metres → the report's millimetre columns (names carry the unit)."""
    out = table.copy()
    for c in list(out.columns):
        if c in ("rmse", "mae", "bias", "std", "sem", "max_abs", "median", "p95_abs") or c.endswith(
            ("_ci_lo", "_ci_hi")
        ):
            out[c] = out[c] * 1000.0
            out = out.rename(columns={c: f"{c}_mm"})
    return out


def _parse_limits_mm(limits: dict[str, dict[str, float]] | None) -> dict[str, dict[str, float]]:
    return {s: {a: v / 1000.0 for a, v in per.items()} for s, per in (limits or {}).items()}


def _sample(n: int, rng: np.random.Generator) -> np.ndarray:
    return (
        np.sort(rng.choice(n, MAX_PLOT_POINTS, replace=False))
        if n > MAX_PLOT_POINTS
        else np.arange(n)
    )


def _json_safe(obj: Any) -> Any:
    """NaN / inf → null (JSON has no NaN); other non-JSON scalars → str."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if obj is None or isinstance(obj, (str, int, bool)):
        return obj
    return str(obj)


def _groups_of(df: Any, col: str | None) -> list[tuple[str, np.ndarray]]:
    if col is None:
        return [("all", np.arange(len(df)))]
    return [
        (str(k), np.asarray(v))
        for k, v in df.groupby(col, sort=True, observed=True).indices.items()
    ]


def error_report(
    data: Any,
    folder: Path,
    *,
    by: Sequence[str] = (),
    object_size_mm: float | None = None,
    limits_mm: dict[str, dict[str, float]] | None = None,
    target_col: str | None = None,
    title: str = "calibkit localisation error report",
    command: str = "",
    rerun_path: Path | None = None,
    verdict_by: Sequence[str] | None = None,
    verdict_where: dict[str, str] | None = None,
    n_boot: int = 1000,
    seed: int = 0,
) -> dict[str, Any]:
    """Write the error report of an :class:`calibkit.evaluate.ErrorData` into ``folder``.

    Files: ``errors.csv`` (per sample, mm), ``metrics.csv`` (one row per group × axis,
    every statistic, units in the column names), ``metrics.json``, ``report.md``,
    ``report.html``, ``pred_vs_truth.png``, ``error_boxplot.png``,
    ``error_vs_distance.png``, ``scatter_3d.png``; with ``target_col`` also
    ``per_target.csv`` and ``repeatability.csv``; ``rerun_path`` adds a ``.rrd``.

    ``limits_mm`` = ``{"rmse": {"x": 1.0, …}, "mae": {…}}`` gives the verdict: every group
    of ``verdict_by`` (default: all of ``by``; ``[]``: the overall rows) must be at or
    below its limit; ``verdict_where`` keeps only the groups with those values (e.g. the
    final ``stage``). Returns a summary: the metrics table (mm), the checks and ``passed``.
    """
    import json

    from calibkit.evaluate import PRED, TRUTH
    from calibkit.io import atomic_path, atomic_write, to_builtin
    from calibkit.metrics import check_thresholds, grouped_rows, metrics_table, repeatability_table

    df = data.df
    missing = [c for c in [*by, *([target_col] if target_col else [])] if c not in df.columns]
    if missing:
        from calibkit.errors import InputError

        raise InputError(
            f"{data.source}: no column {', '.join(missing)} to group by; found: {', '.join(map(str, df.columns))}"
        )
    size_m = object_size_mm / 1000.0 if object_size_mm else None
    table_m, settings = metrics_table(
        df, by=by, truth_cols=TRUTH, pred_cols=PRED, object_size=size_m, n_boot=n_boot, seed=seed
    )
    checks = check_thresholds(
        table_m,
        _parse_limits_mm(limits_mm),
        by=list(by) if verdict_by is None else list(verdict_by),
        group_cols=by,
    )
    if verdict_where:
        checks = [
            c
            for c in checks
            if all(f"{k}={v}" in c.group.split(", ") for k, v in verdict_where.items())
        ]
    passed = all(c.passed for c in checks)
    table = _mm_columns(table_m)

    # ---- per-sample table (mm)
    T = df[list(TRUTH)].to_numpy() * 1000.0
    P = df[list(PRED)].to_numpy() * 1000.0
    E = P - T
    e3 = np.linalg.norm(E, axis=1)
    samples = df.drop(columns=list(TRUTH + PRED)).copy()
    for j, a in enumerate("xyz"):
        samples[f"true_{a}_mm"] = T[:, j]
    for j, a in enumerate("xyz"):
        samples[f"pred_{a}_mm"] = P[:, j]
    for j, a in enumerate("xyz"):
        samples[f"err_{a}_mm"] = E[:, j]
    samples["err_3d_mm"] = e3
    with atomic_path(
        folder / "errors.csv"
    ) as tmp:  # 0.1 µm; round() is 8x faster than float_format
        samples.round(4).to_csv(tmp, index=False)
    with atomic_path(folder / "metrics.csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")

    rep = Report(title)
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Summary")
    lines = [
        f"- {data.n} samples from `{data.source}`"
        + (f", points in the **{data.frame}** frame" if data.frame else ""),
        "- errors are prediction − truth, in mm; 3D is the Euclidean error",
        f"- 95 % intervals: percentile bootstrap, {settings['bootstrap_resamples']} resamples (seed {seed})",
    ]
    if object_size_mm:
        lines.append(f"- relative errors normalised by an object size of {object_size_mm:g} mm")
    lines += [f"- {n}" for n in data.notes]
    rep.text("\n".join(lines))
    if checks:
        rep.heading("Verdict: " + ("PASS" if passed else "FAIL"))
        rep.table(
            ["group", "axis", "statistic", "value mm", "limit mm", "result"],
            [
                (
                    c.group,
                    c.axis,
                    c.statistic,
                    1000 * c.value,
                    1000 * c.limit,
                    "pass" if c.passed else "**FAIL**",
                )
                for c in checks
            ],
            decimals=3,
        )

    def overview(sub: Any, label_cols: Sequence[str]) -> None:
        rows = []
        for key, g in sub.groupby(list(label_cols), sort=False) if label_cols else [("all", sub)]:
            key = key if isinstance(key, tuple) else (key,)
            r = {a: g[g["axis"] == a].iloc[0] for a in ("x", "y", "z", "3d")}
            rows.append(
                (
                    *key,
                    int(r["x"]["n"]),
                    *(float(r[a]["rmse_mm"]) for a in ("x", "y", "z", "3d")),
                    *(float(r[a]["mae_mm"]) for a in ("x", "y", "z")),
                    *(float(r[a]["bias_mm"]) for a in ("x", "y", "z")),
                    float(r["3d"]["max_abs_mm"]),
                    f"{r['3d']['rmse_ci_lo_mm']:.2f}–{r['3d']['rmse_ci_hi_mm']:.2f}",
                )
            )
        rep.table(
            [
                *(label_cols or ["group"]),
                "n",
                "RMSE x",
                "RMSE y",
                "RMSE z",
                "RMSE 3D",
                "MAE x",
                "MAE y",
                "MAE z",
                "bias x",
                "bias y",
                "bias z",
                "max 3D",
                "RMSE 3D 95 % CI",
            ],
            rows,
            decimals=2,
        )

    rep.heading("Errors (mm)")
    if not by:
        overview(table, [])
    else:
        for col in by:
            sub = grouped_rows(table, [col], by)
            rep.text(f"By **{col}**:")
            overview(sub, [col])
        if len(by) >= 2:
            a, b = by[0], by[1]
            fine = grouped_rows(table, [a, b], by)
            fine = fine[fine["axis"] == "3d"]
            if len(by) == 2 and len(fine):
                rows_a = list(dict.fromkeys(fine[a].tolist()))
                cols_b = list(dict.fromkeys(grouped_rows(table, [b], by)[b].tolist()))
                cell = {(r[a], r[b]): float(r["rmse_mm"]) for _, r in fine.iterrows()}
                rep.text(f"3D RMSE (mm), **{a}** × **{b}**:")
                rep.table(
                    [a, *map(str, cols_b)],
                    [(i, *(cell.get((i, j), "–") for j in cols_b)) for i in rows_a],
                    decimals=2,
                )
        overall = grouped_rows(table, [], by)
        rep.text("All samples together:")
        overview(overall, [])
    if object_size_mm:
        ov = grouped_rows(table, [], by)
        rep.text(
            "Relative to the object size: "
            + ", ".join(f"{r['axis']} RMSE {r['rel_rmse_pct']:.2f} %" for _, r in ov.iterrows())
        )
    rep.text(
        "Every statistic (n, RMSE, MAE, bias, std (n−1), SEM, max, median, P95, intervals) per group and axis: `metrics.csv`, `metrics.json`; every sample: `errors.csv`."
    )
    for name, extra in data.extra_tables.items():
        rep.heading(f"{name.capitalize()} counts")
        rep.table(list(map(str, extra.columns)), [tuple(r) for r in extra.itertuples(index=False)])

    rep_summary = None
    if target_col:
        per, rsum = repeatability_table(
            df, target_col=target_col, by=by[:1], truth_cols=TRUTH, pred_cols=PRED
        )
        for c in per.columns:
            if c.startswith(("mean_err_", "trial_std_")):
                per[c] = per[c] * 1000.0
                per = per.rename(columns={c: f"{c}_mm"})
        for c in ("acc_rmse", "acc_mae", "acc_bias", "repeat_std"):
            rsum[c] = rsum[c] * 1000.0
            rsum = rsum.rename(columns={c: f"{c}_mm"})
        with atomic_path(folder / "per_target.csv") as tmp:
            per.to_csv(tmp, index=False, float_format="%.4f")
        with atomic_path(folder / "repeatability.csv") as tmp:
            rsum.to_csv(tmp, index=False, float_format="%.6g")
        rep.heading("Repeated trials")
        rep.text(
            f"Trials grouped by `{target_col}`. *Accuracy* is computed from the per-target mean error "
            "(one sample per target, trials averaged); *repeatability* is the pooled trial-to-trial "
            "standard deviation within targets (n − 1). Per target: `per_target.csv`."
        )
        rep.table(
            [
                *by[:1],
                "axis",
                "targets",
                "trials",
                "accuracy RMSE mm",
                "accuracy MAE mm",
                "bias mm",
                "repeatability σ mm",
            ],
            [
                (
                    *(r[c] for c in by[:1]),
                    r["axis"],
                    int(r["n_targets"]),
                    int(r["trials"]),
                    float(r["acc_rmse_mm"]),
                    float(r["acc_mae_mm"]),
                    float(r["acc_bias_mm"]),
                    float(r["repeat_std_mm"]),
                )
                for _, r in rsum.iterrows()
            ],
            decimals=3,
        )
        rep_summary = rsum

    # ---- plots
    plt = _plt()
    rng = np.random.default_rng(seed)
    idx = _sample(len(df), rng)
    shown = "" if len(idx) == len(df) else f" ({len(idx):,} of {len(df):,} samples shown)"
    hue = by[0] if by else None
    groups = _groups_of(df, hue)
    shown_mask = np.zeros(len(df), bool)
    shown_mask[idx] = True

    def pick(ix: np.ndarray) -> np.ndarray:
        """The plotted (sampled) rows of a group."""
        return ix[shown_mask[ix]]

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4), dpi=110)
    for j, (ax, a) in enumerate(zip(axes, "xyz", strict=True)):
        lo, hi = float(min(T[:, j].min(), P[:, j].min())), float(max(T[:, j].max(), P[:, j].max()))
        pad = 0.05 * (hi - lo + 1e-9)
        for k, (name, ix) in enumerate(groups[:8]):
            c = _COLOURS[k % len(_COLOURS)]
            s = pick(ix)
            ax.scatter(T[s, j], P[s, j], s=9, alpha=0.6, color=c, lw=0)
            if len(ix) >= 2 and np.ptp(T[ix, j]) > 0:
                slope, icpt = np.polyfit(T[ix, j], P[ix, j], 1)
                res = P[ix, j] - (slope * T[ix, j] + icpt)
                r2 = 1 - np.sum(res**2) / max(np.sum((P[ix, j] - P[ix, j].mean()) ** 2), 1e-30)
                xs = np.array([lo - pad, hi + pad])
                lbl = f"{name + ': ' if hue else ''}slope {slope:.4f}, icpt {icpt:+.2f} mm, R² {r2:.4f}"
                ax.plot(xs, slope * xs + icpt, color=c, lw=1.2, label=lbl)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.8, label="identity")
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_aspect("equal")
        ax.set_xlabel(f"true {a} [mm]")
        ax.set_ylabel(f"predicted {a} [mm]")
        ax.set_title(f"{a}: predicted vs true")
        ax.legend(fontsize=6.5, loc="upper left")
    fig.tight_layout()
    _save(fig, folder / "pred_vs_truth.png", atomic_path)
    rep.heading("Plots")
    rep.figure(
        "pred_vs_truth.png",
        f"Predicted vs true position per axis with the identity line and a least-squares line (slope, intercept, R²) per {hue or 'table'}{shown}",
    )

    # box plots: hue = by[0]; positions = by[1] when given
    pos_col = by[1] if len(by) > 1 else None
    pos_groups = _groups_of(df, pos_col)
    fig, axes = plt.subplots(1, 4, figsize=(15, 5.0), dpi=110)
    cols = [E[:, 0], E[:, 1], E[:, 2], e3]
    for ax, vals, a in zip(axes, cols, ["x", "y", "z", "3D"], strict=True):
        nh = len(groups[:8])
        width = 0.8 / nh
        for k, (name, ix) in enumerate(groups[:8]):
            data_k, pos_k = [], []
            for p_i, (_, px) in enumerate(pos_groups):
                sel_ix = np.intersect1d(ix, px, assume_unique=True)
                if len(sel_ix):
                    data_k.append(vals[sel_ix])
                    pos_k.append(p_i + (k - (nh - 1) / 2) * width)
            if not data_k:
                continue
            bp = ax.boxplot(
                data_k,
                positions=pos_k,
                widths=width * 0.9,
                patch_artist=True,
                showfliers=True,
                flierprops={"markersize": 2, "alpha": 0.4},
                manage_ticks=False,
            )
            for patch in bp["boxes"]:
                patch.set_facecolor(_COLOURS[k % len(_COLOURS)])
                patch.set_alpha(0.55)
            ax.plot(
                [],
                [],
                color=_COLOURS[k % len(_COLOURS)],
                lw=6,
                alpha=0.55,
                label=name if hue else "all",
            )
        ax.set_xticks(
            range(len(pos_groups)),
            [n for n, _ in pos_groups],
            rotation=30 if pos_col else 0,
            fontsize=8,
        )
        if pos_col:
            ax.set_xlabel(pos_col)
        if a != "3D":
            ax.axhline(0, color="k", lw=0.6)
        ax.set_ylabel(f"{'signed ' if a != '3D' else ''}error {a} [mm]")
        ax.set_title(f"{a} error")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="upper center",
        ncol=min(len(labels), 8),
        fontsize=8,
        title=hue,
        title_fontsize=8,
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.86))
    _save(fig, folder / "error_boxplot.png", atomic_path)
    rep.figure(
        "error_boxplot.png",
        f"Error per axis (box: quartiles, whiskers 1.5 IQR, dots beyond) per {hue or 'table'}"
        + (f" and {pos_col}" if pos_col else ""),
    )

    # error vs distance
    if "distance_m" in df.columns:
        dist, dlabel = df["distance_m"].to_numpy(float), "camera-to-object distance [m]"
    elif "distance_mm" in df.columns:
        dist, dlabel = df["distance_mm"].to_numpy(float) / 1000, "distance [m]"
    else:
        dist, dlabel = (
            np.linalg.norm(T, axis=1) / 1000,
            "distance of the true point from the frame origin [m]",
        )
    fig, ax = plt.subplots(figsize=(8, 4.4), dpi=110)
    edges = np.linspace(np.nanmin(dist), np.nanmax(dist) + 1e-9, 7)
    for k, (name, ix) in enumerate(groups[:8]):
        c = _COLOURS[k % len(_COLOURS)]
        s = pick(ix)
        ax.scatter(dist[s], e3[s], s=8, alpha=0.45, color=c, lw=0)
        b = np.digitize(dist[ix], edges) - 1
        mid, rm = [], []
        for q in range(len(edges) - 1):
            m = b == q
            if m.sum() >= 3:
                mid.append(0.5 * (edges[q] + edges[q + 1]))
                rm.append(np.sqrt(np.mean(e3[ix][m] ** 2)))
        ax.plot(
            mid, rm, "-o", color=c, ms=4, label=f"{name if hue else 'all'} (RMSE per distance band)"
        )
    ax.set_xlabel(dlabel)
    ax.set_ylabel("3D error [mm]")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_title("3D error vs distance")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    _save(fig, folder / "error_vs_distance.png", atomic_path)
    rep.figure(
        "error_vs_distance.png",
        f"3D error of every sample against distance, with the RMSE per distance band (lines){shown}",
    )

    # 3D scatter: positions, and the error cloud around the truth
    fig = plt.figure(figsize=(12, 5.4), dpi=110)
    ax1 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    ax1.scatter(*T[idx].T, s=10, color="k", marker="o", label="truth", depthshade=False)
    for k, (name, ix) in enumerate(groups[:8]):
        c = _COLOURS[k % len(_COLOURS)]
        s = pick(ix)
        ax1.scatter(
            *P[s].T, s=8, color=c, marker="x", label=name if hue else "prediction", depthshade=False
        )
        ax2.scatter(
            *E[s].T,
            s=8,
            color=c,
            alpha=0.6,
            label=name if hue else "prediction − truth",
            depthshade=False,
        )
    ax2.scatter([0], [0], [0], s=60, color="k", marker="+", label="truth")
    r = float(np.percentile(np.abs(E), 99)) if len(E) else 1.0
    for setlim in (ax2.set_xlim, ax2.set_ylim, ax2.set_zlim):
        setlim(-r, r)
    for ax, what in ((ax1, "position"), (ax2, "error")):
        ax.set_xlabel(f"x {what} [mm]")
        ax.set_ylabel(f"y {what} [mm]")
        ax.set_zlabel(f"z {what} [mm]")
        ax.legend(fontsize=7, loc="upper left")
    ax1.set_title("Predictions (x) and truth (o)")
    ax2.set_title("Prediction − truth (axes clipped at the 99th percentile)")
    fig.tight_layout()
    _save(fig, folder / "scatter_3d.png", atomic_path)
    rep.figure(
        "scatter_3d.png",
        f"Left: true and predicted positions; right: the error vectors around the truth at the origin{shown}",
    )

    doc = {
        "kind": "error_metrics",
        "source": data.source,
        "frame": data.frame,
        "unit": "mm",
        "n_samples": data.n,
        "group_by": list(by),
        "object_size_mm": object_size_mm,
        "settings": settings,
        "excluded_rows": data.excluded,
        "notes": data.notes,
        "metrics": table.to_dict(orient="records"),
        "verdict": None
        if not checks
        else {
            "passed": passed,
            "checks": [
                {
                    "group": c.group,
                    "axis": c.axis,
                    "statistic": f"{c.statistic}_mm",
                    "value": 1000 * c.value,
                    "limit": 1000 * c.limit,
                    "passed": c.passed,
                }
                for c in checks
            ],
        },
    }
    if rep_summary is not None:
        doc["repeatability"] = rep_summary.to_dict(orient="records")
    for name, extra in data.extra_tables.items():
        doc[name] = extra.to_dict(orient="records")
    with atomic_write(folder / "metrics.json") as fh:
        json.dump(_json_safe(to_builtin(doc)), fh, indent=1, allow_nan=False)
    if rerun_path is not None:
        from calibkit.rerun_bridge import record_errors

        record_errors(
            rerun_path,
            T / 1000.0,
            P / 1000.0,
            [n for n, _ in groups],
            [ix for _, ix in groups],
            frame=data.frame or "world",
        )
    rep.write(folder)
    return {"table": table, "checks": checks, "passed": passed, "settings": settings}


# --------------------------------------------------------------------------- fusion


def fusion_report(
    df: Any, folder: Path, *, stages: Any = None, frame: str = "base", command: str = ""
) -> None:
    """Report of a ``calibkit fuse`` run: per-stage errors (when the truth is known), the
    status counts, position over time per stage and the IMU motion weights.

    Files: ``report.md``, ``report.html``, ``positions.png``, ``weights.png``,
    ``stages.csv`` (with the truth).
    """
    from calibkit.io import atomic_path

    plt = _plt()
    rep = Report("calibkit fusion report")
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Stream")
    n_tracks = int(df["track"].max()) + 1 if (df["track"] >= 0).any() else 0
    t = df["t_s"].to_numpy()
    rep.text(
        f"- {len(df)} points over {t.max() - t.min():.2f} s, {n_tracks} track(s), points in the **{frame}** frame\n"
        f"- window {int(df['window_len'].min()) if len(df) else 0}–{int(df['window_len'].max()) if len(df) else 0} frames"
        + (
            f"; median motion intensity δ {np.nanmedian(df['delta']):.2f}"
            if np.isfinite(df["delta"]).any()
            else ""
        )
    )
    counts = df["status"].value_counts()
    rep.table(["status", "rows"], [(k, int(v)) for k, v in counts.items()])
    if "kf_status" in df.columns:
        kc = df["kf_status"].value_counts()
        rep.text("Kalman filter per row: " + ", ".join(f"{k} {int(v)}" for k, v in kc.items() if k))
    if stages is not None:
        rep.heading("Error per stage (3D, mm)")
        rep.table(
            ["stage", "n", "MAE", "STD", "RMSE", "max", "RMSE x", "RMSE y", "RMSE z"],
            [
                (
                    r["stage"],
                    int(r["n"]),
                    r["mae_mm"],
                    r["std_mm"],
                    r["rmse_mm"],
                    r["max_mm"],
                    r["rmse_x_mm"],
                    r["rmse_y_mm"],
                    r["rmse_z_mm"],
                )
                for _, r in stages.iterrows()
            ],
            decimals=2,
        )
        with atomic_path(folder / "stages.csv") as tmp:
            stages.to_csv(tmp, index=False, float_format="%.4f")
    # positions over time (first track)
    tr0 = df[df["track"] == 0] if n_tracks else df.iloc[:0]
    if len(tr0):
        fig, axes = plt.subplots(3, 1, figsize=(11, 7.5), dpi=110, sharex=True)
        tt = tr0["t_s"].to_numpy()
        for ax, a in zip(axes, "xyz", strict=True):
            ref = np.nanmedian(tr0[f"raw_{a}_m"])
            for pre, lbl, kw in (
                ("raw", "raw (robot pose)", {"color": "#bbbbbb", "lw": 0.8}),
                ("comp", "IMU-compensated", {"color": "#6b9bd1", "lw": 0.8}),
                ("win", "IMU-weighted window", {"color": "#d62728", "lw": 1.3}),
                ("kf", "+ Kalman", {"color": "k", "lw": 1.5}),
            ):
                col = f"{pre}_{a}_m"
                if col in tr0.columns:
                    ax.plot(tt, 1000 * (tr0[col].to_numpy() - ref), label=lbl, **kw)
            ax.set_ylabel(f"{a} − {1000 * ref:.1f} [mm]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8, ncol=4, loc="upper right")
        axes[0].set_title(
            "Track 0: position over time per stage (offset by the median raw position)"
        )
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        _save(fig, folder / "positions.png", atomic_path)
        rep.heading("Plots")
        rep.figure(
            "positions.png",
            "Position of track 0 over time: raw per-frame points scatter with the vibration; the window and the filter hold still",
        )
    if np.isfinite(df["delta"]).any():
        fig, ax = plt.subplots(figsize=(11, 3.2), dpi=110)
        ax.plot(t, df["delta"], color="#ff7f0e", lw=0.8, label="motion intensity δ")
        ax.set_ylabel("δ")
        ax2 = ax.twinx()
        ax2.plot(t, df["alpha"], color="#2ca02c", lw=0.8, label="weight α = exp(−λδ)")
        ax2.set_ylabel("α")
        ax2.set_ylim(0, 1.05)
        ax.set_xlabel("time [s]")
        ax.set_title("IMU motion intensity and frame weights")
        fig.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.07, 0.88))
        fig.tight_layout()
        _save(fig, folder / "weights.png", atomic_path)
        rep.figure(
            "weights.png", "Bursts of vibration raise δ and push the frames' weights towards 0"
        )
    rep.write(folder)
