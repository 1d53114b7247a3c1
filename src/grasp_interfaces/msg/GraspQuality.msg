# Ferrari-Canny quality of a set of point contacts on the object (GraspIt!'s L1 definition; grasp_planner.quality).
float64 mu                 # Coulomb friction coefficient; cones linearized with 8 edges, the first along the object's axis
float64 torque_scale       # m: torques about the object's centre are divided by it (the largest centre-to-surface distance within the height, or r when the height is unknown)
float64 epsilon            # radius of the largest origin-centred ball inside the convex hull of the edge wrenches (unit normal force per contact); 0 without force closure
float64 volume             # volume of that hull
bool force_closure         # the origin lies strictly inside the hull
