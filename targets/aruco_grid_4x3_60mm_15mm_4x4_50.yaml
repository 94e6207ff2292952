# An ArUco grid board: 4 x 3 markers of 60 mm, 15 mm gaps, DICT_4X4_50, ids 0..11.
kind: target
type: aruco_grid
name: aruco_grid_4x3_60mm_15mm_4x4_50
markers: [4, 3]
marker_size_m: 0.060
marker_separation_m: 0.015
dictionary: DICT_4X4_50
first_id: 0
