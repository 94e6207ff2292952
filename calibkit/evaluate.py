"""The error harness: error tables from files or from running the pipeline on a dataset
with ground truth.

Two ways in, one representation out (:class:`ErrorData`, points in metres):

* :func:`read_error_table` — a measured table: ``true_x,true_y,true_z,pred_x,pred_y,pred_z``
  (+ optional ``target_id``, ``trial`` and group columns). Lengths are millimetres unless
  stated (``unit="m"``, or column names ending ``_mm`` / ``_m``). Rows with an empty or NaN
  cell in those columns are excluded and counted; text in a numeric cell is an error
  naming the file line.
* :func:`evaluate_dataset` — runs detector + localisation (+ the frame chain) on a
  ``calibkit synth scene`` dataset for several estimators side by side, matches the
  detections to the true objects and builds the error table (``method`` and
  ``occlusion`` are group columns; ``distance_m`` is the camera-to-object range).
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from calibkit.datasets import (
    OCCLUSION_ORDER,
    Layout,
    dataset_camera,
    read_frame_times,
    read_imu_csv,
    read_true_boxes,
)
from calibkit.errors import InputError
from calibkit.frames import FrameChain
from calibkit.fusion import FusionOptions, stage_points
from calibkit.io import LENGTH_UNITS_M
from calibkit.results import ErrorData, ParameterSweep

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DETECTORS",
    "MOTION_BINS",
    "MOTION_LABELS",
    "PRED",
    "TRUTH",
    "TRUTH_KINDS",
    "ErrorData",
    "evaluate_dataset",
    "evaluate_stream",
    "match_boxes",
    "motion_bin_labels",
    "read_error_table",
    "stage_error_tables",
    "stage_errors",
    "stage_errors_by_motion",
    "sweep_dataset",
]

#: Canonical point columns of an :class:`ErrorData` frame (metres).
TRUTH = ("true_x", "true_y", "true_z")
PRED = ("pred_x", "pred_y", "pred_z")


def _unit_of(name: str) -> str | None:
    for u in LENGTH_UNITS_M:
        if name.endswith(f"_{u}"):
            return u
    return None


def _pick_columns(
    header: Sequence[str], given: Sequence[str] | None, stem: str, source: str
) -> list[str]:
    if given is not None:
        if len(given) != 3:
            opt = "--truth-cols" if stem == "true" else "--pred-cols"
            raise InputError(f"{opt} needs three column names (x, y, z), got {len(given)}")
        missing = [c for c in given if c not in header]
        if missing:
            raise InputError(
                f"{source}: missing column(s) {', '.join(missing)}; found: {', '.join(header)}"
            )
        return list(given)
    for suffix in ("", "_mm", "_m", "_cm"):
        cols = [f"{stem}_{a}{suffix}" for a in "xyz"]
        if all(c in header for c in cols):
            return cols
    raise InputError(
        f"{source}: missing column(s) {stem}_x, {stem}_y, {stem}_z (or with _mm/_m); "
        f"found: {', '.join(header) or 'none'} (map other names with --truth-cols/--pred-cols)"
    )


def read_error_table(
    path: str | os.PathLike[str],
    *,
    unit: str | None = None,
    truth_cols: Sequence[str] | None = None,
    pred_cols: Sequence[str] | None = None,
) -> ErrorData:
    """Read a measured truth/prediction table (see the module docstring).

    ``unit`` (``mm``, ``m``, ``cm``) applies to columns whose names do not carry a
    unit; it defaults to ``mm``. A name that carries a different unit than an
    explicit ``unit`` is an error (which one is right cannot be guessed).
    """
    import pandas as pd

    from calibkit.io import read_csv_table

    p = Path(path)
    if unit is not None and unit not in LENGTH_UNITS_M:
        raise InputError(f"unknown unit {unit!r}; use one of {', '.join(LENGTH_UNITS_M)}")
    # The strict reader: a row with an extra or a missing cell, or a column name given
    # twice, is an error (pandas would shift the row, or rename the column, silently).
    table = read_csv_table(p, keep_empty_rows=True)
    raw = pd.DataFrame(list(table.rows), columns=list(table.header), dtype=str)
    header = list(raw.columns)
    tcols = _pick_columns(header, truth_cols, "true", str(p))
    pcols = _pick_columns(header, pred_cols, "pred", str(p))
    if raw.empty:
        raise InputError(f"{p}: no data rows (only the header)")
    line_of = table.lines
    values = np.empty((len(raw), 6))
    scale = np.empty(6)
    for j, c in enumerate(tcols + pcols):
        col_unit = _unit_of(c)
        if col_unit is not None and unit is not None and col_unit != unit:
            raise InputError(
                f"{p}: column {c} is in {col_unit} but --unit {unit} was given; drop --unit or rename the column"
            )
        scale[j] = LENGTH_UNITS_M[col_unit or unit or "mm"]
        s = raw[c].str.strip()
        num = pd.to_numeric(s, errors="coerce")
        empty = s.str.lower().isin(["", "nan", "na", "null", "none"])
        bad = num.isna() & ~empty
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(
                f"{p}: row {i + 1} (line {line_of[i]}), column {c}: {raw[c].iloc[i]!r} is not a number"
            )
        values[:, j] = num.to_numpy(float)
    _check_length_unit(
        values, scale, [c for c in tcols + pcols if _unit_of(c) is None], unit, str(p)
    )
    values *= scale
    huge = np.flatnonzero(
        np.isfinite(values).all(axis=1) & (np.abs(values).max(axis=1) > MAX_COORD_M)
    )
    if huge.size:
        i = int(huge[0])
        raise InputError(
            f"{p}: row {i + 1} (line {line_of[i]}): a coordinate beyond {MAX_COORD_M:g} m; no "
            "robot cell is that large (check the unit)"
        )
    finite = np.isfinite(values).all(axis=1)
    if finite.any():
        far = float(np.median(np.linalg.norm(values[finite, :3], axis=1)))
        if far > MAX_CELL_M:
            raise InputError(
                f"{p}: read as metres, the truth points lie a median {far:.4g} m away, beyond any "
                f"robot cell ({MAX_CELL_M:g} m): these look like millimetres (say --unit mm, or "
                "name the columns true_x_mm, …)"
            )
    excluded = [
        {"line": line_of[int(i)], "reason": "empty or NaN cell in a truth/prediction column"}
        for i in np.flatnonzero(~finite)
    ]
    if not finite.any():
        raise InputError(f"{p}: every row has an empty or NaN truth/prediction cell")
    df = raw.loc[finite, [c for c in header if c not in tcols + pcols]].reset_index(drop=True)
    for j, c in enumerate(TRUTH + PRED):
        df[c] = values[finite, j]
    for c in df.columns:  # numeric group / id columns become numbers
        if c in TRUTH + PRED:
            continue
        num = pd.to_numeric(df[c], errors="coerce")
        if num.notna().all():
            df[c] = num
    notes = ()
    if excluded:
        notes = (
            f"{len(excluded)} row(s) excluded for empty or NaN cells (lines "
            + ", ".join(str(e["line"]) for e in excluded[:10])
            + (" …" if len(excluded) > 10 else "")
            + ")",
        )
    return ErrorData(df=df, source=str(p), excluded=tuple(excluded), notes=notes)


#: Truth points a median further than this (m) are millimetres read as metres.
MAX_CELL_M = 20.0

#: Largest |coordinate| (m) of an error table: beyond, not a robot cell (and the squares
#: of the errors overflow).
MAX_COORD_M = 1e6


#: Truth coordinates all within this many millimetres of the origin are not a robot cell
#: measured in millimetres: they are metres read with the default unit.
METRES_AS_MM_LIMIT = 10.0


def _check_length_unit(
    values: np.ndarray, scale: np.ndarray, unlabelled: list[str], unit: str | None, source: str
) -> None:
    """Refuse a table whose unlabelled columns, read in the default millimetres, put every
    point within 10 mm of the origin: the coordinates are metres (a 3 mm error would be
    reported as 0.003 mm and pass any limit)."""
    if unit is not None or not unlabelled:
        return
    v = values[:, :3]
    finite = v[np.isfinite(v).all(axis=1)]
    if finite.size == 0:
        return
    biggest = float(np.abs(finite).max())
    if 0 < biggest < METRES_AS_MM_LIMIT:
        raise InputError(
            f"{source}: read as millimetres (the default), every truth point lies within "
            f"{biggest:.3g} mm of the origin: these look like metres; say --unit m (or --unit mm if "
            "they really are millimetres), or name the columns with their unit (true_x_m, …)"
        )


# --------------------------------------------------------------------------- harness runs


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU matrix of boxes a (n, 4) and b (m, 4)."""
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 2], b[None, :, 2])
    y1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area = lambda r: (r[:, 2] - r[:, 0]) * (r[:, 3] - r[:, 1])  # noqa: E731
    return inter / (area(a)[:, None] + area(b)[None, :] - inter)


