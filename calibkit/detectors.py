"""Detections: the boxes a detector gives, from files or from a classical colour detector.

A box is ``(x0, y0, x1, y1)`` in pixels (x1, y1 exclusive), with a class id and a
confidence. Readers:

* YOLO label text files (what YOLO and LabelImg export): one line per box,
  ``class cx cy w h [conf]``, normalised to the image size; the file stem is the frame.
* A CSV of pixel boxes: columns ``frame, class, x0, y0, x1, y1`` and optional ``conf``.

:class:`ColorDetector` finds coloured blobs (HSV thresholds + connected components); it
detects the objects of ``calibkit synth scene`` so the pipeline runs end to end without a
learned model or a network.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from calibkit.errors import InputError

__all__ = [
    "Box",
    "ColorDetector",
    "Detector",
    "detect_boxes",
    "read_boxes",
    "read_boxes_csv",
    "read_rgb",
    "read_yolo_labels",
]


@dataclass(frozen=True)
class Box:
    x0: float
    y0: float
    x1: float
    y1: float
    cls: int = 0
    conf: float = 1.0

    def as_array(self) -> np.ndarray:
        return np.array([self.x0, self.y0, self.x1, self.y1])


class Detector(Protocol):
    """Anything that turns an RGB image (H, W, 3) uint8 into boxes."""

    def __call__(self, rgb: np.ndarray) -> list[Box]: ...


def read_rgb(path: str | os.PathLike[str]) -> np.ndarray:
    """A colour image as RGB (H, W, 3) uint8, for a :class:`Detector`."""
    import cv2

    from calibkit.imagefiles import check_image_file

    img = cv2.imread(str(check_image_file(path, option="")), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: cannot read colour image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_yolo_labels(path: str | os.PathLike[str], image_size: tuple[int, int]) -> list[Box]:
    """Boxes of one YOLO label file; ``image_size`` is (width, height) in pixels."""
    p = Path(path)
    w, h = image_size
    out = []
    from calibkit.paths import read_text

    text = read_text(p, what="YOLO label file")
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.split()
        if not s:
            continue
        if len(s) not in (5, 6):
            raise InputError(
                f"{p}: line {lineno}: expected 'class cx cy w h [conf]', got {len(s)} fields"
            )
        try:
            cls = int(s[0])
            cx, cy, bw, bh = (float(v) for v in s[1:5])
            conf = float(s[5]) if len(s) == 6 else 1.0
        except ValueError:
            raise InputError(f"{p}: line {lineno}: not numbers: {line.strip()!r}") from None
        if not all(0.0 <= v <= 1.5 for v in (cx, cy, bw, bh)):  # NaN fails too
            raise InputError(
                f"{p}: line {lineno}: YOLO coordinates are normalised to [0, 1], got {line.strip()!r}"
            )
        _check_confidence(conf, f"{p}: line {lineno}")
        out.append(
            Box(
                (cx - bw / 2) * w,
                (cy - bh / 2) * h,
                (cx + bw / 2) * w,
                (cy + bh / 2) * h,
                cls,
                conf,
            )
        )
    return out


#: Largest |pixel coordinate| of a box: beyond, not an image this machine holds.
MAX_BOX_PX = 1e6


def _check_confidence(conf: float, where: str) -> None:
    if not 0.0 <= conf <= 1.0:  # NaN fails too
        raise InputError(f"{where}: confidence {conf} is not a probability in [0, 1]")


def read_boxes_csv(path: str | os.PathLike[str]) -> dict[str, list[Box]]:
    """Boxes per frame from a CSV with ``frame, class, x0, y0, x1, y1[, conf]`` (pixels)."""
    from calibkit.io import read_csv_table

    t = read_csv_table(path)
    need = ["frame", "class", "x0", "y0", "x1", "y1"]
    missing = [c for c in need if c not in t.header]
    if missing:
        raise InputError(
            f"{t.source}: missing column(s) {', '.join(missing)}; found: {', '.join(t.header)}"
        )
    xy = t.floats(["x0", "y0", "x1", "y1"])
    far = np.flatnonzero(np.abs(xy).max(axis=1, initial=0) > MAX_BOX_PX)
    if far.size:
        raise InputError(
            f"{t.source}: line {t.lines[far[0]]}: box corner beyond {MAX_BOX_PX:g} px; x0 y0 x1 y1 "
            "are pixels"
        )
    cls_f = t.floats(["class"]).ravel()
    frac = np.flatnonzero(cls_f != np.round(cls_f))
    if frac.size:
        raise InputError(
            f"{t.source}: line {t.lines[frac[0]]}: class {cls_f[frac[0]]:g} is not a whole number"
        )
    cls = cls_f.astype(int)
    conf = t.floats(["conf"]).ravel() if "conf" in t.header else np.ones(len(xy))
    for k, q in enumerate(conf):
        _check_confidence(float(q), f"{t.source}: line {t.lines[k]}")
    out: dict[str, list[Box]] = {}
    for f, b, c, q in zip(t.column("frame"), xy, cls, conf, strict=True):
        out.setdefault(f, []).append(
            Box(float(b[0]), float(b[1]), float(b[2]), float(b[3]), cls=int(c), conf=float(q))
        )
    return out


@dataclass(frozen=True)
class ColorDetector:
    """Blobs within an HSV range (OpenCV hue 0..180; red wraps, hence two ranges)."""

    hue_ranges: Sequence[tuple[int, int]] = ((0, 10), (170, 180))
    min_saturation: int = 100
    min_value: int = 60
    min_area_px: int = 40
    cls: int = 0

    def __call__(self, rgb: np.ndarray) -> list[Box]:
        import cv2

        hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
        mask = np.zeros(hsv.shape[:2], np.uint8)
        for lo, hi in self.hue_ranges:
            mask |= cv2.inRange(hsv, (lo, self.min_saturation, self.min_value), (hi, 255, 255))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        boxes = []
        for i in range(1, n):
            x, y, w, h, area = stats[i]
            if area >= self.min_area_px:
                boxes.append(Box(float(x), float(y), float(x + w), float(y + h), self.cls, 1.0))
        return boxes


def read_boxes(spec: str | os.PathLike[str], image_size: tuple[int, int]) -> dict[str, list[Box]]:
    """Boxes per frame from a folder of YOLO label files (file stem = frame) or a boxes CSV."""
    p = Path(spec)
    if p.is_dir():
        files = sorted(p.glob("*.txt"))
        if not files:
            raise InputError(f"{p}: no YOLO label files (*.txt, one per frame)")
        return {f.stem: read_yolo_labels(f, image_size) for f in files}
    if not p.exists():
        raise InputError(f"{p}: no such label folder or boxes CSV")
    return read_boxes_csv(p)


def detect_boxes(
    images: str | os.PathLike[str],
    detector: Detector | None = None,
    *,
    image_size: tuple[int, int] | None = None,
) -> dict[str, list[Box]]:
    """Boxes per frame (file stem) from colour images run through ``detector``
    (default: :class:`ColorDetector`). With ``image_size`` (width, height: the camera's,
    i.e. the depth image's) an image of another size is an error: its boxes would be
    read in the wrong pixels (a colour stream not registered to the depth stream)."""
    from calibkit.detect import list_images

    det = detector or ColorDetector()
    out = {}
    for f in list_images(images):
        rgb = read_rgb(f)
        h, w = rgb.shape[:2]
        if image_size is not None and (w, h) != tuple(image_size):
            raise InputError(
                f"{f}: colour image size {w}x{h} differs from the camera and depth images' "
                f"{image_size[0]}x{image_size[1]}: register the colour stream to depth (aligned frames)"
            )
        out[f.stem] = det(rgb)
    return out
