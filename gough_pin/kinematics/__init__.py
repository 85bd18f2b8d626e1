"""The platform's model and kinematics: the 42-parameter geometry, URDF, the Pinocchio
model with its closures (inverse and forward kinematics, Jacobians), feasibility, the
workspace and its sampler, model import.

Layer rule: imports only the core modules (gough_pin.errors, pose, progress, units,
resources), gough_pin.io and itself (tests/test_layers.py).
"""
