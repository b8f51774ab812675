"""The simulation layer: scenarios (validated data), the reference (leader, desired points), obstacle shaping,
safety figures, the numpy and compiled engines, run plans, results, sweeps and the motor loops.
"""
