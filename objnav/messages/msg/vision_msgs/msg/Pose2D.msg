# A 2D pose: position and orientation theta (radians).
vision_msgs/Point2D position
float64 theta
