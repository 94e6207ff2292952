"""Results as data: frozen, typed records that round-trip through plain dicts.

Every stage returns a :class:`Record` (a frozen dataclass): the CLI prints it, the
renderers in :mod:`calibkit.render` turn it into files, and a robot stack can keep it
as JSON or YAML. ``to_dict()`` gives builtins only (numpy arrays become nested lists,
records nested dicts); ``from_dict()`` rebuilds the record from the field types, so
``R.from_dict(r.to_dict()) == r`` for every result.

Equality compares arrays and tables by value (NaN equal to NaN). For code written
against calibkit 0.1, whose results were dicts, a record also answers ``r["field"]``
and ``r.get("field", default)`` (read only).

:class:`FramedTransform` is a transform that knows its frames: ``T_parent_child``
maps child-frame points into the parent frame, composition checks that inner frames
match, and its dict form is the ``parent_frame, child_frame, translation_m,
quaternion_xyzw, matrix`` entry of calibkit's result files.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt

from calibkit.camera import CameraModel
from calibkit.errors import InputError

__all__ = ["FramedTransform", "Provenance", "Record", "array_field"]

#: How an output was made (:func:`calibkit.io.provenance`): version, time, command, input hashes.
Provenance = Mapping[str, object]

R = TypeVar("R", bound="Record")


def array_field(*, shape: tuple[int, ...] = (), dtype: Any = float, default: Any = None) -> Any:
    """A dataclass field holding a numpy array: ``shape`` (``-1`` for any length) and
    ``dtype`` rebuild it exactly from a nested list (an empty list keeps its shape)."""
    meta = {"shape": shape, "dtype": dtype}
    if default is None:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default_factory=default, metadata=meta)


# --------------------------------------------------------------------------- encoding


def encode(value: Any) -> Any:
    """A value as builtins (:func:`calibkit.io.to_builtin`): records → dicts, arrays → nested
    lists, tuples → lists, numpy scalars → Python numbers, DataFrames → ``{"columns": [...],
    "rows": [...]}``."""
    from calibkit.io import to_builtin

    return to_builtin(value)


def _is_dataframe(value: Any) -> bool:
    t = type(value)
    return t.__name__ == "DataFrame" and t.__module__.startswith("pandas")


def _decode(tp: Any, value: Any, meta: Mapping[str, Any], where: str) -> Any:
    """Rebuild a value of type ``tp`` from its :func:`encode` form (a field typed
    ``Any`` holding a table's encoding becomes a DataFrame again)."""
    if tp is Any and _is_table(value):
        import pandas as pd

        return pd.DataFrame([list(r) for r in value["rows"]], columns=list(value["columns"]))
    if (
        tp is Any
        and isinstance(value, Mapping)
        and value
        and all(_is_table(v) for v in value.values())
    ):
        return {k: _decode(Any, v, {}, f"{where}.{k}") for k, v in value.items()}
    if tp is Any or (value is None and _optional(tp)):
        return value
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if value is None:
            return None
        return _decode(inner[0], value, meta, where) if len(inner) == 1 else value
    if isinstance(tp, type) and (issubclass(tp, Record) or hasattr(tp, "from_dict")):
        return tp.from_dict(value)
    if tp is np.ndarray or origin is np.ndarray:
        a = np.asarray(value, dtype=meta.get("dtype", float))
        shape = meta.get("shape", ())
        if shape and a.size == 0:
            a = a.reshape([0 if s == -1 else s for s in shape])
        elif shape and a.ndim != len(shape) and list(shape).count(-1) <= 1:
            a = a.reshape(shape)
        return a
    if origin in (list, tuple) or tp in (list, tuple):
        item = args[0] if args else Any
        items = [_decode(item, v, {}, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if (origin or tp) is tuple else items
    if origin is dict or tp is dict:
        vt = args[1] if len(args) == 2 else Any
        return {k: _decode(vt, v, {}, f"{where}.{k}") for k, v in dict(value).items()}
    if tp is float:
        return float(value)
    if tp is int:
        return int(value)
    if tp is bool:
        return bool(value)
    if tp is str:
        return str(value)
    return value


def _is_table(value: Any) -> bool:
    return isinstance(value, Mapping) and set(value) == {"columns", "rows"}


def _optional(tp: Any) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in (
        typing.get_args(tp)
    )


# --------------------------------------------------------------------------- equality


def same(a: Any, b: Any) -> bool:
    """Value equality for results: arrays and tables element by element (NaN == NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape:
            return False
        if a.dtype.kind in "fc" or b.dtype.kind in "fc":
            return bool(np.array_equal(a, b, equal_nan=True))
        return bool(np.array_equal(a, b))
    if _is_dataframe(a) or _is_dataframe(b):
        if not (_is_dataframe(a) and _is_dataframe(b)):
            return False
        if list(map(str, a.columns)) != list(map(str, b.columns)) or a.shape != b.shape:
            return False
        return all(
            same(list(ra), list(rb))
            for ra, rb in zip(a.itertuples(index=False), b.itertuples(index=False), strict=True)
        )
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


# --------------------------------------------------------------------------- records


class Record:
    """Mixin of the frozen result dataclasses: dict round trip, value equality and
    read-only mapping access by field name."""

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def to_dict(self) -> dict[str, Any]:
        """Every field as builtins (see :func:`encode`)."""
        return {f.name: encode(getattr(self, f.name)) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls: type[R], d: Mapping[str, Any]) -> R:
        """The record of a :meth:`to_dict` mapping; missing fields take their defaults,
        keys that are not fields are ignored (derived summaries)."""
        if not isinstance(d, Mapping):
            raise InputError(f"{cls.__name__}: expected a mapping, got {type(d).__name__}")
        hints = typing.get_type_hints(cls)
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            if f.name in d:
                kw[f.name] = _decode(
                    hints[f.name], d[f.name], f.metadata, f"{cls.__name__}.{f.name}"
                )
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise InputError(f"{cls.__name__}: missing field {f.name!r}")
        return cls(**kw)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            same(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
        )

    def __getitem__(self, key: str) -> Any:
        if key not in {f.name for f in dataclasses.fields(self)}:  # type: ignore[arg-type]
            raise KeyError(key)
        return getattr(self, key)

    def get(self, key: str, default: Any = None) -> Any:
        """``self[key]`` when ``key`` is a field with a value, else ``default``."""
        try:
            v = self[key]
        except KeyError:
            return default
        return default if v is None else v

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and key in {f.name for f in dataclasses.fields(self)}  # type: ignore[arg-type]


# --------------------------------------------------------------------------- framed transforms


@dataclasses.dataclass(frozen=True, eq=False)
class FramedTransform(Record):
    """``T_parent_child``: a rigid transform mapping ``child``-frame points into ``parent``.

    Parameters
    ----------
    parent, child : str
        Frame names (``base``, ``ee``, ``cam``, ``target``, …).
    T : array-like, shape (4, 4)
        The homogeneous transform, translation in metres (validated as rigid).
    """

    parent: str
    child: str
    T: np.ndarray = array_field(shape=(4, 4))

    def __post_init__(self) -> None:
        from calibkit.geometry import check_transform

        T = check_transform(self.T, source=self.name).copy()
        T.setflags(write=False)
        object.__setattr__(self, "T", T)

    @property
    def name(self) -> str:
        """``T_<parent>_<child>``."""
        return f"T_{self.parent}_{self.child}"

    @property
    def translation_m(self) -> np.ndarray:
        return np.array(self.T[:3, 3])

    @property
    def quat_xyzw(self) -> np.ndarray:
        from calibkit.geometry import quat_xyzw_from_matrix

        return quat_xyzw_from_matrix(self.T[:3, :3])

    def inverse(self) -> FramedTransform:
        """``T_child_parent``."""
        from calibkit.geometry import invert_transform

        return FramedTransform(self.child, self.parent, invert_transform(self.T))

    def __matmul__(self, other: FramedTransform) -> FramedTransform:
        """``T_a_b @ T_b_c = T_a_c``; inner frames must match."""
        if not isinstance(other, FramedTransform):
            return NotImplemented
        if self.child != other.parent:
            raise InputError(
                f"cannot compose {self.name} with {other.name}: frame {self.child!r} is not {other.parent!r}"
            )
        return FramedTransform(self.parent, other.child, self.T @ other.T)

    def apply(self, p_child: npt.ArrayLike) -> np.ndarray:
        """Child-frame points (..., 3) in m → parent frame."""
        from calibkit.geometry import transform_points

        return transform_points(self.T, p_child)

    def to_dict(self) -> dict[str, Any]:
        """The transform entry of calibkit's result files (matrix authoritative)."""
        return {
            "parent_frame": self.parent,
            "child_frame": self.child,
            "translation_m": self.T[:3, 3].tolist(),
            "quaternion_xyzw": self.quat_xyzw.tolist(),
            "matrix": self.T.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, source: str | None = None) -> FramedTransform:
        """From :meth:`to_dict`'s layout: ``matrix``, or ``translation_m`` + ``quaternion_xyzw``
        (also under the generic field names ``parent``, ``child``, ``T``). Every value is
        validated (numeric, rigid, unit quaternion); errors start with ``source``."""
        from calibkit.geometry import (
            check_quaternion_xyzw,
            check_transform,
            transform_from_quat_xyzw,
        )

        if not isinstance(d, Mapping):
            raise InputError(f"transform: expected a mapping, got {type(d).__name__}")
        parent = str(d.get("parent_frame", d.get("parent", "")))
        child = str(d.get("child_frame", d.get("child", "")))
        src = source or f"T_{parent}_{child}"
        T = Tq = None
        if "matrix" in d or "T" in d:
            T = check_transform(d["matrix"] if "matrix" in d else d["T"], source=src)
        if "translation_m" in d and "quaternion_xyzw" in d:
            q = check_quaternion_xyzw(d["quaternion_xyzw"], source=src)  # unit, [x, y, z, w]
            try:
                t = np.asarray(d["translation_m"], dtype=float).reshape(3)
            except (TypeError, ValueError):
                raise InputError(f"{src}: translation_m must be 3 numbers (x, y, z in m)") from None
            if not np.isfinite(t).all():
                raise InputError(f"{src}: translation_m holds NaN or infinity")
            Tq = check_transform(transform_from_quat_xyzw(q, t), source=src)
        if T is not None and Tq is not None:
            _agree(T, Tq, src)
        T = T if T is not None else Tq
        if T is None:
            raise InputError(f"{src}: no 'matrix' or 'translation_m' + 'quaternion_xyzw'")
        return cls(parent, child, T)


#: How far a transform's ``matrix`` and its ``translation_m`` / ``quaternion_xyzw`` may
#: differ (m, rad): far above rounding to 6 decimals, far below any real change.
AGREE_M, AGREE_RAD = 1e-4, 1e-4


def _agree(T: np.ndarray, Tq: np.ndarray, src: str) -> None:
    """A file giving a transform twice must give it once: refuse two that disagree."""
    from calibkit.geometry import transform_distance

    mm, deg = transform_distance(T, Tq)
    if mm > AGREE_M * 1000 or np.radians(deg) > AGREE_RAD:
        raise InputError(
            f"{src}: matrix and translation_m/quaternion_xyzw disagree by {mm:.3f} mm / {deg:.3f} deg; "
            "keep one of them (or make them equal)"
        )


# --------------------------------------------------------------------------- intrinsics


@dataclasses.dataclass(frozen=True, eq=False)
class ViewFit(Record):
    """One calibration view after the fit: reprojection RMS (px), its corner noise σ
    (px per coordinate; None when views are not weighted), board pose and tilt."""

    name: str
    rms_px: float
    n_points: int
    method: str
    sigma_px: float | None
    tilt_deg: float
    T_cam_target: np.ndarray = array_field(shape=(4, 4))


@dataclasses.dataclass(frozen=True, eq=False)
class RejectedView(Record):
    """A view left out (or, in ``IntrinsicsResult.flagged_views_kept``, one that would
    have been), its RMS when it was judged (px) and why."""

    name: str
    rms_px: float | None
    reason: str


@dataclasses.dataclass(frozen=True, eq=False)
class RejectedCorner(Record):
    """One corner rejected as an outlier: view, point id on the target, residual (px)."""

    view: str
    id: int
    residual_px: float


@dataclasses.dataclass(frozen=True, eq=False)
class Coverage(Record):
    """Where the inlier corners fell: counts per cell of a ``cols x rows`` grid."""

    grid_cols_rows: tuple[int, int]
    counts: np.ndarray = array_field(shape=(-1, -1), dtype=int)
    empty_fraction: float = 0.0
    border_empty_fraction: float = 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class CrossValidation(Record):
    """k-fold cross-validation over views: each fold's focal lengths (px), their spread
    (std, n − 1) and the RMS distance of the held-out corners (px)."""

    folds: int
    fx_px: tuple[float, ...]
    fy_px: tuple[float, ...]
    fx_std_px: float
    fy_std_px: float
    heldout_rms_px: float


@dataclasses.dataclass(frozen=True, eq=False)
class ModelCheck(Record):
    """The fit with k3 toggled: RMS of both (px) and the verdict; ``f_statistic`` when k3
    was fixed, ``k3_over_sigma`` when it was free."""

    compared: str
    rms_px: float
    alternative_rms_px: float
    f_statistic: float | None
    k3_over_sigma: float | None
    verdict: str


@dataclasses.dataclass(frozen=True, eq=False)
class ProjectionUncertainty(Record):
    """1σ of the projection of a point at ``distance_m`` from the intrinsics covariance
    (camera frame held fixed), px: image centre, corners, worst, and the grid over the
    image (rows, cols)."""

    distance_m: float
    centre_px: float
    max_px: float
    corners_px: float
    grid_px: np.ndarray = array_field(shape=(-1, -1))


@dataclasses.dataclass(frozen=True, eq=False)
class CornerResiduals(Record):
    """Every inlier corner of the final fit: view index (into ``views``), point index in
    that view's observation, residual (n, 2) px and observed pixel (n, 2)."""

    view: np.ndarray = array_field(shape=(-1,), dtype=int)
    point: np.ndarray = array_field(shape=(-1,), dtype=int)
    residual_px: np.ndarray = array_field(shape=(-1, 2))
    image_points: np.ndarray = array_field(shape=(-1, 2))

    @classmethod
    def empty(cls) -> CornerResiduals:
        return cls(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)))


@dataclasses.dataclass(frozen=True, eq=False)
class IntrinsicsResult(Record):
    """Everything a calibration produced.

    ``params`` are ``param_names`` (fx fy cx cy px, then the distortion coefficients),
    ``covariance`` their covariance (px², unitless for distortion), ``std`` the 1σ of each.
    ``flagged_views_kept`` lists views the rejection would have dropped but kept because
    fewer than 3 would have remained (a warning says so too). ``sigma_scale`` (≥ 1) is what
    the cross-validation shows beyond the formal σ (grouped-jackknife σ of fx, fy over the
    folds / formal σ, used when significant at 95 %); ``std_validated`` = ``std`` ×
    ``sigma_scale``, the uncertainty to quote on real data.
    """

    camera: CameraModel
    rms_px: float
    sigma_px: float
    n_points: int
    param_names: tuple[str, ...]
    params: np.ndarray = array_field(shape=(-1,))
    std: dict[str, float] = dataclasses.field(default_factory=dict)
    covariance: np.ndarray = array_field(shape=(-1, -1), default=lambda: np.zeros((0, 0)))
    per_view: tuple[ViewFit, ...] = ()
    rejected_views: tuple[RejectedView, ...] = ()
    flagged_views_kept: tuple[RejectedView, ...] = ()
    rejected_corners: tuple[RejectedCorner, ...] = ()
    coverage: Coverage | None = None
    cross_validation: CrossValidation | None = None
    model_check: ModelCheck | None = None
    projection_uncertainty: ProjectionUncertainty | None = None
    warnings: tuple[str, ...] = ()
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    residuals: CornerResiduals = dataclasses.field(default_factory=CornerResiduals.empty)
    sigma_scale: float = 1.0

    @property
    def std_validated(self) -> dict[str, float]:
        """1σ of each parameter scaled by what cross-validation shows (``sigma_scale``)."""
        return {k: v * self.sigma_scale for k, v in self.std.items()}

    @property
    def tilts_deg(self) -> dict[str, float]:
        """Board tilt per view name, degrees."""
        return {v.name: v.tilt_deg for v in self.per_view}

    @property
    def T_cam_target(self) -> dict[str, np.ndarray]:
        """Board pose per view name."""
        return {v.name: v.T_cam_target for v in self.per_view}

    def to_dict(self) -> dict[str, Any]:
        """Every field, plus the derived ``n_views`` and ``per_view_rms_px``."""
        d = super().to_dict()
        d["n_views"] = len(self.per_view)
        d["per_view_rms_px"] = {v.name: v.rms_px for v in self.per_view}
        d["std_validated"] = self.std_validated
        return d

    def file_fields(self) -> dict[str, Any]:
        """The calibkit keys written after the ROS camera_info keys of a camera file
        (at most 200 rejected corners listed; the projection grid left out)."""

        def compact(r: Record | None) -> dict[str, Any]:
            return {} if r is None else {k: v for k, v in r.to_dict().items() if v is not None}

        pu = compact(self.projection_uncertainty)
        pu.pop("grid_px", None)
        return {
            "rms_px": self.rms_px,
            "sigma_px": self.sigma_px,
            "n_views": len(self.per_view),
            "n_points": self.n_points,
            "per_view_rms_px": {v.name: v.rms_px for v in self.per_view},
            "std": dict(self.std),
            "sigma_scale": self.sigma_scale,
            "std_validated": self.std_validated,
            "rejected_views": [compact(v) for v in self.rejected_views],
            **(
                {"flagged_views_kept": [compact(v) for v in self.flagged_views_kept]}
                if self.flagged_views_kept
                else {}
            ),
            "rejected_corners": {
                "count": len(self.rejected_corners),
                "corners": [c.to_dict() for c in self.rejected_corners[:200]],
            },
            "coverage": compact(self.coverage),
            "view_tilt_deg": self.tilts_deg,
            "cross_validation": compact(self.cross_validation),
            "model_check": compact(self.model_check),
            "projection_uncertainty": pu,
            "warnings": list(self.warnings),
            "options": encode(self.options),
        }


# --------------------------------------------------------------------------- hand-eye


def handeye_frame_names(setup: str) -> tuple[str, str]:
    """Names of the camera transform X and the fixed board transform Z of a setup:
    ``("T_ee_cam", "T_base_target")`` (eye-in-hand) or ``("T_base_cam", "T_ee_target")``."""
    return (
        ("T_ee_cam", "T_base_target") if setup == "eye-in-hand" else ("T_base_cam", "T_ee_target")
    )


@dataclasses.dataclass(frozen=True, eq=False)
class MotionDiagnostics(Record):
    """How well the stations' motions determine X: the largest relative rotation, the
    spread of the rotation axes (singular values, their condition, the weakest axis in
    the camera frame) and the pairs too close to 180°."""

    n_stations: int
    max_relative_rotation_deg: float
    rotation_axis_singular_values: tuple[float, ...]
    condition: float
    weakest_rotation_axis_cam: tuple[float, ...]
    pairs_near_180_deg: int
    warnings: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True, eq=False)
