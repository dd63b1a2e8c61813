"""The pacing of a replay (ROS-free): each recorded message at its log time scaled by the rate.

A message recorded at log time ``t`` (ns) goes out at ``start + (t - first) / rate`` seconds
on the given clock; with ``loop`` the next pass starts where the last one ended (``start +=
span``, the deadlines stay on one grid, nothing drifts). ``replay_node`` runs :func:`play` on its
own thread with the steady clock and an event's wait; tests run it on a fake clock.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable


def play(messages: Callable[[], Iterable[tuple[object, object, int]]],
         publish: Callable[[object, object], None], first_ns: int, rate: float, span_s: float,
         loop: bool, clock: Callable[[], float], wait: Callable[[float], bool]) -> int | None:
    """Publish every ``(publisher, data, log_time_ns)`` of ``messages()`` (called once a pass)
    at its due time; ``span_s`` is one pass's duration at ``rate`` (s). ``wait(seconds)``
    sleeps and returns True if asked to stop (``seconds`` may be <= 0: no sleep, only the
    check). Returns the number published, or None when stopped."""
    published = 0
    start = clock()
    batch = messages()
    while True:
        for pub, data, t_ns in batch:
            if wait(start + (t_ns - first_ns) / 1e9 / rate - clock()):
                return None
            publish(pub, data)
            published += 1
        if not loop:
            return published
        start += span_s
        batch = messages()
        if span_s <= 0 and wait(0.01):
            return None
