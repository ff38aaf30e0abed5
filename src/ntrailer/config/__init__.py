"""A run's description.

The key table and RunConfig (run), the kinds of value, presets and shipped yards.
"""
