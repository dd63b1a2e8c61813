"""The health and state of a live track simulation, as one status (ROS-free).

:class:`StatusTracker` turns a :class:`railpad_sim.sweep.simulation.TrackSimulation` and the node's
pacing state into a :class:`Status`: a level (OK / WARN / ERROR, the values of
``diagnostic_msgs/DiagnosticStatus``), a one-line message and ``(key, value)`` string pairs.
track_node publishes it as ``~/status`` (a DiagnosticStatus) and inside ``/diagnostics`` (a
DiagnosticArray); the keys are listed in :data:`KEYS` and in the README.

A node that has run a wheel pass adds the pass's keys
(:data:`railpad_sim.sweep.pass_session.STATUS_KEYS`, from its ``status_values()``) after these.

Windowed values (Newton iterations per sub-step) cover the steps since the previous
:meth:`StatusTracker.update`; counters of a stepper replaced since (a reset, a new static load of
linearised pads) count from that stepper's start.
"""
from __future__ import annotations

import dataclasses

OK, WARN, ERROR = 0, 1, 2
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}

#: achieved / wanted real-time factor below which the status warns
RTF_WARN_FRACTION = 0.95

#: every key, in order; the nonlinear-pad keys only with ``pad.dynamic_model: nonlinear``
COMMON_KEYS = ("sim_time_s", "step", "static_load_N", "amplitude_N", "frequency_Hz",
               "pad_model", "paused", "holding", "real_time_factor",
               "real_time_factor_wanted", "last_convergence_failure")
NONLINEAR_KEYS = ("pad_separations", "pads_separated_now", "newton_iterations_per_substep",
                  "newton_max_substep_iterations", "newton_last_residual_N",
                  "refactorizations", "pad_law_extrapolation")
KEYS = COMMON_KEYS + NONLINEAR_KEYS
#: the load-command counters (:class:`railpad_sim.sweep.commands.CommandInbox`), last, where given
COMMAND_KEYS = ("commands_received", "commands_superseded", "commands_lost", "command_floods",
                "command_flood_now")


@dataclasses.dataclass(frozen=True)
class Status:
    level: int
    message: str
    values: tuple          # ((key, value string), ...) in the order of KEYS

    def as_dict(self) -> dict:
        return dict(self.values)


def format_value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    return str(x)


class StatusTracker:
    """Builds successive statuses of one node's simulation; remembers the stepper counters of
    the previous one, for the values over the last window."""

    def __init__(self):
        self._base = None        # (id of the stepper, n_steps, n_iterations) at the last update

    def update(self, sim, *, paused: bool, holding: bool, real_time_factor: float,
               inactive: bool = False,
               wanted_real_time_factor: float, rtf_measured: bool = True,
               failure: str | None = None, failed: bool = False,
               commands: dict | None = None, wheel_pass=None) -> Status:
        """The status now. ``real_time_factor``: achieved over the last window;
        ``rtf_measured`` False where that window is no measure (the first one, or one with a
        hold); ``failure``: the last convergence failure's text, if any; ``failed``: stepping is
        paused because of it (ERROR); ``commands``: the load-command counters (a flood or a
        loss of commands warns); ``wheel_pass``: the node's running or last pass
        (:class:`~railpad_sim.sweep.pass_session.PassSession`), or None; ``inactive``: a
        lifecycle node in its inactive state (message ``inactive``)."""
        st = sim.stepper
        n_steps = int(getattr(st, "n_steps", 0))
        n_iter = int(getattr(st, "n_iterations", 0))
        base = self._base
        if base is None or base[0] != id(st) or base[1] > n_steps:
            base = (id(st), 0, 0)
        self._base = (id(st), n_steps, n_iter)
        c = sim.command
        model = sim.config.pad_dynamics.dynamic_model
        values = [("sim_time_s", float(sim.t_s)), ("step", int(sim.step)),
                  ("static_load_N", float(c.static_load_N)), ("amplitude_N", float(c.amplitude_N)),
                  ("frequency_Hz", float(c.frequency_Hz)), ("pad_model", model),
                  ("paused", bool(paused)), ("holding", bool(holding)),
                  ("real_time_factor", float(real_time_factor)),
                  ("real_time_factor_wanted", float(wanted_real_time_factor)),
                  ("last_convergence_failure", failure or "")]
        warnings = []
        if failed:
            level = ERROR
            problems = [f"step did not converge, paused: {failure}"]
        else:
            level, problems = OK, []
        if (not paused and not holding and rtf_measured and wanted_real_time_factor > 0 and
                real_time_factor < RTF_WARN_FRACTION * wanted_real_time_factor):
            warnings.append(f"cannot reach real_time_factor {wanted_real_time_factor:g} "
                            f"(achieved {real_time_factor:.3g})")
        pads = sim.pads
        if pads is not None:
            substeps = 2 * (n_steps - base[1])          # Bathe: two implicit sub-steps a step
            per_substep = (n_iter - base[2]) / substeps if substeps > 0 else 0.0
            extra = pads.extrapolation() or ""
            values += [("pad_separations", int(pads.separations)),
                       ("pads_separated_now", int(pads.separated)),
                       ("newton_iterations_per_substep", float(per_substep)),
                       ("newton_max_substep_iterations",
                        int(getattr(st, "max_substep_iterations", 0))),
                       ("newton_last_residual_N", float(getattr(st, "last_residual_N", 0.0))),
                       ("refactorizations", int(getattr(st, "n_factorizations", 0))),
                       ("pad_law_extrapolation", extra)]
            if pads.separated:
                warnings.append(f"{pads.separated} pad(s) separated")
            if extra:
                warnings.append("pad law extrapolated")
        if commands is not None:
            values += [(k, commands[k]) for k in COMMAND_KEYS]
            if commands["command_flood_now"]:
                warnings.append("load_command flood")
            if commands["commands_lost"]:
                warnings.append(f"{commands['commands_lost']} load command(s) lost")
        if wheel_pass is not None:
            values += wheel_pass.status_values()
            if wheel_pass.state == "failed":         # a step did not converge: ERROR
                level = ERROR
                problems.append(f"wheel pass {wheel_pass.pass_id} failed: "
                                f"{wheel_pass.end_reason}")
        if warnings and level == OK:
            level = WARN
        problems += warnings
        if problems:
            message = "; ".join(problems)
        else:
            message = ("inactive" if inactive else "paused" if paused else
                       "holding (settled)" if holding else "running")
            if wheel_pass is not None and wheel_pass.running:
                message += f", wheel pass {wheel_pass.pass_id}"
        return Status(level, message.replace("\n", " "),
                      tuple((k, format_value(v)) for k, v in values))
