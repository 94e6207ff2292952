"""Camera model: intrinsics, lens distortion, projection and its inverse.

Image coordinates are pixels with the centre of the top-left pixel at (0, 0)
(OpenCV convention). The camera frame is the optical frame: x right, y down,
z forward; points are metres.

Distortion models (OpenCV's equations and coefficient order):

* ``plumb_bob`` — ``k1 k2 p1 p2 k3`` (Brown–Conrady, 5 coefficients; 4 accepted with k3 = 0).
* ``rational`` — ``k1 k2 p1 p2 k3 k4 k5 k6`` (OpenCV ``CALIB_RATIONAL_MODEL``;
  ROS ``rational_polynomial``).
* ``fisheye`` — ``k1 k2 k3 k4`` (Kannala–Brandt as in ``cv2.fisheye``; ROS ``equidistant``).

Projection and the inverse are implemented here in numpy (vectorised, with an
analytic-Jacobian Newton inverse accurate to ~1e-15 in normalised coordinates);
tests compare them with ``cv2.projectPoints`` / ``cv2.undistortPoints``.

Dict forms: the ROS camera_info layout (calibkit's native file layout, OpenCV key
spellings accepted) and Intel RealSense intrinsics dicts (``fx, fy, ppx, ppy, model,
coeffs``); the file formats are in :mod:`calibkit.camera._files`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from calibkit.errors import InputError

__all__ = [
    "DISTORTION_MODELS",
    "CameraModel",
    "camera_checks",
    "field_of_view_deg",
    "solve_board_pose",
]

#: calibkit name → number of coefficients.
DISTORTION_MODELS = {"plumb_bob": 5, "rational": 8, "fisheye": 4}
#: aliases accepted on read (ROS, OpenCV, Kalibr, RealSense spellings) → calibkit name.
_MODEL_ALIASES = {
    "plumb_bob": "plumb_bob",
    "plumbbob": "plumb_bob",
    "radtan": "plumb_bob",
    "brown_conrady": "plumb_bob",
    "brown conrady": "plumb_bob",
    "pinhole": "plumb_bob",
    "none": "plumb_bob",
    "rational": "rational",
    "rational_polynomial": "rational",
    "fisheye": "fisheye",
    "equidistant": "fisheye",
    "kannala_brandt": "fisheye",
    "kannala brandt4": "fisheye",
    "kannala_brandt4": "fisheye",
    "equi": "fisheye",
}
#: calibkit name → ROS ``distortion_model`` string.
_ROS_NAMES = {"plumb_bob": "plumb_bob", "rational": "rational_polynomial", "fisheye": "equidistant"}

_NEWTON_ITERS = 50
_NEWTON_TOL = 1e-15


def _model_name(name: str, source: str | None = None) -> str:
    key = str(name).strip().lower()
    if key not in _MODEL_ALIASES:
        pre = f"{source}: " if source else ""
        raise InputError(
            f"{pre}unknown distortion model {name!r}; known: plumb_bob (k1 k2 p1 p2 k3), "
            "rational / rational_polynomial (8), fisheye / equidistant (4)"
        )
    return _MODEL_ALIASES[key]


def brown_distortion(
    d: npt.ArrayLike,
    x: np.ndarray,
    y: np.ndarray,
    *,
    jacobian: bool = False,
    coefficients: bool = False,
) -> tuple[Any, ...]:
    """Brown–Conrady / rational distortion of normalised ``(x, y)`` (any shape) with
    ``d`` = k1 k2 p1 p2 k3 k4 k5 k6 (k4..k6 zero for plumb_bob): ``(xd, yd)``; with
    ``jacobian`` also the entries (j11, j12, j21, j22) of d(xd, yd)/d(x, y) (separate
    arrays: the inverse's Newton iterations use them so, without packing); with
    ``coefficients`` also d(xd, yd)/d(d) (..., 2, 8). The one implementation of the
    model, for the camera's projection and its inverse and for the calibration's
    Jacobians."""
    k1, k2, p1, p2, k3, k4, k5, k6 = np.asarray(d, dtype=float)
    r2 = x * x + y * y
    num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    rad = num / den
    xy = x * y
    xd = x * rad + 2 * p1 * xy + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * xy
    if not (jacobian or coefficients):
        return xd, yd
    dnum = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d num / d r²
    dden = k4 + r2 * (2 * k5 + 3 * k6 * r2)
    drad = (dnum * den - num * dden) / (den * den)  # d rad / d r²
    j12 = 2 * xy * drad + 2 * p1 * x + 2 * p2 * y
    J = (
        rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x,
        j12,
        j12,
        rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x,
    )
    if not coefficients:
        return xd, yd, J
    Jc = np.empty((*np.shape(x), 2, 8))
    r4 = r2 * r2
    powers = (r2, r4, r4 * r2)
    for col, pw in zip((0, 1, 4), powers, strict=True):  # k1, k2, k3: d rad = r^2i / den
        Jc[..., 0, col] = x * pw / den
        Jc[..., 1, col] = y * pw / den
    Jc[..., 0, 2], Jc[..., 1, 2] = 2 * xy, r2 + 2 * y * y  # p1
    Jc[..., 0, 3], Jc[..., 1, 3] = r2 + 2 * x * x, 2 * xy  # p2
    for col, pw in zip((5, 6, 7), powers, strict=True):  # k4..k6: d rad = -rad r^2i / den
        Jc[..., 0, col] = -x * rad * pw / den
        Jc[..., 1, col] = -y * rad * pw / den
    return xd, yd, J, Jc


def kannala_brandt_distortion(
    d: npt.ArrayLike, x: np.ndarray, y: np.ndarray, *, jacobians: bool = False
) -> tuple[np.ndarray, ...]:
    """Kannala–Brandt (OpenCV fisheye) distortion of normalised ``(x, y)``: θ = atan(r),
    θd = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸), (xd, yd) = (x, y) θd / r; with
    ``jacobians`` also d(xd, yd)/d(x, y) (..., 2, 2) and d(xd, yd)/d(k1..k4) (..., 2, 4)."""
    k1, k2, k3, k4 = np.asarray(d, dtype=float)
    r2 = x * x + y * y
    r = np.sqrt(r2 + 1e-24)  # finite at the optical axis (θd / r -> 1 there)
    t = np.arctan(r)
    t2 = t * t
    poly = 1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))
    s = t * poly / r  # θd / r
    xd, yd = x * s, y * s
    if not jacobians:
        return xd, yd
    dtd = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))  # d θd / d θ
    # (ds/dr) / r, with its limit 2 (k1 - 1/3) at the optical axis (cancellation there)
    near = r < 1e-4
    rs = np.where(near, 1.0, r)
    q = np.where(near, 2 * (k1 - 1.0 / 3.0), (dtd / (1 + rs * rs) * rs - t * poly) / rs**3)
    J = np.empty((*np.shape(x), 2, 2))
    J[..., 0, 0] = s + x * x * q
    J[..., 0, 1] = x * y * q
    J[..., 1, 0] = J[..., 0, 1]
    J[..., 1, 1] = s + y * y * q
    Jc = np.empty((*np.shape(x), 2, 4))
    tr = t / r
    for col in range(4):
        tr = tr * t2  # θ^(2i+1) / r
        Jc[..., 0, col] = x * tr
        Jc[..., 1, col] = y * tr
    return xd, yd, J, Jc


@dataclass(frozen=True, eq=False)
class CameraModel:
    """A calibrated camera.

    Parameters
    ----------
    K : array-like, shape (3, 3)
        Camera matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    dist : array-like, shape (n,)
        Distortion coefficients in OpenCV order for ``model``.
    model : {'plumb_bob', 'rational', 'fisheye'}
        Distortion model (aliases such as ``rational_polynomial`` and
        ``equidistant`` are accepted).
    width, height : int
        Image size in pixels.
    name : str
        Camera name (ROS ``camera_name``).
    """

    K: np.ndarray
    dist: np.ndarray
    model: str
    width: int
    height: int
    name: str = "camera"

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=float)
        if K.shape != (3, 3):
            raise InputError(f"camera matrix must be 3x3, got shape {K.shape}")
        if not np.all(np.isfinite(K)):
            raise InputError("camera matrix contains NaN or infinite values")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InputError(f"focal lengths must be positive, got fx={K[0, 0]}, fy={K[1, 1]}")
        if abs(K[1, 0]) > 1e-12 or abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12 or K[2, 2] != 1:
            raise InputError(
                f"camera matrix must have last row [0 0 1] and K[1,0] = 0, got {K.tolist()}"
            )
        model = _model_name(self.model)
        d = np.asarray(self.dist, dtype=float).reshape(-1)
        if not np.all(np.isfinite(d)):
            raise InputError("distortion coefficients contain NaN or infinite values")
        n = DISTORTION_MODELS[model]
        if model == "plumb_bob" and d.size in (0, 4):
            d = np.concatenate([d, np.zeros(5 - d.size)])
        elif model == "plumb_bob" and d.size == 8 and np.all(d[5:] == 0):
            d = d[:5]
        elif model == "rational" and d.size == 5:
            d = np.concatenate([d, np.zeros(3)])
        if d.size != n:
            raise InputError(f"distortion model {model} takes {n} coefficients, got {d.size}")
        w, h = int(self.width), int(self.height)
        if w <= 0 or h <= 0:
            raise InputError(f"image size must be positive, got {self.width}x{self.height}")
        # Impossible cameras are refused here, not warned about: every number computed
        # through them would be wrong. A principal point outside the image means K belongs
        # to another resolution; a focal length under 5 % of the image means a field of
        # view wider than 170 degrees through a pinhole (f in mm or a typo).
        if not (0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
            raise InputError(
                f"principal point ({K[0, 2]:.1f}, {K[1, 2]:.1f}) px lies outside the {w}x{h} image: "
                "K is for another image size, or cx/cy are swapped or mistyped"
            )
        if min(K[0, 0], K[1, 1]) < 0.05 * max(w, h):
            raise InputError(
                f"focal length fx={K[0, 0]:.4g}, fy={K[1, 1]:.4g} px is implausibly short for a "
                f"{w}x{h} image (under 5 % of its size: a field of view over 170 degrees); "
                "focal lengths are in pixels, not mm"
            )
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", d)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)
        K.setflags(write=False)
        d.setflags(write=False)

    # ------------------------------------------------------------------ properties

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return (self.width, self.height)

    def with_(self, **changes: Any) -> CameraModel:
        """A copy with some fields replaced."""
        return dataclasses.replace(self, **changes)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraModel):
            return NotImplemented
        return (
            self.model == other.model
            and self.size == other.size
            and self.name == other.name
            and np.array_equal(self.K, other.K)
            and np.array_equal(self.dist, other.dist)
        )

    def allclose(self, other: CameraModel, *, rtol: float = 1e-9, atol: float = 1e-12) -> bool:
        """Same model and size, K and distortion equal within tolerances."""
        return (
            self.model == other.model
            and self.size == other.size
            and np.allclose(self.K, other.K, rtol=rtol, atol=atol)
            and np.allclose(self.dist, other.dist, rtol=rtol, atol=atol)
        )

    # ------------------------------------------------------------------ distortion maths

    def distort_normalized(self, xy: npt.ArrayLike) -> np.ndarray:
        """Apply lens distortion to normalised coordinates ``(x, y) = (X/Z, Y/Z)``, shape (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        if not np.any(self.dist):
            return xy.copy()
        x, y = xy[..., 0], xy[..., 1]
        if self.model == "fisheye":
            xd, yd = kannala_brandt_distortion(self.dist, x, y)
        else:
            xd, yd = brown_distortion(self._brown8, x, y)
        return np.stack([xd, yd], axis=-1)

    @functools.cached_property
    def _brown8(self) -> np.ndarray:
        """k1 k2 p1 p2 k3 k4 k5 k6 of a plumb_bob / rational camera (zeros padded)."""
        d = np.zeros(8)
        d[: len(self.dist)] = self.dist[:8]
        return d

    def _distort_with_jacobian(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Distorted ``(xd, yd)`` and the 2x2 Jacobian entries, for the brown/rational models."""
        xd, yd, J = brown_distortion(self._brown8, x, y, jacobian=True)
        return (xd, yd, *J)

    @functools.cached_property
    def valid_radius_normalized(self) -> float:
        """Largest normalised radius ``r = |(X/Z, Y/Z)|`` over which radial distortion
        stays monotonic (the inverse is unique inside it). ``inf`` when it never folds
        within 10 (84° off axis) for the Brown models; for fisheye, in terms of
        ``tan(θ)`` up to θ = 89.9°."""
        fisheye = self.model == "fisheye"
        k1, k2, k3, k4 = self.dist[:4]

        def slope(a: np.ndarray) -> np.ndarray:
            """d(distorted radius)/d(angle or radius) along the x axis."""
            if fisheye:
                a2 = a * a
                return 1 + a2 * (3 * k1 + a2 * (5 * k2 + a2 * (7 * k3 + a2 * 9 * k4)))
            return self._distort_with_jacobian(a, np.zeros_like(a))[2]

        hi_end = float(np.deg2rad(89.9)) if fisheye else 10.0
        to_radius = np.tan if fisheye else np.asarray
        # Coarse scan for the first fold, then bisection on the bracket.
        grid = np.linspace(0.0, hi_end, 2001)
        bad = np.nonzero(slope(grid) <= 0)[0]
        if not bad.size:
            return float(to_radius(hi_end)) if fisheye else float("inf")
        a, b = grid[bad[0] - 1], grid[bad[0]]
        for _ in range(40):
            m = 0.5 * (a + b)
            if slope(np.array([m]))[0] > 0:
                a = m
            else:
                b = m
        out = float(to_radius(a))
        return out

    @functools.cached_property
    def ray_moments_grid(self) -> np.ndarray:
        """Per pixel ``(x, y, x² + y² + 1)`` of :attr:`normalized_grid` (0 where the pixel
        has no ray), shape (height, width, 3), contiguous: the weighted sums of a depth
        window against it are a point's coordinates and its squared norm (one BLAS
        product per window)."""
        g = np.nan_to_num(self.normalized_grid, nan=0.0)
        m = np.concatenate([g, (g[..., :1] ** 2 + g[..., 1:] ** 2 + 1.0)], axis=-1)
        m = np.ascontiguousarray(m)
        m.setflags(write=False)
        return m

    @functools.cached_property
    def normalized_grid_finite(self) -> bool:
        """Whether every pixel of :attr:`normalized_grid` has a ray (no NaN)."""
        return bool(np.isfinite(self.normalized_grid).all())

    @functools.cached_property
    def normalized_grid(self) -> np.ndarray:
        """Undistorted normalised coordinates ``(X/Z, Y/Z)`` of every pixel centre, shape
        (height, width, 2) (NaN outside the valid field); computed once per camera. A point
        at pixel (u, v) with depth z is ``z · (grid[v, u, 0], grid[v, u, 1], 1)``."""
        uu, vv = np.meshgrid(
            np.arange(self.width, dtype=float), np.arange(self.height, dtype=float)
        )
        g = self.undistort_normalized(self._normalized_from_pixels(np.stack([uu, vv], axis=-1)))
        g.setflags(write=False)
        return g

    def undistort_normalized(self, xy_d: npt.ArrayLike) -> np.ndarray:
        """Invert lens distortion: distorted normalised coordinates (..., 2) → ideal ones.

        Newton's method with the analytic Jacobian, started at the distorted
        point; converges to ~1e-15. Points for which it does not converge, or
        whose solution lies outside :meth:`valid_radius_normalized`, are NaN.
        """
        xyd = np.asarray(xy_d, dtype=float)
        if not np.any(self.dist):  # no distortion: the inverse is the identity
            return xyd.copy()
        shape = xyd.shape
        xyd = xyd.reshape(-1, 2)
        if self.model == "fisheye":
            return self._undistort_fisheye(xyd).reshape(shape)
        xd_t, yd_t = xyd[:, 0], xyd[:, 1]
        x, y = xd_t.copy(), yd_t.copy()
        active = np.nonzero(np.isfinite(x) & np.isfinite(y))[0]
        for _ in range(_NEWTON_ITERS):
            if active.size == 0:
                break
            xa, ya = x[active], y[active]
            xd, yd, j11, j12, j21, j22 = self._distort_with_jacobian(xa, ya)
            ex, ey = xd - xd_t[active], yd - yd_t[active]
            det = j11 * j22 - j12 * j21
            safe = np.abs(det) > 1e-300
            det = np.where(safe, det, 1.0)
            x[active] = xa - np.where(safe, (j22 * ex - j12 * ey) / det, 0.0)
            y[active] = ya - np.where(safe, (-j21 * ex + j11 * ey) / det, 0.0)
            done = (
                np.hypot(ex, ey) < _NEWTON_TOL * (1 + np.hypot(xd_t[active], yd_t[active]))
            ) | ~np.isfinite(x[active])
            active = active[~done]
        xd, yd, *_ = self._distort_with_jacobian(x, y)
        resid = np.hypot(xd - xd_t, yd - yd_t)
        ok = np.isfinite(resid) & (resid < 1e-10) & (np.hypot(x, y) <= self.valid_radius_normalized)
        out = np.stack([x, y], axis=-1)
        out[~ok] = np.nan
        return out.reshape(shape)

    def fisheye_angles(self, pixels: np.ndarray) -> np.ndarray:
        """Fisheye only: the angle θ (rad) off the optical axis of each pixel's ray (n,),
        also beyond 90° (a lens wider than 180°, where no pinhole coordinate exists); NaN
        where the model has no unique inverse."""
        xyd = self._normalized_from_pixels(np.asarray(pixels, float).reshape(-1, 2))
        th, resid = self._fisheye_theta(np.hypot(xyd[:, 0], xyd[:, 1]))
        return np.where(np.isfinite(resid) & (resid < 1e-10) & (th >= 0), th, np.nan)

    def _fisheye_theta(self, thd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """θ from the distorted angle θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸) by Newton,
        and the residual |θ_d(θ) − θ_d|."""
        k1, k2, k3, k4 = self.dist
        th = thd.copy()
        for _ in range(_NEWTON_ITERS):
            th2 = th * th
            f = th * (1 + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4)))) - thd
            df = 1 + th2 * (3 * k1 + th2 * (5 * k2 + th2 * (7 * k3 + th2 * 9 * k4)))
            df = np.where(np.abs(df) > 1e-300, df, 1e-300)
            th = th - f / df
            if np.all(np.abs(f) < _NEWTON_TOL * (1 + thd)):
                break
        th2 = th * th
        resid = np.abs(th * (1 + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4)))) - thd)
        return th, resid

    def _undistort_fisheye(self, xyd: np.ndarray) -> np.ndarray:
        thd = np.hypot(xyd[:, 0], xyd[:, 1])
        th, resid = self._fisheye_theta(thd)
        r = np.tan(th)
        small = thd < 1e-12
        scale = np.where(small, 1.0, r / np.where(small, 1.0, thd))
        out = xyd * scale[:, None]
        ok = (
            np.isfinite(resid)
            & (resid < 1e-10)
            & (th >= 0)
            & (th < np.pi / 2)
            & (r <= self.valid_radius_normalized)
        )
        out[~ok] = np.nan
        return out

    # ------------------------------------------------------------------ projection

    def _pixels_from_normalized(self, xy: np.ndarray) -> np.ndarray:
        K = self.K
        u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
        v = K[1, 1] * xy[..., 1] + K[1, 2]
        return np.stack([u, v], axis=-1)

    def _normalized_from_pixels(self, uv: np.ndarray) -> np.ndarray:
        K = self.K
        y = (uv[..., 1] - K[1, 2]) / K[1, 1]
        x = (uv[..., 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
        return np.stack([x, y], axis=-1)

    def project(self, points_cam: npt.ArrayLike) -> np.ndarray:
        """Project 3D points in the camera frame to pixels.

        Parameters
        ----------
        points_cam : array-like, shape (..., 3)
            Points in the camera optical frame, metres.

        Returns
        -------
        np.ndarray, shape (..., 2)
            Pixel coordinates; NaN for points with ``z <= 0`` (behind the camera).
        """
        p = np.asarray(points_cam, dtype=float)
        if p.shape[-1:] != (3,):
            raise InputError(f"expected points with shape (..., 3), got {p.shape}")
        z = p[..., 2]
        front = z > 0
        zs = np.where(front, z, 1.0)
        xy = p[..., :2] / zs[..., None]
        uv = self._pixels_from_normalized(self.distort_normalized(xy))
        uv[~front] = np.nan
        return uv

    def unproject(self, pixels: npt.ArrayLike, depth: npt.ArrayLike) -> np.ndarray:
        """Lift pixels with depth to 3D points in the camera frame (distortion-aware).

        Parameters
        ----------
        pixels : array-like, shape (..., 2)
            Distorted pixel coordinates as seen in the image.
        depth : array-like, shape (...) or scalar
            Depth along the optical axis (the ``z`` coordinate), metres, as
            aligned depth images store it. Zero or NaN depth gives NaN points.

        Returns
        -------
        np.ndarray, shape (..., 3)
            Points in metres; NaN where depth is missing or the pixel lies outside
            the valid field of the distortion model.
        """
        uv = np.asarray(pixels, dtype=float)
        if uv.shape[-1:] != (2,):
            raise InputError(f"expected pixels with shape (..., 2), got {uv.shape}")
        d = np.asarray(depth, dtype=float)
        d = np.where(d > 0, d, np.nan)
        xy = self.undistort_normalized(self._normalized_from_pixels(uv))
        d = np.broadcast_to(d, xy.shape[:-1])
        return np.concatenate([xy * d[..., None], d[..., None]], axis=-1)

    def rays(self, pixels: npt.ArrayLike) -> np.ndarray:
        """Unit viewing rays (..., 3) in the camera frame for distorted pixels (..., 2)."""
        xy = self.undistort_normalized(self._normalized_from_pixels(np.asarray(pixels, float)))
        v = np.concatenate([xy, np.ones((*xy.shape[:-1], 1))], axis=-1)
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    def undistort_points(
        self, pixels: npt.ArrayLike, *, K_new: npt.ArrayLike | None = None
    ) -> np.ndarray:
        """Distorted pixels (..., 2) → pixels of an ideal pinhole camera with matrix
        ``K_new`` (default: this camera's K). Same meaning as ``cv2.undistortPoints``
        with ``P=K_new``."""
        xy = self.undistort_normalized(self._normalized_from_pixels(np.asarray(pixels, float)))
        Kn = self.K if K_new is None else np.asarray(K_new, dtype=float)
        u = Kn[0, 0] * xy[..., 0] + Kn[0, 1] * xy[..., 1] + Kn[0, 2]
        v = Kn[1, 1] * xy[..., 1] + Kn[1, 2]
        return np.stack([u, v], axis=-1)

    def undistort_image(
        self, image: np.ndarray, *, K_new: npt.ArrayLike | None = None, interpolation: int = 1
    ) -> np.ndarray:
        """Resample an image into the ideal pinhole camera ``K_new`` (default K), same size.

        ``interpolation`` is an OpenCV flag (1 = ``cv2.INTER_LINEAR``).
        """
        import cv2

        img = np.asarray(image)
        if img.shape[:2] != (self.height, self.width):
            raise InputError(
                f"image is {img.shape[1]}x{img.shape[0]}, camera is {self.width}x{self.height}"
            )
        Kn = self.K if K_new is None else np.asarray(K_new, dtype=float)
        if self.model == "fisheye":
            m1, m2 = cv2.fisheye.initUndistortRectifyMap(
                self.K, self.dist, np.eye(3), Kn, self.size, cv2.CV_32FC1
            )
        else:
            m1, m2 = cv2.initUndistortRectifyMap(
                self.K, self.dist, np.eye(3), Kn, self.size, cv2.CV_32FC1
            )
        return cv2.remap(img, m1, m2, interpolation)

    # ------------------------------------------------------------------ dict forms

    def to_dict(self) -> dict[str, Any]:
        """ROS camera_info layout with ``kind: camera`` (calibkit's file layout)."""
        from calibkit import __version__

        P = np.hstack([self.K, np.zeros((3, 1))])
        return {
            "kind": "camera",
            "calibkit_version": __version__,
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": self.name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": self.K.reshape(-1).tolist()},
            "distortion_model": _ROS_NAMES[self.model],
            "distortion_coefficients": {
                "rows": 1,
                "cols": int(self.dist.size),
                "data": self.dist.tolist(),
            },
            "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).reshape(-1).tolist()},
            "projection_matrix": {"rows": 3, "cols": 4, "data": P.reshape(-1).tolist()},
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, source: str | None = None) -> CameraModel:
        """Read the ROS / calibkit / OpenCV-style mapping (key spellings of each accepted)."""
        src = source or "camera"
        if not isinstance(d, Mapping):
            raise InputError(
                f"{src}: expected a mapping of camera parameters, got {type(d).__name__}"
            )
        if "fx" in d and "ppx" in d:
            return cls.from_realsense(d, source=src)
        K = _matrix_field(
            d, ("camera_matrix", "cameraMatrix", "K", "intrinsic_matrix"), (3, 3), src
        )
        dist_raw = _find(
            d, ("distortion_coefficients", "dist_coeffs", "distCoeffs", "D", "distortion")
        )
        if dist_raw is None:
            dist = np.zeros(5)
        else:
            dist = _matrix_values(dist_raw, src, "distortion_coefficients").reshape(-1)
        model_raw = d.get("distortion_model")
        if model_raw is None:
            model = "rational" if dist.size in (8, 12, 14) else "plumb_bob"
            if dist.size in (12, 14):
                if np.any(dist[8:] != 0):
                    raise InputError(
                        f"{src}: {dist.size} distortion coefficients (thin-prism / tilted "
                        "models) are not supported; calibkit reads up to 8 (rational)"
                    )
                dist = dist[:8]
        else:
            model = _model_name(str(model_raw), src)
        width = _find(d, ("image_width", "width", "imageWidth"))
        height = _find(d, ("image_height", "height", "imageHeight"))
        if width is None or height is None:
            size = _find(d, ("image_size", "imageSize", "resolution"))
            if size is not None:
                vals = _matrix_values(size, src, "image_size").reshape(-1)
                width, height = int(vals[0]), int(vals[1])
        if width is None or height is None:
            raise InputError(f"{src}: missing image size (image_width / image_height)")
        from calibkit.fields import integer

        width, height = (
            integer(width, "image_width", src, lo=1),
            integer(height, "image_height", src, lo=1),
        )
        name = str(d.get("camera_name", d.get("name", "camera")))
        try:
            return cls(K=K, dist=dist, model=model, width=int(width), height=int(height), name=name)
        except InputError as exc:
            raise InputError(f"{src}: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise InputError(f"{src}: {exc}") from None

    def to_realsense(self) -> dict[str, Any]:
        """Intel RealSense SDK intrinsics dict: ``width height fx fy ppx ppy model coeffs``.

        Raises
        ------
        InputError
            For the rational model (RealSense has no 8-coefficient model) or skew.
        """
        if self.model == "rational":
            raise InputError(
                "RealSense intrinsics have no 8-coefficient rational model; refit with plumb_bob"
            )
        if abs(self.K[0, 1]) > 0:
            raise InputError("RealSense intrinsics cannot represent a skewed camera matrix")
        model = "Kannala Brandt4" if self.model == "fisheye" else "Brown Conrady"
        coeffs = [*list(self.dist), 0.0] if self.model == "fisheye" else list(self.dist)
        return {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "ppx": self.cx,
            "ppy": self.cy,
            "model": model,
            "coeffs": [float(c) for c in coeffs],
        }

    @classmethod
    def from_realsense(cls, d: Mapping[str, Any], *, source: str | None = None) -> CameraModel:
        """Read a RealSense intrinsics dict (``rs2_intrinsics`` fields)."""
        src = source or "realsense intrinsics"
        missing = [k for k in ("width", "height", "fx", "fy", "ppx", "ppy") if k not in d]
        if missing:
            raise InputError(f"{src}: missing RealSense field(s) {', '.join(missing)}")
        from calibkit.fields import integer, number, numbers

        model_raw = str(d.get("model", "Brown Conrady")).strip().lower().replace("_", " ")
        # pyrealsense2 writes its enum as str(rs.distortion.brown_conrady) = "distortion.brown_conrady"
        model_raw = model_raw.removeprefix("distortion.").removeprefix("rs2 distortion ")
        coeffs = numbers(d.get("coeffs", [0.0] * 5), "coeffs", src, n=(4, 5))
        if model_raw in ("brown conrady", "none", "distortion none"):
            model, dist = "plumb_bob", coeffs[:5]
        elif model_raw in ("kannala brandt4", "kannala brandt 4", "ftheta"):
            if model_raw == "ftheta":
                raise InputError(f"{src}: RealSense F-theta model is not supported")
            model, dist = "fisheye", coeffs[:4]
        elif model_raw in ("inverse brown conrady", "modified brown conrady"):
            if np.any(coeffs != 0):
                raise InputError(
                    f"{src}: RealSense model {d.get('model')!r} maps undistorted→distorted "
                    "differently from OpenCV and has non-zero coefficients; it cannot be "
                    "represented exactly as plumb_bob"
                )
            model, dist = "plumb_bob", np.zeros(5)
        else:
            raise InputError(f"{src}: unknown RealSense distortion model {d.get('model')!r}")
        fx, fy, ppx, ppy = (number(d[k], k, src) for k in ("fx", "fy", "ppx", "ppy"))
        K = np.array([[fx, 0.0, ppx], [0.0, fy, ppy], [0.0, 0.0, 1.0]], float)
        w, h = (integer(d[k], k, src, lo=1) for k in ("width", "height"))
        try:
            return cls(K=K, dist=dist, model=model, width=w, height=h)
        except (InputError, TypeError, ValueError) as exc:
            raise InputError(f"{src}: {exc}") from None


# --------------------------------------------------------------------------- dict helpers


def _find(d: Mapping[str, Any], keys: tuple[str, ...]) -> Any:
    for k in keys:
        if k in d:
            return d[k]
    return None


def _matrix_values(v: Any, src: str, what: str) -> np.ndarray:
    if isinstance(v, Mapping):
        if "data" not in v:
            raise InputError(f"{src}: {what} has no 'data' list")
        data = v["data"]
    else:
        data = v
    try:
        a = np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{src}: {what} is not a list of numbers") from None
    if not np.all(np.isfinite(a)):
        raise InputError(f"{src}: {what} contains NaN or infinite values")
    if isinstance(v, Mapping) and "rows" in v and "cols" in v:
        rows, cols = int(v["rows"]), int(v["cols"])
        if a.size != rows * cols:
            raise InputError(f"{src}: {what} says {rows}x{cols} but has {a.size} values")
        a = a.reshape(rows, cols)
    return a


def _matrix_field(
    d: Mapping[str, Any], keys: tuple[str, ...], shape: tuple[int, int], src: str
) -> np.ndarray:
    v = _find(d, keys)
    if v is None:
        raise InputError(f"{src}: missing camera matrix (looked for {', '.join(keys)})")
    a = _matrix_values(v, src, keys[0])
    if a.size != shape[0] * shape[1]:
        raise InputError(f"{src}: {keys[0]} must have {shape[0] * shape[1]} values, got {a.size}")
    return a.reshape(shape)


def camera_checks(camera: CameraModel) -> list[str]:
    """Plausibility checks on a camera model; returns human-readable warnings (empty if fine).

    Looks for: principal point far from the image centre, unusual aspect ratio,
    skew, and a distortion model that folds over inside the image (then the
    inverse is not unique near the corners — typical of an over-fitted k3).
    """
    out: list[str] = []
    w, h = camera.width, camera.height
    dx = abs(camera.cx - (w - 1) / 2) / w
    dy = abs(camera.cy - (h - 1) / 2) / h
    if dx > 0.1 or dy > 0.1:
        out.append(
            f"principal point ({camera.cx:.1f}, {camera.cy:.1f}) px is {100 * max(dx, dy):.0f} % of "
            f"the image size away from the centre ({(w - 1) / 2:.1f}, {(h - 1) / 2:.1f})"
        )
    ratio = camera.fy / camera.fx
    if abs(ratio - 1) > 0.05:
        out.append(f"fy/fx = {ratio:.3f}: pixels far from square; check the image size and K")
    if abs(camera.K[0, 1]) > 1e-9:
        out.append(f"skew K[0,1] = {camera.K[0, 1]:.3g} (modern sensors have none)")
    corners = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]], dtype=float)
    xy = camera._normalized_from_pixels(corners)
    und = camera.undistort_normalized(xy)
    # How far distortion moves the image corners: real lenses (fisheyes aside) stay within
    # a factor of 2 of the pinhole radius; a mistyped coefficient (k1 = 250) goes far beyond.
    r_d = np.linalg.norm(xy, axis=1)
    r_u = np.linalg.norm(und, axis=1)
    ratio = r_u / np.maximum(r_d, 1e-12)
    if (
        camera.model != "fisheye"
        and np.all(np.isfinite(ratio))
        and (ratio.max() > 3 or ratio.min() < 1 / 3)
    ):
        out.append(
            f"the distortion moves the image corners by a factor {ratio.max() if ratio.max() > 3 else ratio.min():.3g} "
            f"of their radius (coefficients {', '.join(f'{v:.4g}' for v in camera.dist)}): far beyond real "
            "lenses; the distortion coefficients are probably mistyped or in another order"
        )
    if camera.model == "fisheye":
        th = camera.fisheye_angles(corners)
        if np.any(~np.isfinite(th)):
            out.append(
                "the fisheye distortion folds over inside the image (no unique ray at the image "
                f"corners; θ_d(θ) stops increasing at {np.degrees(_fisheye_fold_rad(camera)):.1f}° off axis): "
                "the distortion coefficients are probably over-fitted or mistyped"
            )
    elif np.any(~np.isfinite(und)):
        out.append(
            "the distortion model folds over inside the image (no unique inverse at the corners; "
            f"monotonic only up to normalised radius {camera.valid_radius_normalized:.3f}): "
            "the distortion coefficients are probably over-fitted or mistyped"
        )
    return out


