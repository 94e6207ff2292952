"""Camera and board files shared by the benchmarks (the acceptance sets' properties)."""

from __future__ import annotations

#: The industrial eye-in-hand camera of issue 19 (1928x1208).
CAMERA_1928 = """kind: camera
image_width: 1928
image_height: 1208
camera_name: industrial_1928x1208
camera_matrix: {rows: 3, cols: 3, data: [2250.0, 0.0, 962.0, 0.0, 2249.0, 601.0, 0.0, 0.0, 1.0]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [-0.09, 0.12, 0.0003, -0.0002, -0.03]}
"""

#: An 800x503 Kannala-Brandt fisheye like the ROS fisheye sets'.
CAMERA_FISHEYE = """kind: camera
image_width: 800
image_height: 503
camera_name: fisheye_800x503
camera_matrix: {rows: 3, cols: 3, data: [290.0, 0.0, 400.0, 0.0, 289.0, 252.0, 0.0, 0.0, 1.0]}
distortion_model: equidistant
distortion_coefficients: {rows: 1, cols: 4, data: [0.02, -0.01, 0.004, -0.001]}
"""


def checkerboard_yaml(cols: int, rows: int, square_m: float) -> str:
    """A checkerboard target spec (inner corners, square size in metres)."""
    return (
        f"kind: target\ntype: checkerboard\nname: checkerboard_{cols}x{rows}\n"
        f"inner_corners: [{cols}, {rows}]\nsquare_size_m: {square_m}\n"
    )
