# The URDF (grasp-urdf; the backend's /robot_description; robot.urdf in every trial's output) is generated
# from arm_file and hand_file: link lengths, the flange offset and CMC height, MCP positions, inclinations,
# joint limits and the links' collision cylinders (radius = the link's thickness t1..t3; the palm's half
# thickness t0). This file holds only what those files do not give, for display and collision shapes:
# ASSUMPTIONS, none of them used by the planner, the drivers or the simulation. Units: SI.
name: mit_manus_dlr_hit_hand_ii
arm_file: arm_mit_manus.yaml
hand_file: hand_dlr_hit_ii.yaml
arm_link_radius: 0.03            # m, the MIT-Manus links drawn (and collided) as cylinders of this radius
thumb_base: [0.0, 0.045, 0.03]   # m, the thumb's first joint in the hand frame H (not published)
arm_joint_velocity: 6.0          # rad/s, the arm joints' URDF velocity limit (their torque limits are arm_file's)
hand_joint_effort: 1.0           # N m, the hand joints' URDF effort limit (the hand's actuators are not published)
hand_joint_velocity: 3.0         # rad/s, the hand joints' URDF velocity limit