class StationResidual(Record):
    """A station's residual of the fixed transform through the chain (mm, deg)."""

    id: str
    translation_mm: float
    rotation_deg: float


@dataclasses.dataclass(frozen=True, eq=False)
class ExcludedStation(Record):
    """A station removed by the screw-invariant consensus, with its median mismatch."""

    id: str
    reason: str
    median_angle_mismatch_deg: float
    median_pitch_mismatch_mm: float


@dataclasses.dataclass(frozen=True, eq=False)
class DroppedStation(Record):
    """A robot pose without a board pose (board not found, image missing), and why."""

    id: str
    reason: str


@dataclasses.dataclass(frozen=True, eq=False)
class StationCheck(Record):
    """A held-out station: its board pose predicted from the others vs measured."""

    id: str
    position_mm: float
    rotation_deg: float


@dataclasses.dataclass(frozen=True, eq=False)
class Spread(Record):
    """Mean, median and maximum of a set of errors."""

    mean: float
    median: float
    max: float


@dataclasses.dataclass(frozen=True, eq=False)
class FixedTransformSpread(Record):
    """RMS scatter of the fixed transform Z as each station sees it through the chain."""

    translation_mm_rms: float
    rotation_deg_rms: float


@dataclasses.dataclass(frozen=True, eq=False)
class Verification(Record):
    """Leave-one-out verification of a hand-eye result."""

    method: str
    stations: tuple[StationCheck, ...]
    position_mm: Spread
    rotation_deg: Spread
    fixed_transform_spread: FixedTransformSpread


