"""How the track moves and stands: the dynamic system, loads, the Bathe integrator (the
specification) and its compiled backends, the static Newton, the frequency domain, the one
settling engine, moving wheels and vehicle passes. Imports nothing of ``io``, ROS or the CLI."""
