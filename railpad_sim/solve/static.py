"""Nonlinear static solution for the pad preloads (paper section 3.4.1, Eq. 11-12).

Solves ``K_B u + B^T f_pad(B u) = P0 e_load`` by Newton-Raphson with the consistent tangent
``K_B + B^T diag(k_t) B`` (``B u`` the pad compressions: rail minus sleeper, or rail on the
slab; ``K_B`` the rail beam, the ballast springs and the absorbing ends' static stiffness), which
is symmetric positive definite for a strictly increasing pad law, so each iteration is one banded
Cholesky solve.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from railpad_sim.errors import ConvergenceError, LiftOffError
from railpad_sim.model.banded import matvec
from railpad_sim.model.params import ParamGroup, param
from railpad_sim.model.track import TrackModel
from railpad_sim.solve.system import add_pair_tangent, local, scatter


@dataclasses.dataclass(frozen=True)
class NewtonSettings(ParamGroup):
    """Convergence criteria of the static Newton-Raphson iteration."""

    section = "static_solver"

    max_iterations: int = param(50, "iteration limit (-)", low=1, high=10000)
    residual_tolerance_N: float = param(1e-6, "largest allowed out-of-balance force (N); "
                                        "never below the rounding of K u (fine meshes)",
                                        low=0.0, low_open=True, high=1e3)
    increment_tolerance_m: float = param(1e-13, "largest allowed last displacement increment "
                                         "(m), unless taken from a residual at rounding",
                                         low=0.0, low_open=True, high=1e-3)


@dataclasses.dataclass(frozen=True)
class StaticState:
    """Static equilibrium under a wheel load over the middle pad.

    ``u_m`` are the free-dof displacements (m, rad) measured from the clip-preload equilibrium;
    ``preload_N`` the total force in every pad (clip preload plus reaction); ``stiffness_N_per_m``
    the tangent stiffness k_t of every pad at its preload (static, without gamma).
    """

    static_load_N: float
    u_m: np.ndarray
    pad_compression_m: np.ndarray
    preload_N: np.ndarray
    stiffness_N_per_m: np.ndarray
    iterations: int
    residual_N: float


def solve_static(model: TrackModel, static_load_N: float,
                 settings: NewtonSettings = NewtonSettings(), *,
                 load_vector: np.ndarray | None = None) -> StaticState:
    """Newton-Raphson for the static state under ``static_load_N`` (N, downwards positive) at
    the load dof, or, if given, under ``load_vector`` (N, N m, on the free dofs; then
    ``static_load_N`` is only its label, e.g. the wheels' total load): the load anywhere on the
    rail, e.g. wheels between nodes spread with the Hermite shape functions
    (:func:`railpad_sim.solve.moving.point_load_vector`).

    Converged when the out-of-balance force is at most ``settings.residual_tolerance_N`` or
    the rounding floor of ``K u`` (:func:`_rounding_N`, relative to the system's force scale),
    and the last increment at most ``settings.increment_tolerance_m`` or taken from a residual
    at that floor (then it is rounding). Raises ConvergenceError when they are not both met
    within ``settings.max_iterations``, and LiftOffError when a pad's total force is not
    positive.
    """
    static_load_N = float(static_load_N)
    if not np.isfinite(static_load_N):
        raise ValueError(f"static_load_N = {static_load_N!r} is not allowed: a finite number")
    pad = model.supported_pad_laws
    KB = model.static_stiffness_band
    top, bottom = model.pad_pairs
    if load_vector is None:
        load = np.zeros(model.n_dofs)
        load[model.load_dof] = static_load_N
    else:
        load = np.asarray(load_vector, dtype=float)
        if load.shape != (model.n_dofs,) or not np.all(np.isfinite(load)):
            raise ValueError(f"load_vector of shape {load.shape} is not allowed: "
                             f"{model.n_dofs} finite forces, one per free dof")
    u = np.zeros(model.n_dofs)
    residual = increment = allowed = np.inf
    floor = 0.0         # the rounding floor of the residual at u (N)
    for it in range(1, settings.max_iterations + 1):
        up = local(u, top, bottom)
        internal = matvec(KB, u) + scatter(model.n_dofs, top, bottom, pad.force_N(up))
        tangent = KB.copy()
        add_pair_tangent(tangent, top, bottom, pad.tangent_stiffness_N_per_m(up))
        for F in model.static_forces:      # contacts of components (a hanging sleeper)
            x = local(u, F.top, F.bottom)
            internal += scatter(model.n_dofs, F.top, F.bottom, F.force_at_rest(x))
            add_pair_tangent(tangent, F.top, F.bottom, F.tangent_at_rest(x))
        r = load - internal
        # a step from a residual already at the rounding floor is rounding too (fine meshes:
        # up to ~1e-12 m through the soft pads), so the increment criterion holds for it
        noise_step = float(np.max(np.abs(r), initial=0.0)) <= floor
        du = cho_solve_banded((cholesky_banded(tangent, lower=True), True), r)
        u += du
        residual = _residual(model, u, load)
        if not np.isfinite(residual):
            break
        floor = _rounding_N(KB, u, load)
        allowed = max(settings.residual_tolerance_N, floor)
        increment = float(np.max(np.abs(du), initial=0.0))
        if residual <= allowed and (increment <= settings.increment_tolerance_m or noise_step):
            return _state(model, static_load_N, u, it, residual)
    raise ConvergenceError(
        f"static solve under {static_load_N:g} N did not converge in {settings.max_iterations} "
        f"Newton iterations (out-of-balance force {residual:.3g} N, allowed {allowed:.3g} N; "
        f"last increment {increment:.3g} m, allowed {settings.increment_tolerance_m:g} m)")


def _rounding_N(KB: np.ndarray, u: np.ndarray, load: np.ndarray) -> float:
    """The out-of-balance force (N) rounding alone leaves in ``K u``: a fine mesh's stiff
    elements (``12 EI / L^3``, ~1e14 N/m at 64 elements a bay) put it above an absolute
    tolerance that a coarse mesh meets (~1e-4 N at 100 kN), so the residual criterion never
    asks for less than this, and a Newton step taken from it counts as converged."""
    scale = float(np.max(np.abs(KB[0]))) * float(np.max(np.abs(u))) + float(np.max(np.abs(load)))
    return 64 * np.finfo(float).eps * scale


def _residual(model: TrackModel, u: np.ndarray, load: np.ndarray) -> float:
    top, bottom = model.pad_pairs
    internal = matvec(model.static_stiffness_band, u) + scatter(
        model.n_dofs, top, bottom, model.supported_pad_laws.force_N(local(u, top, bottom)))
    for F in model.static_forces:
        internal += scatter(model.n_dofs, F.top, F.bottom,
                            F.force_at_rest(local(u, F.top, F.bottom)))
    return float(np.max(np.abs(load - internal)))


def _state(model: TrackModel, static_load_N: float, u: np.ndarray, iterations: int,
           residual: float) -> StaticState:
    pad = model.pad_laws
    comp = model.pad_compressions_m(u)
    preload = pad.total_force_N(comp)
    lifted = np.flatnonzero(preload <= 0.0)
    if lifted.size:
        raise LiftOffError(static_load_N, lifted, preload[lifted])
    return StaticState(static_load_N=static_load_N, u_m=u, pad_compression_m=comp,
                       preload_N=preload, stiffness_N_per_m=pad.tangent_stiffness_N_per_m(comp),
                       iterations=iterations, residual_N=residual)
