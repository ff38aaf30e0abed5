"""Results and files.

The JSON/NPZ result, outputs, ROS 2 bags, Foxglove MCAP and the replay of logs.
"""
