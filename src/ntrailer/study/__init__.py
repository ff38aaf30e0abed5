"""Studies of many runs.

Sweeps, checkpoints, the reproduction of the paper's figures and budgets.
"""
