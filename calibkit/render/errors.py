"""The localisation error report of an :class:`~calibkit.results.ErrorReport`.

Files: ``errors.csv`` (per sample, mm), ``metrics.csv`` (one row per group × axis, every
statistic, units in the column names), ``metrics.json``, ``report.md``, ``report.html``,
``pred_vs_truth.png``, ``error_boxplot.png``, ``error_vs_distance.png``,
``scatter_3d.png``; with repeated trials also ``per_target.csv`` and
``repeatability.csv``; optionally a Rerun recording.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from calibkit.render.document import Document
from calibkit.render.figures import COLOURS, new_figure, png_bytes
from calibkit.results import ErrorReport, Provenance

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["MAX_PLOT_POINTS", "error_document", "metrics_json", "write_error_report"]

#: Most points drawn in one scatter plot; larger tables are sampled (stated in the caption).
MAX_PLOT_POINTS = 5000

_OVERVIEW_HEADER = [
    "n", "RMSE x", "RMSE y", "RMSE z", "RMSE 3D", "MAE x", "MAE y", "MAE z",
    "bias x", "bias y", "bias z", "max x", "max y", "max z", "max 3D", "RMSE 3D 95 % CI",
]  # fmt: skip


def write_error_report(
    report: ErrorReport,
    folder: Path,
    *,
    title: str = "calibkit localisation error report",
    command: str = "",
    rerun_path: Path | None = None,
    provenance: Provenance | None = None,
) -> None:
    """Write every file of the report into ``folder`` (see the module docstring)."""
    from calibkit.io import frame_csv

    files = {
        # errors to 0.1 µm; round() is 8x faster than float_format
        "errors.csv": frame_csv(report.samples.round(4), index=False),
        "metrics.csv": frame_csv(report.metrics, index=False, float_format="%.6g"),
        "metrics.json": json.dumps(
            metrics_json(report, provenance=provenance), indent=1, allow_nan=False
        ),
    }
    if report.per_target is not None:
        files["per_target.csv"] = frame_csv(report.per_target, index=False, float_format="%.4f")
        files["repeatability.csv"] = frame_csv(
            report.repeatability, index=False, float_format="%.6g"
        )
    if rerun_path is not None:
        from calibkit.render.rerun import record_errors

        s = _Samples(report)
        record_errors(
            rerun_path, s.T / 1000.0, s.P / 1000.0, [n for n, _ in s.groups],
            [ix for _, ix in s.groups], frame=report.frame or "world",
        )  # fmt: skip
    error_document(report, title=title, command=command).write(
        folder, provenance=provenance, files=files
    )


def _json_safe(obj: object) -> object:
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


def metrics_json(report: ErrorReport, *, provenance: Provenance | None = None) -> dict[str, object]:
    """``metrics.json``: the report's numbers (mm), verdict and settings, JSON-safe."""
    from calibkit.io import to_builtin

    doc: dict[str, object] = {
        "kind": "error_metrics",
        "source": report.source,
        "frame": report.frame,
        "unit": report.unit,
        "n_samples": report.n_samples,
        "group_by": list(report.group_by),
        "object_size_mm": report.object_size_mm,
        "settings": report.settings,
        "excluded_rows": list(report.excluded_rows),
        "notes": list(report.notes),
        "metrics": report.metrics.to_dict(orient="records"),
        "verdict": None
        if not report.checks
        else {
            "passed": report.passed,
            "checks": [
                {"group": c.group, "axis": c.axis, "statistic": f"{c.statistic}_mm",
                 "value": c.value, "limit": c.limit, "passed": c.passed}
                for c in report.checks
            ],
        },
    }  # fmt: skip
    if report.repeatability is not None:
        doc["repeatability"] = report.repeatability.to_dict(orient="records")
    for name, extra in report.extra_tables.items():
        doc[name] = extra.to_dict(orient="records")
    doc.update(provenance or {})
    out = _json_safe(to_builtin(doc))
    assert isinstance(out, dict)
    return out


# --------------------------------------------------------------------------- document


