# ROS4HRI (REP-155): the ids of the faces, bodies, voices or persons a node tracks now, e.g. on
# /humans/bodies/tracked. Field names and types as in ros4hri/hri_msgs, so the type hash is
# the upstream one.
std_msgs/Header header
string[] ids
