# One object the decision node weighed, with the parts of its score.
string class_name
# Instance identifier of the object in the robot's object memory; -1 when unknown.
int32 instance_id
# Semantic relatedness of class_name to the search target (model row value, 0..1).
float64 relatedness
# Distance from the robot to the object (m); negative when unknown.
float64 distance
# Final score used for the choice (relatedness discounted by distance and visits).
float64 score
# Object position in the map frame.
geometry_msgs/Point position
bool visited
