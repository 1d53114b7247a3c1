# Every finger-object contact at one simulation instant.
std_msgs/Header header     # stamp = simulation time; frame_id = world frame
grasp_interfaces/Contact[] contacts  # one entry per touching link
