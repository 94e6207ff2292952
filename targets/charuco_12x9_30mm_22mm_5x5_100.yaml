# A calib.io-style ChArUco board for A3 paper: 12 x 9 squares of 30 mm, 22 mm markers, DICT_5X5_100.
kind: target
type: charuco
name: charuco_12x9_30mm_22mm_5x5_100
squares: [12, 9]
square_size_m: 0.030
marker_size_m: 0.022
dictionary: DICT_5X5_100
legacy_pattern: false     # OpenCV >= 4.6 layout (calib.io's current boards)
