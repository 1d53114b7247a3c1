"""Human-inspired cylindrical grasp planner (Cordella et al.): optimization library, node and grasp-plan CLI."""
