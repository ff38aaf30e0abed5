"""Pictures.

Run figures, animations, yard drawings and the paper's figures.
"""
