# OpenCV's sample board (9 x 6 inner corners), here with 25 mm squares.
type: checkerboard
cols: 9
rows: 6
square_mm: 25.0
