"""The paper's equations, pure: parameters, the ACC law, the merge rules, kinematics (numpy only)."""
