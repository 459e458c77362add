# One decision of the decision node: what it chose, among what, and why.
uint8 MODE_RANDOM = 0
uint8 MODE_APPROACH_RELATED = 1
uint8 MODE_APPROACH_TARGET = 2
uint8 MODE_LOOK_AROUND = 3
uint8 MODE_EXPLORE_FRONTIER = 4
uint8 MODE_FOLLOW_WALL = 5
uint8 MODE_STOP = 6
uint8 MODE_IDLE = 7

std_msgs/Header header
# Index of this decision in the episode, from 0.
uint32 sequence
uint8 mode
# Strategy that made the decision (semantic, random, traversal, semantic-frontier, oracle).
string strategy
# Class the robot is searching for.
string target
# The chosen short-term goal object; empty with chosen_instance -1 when none.
string chosen_class
int32 chosen_instance
float64 chosen_score
objnav_msgs/Candidate[] candidates
bool has_goal
# Goal pose in the map frame (valid when has_goal).
geometry_msgs/Pose goal
# Short human-readable reason.
string reason
