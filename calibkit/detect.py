"""Target detection: images → observations (point ids, pixels, board points, quality).

* Checkerboards: the classic ``findChessboardCorners`` + ``cornerSubPix`` first, the
  sub-pixel window chosen per image among ¼–½ of the corner spacing by the lattice
  fit of the refined corners; when it fails or its corners are noisy (third-difference
  lattice noise above ``good_lattice_rms_px``), ``findChessboardCornersSB`` (accuracy
  mode) too, and the less noisy result is kept. The
  orientation is made canonical: corner 0 is the inner corner next to the black
  outer square (boards whose inner-corner counts sum to an odd number are
  unambiguous under 180°; for the others the corner nearest the image's top-left
  is taken and the observation says so). A board partly out of frame is kept as
  a partial lattice (``local_ids``: good for intrinsics, not for board poses); a
  whole board of another size than the spec's is reported as such.
* ChArUco: ``cv2.aruco.CharucoDetector`` (partial boards fine: ids + corners).
* ArUco grid / single marker: ``cv2.aruco.ArucoDetector``; 4 corners per marker.

Every image gets a sharpness figure, the edge width in pixels (≈ 2.5 σ of the
blur); views above ``max_edge_width_px`` are rejected with that reason. Images
that fail are listed with the reason, never silently dropped. Detection runs in
parallel threads (OpenCV releases the GIL).
"""

from __future__ import annotations

import contextlib
import glob
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from calibkit._blas import single_threaded_blas
from calibkit._stats import median, percentile
from calibkit.errors import InputError
from calibkit.geometry import homography_dlt
from calibkit.results import Record, array_field
from calibkit.targets import TargetSpec

__all__ = [
    "FAILURE_CODES",
    "DetectionFailure",
    "DetectionResult",
    "ViewObservation",
    "detect_image",
    "detect_images",
    "list_images",
]

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


@dataclass(frozen=True, eq=False)
class ViewObservation(Record):
    """The target points found in one image.

    Attributes
    ----------
    ids : np.ndarray, shape (n,)
        Point ids on the target (see :mod:`calibkit.targets`), or lattice-local ids
        when ``local_ids`` is true.
    image_points : np.ndarray, shape (n, 2)
        Pixel coordinates (top-left pixel centre at (0, 0)).
    object_points : np.ndarray, shape (n, 3)
        The same points in the target frame, metres (a local lattice frame when
        ``local_ids``).
    """

    name: str
    ids: np.ndarray = array_field(shape=(-1,), dtype=int)
    image_points: np.ndarray = array_field(shape=(-1, 2))
    object_points: np.ndarray = array_field(shape=(-1, 3))
    image_size: tuple[int, int] = (0, 0)
    method: str = ""
    path: str = ""
    edge_width_px: float | None = None
    lattice_rms_px: float | None = None
    local_ids: bool = False
    notes: tuple[str, ...] = ()

    @property
    def n_points(self) -> int:
        return int(self.ids.size)


#: Why an image gave no observation (``DetectionFailure.code``).
FAILURE_CODES = {
    "unreadable": "the file is missing, corrupt or not an image",
    "not_found": "no checkerboard (or no verifiable part of one)",
    "wrong_board_size": "a whole board of another size than the spec's",
    "lattice_mismatch": "a partial lattice larger than the spec's board",
    "lattice_inconsistent": "a partial lattice whose corners do not fit a grid",
    "blurred": "edges wider than max_edge_width_px",
    "too_few_corners": "a ChArUco board with fewer than 6 corners",
    "collinear": "ChArUco corners on one line",
    "no_markers": "no ArUco marker",
    "foreign_markers": "markers, none of the target's",
    "size_mismatch": "another image size than the first image's",
    "skipped": "not searched: the first images showed the spec's board size is wrong",
}


@dataclass(frozen=True, eq=False)
class DetectionFailure(Record):
    """An image that gave no usable observation: why in words (``reason``) and as a
    code of :data:`FAILURE_CODES`."""

    name: str
    path: str
    reason: str
    code: str = ""


@dataclass(frozen=True, eq=False)
class DetectionResult(Record):
    """Observations of a set of images, and the images that gave none."""

    target: TargetSpec
    views: tuple[ViewObservation, ...] = ()
    failures: tuple[DetectionFailure, ...] = ()

    @property
    def image_size(self) -> tuple[int, int] | None:
        return self.views[0].image_size if self.views else None

    def commonest_failure(self) -> tuple[DetectionFailure, int] | None:
        """The failure code met most often (first image with it, and how many)."""
        if not self.failures:
            return None
        counts: dict[str, list[DetectionFailure]] = {}
        for f in self.failures:
            counts.setdefault(f.code or f.reason, []).append(f)
        group = max(counts.values(), key=len)
        return group[0], len(group)


class _Miss(NamedTuple):
    """A detector's answer when it finds nothing: a failure code and the reason."""

    code: str
    reason: str


# --------------------------------------------------------------------------- helpers


