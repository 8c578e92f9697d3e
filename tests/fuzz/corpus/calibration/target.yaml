%YAML:1.0
inner_corners_cols: 8
inner_corners_rows: 6
square_size: 0.03
reflector_board: [0.12, 0.09, 0.0]
