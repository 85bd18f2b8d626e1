"""File formats and atomic writes: YAML and XML input, CSV tables with units, pose
tables, plan files.

Layer rule: imports only the core modules (gough_pin.errors, pose, progress, units,
resources) and itself; everything else may import it (tests/test_layers.py).
"""
