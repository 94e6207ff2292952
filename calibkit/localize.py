"""Depth → 3D: locate detected objects in the camera frame, then carry them to the robot base.


Every estimator takes the camera model, a depth image in metres (``NaN`` = no depth,
aligned to the colour image) and a pixel box ``(x0, y0, x1, y1)`` (inclusive-exclusive,
pixels), and returns a :class:`Estimate`: the 3D point in the camera frame (m), which
truth it estimates (``surface`` — the visible surface, what a tape measure gives — or
``centre`` — the object's centre), and a quality record. Nothing is a per-pixel Python
loop.

* ``center`` — depth at the box centre pixel (the naive baseline; surface).
* ``median`` — median of the valid depths in the box; rejected when fewer than
  ``min_valid_ratio`` (30 %) of its pixels have depth (surface).
* ``roi_median`` — the same inside the box shrunk by ``shrink`` about its centre (surface).
* ``weighted_centroid`` — weights ``exp(−r²/(2σ²)) · exp(−|d − d̄|/κ)``, weighted mean of
  the back-projected pixels (surface). As published: d̄ the **mean** of the valid depths
  (``depth_reference="median"`` for the median), σ = ``sigma_frac`` (0.25) of the box
  width, κ = ``kappa_m`` (25 mm).
* ``sphere`` (calibkit's) — splits the box's depths into surfaces at depth gaps, keeps the
  surface that is large and central and fits a sphere of the prior radius to it (robust
  Gauss–Newton with a radius prior), returning the *centre*: an occluder in front is
  another surface and is dropped; the fit recovers the centre hidden one radius behind the
  visible skin.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from calibkit.camera import CameraModel
from calibkit.errors import InputError
from calibkit.frames import FrameChain
from calibkit.results import LocalizationResult, Located

__all__ = [
    "ESTIMATORS",
    "BoxFilter",
    "Estimate",
    "Located",
    "depth_files",
    "depth_from_uint16",
    "estimate",
    "estimator_name",
    "locate_boxes",
    "locate_frames",
    "read_depth",
    "to_base",
]


@dataclass(frozen=True)
class Estimate:
    """A located object. ``p_cam`` is NaN when ``status == 'rejected'``."""

    p_cam: np.ndarray
    status: str
    valid_ratio: float
    truth: str  # "surface" | "centre"
    reason: str = ""
    spread_m: float = float("nan")
    extra: dict[str, Any] = field(default_factory=dict)


def depth_from_uint16(raw: np.ndarray, scale_m_per_unit: float) -> np.ndarray:
    """uint16 depth (0 = no depth) → float32 metres with NaN holes."""
    if raw.dtype != np.uint16:
        raise InputError(f"expected a uint16 depth image, got {raw.dtype}")
    if not scale_m_per_unit > 0:
        raise InputError(f"depth scale must be positive, got {scale_m_per_unit}")
    d = raw.astype(np.float32) * np.float32(scale_m_per_unit)
    d[raw == 0] = np.nan
    return d


def _box_window(depth: np.ndarray, box: npt.ArrayLike) -> tuple[int, int, int, int]:
    """The box as integer pixel bounds clipped to the image (x1, y1 exclusive)."""
    h, w = depth.shape
    x0, y0, x1, y1 = (float(v) for v in np.asarray(box, dtype=float).reshape(4))
    if not (all(map(math.isfinite, (x0, y0, x1, y1))) and x1 > x0 and y1 > y0):
        raise InputError(f"box {[x0, y0, x1, y1]} is empty or not finite")
    if x1 <= 0 or y1 <= 0 or x0 >= w or y0 >= h:
        raise InputError(f"box {[x0, y0, x1, y1]} lies outside the {w}x{h} image")
    return (
        max(0, math.floor(x0)),
        max(0, math.floor(y0)),
        min(w, math.ceil(x1)),
        min(h, math.ceil(y1)),
    )


def box_centre(box: npt.ArrayLike) -> np.ndarray:
    """The centre of boxes ``(..., 4)`` = x0, y0, x1, y1 in pixel coordinates (u, v).

    Boxes are in *edge* coordinates, as detectors write them (YOLO's cx·W, an xyxy box):
    the image spans [0, W] × [0, H] and pixel (u, v) covers [u, u + 1] × [v, v + 1], so a
    box holds the pixels floor(x0) … ceil(x1) − 1. calibkit's pixel coordinates put the
    centre of the top-left pixel at (0, 0): the box's centre is its edge midpoint − 0.5
    (a box over pixels 10 … 19 is centred on 14.5, not 15)."""
    b = np.asarray(box, float)
    return 0.5 * (b[..., :2] + b[..., 2:]) - 0.5


def _box_pixels(
    depth: np.ndarray, box: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int, int, int]]:
    """Integer box clipped to the image, pixel grids (u, v) and depths inside it."""
    X0, Y0, X1, Y1 = _box_window(depth, box)
    vv, uu = np.mgrid[Y0:Y1, X0:X1]
    return uu.astype(float), vv.astype(float), depth[Y0:Y1, X0:X1], (X0, Y0, X1, Y1)


def _reject(reason: str, ratio: float, truth: str) -> Estimate:
    return Estimate(np.full(3, np.nan), "rejected", ratio, truth, reason)


def est_center(camera: CameraModel, depth: np.ndarray, box: npt.ArrayLike, **_: Any) -> Estimate:
    _, _, d, _ = _box_pixels(depth, box)
    ratio = float(np.mean(np.isfinite(d)))
    uc, vc = box_centre(box)
    z = depth[
        int(np.clip(round(vc), 0, depth.shape[0] - 1)),
        int(np.clip(round(uc), 0, depth.shape[1] - 1)),
    ]
    if not np.isfinite(z) or z <= 0:
        return _reject("no depth at the box centre", ratio, "surface")
    return Estimate(camera.unproject([uc, vc], z), "ok", ratio, "surface")


def _median_in(
    camera: CameraModel, depth: np.ndarray, box: np.ndarray, min_valid_ratio: float, truth: str
) -> Estimate:
    _, _, d, _ = _box_pixels(depth, box)
    ok = np.isfinite(d) & (d > 0)
    ratio = float(ok.mean())
    if ratio < min_valid_ratio:
        return _reject(
            f"only {100 * ratio:.0f} % of the box has depth (< {100 * min_valid_ratio:.0f} %)",
            ratio,
            truth,
        )
    z = float(np.median(d[ok]))
    uc, vc = box_centre(box)
    mad = float(np.median(np.abs(d[ok] - z)))
    return Estimate(camera.unproject([uc, vc], z), "ok", ratio, truth, spread_m=1.4826 * mad)


def est_median(
    camera: CameraModel,
    depth: np.ndarray,
    box: npt.ArrayLike,
    *,
    min_valid_ratio: float = 0.3,
    **_: Any,
) -> Estimate:
    return _median_in(camera, depth, np.asarray(box, float), min_valid_ratio, "surface")


def est_roi_median(
    camera: CameraModel,
    depth: np.ndarray,
    box: npt.ArrayLike,
    *,
    shrink: float = 0.5,
    min_valid_ratio: float = 0.3,
    **_: Any,
) -> Estimate:
    b = np.asarray(box, float)
    c = 0.5 * (b[:2] + b[2:])
    half = 0.5 * shrink * (b[2:] - b[:2])
    return _median_in(
        camera, depth, np.concatenate([c - half, c + half]), min_valid_ratio, "surface"
    )


#: The weighted centroid's published constants: depth decay κ (m) and the spatial σ as
#: a fraction of the box width.
WC_KAPPA_M = 0.025
WC_SIGMA_FRAC = 0.25


def est_weighted_centroid(
    camera: CameraModel,
    depth: np.ndarray,
    box: npt.ArrayLike,
    *,
    kappa_m: float = WC_KAPPA_M,
    sigma_frac: float = WC_SIGMA_FRAC,
    depth_reference: str = "mean",
    min_valid_ratio: float = 0.3,
    **_: Any,
) -> Estimate:
    _weighted_centroid_check(kappa_m, sigma_frac, depth_reference)
    b = np.asarray(box, float).reshape(1, 4)
    win = np.array([_box_window(depth, b[0])], dtype=np.int64)
    return _wc_group(camera, depth, b, win, kappa_m, sigma_frac, min_valid_ratio,
                     median=depth_reference == "median")[0]  # fmt: skip


def _weighted_centroid_check(kappa_m: float, sigma_frac: float, depth_reference: str) -> None:
    if depth_reference not in ("mean", "median"):
        raise InputError(f"depth reference {depth_reference!r}: use mean (as published) or median")
    if not (kappa_m > 0 and sigma_frac > 0):
        raise InputError(f"kappa ({kappa_m}) and sigma ({sigma_frac}) must be positive")


def weighted_centroid_many(
    camera: CameraModel,
    depth: np.ndarray,
    boxes: np.ndarray,
    *,
    kappa_m: float = WC_KAPPA_M,
    sigma_frac: float = WC_SIGMA_FRAC,
    min_valid_ratio: float = 0.3,
) -> list[Estimate]:
    """:func:`est_weighted_centroid` (mean depth reference) of many boxes (k, 4) of one
    frame at once, the same numbers (to 1e-12 relative): the windows are gathered into
    one array padded to the largest box of a size group, so the per-box work is a few
    whole-array operations instead of ~25 small ones (3-4x faster at 20 boxes). Every box
    must lie (partly) in the image: :func:`_box_window` of each is the caller's check."""
    _weighted_centroid_check(kappa_m, sigma_frac, "mean")
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    win = np.array([_box_window(depth, b) for b in boxes], dtype=np.int64).reshape(-1, 4)
    return _wc_windows(camera, depth, boxes, win, kappa_m, sigma_frac, min_valid_ratio)


def _wc_windows(
    camera: CameraModel,
    depth: np.ndarray,
    boxes: np.ndarray,
    win: np.ndarray,
    kappa_m: float,
    sigma_frac: float,
    min_valid_ratio: float,
    *,
    median: bool = False,
) -> list[Estimate]:
    """:func:`weighted_centroid_many` of boxes whose windows (k, 4) are known: one padded
    group while padding at most triples the work, else groups of areas within 2x."""
    area = (win[:, 2] - win[:, 0]) * (win[:, 3] - win[:, 1])
    padded = len(win) * int((win[:, 3] - win[:, 1]).max()) * int((win[:, 2] - win[:, 0]).max())
    if padded <= 3 * int(area.sum()):
        return _wc_group(camera, depth, boxes, win, kappa_m, sigma_frac, min_valid_ratio,
                         median=median)  # fmt: skip
    out: list[Estimate | None] = [None] * len(boxes)
    order = np.argsort(area, kind="stable")
    start = 0
    while start < len(order):
        stop = start + 1
        while stop < len(order) and area[order[stop]] <= 2 * area[order[start]]:
            stop += 1
        idx = order[start:stop]
        for i, e in zip(idx, _wc_group(camera, depth, boxes[idx], win[idx], kappa_m,
                                       sigma_frac, min_valid_ratio, median=median), strict=True):  # fmt: skip
            out[int(i)] = e
        start = stop
    return cast(list[Estimate], out)


def _wc_group(
    camera: CameraModel,
    depth: np.ndarray,
    b: np.ndarray,
    win: np.ndarray,
    kappa_m: float,
    sigma_frac: float,
    min_valid_ratio: float,
    *,
    median: bool = False,
) -> list[Estimate]:
    """The weighted centroid of boxes ``b`` (k, 4) with windows ``win`` (k, 4): each
    window an (Hm, Wm) slice of the depth and of the ray-moment grid, padded to the
    group's largest box and masked. Pixels without depth (NaN compares False) or without
    a ray (0 in the moment grid's last column, e.g. beyond a fisheye's field) carry no
    weight. Weights are float32 (the depth's own precision; SIMD exp), sums float64.
    ``median``: the depth reference is each box's median depth, not its mean."""
    f32 = np.float32
    X0, Y0, X1, Y1 = win.T
    hs, ws = Y1 - Y0, X1 - X0
    Hm, Wm = int(hs.max()), int(ws.max())
    h, w = depth.shape
    # Each box's window is an (Hm, Wm) slice, shifted inward where it would leave the
    # image; the pixels outside the box itself are masked.
    sy, sx = np.minimum(Y0, h - Hm), np.minimum(X0, w - Wm)
    rows = sy[:, None] + np.arange(Hm)  # (k, Hm) image rows of the slices
    cols = sx[:, None] + np.arange(Wm)
    inside = ((rows >= Y0[:, None]) & (rows < Y1[:, None]))[:, :, None] & (
        (cols >= X0[:, None]) & (cols < X1[:, None])
    )[:, None, :]
    grid = camera.ray_moments_grid
    D = np.stack([depth[y : y + Hm, x : x + Wm] for y, x in zip(sy, sx, strict=True)])
    G = np.stack([grid[y : y + Hm, x : x + Wm] for y, x in zip(sy, sx, strict=True)])
    ok = (D > 0) & inside
    if not camera.normalized_grid_finite:
        ok &= G[..., 2] > 0
    n_ok = np.count_nonzero(ok, axis=(1, 2))
    ratio = n_ok / (hs * ws)
    dz = np.where(ok, D, f32(0.0)).astype(f32, copy=False)
    dbar = dz.sum(axis=(1, 2), dtype=np.float64) / np.maximum(n_ok, 1)
    if median:
        dbar = np.array([float(np.median(D[j][ok[j]])) if n_ok[j] else 0.0 for j in range(len(b))])
    uc, vc = box_centre(b).T
    sigma = sigma_frac * (b[:, 2] - b[:, 0])
    wu = np.exp(-((cols - uc[:, None]) ** 2) / (2 * sigma[:, None] ** 2)).astype(f32)
    wv = np.exp(-((rows - vc[:, None]) ** 2) / (2 * sigma[:, None] ** 2)).astype(f32)
    wt = np.exp(np.abs(dz - dbar.astype(f32)[:, None, None]) * f32(-1.0 / kappa_m))
    wt *= wv[:, :, None]
    wt *= wu[:, None, :]
    wt *= ok
    wz = (wt * dz).astype(np.float64)
    sw = wt.sum(axis=(1, 2), dtype=np.float64)
    k = len(b)
    m1 = (wz.reshape(k, 1, -1) @ G.reshape(k, -1, 3))[:, 0]  # Σ w z (x, y, x² + y² + 1)
    sz = wz.sum(axis=(1, 2))
    second = np.einsum("kij,kij,kij->k", wz, dz, G[..., 2])  # Σ w z² (x² + y² + 1)
    res = []
    for j in range(k):
        if ratio[j] < min_valid_ratio or n_ok[j] == 0:
            res.append(_reject(
                f"only {100 * ratio[j]:.0f} % of the box has depth (< {100 * min_valid_ratio:.0f} %)",
                float(ratio[j]), "surface"))  # fmt: skip
            continue
        p = np.array([m1[j, 0], m1[j, 1], sz[j]]) / sw[j]
        spread = float(np.sqrt(max(second[j] / sw[j] - float(p @ p), 0.0)))
        res.append(Estimate(p, "ok", float(ratio[j]), "surface", spread_m=spread))
    return res


#: Weight of the curvature evidence (plane-fit residual / sphere-fit residual) in the
#: choice between surfaces of :func:`est_sphere`.
CURVATURE_WEIGHT = 1.0
#: A surface whose plane-fit residual is below this multiple of its sphere-fit residual is
#: flat (a leaf, a box side); :func:`est_sphere` prefers any curved surface to it.
PLANAR_RATIO = 1.5


def _surfaces(d: np.ndarray, ok: np.ndarray, gap_m: float | None) -> tuple[np.ndarray, int]:
    """The box's depth split into surfaces: 4-connected regions (labels 1..n, 0 on the
    jumps between them) and their count."""
    import cv2

    # Surfaces = 4-connected regions without depth jumps. Jumps are found on the 3x3
    # median of the depth (edges kept, noise σ about halved), so that noisy neighbours
    # along a fruit/leaf boundary only 2 cm apart do not bridge the two surfaces:
    # neighbours differing by more than `gap` (default max(6 mm, 2√2 σ of the raw depth
    # noise)) are boundaries.

    ds = cv2.medianBlur(np.where(ok, d, 0.0).astype(np.float32), 3)
    # where most neighbours have no depth the 3x3 median is 0: keep the raw depth there
    ds = np.where(ds > 0, ds, d).astype(np.float32)
    ds[~ok] = np.nan
    # Invalid pixels (sensor holes, bands at depth edges) take the depth of their nearest
    # valid pixel for the jump test only: scattered holes must not cut a fruit's surface
    # into fragments, while a hole between fruit and leaf still holds the jump between them.
    # (OpenCV's distance transform labels every valid pixel, in raster order, and each
    # pixel with its nearest one: 3x faster than scipy's for these small boxes)
    _, nearest = cv2.distanceTransformWithLabels(
        (~ok).astype(np.uint8), cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL
    )
    ds = ds[ok][nearest - 1] if ok.any() else ds
    dz_u = np.abs(np.diff(ds, axis=1))
    dz_v = np.abs(np.diff(ds, axis=0))
    # Depth noise from second differences (they cancel the surface slope): var = 6 σ².
    d2 = np.abs(d[:, :-2] - 2 * d[:, 1:-1] + d[:, 2:])
    d2 = d2[np.isfinite(d2)]
    sigma_z = (
        1.4826 * float(np.partition(d2, d2.size // 2)[d2.size // 2]) / np.sqrt(6)
        if d2.size
        else 0.003
    )
    gap = gap_m if gap_m is not None else max(0.006, 2 * np.sqrt(2) * sigma_z)
    jump = np.zeros(d.shape, dtype=bool)
    ju = ~(dz_u <= gap)
    jv = ~(dz_v <= gap)
    jump[:, :-1] |= ju
    jump[:, 1:] |= ju
    jump[:-1, :] |= jv
    jump[1:, :] |= jv
    n_lab, regions = cv2.connectedComponents((~jump).astype(np.uint8), connectivity=4)
    n_regions = int(n_lab) - 1  # label 0: the boundary pixels
    return regions, n_regions


def est_sphere(
    camera: CameraModel,
    depth: np.ndarray,
    box: npt.ArrayLike,
    *,
    radius_m: float = 0.035,
    radius_sigma_m: float | None = None,
    gap_m: float | None = None,
    min_valid_ratio: float = 0.05,
    min_points: int = 30,
    background_gap_m: float = 0.25,
    max_fit_points: int = 120,
    **_: Any,
) -> Estimate:
    """Centre of a roughly spherical object (fruit) of prior radius ``radius_m``.

    1. Back-project the valid pixels of the box.
    2. Split the box into surfaces: connected regions without depth jumps larger than
       ``gap_m`` (default max(1 cm, 5 robust σ of neighbour differences)); the occluder
       in front and the background behind are surfaces of their own.
    3. Fit a sphere to each surface (Gauss–Newton on ``|p − c| − r`` with Huber weights
       and a prior ``r ~ N(radius_m, radius_sigma_m²)``, default σ = 25 % of the radius,
       starting one radius behind the surface) and keep the most sphere-like one (residual
       and radius against the prior); the far background is a candidate only when alone.
    """
    b = np.asarray(box, float)
    uu, vv, d, _ = _box_pixels(depth, b)
    ok = np.isfinite(d) & (d > 0)
    ratio = float(ok.mean())
    if ratio < min_valid_ratio or ok.sum() < min_points:
        return _reject(
            f"only {int(ok.sum())} pixels ({100 * ratio:.0f} %) of the box have depth",
            ratio,
            "centre",
        )
    regions, n_regions = _surfaces(d, ok, gap_m)
    u, v, z = uu[ok], vv[ok], d[ok].astype(float)
    labels = regions[ok] - 1  # -1: boundary pixels, left out
    s_r = radius_sigma_m if radius_sigma_m is not None else 0.25 * radius_m
    W, H = b[2] - b[0], b[3] - b[1]
    best: tuple[float, np.ndarray, float, float, int, bool] | None = None
    counts = np.bincount(labels + 1, minlength=n_regions + 1)[1:]  # labels -1 (boundaries) dropped
    big = [int(lab) for lab in np.nonzero(counts >= min_points)[0]]
    # Background: regions more than `background_gap_m` behind the nearest region that holds
    # at least a tenth of the box's depth pixels.
    sizes = {lab: int(counts[lab]) for lab in big}
    zsum = np.bincount(labels + 1, weights=z, minlength=n_regions + 1)[1:]
    meds = {
        lab: float(zsum[lab] / counts[lab]) for lab in big
    }  # region mean depth (regions are smooth)
    substantial = [lab for lab in big if sizes[lab] >= 0.1 * ok.sum()]
    if substantial:
        # Background = far behind the nearest substantial surface *and* filling the box's
        # corners (the box hugs the object, so its corners show what lies behind it); a
        # fruit behind a neighbour's leaf is far too, but sits inside the box.
        z_near = min(meds[lab] for lab in substantial)
        hh, ww = regions.shape
        ch, cw = max(2, hh // 8), max(2, ww // 8)
        corners = [regions[:ch, :cw], regions[:ch, -cw:], regions[-ch:, :cw], regions[-ch:, -cw:]]

        def at_corners(lab: int) -> int:
            return sum(bool(np.any(c == lab + 1)) for c in corners)

        # An object of about the prior radius showing this box cannot be farther than
        # 1.6 · 2 R f / (box size) (the same bound the fits are held to below): a surface
        # beyond it is background even when the nearest surface is a neighbour's leaf.
        z_far = 1.6 * 2 * radius_m * camera.fx / max(W, H, 1.0)
        fg = [
            lab
            for lab in big
            if meds[lab] <= z_far
            and (
                meds[lab] <= z_near + background_gap_m
                or at_corners(lab) < 2
                or meds[lab] <= z_far / 1.6
            )
        ]
        big = fg or big
    # Fragments (a few dozen pixels fit any small sphere) are not candidates.
    if big:
        largest = max(sizes[lab] for lab in big)
        big = [lab for lab in big if sizes[lab] >= 0.15 * largest]
    X0, Y0 = int(uu[0, 0]), int(vv[0, 0])
    grid = camera.normalized_grid[Y0 : Y0 + d.shape[0], X0 : X0 + d.shape[1]][ok]
    cands = []
    finite_grid = np.isfinite(grid).all(axis=1)
    for lab in big:
        m = labels == lab
        idx = np.flatnonzero(m & finite_grid)
        if len(idx) >= min_points:
            n_full = len(idx)
            # an even subsample of at least max_fit_points (under 2x that): plenty for 4
            # unknowns, and enough for the curvature test on a small fruit's cap
            idx = idx[:: max(1, n_full // max_fit_points)]
            cands.append((m, _back_project(grid, z, idx), n_full))
    fits = _fit_spheres([P for _, P, _ in cands], radius_m, s_r)
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    for (m, P, n_full), fit in zip(cands, fits, strict=True):
        if fit is None:
            continue
        c, r, noise = fit
        if not _expected_radius(r, radius_m):
            continue  # not an object of the expected size (a wall, a leaf, a fragment)
        # The box is the visible part of the object, so no larger than its silhouette: an
        # object of about the prior radius cannot lie farther than 2 R f / (box size)
        # (1.6x for radius and box errors) — a patch of the wall behind it does.
        if c[2] > 1.6 * 2 * radius_m * camera.fx / max(W, H, 1.0):
            continue
        # The centre must project near the box and lie within a radius or two behind the surface.
        # (pinhole: a tolerance of half a box does not need the distortion model)
        uv_c = (fx * c[0] / c[2] + cx, fy * c[1] / c[2] + cy) if c[2] > 0 else (np.nan, np.nan)
        z_surf = float(np.partition(P[:, 2], len(P) // 2)[len(P) // 2])
        if not (
            np.all(np.isfinite(uv_c))
            and b[0] - 0.5 * W <= uv_c[0] <= b[2] + 0.5 * W
            and b[1] - 0.5 * H <= uv_c[1] <= b[3] + 0.5 * H
            and z_surf - 0.5 * r <= c[2] <= z_surf + 2.5 * r
        ):
            continue
        # A sphere's centre is one radius from every point of its surface: a centre beyond
        # 1.5 radii of the surface it was fitted to (a box face, a wall) is no sphere's.
        if float(np.median(np.linalg.norm(P - c, axis=1))) > 1.5 * max(radius_m, r):
            continue
        # Score: how sphere-like the surface is (residual σ, radius against the prior), and
        # how much of the box it spans (the detector drew the box around the object's
        # visible part; a leaf or a neighbour's occluder reaching into the box covers a
        # corner of it). A small flat patch fits any sphere within the noise, so coverage
        # decides between sphere-like candidates.
        span_u = (u[m].max() - u[m].min() + 1) / W
        span_v = (v[m].max() - v[m].min() + 1) / H
        coverage = float(np.clip(span_u * span_v, 1e-3, 1.0))
        # Curvature evidence: a leaf or a box side is flat, so a plane fits it about as
        # well as the sphere does; fruit is curved and a plane leaves a large residual.
        Q = P - P.mean(axis=0)
        plane_rms = float(np.sqrt(max(float(np.linalg.eigvalsh(Q.T @ Q)[0]), 0.0) / len(Q)))
        curved = float(np.clip(plane_rms / max(noise, 1e-5), 1.0, 20.0))
        cost = (
            np.log(noise)
            + 0.5 * ((r - radius_m) / s_r) ** 2
            - 0.1 * np.log(n_full)
            - 2.0 * np.log(coverage)
            - CURVATURE_WEIGHT * np.log(curved)
        )
        # A surface a plane explains about as well as the sphere is a leaf (or a box side):
        # it competes only with other flat surfaces (a small fruit cap can be nearly flat).
        flat = curved < PLANAR_RATIO
        if best is None or (best[5] and not flat) or (best[5] == flat and cost < best[0]):
            best = (float(cost), c, r, noise, n_full, flat)
    if best is None:
        return _reject(
            "no surface with enough depth pixels in the box fits a sphere", ratio, "centre"
        )
    _, c, r, noise, n_pts, flat = best
    if flat:
        return _reject(
            "only flat surfaces in the box (leaves, a box side): no curved surface of the "
            f"object's size ({1000 * radius_m:.0f} mm radius) to fit",
            ratio,
            "centre",
        )
    idx = np.flatnonzero(finite_grid)
    stride = max(1, len(idx) // (4 * GROW_MAX_POINTS))  # an even sample of the box is enough
    P_all = _back_project(grid, z, idx[::stride])
    c, r, noise, n_pts = _grow_sphere(P_all, c, r, noise, n_pts, radius_m, s_r, stride=stride)
    return Estimate(
        c,
        "ok",
        ratio,
        "centre",
        spread_m=noise,
        extra={
            "radius_m": float(r),
            "surface_points": n_pts,
            "surfaces": int(n_regions),
            "flat": bool(flat),
        },
    )


def _fit_spheres(
    Ps: list[np.ndarray], radius_m: float, s_r: float, *, iterations: int = 6
) -> list[tuple[np.ndarray, float, float] | None]:
    """Robust Gauss–Newton sphere fits with a radius prior, all surfaces of a box at once
    (padded to the largest; one batched 4x4 solve per iteration — for these small fits the
    call overhead, not the arithmetic, is the cost). Per surface: (centre, radius, residual
    σ) or None. Each starts one radius behind the surface's median point, Huber weights at
    2 σ, the prior ``r ~ N(radius_m, s_r²)``; a fit stops when its step is below 5 % of its
    noise (a fraction of a mm)."""
    m = len(Ps)
    if m == 0:
        return []
    N = max(len(P) for P in Ps)
    X = np.zeros((m, N, 3))
    mask = np.zeros((m, N))
    med = np.empty((m, 3))
    for i, P in enumerate(Ps):
        X[i, : len(P)] = P
        mask[i, : len(P)] = 1.0
        med[i] = np.partition(P, len(P) // 2, axis=0)[len(P) // 2]
    ray = med / np.linalg.norm(med, axis=1, keepdims=True)
    c = med + radius_m * ray
    r = np.full(m, radius_m)
    X[mask == 0] = med[np.nonzero(mask == 0)[0]]  # padding: harmless points with weight 0

    def resid(c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        diff = X - c[:, None, :]
        dist = np.sqrt(np.einsum("mni,mni->mn", diff, diff))
        return diff, dist, dist - r[:, None]

    def mad(e: np.ndarray) -> np.ndarray:
        return np.array([
            max(1.4826 * float(np.partition(np.abs(e[i, : len(P)]), len(P) // 2)[len(P) // 2]), 1e-4)
            for i, P in enumerate(Ps)
        ])  # fmt: skip

    diff, dist, e = resid(c, r)
    noise = mad(e)
    live = np.ones(m, bool)
    J = np.empty((m, N, 4))
    J[:, :, 3] = -1.0
    prior = np.zeros((m, 4, 4))
    for _ in range(iterations):
        k = 2.0 * noise
        w = mask * np.minimum(1.0, k[:, None] / np.maximum(np.abs(e), 1e-12))
        J[:, :, :3] = -diff / np.maximum(dist, 1e-12)[:, :, None]
        Jw = J * w[:, :, None]
        JwT = Jw.transpose(0, 2, 1)
        A = JwT @ J  # (batched matmul: einsum is 10x slower on these shapes)
        g = (JwT @ e[:, :, None])[:, :, 0]
        pw = (noise / s_r) ** 2
        prior[:, 3, 3] = pw
        A = A + prior
        g[:, 3] += (r - radius_m) * pw
        try:
            step = -np.linalg.solve(A, g[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            return [_fit_one(P, radius_m, s_r) for P in Ps] if m > 1 else [None]
        step[~live] = 0.0
        c, r = c + step[:, :3], r + step[:, 3]
        diff, dist, e = resid(c, r)
        sw = w.sum(axis=1)
        noise = np.maximum(np.sqrt((w * e * e).sum(axis=1) / np.maximum(sw, 1e-300)), 1e-4)
        live &= np.einsum("mi,mi->m", step, step) >= (0.05 * noise) ** 2
        if not live.any():
            break
    noise = mad(e)
    out: list[tuple[np.ndarray, float, float] | None] = []
    for i in range(m):
        ci, ri = c[i], float(r[i])
        if not (np.isfinite(ci).all() and 0 < ri < 4 * radius_m):
            out.append(None)
            continue
        if np.dot(ci, ray[i]) < np.dot(
            med[i], ray[i]
        ):  # the centre lies behind the visible surface
            ci = med[i] + ri * ray[i]
        out.append((ci, ri, float(noise[i])))
    return out


def _back_project(grid: np.ndarray, z: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Camera-frame points (k, 3) of the pixels ``idx``: normalised rays ``grid`` (x, y per
    pixel) times depth ``z``."""
    P = np.empty((len(idx), 3))
    P[:, :2] = grid[idx] * z[idx, None]
    P[:, 2] = z[idx]
    return P


def _expected_radius(r: float, radius_m: float) -> bool:
    """A fitted radius of an object of prior radius ``radius_m`` (0.6x to 1.6x)."""
    return 0.6 * radius_m <= r <= 1.6 * radius_m


#: Points a sphere is refined on (an even subsample of its inliers): the limb pins the
#: radius with a few hundred; more only costs time.
GROW_MAX_POINTS = 400


def _grow_sphere(
    P: np.ndarray,
    c: np.ndarray,
    r: float,
    noise: float,
    n_pts: int,
    radius_m: float,
    s_r: float,
    *,
    stride: int = 1,
) -> tuple[np.ndarray, float, float, int]:
    """Refit a chosen sphere on every point of the box it explains (within 3 σ, at least
    1.5 mm). The surface split cuts an unoccluded fruit's limb (its depth is steep) off its
    cap, and a cap alone leaves the radius — hence the centre's depth — to the prior: 1 box
    in 15 came out 13 mm deep. The limb's pixels pin it. The refit is kept when it stays a
    sphere of the expected size; occluders and background are not inliers of the fruit.
    ``P`` is every ``stride``-th point of the box; ``n_pts`` counts the chosen surface's."""
    res = np.abs(np.linalg.norm(P - c, axis=1) - r)
    inl = np.flatnonzero(res < max(3.0 * noise, 0.0015))
    if len(inl) * stride <= n_pts or len(inl) < 30:
        return c, r, noise, n_pts
    sel = inl[:: max(1, len(inl) // GROW_MAX_POINTS)]
    fit = _fit_spheres([P[sel]], radius_m, s_r)[0]
    if fit is None or not _expected_radius(fit[1], radius_m):
        return c, r, noise, n_pts
    return fit[0], fit[1], fit[2], len(inl) * stride


def _fit_one(P: np.ndarray, radius_m: float, s_r: float) -> tuple[np.ndarray, float, float] | None:
    """One surface alone (when a batched solve met a singular system)."""
    try:
        return _fit_spheres([P], radius_m, s_r)[0]
    except np.linalg.LinAlgError:
        return None


ESTIMATORS: dict[str, Callable[..., Estimate]] = {
    "center": est_center,
    "median": est_median,
    "roi_median": est_roi_median,
    "weighted_centroid": est_weighted_centroid,
    "sphere": est_sphere,
}


#: Other spellings accepted for estimator names.
ESTIMATOR_ALIASES = {
    "centre": "center",
    "weighted-centroid": "weighted_centroid",
    "roi-median": "roi_median",
}


def estimator_name(method: str) -> str:
    """The estimator's name in :data:`ESTIMATORS` for ``method`` or one of its aliases
    (``centre`` for ``center``); unknown names come back unchanged."""
    return ESTIMATOR_ALIASES.get(method, method)


def estimate(
    method: str, camera: CameraModel, depth: np.ndarray, box: npt.ArrayLike, **params: Any
) -> Estimate:
    """Run estimator ``method`` (see :data:`ESTIMATORS`) on one box.

    Raises
    ------
    InputError
        Unknown method, depth image size different from the camera's, a box outside
        the image. A box without enough depth is *rejected* (status and reason), not an error.
    """
    method = estimator_name(method)
    if method not in ESTIMATORS:
        raise InputError(f"unknown estimator {method!r}; use one of {', '.join(ESTIMATORS)}")
    if depth.shape != (camera.height, camera.width):
        raise InputError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]}, the camera is {camera.width}x{camera.height}"
        )
    return ESTIMATORS[method](camera, depth, box, **params)


def to_base(
    p_cam: npt.ArrayLike,
    *,
    T_base_cam: np.ndarray | None = None,
    T_base_ee: np.ndarray | None = None,
    T_ee_cam: np.ndarray | None = None,
) -> np.ndarray:
    """Camera-frame points (..., 3) → base frame, eye-to-hand (``T_base_cam``) or
    eye-in-hand (``T_base_ee`` at capture time and ``T_ee_cam``)."""
    from calibkit.geometry import transform_points

    if T_base_cam is None:
        if T_base_ee is None or T_ee_cam is None:
            raise InputError(
                "give T_base_cam (eye-to-hand) or T_base_ee and T_ee_cam (eye-in-hand)"
            )
        T_base_cam = T_base_ee @ T_ee_cam
    return transform_points(T_base_cam, p_cam)


# --------------------------------------------------------------------------- files and frames


def depth_files(spec: Path) -> dict[str, Path]:
    """Depth images of a folder (or one file) by frame name (file stem)."""
    if spec.is_dir():
        files = sorted(
            p for p in spec.iterdir() if p.suffix.lower() in (".png", ".tif", ".tiff", ".npy")
        )
        if not files:
            raise InputError(f"{spec}: no depth images (.png uint16, .tif, .npy float metres)")
        return {p.stem: p for p in files}
    if spec.exists():
        return {spec.stem: spec}
    raise InputError(f"{spec}: no such depth file or folder")


#: Plausible depths of an RGB-D sensor, m: a median valid depth outside this range is a
#: unit error (millimetres read as metres, or the wrong --depth-scale-m-per-unit).
DEPTH_RANGE_M = (0.02, 20.0)


def _read_npy_depth(path: Path) -> np.ndarray:
    """A ``.npy`` depth array: 2-D float metres; pickled arrays are refused (loading one
    runs code from the file)."""
    from calibkit.imagefiles import MAX_PIXELS

    try:
        d = np.load(path, mmap_mode="r", allow_pickle=False)
    except ValueError as exc:
        if "pickle" in str(exc) or "Python objects" in str(exc):
            raise InputError(
                f"{path}: a pickled .npy (object array) is refused; save float metres with np.save"
            ) from None
        raise InputError(f"{path}: not a NumPy .npy array ({exc})") from None
    except (OSError, EOFError) as exc:
        raise InputError(f"{path}: not a NumPy .npy array ({exc})") from None
    if not isinstance(d, np.ndarray) or d.ndim != 2:
        shape = getattr(d, "shape", "?")
        raise InputError(
            f"{path}: a depth image must be a 2-D array (rows x columns), got shape {shape}"
        )
    if d.size > MAX_PIXELS:
        raise InputError(
            f"{path}: {d.shape[1]} x {d.shape[0]} depth array is larger than {MAX_PIXELS / 1e6:g} million pixels"
        )
    if d.dtype.kind != "f":
        raise InputError(f"{path}: .npy depth must be float metres, got {d.dtype}")
    out = np.array(d, dtype=np.float32)
    out[~(out > 0)] = np.nan
    return out


def check_depth_range(d: np.ndarray, path: Path, scale: float | None) -> np.ndarray:
    """Refuse depth whose median valid value no RGB-D sensor measures (a unit error).
    (On every 4th pixel of every 4th row: a unit error moves the whole image.)"""
    sub = d[::4, ::4]
    valid = sub[np.isfinite(sub)]
    if valid.size == 0:
        return d
    med = float(np.median(valid))
    lo, hi = DEPTH_RANGE_M
    if lo <= med <= hi:
        return d
    if scale is not None:
        hint = f"uint16 depth times --depth-scale-m-per-unit {scale:g}; " + (
            "the depth is in mm: use 0.001" if med > hi and scale >= 0.999 else "check the scale"
        )
    else:
        hint = "float depth must be in metres" + (
            " (these look like millimetres: divide by 1000)" if med > hi else ""
        )
    raise InputError(
        f"{path}: median depth {med:.4g} m is outside what an RGB-D sensor measures "
        f"({lo:g}-{hi:g} m): {hint}"
    )


def read_depth(path: Path, scale: float) -> np.ndarray:
    """A depth image as float32 metres with NaN holes: uint16 PNG × ``scale`` (m per unit),
    float32 TIFF or ``.npy`` in metres. A median depth beyond what RGB-D sensors measure
    (:data:`DEPTH_RANGE_M`) is an error naming the likely unit mistake."""
    import cv2

    from calibkit.imagefiles import check_image_file

    if path.suffix.lower() == ".npy":
        from calibkit.paths import input_file

        return check_depth_range(_read_npy_depth(input_file(path, "depth file")), path, None)
    raw = cv2.imread(str(check_image_file(path, option="")), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise InputError(f"{path}: cannot read depth image")
    if raw.ndim != 2:
        raise InputError(
            f"{path}: depth must be a single-channel image, got {raw.shape[2]} channels"
        )
    if raw.dtype == np.uint16:
        return check_depth_range(depth_from_uint16(raw, scale), path, scale)
    if raw.dtype == np.float32:
        d = raw.copy()
        d[~(d > 0)] = np.nan
        return check_depth_range(d, path, None)
    raise InputError(
        f"{path}: unknown depth unit: {raw.dtype} image (expected uint16 with --depth-scale-m-per-unit, or float32 metres)"
    )


@dataclass(frozen=True)
class BoxFilter:
    """Detections kept for localisation, as the papers filter them (e.g. confidence > 0.4,
    area > 1500 px, depth < 1.5 m); the others become rejected rows with the reason."""

    min_confidence: float = 0.0
    min_area_px: float = 0.0
    max_depth_m: float = float("inf")

    def before(self, b: Any) -> str:
        """Why box ``b`` is not localised ('' when it is)."""
        conf = float(getattr(b, "conf", 1.0))
        if conf < self.min_confidence:
            return f"confidence {conf:.2f} < {self.min_confidence:g}"
        x0, y0, x1, y1 = b.as_array()
        area = (x1 - x0) * (y1 - y0)
        if area < self.min_area_px:
            return f"box area {area:.0f} px < {self.min_area_px:g} px"
        return ""

    def after(self, p_cam: np.ndarray) -> str:
        """Why a located point is dropped ('' when it is kept)."""
        if np.isfinite(p_cam[2]) and p_cam[2] > self.max_depth_m:
            return f"depth {p_cam[2]:.2f} m > {self.max_depth_m:g} m"
        return ""


def _batched(
    camera: CameraModel,
    depth: np.ndarray,
    boxes: Sequence[Any],
    method: str,
    keep: BoxFilter,
    params: Mapping[str, Any],
) -> dict[int, Estimate]:
    """The estimates :func:`weighted_centroid_many` makes at once for a frame's boxes
    (by box index); empty for other estimators or for options the per-box estimator
    refuses (which then says why, box by box)."""
    if estimator_name(method) != "weighted_centroid" or depth.shape != (
        camera.height,
        camera.width,
    ):
        return {}
    kappa = params.get("kappa_m", WC_KAPPA_M)
    sigma = params.get("sigma_frac", WC_SIGMA_FRAC)
    reference = params.get("depth_reference", "mean")
    try:
        _weighted_centroid_check(kappa, sigma, reference)
    except InputError:
        return {}
    idx, arr, win = [], [], []
    for k, b in enumerate(boxes):
        if keep.before(b):
            continue
        a = b.as_array()
        try:
            win.append(_box_window(depth, a))
        except InputError:
            continue  # the per-box path gives the reason
        idx.append(k)
        arr.append(a)
    if not idx:
        return {}
    est = _wc_windows(camera, depth, np.array(arr, dtype=float), np.array(win, dtype=np.int64),
                      kappa, sigma, params.get("min_valid_ratio", 0.3),
                      median=reference == "median")  # fmt: skip
    return dict(zip(idx, est, strict=True))


def locate_boxes(
    camera: CameraModel,
    depth: np.ndarray,
    boxes: Sequence[Any],
    method: str,
    *,
    T_base_cam: np.ndarray | None = None,
    frame: str = "",
    T_tool_base: np.ndarray | None = None,
    box_filter: BoxFilter | None = None,
    **params: Any,
) -> list[Located]:
    """Run ``method`` on every box of one frame (``boxes``: objects with ``as_array()``,
    ``cls`` and ``conf``, e.g. :class:`calibkit.detectors.Box`). A box outside the image,
    or one ``box_filter`` drops, becomes a rejected entry with the reason, so one bad
    detection does not stop a run. With ``T_base_cam`` (and ``T_tool_base``) the points
    are also carried into those frames. ``params`` go to the estimator."""
    keep = box_filter or BoxFilter()
    out = []
    batched = _batched(camera, depth, boxes, method, keep, params)
    for k, b in enumerate(boxes):
        why = keep.before(b)
        try:
            if why:
                e = _reject(why, float("nan"), "")
            else:
                e = batched.get(k) or estimate(method, camera, depth, b.as_array(), **params)
                late = keep.after(e.p_cam) if e.status == "ok" else ""
                if late:
                    e = _reject(late, e.valid_ratio, e.truth)
            p, status, reason, ratio, truth = e.p_cam, e.status, e.reason, e.valid_ratio, e.truth
        except InputError as exc:
            if depth.shape != (camera.height, camera.width):
                raise
            p, status, reason, ratio, truth = np.full(3, np.nan), "rejected", str(exc), 0.0, ""
        pb = None if T_base_cam is None else T_base_cam[:3, :3] @ p + T_base_cam[:3, 3]
        pt = (
            None
            if T_tool_base is None or pb is None
            else T_tool_base[:3, :3] @ pb + T_tool_base[:3, 3]
        )
        out.append(Located(k, int(b.cls), p, pb, status, float(ratio) if np.isfinite(ratio) else 0.0,
                           truth, reason, frame, pt, float(getattr(b, "conf", 1.0)), b.as_array()))  # fmt: skip
    return out


def _prefetched(
    frames: Sequence[str], depths: Mapping[str, Path], scale: float
) -> Iterator[np.ndarray]:
    """The frames' depth images in order, decoded by a small thread pool a few frames ahead
    (PNG decoding releases the GIL, so it overlaps with the estimation of earlier frames).
    An unreadable file raises its error when its frame's turn comes."""
    from concurrent.futures import ThreadPoolExecutor

    ahead = 4
    with ThreadPoolExecutor(max_workers=2) as pool:
        futs = [pool.submit(read_depth, depths[f], scale) for f in frames[:ahead]]
        for i in range(len(frames)):
            if i + ahead < len(frames):
                futs.append(pool.submit(read_depth, depths[frames[i + ahead]], scale))
            yield futs[i].result()
            futs[i] = None  # type: ignore[call-overload]  # release the image


def locate_frames(
    camera: CameraModel,
    depths: Mapping[str, Path],
    boxes: Mapping[str, Sequence[Any]],
    method: str,
    *,
    chain: FrameChain | None = None,
    depth_scale_m_per_unit: float = 0.001,
    **params: Any,
) -> LocalizationResult:
    """Locate every box of every frame (frames in sorted order): depth images by frame
    name, boxes by frame name, the frame chain to the base (and tool) frame. Depth
    images are decoded ahead in threads (:func:`_prefetched`); worker processes were
    tried and were slower on a 2-thread VM (decoding and the estimators are bound by
    memory bandwidth there, not by the GIL)."""
    fc = chain or FrameChain()
    unknown = sorted(set(boxes) - set(depths))
    if unknown:
        raise InputError(f"boxes for frame(s) without a depth image: {', '.join(unknown[:5])}")
    frames = sorted(boxes)
    fc.check_frames(frames)
    rows: list[Located] = []
    poses = {}
    for frame, depth in zip(
        frames, _prefetched(frames, depths, depth_scale_m_per_unit), strict=True
    ):
        if depth.shape != (camera.height, camera.width):
            raise InputError(
                f"{depths[frame]}: depth image is {depth.shape[1]}x{depth.shape[0]}, the camera is {camera.width}x{camera.height}"
            )
        T = fc.T_base_cam(frame)
        if T is not None:
            poses[frame] = T
        rows += locate_boxes(camera, depth, boxes[frame], method, T_base_cam=T, frame=frame,
                             T_tool_base=fc.T_tool_base(frame), **params)  # fmt: skip
    return LocalizationResult(method, fc.frame_name, tuple(rows), tuple(frames),
                              fc.T_ee_tool is not None, poses)  # fmt: skip