@dataclasses.dataclass(frozen=True, eq=False)
class StationError(Record):
    """A verification station: where the board lands through the result against where it
    is, along the fixed frame's axes (mm) and as one rotation angle (deg)."""

    id: str
    translation_mm: tuple[float, float, float]
    position_mm: float
    rotation_deg: float


@dataclasses.dataclass(frozen=True, eq=False)
class HandEyeCheck(Record):
    """A fixed hand-eye result checked on new stations (``calibkit handeye verify``).

    ``reference`` says what each station is compared with: ``result`` (the board pose the
    result holds: the board has not moved since calibration) or ``others`` (the mean board
    pose of the other new stations: the board may have moved). ``point`` is where the
    position error is measured: the board's origin or its centre. ``passed`` is None
    without limits."""

    setup: str
    reference: str
    point: str
    stations: tuple[StationError, ...]
    rms_mm: float
    rms_deg: float
    position_mm: Spread
    rotation_deg: Spread
    limits: dict[str, float] = dataclasses.field(default_factory=dict)
    passed: bool | None = None


_STD_NOTES = {
    "covariance": "from the covariance of the joint X, Z maximum-likelihood solve (noise levels "
    "estimated from the residuals); validated_*: scaled up where the leave-one-out spread "
    "(jackknife) exceeds it significantly",
    "jackknife": "this method has no covariance: the jackknife spread of its leave-one-out "
    "solutions, sqrt((n-1)/n sum (x_k - mean)^2)",
    "none": "no covariance and too few stations for a jackknife",
}