def error_document(report: ErrorReport, *, title: str, command: str = "") -> Document:
    """The report as a :class:`~calibkit.render.document.Document` (tables and figures)."""
    rep = Document(title)
    if command:
        rep.text(f"Command: `{command}`")
    _summary(rep, report)
    _error_tables(rep, report)
    if report.repeatability is not None:
        _repeatability(rep, report)
    s = _Samples(report)
    rep.heading("Plots")
    hue = s.hue or "table"
    rep.figure(
        "pred_vs_truth.png",
        f"Predicted vs true position per axis with the identity line and a least-squares line (slope, intercept, R²) per {hue}{s.shown}",
        _pred_vs_truth(s),
    )
    pos_col = report.group_by[1] if len(report.group_by) > 1 else None
    rep.figure(
        "error_boxplot.png",
        f"Error per axis (box: quartiles, whiskers 1.5 IQR, dots beyond) per {hue}"
        + (f" and {pos_col}" if pos_col else ""),
        _boxplot(s, pos_col),
    )
    rep.figure(
        "error_vs_distance.png",
        f"3D error of every sample against distance, with the RMSE per distance band (lines){s.shown}",
        _error_vs_distance(s),
    )
    rep.figure(
        "scatter_3d.png",
        f"Left: true and predicted positions; right: the error vectors around the truth at the origin{s.shown}",
        _scatter_3d(s),
    )
    return rep


def _summary(rep: Document, report: ErrorReport) -> None:
    rep.heading("Summary")
    lines = [
        f"- {report.n_samples} samples from `{report.source}`"
        + (f", points in the **{report.frame}** frame" if report.frame else ""),
        "- errors are prediction − truth, in mm; 3D is the Euclidean error",
        f"- 95 % intervals: percentile bootstrap, {report.settings['bootstrap_resamples']} resamples (seed {report.settings['bootstrap_seed']})",
    ]
    if report.object_size_mm:
        lines.append(
            f"- relative errors normalised by an object size of {report.object_size_mm:g} mm"
        )
    lines += [f"- {n}" for n in report.notes]
    rep.text("\n".join(lines))
    if report.checks:
        rep.heading("Verdict: " + ("PASS" if report.passed else "FAIL"))
        rep.table(
            ["group", "axis", "statistic", "value mm", "limit mm", "result"],
            [(c.group, c.axis, c.statistic, c.value, c.limit, "pass" if c.passed else "**FAIL**")
             for c in report.checks],
            decimals=3,
        )  # fmt: skip


def _overview(rep: Document, sub: pd.DataFrame, label_cols: Sequence[str]) -> None:
    """One row per group: n, RMSE / MAE / bias / max per axis and the RMSE interval (mm)."""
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
                *(float(r[a]["max_abs_mm"]) for a in ("x", "y", "z", "3d")),
                f"{r['3d']['rmse_ci_lo_mm']:.2f}–{r['3d']['rmse_ci_hi_mm']:.2f}",
            )
        )
    rep.table([*(label_cols or ["group"]), *_OVERVIEW_HEADER], rows, decimals=2)


def _error_tables(rep: Document, report: ErrorReport) -> None:
    from calibkit.metrics import grouped_rows

    by, table = list(report.group_by), report.metrics
    rep.heading("Errors (mm)")
    if not by:
        _overview(rep, table, [])
    else:
        for col in by:
            rep.text(f"By **{col}**:")
            _overview(rep, grouped_rows(table, [col], by), [col])
        if len(by) == 2:
            a, b = by
            fine = grouped_rows(table, [a, b], by)
            fine = fine[fine["axis"] == "3d"]
            if len(fine):
                rows_a = list(dict.fromkeys(fine[a].tolist()))
                cols_b = list(dict.fromkeys(grouped_rows(table, [b], by)[b].tolist()))
                cell = {(r[a], r[b]): float(r["rmse_mm"]) for _, r in fine.iterrows()}
                rep.text(f"3D RMSE (mm), **{a}** × **{b}**:")
                rep.table(
                    [a, *map(str, cols_b)],
                    [(i, *(cell.get((i, j), "–") for j in cols_b)) for i in rows_a],
                    decimals=2,
                )
        rep.text("All samples together:")
        _overview(rep, grouped_rows(table, [], by), [])
    if report.object_size_mm:
        ov = grouped_rows(table, [], by)
        rep.text(
            "Relative to the object size: "
            + ", ".join(f"{r['axis']} RMSE {r['rel_rmse_pct']:.2f} %" for _, r in ov.iterrows())
        )
    _spread_and_fit(rep, grouped_rows(table, [], by))
    rep.text(
        "Every statistic (n, RMSE, MAE, bias, std of e and of |e| (n−1), SEM, max, median, P95, "
        "intervals, the predicted-vs-true line) per group and axis: `metrics.csv`, `metrics.json`; "
        "every sample: `errors.csv`."
    )
    for name, extra in report.extra_tables.items():
        rep.heading(f"{name.capitalize()} counts")
        rep.table(list(map(str, extra.columns)), [tuple(r) for r in extra.itertuples(index=False)])


