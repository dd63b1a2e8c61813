"""railpad_sim: vertical dynamics of a railway track on nonlinear railpads.

The core (everything outside :mod:`railpad_sim.ros`) depends on numpy, scipy and PyYAML only.
"""
__version__ = "0.1.0"
