"""The controller.

The paper's law (eqs. 10-25), the sampled-data step, the strategies, the sensor-fault
gate and the packed layouts.
"""