@dataclasses.dataclass(frozen=True, eq=False)
class HandEyeResult(Record):
    """A hand-eye solution with its residuals, uncertainty and verification.

    ``camera_pose`` is ``T_ee_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand),
    ``target_pose`` the fixed board ``T_base_target`` / ``T_ee_target``. The 1σ are along
    the parent frame's axes (translation, mm) and about the camera's own axes (rotation,
    deg). ``std_source`` says where they come from: ``covariance`` (the joint
    maximum-likelihood solve), ``jackknife`` (methods without a covariance: the spread of
    the leave-one-out solutions, (n − 1)/n Σ (θ_k − θ̄)²), or ``none``. The
    ``std_validated_*`` are what to quote on real data: the covariance σ scaled up where
    the jackknife shows more spread than it (significant at 95 %), else equal to it.
    """

    setup: str
    method: str
    camera_pose: FramedTransform
    target_pose: FramedTransform
    station_ids: tuple[str, ...]
    excluded: tuple[ExcludedStation, ...]
    residuals: tuple[StationResidual, ...]
    rms_translation_mm: float
    rms_rotation_deg: float
    std_translation_mm: tuple[float, ...] | None
    std_rotation_deg: tuple[float, ...] | None
    verification: Verification | None
    diagnostics: MotionDiagnostics
    warnings: tuple[str, ...] = ()
    noise: dict[str, float] = dataclasses.field(default_factory=dict)
    std_source: str = "covariance"
    std_validated_translation_mm: tuple[float, ...] | None = None
    std_validated_rotation_deg: tuple[float, ...] | None = None

    @property
    def names(self) -> tuple[str, str]:
        """``(camera_pose.name, target_pose.name)``."""
        return handeye_frame_names(self.setup)

    @property
    def X(self) -> np.ndarray:
        """The camera transform's matrix (calibkit 0.1 name; prefer ``camera_pose``)."""
        return self.camera_pose.T

    @property
    def Z(self) -> np.ndarray:
        """The board transform's matrix (calibkit 0.1 name; prefer ``target_pose``)."""
        return self.target_pose.T

    def to_dict(self) -> dict[str, Any]:
        """The layout of the hand-eye result file (``kind: handeye``): both transforms
        under their names, 1σ, residuals, excluded stations, verification, diagnostics."""
        from calibkit import __version__

        xn, zn = self.names
        eih = self.setup == "eye-in-hand"
        what = (
            "camera pose in the flange frame (camera on the flange)"
            if eih
            else "camera pose in the robot base frame (fixed camera)"
        )
        fixed = (
            "board pose in the robot base frame"
            if eih
            else "board pose in the flange frame (board on the flange)"
        )

        def opt(v: tuple[float, ...] | None) -> list[float] | None:
            return None if v is None else list(v)

        return {
            "kind": "handeye",
            "calibkit_version": __version__,
            "setup": self.setup,
            "description": f"{xn}: {what}; {zn}: {fixed}",
            "method": self.method,
            xn: self.camera_pose.to_dict(),
            zn: self.target_pose.to_dict(),
            "uncertainty_1sigma": {
                "translation_mm": opt(self.std_translation_mm),
                "rotation_deg": opt(self.std_rotation_deg),
                "source": self.std_source,
                "validated_translation_mm": opt(self.std_validated_translation_mm),
                "validated_rotation_deg": opt(self.std_validated_rotation_deg),
                "note": _STD_NOTES.get(self.std_source, ""),
            },
            "residual_rms": {
                "translation_mm": self.rms_translation_mm,
                "rotation_deg": self.rms_rotation_deg,
            },
            "noise_estimate": dict(self.noise),
            "stations": [r.to_dict() for r in self.residuals],
            "excluded_stations": [e.to_dict() for e in self.excluded],
            "verification": {} if self.verification is None else self.verification.to_dict(),
            "diagnostics": self.diagnostics.to_dict(),
            "warnings": list(self.warnings),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> HandEyeResult:
        """The result from its file layout (:meth:`to_dict`)."""
        if not isinstance(d, Mapping) or d.get("setup") not in ("eye-in-hand", "eye-to-hand"):
            raise InputError(
                "hand-eye result: expected a mapping with setup eye-in-hand or eye-to-hand"
            )
        xn, zn = handeye_frame_names(str(d["setup"]))
        u = d.get("uncertainty_1sigma") or {}
        rms = d.get("residual_rms") or {}
        residuals = tuple(StationResidual.from_dict(r) for r in d.get("stations", []))

        def opt(v: Any) -> tuple[float, ...] | None:
            return None if v is None else tuple(float(x) for x in v)

        return cls(
            setup=str(d["setup"]),
            method=str(d.get("method", "")),
            camera_pose=FramedTransform.from_dict(d[xn], source=xn),
            target_pose=FramedTransform.from_dict(d[zn], source=zn),
            station_ids=tuple(r.id for r in residuals),
            excluded=tuple(ExcludedStation.from_dict(e) for e in d.get("excluded_stations", [])),
            residuals=residuals,
            rms_translation_mm=float(rms.get("translation_mm", float("nan"))),
            rms_rotation_deg=float(rms.get("rotation_deg", float("nan"))),
            std_translation_mm=opt(u.get("translation_mm")),
            std_rotation_deg=opt(u.get("rotation_deg")),
            verification=Verification.from_dict(d["verification"])
            if d.get("verification")
            else None,
            diagnostics=MotionDiagnostics.from_dict(d["diagnostics"]),
            warnings=tuple(str(w) for w in d.get("warnings", [])),
            noise={str(k): float(v) for k, v in (d.get("noise_estimate") or {}).items()},
            std_source=str(u.get("source", "covariance" if u.get("translation_mm") else "none")),
            std_validated_translation_mm=opt(u.get("validated_translation_mm")),
            std_validated_rotation_deg=opt(u.get("validated_rotation_deg")),
        )

    def transform(self, name: str) -> FramedTransform:
        """``transform("T_ee_cam")`` and the like, by frame name (either direction)."""
        for T in (self.camera_pose, self.target_pose):
            if T.name == name:
                return T
            if T.inverse().name == name:
                return T.inverse()
        raise KeyError(f"{name}: this {self.setup} result has {self.names[0]} and {self.names[1]}")


# --------------------------------------------------------------------------- error harness


@dataclasses.dataclass(frozen=True, eq=False)
class ErrorData(Record):
    """Truth and prediction per sample (metres, columns ``true_x … pred_z``) and the
    table's other columns; ``excluded`` lists rows left out and why (``line``, ``reason``);
    ``extra_tables`` holds counts that belong in the report (e.g. detections)."""

    df: Any  # pandas.DataFrame
    source: str
    frame: str = ""  # coordinate frame of the points, when known ("cam", "base")
    excluded: tuple[dict[str, Any], ...] = ()
    notes: tuple[str, ...] = ()
    extra_tables: dict[str, Any] = dataclasses.field(default_factory=dict)  # name -> DataFrame

    @property
    def n(self) -> int:
        return len(self.df)


@dataclasses.dataclass(frozen=True, eq=False)
class ThresholdCheck(Record):
    """One limit applied to one row of a metrics table (same unit as the table)."""

    group: str
    axis: str
    statistic: str
    value: float
    limit: float

    @property
    def passed(self) -> bool:
        return bool(self.value <= self.limit)


@dataclasses.dataclass(frozen=True, eq=False)
class ErrorReport(Record):
    """The statistics of an :class:`ErrorData`, in millimetres.

    ``metrics``: one row per (group, axis) with every statistic (columns ``*_mm``; see
    :mod:`calibkit.metrics`); ``samples``: every sample with ``true_*_mm``, ``pred_*_mm``,
    ``err_*_mm``, ``err_3d_mm`` and the table's other columns; ``checks`` the limits
    applied and ``passed`` whether all hold (True without limits); with repeated trials
    ``repeatability`` (per group and axis) and ``per_target``.
    """

    source: str
    frame: str
    n_samples: int
    group_by: tuple[str, ...]
    metrics: Any  # pandas.DataFrame, mm
    samples: Any  # pandas.DataFrame, mm
    settings: dict[str, Any]
    checks: tuple[ThresholdCheck, ...] = ()
    passed: bool = True
    object_size_mm: float | None = None
    target_col: str | None = None
    repeatability: Any = None  # pandas.DataFrame | None
    per_target: Any = None  # pandas.DataFrame | None
    excluded_rows: tuple[dict[str, Any], ...] = ()
    notes: tuple[str, ...] = ()
    extra_tables: dict[str, Any] = dataclasses.field(default_factory=dict)
    unit: str = "mm"

    @property
    def failed(self) -> list[ThresholdCheck]:
        return [c for c in self.checks if not c.passed]

    @property
    def table(self) -> Any:
        """``metrics`` (its calibkit 0.1 name)."""
        return self.metrics


# --------------------------------------------------------------------------- localisation


@dataclasses.dataclass(frozen=True, eq=False)
class Located(Record):
    """One detected box, located: the point in the camera frame (m; NaN when rejected),
    in the base frame and the tool frame when the frame chain reaches them (None
    otherwise), which truth the estimator targets (``surface`` / ``centre``), the share
    of the box with depth, and ``status`` (``ok`` / ``rejected``) with the reason."""

    box: int
    cls: int
    p_cam: np.ndarray = array_field(shape=(3,))
    p_base: np.ndarray | None = None
    status: str = "ok"
    valid_ratio: float = 0.0
    truth: str = ""
    reason: str = ""
    frame: str = ""
    p_tool: np.ndarray | None = None
    confidence: float = 1.0
    box_px: np.ndarray | None = None  # (x0, y0, x1, y1), pixels


@dataclasses.dataclass(frozen=True, eq=False)
class ParameterSweep(Record):
    """An estimator's error over a grid of its options (``calibkit evaluate --sweep``):
    ``table`` has one row per combination (the parameters in their CLI units, ``n``,
    ``rmse_3d_mm``, ``mae_3d_mm``, ``median_3d_mm``); ``best`` the combination with the
    lowest RMSE."""

    method: str
    parameters: tuple[str, ...]
    table: Any  # pandas.DataFrame
    best: dict[str, float]
    best_rmse_mm: float
    frame: str = "cam"
    truth: str = "centre"

    def on_edge(self) -> list[str]:
        """The swept parameters whose best value is the first or last of their grid (the
        optimum may lie beyond it)."""
        out = []
        for name, v in self.best.items():
            vals = sorted(set(float(x) for x in self.table[name]))
            if len(vals) > 1 and v in (vals[0], vals[-1]):
                out.append(name)
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class LocalizationResult(Record):
    """Every box of every frame located with ``method``: ``rows`` in frame order, the
    frame the points are carried into (``cam`` or ``base``), whether a tool frame was
    given, and the camera pose per frame (base frame) where the chain knows it."""

    method: str
    frame: str
    rows: tuple[Located, ...]
    frames: tuple[str, ...]
    with_tool: bool = False
    T_base_cam: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)

    @property
    def n_located(self) -> int:
        return sum(r.status == "ok" for r in self.rows)