def _spread_and_fit(rep: Document, overall: pd.DataFrame) -> None:
    """All samples: mean / std / max of |e| (the papers' layout) beside the std of the
    signed error, and the predicted-vs-true line per axis."""
    rep.text(
        "Spread, all samples: *std e* is the standard deviation of the signed error (around the "
        "bias), *std |e|* that of the absolute error (around the MAE), both n − 1; 3D errors are "
        "lengths, so only the second applies. "
        "Fit: least-squares line predicted = slope · true + intercept."
    )
    rows = []
    for _, r in overall.iterrows():
        fit = (
            (float(r["fit_slope"]), float(r["fit_intercept_mm"]), float(r["fit_r2"]))
            if r["axis"] != "3d"
            else ("–", "–", "–")
        )
        signed = (float(r["bias_mm"]), float(r["std_mm"])) if r["axis"] != "3d" else ("–", "–")
        rows.append(
            (r["axis"], float(r["mae_mm"]), float(r["std_abs_mm"]), float(r["max_abs_mm"]),
             *signed, *fit)
        )  # fmt: skip
    rep.table(
        ["axis", "mean |e| mm", "std |e| mm", "max |e| mm", "bias mm", "std e mm",
         "fit slope", "fit intercept mm", "fit R²"],
        rows,
        decimals=4,
    )  # fmt: skip


def _repeatability(rep: Document, report: ErrorReport) -> None:
    lead = list(report.group_by[:1])
    rep.heading("Repeated trials")
    rep.text(
        f"Trials grouped by `{report.target_col}`. *Accuracy* is computed from the per-target mean error "
        "(one sample per target, trials averaged); *repeatability* is the pooled trial-to-trial "
        "standard deviation within targets (n − 1). *Mean |e| ± SE over targets*: each target's "
        "mean absolute error over its trials, averaged over the targets, ± its standard error over "
        "targets (std over targets / √targets; the std is beside it). Per target: `per_target.csv`."
    )
    rep.table(
        [*lead, "axis", "targets", "trials", "accuracy RMSE mm", "accuracy MAE mm", "bias mm",
         "repeatability σ mm", "mean |e| mm", "± SE mm", "std over targets mm"],
        [(*(r[c] for c in lead), r["axis"], int(r["n_targets"]), int(r["trials"]),
          float(r["acc_rmse_mm"]), float(r["acc_mae_mm"]),
          "–" if r["axis"] == "3d" else float(r["acc_bias_mm"]),
          float(r["repeat_std_mm"]), float(r["target_mae_mm"]), float(r["target_mae_se_mm"]),
          float(r["target_mae_std_mm"]))
         for _, r in report.repeatability.iterrows()],
        decimals=3,
    )  # fmt: skip


# --------------------------------------------------------------------------- figures


