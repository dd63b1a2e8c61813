"""One track_node as the sweep sees it: what it models (from its parameters) and the state of
its sample stream and of its point in progress. ROS-free: the node fills it in."""
from __future__ import annotations

import dataclasses
import math

from railpad_sim.io.wire.wheels import WheelCommand
from railpad_sim.model.track import TrackModel
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import ReflectionWaits, SettlingCriteria
from railpad_sim.solve.track_config import TRACK_GROUPS, TrackConfig
from railpad_sim.solve.vehicle_pass import plan
from railpad_sim.sweep.pass_session import WheelParams, check_wheel_command, pass_spec
from railpad_sim.sweep.simulation import check_command
from railpad_sim.sweep.track_settings import NODE_GROUPS, Integration

from ..errors import RailpadSimError
from .points import PointRun


class Track:
    """One track_node (namespace)."""

    def __init__(self, ns: str):
        self.ns = ns
        self.name = ns or "/"
        self.run: PointRun | None = None
        # its sample stream
        self.last_sample: float | None = None    # clock s of its latest batch (any stream)
        self.last_load_sample = -1e300           # clock s of its latest load-point batch
        self.last_pass_id = 0                    # highest wheel pass id it has sent
        self.last_step: int | None = None
        self.last_transfer_step: int | None = None  # of its transfer samples
        self.last_load_start: int | None = None  # load_start_step of its latest batch
        self.seen_p0: float | None = None        # P0 of its latest batch
        self.last_y = 0.0
        self.lost_samples = 0
        self.restarts = 0
        self.silent = False                      # not answering (warned); answers again later
        self.lost_at = -math.inf
        # the commands this sweep sent it, and those that took effect without it
        self.sent: set = set()
        self.foreign = 0
        # scheduling
        self.p0: float | None = None             # P0 of its latest point
        self.direction = 1
        self.done = 0
        self.changed: str | None = None          # its model changed mid-sweep: how (retired)
        self.step_failure: str | None = None     # the failed step its ~/status reports ('')
        # what it models
        self.source = "yaml"
        self.track: dict = {}
        self.node_params: dict = {}
        self.dt_s: float | None = None
        self.min_steps_per_period: int | None = None
        self.restart_from_rest = False
        self.transfer = False
        self.config: TrackConfig | None = None      # its model (None: not valid)
        self.model: TrackModel | None = None
        self.waits: ReflectionWaits | None = None
        self._static: dict = {}                  # P0 -> why the node refuses it ('' : it does not)
        self._passes: dict = {}                  # wheel command -> (refusal, planned steps)

    def topic(self, name: str) -> str:
        return f"{self.ns}/{name}"

    def describe(self, values: dict, source: str, settling: SettlingCriteria) -> list:
        """Take what the track_node models from its parameters ``values`` (``source``: "live",
        its get_parameters answer, or "yaml", a parameters file). Returns warnings to log."""
        warnings = []
        self.source = source
        try:
            self.track = TrackConfig.from_flat(values).to_flat()
        except RailpadSimError as exc:
            warnings.append(f"track_node {self.name}: its track parameters are not valid ({exc})")
            self.track = {k: v for k, v in values.items()
                          if any(k.startswith(g.section + ".") for g in TRACK_GROUPS)}
        node = {"namespace": self.name, "source": source}
        groups: tuple = (Integration, *NODE_GROUPS)
        for g in groups:
            for f in dataclasses.fields(g):
                key = g.qualified(f.name)
                node[key] = values.get(key, f.default)
        self.node_params = node
        # it sends transfer samples: a point completes with its transfer responses
        self.transfer = values.get("publish.decay_positions") is True
        try:
            integ = Integration.from_flat(values)
            self.dt_s, self.min_steps_per_period = integ.dt_s, integ.min_steps_per_period
        except RailpadSimError:
            self.dt_s = self.min_steps_per_period = None
        live = source == "live"
        self.restart_from_rest = live and values.get("command.restart_from_rest") is True
        if live and (values.get("publish.end_batch_when_settled") is True or
                     (values.get("command.hold_when_settled_s") or 0) > 0):
            try:
                theirs = SettlingCriteria.from_flat(values)
            except RailpadSimError:
                theirs = None
            if theirs != settling:
                warnings.append(
                    f"track_node {self.name} ends its batches or holds where ITS settling.* find "
                    f"a point steady ({theirs}), and those differ from the sweep's ({settling}): "
                    "points hand over late (up to command.hold_when_settled_s each); give both "
                    "nodes the same settling.*, as railpad-sim sweep and the launch file do")
        if not live:
            warnings.append(f"track_node {self.name}: whether it restarts each command from rest "
                            "is not known (no parameters answer): treated as carrying its "
                            "motion over")
        elif not self.restart_from_rest:
            warnings.append(
                f"track_node {self.name} carries its motion over from one command to the next "
                "(command.restart_from_rest is not true): each point starts from the previous "
                "one's state, so results depend on the order and the node that ran them, and a "
                "new static load waits for its ringing to decay")
        try:
            self.config = TrackConfig.from_flat(self.track)
            self.model = self.config.model()
            self.waits = ReflectionWaits(self.model, settling)
        except RailpadSimError as exc:
            self.config = self.model = self.waits = None
            warnings.append(f"track_node {self.name}: no wait for end reflections, its track "
                            f"parameters are not valid ({exc})")
        return warnings

    def model_changes(self, values: dict, deleted: list, prefixes: tuple) -> str:
        """What a parameter event of this track_node (``values``: its new and changed
        parameters, ``deleted``: names) changes of the recorded model ('' nothing: a
        (re)declaration of the recorded value, as a restarted node makes)."""
        recorded = {**self.track, **self.node_params}
        changes = [f"{n} = {v!r}" for n, v in values.items() if n.startswith(prefixes)
                   and (n not in recorded or recorded[n] != v)]
        changes += [f"{n} deleted" for n in deleted if n.startswith(prefixes)]
        return ", ".join(changes)

    def refusal(self, command) -> str:
        """Why the track_node would reject ``command`` ('' if it would not). A load command:
        the bounds and step limits of :func:`~railpad_sim.sweep.simulation.check_command` and, on
        its model, the static solve of the command's P0 (a P0 that lifts the rail off its
        pads), as the node itself checks them. A wheel command: :meth:`planned_pass`."""
        if isinstance(command, WheelCommand):
            return self.planned_pass(command)[0]
        if self.dt_s is not None:
            reason = check_command(command, self.dt_s, self.min_steps_per_period or 1)
            if reason:
                return reason
        p0 = command.static_load_N
        if self.model is None or self.config is None:
            return ""
        if p0 not in self._static:
            try:
                solve_static(self.model, p0, self.config.newton)
                self._static[p0] = ""
            except RailpadSimError as exc:
                self._static[p0] = f"static_load_N = {p0!r} is not allowed: {exc}"
        return self._static[p0]

    def planned_pass(self, command: WheelCommand) -> tuple:
        """(why the node would reject the wheel command, '' if it would not; the pass's steps,
        None if not known): the command's bounds and the pass's plan on the node's model, its
        ``integration.dt_s`` and ``wheel.*`` (:func:`railpad_sim.sweep.pass_session.pass_spec`, what
        the node itself checks; the static solve under the wheels is left to the node). The
        steps only from the node's own parameters (a parameters file need not be its)."""
        if command not in self._passes:
            reason, steps = check_wheel_command(command) or "", None
            if not reason and self.config is not None and self.dt_s is not None:
                try:
                    spec = pass_spec(self.config, self.dt_s,
                                     WheelParams.from_flat(self.node_params), command)
                    steps = plan(self.config, spec)[1] if self.source == "live" else None
                except RailpadSimError as exc:
                    reason = str(exc)
            self._passes[command] = (reason, steps)
        return self._passes[command]
