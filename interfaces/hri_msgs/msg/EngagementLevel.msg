# ROS4HRI (REP-155): how engaged a person is with the robot, on
# /humans/persons/<personID>/engagement_status. Field names, types and constants as in
# ros4hri/hri_msgs, so the type hash is the upstream one.
std_msgs/Header header

uint8 UNKNOWN=0
uint8 DISENGAGED=1
uint8 ENGAGING=2
uint8 ENGAGED=3
uint8 DISENGAGING=4

uint8 level
