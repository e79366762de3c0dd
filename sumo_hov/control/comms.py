"""Imperfect communication: what the rules see of the other vehicles (docs/MODEL.md,
*Imperfect communication*).

Every step, each AV-lane vehicle sends one message: its position s, speed and acceleration
state at that step, with Gaussian errors on s and speed. So does each site's ramp vehicle m
while it is at x_g or on its way (in the AV lane's s), so that its history exists when it merges. A message
is lost with probability ``loss`` and otherwise arrives ``delay`` later. A receiver uses the
newest message that has arrived, so after a loss it keeps the last one it received. A position
older than now is carried forward at the message's speed (``stale = "extrapolate"``) or used
as sent (``"hold"``).

A vehicle from which nothing has arrived yet is seen as it is: it appeared less than ``delay``
ago at the AV lane's upstream end, or its first messages were all lost. A vehicle that stops
sending for a step (it left the AV lane) starts afresh when it sends again; its old messages
are dropped.

The random numbers are drawn per vehicle, from a stream of its own. The stream is selected by
the run's seed, the vehicle's ID (a 64-bit hash) and how many times the vehicle has started
sending, and its draws are taken in time order. A vehicle's messages therefore do not depend on
which other vehicles exist or on the order they are visited. The demand's streams are
untouched, so runs that differ only in ``comms`` are paired. Three numbers are drawn per message
whatever the settings: one uniform and two normals. A vehicle's k-th message thus uses the same
numbers at every loss and noise level, and a sweep over them has common random numbers too.
"""

from __future__ import annotations

import hashlib
from collections import deque

import numpy as np

from sumo_hov.model.params import Comms

COMMS_STREAM = 0x636F6D6D  # "comm": the random stream of the channel, apart from the demand's
_BLOCK = 256  # messages drawn at once per vehicle


class Draws:
    """One vehicle's random numbers, in time order: per call one uniform and two standard
    normals, from the stream (run seed, ``stream``, the ID's 64-bit hash, ``stint``) of its
    own (also the on-board sensors', :mod:`sumo_hov.control.sensing`, with a stream of theirs)."""

    __slots__ = ("_rng", "_u", "_n", "_k")

    def __init__(self, seed: int, vid: str, stint: int, stream: int = COMMS_STREAM):
        key = int.from_bytes(hashlib.blake2b(vid.encode(), digest_size=8).digest(), "little")
        self._rng = np.random.default_rng([seed, stream, key, stint])
        self._k = _BLOCK

    def next(self) -> tuple[float, float, float]:
        if self._k == _BLOCK:
            self._u = self._rng.random(_BLOCK).tolist()
            self._n = self._rng.standard_normal((_BLOCK, 2)).tolist()
            self._k = 0
        k = self._k
        self._k += 1
        return self._u[k], self._n[k][0], self._n[k][1]


class Channel:
    """The messages of the AV-lane vehicles, sent each step, received with delay and loss."""

    def __init__(self, comms: Comms, step_length: float, seed: int):
        self.comms = comms
        self.lag = round(comms.delay / step_length)
        """The delay in steps."""
        self._extrapolate = comms.stale == "extrapolate"
        self._seed = seed
        self._step = step_length
        self._draws: dict[str, Draws] = {}
        self._queue: dict[str, deque] = {}  # sent, not yet arrived (None: lost)
        self._last: dict[str, tuple[float, float, float, float]] = {}  # newest arrived: (t, s, v, a)
        self._sent_at: dict[str, int] = {}  # vehicle -> step of its last message (kept: small)
        self._stints: dict[str, int] = {}  # vehicle -> how many times it started sending
        self.sent = 0
        self.lost = 0

    def send(self, t: float, vid: str, s: float, v: float, a: float) -> None:
        """Vehicle ``vid`` sends its state at time ``t``."""
        n = round(t / self._step)
        last = self._sent_at.get(vid)
        if last == n:
            return  # sent this step already
        if last != n - 1 or vid not in self._draws:  # first message, or back after a break: afresh
            stint = self._stints[vid] = self._stints.get(vid, -1) + 1
            self._draws[vid] = Draws(self._seed, vid, stint)
            self._queue[vid] = deque()
            self._last.pop(vid, None)
        self._sent_at[vid] = n
        u, n_x, n_v = self._draws[vid].next()
        c = self.comms
        self.sent += 1
        if u < c.loss:
            self.lost += 1
            message = None
        else:
            message = (t, s + c.noise_x * n_x, v + c.noise_v * n_v, a)
        queue = self._queue[vid]
        queue.append(message)
        while len(queue) > self.lag:
            arrived = queue.popleft()
            if arrived is not None:
                self._last[vid] = arrived

    def seen(self, vid: str, t: float) -> tuple[float, float, float] | None:
        """(s, v, a) of ``vid`` as received at time ``t``; None if nothing has arrived."""
        last = self._last.get(vid)
        if last is None:
            return None
        t_sent, s, v, a = last
        if self._extrapolate and t_sent != t:
            s += v * (t - t_sent)
        return s, v, a

    def prune(self, t: float) -> None:
        """Free what the vehicles that did not send at ``t`` hold (memory only: a vehicle that
        sends again starts afresh anyway)."""
        n = round(t / self._step)
        for vid in [vid for vid in self._queue if self._sent_at.get(vid) != n]:
            del self._queue[vid], self._draws[vid]
            self._last.pop(vid, None)

    def perceive(self, t: float, view, state, ramp=()) -> PerceivedView:
        """Send every AV-lane vehicle's state at ``t`` (true s and speed from ``view``, the
        acceleration state from ``state``) and the ramp vehicles' ``ramp`` ((vid, s, v, a)),
        and return what the rules see."""
        ids = view.ids
        xs, vs = view.read(list(range(len(ids))))
        for i, vid in enumerate(ids):
            self.send(t, vid, xs[i], vs[i], state[vid].a)
        for vid, s, v, a in ramp:
            self.send(t, vid, s, v, a)
        if len(self._queue) > 2 * (len(ids) + len(ramp)) + 16:
            self.prune(t)
        return PerceivedView(view, self, t, state)