@contextlib.contextmanager
def opencv_threads(n: int) -> Iterator[None]:
    """OpenCV's worker-thread count set to ``n`` for the block, restored afterwards."""
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(n)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def list_images(spec: str | os.PathLike[str]) -> list[Path]:
    """Image files from a folder (sorted) or a glob pattern; raises when none match."""
    s = str(spec)
    p = Path(s)
    if p.is_dir():
        files = sorted(
            f for f in p.iterdir() if f.suffix.lower() in IMAGE_EXTENSIONS and not f.is_dir()
        )
        if not files:
            raise InputError(f"{p}: no images found (looked for {' '.join(IMAGE_EXTENSIONS)})")
        return files
    if any(ch in s for ch in "*?["):
        files = sorted(Path(f) for f in glob.glob(s) if Path(f).suffix.lower() in IMAGE_EXTENSIONS)
        if not files:
            raise InputError(f"no images match {s!r}")
        return files
    if p.is_file():
        return [p]
    raise InputError(f"{s}: no such folder, file or glob pattern")


#: Board regions larger than this (pixels) are measured on patches around the corners.
EDGE_FULL_ROI_PIXELS = 400_000
#: How many corner patches a large board is measured on.
EDGE_PATCHES = 64


def edge_width_px(gray: np.ndarray, points: np.ndarray) -> float:
    """Edge width (pixels) in the region of ``points``: contrast / steepest gradient.

    For a step edge blurred by a Gaussian of σ pixels this is σ·√(2π) ≈ 2.5 σ; a
    sharp edge gives about 1–1.5.
    """
    import cv2

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    x0, y0 = np.floor(pts.min(axis=0)).astype(int) - 5
    x1, y1 = np.ceil(pts.max(axis=0)).astype(int) + 6
    h, w = gray.shape
    roi8 = gray[max(0, y0) : min(h, y1), max(0, x0) : min(w, x1)]
    if roi8.size < 25:
        return float("nan")
    if roi8.size > EDGE_FULL_ROI_PIXELS and len(pts) > EDGE_PATCHES:
        # A large board: the squares around a spread subset of the corners, not the whole
        # region (4-8x less work on 1928x1208; the same figure to ~2 %, see the tests).
        half = int(np.clip(0.5 * np.sqrt(roi8.size / len(pts)), 4, 40))
        pick = pts[np.linspace(0, len(pts) - 1, EDGE_PATCHES).round().astype(int)]
        patches = []
        for u, v in np.round(pick).astype(int):
            p8 = gray[
                max(0, v - half) : min(h, v + half + 1), max(0, u - half) : min(w, u + half + 1)
            ]
            if p8.shape[0] > 2 and p8.shape[1] > 2:
                patches.append(p8)
        if not patches:
            return float("nan")
        g = np.concatenate([_gradient_magnitude(p8)[1:-1, 1:-1].ravel() for p8 in patches])
        roi8 = np.concatenate([p8.ravel() for p8 in patches])
    else:
        g = _gradient_magnitude(roi8)
    if roi8.dtype == np.uint8:  # exact percentiles from the histogram (4x faster)
        lo, hi = _percentiles_u8(roi8.reshape(1, -1), (5.0, 95.0))
        contrast = hi - lo
    else:
        roi = roi8.astype(np.float32)
        contrast = percentile(roi, 95) - percentile(roi, 5)
    # 99.5th percentile of the gradient from a 4096-bin histogram (error < max/4096,
    # ~0.02 % of the figure; np.percentile took 1 ms per image).
    gmax = float(g.max())
    if gmax <= 0:
        return float("inf")
    nb = 4096
    g32 = np.ascontiguousarray(g, dtype=np.float32)
    cum = np.cumsum(cv2.calcHist([g32], [0], None, [nb], [0.0, gmax * (1 + 1e-6)]).ravel())
    pos = 0.995 * (g.size - 1)
    b = int(np.searchsorted(cum, pos, side="right"))
    below = cum[b - 1] if b > 0 else 0.0
    inside = cum[b] - below
    frac = (pos - below + 0.5) / inside if inside > 0 else 0.5
    steep = gmax * (1 + 1e-6) * (b + min(max(frac, 0.0), 1.0)) / nb
    if steep <= 0 or contrast <= 0:
        return float("inf")
    return contrast / steep


