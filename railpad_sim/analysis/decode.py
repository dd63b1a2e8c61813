"""Decoding a recording's messages and metadata: samples by schema, namespaces, configurations
and settling criteria as recorded."""
from __future__ import annotations

from typing import Any

from railpad_sim.analysis.records import DEFAULT_TOLERANCE, DEFAULT_WINDOW_PERIODS, AnalysisError
from railpad_sim.errors import ConfigError, RailpadSimError
from railpad_sim.io.config import default_config_path, flatten, load_settling, load_track_config
from railpad_sim.solve.steady import ReflectionWaits, SettlingCriteria
from railpad_sim.solve.track_config import TrackConfig


def decode(stream, m, read_cdr, read_msg):
    """A recorded message read by a wire module: from its CDR bytes, else (another
    encoding) from mcap_ros2's decoding of it; ValueError if neither reads it."""
    try:
        return read_cdr(m.data)
    except ValueError as exc:
        msg = stream.decoded(m)
        if msg is None:
            raise ValueError(str(exc)) from None
        return read_msg(msg)


def namespace_of(topic: str, suffix: str) -> str | None:
    """``<ns>`` of ``<ns>/<suffix>`` ("" for the root namespace), or None."""
    if topic == "/" + suffix:
        return ""
    if topic.endswith("/" + suffix) and topic.startswith("/"):
        return topic[:-len(suffix) - 1]
    return None


# --------------------------------------------------------------------------- configuration


def _flat(tree: Any) -> dict:
    if not isinstance(tree, dict):
        return {}
    if "ros__parameters" in tree and isinstance(tree["ros__parameters"], dict):
        tree = tree["ros__parameters"]
    return flatten(tree)


def _configs_from_metadata(metadata: dict, namespaces: list, config_path: str | None,
                           notes: list):
    """(namespace -> TrackConfig, description of where it came from)."""
    tracks = metadata.get("tracks")
    per_ns = tracks if isinstance(tracks, dict) else {}
    track = metadata.get("track")
    if (isinstance(track, dict) and track) or per_ns:
        configs = {}
        try:
            base = TrackConfig.from_flat(_flat(track)) if isinstance(track, dict) and track \
                else None
            own = {ns: per_ns.get(ns if ns else "/", per_ns.get(ns)) for ns in namespaces}
            own = {ns: TrackConfig.from_flat(_flat(v)) for ns, v in own.items()
                   if isinstance(v, dict)}
        except ConfigError as exc:
            raise AnalysisError(f"the track configuration stored in the recording is not "
                                f"usable: {exc}") from None
        for ns in namespaces:
            if ns in own:
                configs[ns] = own[ns]
            elif base is not None:
                configs[ns] = base
            else:
                raise AnalysisError(f"the recording's railpad_sim metadata has no track "
                                    f"configuration for namespace {ns or '/'}")
        return configs, "the recording's railpad_sim metadata"
    source = config_path or default_config_path()
    what = f"--config {config_path}" if config_path else f"the packaged default config {source}"
    notes.append(f"the recording has no railpad_sim track configuration (metadata record "
                 f"'railpad_sim'); using {what}")
    cfg = load_track_config(config_path)
    return {ns: cfg for ns in namespaces}, what


def _criteria_from_metadata(metadata: dict, warnings: list):
    """The recording's full ``settling.*`` criteria (SettlingCriteria), None if not usable."""
    sweep = _flat(metadata.get("sweep", {}))
    flat = {k: v for k, v in sweep.items() if k.startswith("settling.")}
    if not flat:
        return None
    try:
        return SettlingCriteria.from_flat(flat)
    except ConfigError:
        return None


def _settling_from_metadata(metadata: dict, warnings: list) -> tuple[int, float]:
    sweep = _flat(metadata.get("sweep", {}))
    for key in ("sweep_node", ):
        sweep.update(_flat(metadata.get(key, {})))
    flat = {k: v for k, v in sweep.items() if k.startswith("settling.")}
    try:
        crit = SettlingCriteria.from_flat(flat)
    except ConfigError as exc:
        warnings.append(f"settling criteria in the metadata are not usable ({exc}); "
                        f"using window_periods {DEFAULT_WINDOW_PERIODS}, tolerance "
                        f"{DEFAULT_TOLERANCE:g}")
        return DEFAULT_WINDOW_PERIODS, DEFAULT_TOLERANCE
    return crit.window_periods, crit.tolerance


# --------------------------------------------------------------------------- steady state


class Settings:
    """The track configurations, settling criteria and reflection waits of a recording, from
    its metadata (known from its first record on), made per namespace as namespaces appear."""

    def __init__(self, metadata: dict, config_path: str | None, warnings: list,
                 notes: list):
        self.metadata, self.config_path = metadata, config_path
        self.warnings, self.notes = warnings, notes
        self.configs: dict = {}
        self.waits: dict = {}
        self.source = ""
        self.window, self.tolerance = _settling_from_metadata(metadata, warnings)
        self.criteria = _criteria_from_metadata(metadata, warnings)
        if self.criteria is None:       # as for the track: the packaged (or --config) file's
            self.criteria = load_settling(config_path)
            self.window, self.tolerance = self.criteria.window_periods, self.criteria.tolerance
            where = f"--config {config_path}" if config_path else "the packaged config"
            notes.append("the recording has no settling.* criteria; points are decided by "
                         f"those of {where}")

    def config(self, namespace: str):
        """The namespace's TrackConfig (AnalysisError if the recording's is not usable)."""
        if namespace not in self.configs:
            notes: list = []
            configs, self.source = _configs_from_metadata(self.metadata, [namespace],
                                                          self.config_path, notes)
            self.notes.extend(n for n in notes if n not in self.notes)
            self.configs.update(configs)
            try:
                self.waits[namespace] = ReflectionWaits(configs[namespace].model(),
                                                        self.criteria)
            except RailpadSimError:
                pass
        return self.configs[namespace]

    def wait(self, namespace: str, frequency_Hz: float) -> float:
        """Periods to wait for the end reflections of the namespace's track (0 if unknown)."""
        self.config(namespace)
        waits = self.waits.get(namespace)
        return waits(frequency_Hz) if waits is not None else 0.0