def match_boxes(
    detected: np.ndarray, truth: np.ndarray, *, min_iou: float = 0.5
) -> list[tuple[int, int]]:
    """Greedy one-to-one matching of detected to true boxes by IoU (≥ ``min_iou``)."""
    if len(detected) == 0 or len(truth) == 0:
        return []
    M = _iou(np.asarray(detected, float), np.asarray(truth, float))
    pairs: list[tuple[int, int]] = []
    while True:
        i, j = np.unravel_index(np.argmax(M), M.shape)
        if M[i, j] < min_iou:
            return pairs
        pairs.append((int(i), int(j)))
        M[i, :] = -1
        M[:, j] = -1


#: What ``truth`` may be in :func:`evaluate_dataset`.
TRUTH_KINDS = ("centre", "surface", "own")
#: Other spellings accepted for a truth kind.
TRUTH_ALIASES = {"center": "centre"}
#: Where the boxes come from: the dataset's YOLO labels, or the colour detector on rgb/.
DETECTORS = ("labels", "color")


def _check_run(methods: Sequence[str], detector: str, truth: str) -> None:
    from calibkit.localize import ESTIMATORS, estimator_name

    unknown = [m for m in methods if estimator_name(m) not in ESTIMATORS]
    if unknown:
        raise InputError(
            f"unknown method(s) {', '.join(unknown)}; use any of {', '.join(ESTIMATORS)}"
        )
    if truth not in TRUTH_KINDS:
        raise InputError(f"unknown truth {truth!r}; use centre, surface or own")
    if detector not in DETECTORS:
        raise InputError(f"unknown detector {detector!r}; use labels or color")


