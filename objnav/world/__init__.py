"""The world the robot searches, as the brain's ground truth and the simulator share it: the
scene file (rooms, walls, furniture, objects), its rectangles and the free space a robot of a
given radius has in it."""
