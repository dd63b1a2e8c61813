"""Whose samples a sweep takes: only those its track_node published.

Every participant on a ROS domain may publish on a track's sample topics. A well-formed batch
from anyone else, continuing a point's steps, would otherwise be taken as the track's
response (and recorded, so that ``analyze`` reproduced it). Each received message carries its
publisher's DDS id (``MessageInfo['publisher_gid']``); the ROS graph tells which node owns
which publisher. A batch is taken only when its publisher belongs to the track's node
(``<namespace>/track_node``); any other is counted, logged (the 1st, 10th, 100th ... of a
topic) and neither used nor recorded. A restarted track_node has a new id: an id not seen
before is looked up in the graph again before it is judged.

What this cannot tell apart: a second node that takes the track_node's own name and namespace
(the graph then lists two nodes of that name: :meth:`StreamSources.impostors` counts them and
the sweep's report says so). No ROS-free check can do more without DDS security.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable

#: what rcl calls a node it has not (yet) seen named (its name and namespace both)
UNKNOWN = "_UNKNOWN_"
#: a graph query: ``topic -> (fully qualified node name, publisher id)`` for its publishers
Lookup = Callable[[str], Iterable[tuple[str, bytes]]]


def node_name(ns: str, name: str) -> str:
    """The fully qualified name of node ``name`` in namespace ``ns`` ('' or '/': the root)."""
    return f"{ns.rstrip('/')}/{name}"


def owner_name(ns: str) -> str:
    """The fully qualified name of the track_node in namespace ``ns``."""
    return node_name(ns, "track_node")


def publisher_id(info) -> bytes | None:
    """The publisher's DDS id in an rclpy ``MessageInfo`` (a mapping), None if it has none."""
    gid = (info or {}).get("publisher_gid") if hasattr(info, "get") else None
    data = None if not gid else gid.get("data")
    return None if data is None else bytes(data)


class StreamSources:
    """The publishers each sample topic is taken from (see the module docstring)."""

    def __init__(self, lookup: Lookup, log: Callable[[str], None]):
        self._lookup = lookup
        self._log = log
        self._trusted: dict[str, set[bytes]] = {}     # topic -> ids of its owner's publishers
        self._foreign: dict[str, dict[bytes, str]] = {}   # topic -> id -> its node's name
        self._unnamed: dict[str, dict[bytes, int]] = {}   # topic -> id -> messages dropped
        self.foreign_messages: dict[str, int] = {}    # topic -> messages of named strangers
        self._owners_seen: dict[str, int] = {}  # topic -> most owner-named publishers at once

    def accept(self, topic: str, owner: str, gid: bytes | None) -> bool:
        """Whether a message on ``topic`` with publisher id ``gid`` comes from ``owner`` (a
        fully qualified node name). ``gid`` None (an rmw that gives none): taken.

        A publisher whose node the graph does not name (yet: a node's first messages can come
        before its name; or never: a DDS writer that is no ROS node) is looked up again at its
        next message; what it sent meanwhile is dropped, and counted as ignored only if it
        never turns out to be the owner's (a track_node's first batches, before the sweep
        began, are of no point)."""
        if gid is None or gid in self._trusted.get(topic, ()):
            return True
        foreign = self._foreign.setdefault(topic, {})
        if gid not in foreign:
            name = self._refresh(topic, owner, gid)
            unnamed = self._unnamed.setdefault(topic, {})
            if gid in self._trusted[topic]:
                unnamed.pop(gid, None)
                return True
            if name is None:
                n = unnamed[gid] = unnamed.get(gid, 0) + 1
                if n > 1 and str(n).rstrip("0") == "1":
                    self._log(f"{topic}: {n} message(s) from a publisher the ROS graph does not "
                              f"name, not {owner}, ignored and not recorded")
                return False
            foreign[gid] = name
        n = self.foreign_messages[topic] = self.foreign_messages.get(topic, 0) + 1
        if str(n).rstrip("0") == "1":
            self._log(f"{topic}: {n} message(s) from {foreign[gid]}, not {owner}, ignored and "
                      "not recorded")
        return False

    @property
    def ignored(self) -> dict[str, int]:
        """topic -> messages not taken: from named strangers, and from publishers the graph
        never named."""
        topics = set(self.foreign_messages) | {t for t, u in self._unnamed.items() if u}
        return {t: self.foreign_messages.get(t, 0) + sum(self._unnamed.get(t, {}).values())
                for t in topics}

    def _refresh(self, topic: str, owner: str, gid: bytes) -> str | None:
        """Look the topic's publishers up again; the node that ``gid`` belongs to ('node
        /ns/name'), None when the graph does not name it."""
        found = [(name, bytes(g)) for name, g in self._lookup(topic)]
        owned = {g for name, g in found if name == owner}
        self._trusted[topic] = owned
        self._owners_seen[topic] = max(self._owners_seen.get(topic, 0), len(owned))
        names = [name for name, g in found if g == gid and UNKNOWN not in name]
        return f"node {names[0]}" if names else None

    def impostors(self, topic: str) -> int:
        """Publishers beyond one that carried the owner's own name on ``topic`` at once."""
        return max(0, self._owners_seen.get(topic, 0) - 1)

    def report(self) -> list[str]:
        """One line per topic with ignored messages (for the sweep's closing report)."""
        lines = [f"{topic}: {n} message(s) from other publishers than its track_node ignored, "
                 "not recorded" for topic, n in sorted(self.ignored.items())]
        lines += [f"{topic}: {n + 1} publishers of one track_node's name at once (a restarted "
                  "node's old publisher, or another node taking its name: their samples cannot "
                  "be told apart)" for topic, n in sorted(
                      (t, self.impostors(t)) for t in self._owners_seen) if n]
        return lines