def _frame_boxes(lay: Layout, frame: str, detector: str, cam: Any) -> list[Any]:
    """The detections of one frame: its YOLO labels, or the colour detector on its image."""
    from calibkit.detectors import ColorDetector, read_rgb, read_yolo_labels

    if detector == "color":
        return ColorDetector()(read_rgb(lay.rgb(frame)))
    return read_yolo_labels(lay.labels(frame), cam.size)


#: A given hand-eye result this far from the dataset's own true mount is another rig's
#: (refused); beyond the lower pair it is a poor calibration (a warning).
MOUNT_REFUSE = (0.1, 10.0)  # m, deg
MOUNT_WARN = (0.01, 1.0)


def _check_against_true_mount(
    lay: Layout, T_ee_cam: np.ndarray | None, T_base_cam: np.ndarray | None
) -> None:
    """When the dataset holds its true mount (``handeye_truth.yaml``), a hand-eye result
    given for it must be of the same setup and near it: a result of another rig would put
    every point hundreds of mm off, and the report would blame the localisation."""
    given = T_ee_cam if T_ee_cam is not None else T_base_cam
    path = lay / Layout.HANDEYE_TRUTH
    if given is None or not path.is_file():
        return
    import warnings

    from calibkit.errors import CalibkitWarning
    from calibkit.geometry import transform_distance
    from calibkit.io import read_yaml

    doc = read_yaml(path)
    key = "T_ee_cam" if T_ee_cam is not None else "T_base_cam"
    if not isinstance(doc, dict) or key not in doc:
        other = "T_base_cam (eye-to-hand)" if key == "T_ee_cam" else "T_ee_cam (eye-in-hand)"
        raise InputError(
            f"{lay.root}: the dataset's camera is mounted {other} but the hand-eye result gives "
            f"{key}: it is a result of another setup"
        )
    true = np.asarray(doc[key]["matrix"], float)
    dmm, ddeg = (float(v) for v in transform_distance(true, given))
    what = f"the hand-eye result is {dmm:.1f} mm / {ddeg:.2f}° from the dataset's true mount ({path.name})"
    if dmm > 1000 * MOUNT_REFUSE[0] or ddeg > MOUNT_REFUSE[1]:
        raise InputError(
            f"{lay.root}: {what}: a result of another rig; give this rig's calibration "
            "(or leave --handeye out to evaluate in the camera frame)"
        )
    if dmm > 1000 * MOUNT_WARN[0] or ddeg > MOUNT_WARN[1]:
        warnings.warn(
            f"{lay.root}: {what}; the errors below include that calibration error",
            CalibkitWarning,
            stacklevel=3,
        )


def _chain(
    lay: Layout,
    T_ee_cam: np.ndarray | None,
    need_base_truth: Any,
    T_base_cam: np.ndarray | None = None,
) -> FrameChain:
    """The dataset's frame chain: through ``T_ee_cam`` and its robot poses (eye-in-hand),
    through the fixed ``T_base_cam`` (eye-to-hand), or the camera frame without either."""
    from calibkit.io import read_poses_csv

    _check_against_true_mount(lay, T_ee_cam, T_base_cam)
    if T_base_cam is not None:
        if T_ee_cam is not None:
            raise InputError(
                "give an eye-in-hand (T_ee_cam) or an eye-to-hand (T_base_cam) result, not both"
            )
        need_base_truth()
        return FrameChain(T_base_cam_fixed=T_base_cam)
    if T_ee_cam is None:
        return FrameChain()
    if not (lay / Layout.ROBOT_POSES).is_file():
        raise InputError(
            f"{lay.root}: a hand-eye result was given but the dataset has no robot_poses.csv"
        )
    need_base_truth()
    robot = read_poses_csv(lay / Layout.ROBOT_POSES, name="T_base_ee").by_id()
    return FrameChain(
        T_ee_cam=T_ee_cam, robot=robot, robot_source=f"{lay.root}/{Layout.ROBOT_POSES}"
    )


@dataclass(frozen=True)
class _SceneTruth:
    """truth.csv of a scene dataset: per (frame, box) the centre and the visible surface
    point in the evaluation frame, the centre in the camera frame, the occlusion."""

    index: dict[tuple[str, int], int]
    centre: np.ndarray
    surface: np.ndarray
    centre_cam: np.ndarray
    occlusion: list[str]
    occlusion_fraction: np.ndarray
    target: list[str] | None = None  # the physical object of a row (repeated trials)
    trial: list[str] | None = None

    @classmethod
    def read(cls, table: Any, frame: str) -> _SceneTruth:
        f = table.column("frame")
        k = [int(v) for v in table.column("box")]
        trials = "target" in table.header and "trial" in table.header
        return cls(
            {(a, b): i for i, (a, b) in enumerate(zip(f, k, strict=True))},
            table.floats([f"x_{frame}_m", f"y_{frame}_m", f"z_{frame}_m"]),
            table.floats([f"surface_{a}_{frame}_m" for a in "xyz"]),
            table.floats(["x_cam_m", "y_cam_m", "z_cam_m"]),
            table.column("occlusion"),
            table.floats(["occlusion_fraction"]).ravel(),
            list(table.column("target")) if trials else None,
            list(table.column("trial")) if trials else None,
        )


