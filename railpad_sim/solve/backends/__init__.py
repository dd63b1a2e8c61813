"""Compiled (numba) steppers, each tested equal to :mod:`railpad_sim.solve.bathe`; chosen in one
place, :func:`railpad_sim.solve.stepper.make_stepper`."""
