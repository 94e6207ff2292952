"""Cameras: the model (intrinsics, distortion, projection and its inverse) and its files.

* :class:`CameraModel` and the checks on it live in :mod:`calibkit.camera._model`
  (numpy only; OpenCV for image undistortion and PnP, imported when used).
* Camera files — ROS camera_info YAML, OpenCV FileStorage, JSON, RealSense, Kalibr,
  mrcal, ViSP — are one registry in :mod:`calibkit.camera._files`:
  :func:`load_camera`, :func:`load_camera_document`, :func:`save_camera`,
  :func:`detect_camera_format` and :func:`register_camera_format` for a new format;
  stereo pairs (OpenCV ``K1 D1 K2 D2 R T``, Kalibr cam0/cam1) by :func:`load_stereo_pair`
  and :func:`save_stereo_opencv`.

Everything public is re-exported here (``from calibkit.camera import load_camera``).
"""

from __future__ import annotations

from calibkit.camera._files import (
    CAMERA_FORMATS,
    CameraFormat,
    camera_format,
    camera_from_kalibr,
    camera_from_mrcal_text,
    camera_from_visp_xml,
    camera_to_kalibr,
    camera_to_mrcal_text,
    camera_to_visp_xml,
    detect_camera_format,
    is_visp_camera_xml,
    load_camera,
    load_camera_document,
    load_stereo_pair,
    register_camera_format,
    save_camera,
    save_stereo_opencv,
)
from calibkit.camera._model import (
    DISTORTION_MODELS,
    CameraModel,
    camera_checks,
    field_of_view_deg,
    solve_board_pose,
)

__all__ = [
    "CAMERA_FORMATS",
    "DISTORTION_MODELS",
    "CameraFormat",
    "CameraModel",
    "camera_checks",
    "camera_format",
    "camera_from_kalibr",
    "camera_from_mrcal_text",
    "camera_from_visp_xml",
    "camera_to_kalibr",
    "camera_to_mrcal_text",
    "camera_to_visp_xml",
    "detect_camera_format",
    "field_of_view_deg",
    "is_visp_camera_xml",
    "load_camera",
    "load_camera_document",
    "load_stereo_pair",
    "register_camera_format",
    "save_camera",
    "save_stereo_opencv",
    "solve_board_pose",
]