@dataclass(frozen=True)
class _SceneRun:
    """A scene dataset opened for evaluation: its camera, depth scale, truth, frame chain."""

    lay: Layout
    cam: Any
    scale: float
    truth: _SceneTruth
    chain: FrameChain
    true_boxes: dict[str, dict[int, np.ndarray]]
    depths: dict[str, Path]

    @classmethod
    def open(
        cls, dataset: str | os.PathLike[str], camera: Any, T_ee_cam: Any, T_base_cam: Any
    ) -> _SceneRun:
        from calibkit.io import read_csv_table
        from calibkit.localize import depth_files

        lay = Layout(Path(dataset))
        if not (lay / Layout.TRUTH).is_file():
            raise InputError(f"{lay.root}: not a dataset with ground truth (no truth.csv; make one with `calibkit synth scene`)")  # fmt: skip
        cam, scale = dataset_camera(lay.root, camera)
        tt = read_csv_table(lay / Layout.TRUTH)

        def need_base_truth() -> None:
            if "x_base_m" not in tt.header:
                raise InputError(f"{lay.root}/truth.csv: no base-frame truth (x_base_m …) for a base-frame evaluation")  # fmt: skip

        chain = _chain(lay, T_ee_cam, need_base_truth, T_base_cam)
        depths = depth_files(lay / Layout.DEPTH)
        lost = sorted(set(tt.column("frame")) - set(depths)) if "frame" in tt.header else []
        if lost:
            raise InputError(
                f"{lay.root}: truth.csv names {len(lost)} frame(s) with no depth image in "
                f"{Layout.DEPTH}/ (first: {lost[0]}); their objects would silently drop out"
            )
        return cls(lay, cam, scale, _SceneTruth.read(tt, chain.frame_name), chain,
                   read_true_boxes(lay.root), depths)  # fmt: skip

    def frames(self, detector: str, progress: Any = None) -> Any:
        """Per frame: (name, depth m, detected boxes, true box ids, matched pairs, T_base_cam)."""
        from calibkit.localize import read_depth

        frames = sorted(self.depths)
        for fi, frame in enumerate(frames):
            if progress is not None:
                progress(fi, len(frames))
            depth = read_depth(self.depths[frame], self.scale)
            boxes = _frame_boxes(self.lay, frame, detector, self.cam)
            tk, pairs = _match_frame(boxes, self.true_boxes.get(frame, {}))
            yield frame, depth, boxes, tk, pairs, self.chain.T_base_cam(frame)
        if progress is not None:
            progress(len(frames), len(frames))


def evaluate_dataset(
    dataset: str | os.PathLike[str],
    methods: Sequence[str],
    *,
    camera: Any = None,
    T_ee_cam: np.ndarray | None = None,
    T_base_cam: np.ndarray | None = None,
    detector: str = "labels",
    truth: str = "centre",
    radius_m: float = 0.0375,
    min_valid_ratio: float = 0.3,
    box_filter: Any = None,
    estimator: Mapping[str, Any] | None = None,
    progress: Any = None,
) -> ErrorData:
    """Run localisation with each of ``methods`` on a scene dataset and compare with its truth.

    ``camera`` defaults to the dataset's ``camera.yaml`` (pass a calibrated model to
    include calibration error). With ``T_ee_cam`` (an eye-in-hand result) and the
    dataset's ``robot_poses.csv``, or with ``T_base_cam`` (an eye-to-hand result: a fixed
    camera), points are compared in the base frame — calibration errors then show in the
    localisation error — otherwise in the camera frame. ``detector`` is
    ``labels`` (the dataset's YOLO labels) or ``color`` (the built-in colour detector on
    the RGB images). ``truth``: ``centre`` (default; what a gripper needs), ``surface``
    (the visible surface point) or ``own`` (each estimator against the truth it claims).
    ``box_filter`` and ``estimator`` as in :func:`calibkit.workflows.localize_from_files`.
    """
    import pandas as pd

    from calibkit.localize import estimator_name, locate_boxes

    truth = TRUTH_ALIASES.get(truth, truth)
    _check_run(methods, detector, truth)
    methods = [estimator_name(m) for m in methods]
    run = _SceneRun.open(dataset, camera, T_ee_cam, T_base_cam)
    rows: list[dict[str, Any]] = []
    counts = {m: dict.fromkeys(("true_objects", "detected", "matched", "rejected", "false_positive"), 0) for m in methods}  # fmt: skip
    for frame, depth, boxes, tk, pairs, T in run.frames(detector, progress):
        for m in methods:
            located = locate_boxes(run.cam, depth, boxes, m, T_base_cam=T, radius_m=radius_m, min_valid_ratio=min_valid_ratio,
                                   box_filter=box_filter, **dict(estimator or {}))  # fmt: skip
            c = counts[m]
            c["true_objects"] += len(tk)
            c["detected"] += len(boxes)
            c["false_positive"] += len(boxes) - len(pairs)
            for i_det, j_true in pairs:
                c["matched"] += 1
                r = located[i_det]
                if r.status != "ok":
                    c["rejected"] += 1
                    continue
                rows.append(_scene_row(m, frame, tk[j_true], r, run.truth, truth))
    if not rows:
        raise InputError(
            f"{run.lay.root}: no object was located by any method (nothing to evaluate)"
        )
    df = pd.DataFrame(rows)
    order = [o for o in OCCLUSION_ORDER if o in set(df["occlusion"])]
    order += sorted(set(df["occlusion"]) - set(order))
    df["occlusion"] = pd.Categorical(df["occlusion"], categories=order, ordered=True)
    df["method"] = pd.Categorical(df["method"], categories=list(methods), ordered=True)
    det = pd.DataFrame([{"method": m, **c} for m, c in counts.items()])
    det["missed"] = det["true_objects"] - det["matched"]
    det["located"] = det["matched"] - det["rejected"]
    against = {"centre": "centre", "surface": "visible surface point", "own": "truth each estimator claims"}[truth]  # fmt: skip
    notes = (
        f"points compared in the {'robot base' if run.chain.in_base else 'camera'} frame against the object {against}",
        "rejected boxes (too little depth) and missed objects are counted in the detection table, not in the error statistics",
    )
    return ErrorData(df=df, source=str(run.lay.root), frame=run.chain.frame_name, notes=notes, extra_tables={"detection": det})  # fmt: skip


