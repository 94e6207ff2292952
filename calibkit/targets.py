"""Calibration targets: specs (YAML, ``kind: target``), object points, printable renderings.

Board frame (``target``), for every type: origin on the board plane, x to the
right and y down as the board is printed, z = x × y pointing *into* the board
(OpenCV's convention). Units are metres.

* ``checkerboard`` — ``inner_corners: [cols, rows]``, ``square_size_m``. Origin at
  the first inner corner; point ``k = r * cols + c`` is at ``(c·s, r·s, 0)``.
* ``charuco`` — ``squares: [cols, rows]``, ``square_size_m``, ``marker_size_m``,
  ``dictionary``, ``legacy_pattern`` (OpenCV changed the layout of boards with an
  even number of rows in 4.6; the spec must say which one was printed). Origin at
  the board's top-left outer corner (OpenCV ``CharucoBoard``).
* ``aruco_grid`` — ``markers: [cols, rows]``, ``marker_size_m``,
  ``marker_separation_m``, ``dictionary``, ``first_id``. Origin at the top-left
  corner of the first marker (OpenCV ``GridBoard``); point id = 4 · marker_id + corner.
* ``aruco_marker`` — one marker: ``marker_size_m``, ``dictionary``, ``marker_id``.
  Origin at the marker centre, x right, y up, z out of the marker (OpenCV's
  ``solvePnP`` square-marker convention), corners in OpenCV order.

``dictionary`` is an OpenCV name (``DICT_5X5_100``, ``DICT_APRILTAG_36h11``, …) or
the path of an OpenCV dictionary YAML file (``nmarkers``, ``markersize``, ``marker_K``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.errors import InputError

__all__ = ["TARGET_TYPES", "TargetSpec", "load_target", "render_target"]

TARGET_TYPES = ("checkerboard", "charuco", "aruco_grid", "aruco_marker")


#: Largest PNG rendering of a board, in pixels (about 1 GB of memory while drawing).
MAX_RENDER_PIXELS = 150_000_000

#: Most inner corners (or squares, markers) along one side of a board: beyond any board
#: printed for calibration, and it bounds what a spec can make calibkit allocate.
MAX_BOARD_SIDE = 200


#: Keys a file may carry besides the spec: how it was made, and words for people.
_META_KEYS = frozenset(
    {"kind", "calibkit_version", "created_utc", "command", "inputs_sha256", "provenance",
     "description", "comment", "notes", "source"}
)  # fmt: skip
#: Every key a target spec may have (an unknown one is a typo: ``id`` for ``marker_id``
#: would silently render marker 0).
SPEC_KEYS = _META_KEYS | {
    "type", "name", "inner_corners", "squares", "markers", "square_size_m", "marker_size_m",
    "marker_separation_m", "dictionary", "legacy_pattern", "first_id", "marker_id",
}  # fmt: skip


def _check_spec_keys(d: Mapping[str, Any], source: str) -> None:
    """Every key of a spec is one calibkit knows (a typo would be silently ignored)."""
    unknown = [str(k) for k in d if k not in SPEC_KEYS]
    if unknown:
        import difflib

        usual = {
            "id": "marker_id",
            "marker": "marker_id",
            "dict": "dictionary",
            "size": "square_size_m",
        }
        near = (
            [usual[unknown[0]]]
            if unknown[0] in usual
            else difflib.get_close_matches(unknown[0], sorted(SPEC_KEYS - _META_KEYS), n=1)
        )
        hint = f" (did you mean {near[0]}?)" if near else ""
        if f"{unknown[0]}_m" in SPEC_KEYS:
            hint = f" ({unknown[0]!r} has no unit: name it {unknown[0]}_m)"
        raise InputError(
            f"{source}: unknown key {unknown[0]!r}{hint}; a target spec has "
            f"{', '.join(sorted(SPEC_KEYS - _META_KEYS))}"
        )


@dataclass(frozen=True)
class TargetSpec:
    """A calibration target; see the module docstring for each type's fields."""

    type: str
    name: str = "target"
    inner_corners: tuple[int, int] | None = None
    squares: tuple[int, int] | None = None
    markers: tuple[int, int] | None = None
    square_size_m: float | None = None
    marker_size_m: float | None = None
    marker_separation_m: float | None = None
    dictionary: str | None = None
    legacy_pattern: bool = False
    first_id: int = 0
    marker_id: int = 0
    #: where the spec was read (for relative dictionary files); not part of its identity
    source_dir: str = field(default="", compare=False)

    # -------------------------------------------------------------- construction

    @classmethod
    def from_dict(
        cls, d: Mapping[str, Any], *, source: str = "target", base_dir: str = ""
    ) -> TargetSpec:
        if not isinstance(d, Mapping):
            raise InputError(f"{source}: expected a mapping with kind: target")
        if d.get("kind", "target") != "target":
            raise InputError(f"{source}: is a calibkit '{d.get('kind')}' file, not a target spec")
        _check_spec_keys(d, source)
        t = d.get("type")
        if t not in TARGET_TYPES:
            raise InputError(
                f"{source}: unknown or missing target type {t!r}; use one of {', '.join(TARGET_TYPES)}"
            )

        def pair(key: str, lo: int) -> tuple[int, int]:
            v = d.get(key)
            if (
                not isinstance(v, (list, tuple))
                or len(v) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v)
            ):
                shown = repr(v) if len(repr(v)) < 60 else repr(v)[:57] + "..."
                raise InputError(
                    f"{source}: {key} must be [cols, rows] with positive integers, got {shown}"
                )
            if min(v) < lo or max(v) > MAX_BOARD_SIDE:
                raise InputError(
                    f"{source}: {key} {list(v)}: each must be at least {lo} and at most {MAX_BOARD_SIDE}"
                )
            return (int(v[0]), int(v[1]))

        def integer(key: str, default: int) -> int:
            v = d.get(key, default)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise InputError(f"{source}: {key} must be a non-negative integer, got {v!r}")
            return int(v)

        def length(key: str) -> float:
            if key not in d:
                bare = key.removesuffix("_m")
                hint = f" ({bare!r} has no unit: name it {key})" if bare in d else ""
                raise InputError(
                    f"{source}: missing {key}{hint}; board sizes are required, never assumed"
                )
            try:
                v = float(d[key])
            except (TypeError, ValueError):
                raise InputError(
                    f"{source}: {key} must be a number in metres, got {d[key]!r}"
                ) from None
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"{source}: {key} must be positive, got {v}")
            if v > 1.0:
                raise InputError(f"{source}: {key} = {v} m is over a metre; is it in millimetres?")
            return v

        kw: dict[str, Any] = {
            "type": t,
            "name": str(d.get("name", Path(source).stem)),
            "source_dir": base_dir,
        }
        if t == "checkerboard":
            # OpenCV's detectors refuse fewer than 3 inner corners along a side.
            kw["inner_corners"] = pair("inner_corners", 3)
            kw["square_size_m"] = length("square_size_m")
        elif t == "charuco":
            kw["squares"] = pair("squares", 2)
            c, r = kw["squares"]
            if (c - 1) * (r - 1) < 6:
                raise InputError(
                    f"{source}: squares {[c, r]} give {(c - 1) * (r - 1)} inner corners; a ChArUco "
                    "board needs at least 6 (e.g. 4x3 squares)"
                )
            kw["square_size_m"] = length("square_size_m")
            kw["marker_size_m"] = length("marker_size_m")
            if kw["marker_size_m"] >= kw["square_size_m"]:
                raise InputError(f"{source}: marker_size_m must be smaller than square_size_m")
            if "legacy_pattern" not in d:
                raise InputError(
                    f"{source}: say which ChArUco layout was printed: legacy_pattern: false "
                    "(OpenCV >= 4.6) or true (older OpenCV; differs for an even number of rows)"
                )
            kw["legacy_pattern"] = bool(d["legacy_pattern"])
        elif t == "aruco_grid":
            kw["markers"] = pair("markers", 1)
            kw["marker_size_m"] = length("marker_size_m")
            kw["marker_separation_m"] = length("marker_separation_m")
            kw["first_id"] = integer("first_id", 0)
        else:
            kw["marker_size_m"] = length("marker_size_m")
            kw["marker_id"] = integer("marker_id", 0)
        if t != "checkerboard":
            if "dictionary" not in d:
                raise InputError(f"{source}: missing dictionary (e.g. DICT_5X5_100)")
            kw["dictionary"] = str(d["dictionary"])
        spec = cls(**kw)
        dic = spec.aruco_dictionary()  # validate now, with the file name in the message
        if dic is not None:
            spec._check_ids(int(dic.bytesList.shape[0]), source)
        return spec

    def _check_ids(self, n_dict: int, source: str) -> None:
        """Every marker id of the board exists in its dictionary (OpenCV fails otherwise)."""
        if self.type == "charuco":
            c, r = self.squares or (0, 0)
            lo, hi = 0, (c * r) // 2
        elif self.type == "aruco_grid":
            c, r = self.markers or (0, 0)
            lo, hi = self.first_id, self.first_id + c * r
        else:
            lo, hi = self.marker_id or 0, (self.marker_id or 0) + 1
        if hi > n_dict:
            what = "marker_id" if self.type == "aruco_marker" else f"{self.type} ids {lo}..{hi - 1}"
            raise InputError(
                f"{source}: {what if self.type != 'aruco_marker' else f'marker_id {lo}'} beyond the "
                f"dictionary {self.dictionary}, which has ids 0..{n_dict - 1}; use a larger dictionary"
            )

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": "target", "type": self.type, "name": self.name}
        if self.type == "checkerboard":
            d |= {
                "inner_corners": list(self.inner_corners or ()),
                "square_size_m": self.square_size_m,
            }
        elif self.type == "charuco":
            d |= {
                "squares": list(self.squares or ()),
                "square_size_m": self.square_size_m,
                "marker_size_m": self.marker_size_m,
                "dictionary": self.dictionary,
                "legacy_pattern": self.legacy_pattern,
            }
        elif self.type == "aruco_grid":
            d |= {
                "markers": list(self.markers or ()),
                "marker_size_m": self.marker_size_m,
                "marker_separation_m": self.marker_separation_m,
                "dictionary": self.dictionary,
                "first_id": self.first_id,
            }
        else:
            d |= {
                "marker_size_m": self.marker_size_m,
                "dictionary": self.dictionary,
                "marker_id": self.marker_id,
            }
        return d

    # -------------------------------------------------------------- OpenCV objects

    def aruco_dictionary(self) -> Any:
        """The ``cv2.aruco.Dictionary`` (None for checkerboards)."""
        if self.dictionary is None:
            return None
        import cv2

        name = self.dictionary
        if hasattr(cv2.aruco, name) and name.startswith("DICT_"):
            return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))
        path = Path(name)
        if not path.is_absolute() and self.source_dir:
            path = Path(self.source_dir) / path
        if path.suffix.lower() in (".yml", ".yaml") and path.exists():
            from calibkit.paths import input_file

            fs = cv2.FileStorage(
                str(input_file(path, "ArUco dictionary file")), cv2.FILE_STORAGE_READ
            )
            try:
                dic = cv2.aruco.Dictionary()
                if not dic.readDictionary(fs.root()):
                    raise InputError(f"{path}: not an OpenCV ArUco dictionary file")
            finally:
                fs.release()
            return dic
        known = [n for n in dir(cv2.aruco) if n.startswith("DICT_")]
        raise InputError(
            f"unknown ArUco dictionary {name!r}; use an OpenCV name ({', '.join(known[:6])}, …) or a dictionary .yml file"
        )

    def cv_board(self) -> Any:
        """The OpenCV board object (``CharucoBoard`` / ``GridBoard``); None otherwise."""
        import cv2

        if self.type == "charuco":
            assert self.squares and self.square_size_m and self.marker_size_m
            b = cv2.aruco.CharucoBoard(
                self.squares, self.square_size_m, self.marker_size_m, self.aruco_dictionary()
            )
            b.setLegacyPattern(self.legacy_pattern)
            return b
        if self.type == "aruco_grid":
            assert self.markers and self.marker_size_m and self.marker_separation_m
            n = self.markers[0] * self.markers[1]
            ids = np.arange(self.first_id, self.first_id + n, dtype=np.int32)
            return cv2.aruco.GridBoard(
                self.markers,
                self.marker_size_m,
                self.marker_separation_m,
                self.aruco_dictionary(),
                ids,
            )
        return None

    # -------------------------------------------------------------- geometry

    @property
    def n_points(self) -> int:
        """How many identifiable points the full board has."""
        return len(self.point_ids())

    def point_ids(self) -> np.ndarray:
        """All point ids of the board (see the module docstring)."""
        if self.type == "checkerboard":
            assert self.inner_corners
            return np.arange(self.inner_corners[0] * self.inner_corners[1])
        if self.type == "charuco":
            assert self.squares
            return np.arange((self.squares[0] - 1) * (self.squares[1] - 1))
        if self.type == "aruco_grid":
            assert self.markers
            mids = np.arange(self.first_id, self.first_id + self.markers[0] * self.markers[1])
            return (4 * mids[:, None] + np.arange(4)).reshape(-1)
        return 4 * self.marker_id + np.arange(4)

    def object_points(self, ids: np.ndarray | None = None) -> np.ndarray:
        """Board-frame coordinates (n, 3) in metres of the points ``ids`` (default: all)."""
        all_ids = self.point_ids()
        if self.type == "checkerboard":
            assert self.inner_corners and self.square_size_m
            cols = self.inner_corners[0]
            k = all_ids
            P = np.column_stack(
                [
                    (k % cols) * self.square_size_m,
                    (k // cols) * self.square_size_m,
                    np.zeros(k.size),
                ]
            )
        elif self.type == "charuco":
            # OpenCV's getChessboardCorners() in float64 (OpenCV stores float32).
            assert self.squares and self.square_size_m
            n_c = self.squares[0] - 1
            k = all_ids
            s = self.square_size_m
            P = np.column_stack([(k % n_c + 1) * s, (k // n_c + 1) * s, np.zeros(k.size)])
        elif self.type == "aruco_grid":
            # OpenCV's GridBoard.getObjPoints() in float64: marker i at column i % cols, row i // cols.
            assert self.markers and self.marker_size_m and self.marker_separation_m
            s, step = self.marker_size_m, self.marker_size_m + self.marker_separation_m
            i = np.arange(self.markers[0] * self.markers[1])
            x0, y0 = (i % self.markers[0]) * step, (i // self.markers[0]) * step
            quad = np.array([[0, 0], [s, 0], [s, s], [0, s]])
            xy = np.stack([x0, y0], axis=1)[:, None, :] + quad[None]
            P = np.concatenate([xy.reshape(-1, 2), np.zeros((xy.shape[0] * 4, 1))], axis=1)
        else:
            assert self.marker_size_m
            h = self.marker_size_m / 2
            P = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        if ids is None:
            return P
        index = {int(i): k for k, i in enumerate(all_ids)}
        ids = np.asarray(ids).reshape(-1)
        try:
            return P[[index[int(i)] for i in ids]]
        except KeyError as exc:
            raise InputError(f"point id {exc.args[0]} is not on target {self.name!r}") from None

    def size_m(self) -> tuple[float, float]:
        """Printed width and height of the pattern (without margins), metres."""
        if self.type == "checkerboard":
            assert self.inner_corners and self.square_size_m
            return (
                (self.inner_corners[0] + 1) * self.square_size_m,
                (self.inner_corners[1] + 1) * self.square_size_m,
            )
        if self.type == "charuco":
            assert self.squares and self.square_size_m
            return (self.squares[0] * self.square_size_m, self.squares[1] * self.square_size_m)
        if self.type == "aruco_grid":
            assert self.markers and self.marker_size_m and self.marker_separation_m
            mx, my = self.markers
            s, g = self.marker_size_m, self.marker_separation_m
            return (mx * s + (mx - 1) * g, my * s + (my - 1) * g)
        assert self.marker_size_m
        return (self.marker_size_m, self.marker_size_m)

    def page_from_board(self) -> tuple[np.ndarray, np.ndarray]:
        """The affine map ``page = A @ (X, Y) + b`` from board-frame coordinates (m) to the
        printed page's coordinates (origin at the pattern's top-left corner, y down)."""
        if self.type == "checkerboard":
            assert self.square_size_m
            return np.eye(2), np.array([self.square_size_m, self.square_size_m])
        if self.type == "aruco_marker":
            assert self.marker_size_m
            h = self.marker_size_m / 2
            return np.diag([1.0, -1.0]), np.array([h, h])
        return np.eye(2), np.zeros(2)

    def centre(self) -> np.ndarray:
        """The centre of the printed pattern in the board frame (m; z = 0)."""
        w, h = self.size_m()
        A, b = self.page_from_board()
        page = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
        xy = (page - b) @ np.linalg.inv(A).T
        return np.array([*xy.mean(axis=0), 0.0])

    def R_cam_target_frontal(self) -> np.ndarray:
        """Rotation ``R_cam_target`` of the board seen frontally and upright by a camera:
        identity for boards (z into the board), a flip about x for a single marker
        (z out of the marker)."""
        return np.diag([1.0, -1.0, -1.0]) if self.type == "aruco_marker" else np.eye(3)

    def black_rectangles(self) -> list[tuple[float, float, float, float]]:
        """The pattern as black rectangles ``(x, y, w, h)`` in metres, page coordinates
        (origin at the pattern's top-left, y down). Used for vector rendering."""
        rects: list[tuple[float, float, float, float]] = []
        if self.type == "checkerboard":
            assert self.inner_corners and self.square_size_m
            s = self.square_size_m
            for r in range(self.inner_corners[1] + 1):
                for c in range(self.inner_corners[0] + 1):
                    if (r + c) % 2 == 0:
                        rects.append((c * s, r * s, s, s))
            return rects
        dic = self.aruco_dictionary()
        n_bits = int(dic.markerSize)

        def marker(mid: int, x0: float, y0: float, size: float) -> None:
            import cv2

            bits = cv2.aruco.Dictionary.getBitsFromByteList(dic.bytesList[mid : mid + 1], n_bits)
            cells = np.zeros((n_bits + 2, n_bits + 2), dtype=np.uint8)
            cells[1:-1, 1:-1] = bits
            m = size / (n_bits + 2)
            for i in range(n_bits + 2):
                j = 0
                while j < n_bits + 2:  # merge horizontal runs of black cells
                    if cells[i, j] == 0:
                        k = j
                        while k < n_bits + 2 and cells[i, k] == 0:
                            k += 1
                        rects.append((x0 + j * m, y0 + i * m, (k - j) * m, m))
                        j = k
                    else:
                        j += 1

        if self.type == "aruco_marker":
            assert self.marker_size_m
            marker(self.marker_id, 0.0, 0.0, self.marker_size_m)
            return rects
        board = self.cv_board()
        obj = np.asarray(board.getObjPoints(), dtype=float)
        ids = np.asarray(board.getIds()).reshape(-1)
        if self.type == "charuco":
            assert self.squares and self.square_size_m
            s = self.square_size_m
            centres = obj.mean(axis=1)[:, :2]
            occupied = {(int(cx // s), int(cy // s)) for cx, cy in centres}
            for r in range(self.squares[1]):
                for c in range(self.squares[0]):
                    if (c, r) not in occupied:
                        rects.append((c * s, r * s, s, s))
        for mid, quad in zip(ids, obj, strict=True):
            x0, y0 = quad[:, 0].min(), quad[:, 1].min()
            marker(int(mid), float(x0), float(y0), float(quad[:, 0].max() - x0))
        return rects


def load_target(path: str | os.PathLike[str]) -> TargetSpec:
    """Read a target spec YAML (``kind: target``)."""
    from calibkit.io import read_yaml
    from calibkit.paths import input_file

    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: target spec not found")
    input_file(p, "target spec")
    return TargetSpec.from_dict(read_yaml(p), source=str(p), base_dir=str(p.parent))


# --------------------------------------------------------------------------- rendering


#: Paper sizes (mm, portrait) a board page is printed on, smallest first per series.
PAPER_SIZES_MM = {
    "ISO": (("A4", 210.0, 297.0), ("A3", 297.0, 420.0), ("A2", 420.0, 594.0),
            ("A1", 594.0, 841.0), ("A0", 841.0, 1189.0)),
    "US": (("Letter", 215.9, 279.4), ("Tabloid", 279.4, 431.8), ("ARCH C", 457.2, 609.6),
           ("ARCH D", 609.6, 914.4), ("ARCH E", 914.4, 1219.2)),
}  # fmt: skip


def paper_for(width_mm: float, height_mm: float) -> str:
    """The smallest ISO and US paper a page of this size fits on at 100 %, with the
    orientation ("A3 landscape or Tabloid landscape"), or what to do when none does."""
    names = []
    for series in PAPER_SIZES_MM.values():
        for name, a, b in series:
            orient = next(
                (o for o, pw, ph in (("portrait", a, b), ("landscape", b, a))
                 if width_mm <= pw + 1e-6 and height_mm <= ph + 1e-6),
                None,
            )  # fmt: skip
            if orient:
                names.append(f"{name} {orient}")
                break
    if not names:
        return "no common paper (larger than A0): print on a plotter or as tiles, or choose a smaller board"
    return " or ".join(names)


def render_target(
    spec: TargetSpec, path: str | os.PathLike[str], *, dpi: int = 300, margin_m: float = 0.015
) -> dict[str, Any]:
    """Write a printable rendering at true scale (PNG with DPI metadata, SVG or PDF).

    The pattern is drawn as vector rectangles with a white quiet zone, a 100 mm
    (or 50 / 20 mm for small boards) scale bar and the spec in the bottom margin.

    Returns
    -------
    dict
        ``page_size_mm``, ``pattern_size_mm`` and ``format``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from calibkit.io import atomic_path

    p = Path(path)
    fmt = p.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg", "pdf"):
        raise InputError(f"{p}: render to .png, .svg or .pdf")
    if dpi < 72 or dpi > 2400:
        raise InputError(f"--dpi {dpi} is outside 72..2400")
    w, h = spec.size_m()
    footer = 0.022
    inch = 0.0254
    # Whole pixels at the chosen dpi, so the raster scale is exact (no resampling of the page).
    page_w = np.ceil((w + 2 * margin_m) / inch * dpi) / dpi * inch
    page_h = np.ceil((h + 2 * margin_m + footer) / inch * dpi) / dpi * inch
    px = round(page_w / inch * dpi) * round(page_h / inch * dpi)
    if fmt == "png" and px > MAX_RENDER_PIXELS:
        raise InputError(
            f"{p}: a {page_w * 1000:.0f} x {page_h * 1000:.0f} mm page at {dpi} dpi is {px / 1e6:.0f} million "
            f"pixels (at most {MAX_RENDER_PIXELS / 1e6:.0f}); render to .svg or .pdf (vector: exact at any "
            "size) or lower --dpi"
        )
    fig = Figure(figsize=(page_w / inch, page_h / inch), dpi=dpi)
    FigureCanvasAgg(fig)  # its own canvas: no global backend is chosen
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, page_w)
    ax.set_ylim(page_h, 0)  # y down, like the board frame
    ax.set_axis_off()
    for x, y, rw, rh in spec.black_rectangles():
        ax.add_patch(
            Rectangle(
                (margin_m + x, margin_m + y),
                rw,
                rh,
                facecolor="black",
                edgecolor="none",
                antialiased=False,
            )
        )
    # Scale bar under the pattern.
    bar = next(b for b in (0.1, 0.05, 0.02, 0.01) if b <= max(w, 0.011))
    y0 = margin_m + h + 0.006
    ax.add_patch(Rectangle((margin_m, y0), bar, 0.0015, facecolor="black", edgecolor="none"))
    for k in range(round(bar / 0.01) + 1):
        ax.add_patch(
            Rectangle(
                (margin_m + k * 0.01 - 0.0001, y0 - 0.0015), 0.0002, 0.0015, facecolor="black"
            )
        )
    ax.text(
        margin_m + bar + 0.003,
        y0 + 0.0012,
        f"{bar * 1000:.0f} mm: measure after printing",
        fontsize=7,
        va="bottom",
    )
    desc = {k: v for k, v in spec.to_dict().items() if k not in ("kind",)}
    text = "  ".join(f"{k}: {v}" for k, v in desc.items())
    ax.text(margin_m, y0 + 0.0085, f"calibkit target — {text}", fontsize=6.5, va="top", wrap=True)
    ax.text(
        margin_m,
        y0 + 0.0135,
        "Print at 100 % (no fit-to-page); glue flat on a rigid plate.",
        fontsize=6.5,
        va="top",
    )
    with atomic_path(p) as tmp:
        if fmt == "png":
            fig.savefig(tmp, format="png", dpi=dpi)
        else:
            fig.savefig(tmp, format=fmt)
    return {
        "format": fmt,
        "page_size_mm": (page_w * 1000, page_h * 1000),
        "pattern_size_mm": (w * 1000, h * 1000),
    }