# --------------------------------------------------------------------------- fusion


@dataclasses.dataclass(frozen=True, eq=False)
class FusionResult(Record):
    """A fused stream: one row per input row (``rows``, the columns of
    :func:`calibkit.fusion.fuse_points`), the frame of the points, the settings, the IMU
    clock offset used (estimated from the points when ``time_offset_estimated``, with the
    residual scatter it reached, m) and, when the truth is known, the errors per stage
    (``stages``, :func:`calibkit.evaluate.stage_errors`) and per stage and motion-intensity
    bin (``stages_by_motion``, :func:`calibkit.evaluate.stage_errors_by_motion`; empty
    without an IMU); ``object_size_mm`` when relative errors were asked for; ``model``:
    what the stream taught about itself (track count, noise-model coefficients, lever arm,
    the Kalman q per track, outlier count; :func:`calibkit.fusion.fuse_points`)."""

    frame: str
    rows: Any  # pandas.DataFrame
    options: dict[str, Any]
    time_offset_s: float = 0.0
    time_offset_estimated: bool = False
    time_offset_scatter_m: float | None = None
    stages: Any = None  # pandas.DataFrame | None
    stages_by_motion: Any = None  # pandas.DataFrame | None
    object_size_mm: float | None = None
    model: dict[str, Any] | None = None

    @property
    def n_tracks(self) -> int:
        tr = self.rows["track"]
        return int(tr.max()) + 1 if (tr >= 0).any() else 0

    @property
    def status_counts(self) -> dict[str, int]:
        return {
            str(k): int(v) for k, v in sorted(self.rows["status"].value_counts().to_dict().items())
        }
