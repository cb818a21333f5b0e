"""Kinematics: robot files, the MDH chain, closed-form and numeric IK, joint ranges, URDF."""