#: Sweepable estimator options: CLI name → (estimator keyword, factor to SI).
SWEEP_PARAMETERS = {
    "sigma_frac": ("sigma_frac", 1.0),
    "kappa_mm": ("kappa_m", 1e-3),
    "roi_shrink": ("shrink", 1.0),
    "radius_mm": ("radius_m", 1e-3),
    "min_valid_ratio": ("min_valid_ratio", 1.0),
}


def sweep_dataset(
    dataset: str | os.PathLike[str],
    method: str,
    grid: Mapping[str, Sequence[float]],
    *,
    camera: Any = None,
    T_ee_cam: np.ndarray | None = None,
    T_base_cam: np.ndarray | None = None,
    detector: str = "labels",
    truth: str = "centre",
    radius_m: float = 0.0375,
    min_valid_ratio: float = 0.3,
    box_filter: Any = None,
    estimator: Mapping[str, Any] | None = None,
    progress: Any = None,
) -> ParameterSweep:
    """Error of ``method`` over a grid of its options (``grid``: names of
    :data:`SWEEP_PARAMETERS` → values, in their CLI units), every frame read once: the 3D
    RMSE, MAE and median of every combination, and the combination with the lowest RMSE."""
    import itertools

    import pandas as pd

    from calibkit.localize import estimator_name, locate_boxes

    unknown = [k for k in grid if k not in SWEEP_PARAMETERS]
    if unknown:
        raise InputError(
            f"--sweep: unknown parameter {unknown[0]!r}; sweepable: {', '.join(SWEEP_PARAMETERS)}"
        )
    if not 1 <= len(grid) <= 2:
        raise InputError("--sweep: give one or two parameters")
    import inspect

    from calibkit.localize import ESTIMATORS

    est = ESTIMATORS.get(estimator_name(method))
    if est is not None:
        takes = inspect.signature(est).parameters
        unused = [n for n in grid if SWEEP_PARAMETERS[n][0] not in takes]
        if unused:
            raise InputError(
                f"--sweep: {estimator_name(method)} does not use {unused[0]} (a flat sweep); "
                f"it takes: {', '.join(n for n, (k, _) in SWEEP_PARAMETERS.items() if k in takes)}"
            )
    names = list(grid)
    combos = list(itertools.product(*(grid[n] for n in names)))
    if len(combos) > 2500:
        raise InputError(f"--sweep: {len(combos)} combinations; at most 2500")
    truth = TRUTH_ALIASES.get(truth, truth)
    method = estimator_name(method)
    _check_run([method], detector, truth)
    run = _SceneRun.open(dataset, camera, T_ee_cam, T_base_cam)
    base = {"radius_m": radius_m, "min_valid_ratio": min_valid_ratio, **dict(estimator or {})}
    errors: list[list[float]] = [[] for _ in combos]
    for frame, depth, boxes, tk, pairs, T in run.frames(detector, progress):
        for ci, combo in enumerate(combos):
            params = dict(base)
            for n, v in zip(names, combo, strict=True):
                key, k = SWEEP_PARAMETERS[n]
                params[key] = v * k
            located = locate_boxes(
                run.cam, depth, boxes, method, T_base_cam=T, box_filter=box_filter, **params
            )
            for i_det, j_true in pairs:
                r = located[i_det]
                if r.status == "ok":
                    row = _scene_row(method, frame, tk[j_true], r, run.truth, truth)
                    errors[ci].append(
                        float(
                            np.linalg.norm(
                                [row[p] - row[t] for p, t in zip(PRED, TRUTH, strict=True)]
                            )
                        )
                    )
    rows = []
    for combo, e in zip(combos, errors, strict=True):
        ea = 1000 * np.array(e)
        rows.append({**dict(zip(names, combo, strict=True)), "n": len(ea),
                     "rmse_3d_mm": float(np.sqrt(np.mean(ea**2))) if len(ea) else float("nan"),
                     "mae_3d_mm": float(ea.mean()) if len(ea) else float("nan"),
                     "median_3d_mm": float(np.median(ea)) if len(ea) else float("nan")})  # fmt: skip
    table = pd.DataFrame(rows)
    if table["n"].max() == 0:
        raise InputError(f"{run.lay.root}: no object was located at any setting of the sweep")
    best = table.loc[table["rmse_3d_mm"].idxmin()]
    return ParameterSweep(method=method, parameters=tuple(names), table=table,
                          best={n: float(best[n]) for n in names}, best_rmse_mm=float(best["rmse_3d_mm"]),
                          frame=run.chain.frame_name, truth=truth)  # fmt: skip


