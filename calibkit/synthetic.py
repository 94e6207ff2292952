"""Ground-truth generators: every stage of calibkit is tested against data made here.

Every generator takes ``rng: np.random.Generator`` as a required argument and
returns (or writes) the truth next to the data.

Intrinsics: :class:`BoardRenderer` ray-traces a printed target through a known
camera (distortion included) with 2x supersampling, then adds defocus, glare,
sensor noise and 8-bit quantisation; :func:`make_intrinsics_dataset` writes a
folder of images with ``truth.yaml``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.camera import CameraModel
from calibkit.errors import InputError
from calibkit.geometry import invert_transform, make_transform, matrix_from_rotvec, transform_points
from calibkit.targets import TargetSpec

__all__ = [
    "INTRINSICS_PRESETS",
    "BoardRenderer",
    "IntrinsicsPreset",
    "make_intrinsics_dataset",
    "random_board_pose",
    "synthetic_observations",
]


# --------------------------------------------------------------------------- poses


def random_board_pose(
    spec: TargetSpec,
    camera: CameraModel,
    rng: np.random.Generator,
    *,
    distance_m: tuple[float, float] = (0.4, 1.0),
    tilt_deg: tuple[float, float] = (10.0, 45.0),
    roll_deg: float = 25.0,
    visible_fraction: tuple[float, float] = (1.0, 1.0),
    margin_px: float = 12.0,
    max_tries: int = 2000,
) -> np.ndarray:
    """A random ``T_cam_target`` with the board in front of the camera.

    The board centre is placed on a random pixel at a random distance, tilted
    by an angle in ``tilt_deg`` about a random in-plane axis and rolled by at most
    ``roll_deg`` about the optical axis (keeping checkerboard orientation
    unambiguous). The fraction of board points that project inside the image
    (with ``margin_px``) must lie in ``visible_fraction``.
    """
    pts = spec.object_points()
    w, h = spec.size_m()
    A, b = spec.page_from_board()
    page = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    outline_xy = (page - b) @ np.linalg.inv(A).T
    outline = np.column_stack([outline_xy, np.zeros(4)])
    centre = outline.mean(axis=0)
    R0 = spec.R_cam_target_frontal()
    lo, hi = (0.15, 0.85) if visible_fraction[0] >= 1.0 else (-0.05, 1.05)
    for _ in range(max_tries):
        uv = np.array([rng.uniform(lo, hi) * camera.width, rng.uniform(lo, hi) * camera.height])
        z = rng.uniform(*distance_m)
        p = camera.unproject(uv[None], z)[0]
        if not np.all(np.isfinite(p)):
            continue
        axis = rng.normal(size=2)
        axis = np.array([*axis / np.linalg.norm(axis), 0.0])
        tilt = np.deg2rad(rng.uniform(*tilt_deg))
        roll = np.deg2rad(rng.uniform(-roll_deg, roll_deg))
        R = matrix_from_rotvec(axis * tilt) @ matrix_from_rotvec([0, 0, roll]) @ R0
        T = make_transform(R, p - R @ centre)
        proj = camera.project(transform_points(T, pts))
        inside = (
            np.isfinite(proj).all(axis=1)
            & (proj[:, 0] >= margin_px)
            & (proj[:, 0] <= camera.width - 1 - margin_px)
            & (proj[:, 1] >= margin_px)
            & (proj[:, 1] <= camera.height - 1 - margin_px)
        )
        frac = inside.mean()
        if not (visible_fraction[0] <= frac <= visible_fraction[1]):
            continue
        if visible_fraction[0] >= 1.0:
            out = camera.project(transform_points(T, outline))
            if not np.isfinite(out).all():
                continue
        return T
    raise InputError(
        "could not place the board in view; widen the distance range or use a smaller board"
    )


# --------------------------------------------------------------------------- rendering


class BoardRenderer:
    """Ray-trace a target through a camera. Rays are cached per camera."""

    def __init__(
        self,
        camera: CameraModel,
        spec: TargetSpec,
        *,
        supersample: int = 2,
        texture_m_per_px: float | None = None,
        quiet_zone_m: float | None = None,
    ) -> None:
        self.camera = camera
        self.spec = spec
        self.ss = int(supersample)
        w, h = spec.size_m()
        self.quiet = (
            quiet_zone_m
            if quiet_zone_m is not None
            else 0.5 * (spec.square_size_m or spec.marker_size_m or 0.02)
        )
        self.res = texture_m_per_px or min(w, h) / 1500.0
        self.A, self.b = spec.page_from_board()
        tw = int(np.ceil((w + 2 * self.quiet) / self.res))
        th = int(np.ceil((h + 2 * self.quiet) / self.res))
        tex = np.full((th, tw), 1.0, np.float32)
        for x, y, rw, rh in spec.black_rectangles():
            x0 = (x + self.quiet) / self.res
            y0 = (y + self.quiet) / self.res
            x1, y1 = x0 + rw / self.res, y0 + rh / self.res
            # Exact area coverage along the edges (anti-aliased texture).
            xs, ys = np.arange(tw), np.arange(th)
            cx = np.clip(np.minimum(xs + 1, x1) - np.maximum(xs, x0), 0, 1)
            cy = np.clip(np.minimum(ys + 1, y1) - np.maximum(ys, y0), 0, 1)
            ix = np.nonzero(cx)[0]
            iy = np.nonzero(cy)[0]
            if ix.size and iy.size:
                tex[iy[0] : iy[-1] + 1, ix[0] : ix[-1] + 1] -= (
                    cy[iy][:, None] * cx[ix][None, :]
                ).astype(np.float32)
        self.texture = np.clip(tex, 0.0, 1.0)
        H, W = camera.height * self.ss, camera.width * self.ss
        u = (np.arange(W) + 0.5) / self.ss - 0.5
        v = (np.arange(H) + 0.5) / self.ss - 0.5
        uu, vv = np.meshgrid(u, v)
        xy = camera.undistort_normalized(
            camera._normalized_from_pixels(np.stack([uu, vv], axis=-1))
        )
        self.rays = np.concatenate([xy, np.ones((H, W, 1))], axis=-1).astype(
            np.float64
        )  # (H, W, 3), NaN outside the valid field

    def render(
        self,
        T_cam_target: np.ndarray,
        rng: np.random.Generator,
        *,
        black: float = 35.0,
        white: float = 215.0,
        background: float = 110.0,
        blur_sigma_px: float = 0.0,
        noise_sigma: float = 1.5,
        glare: bool = False,
        clutter: bool = False,
    ) -> np.ndarray:
        """An 8-bit grey image of the target at pose ``T_cam_target``.

        ``clutter`` replaces the flat background by a random scene (smooth shading,
        edges and blobs), which makes detection slower and harder as in real images.
        """
        import cv2

        R, t = T_cam_target[:3, :3], T_cam_target[:3, 3]
        n = R[:, 2]
        denom = self.rays @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (n @ t) / denom
        P = self.rays * lam[..., None] - t
        XY = P @ R[:, :2]  # R^T (P - t), first two coordinates
        valid = np.isfinite(lam) & (lam > 0)
        page = XY @ self.A.T + self.b
        mx = ((page[..., 0] + self.quiet) / self.res - 0.5).astype(np.float32)
        my = ((page[..., 1] + self.quiet) / self.res - 0.5).astype(np.float32)
        mx[~valid] = -1e6
        my[~valid] = -1e6
        refl = cv2.remap(
            self.texture, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0
        )
        if clutter:
            H, W = refl.shape
            bg = cv2.resize(
                rng.uniform(50, 170, (9, 16)).astype(np.float32),
                (W, H),
                interpolation=cv2.INTER_CUBIC,
            )
            for _ in range(int(rng.integers(15, 30))):
                x0, y0 = int(rng.integers(0, W)), int(rng.integers(0, H))
                w_, h_ = int(rng.integers(W // 40, W // 6)), int(rng.integers(H // 40, H // 6))
                val = float(rng.uniform(20, 235))
                if rng.random() < 0.5:
                    cv2.rectangle(bg, (x0, y0), (x0 + w_, y0 + h_), val, -1)
                else:
                    cv2.ellipse(
                        bg,
                        (x0, y0),
                        (w_ // 2, h_ // 2),
                        float(rng.uniform(0, 180)),
                        0,
                        360,
                        val,
                        -1,
                    )
            img = np.where(refl < 0, bg, black + (white - black) * refl).astype(np.float32)
        else:
            img = np.where(refl < 0, background, black + (white - black) * refl).astype(np.float32)
        if self.ss > 1:
            img = cv2.resize(
                img, (self.camera.width, self.camera.height), interpolation=cv2.INTER_AREA
            )
        if glare:
            h, w = img.shape
            cu, cv_ = rng.uniform(0.25, 0.75) * w, rng.uniform(0.25, 0.75) * h
            r = rng.uniform(0.08, 0.15) * w
            yy, xx = np.mgrid[0:h, 0:w]
            img = img + 320.0 * np.exp(-((xx - cu) ** 2 + (yy - cv_) ** 2) / (2 * r * r)).astype(
                np.float32
            )
        if blur_sigma_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), blur_sigma_px)
        img = img + rng.normal(0.0, noise_sigma, img.shape).astype(np.float32)
        return np.clip(np.round(img), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------- datasets


@dataclass(frozen=True)
class IntrinsicsPreset:
    """How a synthetic intrinsics set is made."""

    camera: CameraModel
    n_views: int = 20
    distance_m: tuple[float, float] = (0.35, 0.9)
    tilt_deg: tuple[float, float] = (10.0, 45.0)
    noise_sigma: float = 1.5
    blur_sigma_px: float = 0.6
    n_defocused: int = 0
    defocus_sigma_px: float = 3.5
    n_glare: int = 0
    n_partial: int = 0
    clutter: bool = False


_CAM_720 = CameraModel(
    K=np.array([[910.0, 0.0, 643.2], [0.0, 908.5, 358.9], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.12, 0.09, 4e-4, -3e-4, -0.02]),
    model="plumb_bob",
    width=1280,
    height=720,
    name="synth_720p",
)
_CAM_WIDE = CameraModel(
    K=np.array([[600.0, 0.0, 641.5], [0.0, 599.0, 362.3], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.26, 0.07, 3e-4, 2e-4, -0.007]),
    model="plumb_bob",
    width=1280,
    height=720,
    name="synth_wide",
)

INTRINSICS_PRESETS: dict[str, IntrinsicsPreset] = {
    # A RealSense-class colour camera, good views.
    "clean": IntrinsicsPreset(camera=_CAM_720),
    # Wide-angle lens needing k3; some views defocused, glare on some, boards partly out of frame.
    "hard": IntrinsicsPreset(
        camera=_CAM_WIDE,
        n_views=24,
        distance_m=(0.22, 0.5),
        n_defocused=3,
        n_glare=3,
        n_partial=6,
        clutter=True,
    ),
    # Good views in a cluttered scene (detection cost as in real images).
    "clutter": IntrinsicsPreset(camera=_CAM_720, clutter=True),
}


def make_intrinsics_dataset(
    out_dir: str | Path,
    spec: TargetSpec,
    rng: np.random.Generator,
    *,
    preset: str | IntrinsicsPreset = "clean",
    n_views: int | None = None,
    image_format: str = "png",
) -> dict[str, Any]:
    """Render a calibration image set through a known camera and write the truth.

    Writes ``images/view_NN.png``, ``truth.yaml`` (``kind: synth_intrinsics``:
    the true camera, every ``T_cam_target`` and per-view conditions),
    ``camera_true.yaml`` and ``target.yaml``. Returns the truth mapping.
    """
    import cv2

    from calibkit.camera import save_camera
    from calibkit.io import atomic_path, provenance, write_yaml

    p = INTRINSICS_PRESETS[preset] if isinstance(preset, str) else preset
    if n_views is not None:
        p = dataclasses.replace(p, n_views=n_views)
    out = Path(out_dir)
    (out / "images").mkdir(parents=True, exist_ok=True)
    renderer = BoardRenderer(p.camera, spec)
    n = p.n_views
    kinds = ["defocused"] * p.n_defocused + ["glare"] * p.n_glare + ["partial"] * p.n_partial
    kinds += ["normal"] * max(0, n - len(kinds))
    kinds = kinds[:n]
    rng.shuffle(kinds)
    views = []
    for i, kind in enumerate(kinds):
        vis = (0.4, 0.8) if kind == "partial" else (1.0, 1.0)
        T = random_board_pose(
            spec, p.camera, rng, distance_m=p.distance_m, tilt_deg=p.tilt_deg, visible_fraction=vis
        )
        blur = p.defocus_sigma_px if kind == "defocused" else p.blur_sigma_px
        img = renderer.render(
            T,
            rng,
            blur_sigma_px=blur,
            noise_sigma=p.noise_sigma,
            glare=kind == "glare",
            clutter=p.clutter,
        )
        name = f"view_{i:02d}"
        with atomic_path(out / "images" / f"{name}.{image_format}") as tmp:
            if not cv2.imwrite(str(tmp), img):
                raise InputError(f"could not write {tmp}")
        views.append({"name": name, "condition": kind, "T_cam_target": T.tolist()})
    save_camera(out / "camera_true.yaml", p.camera)
    write_yaml(out / "target.yaml", spec.to_dict())
    truth = {
        "kind": "synth_intrinsics",
        **provenance(),
        "camera": p.camera.to_dict(),
        "target": spec.to_dict(),
        "noise_sigma_gray": p.noise_sigma,
        "views": views,
    }
    write_yaml(out / "truth.yaml", truth)
    return truth


def synthetic_observations(
    camera: CameraModel,
    spec: TargetSpec,
    n_views: int,
    rng: np.random.Generator,
    *,
    noise_px: float = 0.2,
    tilt_deg: tuple[float, float] = (10.0, 45.0),
    distance_m: tuple[float, float] = (0.35, 0.9),
) -> tuple[list[Any], list[np.ndarray]]:
    """Point-level observations (no images): true projections plus Gaussian pixel noise.

    Returns the :class:`~calibkit.detect.ViewObservation` list and the true
    ``T_cam_target`` of each view. Fast enough for statistical tests over many sets.
    """
    from calibkit.detect import ViewObservation

    ids = spec.point_ids()
    P = spec.object_points()
    obs, poses = [], []
    for i in range(n_views):
        T = random_board_pose(spec, camera, rng, tilt_deg=tilt_deg, distance_m=distance_m)
        uv = camera.project(transform_points(T, P)) + rng.normal(0, noise_px, (len(P), 2))
        obs.append(
            ViewObservation(
                name=f"view_{i:02d}",
                ids=ids.copy(),
                image_points=uv,
                object_points=P.copy(),
                image_size=camera.size,
                method="synthetic",
            )
        )
        poses.append(T)
    return obs, poses


# --------------------------------------------------------------------------- hand-eye


#: Noise regimes of ``calibkit synth handeye`` (1σ per axis: rotation deg, translation mm).
HANDEYE_REGIMES: dict[str, dict[str, tuple[float, float]]] = {
    # A precise arm; the board pose from the image is the noisy part.
    "camera-noise": {"robot": (0.005, 0.05), "camera": (0.15, 0.8)},
    # A compliant or poorly calibrated arm; the board pose is good.
    "robot-noise": {"robot": (0.1, 1.0), "camera": (0.02, 0.1)},
}


def _perturb(
    T: np.ndarray, rng: np.random.Generator, rot_deg: float, trans_mm: float
) -> np.ndarray:
    """Right-multiply by a random small motion: rotation ~ N(0, rot_deg²) per axis, translation ~ N(0, trans_mm²)."""
    d = make_transform(
        matrix_from_rotvec(np.radians(rot_deg) * rng.normal(size=3)),
        1e-3 * trans_mm * rng.normal(size=3),
    )
    return T @ d


def synth_handeye_stations(
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    *,
    robot_noise: tuple[float, float] = (0.0, 0.0),
    camera_noise: tuple[float, float] = (0.0, 0.0),
    X: np.ndarray | None = None,
    Z: np.ndarray | None = None,
    distance_m: tuple[float, float] = (0.35, 0.7),
    tilt_deg: tuple[float, float] = (5.0, 40.0),
) -> tuple[list[Any], dict[str, Any]]:
    """Stations with known X and Z and chosen noise (1σ per axis: (deg, mm)).

    eye-in-hand: the board lies on the table (``Z = T_base_target``), the camera on the
    flange looks at it from random viewpoints. eye-to-hand: the camera is fixed
    (``X = T_base_cam``), the board on the flange is shown to it in random poses.
    Robot noise perturbs ``T_base_ee``, camera noise ``T_cam_target``.
    """
    from calibkit.handeye import Station

    if setup == "eye-in-hand":
        X = (
            X
            if X is not None
            else make_transform(
                matrix_from_rotvec([0.02, -0.03, np.pi / 2]), [0.045, -0.032, 0.061]
            )
        )
        Z = (
            Z
            if Z is not None
            else make_transform(matrix_from_rotvec([np.pi, 0.0, 0.3]), [0.55, 0.05, 0.02])
        )
    else:
        X = (
            X
            if X is not None
            else make_transform(matrix_from_rotvec([-1.1, -1.1, 1.3]), [0.95, -0.05, 0.48])
        )
        Z = (
            Z
            if Z is not None
            else make_transform(matrix_from_rotvec([0.1, -0.05, 0.4]), [0.01, -0.02, 0.06])
        )
    stations, truth_poses = [], []
    for k in range(n_stations):
        axis = rng.normal(size=2)
        axis = np.array([*axis / np.linalg.norm(axis), 0.0])
        R = matrix_from_rotvec(axis * np.radians(rng.uniform(*tilt_deg))) @ matrix_from_rotvec(
            [0, 0, rng.uniform(-np.pi, np.pi)]
        )
        t = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06), rng.uniform(*distance_m)])
        T_cam_target = make_transform(R, t)
        if setup == "eye-in-hand":
            T_base_ee = Z @ np.linalg.inv(T_cam_target) @ np.linalg.inv(X)
        else:
            T_base_ee = X @ T_cam_target @ np.linalg.inv(Z)
        truth_poses.append((T_base_ee, T_cam_target))
        stations.append(
            Station(
                id=f"st{k:02d}",
                T_base_ee=_perturb(T_base_ee, rng, *robot_noise),
                T_cam_target=_perturb(T_cam_target, rng, *camera_noise),
            )
        )
    truth = {
        "setup": setup,
        "X": X,
        "Z": Z,
        "robot_noise_deg_mm": robot_noise,
        "camera_noise_deg_mm": camera_noise,
        "true_poses": truth_poses,
    }
    return stations, truth


def synth_handeye_corners(
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    camera: CameraModel,
    spec: TargetSpec,
    *,
    robot_noise: tuple[float, float] = (0.0, 0.0),
    pixel_noise: float = 0.0,
) -> tuple[list[Any], dict[str, Any], dict[str, Any]]:
    """Image-level hand-eye data: true board poses projected through ``camera`` with
    Gaussian corner noise (px); board poses for the pose-based solvers come from PnP on
    those noisy corners, as they would from images. Returns (stations, corners, truth)."""
    from calibkit.camera import solve_board_pose
    from calibkit.handeye import BoardCorners, Station

    st, truth = synth_handeye_stations(setup, n_stations, rng, robot_noise=robot_noise)
    P = spec.object_points()
    # Re-centre the board so that its centre is where synth_handeye_stations put the target origin.
    centre = P.mean(axis=0)
    P = P - centre
    stations, corners = [], {}
    for s, (_, T_ct) in zip(st, truth["true_poses"], strict=True):
        uv = camera.project(transform_points(T_ct, P))
        uv = uv + rng.normal(0.0, pixel_noise, uv.shape)
        stations.append(Station(s.id, s.T_base_ee, solve_board_pose(camera, P, uv)))
        corners[s.id] = BoardCorners(object_points=P, image_points=uv)
    return stations, corners, truth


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


def render_scene_frame(
    camera: CameraModel,
    rng: np.random.Generator,
    *,
    n_objects: int = 4,
    occlusion: str = "moderate",
    radius_m: tuple[float, float] = (0.03, 0.045),
    distance_m: tuple[float, float] = (0.4, 1.0),
    depth_noise: tuple[float, float] = (0.0015, 0.0015),
    hole_fraction: float = 0.03,
    background_m: float = 1.6,
) -> dict[str, Any]:
    """One synthetic RGB-D frame of spherical objects (fruit) partly hidden by occluders (leaves).

    Depth is ray-cast: spheres, fronto-parallel disc occluders 2–8 cm in front of their
    object, a background plane. Depth noise σ(z) = a + b z² (m), random holes and
    invalid pixels along depth discontinuities, as RGB-D cameras produce. Boxes are the
    bounding boxes of the *visible* part of each object (what a detector outputs).

    Returns a dict with ``depth_m`` (H, W) float32 (NaN = no depth), ``rgb`` (H, W, 3)
    uint8, ``boxes`` (n, 4) px, ``centres_cam`` and ``surface_cam`` (n, 3) m,
    ``radii_m``, ``occlusion_fraction``.
    """
    if occlusion not in OCCLUSION_LEVELS:
        raise InputError(
            f"unknown occlusion level {occlusion!r}; use one of {', '.join(OCCLUSION_LEVELS)}"
        )
    W, H = camera.size
    uu, vv = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    xy = camera.undistort_normalized(camera._normalized_from_pixels(np.stack([uu, vv], axis=-1)))
    d = np.concatenate([xy, np.ones((H, W, 1))], axis=-1)  # rays with z = 1: hit depth = λ
    dd = np.sum(d * d, axis=-1)
    depth = np.full((H, W), background_m)
    label = np.full((H, W), -1, dtype=int)  # -1 background, k sphere k, 1000+k occluder of k
    centres: list[np.ndarray] = []
    radii: list[float] = []
    placed: list[tuple[np.ndarray, float]] = []
    tries = 0
    while len(centres) < n_objects and tries < 200:
        tries += 1
        R = rng.uniform(*radius_m)
        z = rng.uniform(*distance_m)
        uv = np.array([rng.uniform(0.12, 0.88) * W, rng.uniform(0.12, 0.88) * H])
        c = camera.unproject(uv[None], z)[0]
        if not np.all(np.isfinite(c)):
            continue
        r_px = camera.fx * R / z
        if any(np.linalg.norm(uv - q) < 1.3 * (r_px + rq) for q, rq in placed):
            continue
        placed.append((uv, r_px))
        centres.append(c)
        radii.append(R)
    for k, (c, R) in enumerate(zip(centres, radii, strict=True)):
        dc = d @ c
        disc = dc**2 - dd * (c @ c - R * R)
        hit = disc > 0
        lam = np.where(hit, (dc - np.sqrt(np.maximum(disc, 0))) / dd, np.inf)
        closer = hit & (lam < depth)
        depth[closer] = lam[closer]
        label[closer] = k
    occl = []
    lo, hi = OCCLUSION_LEVELS[occlusion]
    for k, (c, R) in enumerate(zip(centres, radii, strict=True)):
        target = rng.uniform(lo, hi)
        if target <= 0:
            occl.append(0.0)
            continue
        # A disc of the object's size, shifted sideways so that it hides about `target` of it
        # (two equal circles at centre distance s·2R overlap ≈ 1 − s·1.27 for small s).
        z_o = c[2] - R - rng.uniform(0.02, 0.08)
        ang = rng.uniform(0, 2 * np.pi)
        s = np.clip((1 - target) / 1.27, 0.0, 1.0)
        off = 2 * R * s * np.array([np.cos(ang), np.sin(ang), 0.0])
        co = c * (z_o / c[2]) + off * (z_o / c[2])
        Ro = R * (z_o / c[2])
        p = d * z_o
        inside = np.sum((p - co) ** 2, axis=-1) <= Ro**2
        closer = inside & (z_o < depth)
        depth[closer] = z_o
        label[closer] = 1000 + k
        occl.append(target)
    # Measured occlusion fraction: hidden pixels of each sphere's full disc.
    occ_frac = []
    boxes = []
    for k, (c, R) in enumerate(zip(centres, radii, strict=True)):
        dc = d @ c
        full = dc**2 - dd * (c @ c - R * R) > 0
        vis = label == k
        occ_frac.append(float(1 - vis.sum() / max(full.sum(), 1)))
        if vis.sum() < 30:
            boxes.append(np.full(4, np.nan))
            continue
        ys, xs = np.nonzero(vis)
        j = rng.uniform(-2, 2, 4)
        boxes.append(
            np.array([xs.min() + j[0], ys.min() + j[1], xs.max() + 1 + j[2], ys.max() + 1 + j[3]])
        )
    # Sensor model: noise growing with distance, holes, invalid discontinuities.
    a, b = depth_noise
    noisy = depth + rng.normal(0, 1, depth.shape) * (a + b * depth**2)
    gy, gx = np.gradient(depth)
    edge = np.hypot(gx, gy) > 0.03
    edge = (
        edge
        | np.roll(edge, 1, 0)
        | np.roll(edge, -1, 0)
        | np.roll(edge, 1, 1)
        | np.roll(edge, -1, 1)
    )
    holes = rng.random(depth.shape) < hole_fraction
    noisy[edge | holes] = np.nan
    rgb = np.empty((H, W, 3), np.uint8)
    base = np.where(label[..., None] == -1, np.array([90, 70, 50]), 0)
    base = np.where(
        (label >= 0)[..., None] & (label < 1000)[..., None], np.array([200, 40, 35]), base
    )
    base = np.where((label >= 1000)[..., None], np.array([40, 150, 50]), base)
    rgb[:] = np.clip(base + rng.normal(0, 6, base.shape), 0, 255).astype(np.uint8)
    C = np.array(centres).reshape(-1, 3)
    Rr = np.array(radii)
    surface = C - Rr[:, None] * C / np.linalg.norm(C, axis=1, keepdims=True)
    return {
        "depth_m": noisy.astype(np.float32),
        "rgb": rgb,
        "boxes": np.array(boxes).reshape(-1, 4),
        "centres_cam": C,
        "surface_cam": surface,
        "radii_m": Rr,
        "occlusion_fraction": np.array(occ_frac),
        "occlusion_level": occlusion,
    }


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
) -> dict[str, Any]:
    """Write RGB-D frames with ground truth (see :func:`render_scene_frame`).

    With ``T_ee_cam`` (eye-in-hand) every frame also gets a robot pose — the camera
    0.75–0.95 m above the base's working area looking down, tilted up to 12° — written to
    ``robot_poses.csv`` (``T_base_ee``, ids = frame names); ``truth.csv`` then also
    holds the centres and surface points in the base frame, and ``handeye_truth.yaml``
    the true ``T_ee_cam``.

    Layout: ``rgb/<frame>.png``, ``depth/<frame>.png`` (uint16, ``depth_scale_m_per_unit``),
    ``labels/<frame>.txt`` (YOLO), ``boxes.csv`` (pixels), ``truth.csv`` (object centre
    and visible-surface point in the camera frame, m; radius; occlusion), ``camera.yaml``.
    ``occlusion="mixed"`` cycles none / slight / moderate / severe over the frames.
    """
    import csv

    import cv2

    from calibkit.camera import save_camera
    from calibkit.io import atomic_path, atomic_write

    out = Path(out_dir)
    for sub in ("rgb", "depth", "labels"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    levels = list(OCCLUSION_LEVELS) if occlusion == "mixed" else [occlusion]
    rows_b, rows_t = [], []
    W, H = camera.size
    robot: list[np.ndarray] = []
    for i in range(n_frames):
        level = levels[i % len(levels)]
        fr = render_scene_frame(camera, rng, n_objects=n_objects, occlusion=level)
        name = f"frame_{i:03d}"
        T_base_cam = None
        if T_ee_cam is not None:
            T_base_cam = scene_camera_pose(rng)
            robot.append(T_base_cam @ invert_transform(T_ee_cam))
        raw = np.where(
            np.isfinite(fr["depth_m"]), np.round(fr["depth_m"] / depth_scale_m_per_unit), 0
        )
        with atomic_path(out / "depth" / f"{name}.png") as tmp:
            cv2.imwrite(str(tmp), np.clip(raw, 0, 65535).astype(np.uint16))
        with atomic_path(out / "rgb" / f"{name}.png") as tmp:
            cv2.imwrite(str(tmp), cv2.cvtColor(fr["rgb"], cv2.COLOR_RGB2BGR))
        lines = []
        k = 0
        for b, c, s, r, o in zip(
            fr["boxes"],
            fr["centres_cam"],
            fr["surface_cam"],
            fr["radii_m"],
            fr["occlusion_fraction"],
            strict=True,
        ):
            if not np.all(np.isfinite(b)):
                continue
            lines.append(
                f"0 {(b[0] + b[2]) / 2 / W:.6f} {(b[1] + b[3]) / 2 / H:.6f} {(b[2] - b[0]) / W:.6f} {(b[3] - b[1]) / H:.6f}"
            )
            rows_b.append([name, k, 0, *(f"{v:.2f}" for v in b)])
            row = [name, k, *(f"{v:.6f}" for v in c), *(f"{v:.6f}" for v in s)]
            row += [f"{r:.6f}", f"{o:.4f}", level]
            if T_base_cam is not None:
                row += [f"{v:.6f}" for v in transform_points(T_base_cam, np.stack([c, s])).ravel()]
            rows_t.append(row)
            k += 1
        with atomic_write(out / "labels" / f"{name}.txt") as fh:
            fh.write("\n".join(lines) + ("\n" if lines else ""))
    with atomic_write(out / "boxes.csv", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frame", "box", "class", "x0", "y0", "x1", "y1"])
        w.writerows(rows_b)
    with atomic_write(out / "truth.csv", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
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
                if T_ee_cam is not None
                else []
            )
        )
        w.writerows(rows_t)
    if T_ee_cam is not None:
        from calibkit.geometry import quat_xyzw_from_matrix
        from calibkit.io import PoseTable, write_poses_csv, write_yaml

        ids = tuple(f"frame_{i:03d}" for i in range(n_frames))
        write_poses_csv(out / "robot_poses.csv", PoseTable(np.array(robot), ids, "T_base_ee"))
        write_yaml(
            out / "handeye_truth.yaml",
            {
                "kind": "handeye_truth",
                "setup": "eye-in-hand",
                "T_ee_cam": {
                    "matrix": T_ee_cam.tolist(),
                    "translation_m": T_ee_cam[:3, 3].tolist(),
                    "quaternion_xyzw": quat_xyzw_from_matrix(T_ee_cam[:3, :3]).tolist(),
                },
            },
        )
    save_camera(
        out / "camera.yaml", camera, extra={"depth_scale_m_per_unit": depth_scale_m_per_unit}
    )
    return {"frames": n_frames, "objects": len(rows_t)}
