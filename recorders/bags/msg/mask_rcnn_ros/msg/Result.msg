# The detector output of mask_rcnn_ros (the paper's perception node), one message per image.
std_msgs/Header header
sensor_msgs/RegionOfInterest[] boxes
int32[] class_ids
string[] class_names
float32[] scores
sensor_msgs/Image[] masks
