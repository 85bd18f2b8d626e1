"""Showing things: the meshcat viewer and its server, annotations, headless-Chromium
screenshots, matplotlib on a headless machine.

Layer rule: imports only the core modules, gough_pin.io, gough_pin.kinematics and the
package root; design, calibration, studies and the command line may import it
(tests/test_layers.py).
"""
