"""Which stepper runs a case: :func:`make_stepper` picks the fastest one that applies.

The integrator is :class:`railpad_sim.solve.bathe.BatheStepper`, the executable specification.
Fenced fast paths behind it, each tested equal to it, tried in this order:

- :mod:`railpad_sim.solve.backends.fast`: the fused linear-harmonic kernel (a linear system of
  half-bandwidth <= 3, diagonal damping, a :class:`~railpad_sim.solve.loads.HarmonicPointLoad`
  without static part);
- :mod:`railpad_sim.solve.backends.fast_wide`: the same fused kernel for one case of any
  half-bandwidth up to 8 and a banded damping (the ballasted track, absorbing ends);
- :mod:`railpad_sim.solve.backends.compiled`: the compiled band stepper (any half-bandwidth, linear
  or with :class:`~railpad_sim.model.pad_dynamics.NonlinearPads`, with or without wheels on Hertz
  springs (:class:`~railpad_sim.solve.wheels.HertzWheels`) or a vehicle above them
  (:class:`~railpad_sim.solve.vehicle_wheels.VehicleWheels`), one case, constant and point loads
  the kernel evaluates, prescribed moving wheel forces);
- :mod:`railpad_sim.solve.backends.fast_band`: the compiled linear-harmonic stepper for m cases at
  once (any half-bandwidth up to 8, banded damping: the ballasted track's batched frequencies).

Nothing else imports the fast paths.
"""
from __future__ import annotations

from railpad_sim.solve.backends import compiled, fast, fast_band, fast_wide, jit
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.system import DynamicSystem


def make_stepper(system: DynamicSystem, dt_s: float, force, **kw) -> BatheStepper:
    """The fastest stepper for this case. Keyword arguments (``u0, v0, t0_s, gamma``, and for
    nonlinear systems ``residual_tolerance_N, relative_tolerance, max_iterations``) go to the
    stepper. When a compiled stepper is unavailable it says so once per process (a
    RuntimeWarning)."""
    if isinstance(force, HarmonicPointLoad) and system.linear:
        for module, fused in ((fast, fast.CompiledBatheStepper),
                              (fast_wide, fast_wide.FusedBandStepper)):
            if module.unsupported_reason(system, force) is None:
                for name in ("residual_tolerance_N", "relative_tolerance", "max_iterations"):
                    kw.pop(name, None)
                return fused(system, dt_s, force, **kw)
    reason = compiled.unsupported_reason(system, force)
    if reason is None:
        return compiled.CompiledBandStepper(system, dt_s, force, **kw)
    if fast_band.unsupported_reason(system, force) is None:
        return fast_band.BandBatheStepper(system, dt_s, force, **kw)
    if not jit.AVAILABLE:
        jit.warn_once(reason)
    return BatheStepper(system, dt_s, force, **kw)
