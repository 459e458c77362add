# A 2D point in image or plane coordinates.
float64 x
float64 y
