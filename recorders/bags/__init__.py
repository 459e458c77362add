"""ROS bags in and out: ``objnav import`` (ROS 1 and ROS 2 bags into an objnav log, through a
topic-mapping profile) and ``objnav export rosbag2`` (a log as a ROS 2 bag directory)."""
