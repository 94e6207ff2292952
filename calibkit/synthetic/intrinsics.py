"""Intrinsics ground truth: boards rendered through a known camera, and point-level
observations with Gaussian noise.

:class:`BoardRenderer` ray-traces a printed target through a known camera (distortion
included) with 2x supersampling, then adds defocus, glare, sensor noise and 8-bit
quantisation; :func:`make_intrinsics_dataset` writes a folder of images with
``truth.yaml``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.camera import CameraModel
from calibkit.errors import InputError
from calibkit.geometry import make_transform, matrix_from_rotvec, transform_points
from calibkit.targets import TargetSpec

#: The default board of ``synth intrinsics`` and the demo: the 9x6 inner-corner
#: checkerboard of 25 mm squares (targets/checkerboard_9x6_25mm.yaml).
DEFAULT_INTRINSICS_TARGET = TargetSpec(
    type="checkerboard", name="checkerboard_9x6_25mm", inner_corners=(9, 6), square_size_m=0.025
)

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


def photo_degrade(img: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, float]]:
    """A render as a camera photographs it, each effect drawn at random: defocus (Gaussian
    σ 0.5–1.8 px), motion blur on a third of the views (a 2–8 px line at a random angle),
    vignetting (cos⁴-like fall-off, 15–45 % darker in the corners), signal-dependent noise
    (shot noise at a full-well of 400–2000 e⁻ per 255 plus read noise σ 0.5–2 grey levels).
    Returns the image (uint8) and what was drawn; the JPEG quality (75–95) is drawn too,
    for the writer."""
    import cv2

    h, w = img.shape[:2]
    f = img.astype(np.float32)
    par: dict[str, float] = {"defocus_sigma_px": float(rng.uniform(0.5, 1.8))}
    f = cv2.GaussianBlur(f, (0, 0), par["defocus_sigma_px"])
    if rng.uniform() < 1 / 3:
        length = float(rng.uniform(2.0, 8.0))
        ang = float(rng.uniform(0, np.pi))
        k = int(np.ceil(length)) | 1
        kern = np.zeros((k, k), np.float32)
        c = k // 2
        t = np.linspace(-length / 2, length / 2, 4 * k)
        kern[np.rint(c + t * np.sin(ang)).astype(int), np.rint(c + t * np.cos(ang)).astype(int)] = (
            1.0
        )
        f = cv2.filter2D(f, -1, kern / kern.sum())
        par["motion_blur_px"] = length
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    par["vignetting"] = float(rng.uniform(0.15, 0.45))
    f = f * (1.0 - par["vignetting"] * r2**2 / 1.0) ** 1.0
    full_well = float(rng.uniform(400.0, 2000.0))
    read = float(rng.uniform(0.5, 2.0))
    electrons = rng.poisson(np.clip(f, 0, None) * full_well / 255.0).astype(np.float32)
    f = electrons * 255.0 / full_well + rng.normal(0.0, read, f.shape).astype(np.float32)
    par.update(
        full_well_e=full_well, read_noise_grey=read, jpeg_quality=float(rng.integers(75, 96))
    )
    return np.clip(np.round(f), 0, 255).astype(np.uint8), par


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
    #: degrade every view as a real photo is (:func:`photo_degrade`) and write JPEG
    photo: bool = False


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

_CAM_FISHEYE = CameraModel(
    K=np.array([[290.0, 0.0, 400.3], [0.0, 289.4, 252.1], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.03, -0.02, 0.004, 6e-4]),
    model="fisheye",
    width=800,
    height=503,
    name="synth_fisheye",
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
    # The same views as a phone or industrial camera delivers them: random defocus and
    # motion blur, vignetting, signal-dependent noise, JPEG (photo_degrade).
    "photo": IntrinsicsPreset(
        camera=_CAM_720, clutter=True, noise_sigma=0.0, blur_sigma_px=0.0, photo=True
    ),
    # An 800x503 Kannala-Brandt fisheye (~160° across), boards held close so that the
    # periphery, where the distortion is strongest, is covered (as in ROS's fisheye set).
    "fisheye": IntrinsicsPreset(
        camera=_CAM_FISHEYE, n_views=24, distance_m=(0.08, 0.3), tilt_deg=(5.0, 40.0)
    ),
}


def make_intrinsics_dataset(
    out_dir: str | Path,
    spec: TargetSpec,
    rng: np.random.Generator,
    *,
    preset: str | IntrinsicsPreset = "clean",
    n_views: int | None = None,
    image_format: str = "png",
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Render a calibration image set through a known camera and write the truth.

    Writes ``images/view_NN.png``, ``truth.yaml`` (``kind: synth_intrinsics``:
    the true camera, every ``T_cam_target`` and per-view conditions),
    ``camera_true.yaml`` and ``target.yaml``. Returns the truth mapping.
    ``provenance`` (default: calibkit's version and the time) goes into every YAML file written.
    """
    import cv2

    from calibkit.camera import save_camera
    from calibkit.io import atomic_path, write_yaml
    from calibkit.io import provenance as made

    prov = dict(provenance) if provenance is not None else made()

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
        params: list[int] = []
        fmt = image_format
        photo: dict[str, float] = {}
        if p.photo:
            img, photo = photo_degrade(img, rng)
            fmt = "jpg"
            params = [cv2.IMWRITE_JPEG_QUALITY, int(photo["jpeg_quality"])]
        with atomic_path(out / "images" / f"{name}.{fmt}") as tmp:
            if not cv2.imwrite(str(tmp), img, params):
                raise InputError(f"could not write {tmp}")
        views.append(
            {
                "name": name,
                "condition": kind,
                "T_cam_target": T.tolist(),
                **({"photo": photo} if photo else {}),
            }
        )
    save_camera(out / "camera_true.yaml", p.camera, extra=prov)
    write_yaml(out / "target.yaml", {**spec.to_dict(), **prov})
    truth = {
        "kind": "synth_intrinsics",
        **prov,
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
