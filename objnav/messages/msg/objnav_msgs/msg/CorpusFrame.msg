# A frame saved on a turn: the image's stamp and what was detected in it, for the corpus.
std_msgs/Header header
# Stamp of the saved colour image (look it up on /camera/color/image_raw).
builtin_interfaces/Time image_stamp
# Why the frame was saved, e.g. "turn 52 deg in 5.0 s".
string reason
# Cumulative heading change (rad) within the window that triggered the save.
float64 heading_change
# Length of that window (s).
float64 window
# Place type of the room the robot was in, when known (kitchen, office, ...); empty otherwise.
string place_type
vision_msgs/Detection2D[] detections
