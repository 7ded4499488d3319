# The board of Dong et al. 2015 (sec. 5.A): 6 x 8 inner corners, 30 mm squares.
# Print at 100 % scale and measure square_mm on the print; the board needs a
# white border of at least one square around the squares.
type: checkerboard
cols: 6
rows: 8
square_mm: 30.0