def _scene_row(
    method: str, frame: str, box: int, r: Any, st: _SceneTruth, truth: str
) -> dict[str, Any]:
    """The error-table row of one located, matched box."""
    ti = st.index[(frame, box)]
    use_surface = truth == "surface" or (truth == "own" and r.truth == "surface")
    tp = st.surface[ti] if use_surface else st.centre[ti]
    pp = r.p_base if r.p_base is not None else r.p_cam
    return {
        "method": method,
        "frame": frame,
        "box": box,
        "occlusion": st.occlusion[ti],
        "occlusion_fraction": st.occlusion_fraction[ti],
        "distance_m": float(np.linalg.norm(st.centre_cam[ti])),
        "truth_kind": "surface" if use_surface else "centre",
        **(
            {"target": st.target[ti], "trial": st.trial[ti]}
            if st.target is not None and st.trial is not None
            else {}
        ),
        **dict(zip(TRUTH, tp, strict=True)),
        **dict(zip(PRED, pp, strict=True)),
        "valid_ratio": r.valid_ratio,
    }


def _match_frame(
    boxes: Sequence[Any], truth: dict[int, np.ndarray]
) -> tuple[list[int], list[tuple[int, int]]]:
    """Sorted true box indices of a frame and the (detection, position in that list) pairs."""
    tk = sorted(truth)
    pairs = match_boxes(
        np.array([b.as_array() for b in boxes]).reshape(-1, 4),
        np.array([truth[k] for k in tk]).reshape(-1, 4),
    )
    return tk, pairs


# --------------------------------------------------------------------------- streams


def evaluate_stream(
    dataset: str | os.PathLike[str],
    methods: Sequence[str],
    *,
    camera: Any = None,
    T_ee_cam: np.ndarray | None = None,
    detector: str = "labels",
    radius_m: float = 0.0375,
    fusion: FusionOptions | None = None,
    progress: Any = None,
) -> ErrorData:
    """Localise every frame of a vibrating stream (``calibkit synth scene --vibration``)
    with each method, fuse the points with the IMU (:func:`calibkit.fusion.fuse_points`)
    and compare every stage with the truth (the targets' centres) in the base frame.
    Group columns: ``method`` and ``stage`` (the ids of :data:`calibkit.fusion.STAGES`
    but ``imu``). Without ``T_ee_cam`` the dataset's true mount is used (a note says so)."""
    import pandas as pd

    from calibkit.fusion import STAGES, fuse_points
    from calibkit.handeye import read_handeye_file
    from calibkit.localize import estimator_name
    from calibkit.pose_io import read_transform_file

    lay = Layout(Path(dataset))
    _check_run(methods, detector, "centre")
    methods = [estimator_name(m) for m in methods]
    notes = []
    if T_ee_cam is None:
        _, T_ee_cam, _ = read_handeye_file(lay / Layout.HANDEYE_TRUTH, kinds=("handeye_truth",), setup="eye-in-hand")  # fmt: skip
        notes.append("frame chain through the dataset's true T_ee_cam (no --handeye given)")
    chain = _chain(lay, T_ee_cam, lambda: None)
    per = _stream_points(lay, methods, camera, chain, detector, radius_m, progress)
    params = fusion if fusion is not None else FusionOptions()
    imu = read_imu_csv(lay / Layout.IMU)
    T_imu_cam = read_transform_file(lay / Layout.T_IMU_CAM, "T_imu_cam")
    shown = [st.id for st in STAGES if st.id != "imu"]
    rows = []
    for m in methods:
        d = per[m]
        if not d["frame"]:
            continue
        order = np.argsort(np.asarray(d["t"]), kind="stable")
        fr, tg = [d["frame"][i] for i in order], [d["target"][i] for i in order]
        t, tru = np.asarray(d["t"])[order], np.array(d["truth"])[order]
        df = fuse_points(fr, t, np.array(d["p"])[order], np.array(d["T"])[order], imu=imu, T_imu_cam=T_imu_cam, params=params)  # fmt: skip
        for stage, S in stage_points(df, window=params.window).items():
            if stage not in shown:
                continue
            for i in np.flatnonzero(np.isfinite(S).all(axis=1)):
                rows.append({"method": m, "stage": stage, "frame": fr[i], "t_s": float(t[i]), "target": tg[i],
                             **dict(zip(TRUTH, tru[i], strict=True)), **dict(zip(PRED, S[i], strict=True))})  # fmt: skip
    if not rows:
        raise InputError(f"{lay.root}: no object was located in the stream (nothing to evaluate)")
    out = pd.DataFrame(rows)
    out["method"] = pd.Categorical(out["method"], categories=list(methods), ordered=True)
    out["stage"] = pd.Categorical(out["stage"], categories=shown, ordered=True)
    lead = "a vibrating stream: per-frame points (raw), a uniform window, the IMU-weighted window and the Kalman filter, against the static targets"
    return ErrorData(df=out, source=str(lay.root), frame="base", notes=(lead, *notes))