def _fisheye_fold_rad(camera: CameraModel) -> float:
    """The off-axis angle (rad) where a fisheye's θ_d(θ) first stops increasing (π when it
    never does below 180°)."""
    k1, k2, k3, k4 = camera.dist[:4]
    a = np.linspace(0.0, np.pi, 3601)
    a2 = a * a
    bad = np.nonzero(1 + a2 * (3 * k1 + a2 * (5 * k2 + a2 * (7 * k3 + a2 * 9 * k4))) <= 0)[0]
    return float(a[bad[0]]) if bad.size else float(np.pi)


def field_of_view_deg(camera: CameraModel) -> tuple[float, float]:
    """Horizontal and vertical field of view in degrees, through the principal point
    (fisheye: the sum of the off-axis angles of the two edges, also beyond 180°)."""
    w, h = camera.width, camera.height
    edges = np.array(
        [[0.0, camera.cy], [w - 1.0, camera.cy], [camera.cx, 0.0], [camera.cx, h - 1.0]]
    )
    if camera.model == "fisheye":
        th = np.degrees(camera.fisheye_angles(edges))
        return float(th[0] + th[1]), float(th[2] + th[3])
    r = camera.rays(edges)
    hfov = np.degrees(np.arccos(np.clip(r[0] @ r[1], -1, 1)))
    vfov = np.degrees(np.arccos(np.clip(r[2] @ r[3], -1, 1)))
    return float(hfov), float(vfov)


