"""Pose files: one registry of formats, one detector, one reader and one writer.

=================  ==========  =======================================================
name               suffixes    content (translations in metres)
=================  ==========  =======================================================
``csv``            .csv        calibkit pose CSV (:mod:`calibkit.io`): quaternion, 4x4 or
                               Euler columns, optional ``id``
``tum``            .txt        ``timestamp tx ty tz qx qy qz qw`` per line (TUM RGB-D,
                               ORB-SLAM); ids are the timestamps
``kitti``          .txt        12 numbers per line, ``[R | t]`` row-major; ids = line index
``matrix4x4``      .txt        16 numbers per line, or blocks of four lines of 4 numbers
``visp-pose``      .yaml .yml  one ViSP ``vpPoseVector`` (``tx ty tz tux tuy tuz``, θu)
``moveit-samples`` .json       MoveIt Calibration ``pose_samples.json``: ``[T_base_ee,
                               T_cam_target]`` pairs; read only, ``part`` = robot | target
``camodocal``      .yaml .yml  CamOdoCal ``TransformPairsInput.yml`` (``T1_i``, ``T2_i``);
                               read only, ``part`` = T1 | T2
=================  ==========  =======================================================

Also here: :func:`read_transform_file`, one named transform in a YAML file (``matrix``,
or ``translation_m`` + ``quaternion_xyzw``), e.g. ``T_imu_cam`` or ``T_ee_tool``.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.errors import CalibkitWarning, InputError
from calibkit.io import PoseTable, read_poses_csv, read_yaml, write_poses_csv

__all__ = [
    "POSE_FILE_FORMATS",
    "POSE_FORMATS",
    "PoseFormat",
    "detect_pose_format",
    "read_pose_file",
    "read_transform_file",
    "read_tum_stream",
    "read_visp_pose_vector",
    "register_pose_format",
    "time_ordered",
    "write_pose_file",
]


@dataclass(frozen=True)
class PoseFormat:
    """A pose-file format: ``read(path, part, unit)``, ``write(path, table, options)``
    (None: read only), ``sniff(path, head)`` recognising it by its first 2000 characters."""

    name: str
    suffixes: tuple[str, ...]
    description: str
    read: Callable[[Path, str | None, str | None], PoseTable]
    write: Callable[[Path, PoseTable, dict[str, Any]], None] | None = None
    sniff: Callable[[Path, str], bool] | None = None


_REGISTRY: dict[str, PoseFormat] = {}


def register_pose_format(fmt: PoseFormat) -> None:
    """Add a pose format (or replace the one of that name)."""
    _REGISTRY[fmt.name] = fmt


def _format(name: str) -> PoseFormat:
    if name not in _REGISTRY:
        raise InputError(f"unknown pose format {name!r}; use one of {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def detect_pose_format(path: str | os.PathLike[str], *, output: bool = False) -> str | None:
    """The pose format of ``path`` from its suffix and (inputs) its content; None when it
    is not a pose file (e.g. a camera file). A ``.txt`` is ambiguous: an error asks for
    the format."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".csv":
        return "csv"
    if ext == ".txt" and not output and p.is_file():
        from calibkit.camera._files import is_rs_enumerate_text
        from calibkit.paths import input_file

        with open(input_file(p, "file"), encoding="utf-8", errors="replace") as fh:
            if is_rs_enumerate_text(fh.read(1 << 20)):
                return None  # rs-enumerate-devices -c: a camera file
    if ext == ".txt":
        raise InputError(
            f"{p}: a .txt pose file may be TUM, KITTI or 4x4 matrices; say which with --{'to' if output else 'from'} tum|kitti|matrix4x4"
        )
    if output or not p.exists():
        return None
    from calibkit.paths import input_file

    with open(input_file(p, "file"), encoding="utf-8", errors="replace") as fh:
        head = fh.read(2000)
    for f in _REGISTRY.values():
        if ext in f.suffixes and f.sniff is not None and f.sniff(p, head):
            return f.name
    return None