def _stream_points(
    lay: Layout,
    methods: Sequence[str],
    camera: Any,
    chain: FrameChain,
    detector: str,
    radius_m: float,
    progress: Any,
) -> dict[str, dict[str, list[Any]]]:
    """Every matched detection of every frame located with each method: frame, time,
    camera-frame point (NaN when rejected), nominal camera pose, target id, true centre."""
    from calibkit.io import read_csv_table
    from calibkit.localize import depth_files, locate_boxes, read_depth

    cam, scale = dataset_camera(lay.root, camera)
    tt = read_csv_table(lay / Layout.TRUTH)
    truth_base = {(f, int(k)): (tg, p) for f, k, tg, p in zip(
        tt.column("frame"), tt.column("box"), tt.column("target"), tt.floats(["x_base_m", "y_base_m", "z_base_m"]), strict=True)}  # fmt: skip
    true_boxes = read_true_boxes(lay.root)
    t_of = read_frame_times(lay / Layout.FRAMES)
    depths = depth_files(lay / Layout.DEPTH)
    frames = sorted(depths)
    per: dict[str, dict[str, list[Any]]] = {m: {k: [] for k in ("frame", "t", "p", "T", "target", "truth")} for m in methods}  # fmt: skip
    for fi, frame in enumerate(frames):
        if progress is not None:
            progress(fi, len(frames))
        depth = read_depth(depths[frame], scale)
        boxes = _frame_boxes(lay, frame, detector, cam)
        tk, pairs = _match_frame(boxes, true_boxes.get(frame, {}))
        Tn = chain.T_base_cam(frame)
        for m in methods:
            located = locate_boxes(cam, depth, boxes, m, radius_m=radius_m)
            for i_det, j_true in pairs:
                r = located[i_det]
                target, p_true = truth_base[(frame, tk[j_true])]
                for k, v in zip(("frame", "t", "p", "T", "target", "truth"), (frame, t_of[frame], r.p_cam if r.status == "ok" else np.full(3, np.nan), Tn, target, p_true), strict=True):  # fmt: skip
                    per[m][k].append(v)
    if progress is not None:
        progress(len(frames), len(frames))
    return per


#: Motion-intensity bins of ``calibkit fuse`` reports: thresholds on δ and their names
#: (δ < 0.8 slight, 0.8 ≤ δ < 2.0 moderate, δ ≥ 2.0 severe — the strawberry-picking paper's).
MOTION_BINS: tuple[float, ...] = (0.8, 2.0)
MOTION_LABELS: tuple[str, ...] = ("slight", "moderate", "severe")


def motion_bin_labels(
    thresholds: Sequence[float], labels: Sequence[str] | None = None
) -> tuple[str, ...]:
    """Names of the bins cut by ascending ``thresholds`` (one more than thresholds):
    ``labels`` when given (checked), the default names for the default bins, else the
    ranges (``δ<0.5``, ``0.5≤δ<1``, ``δ≥1``)."""
    th = [float(v) for v in thresholds]
    if (
        not th
        or any(not np.isfinite(v) or v <= 0 for v in th)
        or any(b <= a for a, b in itertools.pairwise(th))
    ):
        raise InputError(
            f"motion bins {','.join(f'{v:g}' for v in th) or '(none)'}: give ascending positive thresholds on δ, e.g. 0.8,2.0"
        )
    if labels is not None:
        labels = [str(v).strip() for v in labels]
        if (
            len(labels) != len(th) + 1
            or any(not v for v in labels)
            or len(set(labels)) != len(labels)
        ):
            raise InputError(
                f"{len(th)} motion threshold(s) make {len(th) + 1} bins; got {len(labels)} distinct label(s): {','.join(labels)}"
            )
        return tuple(labels)
    if tuple(th) == MOTION_BINS:
        return MOTION_LABELS
    edges = [f"{v:g}" for v in th]
    return (
        f"δ<{edges[0]}",
        *(f"{a}≤δ<{b}" for a, b in itertools.pairwise(edges)),
        f"δ≥{edges[-1]}",
    )


def _stage_errors_mm(
    df: pd.DataFrame, truth: str | os.PathLike[str] | pd.DataFrame, window: int
) -> dict[str, np.ndarray]:
    """Per-row error (n, 3) mm of every stage; tracks matched to the nearest true target."""
    import pandas as pd

    tt = truth if isinstance(truth, pd.DataFrame) else _stream_truth(truth)
    centres = tt.groupby("target")[["x", "y", "z"]].median()
    lookup = {(f, str(k)): np.array([x, y, z]) for f, k, x, y, z in tt[["frame", "target", "x", "y", "z"]].itertuples(index=False)}  # fmt: skip
    raw = df[["raw_x_m", "raw_y_m", "raw_z_m"]].to_numpy()
    truth_p = np.full((len(df), 3), np.nan)
    for tr in np.unique(df["track"][df["track"] >= 0]):
        rows = np.flatnonzero(df["track"].to_numpy() == tr)
        med = np.nanmedian(raw[rows], axis=0)
        k = str(centres.index[int(np.argmin(np.linalg.norm(centres.to_numpy() - med, axis=1)))])
        for r in rows:
            truth_p[r] = lookup.get((df["frame"].iloc[r], k), centres.loc[k].to_numpy() if k in centres.index else np.nan)  # fmt: skip
    return {stage: (P - truth_p) * 1000.0 for stage, P in stage_points(df, window=window).items()}


def _stage_row(E: np.ndarray, object_size_mm: float | None) -> dict[str, Any]:
    from calibkit.metrics import error_statistics

    ok = np.isfinite(E).all(axis=1)
    s = error_statistics(np.linalg.norm(E[ok], axis=1))
    row: dict[str, Any] = {
        "n": int(ok.sum()), "mae_mm": s["mae"], "std_mm": s["std"], "rmse_mm": s["rmse"],
        "max_mm": s["max_abs"],
        **{f"rmse_{a}_mm": float(np.sqrt(np.mean(E[ok, j] ** 2))) if ok.any() else float("nan")
           for j, a in enumerate("xyz")},
    }  # fmt: skip
    if object_size_mm:
        row["rel_mae_pct"] = 100.0 * s["mae"] / object_size_mm
        row["rel_rmse_pct"] = 100.0 * s["rmse"] / object_size_mm
    return row


