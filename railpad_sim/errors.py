"""Exception hierarchy of railpad_sim.

Every error a user can cause names the offending field or argument, the value given and what is
allowed, so that a node can log it and carry on and a command line can print it on one line.
"""


class RailpadSimError(Exception):
    """Base class of all errors raised by railpad_sim."""


class ConfigError(RailpadSimError, ValueError):
    """A configuration value is missing, of the wrong type or out of its allowed range."""

    def __init__(self, field: str, value, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: {allowed}")


class ConvergenceError(RailpadSimError):
    """The Newton-Raphson static solve did not converge."""


class LiftOffError(RailpadSimError):
    """A railpad's total force reached zero or below: the rail would lift off the pad.

    The pad law is a bonded polynomial; it has no meaning in tension, so such a state is reported
    rather than solved through.
    """

    def __init__(self, static_load_N: float, pads, forces_N):
        self.static_load_N = static_load_N
        self.pads = list(pads)
        self.forces_N = list(forces_N)
        listing = ", ".join(f"pad {j}: {f:.1f} N" for j, f in zip(self.pads, self.forces_N))
        super().__init__(
            f"static load {static_load_N:g} N lifts the rail off {len(self.pads)} pad(s) "
            f"(total pad force <= 0: {listing}); the pad law is not valid in tension")


class LoadRejected(RailpadSimError, ValueError):
    """A load command was refused; the previous load stays in force."""
