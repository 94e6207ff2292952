"""Camera files: one registry of formats, one detector, one reader and one writer.

Each :class:`CameraFormat` is registered once with its name, the file suffixes it uses,
an optional content sniff (for suffixes that several formats share), a reader and a
writer. Adding a format is one :func:`register_camera_format` call; ``calibkit
convert``, ``calibkit inspect`` and every ``--camera`` option see it.

=============  ===============  ==========================================================
name           suffixes         content
=============  ===============  ==========================================================
``ros``        .yaml .yml       ROS camera_info YAML + calibkit keys (OpenCV key spellings
                                and a nested ``camera:`` mapping are read too)
``opencv``     .xml .yaml .yml  OpenCV FileStorage (``%YAML:1.0``, ``!!opencv-matrix``)
``json``       .json            the ROS/calibkit keys as JSON (a RealSense dict is read too)
``realsense``  .json            RealSense SDK intrinsics (``fx fy ppx ppy model coeffs``)
``rs-enumerate`` .txt           ``rs-enumerate-devices -c`` output (read only; ``--camera-name
                                "Color 1280x720"`` picks a stream and resolution)
``kalibr``     .yaml .yml       Kalibr camchain (``camN: intrinsics, distortion_model``)
``mrcal``      .cameramodel     mrcal's text model (PINHOLE, OPENCV4/5/8)
``visp``       .xml             ViSP ``vpXmlParserCamera`` (perspectiveProjWith/Without…)
=============  ===============  ==========================================================

A conversion that would change the projection is refused with the reason, never
approximated silently.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.camera._model import _ROS_NAMES, CameraModel
from calibkit.errors import InputError

__all__ = [
    "CAMERA_FORMATS",
    "CameraFormat",
    "camera_format",
    "detect_camera_format",
    "load_camera",
    "load_camera_document",
    "register_camera_format",
    "save_camera",
]


# --------------------------------------------------------------------------- registry


@dataclass
class Probe:
    """A file being read, with its text and parsed document cached (formats share them)."""

    path: Path
    _text: str | None = field(default=None, repr=False)
    _doc: Any = field(default=None, repr=False)
    _parsed: bool = field(default=False, repr=False)

    @property
    def text(self) -> str:
        if self._text is None:
            from calibkit.paths import read_text

            self._text = read_text(self.path, what="camera file", max_bytes=64 * 2**20)
        return self._text

    @property
    def yaml(self) -> Any:
        """The file parsed as YAML (OpenCV's ``%YAML:1.0`` header understood)."""
        if not self._parsed:
            from calibkit.io import read_yaml

            self._doc, self._parsed = read_yaml(self.path), True
        return self._doc


#: reader(probe, camera name or None) -> (camera, whole document)
Reader = Callable[[Probe, "str | None"], "tuple[CameraModel, dict[str, Any]]"]
#: writer(path, camera, extra keys)
Writer = Callable[[Path, CameraModel, "dict[str, Any]"], None]


@dataclass(frozen=True)
class CameraFormat:
    """A camera file format: ``suffixes`` it is read from and written to (the first is
    its own), ``sniff(probe)`` telling it apart from formats sharing a suffix."""

    name: str
    suffixes: tuple[str, ...]
    description: str
    read: Reader
    write: Writer
    sniff: Callable[[Probe], bool] | None = None
    #: which format a writer picks for each suffix when none is given (first wins)
    writes_suffixes: tuple[str, ...] = ()


_REGISTRY: dict[str, CameraFormat] = {}


def register_camera_format(fmt: CameraFormat) -> None:
    """Add a camera format (or replace the one of that name)."""
    _REGISTRY[fmt.name] = fmt


def camera_format(name: str) -> CameraFormat:
    """The registered format ``name``; an error listing the known ones otherwise."""
    if name not in _REGISTRY:
        raise InputError(f"unknown camera format {name!r}; use one of {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def _by_suffix(path: Path, *, writing: bool) -> list[CameraFormat]:
    ext = path.suffix.lower()
    if writing:
        return [f for f in _REGISTRY.values() if ext in f.writes_suffixes]
    return [f for f in _REGISTRY.values() if ext in f.suffixes]


def _suffix_error(path: Path) -> InputError:
    ext = path.suffix.lower()
    return InputError(
        f"{path}: cannot tell the camera format from the extension {ext or '(none)'}; "
        f"use .yaml (ROS), .xml (OpenCV), .json, or give the format ({', '.join(_REGISTRY)})"
    )


def detect_camera_format(path: str | os.PathLike[str], probe: Probe | None = None) -> str:
    """The format of an existing camera file: by suffix, then by content where a suffix
    is shared (ViSP vs OpenCV XML, Kalibr vs ROS YAML)."""
    p = Path(path)
    candidates = _by_suffix(p, writing=False)
    if not candidates:
        raise _suffix_error(p)
    pr = probe or Probe(p)
    for f in candidates:
        if f.sniff is not None and f.sniff(pr):
            return f.name
    return next(f for f in candidates if f.sniff is None).name


# --------------------------------------------------------------------------- public API


def load_camera_document(
    path: str | os.PathLike[str], *, fmt: str | None = None, camera_name: str | None = None
) -> tuple[CameraModel, dict[str, Any]]:
    """Read a camera file; returns the model and the whole document (extra keys such as
    ``rms_px`` or ``std`` included; empty for formats without one).

    ``fmt`` forces a format (see the module table); by default it is detected.
    ``camera_name`` picks one camera of a multi-camera file (Kalibr ``cam1``, ViSP ``<name>``).
    """
    from calibkit.paths import input_file

    p = input_file(path, "camera file")
    probe = Probe(p)
    name = camera_format(fmt).name if fmt is not None else detect_camera_format(p, probe)
    return _REGISTRY[name].read(probe, camera_name)


def load_camera(path: str | os.PathLike[str], *, fmt: str | None = None) -> CameraModel:
    """Read a camera file; see :func:`load_camera_document`."""
    return load_camera_document(path, fmt=fmt)[0]


def save_camera(
    path: str | os.PathLike[str],
    camera: CameraModel,
    *,
    fmt: str | None = None,
    extra: Mapping[str, Any] | None = None,
) -> str:
    """Write a camera file atomically; returns the name of the format written.

    ``fmt`` defaults from the extension (.yaml → ROS/calibkit, .xml → OpenCV, .json →
    JSON, .cameramodel → mrcal); ``opencv`` with a .yaml/.yml name writes OpenCV
    FileStorage YAML. ``extra`` holds additional calibkit keys (``rms_px``, ``std``,
    provenance …), written after the camera keys (ROS and JSON; OpenCV takes scalars and
    numeric lists only; the other formats have no place for them).
    """
    p = Path(path)
    if fmt is not None:
        f = camera_format(fmt)
    else:
        found = _by_suffix(p, writing=True)
        if not found:
            raise _suffix_error(p)
        f = found[0]
    ex = dict(extra or {})
    if "rostopic" in ex and f.name != "kalibr":
        raise InputError(
            f"{p}: a rostopic is written only into a Kalibr camchain (--to kalibr), not {f.name}"
        )
    f.write(p, camera, ex)
    return f.name


# --------------------------------------------------------------------------- ROS / calibkit YAML, JSON


def _camera_doc(doc: Any, src: str) -> tuple[CameraModel, dict[str, Any]]:
    """A camera from a parsed YAML/JSON document (a ``camera:`` mapping nested or not)."""
    if isinstance(doc, Mapping) and "kind" in doc and doc["kind"] != "camera":
        raise InputError(f"{src}: is a calibkit '{doc['kind']}' file, not a camera file")
    inner = doc
    if (
        isinstance(doc, Mapping)
        and isinstance(doc.get("camera"), Mapping)
        and "camera_matrix" not in doc
    ):
        inner = doc["camera"]
    model = CameraModel.from_dict(inner, source=src)
    _warn_fisheye_as_plumb_bob(model, inner, src)
    return model, dict(doc) if isinstance(doc, Mapping) else {}


def _warn_fisheye_as_plumb_bob(model: CameraModel, inner: Any, src: str) -> None:
    """The ROS fisheye calibrator writes its 4 Kannala–Brandt coefficients under
    ``distortion_model: plumb_bob``: read as plumb_bob (k1 k2 p1 p2) such a camera folds
    over inside its own image. Say so loudly (the numbers would be silently wrong)."""
    import warnings

    from calibkit.errors import CalibkitWarning

    if model.model != "plumb_bob" or not isinstance(inner, Mapping):
        return
    raw = inner.get("distortion_coefficients", inner.get("D"))
    data = raw.get("data") if isinstance(raw, Mapping) else raw
    if not isinstance(data, (list, tuple)) or len(data) != 4:
        return
    w, h = model.width, model.height
    corners = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]], dtype=float)
    und = model.undistort_normalized(model._normalized_from_pixels(corners))
    if np.all(np.isfinite(und)):
        return
    as_fisheye = CameraModel(
        K=model.K, dist=np.asarray(data, float), model="fisheye", width=w, height=h
    )
    th = as_fisheye.fisheye_angles(corners)
    if np.all(np.isfinite(th)):
        warnings.warn(
            f"{src}: 4 distortion coefficients labelled plumb_bob, and read as plumb_bob (k1 k2 p1 p2) "
            "the camera folds over inside its own image; read as Kannala–Brandt they are a "
            f"{np.degrees(th.max()):.0f}°-off-axis fisheye: this looks like the ROS fisheye "
            "calibrator's output (it labels its fisheye coefficients plumb_bob) — if so, set "
            "distortion_model: equidistant",
            CalibkitWarning,
            stacklevel=2,
        )


