# The OpenCV ChArUco tutorial board (aruco_calibration/images/img_00.jpg ...):
# CharucoBoard(5, 7, squareLength=0.04, markerLength=0.02, DICT_6X6_250).
kind: target
type: charuco
name: charuco_5x7_40mm_20mm_6x6_250
squares: [5, 7]           # columns, rows of squares
square_size_m: 0.040
marker_size_m: 0.020
dictionary: DICT_6X6_250
legacy_pattern: false     # 7 rows (odd): both layouts are identical
