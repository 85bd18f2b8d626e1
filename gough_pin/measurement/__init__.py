"""What the rig measures: the parameter Jacobian, the noise model and simulated readings,
measuring devices and their forward model, gauge, observability, what a pose set can
identify and how accurately the calibrated machine is then placed, measurement files,
the operator's sheet.
Everything planning (gough_pin.design) and fitting (gough_pin.calibration) share.

Layer rule: imports only the core modules, gough_pin.io, gough_pin.kinematics, the
package root and itself (tests/test_layers.py).
"""
