"""Load commands between the thread that receives them and the one that applies them.

:class:`CommandInbox` is thread-safe: the subscription's thread puts commands in, the stepping
thread takes all that wait. It counts what it sees - received, superseded (a later command
arrived before they could take effect, so they were in force for zero steps), lost (reported by
the middleware: the subscription's queue overran) - and detects a flood: more than
:data:`FLOOD_COMMANDS` commands within :data:`FLOOD_WINDOW_S`, or any loss reported. A command
stream that fast cannot be meant as a sequence of loads (each is in force for microseconds), and
a reliable queue of depth 10 loses most of it; the node says so instead of dropping them without
a word.
"""
from __future__ import annotations

import collections
import threading

#: more commands than this within FLOOD_WINDOW_S is a flood
FLOOD_COMMANDS = 100
FLOOD_WINDOW_S = 1.0
#: a flood is reported at most this often (s)
FLOOD_REPORT_EVERY_S = 5.0


class CommandInbox:
    def __init__(self):
        self._lock = threading.Lock()
        self._waiting: list = []
        self._recent: collections.deque = collections.deque()   # arrival times in the window
        self.received = self.superseded_count = self.lost_count = 0
        self.floods = 0                  # flood episodes seen
        self._flood_at = -float("inf")   # when commands last came at flood rate
        self._reported = (-float("inf"), 0, 0, 0)   # (time, received, superseded, lost)

    def __bool__(self) -> bool:
        return bool(self._waiting)

    def put(self, command, now: float) -> None:
        with self._lock:
            self._waiting.append(command)
            self.received += 1
            recent = self._recent
            recent.append(now)
            while recent and now - recent[0] > FLOOD_WINDOW_S:
                recent.popleft()
            if len(recent) > FLOOD_COMMANDS:
                if now - self._flood_at > FLOOD_WINDOW_S:
                    self.floods += 1         # a new episode
                self._flood_at = now
                recent.clear()               # the next window counts afresh

    def take(self) -> list:
        """Every waiting command, oldest first (and none left)."""
        with self._lock:
            waiting, self._waiting = self._waiting, []
            return waiting

    def superseded(self, n: int) -> None:
        with self._lock:
            self.superseded_count += int(n)

    def lost(self, n: int, now: float) -> None:
        """``n`` commands the middleware reports lost: they came faster than the node took
        them, which is a flood whatever the received count says."""
        with self._lock:
            if n <= 0:
                return
            self.lost_count += int(n)
            if now - self._flood_at > FLOOD_WINDOW_S:
                self.floods += 1
            self._flood_at = now

    def flooding(self, now: float) -> bool:
        """Whether commands came at flood rate within the last window."""
        return now - self._flood_at <= FLOOD_WINDOW_S

    def flood_report(self, now: float) -> str:
        """A line for the log when a flood (or a loss) happened since the last report, at most
        every :data:`FLOOD_REPORT_EVERY_S`; '' otherwise."""
        with self._lock:
            t, received, superseded, lost = self._reported
            new_lost = self.lost_count - lost
            if not (self._flood_at > t or new_lost) or now - t < FLOOD_REPORT_EVERY_S:
                return ""
            self._reported = (now, self.received, self.superseded_count, self.lost_count)
            return (f"load_command flood: {self.received - received} command(s) received since "
                    f"the last report (more than {FLOOD_COMMANDS} within {FLOOD_WINDOW_S:g} s), "
                    f"{self.superseded_count - superseded} superseded before taking effect, "
                    f"{new_lost} lost by the middleware (queue overrun); only the latest "
                    f"command applies; {self.received} received, {self.lost_count} lost in all")

    def counts(self, now: float) -> dict:
        """The counters, for the node's status (keys of
        :data:`railpad_sim.sweep.track_status.COMMAND_KEYS`)."""
        return {"commands_received": self.received,
                "commands_superseded": self.superseded_count,
                "commands_lost": self.lost_count, "command_floods": self.floods,
                "command_flood_now": self.flooding(now)}