class _Samples:
    """The samples as the figures use them: truth, prediction and error (mm), the groups
    of the first grouping column (at most 8 drawn) and the plotted subsample."""

    def __init__(self, report: ErrorReport) -> None:
        df = report.samples
        self.df = df
        self.T = df[[f"true_{a}_mm" for a in "xyz"]].to_numpy(float)
        self.P = df[[f"pred_{a}_mm" for a in "xyz"]].to_numpy(float)
        self.E = self.P - self.T
        self.e3 = np.linalg.norm(self.E, axis=1)
        self.hue = report.group_by[0] if report.group_by else None
        self.groups = _groups_of(df, self.hue)
        n = len(df)
        rng = np.random.default_rng(report.settings.get("bootstrap_seed", 0))
        self.idx = (
            np.sort(rng.choice(n, MAX_PLOT_POINTS, replace=False))
            if n > MAX_PLOT_POINTS
            else np.arange(n)
        )
        self.shown = "" if len(self.idx) == n else f" ({len(self.idx):,} of {n:,} samples shown)"
        self._mask = np.zeros(n, bool)
        self._mask[self.idx] = True

    def pick(self, ix: np.ndarray) -> np.ndarray:
        """The plotted (sampled) rows of a group."""
        return ix[self._mask[ix]]

    def label(self, name: str, default: str) -> str:
        return name if self.hue else default


def _groups_of(df: pd.DataFrame, col: str | None) -> list[tuple[str, np.ndarray]]:
    if col is None:
        return [("all", np.arange(len(df)))]
    return [
        (str(k), np.asarray(v))
        for k, v in df.groupby(col, sort=True, observed=True).indices.items()
    ]


def _pred_vs_truth(s: _Samples) -> bytes:
    n_lines = min(len(s.groups), 8) + 1
    fig = new_figure((14, 5.0 + 0.22 * n_lines))
    axes = fig.subplots(1, 3)
    T, P = s.T, s.P
    for j, (ax, a) in enumerate(zip(axes, "xyz", strict=True)):
        lo, hi = float(min(T[:, j].min(), P[:, j].min())), float(max(T[:, j].max(), P[:, j].max()))
        pad = 0.05 * (hi - lo + 1e-9)
        for k, (name, ix) in enumerate(s.groups[:8]):
            c = COLOURS[k % len(COLOURS)]
            p = s.pick(ix)
            ax.scatter(T[p, j], P[p, j], s=9, alpha=0.6, color=c, lw=0)
            if len(ix) >= 2 and np.ptp(T[ix, j]) > 0:
                slope, icpt = np.polyfit(T[ix, j], P[ix, j], 1)
                res = P[ix, j] - (slope * T[ix, j] + icpt)
                r2 = 1 - np.sum(res**2) / max(np.sum((P[ix, j] - P[ix, j].mean()) ** 2), 1e-30)
                xs = np.array([lo - pad, hi + pad])
                lbl = f"{name + ': ' if s.hue else ''}slope {slope:.4f}, icpt {icpt:+.2f} mm, R² {r2:.4f}"
                ax.plot(xs, slope * xs + icpt, color=c, lw=1.2, label=lbl)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.8, label="identity")
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_aspect("equal")
        ax.set_xlabel(f"true {a} [mm]")
        ax.set_ylabel(f"predicted {a} [mm]")
        ax.set_title(f"{a}: predicted vs true")
        # below the panel: a legend inside would cover the points it describes
        ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
    fig.tight_layout()
    return png_bytes(fig)


def _boxplot(s: _Samples, pos_col: str | None) -> bytes:
    """Box plots of the signed errors: colour = first grouping column, position = second."""
    pos_groups = _groups_of(s.df, pos_col)
    fig = new_figure((15, 5.0))
    axes = fig.subplots(1, 4)
    cols = [s.E[:, 0], s.E[:, 1], s.E[:, 2], s.e3]
    nh = len(s.groups[:8])
    width = 0.8 / nh
    for ax, vals, a in zip(axes, cols, ["x", "y", "z", "3D"], strict=True):
        for k, (name, ix) in enumerate(s.groups[:8]):
            data_k, pos_k = [], []
            for p_i, (_, px) in enumerate(pos_groups):
                sel_ix = np.intersect1d(ix, px, assume_unique=True)
                if len(sel_ix):
                    data_k.append(vals[sel_ix])
                    pos_k.append(p_i + (k - (nh - 1) / 2) * width)
            if not data_k:
                continue
            colour = COLOURS[k % len(COLOURS)]
            bp = ax.boxplot(
                data_k, positions=pos_k, widths=width * 0.9, patch_artist=True, showfliers=True,
                flierprops={"markersize": 2, "alpha": 0.4}, manage_ticks=False,
            )  # fmt: skip
            for patch in bp["boxes"]:
                patch.set_facecolor(colour)
                patch.set_alpha(0.55)
            ax.plot([], [], color=colour, lw=6, alpha=0.55, label=s.label(name, "all"))
        ax.set_xticks(range(len(pos_groups)), [n for n, _ in pos_groups],
                      rotation=30 if pos_col else 0, fontsize=8)  # fmt: skip
        if pos_col:
            ax.set_xlabel(pos_col)
        if a != "3D":
            ax.axhline(0, color="k", lw=0.6)
        ax.set_ylabel(f"{'signed ' if a != '3D' else ''}error {a} [mm]")
        ax.set_title(f"{a} error")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 8), fontsize=10,
               title=s.hue, title_fontsize=10, frameon=False)  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.86))
    return png_bytes(fig)


