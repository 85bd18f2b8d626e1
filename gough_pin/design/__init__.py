"""Measurement-pose planning: candidates, information, criteria, convex relaxation,
rounding and DETMAX, certificates, the planner.

Layer rule: imports the core modules, gough_pin.io, kinematics, measurement, viewer
and the package root; never gough_pin.calibration (nor studies, cli)
(tests/test_layers.py).
"""