def solve_board_pose(
    camera: CameraModel,
    object_points: np.ndarray,
    image_points: np.ndarray,
    *,
    square_marker: bool = False,
) -> np.ndarray:
    """``T_cam_target`` of a planar board from its corners: PnP (IPPE, or IPPE_SQUARE for a
    single square marker) on the undistorted points, refined by Levenberg–Marquardt.

    Raises
    ------
    DegenerateError
        Fewer than 4 corners inside the model's valid field, or PnP failing.
    """
    import cv2

    from calibkit.errors import DegenerateError
    from calibkit.geometry import transform_from_rotvec

    und = camera.undistort_points(image_points)
    ok = np.isfinite(und).all(axis=1)
    if ok.sum() < 4:
        raise DegenerateError("board corners outside the camera model's valid field")
    obj, img = np.asarray(object_points, float)[ok], und[ok]
    flag = cv2.SOLVEPNP_IPPE_SQUARE if square_marker else cv2.SOLVEPNP_IPPE
    good, rv, tv = cv2.solvePnP(obj, img, camera.K, None, flags=flag)
    if not good:
        raise DegenerateError("PnP failed")
    rv, tv = cv2.solvePnPRefineLM(obj, img, camera.K, None, rv, tv)
    return transform_from_rotvec(rv.ravel(), tv.ravel())