def _error_vs_distance(s: _Samples) -> bytes:
    df = s.df
    if "distance_m" in df.columns:
        dist, dlabel = df["distance_m"].to_numpy(float), "camera-to-object distance [m]"
    elif "distance_mm" in df.columns:
        dist, dlabel = df["distance_mm"].to_numpy(float) / 1000, "distance [m]"
    else:
        dist = np.linalg.norm(s.T, axis=1) / 1000
        dlabel = "distance of the true point from the frame origin [m]"
    fig = new_figure((8, 4.4))
    ax = fig.subplots()
    edges = np.linspace(np.nanmin(dist), np.nanmax(dist) + 1e-9, 7)
    for k, (name, ix) in enumerate(s.groups[:8]):
        c = COLOURS[k % len(COLOURS)]
        p = s.pick(ix)
        ax.scatter(dist[p], s.e3[p], s=8, alpha=0.45, color=c, lw=0)
        b = np.digitize(dist[ix], edges) - 1
        mid, rm = [], []
        for q in range(len(edges) - 1):
            m = b == q
            if m.sum() >= 3:
                mid.append(0.5 * (edges[q] + edges[q + 1]))
                rm.append(np.sqrt(np.mean(s.e3[ix][m] ** 2)))
        ax.plot(mid, rm, "-o", color=c, ms=4, label=s.label(name, "all"))
    ax.set_xlabel(dlabel)
    ax.set_ylabel("3D error [mm]")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_title("3D error vs distance (dots: samples; lines: RMSE per distance band)")
    ax.legend(fontsize=10)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return png_bytes(fig)


def _scatter_3d(s: _Samples) -> bytes:
    """Positions (truth and predictions) and the error cloud around the truth."""
    fig = new_figure((12, 5.4))
    ax1 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    ax1.scatter(*s.T[s.idx].T, s=10, color="k", marker="o", label="truth", depthshade=False)
    for k, (name, ix) in enumerate(s.groups[:8]):
        c = COLOURS[k % len(COLOURS)]
        p = s.pick(ix)
        ax1.scatter(*s.P[p].T, s=8, color=c, marker="x", label=s.label(name, "prediction"),
                    depthshade=False)  # fmt: skip
        ax2.scatter(*s.E[p].T, s=8, color=c, alpha=0.6, label=s.label(name, "prediction − truth"),
                    depthshade=False)  # fmt: skip
    ax2.scatter([0], [0], [0], s=60, color="k", marker="+", label="truth")
    r = float(np.percentile(np.abs(s.E), 99)) if len(s.E) else 1.0
    for setlim in (ax2.set_xlim, ax2.set_ylim, ax2.set_zlim):
        setlim(-r, r)
    for ax, what in ((ax1, "position"), (ax2, "error")):
        ax.set_xlabel(f"x {what} [mm]")
        ax.set_ylabel(f"y {what} [mm]")
        ax.set_zlabel(f"z {what} [mm]")
        ax.legend(fontsize=9, loc="upper left")
    ax1.set_title("Predictions (x) and truth (o)")
    ax2.set_title("Prediction − truth (axes clipped at the 99th percentile)")
    fig.tight_layout()
    return png_bytes(fig)
