"""Quadrotor vehicles, one sub-package per control problem, each its own plugin:

* :mod:`fuzzyflight.quadrotor.position` — seed 000: position control of the Bouabdallah 6-DOF
  model (SMC / FLC / AFLC / AFFLC); entry point ``quadrotor-position``.

Importing this package imports nothing and registers nothing.
"""
