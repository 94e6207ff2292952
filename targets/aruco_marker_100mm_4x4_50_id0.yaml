# A single ArUco marker as glued on robot flanges and workspace fixtures: 100 mm, DICT_4X4_50, id 0.
kind: target
type: aruco_marker
name: aruco_marker_100mm_4x4_50_id0
marker_size_m: 0.100      # outer black border to outer black border
dictionary: DICT_4X4_50
marker_id: 0