def stage_errors(
    df: pd.DataFrame,
    truth: str | os.PathLike[str] | pd.DataFrame,
    *,
    frame: str = "base",
    window: int = 10,
    object_size_mm: float | None = None,
) -> pd.DataFrame:
    """Errors of every fusion stage of a :func:`calibkit.fusion.fuse_points` output
    against ground truth (``truth.csv`` of ``calibkit synth scene --vibration``:
    ``frame, target, x_base_m, y_base_m, z_base_m``, or a DataFrame ``frame, target, x, y, z``).

    Each track is matched to the true target nearest to its median raw position; rows
    are compared with that target's position in their frame. Returns one row per stage
    (:data:`calibkit.fusion.STAGES`): ``stage`` (its label), ``stage_id``, ``n``, MAE /
    STD / RMSE / max of the 3D error and the RMSE per axis, mm; with ``object_size_mm``
    also ``rel_mae_pct`` and ``rel_rmse_pct`` (percent of the object size).
    """

    _need_base(frame)
    return _overall_table(_stage_errors_mm(df, truth, window), object_size_mm)


def _overall_table(errs: dict[str, np.ndarray], object_size_mm: float | None) -> pd.DataFrame:
    import pandas as pd

    from calibkit.fusion import STAGE_LABELS

    return pd.DataFrame(
        [
            {"stage": STAGE_LABELS[k], "stage_id": k, **_stage_row(E, object_size_mm)}
            for k, E in errs.items()
        ]
    )


def stage_errors_by_motion(
    df: pd.DataFrame,
    truth: str | os.PathLike[str] | pd.DataFrame,
    *,
    frame: str = "base",
    window: int = 10,
    thresholds: Sequence[float] = MOTION_BINS,
    labels: Sequence[str] | None = None,
    object_size_mm: float | None = None,
) -> pd.DataFrame:
    """:func:`stage_errors` per motion-intensity bin: every row falls in the bin of its
    frame's δ (the ``delta`` column of :func:`calibkit.fusion.fuse_points`; bins cut at
    ascending ``thresholds``, lower edge inclusive). One row per (bin, stage) with
    ``motion`` (the bin's name), ``delta_lo`` / ``delta_hi`` and the columns of
    :func:`stage_errors`; bins without rows are kept with ``n`` = 0. Empty when the
    stream has no IMU (no δ)."""
    import pandas as pd

    _need_base(frame)
    names = motion_bin_labels(thresholds, labels)
    if not _has_delta(df):
        return pd.DataFrame()
    return _motion_table(df, _stage_errors_mm(df, truth, window), thresholds, names, object_size_mm)


def stage_error_tables(
    df: pd.DataFrame,
    truth: str | os.PathLike[str] | pd.DataFrame,
    *,
    frame: str = "base",
    window: int = 10,
    thresholds: Sequence[float] = MOTION_BINS,
    labels: Sequence[str] | None = None,
    object_size_mm: float | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`stage_errors` and :func:`stage_errors_by_motion` together, the truth matched
    and every stage's errors computed once."""
    import pandas as pd

    _need_base(frame)
    names = motion_bin_labels(thresholds, labels)
    errs = _stage_errors_mm(df, truth, window)
    by_motion = (
        _motion_table(df, errs, thresholds, names, object_size_mm)
        if _has_delta(df)
        else pd.DataFrame()
    )
    return _overall_table(errs, object_size_mm), by_motion


def _has_delta(df: pd.DataFrame) -> bool:
    return "delta" in df.columns and bool(np.isfinite(df["delta"].to_numpy(float)).any())


def _motion_table(
    df: pd.DataFrame,
    errs: dict[str, np.ndarray],
    thresholds: Sequence[float],
    names: Sequence[str],
    object_size_mm: float | None,
) -> pd.DataFrame:
    import pandas as pd

    from calibkit.fusion import STAGE_LABELS

    delta = df["delta"].to_numpy(float)
    edges = [0.0, *map(float, thresholds), float("inf")]
    out = []
    for b, name in enumerate(names):
        lo, hi = edges[b], edges[b + 1]
        m = np.isfinite(delta) & (delta >= lo) & (delta < hi)
        for k, E in errs.items():
            out.append(
                {"motion": name, "delta_lo": lo, "delta_hi": hi, "stage": STAGE_LABELS[k], "stage_id": k,
                 **_stage_row(E[m], object_size_mm)}
            )  # fmt: skip
    return pd.DataFrame(out)


def _need_base(frame: str) -> None:
    if frame != "base":
        raise InputError(
            "per-stage errors need base-frame points: give --handeye and --robot-poses"
        )


def _stream_truth(path: str | os.PathLike[str]) -> pd.DataFrame:
    import pandas as pd

    from calibkit.io import read_csv_table

    tab = read_csv_table(path)
    need = ["frame", "target", "x_base_m", "y_base_m", "z_base_m"]
    miss = [c for c in need if c not in tab.header]
    if miss:
        raise InputError(
            f"{tab.source}: missing truth column(s) {', '.join(miss)}; found: {', '.join(tab.header)}"
        )
    tt = pd.DataFrame({"frame": tab.column("frame"), "target": tab.column("target")})
    tt[["x", "y", "z"]] = tab.floats(["x_base_m", "y_base_m", "z_base_m"])
    return tt
