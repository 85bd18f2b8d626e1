"""Studies that combine planning with simulated calibrations: plan comparisons by Monte
Carlo, sizing curves, the Bayesian design's Monte Carlo.

Layer rule: may import everything but the command line (tests/test_layers.py).
"""