def read_pose_file(
    path: str | os.PathLike[str],
    fmt: str | None = None,
    *,
    part: str | None = None,
    unit: str | None = None,
) -> PoseTable:
    """Poses from a file as a :class:`calibkit.io.PoseTable` (metres); ``fmt`` detected
    when not given (see the module table). ``part`` picks the pose set of a paired file;
    ``unit`` is the translation unit of a CSV whose columns do not state it."""
    p = Path(path)
    name = fmt if fmt is not None else detect_pose_format(p)
    if name is None:
        raise InputError(f"{p}: cannot tell the pose format; give it ({', '.join(_REGISTRY)})")
    f = _format(name)
    if name != "csv" and not p.is_file():
        raise InputError(f"{p}: file not found")
    return f.read(p, part, unit)


def write_pose_file(
    path: str | os.PathLike[str], table: PoseTable, fmt: str, **options: Any
) -> None:
    """Write a pose table atomically as ``fmt``; CSV takes ``form`` (quat | matrix |
    euler), ``euler_seq`` and ``degrees``. TUM needs numeric ids (timestamps), ViSP
    exactly one pose; the MoveIt and CamOdoCal pair files are read only."""
    f = _format(fmt)
    if f.write is None:
        raise InputError(
            f"{fmt} files pair two pose sets; calibkit reads them but writes pose tables (CSV) instead"
        )
    f.write(Path(path), table, options)


# --------------------------------------------------------------------------- text trajectories


def _numeric_lines(path: Path) -> list[tuple[int, list[float]]]:
    from calibkit.paths import read_text

    text = read_text(path, what="pose file")
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].replace(",", " ").split()
        if not s:
            continue
        try:
            out.append((lineno, [float(v) for v in s]))
        except ValueError:
            raise InputError(
                f"{path}: line {lineno}: not all numbers: {line.strip()[:60]!r}"
            ) from None
    if not out:
        raise InputError(f"{path}: no poses (empty file)")
    return out


def _read_tum(p: Path, part: str | None, unit: str | None) -> PoseTable:
    """A TUM file as it is: time stamps must increase (``convert`` keeps the row order;
    :func:`read_tum_stream` sorts a recording instead)."""
    stamps, T, lines = _tum_rows(p, unit)
    for k in np.flatnonzero(np.diff(stamps) <= 0):
        what = "repeats" if stamps[k + 1] == stamps[k] else "goes back from"
        raise InputError(
            f"{p}: line {lines[k + 1]}: timestamp {stamps[k + 1]:.6f} {what} {stamps[k]:.6f} "
            f"(line {lines[k]}); TUM timestamps must increase"
        )
    return PoseTable(T, tuple(f"{t:.6f}" for t in stamps), source=str(p))


def read_tum_stream(p: Path, unit: str | None = None) -> PoseTable:
    """A TUM recording as a stream: sorted by time (a warning when it was not), a repeated
    stamp (the official TUM ground truth has one) keeping its first pose, with a count."""
    stamps, T, _ = _tum_rows(p, unit)
    stamps, T = time_ordered(stamps, T, str(p))
    return PoseTable(T, tuple(f"{t:.6f}" for t in stamps), source=str(p))