def _read_ros(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    if _looks_stereo(probe.text):  # an OpenCV stereo file with a .yaml/.yml name
        return _read_opencv(probe, camera_name)
    doc = probe.yaml
    if _is_kalibr(probe):  # a camchain read through --from ros
        return _read_kalibr(probe, camera_name)
    return _camera_doc(doc, str(probe.path))


def _write_ros(path: Path, camera: CameraModel, extra: dict[str, Any]) -> None:
    from calibkit.io import atomic_write, dump_yaml

    doc = camera.to_dict()
    doc.update(extra)
    with atomic_write(path) as fh:
        fh.write(dump_yaml(doc))


def _read_json(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    try:
        doc = json.loads(probe.text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{probe.path}: malformed JSON: line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    return _camera_doc(doc, str(probe.path))


def _write_json(path: Path, camera: CameraModel, extra: dict[str, Any]) -> None:
    from calibkit.io import atomic_write, to_builtin

    doc = camera.to_dict()
    doc.update(extra)
    with atomic_write(path) as fh:
        json.dump(to_builtin(doc), fh, indent=2)
        fh.write("\n")


def _write_realsense(path: Path, camera: CameraModel, extra: dict[str, Any]) -> None:
    from calibkit.io import atomic_write

    with atomic_write(path) as fh:
        json.dump(camera.to_realsense(), fh, indent=2)
        fh.write("\n")


# --------------------------------------------------------------------------- OpenCV FileStorage


def _read_filestorage(path: Path) -> dict[str, Any]:
    import cv2

    from calibkit.paths import input_file

    input_file(path, "OpenCV FileStorage file")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # a truncated XML raises SystemError in cv2
        cause = exc.__cause__ if isinstance(exc, SystemError) and exc.__cause__ else exc
        text = str(cause).strip().splitlines()
        msg = text[-1] if text and "returned a result with an exception set" not in text[-1] else ""
        raise InputError(
            f"{path}: not a readable OpenCV FileStorage file (malformed or truncated{': ' + msg if msg else ''})"
        ) from None
    if not fs.isOpened():
        raise InputError(f"{path}: not a readable OpenCV FileStorage file")
    out: dict[str, Any] = {}
    try:
        root = fs.root()
        for key in root.keys():
            node = fs.getNode(key)
            if node.isMap() and not node.empty():
                mat = node.mat()
                if mat is not None:
                    out[key] = mat
                continue
            if node.isInt():
                out[key] = int(node.real())
            elif node.isReal():
                out[key] = float(node.real())
            elif node.isString():
                out[key] = node.string()
            elif node.isSeq():
                out[key] = [node.at(i).real() for i in range(node.size())]
    finally:
        fs.release()
    return out


def _read_opencv(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    if probe.path.suffix.lower() == ".xml" or _looks_stereo(probe.text):
        doc = _read_filestorage(probe.path)
        if _stereo_keys(doc):
            return _stereo_camera(doc, str(probe.path), camera_name)
        return _camera_doc(doc, str(probe.path))
    return _read_ros(probe, camera_name)


def _looks_stereo(text: str) -> bool:
    import re

    return bool(re.search(r"^\s*(<)?(K1|M1|cameraMatrix1)\b", text, re.M)) and bool(
        re.search(r"^\s*(<)?(K2|M2|cameraMatrix2)\b", text, re.M)
    )


def _stereo_keys(doc: Mapping[str, Any]) -> tuple[str, str] | None:
    """The (camera matrix, distortion) key pattern of an OpenCV stereo file, if it is one:
    ``K1 D1 K2 D2`` (stereoCalibrate's names in most scripts), ``M1 D1 M2 D2`` (OpenCV's
    stereo_calib sample) or ``cameraMatrix1 distCoeffs1 …``."""
    for k, dk in (("K", "D"), ("M", "D"), ("cameraMatrix", "distCoeffs")):
        if all(f"{a}{i}" in doc for a in (k, dk) for i in (1, 2)):
            return k, dk
    return None


def _stereo_camera(
    doc: Mapping[str, Any], src: str, camera_name: str | None
) -> tuple[CameraModel, dict[str, Any]]:
    """One camera of an OpenCV stereo file (``--camera-name left|right``, or 1 | 2), with
    ``R``, ``T`` (OpenCV: x₂ = R x₁ + T, so [R | T] is T_right_left) in the extras."""
    keys = _stereo_keys(doc)
    assert keys is not None
    pick = {"left": 1, "1": 1, "cam0": 1, "right": 2, "2": 2, "cam1": 2}.get(
        str(camera_name).lower()
    )
    if pick is None:
        raise InputError(
            f"{src}: an OpenCV stereo file holds two cameras; choose one with --camera-name left or right"
        )
    K = np.asarray(doc[f"{keys[0]}{pick}"], float)
    D = np.asarray(doc[f"{keys[1]}{pick}"], float).ravel()
    size = None
    if "image_width" in doc and "image_height" in doc:
        size = (int(doc["image_width"]), int(doc["image_height"]))
    for key in ("imageSize", "image_size", "size"):
        v = doc.get(key)
        if v is not None and np.asarray(v).size == 2:
            size = tuple(int(x) for x in np.asarray(v, float).ravel())
    if size is None:
        raise InputError(
            f"{src}: the stereo file has no image size (image_width / image_height or imageSize); add it to the file"
        )
    n = D.size
    model = {4: "plumb_bob", 5: "plumb_bob", 8: "rational", 12: "rational", 14: "rational"}.get(n)
    if model is None:
        raise InputError(
            f"{src}: {keys[1]}{pick} has {n} coefficients (expected 4, 5, 8, 12 or 14)"
        )
    if n > 8 and np.any(np.abs(D[8:]) > 0):
        raise InputError(
            f"{src}: {keys[1]}{pick} uses the thin-prism / tilt terms (k > 8), which calibkit does not model"
        )
    dist = np.zeros(5 if model == "plumb_bob" else 8)
    dist[: min(n, dist.size)] = D[: dist.size]
    name = "left" if pick == 1 else "right"
    try:
        cam = CameraModel(K=K, dist=dist, model=model, width=size[0], height=size[1], name=name)
    except InputError as exc:
        raise InputError(f"{src}: {name} camera: {exc}") from None
    extra: dict[str, Any] = {}
    if "R" in doc and "T" in doc:
        extra["T_right_left"] = stereo_extrinsic(doc["R"], doc["T"], src)
    return cam, extra


#: A stereo baseline longer than this (m) is a file in millimetres read as metres.
MAX_BASELINE_M = 10.0


def _numbers(value: Any, what: str) -> np.ndarray:
    """``value`` (a number, list or matrix from a file) as a float array; one line otherwise."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what}: {str(value)[:40]!r} is not a matrix of numbers") from None
    if not np.isfinite(a).all():
        raise InputError(f"{what}: holds NaN or infinite values")
    return a


def check_baseline(T_right_left: np.ndarray, what: str) -> np.ndarray:
    """A stereo pair's ``T_right_left`` whose baseline is a length two cameras can be
    apart: not 0, not beyond :data:`MAX_BASELINE_M` (millimetres read as metres)."""
    b = float(np.linalg.norm(T_right_left[:3, 3]))
    if b > MAX_BASELINE_M:
        raise InputError(
            f"{what}: a baseline of {b:.4g} m; stereo translations are in metres and no rig is "
            f"{MAX_BASELINE_M:g} m wide (this looks like millimetres)"
        )
    if b < 1e-6:
        raise InputError(
            f"{what}: a baseline of {b * 1000:.3g} mm: the two cameras are at one place"
        )
    return T_right_left


def stereo_extrinsic(R_raw: Any, T_raw: Any, src: str) -> np.ndarray:
    """OpenCV's stereo ``R`` (3x3, or a 3x1 rotation vector as ``stereoCalibrate``'s om is
    often saved) and ``T`` (3 numbers, metres) as ``T_right_left``, the baseline checked."""
    from calibkit.geometry import check_rotation, make_transform, matrix_from_rotvec

    R = _numbers(R_raw, f"{src}: R")
    T = _numbers(T_raw, f"{src}: T")
    if R.size == 9:
        R = check_rotation(R.reshape(3, 3), source=f"{src}: R")
    elif R.size == 3:
        R = matrix_from_rotvec(R.ravel())
    else:
        raise InputError(
            f"{src}: R has {R.size} number(s): a 3x3 rotation matrix or a 3x1 rotation vector"
        )
    if T.size != 3:
        raise InputError(
            f"{src}: T has {T.size} number(s); expected 3 (the left camera's origin in the right camera, m)"
        )
    return check_baseline(make_transform(R, T.ravel()), src)


def _write_opencv(path: Path, camera: CameraModel, extra: dict[str, Any]) -> None:
    import cv2

    from calibkit.io import atomic_path, to_builtin

    if path.suffix.lower() not in (".yaml", ".yml", ".xml"):
        raise InputError(f"{path}: OpenCV FileStorage files end in .yaml, .yml or .xml")
    with atomic_path(path) as tmp:
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
        try:
            fs.write("image_width", camera.width)
            fs.write("image_height", camera.height)
            fs.write("camera_name", camera.name)
            fs.write("camera_matrix", camera.K)
            fs.write("distortion_model", _ROS_NAMES[camera.model])
            fs.write("distortion_coefficients", camera.dist.reshape(1, -1))
            for k, v in extra.items():
                v = to_builtin(v)
                if isinstance(v, (int, float, str)):
                    fs.write(k, v)
                elif isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
                    fs.write(k, np.asarray(v, dtype=float).reshape(-1, 1))
        finally:
            fs.release()


def load_stereo_pair(
    path: str | os.PathLike[str], *, fmt: str | None = None
) -> tuple[CameraModel, CameraModel, np.ndarray]:
    """The two cameras of a stereo file and ``T_right_left`` (4x4, m: maps left-camera
    points into the right camera; OpenCV's [R | T], Kalibr's cam1 ``T_cn_cnm1``): an
    OpenCV stereo file (``K1 D1 K2 D2 R T``) or a Kalibr camchain (cam0 = left, cam1 =
    right)."""
    from calibkit.geometry import check_transform
    from calibkit.paths import input_file

    p = input_file(path, "stereo camera file")
    probe = Probe(p)
    name = fmt or detect_camera_format(p)
    if name == "kalibr":
        doc = probe.yaml
        left = camera_from_kalibr(doc, source=str(p), camera="cam0")
        right = camera_from_kalibr(doc, source=str(p), camera="cam1")
        T = (doc.get("cam1") or {}).get("T_cn_cnm1")
        if T is None:
            raise InputError(
                f"{p}: cam1 has no T_cn_cnm1 (the pose of cam0 in cam1): not a stereo chain"
            )
        M = _numbers(T, f"{p}: cam1 T_cn_cnm1")
        if M.shape != (4, 4):
            raise InputError(
                f"{p}: cam1 T_cn_cnm1 has shape {M.shape or 'scalar'}; Kalibr writes a 4x4 matrix"
            )
        T = check_transform(M, source=f"{p}: cam1 T_cn_cnm1")
        return left, right, check_baseline(T, f"{p}: cam1 T_cn_cnm1")
    if name in ("opencv", "ros") and _looks_stereo(probe.text):
        doc = _read_filestorage(p)
        left, extra = _stereo_camera(doc, str(p), "left")
        right, _ = _stereo_camera(doc, str(p), "right")
        if "T_right_left" not in extra:
            raise InputError(
                f"{p}: the stereo file has no R and T (the pose of the left camera in the right)"
            )
        return left, right, extra["T_right_left"]
    raise InputError(
        f"{p}: not a stereo file (an OpenCV K1 D1 K2 D2 R T file or a Kalibr camchain with cam0 and cam1)"
    )


def save_stereo_opencv(
    path: str | os.PathLike[str],
    left: CameraModel,
    right: CameraModel,
    T_right_left: np.ndarray,
) -> None:
    """Write an OpenCV stereo FileStorage file (YAML or XML by the extension): the keys
    ``stereoCalibrate`` scripts and ``stereoRectify`` use — ``image_width``,
    ``image_height``, ``K1 D1 K2 D2`` and ``R``, ``T`` with x_right = R x_left + T (T in
    metres). Atomic. Refused: fisheye cameras (the file cannot say so, and OpenCV's
    pinhole functions would read them as 4 radial-tangential coefficients) and cameras of
    different image sizes (``stereoRectify`` takes one)."""
    import cv2

    from calibkit.geometry import check_transform
    from calibkit.io import atomic_path

    dst = Path(path)
    if dst.suffix.lower() not in (".yaml", ".yml", ".xml"):
        raise InputError(f"{dst}: OpenCV FileStorage files end in .yaml, .yml or .xml")
    for cam in (left, right):
        if cam.model == "fisheye":
            raise InputError(
                f"{cam.name}: a fisheye camera: an OpenCV stereo file cannot say so (its D "
                "would be read as radial-tangential coefficients); keep it in a Kalibr camchain"
            )
    if left.size != right.size:
        raise InputError(
            f"the cameras differ in size ({left.width}x{left.height} and {right.width}x{right.height}); "
            "an OpenCV stereo file holds one image size"
        )
    T = check_baseline(
        check_transform(np.asarray(T_right_left, float), source="T_right_left"), "T_right_left"
    )
    with atomic_path(dst) as tmp:
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
        try:
            fs.write("image_width", left.width)
            fs.write("image_height", left.height)
            for i, cam in ((1, left), (2, right)):
                fs.write(f"K{i}", cam.K)
                fs.write(f"D{i}", cam.dist.reshape(1, -1))
            fs.write("R", T[:3, :3])
            fs.write("T", T[:3, 3].reshape(3, 1))
        finally:
            fs.release()


def _write_text(path: Path, text: str) -> None:
    from calibkit.io import atomic_write

    with atomic_write(path) as fh:
        fh.write(text)


def provenance_note(extra: Mapping[str, Any]) -> str:
    """The provenance keys of ``extra`` as one line of text (for formats that hold
    comments but no calibkit keys); empty when there are none."""
    from calibkit.io import provenance_line

    return provenance_line(extra) if "calibkit_version" in extra else ""


# --------------------------------------------------------------------------- Kalibr camchain

_KALIBR_DIST = {"plumb_bob": "radtan", "fisheye": "equidistant"}


def _is_kalibr(probe: Probe) -> bool:
    doc = probe.yaml
    return isinstance(doc, Mapping) and any(
        isinstance(v, Mapping) and "intrinsics" in v and "distortion_model" in v
        for v in doc.values()
    )


def camera_from_kalibr(
    doc: Mapping[str, Any], *, source: str, camera: str | None = None
) -> CameraModel:
    """A camera from a Kalibr ``camchain.yaml`` mapping.

    ``pinhole`` with ``radtan`` (k1 k2 r1 r2 → plumb_bob with k3 = 0) or ``equidistant``
    (k1..k4 → fisheye). With several cameras, ``camera`` (e.g. ``cam1``) must say which.
    """
    cams = sorted(k for k, v in doc.items() if isinstance(v, dict) and "intrinsics" in v)
    if not cams:
        raise InputError(f"{source}: no camera (camN with intrinsics) in this Kalibr file")
    if camera is None:
        if len(cams) > 1:
            raise InputError(
                f"{source}: {len(cams)} cameras ({', '.join(cams)}); choose one with --camera-name"
            )
        camera = cams[0]
    if camera not in cams:
        raise InputError(f"{source}: no camera {camera!r}; cameras: {', '.join(cams)}")
    c = doc[camera]
    if c.get("camera_model", "pinhole") != "pinhole":
        raise InputError(
            f"{source}: {camera}: camera_model {c.get('camera_model')!r} is not supported (pinhole only)"
        )
    from calibkit.fields import integer, numbers, require

    where = f"{source}: {camera}"
    fu, fv, pu, pv = numbers(c["intrinsics"], "intrinsics", where, n=4)
    dm = str(c.get("distortion_model", "radtan"))
    d = list(numbers(c.get("distortion_coeffs", []), "distortion_coeffs", where))
    if dm in ("radtan", "equidistant", "equi") and len(d) != 4:
        raise InputError(f"{where}: {dm} distortion_coeffs must have 4 values, got {len(d)}")
    if dm == "radtan":
        model, dist = "plumb_bob", [*d[:4], 0.0]
    elif dm in ("equidistant", "equi"):
        model, dist = "fisheye", d[:4]
    else:
        raise InputError(
            f"{source}: {camera}: distortion_model {dm!r} is not supported (radtan, equidistant)"
        )
    res = require(c, "resolution", where, "[width, height] in pixels")
    if not isinstance(res, (list, tuple)) or len(res) != 2:
        raise InputError(f"{where}: resolution must be [width, height] in pixels, got {res!r}")
    w, h = (integer(v, "resolution", where, lo=1) for v in res)
    K = np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])
    try:
        return CameraModel(K=K, dist=np.array(dist), model=model, width=w, height=h, name=camera)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def camera_to_kalibr(
    cam: CameraModel, *, name: str = "cam0", rostopic: str | None = None
) -> dict[str, Any]:
    """Kalibr camchain mapping for one camera; refuses what Kalibr's models cannot hold.
    ``rostopic`` (default ``/<name>/image_raw``) is required by kalibr_calibrate_imu_camera
    and Kalibr's camchain validator."""
    if cam.model == "rational":
        raise InputError(
            "Kalibr has no 8-coefficient rational model: refit with plumb_bob (radtan) to export"
        )
    if cam.model == "plumb_bob" and abs(cam.dist[4]) > 0:
        raise InputError(
            f"Kalibr radtan has no k3 (this camera has k3 = {cam.dist[4]:.4g}): refit with --fix-k3 to export"
        )
    if abs(cam.K[0, 1]) > 0:
        raise InputError("Kalibr intrinsics cannot hold a skewed camera matrix")
    d = list(cam.dist[:4])
    return {
        name: {
            "camera_model": "pinhole",
            "intrinsics": [cam.fx, cam.fy, cam.cx, cam.cy],
            "distortion_model": _KALIBR_DIST[cam.model],
            "distortion_coeffs": [float(v) for v in d],
            "resolution": [cam.width, cam.height],
            "rostopic": rostopic if rostopic is not None else f"/{name}/image_raw",
        }
    }


def _read_kalibr(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    doc = probe.yaml
    if isinstance(doc, Mapping) and "kind" in doc and doc["kind"] != "camera":
        raise InputError(f"{probe.path}: is a calibkit '{doc['kind']}' file, not a camera file")
    d = dict(doc) if isinstance(doc, Mapping) else {}
    return camera_from_kalibr(d, source=str(probe.path), camera=camera_name), d


def _write_kalibr(path: Path, camera: CameraModel, extra: dict[str, Any]) -> None:
    import re

    from calibkit.io import dump_yaml

    # Kalibr reads the cameras of a camchain as cam0, cam1, ... in order; any other key
    # (a camera called "camera", or a hostile name) is not a camera to it.
    name = camera.name if re.fullmatch(r"cam[0-9]+", camera.name) else "cam0"
    note = provenance_note(extra)
    topic = extra.get("rostopic")
    doc = camera_to_kalibr(camera, name=name, rostopic=str(topic) if topic else None)
    _write_text(path, (f"# {note}\n" if note else "") + dump_yaml(doc))


# --------------------------------------------------------------------------- mrcal .cameramodel

_MRCAL = {
    "LENSMODEL_PINHOLE": 0,
    "LENSMODEL_OPENCV4": 4,
    "LENSMODEL_OPENCV5": 5,
    "LENSMODEL_OPENCV8": 8,
}


def _strip_comment(line: str) -> str:
    """``line`` without a ``#`` comment (a ``#`` inside quotes is kept)."""
    quote = ""
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line


def camera_from_mrcal_text(text: str, *, source: str) -> CameraModel:
    """Parse mrcal's ``.cameramodel`` text (a Python-literal dict with ``#`` comments) for
    LENSMODEL_PINHOLE / OPENCV4 / OPENCV5 / OPENCV8. No mrcal dependency."""
    import ast

    from calibkit.fields import integer, numbers

    body = "\n".join(_strip_comment(line) for line in text.splitlines())
    if len(body) > 16 * 2**20:
        raise InputError(f"{source}: larger than an mrcal .cameramodel can be (16 MiB)")
    try:
        d = ast.literal_eval(body.strip())
    except (ValueError, SyntaxError, TypeError) as exc:
        raise InputError(
            f"{source}: not an mrcal .cameramodel (cannot parse: {exc.__class__.__name__})"
        ) from None
    except (RecursionError, MemoryError):
        raise InputError(f"{source}: not an mrcal .cameramodel (nested too deeply)") from None
    if not isinstance(d, dict) or "lensmodel" not in d or "intrinsics" not in d:
        raise InputError(f"{source}: an mrcal .cameramodel needs 'lensmodel' and 'intrinsics'")
    lm = str(d["lensmodel"])
    if lm not in _MRCAL:
        raise InputError(f"{source}: lensmodel {lm} is not supported ({', '.join(_MRCAL)})")
    n = _MRCAL[lm]
    v = list(numbers(d["intrinsics"], "intrinsics", source, n=4 + n))
    K = np.array([[v[0], 0.0, v[2]], [0.0, v[1], v[3]], [0.0, 0.0, 1.0]])
    dist = np.array(v[4:] + [0.0] * (5 - n)) if n < 8 else np.array(v[4:])
    size = d.get("imagersize")
    if not isinstance(size, (list, tuple)) or len(size) != 2:
        raise InputError(f"{source}: imagersize must be [width, height] in pixels, got {size!r}")
    w, h = (integer(x, "imagersize", source, lo=1) for x in size)
    try:
        return CameraModel(
            K=K,
            dist=dist,
            model="rational" if n == 8 else "plumb_bob",
            width=w,
            height=h,
            name=Path(source).stem,
        )
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None


def camera_to_mrcal_text(cam: CameraModel) -> str:
    """mrcal ``.cameramodel`` text (identity extrinsics), OPENCV5 or OPENCV8."""
    if cam.model == "fisheye":
        raise InputError(
            "mrcal's OpenCV lens models have no Kannala-Brandt fisheye here: export refused"
        )
    if abs(cam.K[0, 1]) > 0:
        raise InputError("mrcal intrinsics cannot hold a skewed camera matrix")
    lm = "LENSMODEL_OPENCV8" if cam.model == "rational" else "LENSMODEL_OPENCV5"
    intr = [cam.fx, cam.fy, cam.cx, cam.cy, *cam.dist]
    return (
        "# generated by calibkit\n{\n"
        f"    'lensmodel':  '{lm}',\n"
        f"    'intrinsics': [ {', '.join(repr(float(x)) for x in intr)} ],\n"
        "    'extrinsics': [ 0.0, 0.0, 0.0, 0.0, 0.0, 0.0 ],\n"
        f"    'imagersize': [ {cam.width}, {cam.height} ],\n"
        "}\n"
    )


# --------------------------------------------------------------------------- ViSP camera XML

_VISP_WITH = "perspectiveProjWithDistortion"
_VISP_WITHOUT = "perspectiveProjWithoutDistortion"
_VISP_KB = "ProjWithKannalaBrandtDistortion"


def is_visp_camera_xml(text: str) -> bool:
    head = text[:4000]
    return (
        "<camera>" in head
        and ("<px>" in text or "<model>" in head)
        and "<opencv_storage>" not in head
    )


def camera_from_visp_xml(text: str, *, source: str, camera: str | None = None) -> CameraModel:
    """A ViSP ``vpXmlParserCamera`` file. ``perspectiveProjWithDistortion``: ViSP's
    undistorted→distorted model ``u = u0 + px·x·(1 + kud·r²)`` is plumb-bob with k1 = kud
    (``kdu``, the approximate inverse, is not needed); preferred over
    ``perspectiveProjWithoutDistortion`` when a camera holds both. Several cameras: choose
    one by ``<name>`` with ``camera``."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"{source}: malformed XML ({exc})") from None
    cams = root.findall("camera") if root.tag != "camera" else [root]
    if not cams:
        raise InputError(f"{source}: no <camera> element (not a ViSP camera file)")
    names = [(c.findtext("name") or "").strip() for c in cams]
    if camera is not None:
        if camera not in names:
            raise InputError(
                f"{source}: no camera named {camera!r}; the file has: {', '.join(names)}"
            )
        cam_el = cams[names.index(camera)]
    elif len(cams) > 1:
        raise InputError(
            f"{source}: {len(cams)} cameras ({', '.join(names)}); choose one with --camera-name"
        )
    else:
        cam_el = cams[0]
    models = {(m.findtext("type") or "").strip(): m for m in cam_el.findall("model")}
    m = models.get(_VISP_KB) or models.get(_VISP_WITH) or models.get(_VISP_WITHOUT)
    if m is None:
        raise InputError(
            f"{source}: no {_VISP_KB}, {_VISP_WITH} or {_VISP_WITHOUT} model (found: {', '.join(models) or 'none'})"
        )

    def num(el: Any, tag: str, default: float | None = None) -> float:
        t = el.findtext(tag)
        if t is None:
            if default is not None:
                return default
            raise InputError(f"{source}: <{tag}> missing in the camera model")
        try:
            return float(t)
        except ValueError:
            raise InputError(f"{source}: <{tag}> is not a number: {t!r}") from None

    try:
        w, h = int(num(cam_el, "image_width")), int(num(cam_el, "image_height"))
    except InputError:
        raise InputError(
            f"{source}: image_width / image_height missing (the size the camera was calibrated at)"
        ) from None
    K = np.array(
        [[num(m, "px"), 0.0, num(m, "u0")], [0.0, num(m, "py"), num(m, "v0")], [0.0, 0.0, 1.0]]
    )
    name = cam_el.findtext("name") or "camera"
    if m is models.get(_VISP_KB):
        # ViSP: θ_d = θ + k1 θ³ + k2 θ⁵ + k3 θ⁷ + k4 θ⁹ (vpMeterPixelConversion; k5 is not used)
        k = [num(m, f"k{i}", 0.0) for i in range(1, 6)]
        if k[4] != 0.0:
            raise InputError(
                f"{source}: <k5> = {k[4]:g}: ViSP's Kannala-Brandt projection does not use k5, and calibkit's fisheye model has k1..k4 only"
            )
        return CameraModel(K=K, dist=np.array(k[:4]), model="fisheye", width=w, height=h, name=name)
    kud = num(m, "kud", 0.0) if m is models.get(_VISP_WITH) else 0.0
    return CameraModel(K=K, dist=np.array([kud, 0.0, 0.0, 0.0, 0.0]), model="plumb_bob", width=w, height=h,
                       name=name)  # fmt: skip


def _visp_kdu(cam: CameraModel) -> tuple[float, float]:
    """ViSP's distorted→undistorted ``kdu`` (x_u = x_d (1 + kdu r_d²)) for a camera with
    kud = k1 alone: the value whose inverse is off by the least, at worst, over the image
    (least squares on the pixels as the start, then the minimax), and that error (px)."""
    uu, vv = np.meshgrid(np.linspace(0, cam.width - 1, 64), np.linspace(0, cam.height - 1, 48))
    xd = (uu.ravel() - cam.cx) / cam.fx
    yd = (vv.ravel() - cam.cy) / cam.fy
    und = cam.undistort_normalized(np.column_stack([xd, yd]))
    ok = np.isfinite(und).all(axis=1)
    xd, yd, xu, yu = xd[ok], yd[ok], und[ok, 0], und[ok, 1]
    r2 = xd**2 + yd**2
    # pixel residuals fx (x_u − x_d − kdu x_d r²), fy (…): linear in kdu
    a = np.concatenate([cam.fx * xd * r2, cam.fy * yd * r2])
    y = np.concatenate([cam.fx * (xu - xd), cam.fy * (yu - yd)])
    k0 = float(a @ y / (a @ a)) if a @ a > 0 else 0.0
    if not xd.size:
        return k0, 0.0

    def worst(k: float) -> float:
        return float(
            np.max(np.hypot(cam.fx * (xu - xd * (1 + k * r2)), cam.fy * (yu - yd * (1 + k * r2))))
        )

    # the largest error is convex in kdu (a max of norms of affine functions): minimise it
    from scipy.optimize import minimize_scalar

    span = 2 * abs(k0) + 0.1
    res = minimize_scalar(
        worst, bounds=(k0 - span, k0 + span), method="bounded", options={"xatol": 1e-9}
    )
    kdu = float(res.x) if worst(float(res.x)) < worst(k0) else k0
    return kdu, worst(kdu)


def camera_to_visp_xml(cam: CameraModel) -> str:
    """ViSP camera XML (vpXmlParserCamera). A fisheye camera is written as ViSP's
    ``ProjWithKannalaBrandtDistortion`` (θ_d = θ + k1 θ³ + … + k4 θ⁹, k5 = 0). Plumb-bob
    with k1 alone is ``perspectiveProjWithDistortion`` (kud = k1; ``kdu``, ViSP's
    distorted→undistorted approximation, the minimax fit on pixels, its largest error in a
    comment);
    ``perspectiveProjWithoutDistortion`` is written only for a camera without distortion
    (with the same px, py, u0, v0 on raw images of a distorted camera it would be wrong at
    the image borders). Anything else is refused with the reason."""
    from xml.sax.saxutils import escape

    def model(t: str, extra: str) -> str:
        return (f"    <model>\n      <type>{t}</type>\n      <px>{cam.fx!r}</px>\n      <py>{cam.fy!r}</py>\n"
                f"      <u0>{cam.cx!r}</u0>\n      <v0>{cam.cy!r}</v0>\n{extra}    </model>\n")  # fmt: skip

    if cam.model == "fisheye":
        k = "".join(
            f"      <k{i + 1}>{float(v)!r}</k{i + 1}>\n" for i, v in enumerate(cam.dist[:4])
        )
        body = (
            f"    <!-- {_VISP_KB} needs ViSP >= 3.6: ViSP 3.5 and older (Debian 12) cannot "
            "parse this camera -->\n" + model(_VISP_KB, k + "      <k5>0.0</k5>\n")
        )
        import warnings

        from calibkit.errors import CalibkitWarning

        warnings.warn(
            f"a fisheye camera in ViSP XML is {_VISP_KB}, which needs ViSP >= 3.6 "
            "(ViSP 3.5 and older, as Debian 12 ships, cannot read it)",
            CalibkitWarning,
            stacklevel=2,
        )
    elif cam.model != "plumb_bob" or np.any(np.abs(cam.dist[1:]) > 0):
        raise InputError(
            f"ViSP's perspectiveProjWithDistortion has one radial term (kud = k1); this {cam.model} camera has "
            f"coefficients {np.round(cam.dist, 6).tolist()}: converting would change the projection"
        )
    elif cam.dist[0] == 0.0:
        body = model(_VISP_WITHOUT, "") + model(
            _VISP_WITH, "      <kud>0.0</kud>\n      <kdu>0.0</kdu>\n"
        )
    else:
        kud = float(cam.dist[0])
        kdu, err = _visp_kdu(cam)
        body = (
            f"    <!-- distorted camera (kud = {kud:.6g}): no {_VISP_WITHOUT} model, which on raw images "
            f"would be off at the borders; kdu fitted on pixels (minimax), its inverse is off by at most {err:.2f} px "
            "over the image -->\n"
            + model(_VISP_WITH, f"      <kud>{kud!r}</kud>\n      <kdu>{kdu!r}</kdu>\n")
        )
    return (
        '<?xml version="1.0"?>\n<root>\n  <!-- written by calibkit: ViSP vpXmlParserCamera format -->\n  <camera>\n'
        f"    <name>{escape(cam.name)}</name>\n    <image_width>{cam.width}</image_width>\n    <image_height>{cam.height}</image_height>\n"
        + body
        + "  </camera>\n</root>\n"
    )


def _with_note(text: str, extra: Mapping[str, Any], start: str, end: str, *, after: int = 0) -> str:
    """``text`` with the provenance note as a comment line inserted after line ``after``."""
    note = provenance_note(extra)
    if not note:
        return text
    lines = text.split("\n")
    safe = note.replace("--", "- -") if start.startswith("<!--") else note
    lines.insert(after, f"{start}{safe}{end}")
    return "\n".join(lines)


def _read_visp(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    return camera_from_visp_xml(probe.text, source=str(probe.path), camera=camera_name), {}


def _read_mrcal(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    return camera_from_mrcal_text(probe.text, source=str(probe.path)), {}


_RS_BLOCK = re.compile(r'^\s*Intrinsic of "([^"]+)" / (\d+)x(\d+) / \{([^}]*)\}\s*$', re.M)


def is_rs_enumerate_text(text: str) -> bool:
    """True for the output of ``rs-enumerate-devices -c`` (its intrinsics section)."""
    return _RS_BLOCK.search(text) is not None


def _rs_blocks(text: str) -> list[tuple[str, int, int, dict[str, str]]]:
    """(stream, width, height, fields) of every intrinsics block with values."""
    out = []
    matches = list(_RS_BLOCK.finditer(text))
    for k, m in enumerate(matches):
        end = matches[k + 1].start() if k + 1 < len(matches) else len(text)
        body = text[m.end() : end]
        fields: dict[str, str] = {}
        for line in body.splitlines():
            key, sep, val = (part.strip() for part in line.partition(":"))
            if not sep:
                if key:
                    break  # the next section ("Motion Intrinsic Parameters", …)
                continue
            if key in fields or not key:
                break
            fields[key] = val
        if "Fx" in fields:
            out.append((m.group(1), int(m.group(2)), int(m.group(3)), fields))
    return out


def _read_rs_enumerate(probe: Probe, camera_name: str | None) -> tuple[CameraModel, dict[str, Any]]:
    src = str(probe.path)
    blocks = _rs_blocks(probe.text)
    if not blocks:
        raise InputError(
            f"{src}: rs-enumerate-devices output without intrinsic values ('Intrinsic NOT available')"
        )
    labels = [f"{s} {w}x{h}" for s, w, h, _ in blocks]
    pick = blocks
    if camera_name is not None:
        want = camera_name.strip().lower()
        pick = [
            b
            for b, lab in zip(blocks, labels, strict=True)
            if lab.lower() == want or b[0].lower() == want
        ]
    if len(pick) != 1:
        shown = ", ".join(dict.fromkeys(labels))
        what = (
            "no stream matches --camera-name"
            if camera_name is not None and not pick
            else "several streams"
        )
        raise InputError(
            f'{src}: {what}; pick one with --camera-name "STREAM WxH" (e.g. "{labels[0]}"): {shown}'
        )
    stream, w, h, f = pick[0]
    missing = [k for k in ("Fx", "Fy", "PPX", "PPY") if k not in f]
    if missing:
        raise InputError(f"{src}: intrinsics of {stream} {w}x{h} lack {', '.join(missing)}")
    try:
        values = {k.lower(): float(f[k]) for k in ("Fx", "Fy", "PPX", "PPY")}
        coeffs = [float(c) for c in f.get("Coeffs", "0 0 0 0 0").split()]
    except ValueError:
        raise InputError(
            f"{src}: intrinsics of {stream} {w}x{h}: a value is not a number"
        ) from None
    d: dict[str, Any] = {
        "width": w, "height": h, **values, "model": f.get("Distortion", "Brown Conrady"), "coeffs": coeffs,
    }  # fmt: skip
    cam = CameraModel.from_realsense(d, source=f"{src} ({stream} {w}x{h})")
    return replace(cam, name=f"realsense_{stream.lower().replace(' ', '_')}_{w}x{h}"), {}


def _write_rs_enumerate(path: Path, camera: CameraModel, extra: dict[str, Any]) -> None:
    raise InputError(
        f"{path}: rs-enumerate-devices text is read, not written; write .yaml (ROS) or .json (RealSense)"
    )


# --------------------------------------------------------------------------- the formats

for _f in (
    CameraFormat("ros", (".yaml", ".yml"), "ROS camera_info YAML (calibkit's layout)",
                 _read_ros, _write_ros, writes_suffixes=(".yaml", ".yml")),
    CameraFormat("opencv", (".xml", ".yaml", ".yml"), "OpenCV FileStorage YAML/XML",
                 _read_opencv, _write_opencv, writes_suffixes=(".xml",)),
    CameraFormat("json", (".json",), "calibkit JSON (ROS keys)", _read_json, _write_json,
                 writes_suffixes=(".json",)),
    CameraFormat("realsense", (".json",), "RealSense SDK intrinsics JSON", _read_json,
                 _write_realsense),
    CameraFormat("rs-enumerate", (".txt",), "rs-enumerate-devices -c text (read only)",
                 _read_rs_enumerate, _write_rs_enumerate),
    CameraFormat("kalibr", (".yaml", ".yml"), "Kalibr camchain YAML", _read_kalibr,
                 _write_kalibr, sniff=_is_kalibr),
    CameraFormat("mrcal", (".cameramodel",), "mrcal .cameramodel", _read_mrcal,
                 lambda p, c, e: _write_text(p, _with_note(camera_to_mrcal_text(c), e, "# ", "")),
                 writes_suffixes=(".cameramodel",)),
    CameraFormat("visp", (".xml",), "ViSP camera XML", _read_visp,
                 lambda p, c, e: _write_text(p, _with_note(camera_to_visp_xml(c), e, "<!-- ", " -->", after=1)),
                 sniff=lambda pr: is_visp_camera_xml(pr.text)),
):  # fmt: skip
    register_camera_format(_f)

#: The registered camera formats, in the order ``--help`` lists them.
CAMERA_FORMATS = tuple(_REGISTRY)
