"""The train and its world.

The vehicle's kinematics (eqs. 1-9), slip (eq. 3), drives, paths, the yards' geometry
and the limits.
"""