def time_ordered(t: np.ndarray, T: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """A stream's times (s) and poses sorted by time (a warning when they were not) and
    without repeated times (the first pose at each kept; a warning with the count)."""
    order = np.argsort(t, kind="stable")
    if np.any(np.diff(order) < 0):
        warnings.warn(
            f"{where}: timestamps not in increasing order; poses sorted by time",
            CalibkitWarning,
            stacklevel=3,
        )
    t, T = t[order], T[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    if not keep.all():
        warnings.warn(
            f"{where}: {int((~keep).sum())} pose(s) repeat an earlier time stamp; the first pose "
            "at each time is kept",
            CalibkitWarning,
            stacklevel=3,
        )
        t, T = t[keep], T[keep]
    return t, T


def _tum_rows(p: Path, unit: str | None) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Time stamps (s, to the µs TUM prints), poses (n, 4, 4) and file lines of a TUM file."""
    from calibkit.geometry import QUAT_NORM_SILENT, check_quaternion_xyzw, transform_from_quat_xyzw

    rows = _numeric_lines(p)
    bad = [ln for ln, v in rows if len(v) != 8]
    if bad:
        raise InputError(
            f"{p}: line {bad[0]}: TUM poses have 8 numbers (timestamp tx ty tz qx qy qz qw)"
        )
    V = np.array([v for _, v in rows])
    lines = [ln for ln, _ in rows]
    bad = np.flatnonzero(~np.isfinite(V[:, 0]))
    if bad.size:
        raise InputError(
            f"{p}: line {lines[bad[0]]}: timestamp {V[bad[0], 0]}; TUM timestamps are finite seconds"
        )
    norm_off = np.abs(np.linalg.norm(V[:, 4:], axis=1) - 1)
    worst = int(np.argmax(norm_off))
    # the row a bad quaternion is on; the renormalised ones summed up in one warning
    check_quaternion_xyzw(V[worst, 4:], source=f"{p}:{lines[worst]}", silent_tol=np.inf)
    if norm_off[worst] > QUAT_NORM_SILENT:
        n = int((norm_off > QUAT_NORM_SILENT).sum())
        warnings.warn(
            f"{p}: {n} of {len(V)} quaternions off unit norm by up to {norm_off[worst]:.3g} "
            "(printed to few digits); renormalised",
            CalibkitWarning,
            stacklevel=2,
        )
    q = V[:, 4:] / np.linalg.norm(V[:, 4:], axis=1, keepdims=True)
    T = np.array([transform_from_quat_xyzw(qi, ti) for qi, ti in zip(q, V[:, 1:4], strict=True)])
    stamps = np.array([float(f"{t:.6f}") for t in V[:, 0]])  # seconds, µs resolution
    T[:, :3, 3] *= _unit_scale(unit, p)
    return stamps, T, lines


def _write_tum(p: Path, table: PoseTable, options: dict[str, Any]) -> None:
    from calibkit.geometry import quat_xyzw_from_matrix
    from calibkit.io import atomic_write

    T = np.asarray(table.T, float).reshape(-1, 4, 4)
    try:
        ts = [float(i) for i in table.ids] if table.ids is not None else None
    except ValueError:
        ts = None
    if ts is None:
        raise InputError(
            f"{p}: TUM files need a timestamp per pose; the table's ids are not numbers (give a CSV whose id column holds the times in s)"
        )
    q = quat_xyzw_from_matrix(T[:, :3, :3])
    with atomic_write(p) as fh:
        fh.write(
            "# timestamp tx ty tz qx qy qz qw  (TUM; metres, quaternion [x, y, z, w]; written by calibkit)\n"
        )
        for t, M, qq in zip(ts, T, q, strict=True):
            fh.write(f"{t:.6f} " + " ".join(f"{v:.12g}" for v in (*M[:3, 3], *qq)) + "\n")


def _read_kitti(p: Path, part: str | None, unit: str | None) -> PoseTable:
    from calibkit.geometry import check_transform

    rows = _numeric_lines(p)
    bad = [ln for ln, v in rows if len(v) != 12]
    if bad:
        raise InputError(f"{p}: line {bad[0]}: KITTI poses have 12 numbers (3x4 [R | t] row-major)")
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    T[:, :3, :] = np.array([v for _, v in rows]).reshape(-1, 3, 4)
    for k, (ln, _) in enumerate(rows):
        T[k] = check_transform(T[k], source=f"{p}:{ln}")
    T[:, :3, 3] *= _unit_scale(unit, p)
    return PoseTable(T, tuple(str(i) for i in range(len(T))), source=str(p))


def _write_kitti(p: Path, table: PoseTable, options: dict[str, Any]) -> None:
    from calibkit.io import atomic_write

    with atomic_write(p) as fh:
        for M in np.asarray(table.T, float).reshape(-1, 4, 4):
            fh.write(" ".join(f"{v:.12e}" for v in M[:3, :].ravel()) + "\n")


def _read_matrix4x4(p: Path, part: str | None, unit: str | None) -> PoseTable:
    """16 numbers per line, or blocks of 4 lines of 4 numbers; optionally a first line
    holding only the count of matrices, and an id as the first field of each 16-number line
    (``id m00 … m33``, ids that are not numbers) or before each block (a line of one
    token)."""
    from calibkit.geometry import check_transform

    rows, ids = _matrix_lines(p)
    if all(len(v) == 16 for _, v in rows):
        M = np.array([v for _, v in rows]).reshape(-1, 4, 4)
        lines = [ln for ln, _ in rows]
    elif all(len(v) == 4 for _, v in rows) and len(rows) % 4 == 0:
        M = np.array([v for _, v in rows]).reshape(-1, 4, 4)
        lines = [rows[4 * k][0] for k in range(len(M))]
    else:
        raise InputError(
            f"{p}: 4x4 matrices are 16 numbers per line or blocks of 4 lines of 4 numbers (line counts do not fit)"
        )
    if ids is not None and len(ids) != len(M):
        raise InputError(f"{p}: {len(ids)} ids for {len(M)} matrices")
    for k, (ln, Mi) in enumerate(zip(lines, M, strict=True)):
        if not np.allclose(Mi[3], [0, 0, 0, 1], atol=1e-9):
            raise InputError(
                f"{p}: matrix at line {ln}: last row is {Mi[3].tolist()}, not [0, 0, 0, 1]"
            )
        M[k] = check_transform(Mi, source=f"{p}:{ln}")
    M[:, :3, 3] *= _unit_scale(unit, p)
    names = ids if ids is not None else tuple(str(i) for i in range(len(M)))
    return PoseTable(M, names, source=str(p))


def _unit_scale(unit: str | None, p: Path) -> float:
    """Metres per unit of a text pose file's translations (``--unit``; default m)."""
    from calibkit.io import LENGTH_UNITS_M

    if unit is None:
        return 1.0
    if unit not in LENGTH_UNITS_M:
        raise InputError(f"{p}: unknown unit {unit!r}; use one of {', '.join(LENGTH_UNITS_M)}")
    return float(LENGTH_UNITS_M[unit])


def _matrix_lines(p: Path) -> tuple[list[tuple[int, list[float]]], tuple[str, ...] | None]:
    """The numeric lines of a 4x4 matrix file and the ids, if it has them: a leading count
    line (one integer equal to the number of matrices that follow) is dropped; a
    non-numeric first token on a 16-number line, or a line of one non-numeric token before
    each 4-line block, is that matrix's id."""
    from calibkit.paths import read_text

    text = read_text(p, what="pose file")
    rows: list[tuple[int, list[float]]] = []
    ids: list[str] = []
    pending: str | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        tok = line.split("#", 1)[0].replace(",", " ").split()
        if not tok:
            continue
        head = tok[0]
        try:
            float(head)
            numeric_head = True
        except ValueError:
            numeric_head = False
        if not numeric_head and len(tok) in (1, 17):
            if len(tok) == 1:
                pending = head
                continue
            ids.append(head)
            tok = tok[1:]
        elif pending is not None:
            ids.append(pending)
            pending = None
        try:
            rows.append((lineno, [float(v) for v in tok]))
        except ValueError:
            raise InputError(
                f"{p}: line {lineno}: not all numbers: {line.strip()[:60]!r}"
            ) from None
    if not rows:
        raise InputError(f"{p}: no poses (empty file)")
    # a count header: one integer that equals the number of matrices in the rest
    first = rows[0][1]
    if len(first) == 1 and float(first[0]).is_integer():
        rest = rows[1:]
        n16 = len(rest) if all(len(v) == 16 for _, v in rest) else len(rest) / 4
        if int(first[0]) != n16:
            raise InputError(
                f"{p}: line {rows[0][0]}: the count line says {int(first[0])} matrices, the file holds {n16:g}"
            )
        rows = rest
    return rows, (tuple(ids) if ids else None)


def _write_matrix4x4(p: Path, table: PoseTable, options: dict[str, Any]) -> None:
    from calibkit.io import atomic_write

    with atomic_write(p) as fh:
        fh.write(
            "# 4x4 homogeneous transforms, metres, one block of 4 rows per pose (written by calibkit)\n"
        )
        for M in np.asarray(table.T, float).reshape(-1, 4, 4):
            fh.write("\n".join(" ".join(f"{v: .12g}" for v in row) for row in M) + "\n\n")


# --------------------------------------------------------------------------- ViSP pose vector


def read_visp_pose_vector(path: str | os.PathLike[str]) -> np.ndarray:
    """A ViSP ``vpPoseVector`` YAML file as a 4x4 transform (translation m, rotation from θu)."""
    from calibkit.geometry import transform_from_rotvec

    p = Path(path)
    doc = read_yaml(p)
    if not isinstance(doc, dict) or "data" not in doc:
        raise InputError(f"{p}: not a ViSP pose vector (expected rows: 6, cols: 1, data: [...])")
    try:
        v = np.asarray(doc["data"], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{p}: pose vector data is not numeric") from None
    if v.size != 6 or int(doc.get("rows", 6)) != 6:
        raise InputError(f"{p}: a pose vector has 6 values [tx ty tz tux tuy tuz], got {v.size}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{p}: pose vector contains NaN")
    return transform_from_rotvec(v[3:], v[:3])


def _write_visp_pose(p: Path, table: PoseTable, options: dict[str, Any]) -> None:
    from calibkit.geometry import rotvec_from_matrix
    from calibkit.io import atomic_write

    T = np.asarray(table.T, float).reshape(-1, 4, 4)
    if len(T) != 1:
        raise InputError(
            f"{p}: a ViSP vpPoseVector file holds one pose; the table has {len(T)} (write them one per file)"
        )
    v = [float(x) for x in (*T[0, :3, 3], *rotvec_from_matrix(T[0, :3, :3]))]
    with atomic_write(p) as fh:
        fh.write("rows: 6\ncols: 1\ndata:\n" + "".join(f"  - [{x!r}]\n" for x in v))


# --------------------------------------------------------------------------- paired files (read only)


def _moveit_gui_samples(text: str, p: Path) -> np.ndarray:
    """The samples the MoveIt Calibration GUI saves ("Save samples"): a YAML list of
    ``{effector_wrt_world: [16], object_wrt_sensor: [16]}``, 4x4 row-major — T_base_ee and
    T_cam_target — as (n, 2, 4, 4)."""
    from calibkit.io import parse_yaml_text

    what = (
        "not MoveIt Calibration samples: expected the GUI's YAML list of {effector_wrt_world, "
        "object_wrt_sensor} (16 numbers each, row-major) or its solver test's pose_samples.json "
        "(a list of [T_base_ee, T_cam_target] 4x4 pairs)"
    )
    try:
        doc = parse_yaml_text(text)
    except InputError:
        raise InputError(f"{p}: {what}") from None
    if not isinstance(doc, list) or not doc or not all(isinstance(d, dict) for d in doc):
        raise InputError(f"{p}: {what}")
    out = np.empty((len(doc), 2, 4, 4))
    for k, d in enumerate(doc):
        for j, key in enumerate(("effector_wrt_world", "object_wrt_sensor")):
            v = d.get(key)
            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                a = np.zeros(0)
            if a.shape != (16,):
                raise InputError(
                    f"{p}: sample {k}: {key} must be 16 numbers (4x4 row-major), got {v!r:.60}"
                )
            out[k, j] = a.reshape(4, 4)
    return out


def _read_moveit(p: Path, part: str | None, unit: str | None) -> PoseTable:
    import json

    from calibkit.geometry import check_transform
    from calibkit.paths import read_text

    text = read_text(p, what="MoveIt samples")
    try:
        doc = json.loads(text)
        arr = np.asarray(doc, dtype=float)
    except (json.JSONDecodeError, ValueError, TypeError):
        arr = _moveit_gui_samples(text, p)
    if arr.ndim != 4 or arr.shape[1:] != (2, 4, 4):
        raise InputError(f"{p}: expected a list of pairs of 4x4 matrices, got shape {arr.shape}")
    if part not in ("robot", "target"):
        raise InputError(
            f"{p}: a MoveIt sample file holds two pose sets; choose --part robot (T_base_ee) or --part target (T_cam_target)"
        )
    T = arr[:, 0 if part == "robot" else 1].copy()
    for k, M in enumerate(T):
        T[k] = check_transform(M, source=f"{p}, sample {k}")
    name = "T_base_ee" if part == "robot" else "T_cam_target"
    return PoseTable(T, tuple(f"{k:02d}" for k in range(len(T))), name, source=str(p))


def _read_camodocal(p: Path, part: str | None, unit: str | None) -> PoseTable:
    import cv2

    from calibkit.geometry import check_transform
    from calibkit.paths import input_file

    input_file(p, "CamOdoCal file")
    try:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError):  # truncated or malformed
        raise InputError(f"{p}: not a readable OpenCV FileStorage file (truncated?)") from None
    try:
        n_node = fs.getNode("frameCount")
        if n_node.empty():
            raise InputError(f"{p}: no frameCount (not a CamOdoCal TransformPairsInput file)")
        if part not in ("T1", "T2"):
            raise InputError(
                f"{p}: a CamOdoCal pair file holds two pose sets; choose --part T1 or --part T2"
            )
        n = int(n_node.real())
        mats: list[np.ndarray] = []
        for i in range(n):
            m = fs.getNode(f"{part}_{i}").mat()
            if m is None or m.shape != (4, 4):
                raise InputError(f"{p}: {part}_{i} missing or not 4x4 (file truncated?)")
            mats.append(check_transform(m, source=f"{p}, {part}_{i}"))
    finally:
        fs.release()
    return PoseTable(np.array(mats), tuple(f"{i:02d}" for i in range(n)), part, source=str(p))


# --------------------------------------------------------------------------- one transform


def read_transform_file(
    path: str | os.PathLike[str], name: str, *, max_translation_m: float | None = None
) -> np.ndarray:
    """A 4x4 transform from YAML: ``matrix`` (4x4), or ``translation_m`` + ``quaternion_xyzw``,
    at the top level or under the key ``name`` (e.g. ``T_imu_cam``); validated as rigid,
    and both forms agreeing when both are given. ``max_translation_m`` bounds the
    translation (a sensor mount a metre away is millimetres written as metres)."""
    from calibkit.results import FramedTransform

    doc = read_yaml(path)
    if isinstance(doc, dict) and isinstance(doc.get(name), dict):
        doc = doc[name]
    if not isinstance(doc, dict):
        raise InputError(
            f"{path}: expected a mapping with 'matrix' or 'translation_m' + 'quaternion_xyzw' for {name}"
        )
    if "matrix" not in doc and not ("translation_m" in doc and "quaternion_xyzw" in doc):
        raise InputError(f"{path}: no 'matrix' or 'translation_m' + 'quaternion_xyzw' for {name}")
    T = FramedTransform.from_dict(doc, source=f"{Path(path)}: {name}").T
    d = float(np.linalg.norm(T[:3, 3]))
    if max_translation_m is not None and d > max_translation_m:
        raise InputError(
            f"{Path(path)}: {name} translation is {d:.4g} m, more than a mount can be "
            f"({max_translation_m:g} m); translation_m must be metres (is it in millimetres?)"
        )
    return T


# --------------------------------------------------------------------------- the formats


def _read_csv(p: Path, part: str | None, unit: str | None) -> PoseTable:
    return read_poses_csv(p, unit=unit)


def _write_csv(p: Path, table: PoseTable, options: dict[str, Any]) -> None:
    write_poses_csv(p, table, **options)


for _f in (
    PoseFormat("csv", (".csv",), "calibkit pose CSV", _read_csv, _write_csv),
    PoseFormat("tum", (".txt",), "TUM trajectory", _read_tum, _write_tum),
    PoseFormat("kitti", (".txt",), "KITTI poses", _read_kitti, _write_kitti),
    PoseFormat("matrix4x4", (".txt",), "4x4 text matrices", _read_matrix4x4, _write_matrix4x4),
    PoseFormat("visp-pose", (".yaml", ".yml"), "ViSP vpPoseVector (θu)",
               lambda p, part, unit: PoseTable(read_visp_pose_vector(p)[None], (p.stem,), source=str(p)),
               _write_visp_pose, sniff=lambda p, head: "rows: 6" in head and "cols: 1" in head),
    PoseFormat("moveit-samples", (".json", ".yaml", ".yml"),
               "MoveIt Calibration samples (the GUI's YAML or the solver test's pose_samples.json)",
               _read_moveit, sniff=lambda p, head: head.lstrip().startswith("[[") or "effector_wrt_world" in head),
    PoseFormat("camodocal", (".yaml", ".yml"), "CamOdoCal TransformPairsInput.yml",
               _read_camodocal, sniff=lambda p, head: "frameCount" in head and "T1_0" in head),
):  # fmt: skip
    register_pose_format(_f)

#: Every registered pose format, CSV first.
POSE_FORMATS = tuple(_REGISTRY)
#: The pose-file formats besides the calibkit CSV.
POSE_FILE_FORMATS = tuple(n for n in _REGISTRY if n != "csv")
