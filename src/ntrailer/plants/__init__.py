"""What the controller drives.

The kinematic plant (RK4 of eqs. 1-4) and the MuJoCo physics plant.
"""
