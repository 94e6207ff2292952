"""RGB-D ground truth: frames of spherical objects (fruit) behind occluders (leaves),
with centre and visible-surface truth, as a scene dataset (:mod:`calibkit.datasets`)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.camera import CameraModel
from calibkit.datasets import Layout
from calibkit.errors import InputError
from calibkit.geometry import invert_transform, make_transform, matrix_from_rotvec, transform_points

# --------------------------------------------------------------------------- RGB-D scenes


#: The 640x480 RGB-D camera (RealSense-class, aligned depth) of the synthetic scenes.
SCENE_CAMERA = CameraModel(
    K=np.array([[615.0, 0.0, 319.5], [0.0, 615.0, 239.5], [0.0, 0.0, 1.0]]),
    dist=np.zeros(5),
    model="plumb_bob",
    width=640,
    height=480,
    name="synth_rgbd",
)

#: Fraction of an object's disc hidden by its occluder, per level (uniform range).
OCCLUSION_LEVELS: dict[str, tuple[float, float]] = {
    "none": (0.0, 0.0),
    "slight": (0.1, 0.25),
    "moderate": (0.3, 0.5),
    "severe": (0.55, 0.7),
}


#: Object shapes of the synthetic scenes: a sphere (fruit), an ellipsoid (elongated
#: fruit: strawberry, jujube), a box (a grasping block).
SHAPES = ("sphere", "ellipsoid", "box")

#: Depth holes as RGB-D sensors make them, per level: random invalid pixels (fraction),
#: the band of invalid pixels along depth discontinuities (px), missing patches per frame
#: (count range, radius px) and the chance that an object is dark or specular (most of
#: its depth missing: share of it, range).
DEPTH_HOLES: dict[str, dict[str, Any]] = {
    "none": {"pixels": 0.0, "edge_px": 0, "patches": (0, 0), "patch_px": (0, 0), "dark": 0.0, "dark_share": (0.0, 0.0)},
    "light": {"pixels": 0.03, "edge_px": 1, "patches": (0, 0), "patch_px": (0, 0), "dark": 0.0, "dark_share": (0.0, 0.0)},
    "realistic": {"pixels": 0.05, "edge_px": 2, "patches": (2, 6), "patch_px": (6, 25), "dark": 0.15, "dark_share": (0.4, 0.8)},
    "severe": {"pixels": 0.08, "edge_px": 3, "patches": (5, 12), "patch_px": (10, 40), "dark": 0.35, "dark_share": (0.6, 0.95)},
}  # fmt: skip


def render_scene_frame(
    camera: CameraModel,
    rng: np.random.Generator,
    *,
    n_objects: int = 4,
    occlusion: str = "moderate",
    radius_m: tuple[float, float] = (0.03, 0.045),
    distance_m: tuple[float, float] = (0.4, 1.0),
    depth_noise: tuple[float, float] = (0.0015, 0.0015),
    hole_fraction: float | None = None,
    depth_holes: str = "light",
    shape: str = "sphere",
    background_m: float = 1.6,
    layout: dict[str, Any] | None = None,
    leaves: str = "disc",
    leaf_rng: np.random.Generator | None = None,
    touching: float = 0.0,
    touch_rng: np.random.Generator | None = None,
) -> dict[str, Any]:
    """One synthetic RGB-D frame of objects (fruit, blocks) partly hidden by occluders (leaves).

    ``shape``: ``sphere`` (radius from ``radius_m``), ``ellipsoid`` (semi-axes R, 0.8–1 R,
    0.6–0.85 R, randomly oriented) or ``box`` (edges 2R, 1.4–2 R, 1–2 R, randomly
    oriented). ``layout`` fixes the scene instead of drawing it: ``centres_cam`` (n, 3)
    m, ``radii`` (n,) m and ``occluders``, one ``(hidden fraction, gap m, angle rad)`` per
    object (a stream of frames of one scene seen from a moving camera), and optionally
    ``bodies``, one ``(R, half_sizes)`` per object (the same objects again, e.g. a repeated
    trial seen by the same camera). The frame's own layout is returned as ``layout``.

    Depth is ray-cast: the objects, fronto-parallel disc occluders 2–8 cm in front of
    their object, a background plane. Depth noise σ(z) = a + b z² (m), and holes of
    ``depth_holes`` level (:data:`DEPTH_HOLES`: random invalid pixels, invalid bands along
    depth discontinuities, missing patches, dark or specular objects that return little
    depth; ``hole_fraction`` overrides the random-pixel share). Boxes are the bounding
    boxes of the *visible* part of each object (what a detector outputs).

    Returns a dict with ``depth_m`` (H, W) float32 (NaN = no depth), ``rgb`` (H, W, 3)
    uint8, ``boxes`` (n, 4) px, ``centres_cam`` and ``surface_cam`` (n, 3) m (the centre,
    and the first surface point on the camera ray through it), ``radii_m`` (the size
    parameter R), ``half_sizes_m`` (n, 3), ``shape``, ``occlusion_fraction``,
    ``valid_fraction`` (the share of each object's visible pixels with depth).
    """
    if occlusion not in OCCLUSION_LEVELS:
        raise InputError(
            f"unknown occlusion level {occlusion!r}; use one of {', '.join(OCCLUSION_LEVELS)}"
        )
    if shape not in SHAPES:
        raise InputError(f"unknown object shape {shape!r}; use one of {', '.join(SHAPES)}")
    if depth_holes not in DEPTH_HOLES:
        raise InputError(
            f"unknown depth-hole level {depth_holes!r}; use one of {', '.join(DEPTH_HOLES)}"
        )
    sc = _RayScene(camera, background_m)
    if layout is not None:
        centres = [np.asarray(c, float) for c in layout["centres_cam"]]
        radii = [float(r) for r in layout["radii"]]
    else:
        centres, radii = sc.place(n_objects, radius_m, distance_m, rng, touching=touching,
                                  touch_rng=touch_rng if touch_rng is not None else rng)  # fmt: skip
    if layout is not None and layout.get("bodies") is not None:
        bodies = [_Body(shape, c, np.asarray(Rb, float), np.asarray(h, float))
                  for c, (Rb, h) in zip(centres, layout["bodies"], strict=True)]  # fmt: skip
    else:
        bodies = [_Body.draw(shape, c, R, rng) for c, R in zip(centres, radii, strict=True)]
    wins = [sc.cast(k, body) for k, body in enumerate(bodies)]
    lo, hi = OCCLUSION_LEVELS[occlusion]
    occluders = []
    for k, c in enumerate(centres):
        if layout is not None:
            target, gap_o, ang = layout["occluders"][k]
        else:
            target, gap_o, ang = (
                rng.uniform(lo, hi),
                rng.uniform(0.02, 0.08),
                rng.uniform(0, 2 * np.pi),
            )
        occluders.append((target, gap_o, ang))
        if target > 0 and leaves == "tilted":
            sc.tilted_leaves(
                k, c, bodies[k].extent, target, leaf_rng if leaf_rng is not None else rng
            )
        elif target > 0:
            sc.cast_occluder(k, c, bodies[k].extent, target, gap_o, ang)
    occ_frac, boxes = sc.visible_boxes(bodies, wins, rng)
    holes = dict(DEPTH_HOLES[depth_holes])
    if hole_fraction is not None:
        holes["pixels"] = hole_fraction
    noisy, rgb = sc.sensor(depth_noise, holes, rng)
    valid = [
        float(np.isfinite(noisy[sc.label == k]).mean()) if np.any(sc.label == k) else 0.0
        for k in range(len(bodies))
    ]
    C = np.array(centres).reshape(-1, 3)
    surface = np.array([b.surface_point() for b in bodies]).reshape(-1, 3)
    return {
        "depth_m": noisy.astype(np.float32),
        "rgb": rgb,
        "boxes": np.array(boxes).reshape(-1, 4),
        "centres_cam": C,
        "surface_cam": surface,
        "radii_m": np.array(radii),
        "half_sizes_m": np.array([b.half for b in bodies]).reshape(-1, 3),
        "shape": shape,
        "occlusion_fraction": np.array(occ_frac),
        "valid_fraction": np.array(valid),
        "occlusion_level": occlusion,
        "layout": {
            "centres_cam": C,
            "radii": list(radii),
            "occluders": occluders,
            "bodies": [(b.R, b.half) for b in bodies],
        },
    }


class _Body:
    """One object: ``shape`` at ``centre`` (camera frame, m) with rotation ``R`` (body →
    camera) and half-sizes ``half`` (m; a sphere's are all its radius)."""

    def __init__(self, shape: str, centre: np.ndarray, R: np.ndarray, half: np.ndarray) -> None:
        self.shape, self.centre, self.R, self.half = shape, centre, R, half

    @classmethod
    def draw(cls, shape: str, c: np.ndarray, radius: float, rng: np.random.Generator) -> _Body:
        if shape == "sphere":  # no random draws: sphere scenes are unchanged
            return cls(shape, c, np.eye(3), np.full(3, radius))
        from calibkit.geometry import matrix_from_quat_xyzw

        q = rng.normal(size=4)
        R = matrix_from_quat_xyzw(q / np.linalg.norm(q))
        if shape == "ellipsoid":
            half = radius * np.array([1.0, rng.uniform(0.8, 1.0), rng.uniform(0.6, 0.85)])
        else:
            half = radius * np.array([1.0, rng.uniform(0.7, 1.0), rng.uniform(0.5, 1.0)])
        return cls(shape, c, R, half)

    @property
    def extent(self) -> float:
        """The radius of a sphere holding the body."""
        return float(np.linalg.norm(self.half) if self.shape == "box" else self.half.max())

    def corners(self) -> np.ndarray:
        """Corners of a box holding the body (camera frame), for its pixel window."""
        return self.centre + self.extent * _RayScene._CUBE

    def hit(self, d: np.ndarray, dd: np.ndarray) -> np.ndarray:
        """Depth (ray parameter: rays have z = 1) of the first hit along rays ``d``
        (..., 3); inf where a ray misses."""
        c = self.centre
        if self.shape == "sphere":
            R = self.half[0]
            dc = d @ c
            disc = dc**2 - dd * (c @ c - R * R)
            return np.where(disc > 0, (dc - np.sqrt(np.maximum(disc, 0))) / dd, np.inf)
        u = (d @ self.R) / self.half  # ray directions in the unit body frame
        o = (-c @ self.R) / self.half  # the camera centre there
        if self.shape == "ellipsoid":
            A = np.sum(u * u, axis=-1)
            B = u @ o
            C = o @ o - 1.0
            disc = B * B - A * C
            return np.where(disc > 0, (-B - np.sqrt(np.maximum(disc, 0))) / A, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-1.0 - o) / u, (1.0 - o) / u
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        return np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)

    def surface_point(self) -> np.ndarray:
        """The first surface point on the camera ray through the centre."""
        d = self.centre / self.centre[2]
        lam = float(self.hit(d[None], np.array([d @ d]))[0])
        return lam * d


def _circle_overlap(r1: float, r2: float, d: float) -> float:
    """Area shared by two discs of radii ``r1``, ``r2`` whose centres are ``d`` apart."""
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return float(np.pi * min(r1, r2) ** 2)
    a1 = r1**2 * np.arccos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a2 = r2**2 * np.arccos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    tri = 0.5 * np.sqrt(max((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2), 0.0))
    return float(a1 + a2 - tri)


def _centre_distance_for_share(R: float, rho: float, share: float) -> float:
    """Centre distance at which a disc of radius ``rho`` hides ``share`` of a disc of radius
    ``R`` (bisection; the overlap falls monotonically with the distance)."""
    lo, hi = max(rho - R, 0.0), R + rho
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if _circle_overlap(R, rho, mid) / (np.pi * R * R) > share:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


class _RayScene:
    """Ray casting of one RGB-D frame: the camera's rays (z = 1, so a hit's ray parameter
    is its depth), the depth buffer and the label of each pixel (-1 background, k sphere
    k, 1000 + k the occluder of sphere k)."""

    _CUBE = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)

    def __init__(self, camera: CameraModel, background_m: float) -> None:
        self.camera = camera
        W, H = camera.size
        self.W, self.H = W, H
        self.d = np.concatenate([camera.normalized_grid, np.ones((H, W, 1))], axis=-1)
        self.dd = np.sum(self.d * self.d, axis=-1)
        self.depth = np.full((H, W), background_m)
        self.label = np.full((H, W), -1, dtype=int)

    def window(self, corners: np.ndarray) -> tuple[slice, slice]:
        """Pixel window holding the projection of a convex body with these 3D corners
        (5 px margin for distortion); the whole image when a corner does not project."""
        H, W = self.H, self.W
        if np.any(corners[:, 2] <= 1e-6):
            return slice(0, H), slice(0, W)
        uv = self.camera.project(corners)
        if not np.all(np.isfinite(uv)):
            return slice(0, H), slice(0, W)
        x0, y0 = np.floor(uv.min(axis=0) - 5).astype(int)
        x1, y1 = np.ceil(uv.max(axis=0) + 6).astype(int)
        return slice(max(y0, 0), min(max(y1, 0), H)), slice(max(x0, 0), min(max(x1, 0), W))

    def place(
        self,
        n: int,
        radius_m: tuple[float, float],
        distance_m: tuple[float, float],
        rng: np.random.Generator,
        *,
        touching: float = 0.0,
        touch_rng: np.random.Generator | None = None,
    ) -> tuple[list[np.ndarray], list[float]]:
        """Up to ``n`` spheres at random pixels and depths whose discs do not overlap; with
        ``touching`` > 0, each further fruit is, with that probability, put against one
        already placed (centres R₁ + R₂ apart, beside it or up to a little behind, so the
        two discs overlap in the image), drawn from ``touch_rng``."""
        centres: list[np.ndarray] = []
        radii: list[float] = []
        placed: list[tuple[np.ndarray, float]] = []
        tries = 0
        while len(centres) < n and tries < 200:
            tries += 1
            if touching > 0 and centres and touch_rng is not None and touch_rng.random() < touching:
                j = int(touch_rng.integers(len(centres)))
                R = touch_rng.uniform(*radius_m)
                u = touch_rng.normal(size=3)
                u[2] = touch_rng.uniform(-0.2, 0.6) * np.linalg.norm(
                    u[:2]
                )  # beside, a little behind
                c = centres[j] + (radii[j] + R) * u / np.linalg.norm(u)
                uv = self.camera.project(c[None])[0]
                if not (
                    np.all(np.isfinite(uv))
                    and 0.08 * self.W < uv[0] < 0.92 * self.W
                    and 0.08 * self.H < uv[1] < 0.92 * self.H
                ):
                    continue
                r_px = self.camera.fx * R / c[2]
                others = [q for k, q in enumerate(placed) if k != j]
                if any(np.linalg.norm(uv - q) < 1.3 * (r_px + rq) for q, rq in others):
                    continue
            else:
                R = rng.uniform(*radius_m)
                z = rng.uniform(*distance_m)
                uv = np.array([rng.uniform(0.12, 0.88) * self.W, rng.uniform(0.12, 0.88) * self.H])
                c = self.camera.unproject(uv[None], z)[0]
                if not np.all(np.isfinite(c)):
                    continue
                r_px = self.camera.fx * R / z
                if any(np.linalg.norm(uv - q) < 1.3 * (r_px + rq) for q, rq in placed):
                    continue
            placed.append((uv, r_px))
            centres.append(c)
            radii.append(R)
        return centres, radii

    def cast(self, k: int, body: _Body) -> tuple[slice, slice]:
        """Draw object ``k`` into the buffers; returns the pixel window it can cover."""
        ws = self.window(body.corners())
        lam = body.hit(self.d[ws], self.dd[ws])
        closer = np.isfinite(lam) & (lam < self.depth[ws])
        self.depth[ws][closer] = lam[closer]
        self.label[ws][closer] = k
        return ws

    def cast_occluder(
        self, k: int, c: np.ndarray, R: float, target: float, gap: float, ang: float
    ) -> None:
        """A fronto-parallel disc of sphere ``k``'s size ``gap`` in front of it, shifted
        sideways so that it hides about ``target`` of it (two equal circles at centre
        distance s·2R overlap ≈ 1 − s·1.27 for small s)."""
        z_o = c[2] - R - gap
        s = np.clip((1 - target) / 1.27, 0.0, 1.0)
        off = 2 * R * s * np.array([np.cos(ang), np.sin(ang), 0.0])
        co = c * (z_o / c[2]) + off * (z_o / c[2])
        Ro = R * (z_o / c[2])
        ws = self.window(co + Ro * np.array([[i, j, 0.0] for i in (-1, 1) for j in (-1, 1)]))
        p = self.d[ws] * z_o
        inside = np.sum((p - co) ** 2, axis=-1) <= Ro**2
        closer = inside & (z_o < self.depth[ws])
        self.depth[ws][closer] = z_o
        self.label[ws][closer] = 1000 + k

    def cast_leaf(
        self,
        k: int,
        co: np.ndarray,
        radius: float,
        normal: np.ndarray,
    ) -> None:
        """A planar disc (a leaf) of ``radius`` at ``co`` with unit ``normal``, drawn where it
        is the nearest surface (label 1000 + ``k``)."""
        u = np.cross(normal, [0.0, 0.0, 1.0])
        u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-9 else np.array([1.0, 0.0, 0.0])
        v = np.cross(normal, u)
        rim = np.array([co + radius * (a * u + b * v) for a in (-1, 1) for b in (-1, 1)])
        ws = self.window(rim)
        d = self.d[ws]
        den = d @ normal
        lam = np.where(
            np.abs(den) > 1e-9, (co @ normal) / np.where(np.abs(den) > 1e-9, den, 1.0), np.inf
        )
        p = d * lam[..., None]
        inside = (lam > 0) & (np.sum((p - co) ** 2, axis=-1) <= radius**2)
        closer = inside & (lam < self.depth[ws])
        self.depth[ws][closer] = lam[closer]
        self.label[ws][closer] = 1000 + k

    def tilted_leaves(
        self, k: int, c: np.ndarray, R: float, target: float, rng: np.random.Generator
    ) -> None:
        """Leaves as independent scene models draw them: one or two planar discs of 1.0–1.4
        R, tilted 0.1–0.3 rad at random, 2–6 cm in front of object ``k``, shifted to hide
        about ``target`` of it; with probability 0.3 a larger leaf 2–6 cm behind it."""

        def tilt() -> np.ndarray:
            t, phi = rng.uniform(0.1, 0.3), rng.uniform(0, 2 * np.pi)
            return np.array([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)])

        n_front = 1 if rng.random() < 0.7 else 2
        for _ in range(n_front):
            size = rng.uniform(1.0, 1.4) * R
            z_o = c[2] - R - rng.uniform(0.02, 0.06)
            share = target if n_front == 1 else target * rng.uniform(0.4, 0.7)
            rho = size * c[2] / z_o  # the leaf's radius seen in the object's plane
            D = _centre_distance_for_share(R, rho, share)
            ang = rng.uniform(0, 2 * np.pi)
            at = c + D * np.array([np.cos(ang), np.sin(ang), 0.0])  # in the object's plane
            self.cast_leaf(k, at * (z_o / c[2]), size, tilt())
        if rng.random() < 0.3:
            z_b = c[2] + R + rng.uniform(0.02, 0.06)
            ang = rng.uniform(0, 2 * np.pi)
            co = c * (z_b / c[2]) + rng.uniform(0.5, 1.5) * R * np.array(
                [np.cos(ang), np.sin(ang), 0.0]
            )
            self.cast_leaf(k, co, rng.uniform(1.5, 2.5) * R, tilt())

    def visible_boxes(
        self, bodies: list[_Body], wins: list[tuple[slice, slice]], rng: np.random.Generator
    ) -> tuple[list[float], list[np.ndarray]]:
        """Measured occlusion of each object (hidden share of its full silhouette) and the
        box of its visible part with a detector's ±2 px jitter (NaN when under 30 px show)."""
        occ_frac, boxes = [], []
        for k, body in enumerate(bodies):
            ws = wins[k]
            full = np.isfinite(body.hit(self.d[ws], self.dd[ws]))
            vis = self.label == k
            occ_frac.append(float(1 - vis.sum() / max(full.sum(), 1)))
            if vis.sum() < 30:
                boxes.append(np.full(4, np.nan))
                continue
            ys, xs = np.nonzero(vis)
            j = rng.uniform(-2, 2, 4)
            boxes.append(
                np.array(
                    [xs.min() + j[0], ys.min() + j[1], xs.max() + 1 + j[2], ys.max() + 1 + j[3]]
                )
            )
        return occ_frac, boxes

    def sensor(
        self, depth_noise: tuple[float, float], holes: Mapping[str, Any], rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """The depth the sensor reports (noise σ(z) = a + b z², the holes of ``holes``: see
        :data:`DEPTH_HOLES`) and the colour image."""
        depth, label = self.depth, self.label
        a, b = depth_noise
        noisy = depth + rng.normal(0, 1, depth.shape) * (a + b * depth**2)
        bad = np.zeros(depth.shape, bool)
        if holes["edge_px"] > 0:
            gy, gx = np.gradient(depth)
            edge = np.hypot(gx, gy) > 0.03
            for _ in range(int(holes["edge_px"])):
                edge = (
                    edge
                    | np.roll(edge, 1, 0)
                    | np.roll(edge, -1, 0)
                    | np.roll(edge, 1, 1)
                    | np.roll(edge, -1, 1)
                )
            bad |= edge
        if holes["pixels"] > 0:
            bad |= rng.random(depth.shape) < holes["pixels"]
        yy, xx = np.mgrid[0 : self.H, 0 : self.W]
        lo, hi = holes["patches"]
        for _ in range(int(rng.integers(lo, hi + 1)) if hi > 0 else 0):
            cu, cv_ = rng.uniform(0, self.W), rng.uniform(0, self.H)
            p_lo, p_hi = holes["patch_px"]
            ru, rv = rng.uniform(p_lo, p_hi, size=2)
            bad |= ((xx - cu) / ru) ** 2 + ((yy - cv_) / rv) ** 2 < 1
        if holes["dark"] > 0:  # dark or specular objects: most of their depth is missing
            for k in np.unique(label[(label >= 0) & (label < 1000)]):
                if rng.random() < holes["dark"]:
                    mask = label == k
                    s_lo, s_hi = holes["dark_share"]
                    bad |= mask & (rng.random(depth.shape) < rng.uniform(s_lo, s_hi))
        noisy[bad] = np.nan
        rgb = np.empty((self.H, self.W, 3), np.uint8)
        base = np.where(label[..., None] == -1, np.array([90, 70, 50]), 0)
        base = np.where(
            (label >= 0)[..., None] & (label < 1000)[..., None], np.array([200, 40, 35]), base
        )
        base = np.where((label >= 1000)[..., None], np.array([40, 150, 50]), base)
        rgb[:] = np.clip(base + rng.normal(0, 6, base.shape), 0, 255).astype(np.uint8)
        return noisy, rgb


#: The camera mount of the eye-in-hand scenes: 60 mm ahead of the flange, 35 mm to the
#: side, rotated 4° about the flange z axis (a typical RGB-D bracket).
SCENE_T_EE_CAM = make_transform(matrix_from_rotvec([0.0, 0.0, np.radians(4.0)]), [0.035, 0.0, 0.06])


def scene_camera_pose(rng: np.random.Generator) -> np.ndarray:
    """``T_base_cam`` of a camera 0.75–0.95 m above a working area around (0.5, 0, 0) m,
    optical axis down (−z of the base) within 12°, random yaw."""
    yaw = rng.uniform(-np.pi, np.pi)
    tilt = rng.normal(size=2)
    tilt *= np.radians(rng.uniform(0, 12)) / np.linalg.norm(tilt)
    R = (
        matrix_from_rotvec([np.pi, 0.0, 0.0])
        @ matrix_from_rotvec([0.0, 0.0, yaw])
        @ matrix_from_rotvec([tilt[0], tilt[1], 0.0])
    )
    t = np.array([0.5 + rng.uniform(-0.1, 0.1), rng.uniform(-0.15, 0.15), rng.uniform(0.75, 0.95)])
    return make_transform(R, t)


def detector_confidence(
    occlusion_fraction: np.ndarray, boxes: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """A detector's confidence per object as YOLO-class detectors behave: high for an
    object in full view, falling with the hidden share and for small boxes, with scatter —
    0.97 − 0.9 occ^1.5 − 0.15 (small boxes), ± 0.06, clipped to [0.05, 0.99]."""
    occ = np.nan_to_num(np.asarray(occlusion_fraction, float), nan=1.0)
    b = np.asarray(boxes, float).reshape(-1, 4)
    area = np.nan_to_num((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), nan=0.0)
    small = np.clip(1.0 - area / 1500.0, 0.0, 1.0)
    c = 0.97 - 0.9 * occ**1.5 - 0.15 * small + rng.normal(0.0, 0.06, occ.shape)
    return np.clip(c, 0.05, 0.99)


def write_rgbd_frame(
    out: Path, name: str, fr: dict[str, Any], depth_scale_m_per_unit: float, size: tuple[int, int]
) -> list[tuple[int, int, np.ndarray]]:
    """Write one rendered frame: ``depth/<name>.png`` (uint16), ``rgb/<name>.png`` and the YOLO
    labels of its visible objects (with a 6th column, the detector confidence, when ``fr``
    has ``confidence``). Returns ``(label index, object index, box)`` per label."""
    import cv2

    from calibkit.io import atomic_path, atomic_write

    W, H = size
    raw = np.where(np.isfinite(fr["depth_m"]), np.round(fr["depth_m"] / depth_scale_m_per_unit), 0)
    with atomic_path(out / Layout.DEPTH / f"{name}.png") as tmp:
        cv2.imwrite(str(tmp), np.clip(raw, 0, 65535).astype(np.uint16))
    with atomic_path(out / Layout.RGB / f"{name}.png") as tmp:
        cv2.imwrite(str(tmp), cv2.cvtColor(fr["rgb"], cv2.COLOR_RGB2BGR))
    visible = [(j, b) for j, b in enumerate(fr["boxes"]) if np.all(np.isfinite(b))]
    conf = fr.get("confidence")
    lines = [
        f"0 {(b[0] + b[2]) / 2 / W:.6f} {(b[1] + b[3]) / 2 / H:.6f} {(b[2] - b[0]) / W:.6f} {(b[3] - b[1]) / H:.6f}"
        + (f" {conf[j]:.4f}" if conf is not None else "")
        for j, b in visible
    ]
    with atomic_write(out / Layout.LABELS / f"{name}.txt") as fh:
        fh.write("\n".join(lines) + ("\n" if lines else ""))
    return [(k, j, b) for k, (j, b) in enumerate(visible)]


def write_boxes_csv(out: Path, rows: list[tuple[str, int, np.ndarray]]) -> None:
    """``boxes.csv``: the true (visible-part) box of every label, pixels."""
    from calibkit.io import atomic_write, csv_text

    with atomic_write(out / Layout.BOXES, newline="") as fh:
        fh.write(
            csv_text(
                ["frame", "box", "class", "x0", "y0", "x1", "y1"],
                [[name, k, 0, *(f"{v:.2f}" for v in b)] for name, k, b in rows],
            )
        )


def transform_entry(T: np.ndarray) -> dict[str, Any]:
    """A transform as the truth files hold it: matrix, translation_m, quaternion_xyzw."""
    from calibkit.geometry import quat_xyzw_from_matrix

    return {
        "matrix": T.tolist(),
        "translation_m": T[:3, 3].tolist(),
        "quaternion_xyzw": quat_xyzw_from_matrix(T[:3, :3]).tolist(),
    }


def write_handeye_truth(
    path: Path, T: np.ndarray, provenance: Mapping[str, Any], *, setup: str = "eye-in-hand"
) -> None:
    """``handeye_truth.yaml``: the true camera of a dataset: ``T_ee_cam`` (eye-in-hand
    mount) or ``T_base_cam`` (eye-to-hand, a fixed camera)."""
    from calibkit.io import write_yaml

    key = "T_ee_cam" if setup == "eye-in-hand" else "T_base_cam"
    write_yaml(
        path, {"kind": "handeye_truth", "setup": setup, key: transform_entry(T), **provenance}
    )


def make_scene_dataset(
    out_dir: str | Path,
    camera: CameraModel,
    rng: np.random.Generator,
    *,
    n_frames: int = 10,
    occlusion: str = "mixed",
    n_objects: int = 4,
    depth_scale_m_per_unit: float = 0.001,
    T_ee_cam: np.ndarray | None = None,
    T_base_cam: np.ndarray | None = None,
    shape: str = "sphere",
    object_size_m: float | None = None,
    depth_holes: str = "light",
    n_trials: int = 1,
    distance_m: tuple[float, float] | None = None,
    leaves: str = "disc",
    touching: float = 0.0,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write RGB-D frames with ground truth (see :func:`render_scene_frame`).

    With ``T_ee_cam`` (eye-in-hand) every frame also gets a robot pose — the camera
    0.75–0.95 m above the base's working area looking down, tilted up to 12° — written to
    ``robot_poses.csv`` (``T_base_ee``, ids = frame names); ``truth.csv`` then also
    holds the centres and surface points in the base frame, and ``handeye_truth.yaml``
    the true ``T_ee_cam``. With ``T_base_cam`` (eye-to-hand) the camera is fixed there
    for every frame; ``handeye_truth.yaml`` holds it and truth.csv the base frame too.

    ``shape`` and ``object_size_m`` (the diameter, or a box's longest edge; ±10 % per
    object; default 60–90 mm) choose the objects, ``depth_holes`` the sensor's holes
    (:data:`DEPTH_HOLES`); ``distance_m`` the camera-to-object range (default 0.4–1.0 m).

    Layout: ``rgb/<frame>.png``, ``depth/<frame>.png`` (uint16, ``depth_scale_m_per_unit``),
    ``labels/<frame>.txt`` (YOLO), ``boxes.csv`` (pixels), ``truth.csv`` (object centre
    and visible-surface point in the camera frame, m; radius; occlusion), ``camera.yaml``.
    ``occlusion="mixed"`` cycles none / slight / moderate / severe over the frames.

    ``n_trials`` > 1 repeats every scene: the same objects, occluders and camera pose,
    rendered again with new sensor noise and depth holes (frames ``frame_NNN_tK``), as a
    repeated-trials experiment measures each target several times. ``truth.csv`` names
    the physical object of every row in ``target`` (``NNN-j``) and its ``trial``.
    """

    from calibkit.camera import save_camera
    from calibkit.io import atomic_write, csv_text
    from calibkit.io import provenance as made

    prov = dict(provenance) if provenance is not None else made()
    out = Path(out_dir)
    for sub in (Layout.RGB, Layout.DEPTH, Layout.LABELS):
        (out / sub).mkdir(parents=True, exist_ok=True)
    if T_ee_cam is not None and T_base_cam is not None:
        raise InputError("a scene is eye-in-hand (T_ee_cam) or eye-to-hand (T_base_cam), not both")
    levels = list(OCCLUSION_LEVELS) if occlusion == "mixed" else [occlusion]
    radius = (
        (0.03, 0.045) if object_size_m is None else (0.45 * object_size_m, 0.55 * object_size_m)
    )
    rows_b, rows_t = [], []
    W, H = camera.size
    robot: list[np.ndarray] = []
    in_base = T_ee_cam is not None or T_base_cam is not None
    # Detector confidences and tilted leaves from their own streams (spawned: the scene's
    # other draws are unchanged).
    conf_rng, leaf_rng, touch_rng = rng.spawn(3)
    names: list[str] = []
    first: dict[str, Any] = {}
    T_scene = np.eye(4)
    for i, t in ((i, t) for i in range(n_frames) for t in range(n_trials)):
        level = levels[i % len(levels)]
        fr = render_scene_frame(
            camera, rng, n_objects=n_objects, occlusion=level, radius_m=radius, shape=shape,
            depth_holes=depth_holes, layout=first["layout"] if t else None,
            distance_m=distance_m or (0.4, 1.0), leaves=leaves, leaf_rng=leaf_rng,
            touching=touching, touch_rng=touch_rng,
        )  # fmt: skip
        if t == 0:
            first = fr
        fr["confidence"] = detector_confidence(fr["occlusion_fraction"], fr["boxes"], conf_rng)
        name = f"frame_{i:03d}" if n_trials == 1 else f"frame_{i:03d}_t{t}"
        names.append(name)
        T_bc = T_base_cam
        if T_ee_cam is not None:
            if t == 0:
                T_scene = scene_camera_pose(rng)
            T_bc = T_scene
            robot.append(T_bc @ invert_transform(T_ee_cam))
        for k, j, b in write_rgbd_frame(out, name, fr, depth_scale_m_per_unit, (W, H)):
            c, s, r, o = (
                fr[key][j]
                for key in ("centres_cam", "surface_cam", "radii_m", "occlusion_fraction")
            )
            rows_b.append((name, k, b))
            row = [name, k, *(f"{v:.6f}" for v in c), *(f"{v:.6f}" for v in s)]
            row += [f"{r:.6f}", f"{o:.4f}", level, shape, f"{fr['valid_fraction'][j]:.4f}"]
            if T_bc is not None:
                row += [f"{v:.6f}" for v in transform_points(T_bc, np.stack([c, s])).ravel()]
            rows_t.append([*row, f"{i:03d}-{j}", t])
    write_boxes_csv(out, rows_b)
    with atomic_write(out / Layout.TRUTH, newline="") as fh:
        header = (
            [
                "frame",
                "box",
                "x_cam_m",
                "y_cam_m",
                "z_cam_m",
                "surface_x_cam_m",
                "surface_y_cam_m",
                "surface_z_cam_m",
                "radius_m",
                "occlusion_fraction",
                "occlusion",
                "shape",
                "valid_depth_fraction",
            ]
            + (
                [
                    "x_base_m",
                    "y_base_m",
                    "z_base_m",
                    "surface_x_base_m",
                    "surface_y_base_m",
                    "surface_z_base_m",
                ]
                if in_base
                else []
            )
            + ["target", "trial"]
        )
        fh.write(csv_text(header, rows_t))
    if T_ee_cam is not None:
        from calibkit.io import PoseTable, write_poses_csv

        write_poses_csv(
            out / Layout.ROBOT_POSES, PoseTable(np.array(robot), tuple(names), "T_base_ee")
        )
        write_handeye_truth(out / Layout.HANDEYE_TRUTH, T_ee_cam, prov)
    elif T_base_cam is not None:
        write_handeye_truth(out / Layout.HANDEYE_TRUTH, T_base_cam, prov, setup="eye-to-hand")
    save_camera(
        out / Layout.CAMERA,
        camera,
        extra={"depth_scale_m_per_unit": depth_scale_m_per_unit, **prov},
    )
    return {"frames": len(names), "objects": len(rows_t)}
