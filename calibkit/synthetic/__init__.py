"""Ground-truth generators: every stage of calibkit is tested against data made here.

Every generator takes ``rng: np.random.Generator`` as a required argument and returns
(or writes) the truth next to the data. One module per stage:

* :mod:`~calibkit.synthetic.intrinsics` — boards rendered through a known camera,
  point-level observations.
* :mod:`~calibkit.synthetic.handeye` — stations with known X and Z (poses, corners, or
  rendered images within a robot's reach with joint logs).
* :mod:`~calibkit.synthetic.scenes` — RGB-D frames of occluded fruit with centre truth.
* :mod:`~calibkit.synthetic.vibration` — a vibrating camera with an IMU, its points and
  stream datasets.

Everything public is re-exported here (``from calibkit.synthetic import …``).
"""

from __future__ import annotations

from calibkit.synthetic.handeye import (
    DEFAULT_HANDEYE_TARGET,
    HANDEYE_REGIMES,
    default_handeye_XZ,
    make_handeye_dataset,
    make_handeye_image_dataset,
    synth_handeye_corners,
    synth_handeye_stations,
    synth_image_stations,
)
from calibkit.synthetic.intrinsics import (
    DEFAULT_INTRINSICS_TARGET,
    INTRINSICS_PRESETS,
    BoardRenderer,
    IntrinsicsPreset,
    make_intrinsics_dataset,
    random_board_pose,
    synthetic_observations,
)
from calibkit.synthetic.scenes import (
    OCCLUSION_LEVELS,
    SCENE_CAMERA,
    SCENE_T_EE_CAM,
    make_scene_dataset,
    render_scene_frame,
    scene_camera_pose,
)
from calibkit.synthetic.vibration import (
    STREAM_T_IMU_CAM,
    VIBRATION_LEVELS,
    VibrationModel,
    make_vibration_dataset,
    vibration_model,
    vibration_points,
    vibration_stage_errors,
    vibration_stream,
)

__all__ = [
    "DEFAULT_HANDEYE_TARGET",
    "DEFAULT_INTRINSICS_TARGET",
    "HANDEYE_REGIMES",
    "INTRINSICS_PRESETS",
    "OCCLUSION_LEVELS",
    "SCENE_CAMERA",
    "SCENE_T_EE_CAM",
    "STREAM_T_IMU_CAM",
    "VIBRATION_LEVELS",
    "BoardRenderer",
    "IntrinsicsPreset",
    "VibrationModel",
    "default_handeye_XZ",
    "make_handeye_dataset",
    "make_handeye_image_dataset",
    "make_intrinsics_dataset",
    "make_scene_dataset",
    "make_vibration_dataset",
    "random_board_pose",
    "render_scene_frame",
    "scene_camera_pose",
    "synth_handeye_corners",
    "synth_handeye_stations",
    "synth_image_stations",
    "synthetic_observations",
    "vibration_model",
    "vibration_points",
    "vibration_stage_errors",
    "vibration_stream",
]
