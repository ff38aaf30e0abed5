"""Planned docks.

The OCP (CasADi), the receding horizon (mpc), the yard search and their plans.
"""
