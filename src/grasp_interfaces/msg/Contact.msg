# One finger link (or the palm) touching the object: reported by the simulation backend, or planned (PlanGrasp).
string finger              # finger name: index, middle, ring, little (or thumb)
string link                # proximal, middle or distal
string joint               # the joint whose motion into the object is blocked, e.g. index_pip
geometry_msgs/Point point  # contact point on the object surface, in the header's frame (world, m)
float64 normal_force       # estimated normal force (N), >= 0
float64 penetration        # link-surface penetration at the contact (m), >= 0; ideally ~0
geometry_msgs/Vector3 normal  # unit surface normal at the point, out of the object; zero = not given