class PerceivedView:
    """The AV lane as the rules see it: the true line-up (who is ahead of whom, also relative
    to a point: :meth:`first_at_or_after`), and each vehicle's s, speed and acceleration state
    as received (:class:`Channel`). Duck-types :class:`sumo_hov.control.lane_view.LaneView` (no vehicle is
    treated as settled); ``truth`` is the view of what SUMO reports (for safety records)."""

    __slots__ = ("ids", "index", "active_ids", "truth", "_truth", "_channel", "_t", "_state", "_seen")

    def __init__(self, truth, channel: Channel, t: float, state):
        self.ids, self.index, self.active_ids = truth.ids, truth.index, None
        self.truth = self._truth = truth
        self._channel, self._t, self._state = channel, t, state
        self._seen: dict[int, tuple[float, float, float]] = {}

    def state(self, i: int) -> tuple[float, float, float]:
        """(s, v, a) of vehicle ``i`` as received."""
        got = self._seen.get(i)
        if got is None:
            got = self._channel.seen(self.ids[i], self._t)
            if got is None:  # nothing arrived yet: seen as it is
                got = (self._truth.x(i), self._truth.v(i), self._state[self.ids[i]].a)
            self._seen[i] = got
        return got

    def x(self, i: int) -> float:
        return self.state(i)[0]

    def v(self, i: int) -> float:
        return self.state(i)[1]

    def read(self, indices: list[int]) -> tuple[dict[int, float], dict[int, float]]:
        xs, vs = {}, {}
        for i in indices:
            xs[i], vs[i], _ = self.state(i)
        return xs, vs

    def first_at_or_after(self, x: float, s0: float) -> int:
        """Index of the first vehicle at or past s0 + x in the true order (the order is known;
        noisy positions need not be sorted, and bisecting on them would make a and b depend
        on vehicles far away)."""
        return self._truth.first_at_or_after(x, s0)


class CommandLine:
    """The commands m sends to b over V2V: Eq. (13)'s and Eq. (16)'s demands and Appendix A's
    braking. What m decided at step n reaches b at step n + ``lag`` (the channel's delay; a
    command is not lost). Until the first one arrives, b has none."""

    __slots__ = ("lag", "_sent", "overrides", "braking")

    def __init__(self, lag: int):
        self.lag = lag
        self._sent: deque = deque()
        self.overrides: dict[str, float] = {}
        """The demands on b in force at b now."""
        self.braking: dict[str, int] = {}
        """b -> the site whose Appendix A braking is in force at b now."""

    def send(self, n: int, overrides: dict[str, float], braking: dict[str, int]) -> None:
        """Step ``n``'s commands sent; those sent ``lag`` steps ago, or earlier, arrive."""
        self._sent.append((n, dict(overrides), dict(braking)))
        while self._sent and self._sent[0][0] <= n - self.lag:
            _, self.overrides, self.braking = self._sent.popleft()
