# The OpenCV sample chessboard (samples/data/left01.jpg ...): 9 x 6 inner corners, 25 mm squares.
kind: target
type: checkerboard
name: checkerboard_9x6_25mm
inner_corners: [9, 6]     # columns, rows of inner corners
square_size_m: 0.025