def _gradient_magnitude(img: np.ndarray) -> np.ndarray:
    """Sobel gradient magnitude (float32), scaled so a unit step per pixel gives 1."""
    import cv2

    f = img.astype(np.float32)
    gx = cv2.Sobel(f, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(f, cv2.CV_32F, 0, 1, ksize=3)
    return cv2.magnitude(gx, gy) / 8.0


def _percentiles_u8(a: np.ndarray, qs: Sequence[float]) -> list[float]:
    """``np.percentile(a, q)`` (linear interpolation) of a uint8 array, from its histogram."""
    import cv2

    cum = np.cumsum(cv2.calcHist([a], [0], None, [256], [0, 256]).ravel()).astype(np.int64)
    out = []
    for q in qs:
        pos = (a.size - 1) * q / 100.0
        i = int(np.floor(pos))
        # Sorted value at index i = first level whose cumulative count exceeds i.
        v0 = float(np.searchsorted(cum, i, side="right"))
        v1 = float(np.searchsorted(cum, min(i + 1, a.size - 1), side="right"))
        out.append(v0 + (pos - i) * (v1 - v0))
    return out


def lattice_rms_px(grid: np.ndarray, image_points: np.ndarray) -> float:
    """Corner noise (px, per coordinate) estimated from third differences along the
    lattice rows and columns.

    ``p[i] - 3 p[i+1] + 3 p[i+2] - p[i+3]`` cancels any locally quadratic warp
    (perspective and lens distortion are smooth at the scale of a few squares),
    leaving noise of variance 20 σ² per coordinate; the median makes the estimate
    robust to a few bad corners (those are left to the calibration's outlier
    rejection). Used to pick between detectors and to reject inconsistent
    partial lattices. ``grid`` holds integer lattice
    coordinates (n, 2) of ``image_points`` (n, 2).
    """
    g = np.asarray(grid).astype(int)
    g = g - g.min(axis=0)
    nc, nr = g.max(axis=0) + 1
    L = np.full((nr, nc, 2), np.nan)
    L[g[:, 1], g[:, 0]] = image_points
    d = []
    for A in (L, L.transpose(1, 0, 2)):
        if A.shape[1] >= 4:
            t = A[:, :-3] - 3 * A[:, 1:-2] + 3 * A[:, 2:-1] - A[:, 3:]
            d.append(t.reshape(-1, 2))
    if not d:
        return float("nan")
    D = np.concatenate(d)
    D = D[np.isfinite(D).all(axis=1)]
    if len(D) == 0:
        return float("nan")
    # Robust: |D|² / (20 σ²) is χ² with 2 dof, median 2 ln 2; a few bad corners do not dominate.
    return float(np.sqrt(median(np.sum(D**2, axis=1)) / (20.0 * 2 * np.log(2))))


def _samples(gray: np.ndarray, H: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Mean grey of the 3x3 pixels at the image points of lattice points ``g`` (n, 2)
    through the homography ``H`` (NaN where they fall within a pixel of the border)."""
    g = np.asarray(g, float).reshape(-1, 2)
    p = np.column_stack([g, np.ones(len(g))]) @ H.T
    uv = np.rint(p[:, :2] / p[:, 2:3])
    h, w = gray.shape
    ok = (uv[:, 0] >= 1) & (uv[:, 0] < w - 1) & (uv[:, 1] >= 1) & (uv[:, 1] < h - 1)
    out = np.full(len(g), np.nan)
    u, v = uv[ok, 0].astype(int), uv[ok, 1].astype(int)
    acc = np.zeros(len(u))
    for dv in (-1, 0, 1):
        for du in (-1, 0, 1):
            acc += gray[v + dv, u + du]
    out[ok] = acc / 9.0
    return out


def _sample(gray: np.ndarray, H: np.ndarray, gx: float, gy: float) -> float:
    """:func:`_samples` at one lattice point."""
    return float(_samples(gray, H, np.array([gx, gy]))[0])


def _board_contrast(
    gray: np.ndarray, H: np.ndarray, nc: int, nr: int
) -> tuple[float, float] | None:
    """The dark level (10th percentile) and the contrast (90th − 10th) of the squares
    inside a lattice of ``nc`` x ``nr`` corners; None when too few are in view or flat."""
    cells = np.array([(c + 0.5, r + 0.5) for c in range(nc - 1) for r in range(nr - 1)], float)
    inside = _samples(gray, H, cells)
    inside = inside[np.isfinite(inside)]
    if len(inside) < 4:
        return None
    lo = percentile(inside, 10)
    contrast = percentile(inside, 90) - lo
    return (lo, contrast) if contrast > 0 else None


# --------------------------------------------------------------------------- per-image detection


@dataclass(frozen=True)
class DetectOptions:
    max_edge_width_px: float = 6.0
    detector: str = "auto"  # checkerboards: auto (classic, SB when needed) | classic | sb
    subpix_criteria: tuple[int, float] = (50, 1e-3)  # cornerSubPix max iterations, epsilon (px)
    # ArUco marker corners: subpix is ~2x more accurate than the contour corners on rendered
    # boards (0.31 vs 0.72 px RMS); "none" reproduces OpenCV's default detector output.
    marker_refinement: str = "subpix"
    good_lattice_rms_px: float = (
        0.1  # classic corners fitting the lattice this well skip the SB detector
    )
    min_partial_corners: int = 12
    partial_seeds: tuple[int, ...] = (1, 2)  # RNG seeds of the partial-lattice tries
    partial_border_px: float = 10.0
    max_partial_lattice_rms_px: float = 0.3
    allow_partial: bool = True
    # Images larger than this (pixels, from the file header) are refused before decoding.
    max_pixels: float = 25_000_000
    # Stop searching once this many images show a board of another size than the spec's
    # (and at least three times as many as show the spec's): each failed search costs
    # seconds per image, and the answer is already known.
    wrong_size_stop: int = 3
    subpix_window: int = 0  # cornerSubPix half-window; 0 = chosen per image (below)
    # Candidate half-windows as fractions of the smallest corner spacing (3..max px); the
    # one whose corners fit the lattice best is kept.
    subpix_fractions: tuple[float, ...] = (0.25, 0.33, 0.4, 0.5)
    max_subpix_window: int = 15


def _lattice_is_whole_board(
    gray: np.ndarray, lg: np.ndarray, pts: np.ndarray, nc: int, nr: int
) -> bool:
    """True when, on every side, the band just beyond the lattice's edge squares (1.25
    squares past the last corner row/column) is inside the image and uniformly bright
    (the white margin) instead of a further row of squares, and not clipped (glare
    washing out the rest of a board looks uniformly bright too)."""
    H = homography_dlt(lg, pts)
    level = _board_contrast(gray, H, nc, nr)
    if level is None:
        return False
    lo, contrast = level
    sides = [
        [(c + 0.5, -1.25) for c in range(-1, nc)],
        [(c + 0.5, nr + 0.25) for c in range(-1, nc)],
        [(-1.25, r + 0.5) for r in range(-1, nr)],
        [(nc + 0.25, r + 0.5) for r in range(-1, nr)],
    ]
    for side in sides:
        vals = _samples(gray, H, np.array(side, float))
        if not np.all(np.isfinite(vals)):
            return False  # runs out of the image: may continue beyond the frame
        if np.std(vals) > 0.15 * contrast or np.mean(vals) < lo + 0.6 * contrast:
            return False  # the pattern (or something dark) continues on this side
        if np.max(vals) >= 250:
            return False  # clipped (glare, overexposure): a washed-out board looks like a margin
    return True


def _pattern_continues(
    gray: np.ndarray, grid: np.ndarray, pts: np.ndarray, nc: int, nr: int
) -> str | None:
    """The side of the lattice ("first row", "last row", "first column", "last column")
    beyond which the board has a further row of inner corners (the board is larger than
    the lattice), else None. At each corner position one step past the last row (column)
    the four quadrants are sampled: a real corner is a saddle (diagonal quadrants alike,
    adjacent ones opposite: score ~1 of the board's contrast); the corner of a whole
    board's outer square against its margin scores ~0.5, background anything at random.
    A side continues when at least 80 % of its positions in view score above 0.75."""
    H = homography_dlt(grid, pts)
    level = _board_contrast(gray, H, nc, nr)
    if level is None:
        return None
    contrast = level[1]
    q = 0.3  # quadrant offset, squares
    sides = {
        "first row": np.array([(c, -1.0) for c in range(nc)], float),
        "last row": np.array([(c, nr) for c in range(nc)], float),
        "first column": np.array([(-1.0, r) for r in range(nr)], float),
        "last column": np.array([(nc, r) for r in range(nr)], float),
    }
    for side, where in sides.items():
        a, b, c, d = (
            _samples(gray, H, where + np.array([dx, dy]))
            for dx, dy in ((-q, -q), (q, -q), (-q, q), (q, q))
        )
        ok = np.isfinite(a) & np.isfinite(b) & np.isfinite(c) & np.isfinite(d)
        scores = np.abs((a + d) - (b + c))[ok] / (2 * contrast)
        if len(scores) >= 3 and np.mean(scores > 0.75) >= 0.8:
            return side
    return None


def _find_classic(gray: np.ndarray, size: tuple[int, int], *, first: bool) -> tuple[bool, Any]:
    """``findChessboardCorners``; on images 1200 px wide or more, first (``first=True``) on
    a half-size copy (as ROS camera_calibration does): 2.5-3x faster on 1280x720, and the
    corners are only a start for cornerSubPix at full size (they converge to the same
    corners within 2e-3 px); then (``first=False``) at full size, for boards too small
    for the half-size image. Smaller images have one search, the first."""
    import cv2

    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    h, w = gray.shape
    if w >= 1200 and first:
        small = cv2.resize(gray, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
        ok, c = cv2.findChessboardCorners(small, size, flags=flags)
        return (True, c * 2.0 + 0.5) if ok else (False, None)  # small pixel i spans 2i, 2i + 1
    if w < 1200 and not first:
        return False, None
    return cv2.findChessboardCorners(gray, size, flags=flags)


def _size_probe(gray: np.ndarray, cols: int, rows: int) -> _Miss | None:
    """A cheap look for a board of another size, run when the first classic search
    failed: the sector detector grows the largest lattice it can (``CALIB_CB_LARGER``,
    on a half-size copy of images 1200 px wide or more: 0.1-0.2 s on 1928x1208). A
    lattice larger than the spec's, or a smaller one with its quiet zone on every side
    (a whole board), settles it before the expensive full-size searches (seconds per
    image on a board of the wrong size)."""
    import cv2

    h, w = gray.shape
    scale = 2.0 if w >= 1200 else 1.0
    img = cv2.resize(gray, (w // 2, h // 2), interpolation=cv2.INTER_AREA) if scale > 1 else gray
    cv2.setRNGSeed(1)
    flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_LARGER | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, c, meta = cv2.findChessboardCornersSBWithMeta(
        img, (min(4, cols), min(3, rows)), flags=flags
    )
    if not ok or c is None or meta is None:
        return None
    nr, nc = meta.shape
    if nr * nc != len(c):
        return None
    big, small = max(nc, nr), min(nc, nr)
    if big > max(cols, rows) or small > min(cols, rows):
        return _Miss(
            "lattice_mismatch",
            f"the board in view has at least {big}x{small} inner corners, the spec says {cols}x{rows}",
        )
    if (big, small) == (max(cols, rows), min(cols, rows)):
        return None
    pts = c.reshape(-1, 2).astype(float) * scale + (scale - 1) / 2
    lg = np.stack(np.meshgrid(np.arange(nc), np.arange(nr)), axis=-1).reshape(-1, 2).astype(float)
    if _lattice_is_whole_board(gray, lg, pts, nc, nr):
        return _Miss(
            "wrong_board_size",
            f"the board in view has {big}x{small} inner corners, the spec says {cols}x{rows}",
        )
    return None


def _checkerboard(
    gray: np.ndarray, spec: TargetSpec, opts: DetectOptions
) -> tuple[Any, ...] | _Miss:
    """The whole board by the classic detector and/or the sector detector (the less noisy
    lattice wins), in canonical orientation; else a partial lattice."""
    assert spec.inner_corners and spec.square_size_m
    cols, rows = spec.inner_corners
    grid = (
        np.stack(np.meshgrid(np.arange(cols), np.arange(rows)), axis=-1)
        .reshape(-1, 2)
        .astype(float)
    )
    candidates: list[tuple[float, str, np.ndarray]] = []  # (lattice noise px, method, corners)
    if opts.detector not in ("auto", "classic", "sb"):
        raise InputError(f"unknown detector {opts.detector!r}; use auto, classic or sb")
    if opts.detector in ("auto", "classic"):
        ok, c = _find_classic(gray, (cols, rows), first=True)
        if not ok and opts.detector == "auto" and opts.allow_partial:
            # before the full-size search: on a board of the wrong size that one costs
            # seconds per 1928x1208 image, the probe 0.1-0.2 s
            miss = _size_probe(gray, cols, rows)
            if miss is not None:
                return miss
        if not ok:
            ok, c = _find_classic(gray, (cols, rows), first=False)
        classic = _classic_corners(gray, grid, (cols, rows), opts, c) if ok else None
        if classic is not None:
            candidates.append(classic)
    # The sector-based detector is slower; run it when the classic one failed or fits the lattice poorly.
    if opts.detector == "sb" or (
        opts.detector == "auto" and (not candidates or candidates[0][0] > opts.good_lattice_rms_px)
    ):
        sb = _sector_corners(gray, (cols, rows), candidates[0][2] if candidates else None)
        if sb is not None:
            # The detectors may order the corners differently; each is scored against the grid as given.
            candidates.append((lattice_rms_px(grid, sb), "checkerboard_sb", sb))
    if candidates:
        rms, method, pts = min(candidates, key=lambda s: s[0])
        side = _pattern_continues(gray, grid, pts, cols, rows)
        if side is not None:
            return _Miss(
                "wrong_board_size",
                f"the board continues beyond the spec's {cols}x{rows} inner corners (a further "
                f"row of corners past the {side} found): the board is larger than the spec; "
                "count its inner corners",
            )
        pts, notes = _orient(gray, grid, pts, cols, rows)
        ids = np.arange(cols * rows)
        return pts, ids, spec.object_points(ids), method, rms, False, notes
    if not opts.allow_partial or opts.detector == "classic":
        return _Miss("not_found", "checkerboard not found")
    return _partial_checkerboard(gray, spec, opts)


def _sector_corners(
    gray: np.ndarray, size: tuple[int, int], near: np.ndarray | None
) -> np.ndarray | None:
    """``findChessboardCornersSB`` (exhaustive, accurate), (n, 2) corners or None. With
    ``near`` (the classic corners: the board is known to be there) it searches only the
    board's bounding box, 1.5 squares around, of the whole image's histogram-equalised
    copy — what ``CALIB_CB_NORMALIZE_IMAGE`` feeds it; equalising the crop instead lost
    accuracy. The lattice noise is the whole-image search's on average (within 15 % over
    rendered photos and real 640x480 photos); single corners differ by up to ~1 px, as
    the detector samples at random. The cost is a fraction (1928x1208: 4.4x less CPU)."""
    import cv2

    cv2.setRNGSeed(1)  # the sector detector samples at random: same image, same corners
    flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    if near is None:
        ok, c = cv2.findChessboardCornersSB(gray, size, flags=flags | cv2.CALIB_CB_NORMALIZE_IMAGE)
        return c.reshape(-1, 2).astype(float) if ok else None
    cols, rows = size
    spacing = np.linalg.norm(np.diff(near.reshape(rows, cols, 2), axis=1), axis=-1).max()
    h, w = gray.shape
    x0, y0 = np.maximum(np.floor(near.min(axis=0) - 1.5 * spacing).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(near.max(axis=0) + 1.5 * spacing).astype(int) + 1, (w, h))
    crop = np.ascontiguousarray(cv2.equalizeHist(gray)[y0:y1, x0:x1])
    ok, c = cv2.findChessboardCornersSB(crop, size, flags=flags)
    return c.reshape(-1, 2).astype(float) + np.array([x0, y0], float) if ok else None


def _classic_corners(
    gray: np.ndarray, grid: np.ndarray, size: tuple[int, int], opts: DetectOptions, c: Any
) -> tuple[float, str, np.ndarray]:
    """The corners ``c`` of ``findChessboardCorners`` refined by ``cornerSubPix`` with the
    half-window whose corners fit the lattice best: (lattice noise px, method, corners)."""
    import cv2

    cols, rows = size
    c = c.reshape(-1, 2)
    # Sub-pixel half-window: the edges through a corner run straight to its neighbours,
    # so a window up to about half the corner spacing sees only them and averages more
    # pixels; blur, strong distortion (curved edges) and glare favour smaller windows.
    # Refine with a few windows between 1/4 and 1/2 of the smallest spacing and keep the
    # one whose corners fit the lattice best (third differences: model-free corner
    # noise). On rendered sets this cut the corner error vs truth by 20 % (clean:
    # 0.068 -> 0.054 px RMS; a fixed quarter spacing gave 0.067) and picked within 2 %
    # of the best window in hindsight.
    d = np.linalg.norm(np.diff(c.reshape(rows, cols, 2), axis=1), axis=-1).min()
    if opts.subpix_window:
        wins = [opts.subpix_window]
    else:
        wins = sorted(
            {int(np.clip(round(d * f), 3, opts.max_subpix_window)) for f in opts.subpix_fractions}
        )
    crit = (
        cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT,
        int(opts.subpix_criteria[0]),
        float(opts.subpix_criteria[1]),
    )
    refined = []
    for win in wins:
        cw = cv2.cornerSubPix(
            gray, c.reshape(-1, 1, 2).astype(np.float32), (win, win), (-1, -1), crit
        )
        cw = cw.reshape(-1, 2).astype(float)
        refined.append((lattice_rms_px(grid, cw), cw))
    rms_c, best = min(refined, key=lambda t: t[0])
    return rms_c, "checkerboard_classic", best


def _orient(
    gray: np.ndarray, grid: np.ndarray, pts: np.ndarray, cols: int, rows: int
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Corner 0 next to the black outer square (boards whose corner counts sum to an odd
    number); for symmetric boards the corner nearest the image's top-left, with a note."""
    H = homography_dlt(grid, pts)
    outer = _sample(gray, H, -0.5, -0.5)
    beside = _sample(gray, H, 0.5, -0.5)
    if (cols + rows) % 2 == 1 and np.isfinite(outer) and np.isfinite(beside):
        if outer > beside:  # the black outer square is at the other end: reverse
            pts = pts[::-1].copy()
        return pts, ()
    if (pts[0] - pts[-1]).sum() > 0:
        pts = pts[::-1].copy()
    return pts, (
        "board is symmetric under 180° rotation: orientation taken from the image (corner 0 nearest the top-left)",
    )


def _partial_checkerboard(
    gray: np.ndarray, spec: TargetSpec, opts: DetectOptions
) -> tuple[Any, ...] | _Miss:
    """A partial lattice from the sector detector (``CALIB_CB_LARGER``), kept when it is
    consistent, sharp, away from the border and not a whole board of another size."""
    import cv2

    assert spec.inner_corners and spec.square_size_m
    cols, rows = spec.inner_corners
    # With CALIB_CB_LARGER the sector detector grows the lattice from random samples: the
    # same image gave a 7x6 or a 5x3 lattice depending on the call history of the thread's
    # RNG. Seed it (deterministic output) and keep the larger of two seeded tries.
    ok, c, meta = False, None, None
    for seed in opts.partial_seeds:
        cv2.setRNGSeed(seed)
        ok_s, c_s, meta_s = cv2.findChessboardCornersSBWithMeta(
            gray,
            (min(4, cols), min(3, rows)),
            flags=cv2.CALIB_CB_EXHAUSTIVE
            | cv2.CALIB_CB_ACCURACY
            | cv2.CALIB_CB_LARGER
            | cv2.CALIB_CB_NORMALIZE_IMAGE,
        )
        if ok_s and c_s is not None and (c is None or len(c_s) > len(c)):
            ok, c, meta = True, c_s, meta_s
    if not ok or c is None or meta is None:
        return _Miss(
            "not_found", "checkerboard not found (not even a partial lattice of 4x3 corners)"
        )
    pts = c.reshape(-1, 2).astype(float)
    nr, nc = meta.shape
    if nr * nc != len(pts) or max(nr, nc) > max(cols, rows) or min(nr, nc) > min(cols, rows):
        return _Miss(
            "lattice_mismatch",
            f"partial checkerboard lattice {nc}x{nr} does not fit the {cols}x{rows} board in the spec",
        )
    lg = np.stack(np.meshgrid(np.arange(nc), np.arange(nr)), axis=-1).reshape(-1, 2).astype(float)
    # A lattice whose surroundings are in view and plain on all four sides (the quiet
    # zone, no further squares) is a whole board: the board does not have the spec's size.
    if (nc, nr) != (cols, rows) and _lattice_is_whole_board(gray, lg, pts, nc, nr):
        return _Miss(
            "wrong_board_size",
            f"the board in view has {max(nc, nr)}x{min(nc, nr)} inner corners, the spec says {cols}x{rows}",
        )
    ew = edge_width_px(gray, pts)
    if ew > opts.max_edge_width_px:
        return _Miss(
            "blurred",
            f"blurred: edge width {ew:.1f} px > {opts.max_edge_width_px:g} px (defocus or motion blur); only a partial lattice found",
        )
    # Corners whose sub-pixel window is cut by the image border are unreliable.
    h, w = gray.shape
    b = opts.partial_border_px
    keep = (pts[:, 0] >= b) & (pts[:, 0] <= w - 1 - b) & (pts[:, 1] >= b) & (pts[:, 1] <= h - 1 - b)
    pts, lg = pts[keep], lg[keep]
    if len(pts) < opts.min_partial_corners:
        return _Miss(
            "not_found",
            f"checkerboard not found (only a partial lattice of {int(keep.sum())} corners away from the border; need {opts.min_partial_corners})",
        )
    span = lg.max(axis=0) - lg.min(axis=0) + 1
    if span.min() < 4:
        # Third differences need 4 corners in a line: a 3-wide lattice cannot be verified
        # (SB sometimes skips a row in such strips).
        return _Miss(
            "not_found",
            f"checkerboard not found (partial lattice only {int(span.min())} corners wide; need 4 to verify it)",
        )
    rms = lattice_rms_px(lg, pts)
    if not rms <= opts.max_partial_lattice_rms_px:
        return _Miss(
            "lattice_inconsistent",
            f"partial checkerboard lattice {nc}x{nr} is inconsistent (lattice noise {rms:.2f} px)",
        )
    obj = np.column_stack([lg * spec.square_size_m, np.zeros(len(lg))])
    note = f"partial board: {nc}x{nr} of {cols}x{rows} corners, lattice-local ids"
    return pts, np.arange(len(pts)), obj, "checkerboard_sb_partial", rms, True, (note,)


def _charuco(gray: np.ndarray, spec: TargetSpec) -> tuple[Any, ...] | _Miss:
    import cv2

    board = spec.cv_board()
    det = cv2.aruco.CharucoDetector(board)
    corners, ids, _mcorners, mids = det.detectBoard(gray)
    n_markers = 0 if mids is None else len(mids)
    if ids is None or len(ids) < 6:
        n = 0 if ids is None else len(ids)
        return _Miss(
            "too_few_corners",
            f"ChArUco board not found ({n_markers} markers, {n} corners; need at least 6 corners)",
        )
    ids = ids.reshape(-1).astype(int)
    if board.checkCharucoCornersCollinear(ids.reshape(-1, 1).astype(np.int32)):
        return _Miss("collinear", f"ChArUco corners are collinear ({len(ids)} corners on one line)")
    pts = corners.reshape(-1, 2).astype(float)
    return pts, ids, spec.object_points(ids), "charuco", None, False, ()


def _aruco(gray: np.ndarray, spec: TargetSpec, opts: DetectOptions) -> tuple[Any, ...] | _Miss:
    import cv2

    params = cv2.aruco.DetectorParameters()
    methods = {
        "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
        "none": cv2.aruco.CORNER_REFINE_NONE,
        "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    }
    if opts.marker_refinement not in methods:
        raise InputError(
            f"unknown marker refinement {opts.marker_refinement!r}; use {', '.join(methods)}"
        )
    params.cornerRefinementMethod = methods[opts.marker_refinement]
    det = cv2.aruco.ArucoDetector(spec.aruco_dictionary(), params)
    corners, mids, _ = det.detectMarkers(gray)
    if mids is None or len(mids) == 0:
        return _Miss("no_markers", "no ArUco markers found")
    valid = set(int(i) // 4 for i in spec.point_ids())
    keep = [
        (int(m), c.reshape(4, 2))
        for m, c in zip(mids.reshape(-1), corners, strict=True)
        if int(m) in valid
    ]
    if not keep:
        return _Miss(
            "foreign_markers",
            f"markers {sorted(int(m) for m in mids.reshape(-1))} found, none belongs to the target",
        )
    ids = np.concatenate([4 * m + np.arange(4) for m, _ in keep])
    pts = np.concatenate([c for _, c in keep]).astype(float)
    method = "aruco_marker" if spec.type == "aruco_marker" else "aruco_grid"
    return pts, ids, spec.object_points(ids), method, None, False, ()


def detect_image(
    path: str | os.PathLike[str], spec: TargetSpec, *, options: DetectOptions | None = None
) -> ViewObservation | DetectionFailure:
    """Detect ``spec`` in one image file; never raises for a bad image (returns a failure)."""
    import cv2

    opts = options or DetectOptions()
    p = Path(path)
    name = p.stem
    try:
        gray = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    except cv2.error:
        gray = None
    if gray is None or gray.size == 0:
        return DetectionFailure(
            name, str(p), "cannot read image (missing, corrupt or not an image)", "unreadable"
        )
    if spec.type == "checkerboard":
        res = _checkerboard(gray, spec, opts)
    elif spec.type == "charuco":
        res = _charuco(gray, spec)
    else:
        res = _aruco(gray, spec, opts)
    if isinstance(res, _Miss):
        return DetectionFailure(name, str(p), res.reason, res.code)
    pts, ids, obj, method, rms, local, notes = res
    ew = edge_width_px(gray, pts)
    if np.isfinite(ew) and ew > opts.max_edge_width_px:
        return DetectionFailure(
            name,
            str(p),
            f"blurred: edge width {ew:.1f} px > {opts.max_edge_width_px:g} px (defocus or motion blur)",
            "blurred",
        )
    h, w = gray.shape
    return ViewObservation(
        name=name,
        ids=np.asarray(ids, dtype=int),
        image_points=np.asarray(pts, dtype=float),
        object_points=np.asarray(obj, dtype=float),
        image_size=(int(w), int(h)),
        method=method,
        path=str(p),
        edge_width_px=float(ew),
        lattice_rms_px=None if rms is None else float(rms),
        local_ids=bool(local),
        notes=tuple(notes),
    )


@single_threaded_blas
def detect_images(
    images: Sequence[str | os.PathLike[str]],
    spec: TargetSpec,
    *,
    options: DetectOptions | None = None,
    n_jobs: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> DetectionResult:
    """Detect the target in every image, in parallel threads (BLAS on one thread: the
    small SVDs of the lattice checks otherwise contend across threads, 0.26 → 0.13 s on
    20 images).

    Parameters
    ----------
    n_jobs : int, optional
        Worker threads (default: CPU count; 1 runs inline).
    progress : callable, optional
        Called with 1 after each image.

    Images whose size differs from the first readable image are failures.
    """
    import threading

    from calibkit.imagefiles import check_image_file

    opts = options or DetectOptions()
    paths = [str(p) for p in images]
    if not paths:
        raise InputError("no images given")
    for p in paths:  # a FIFO, a folder or a 400-megapixel PNG is refused before any search
        check_image_file(p, max_pixels=opts.max_pixels)
    n_jobs = n_jobs or os.cpu_count() or 1
    stop, lock, seen = threading.Event(), threading.Lock(), {"wrong": 0, "found": 0}

    def one(p: str) -> ViewObservation | DetectionFailure:
        if stop.is_set():
            return DetectionFailure(Path(p).stem, p, FAILURE_CODES["skipped"], "skipped")
        r = detect_image(p, spec, options=opts)
        with lock:
            if not isinstance(r, DetectionFailure):
                seen["found"] += 1
            elif r.code in ("wrong_board_size", "lattice_mismatch"):
                seen["wrong"] += 1
            if seen["wrong"] >= max(opts.wrong_size_stop, 3 * seen["found"]):
                stop.set()
        return r

    results: list[ViewObservation | DetectionFailure]
    if n_jobs <= 1 or len(paths) <= 2:
        results = []
        for p in paths:
            results.append(one(p))
            if progress:
                progress(1)
    else:
        # Threads, not processes: OpenCV's detectors release the GIL, and on this 2-core
        # machine a process pool cost more to start and to return results through than it
        # saved (20 images 1280x720: 0.95 s in processes, 0.23 s in threads, 0.28 s serial).
        from concurrent.futures import ThreadPoolExecutor

        # One image per thread and no OpenCV worker pool under it: the pool's start-up
        # on the first parallel call cost 30-40 ms, and its threads only compete with ours.
        results = []
        with opencv_threads(1):
            with ThreadPoolExecutor(max_workers=min(n_jobs, len(paths))) as ex:
                for r in ex.map(one, paths):
                    results.append(r)
                    if progress:
                        progress(1)
    views: list[ViewObservation] = []
    failures: list[DetectionFailure] = []
    size: tuple[int, int] | None = None
    for r in results:
        if isinstance(r, DetectionFailure):
            failures.append(r)
            continue
        if size is None:
            size = r.image_size
        if r.image_size != size:
            failures.append(
                DetectionFailure(
                    r.name,
                    r.path,
                    f"image size {r.image_size[0]}x{r.image_size[1]} differs from the first image's {size[0]}x{size[1]}",
                    "size_mismatch",
                )
            )
            continue
        views.append(r)
    return DetectionResult(target=spec, views=tuple(views), failures=tuple(failures))
