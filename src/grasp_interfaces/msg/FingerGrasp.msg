# Per-finger geometry of a planned cylindrical grasp.
string finger              # finger name: thumb, index, middle, ring or little
float64 mcp                # planned MCP flexion (rad), 0 = straight along z_H, positive = toward the palm
float64 pip                # planned PIP flexion (rad), relative to the proximal link
float64 dip                # commanded DIP flexion (rad); equals pip (the hand's 1:1 coupling)
float64 dip_geometric      # DIP flexion (rad) at which the distal link would be tangent to the object
float64 tip_clearance      # fingertip distance to the object surface minus the distal thickness t3 (m); negative = the tip would penetrate
float64 dist_mcp           # MCP joint axis distance to the object surface (m)
float64 dist_pip           # PIP joint axis distance to the object surface (m)
float64 dist_dip           # DIP joint axis distance to the object surface (m)
bool in_objective          # whether this finger entered the objective's sum
float64[3] link_clearance  # proximal, middle, distal link: distance of the segment from the axis minus r + t_k (m), DIP = PIP; negative = overlap
