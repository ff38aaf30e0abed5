"""The engines that run the sampled-data loop.

One vehicle (scalar), lanes of vehicles, batches, the metrics and simulate().
"""
