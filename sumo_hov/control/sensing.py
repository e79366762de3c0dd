"""On-board sensing: what each AV's own sensors read of its leader for Eq. (1) (docs/MODEL.md,
*On-board sensing*).

Eq. (1) reads the gap to the leader and the relative speed (radar), and the follower's own
speed and acceleration. By default (:class:`sumo_hov.model.params.Sensing` all 0) the reading
is exact and no :class:`Sensor` is built. Otherwise, every step, each AV with a leader
measures the true gap and relative speed, and adds Gaussian errors (``noise_gap``,
``noise_dv``); Eq. (1) then uses the measurement taken ``sensor_delay`` earlier, as it was
measured (a lagged sensor reports what it measured: no extrapolation). Its own speed and
acceleration are exact. The time integration's midpoint prediction (``acc.held_demand``) also
needs the relative acceleration; it is taken with the measurement, at the same time, exactly.

A follower's measurements belong to one leader. When its leader changes (a merge in front of
it, the leader leaving the AV lane), the old ones are dropped: the reading is the oldest one of
the current leader not older than ``sensor_delay``, so right after the change it is the first
one (taken then) and is held until ``sensor_delay`` has passed, after which the lag is the full
``sensor_delay`` again. A reading never mixes two leaders and never invents one.

Random numbers: each follower draws from a stream of its own (:class:`Draws`: the run's seed,
:data:`SENSING_STREAM`, its ID's hash and its stint, a run of consecutive steps in which it
measured a leader), one draw per measurement in time order, whatever its leader. So a
follower's errors do not depend on the order in which vehicles are visited or on which other
vehicles exist, and the k-th measurement of a stint has the same errors, scaled, at every
noise level (common random numbers).
"""

from __future__ import annotations

from collections import deque

from sumo_hov.control.comms import Draws
from sumo_hov.model.params import Comms, Sensing

SENSING_STREAM = 0x73656E73  # "sens": the on-board sensors' random stream, apart from the channel's and the demand's


class _Track:
    """One follower's measurements of its current leader, oldest first."""

    __slots__ = ("draws", "leader", "step", "readings")

    def __init__(self, draws: Draws):
        self.draws, self.leader, self.step = draws, None, None
        self.readings: deque[tuple[float, float, float]] = deque()


class Sensor:
    """Every AV's sensor of its leader: measured each step, read ``lag`` steps later."""

    def __init__(self, sensing: Sensing, step_length: float, seed: int):
        self.sensing = sensing
        self.lag = round(sensing.sensor_delay / step_length)
        """The sensor's delay in steps."""
        self._noise_gap, self._noise_dv = sensing.noise_gap, sensing.noise_dv
        self._seed, self._step = seed, step_length
        self._tracks: dict[str, _Track] = {}
        self._stints: dict[str, int] = {}  # follower -> how many times it started measuring (kept: small)

    @classmethod
    def of(cls, sensing: Sensing | None, comms: Comms | None, step_length: float, seed: int) -> Sensor | None:
        """The sensor of a controller, or None where the reading is exact; ValueError where
        Eq. (1) reads its leader over the channel instead (``comms.scope`` ``all`` or ``acc``)."""
        if sensing is None or sensing.exact:
            return None
        if comms is not None and not comms.ideal and comms.scope != "merge":
            raise ValueError(f"sensing: Eq. (1) reads its leader over the channel with comms.scope {comms.scope!r}")
        return cls(sensing, step_length, seed)

    def read(self, n: int, vid: str, leader: str, gap: float, dv: float, da: float) -> tuple[float, float, float]:
        """Follower ``vid`` measures at step ``n`` its ``leader``: the true ``gap`` (any
        constant offset, e.g. a spacing), relative speed ``dv`` and relative acceleration ``da``;
        returns the reading Eq. (1) uses now, (gap, dv, da)."""
        track = self._tracks.get(vid)
        if track is None or track.step != n - 1:  # first measurement, or back after a break: afresh
            stint = self._stints[vid] = self._stints.get(vid, -1) + 1
            track = self._tracks[vid] = _Track(Draws(self._seed, vid, stint, SENSING_STREAM))
        track.step = n
        _, e_gap, e_dv = track.draws.next()
        readings = track.readings
        if track.leader != leader:
            readings.clear()
            track.leader = leader
        readings.append((gap + self._noise_gap * e_gap, dv + self._noise_dv * e_dv, da))
        if len(readings) > self.lag + 1:
            readings.popleft()
        return readings[0]

    def prune(self, n: int) -> None:
        """Drop the tracks of followers that did not measure at step ``n`` (memory only: they
        start afresh when they measure again)."""
        for vid in [vid for vid, track in self._tracks.items() if track.step != n]:
            del self._tracks[vid]

    def perceive(self, t: float, view, state) -> SensedLeaders:
        """What each AV of ``view`` (its acceleration state in ``state``) reads of its leader at ``t``."""
        n = round(t / self._step)
        if len(self._tracks) > 2 * len(view.ids) + 16:
            self.prune(n - 1)
        return SensedLeaders(self, n, view, state)


class SensedLeaders:
    """Each AV's leader as its sensor reads it at one step. Serves the one call the ACC loop
    makes of a perceived view (:meth:`sumo_hov.control.acc_loop.AccLoop.run`): ``state(j)``,
    leader ``j`` as its follower ``j - 1`` sees it, (s, v, a) with the follower's own s, speed
    and acceleration state exact. Call it once per follower and step (each call is a
    measurement)."""

    __slots__ = ("_sensor", "_n", "_view", "_state")

    def __init__(self, sensor: Sensor, n: int, view, state):
        self._sensor, self._n, self._view, self._state = sensor, n, view, state

    def state(self, j: int) -> tuple[float, float, float]:
        view, ids = self._view, self._view.ids
        vid, leader = ids[j - 1], ids[j]
        x, v, a = view.x(j - 1), view.v(j - 1), self._state[vid].a
        gap, dv, da = self._sensor.read(self._n, vid, leader, view.x(j) - x, view.v(j) - v, self._state[leader].a - a)
        return x + gap, v + dv, a + da
