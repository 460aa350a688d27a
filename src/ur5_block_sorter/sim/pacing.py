"""The simulation node's decisions about time, free of ROS and of PyBullet: when the world is at
rest, when a camera frame is due, and how far the loop sleeps. Times are passed in (simulated
seconds, wall seconds), so that tests drive them with fake clocks.

At rest: the arm has stood still (set-point at its target, joint speeds below a threshold) and no
command has come, for SETTLE_AFTER_STOP_S of simulated time. The robot rests when it waits for
its software (vision, planning); then time runs at real time (a real robot waits as long as that
software computes), and a frame of the still scene is sent once.

Camera: a frame is due at the camera rate (but at most every min_wall_s of wall time: a frame
costs the loop some 70 ms, and at a real-time factor of 30 a 1 Hz camera would take most of it),
once per rest, and at once when a new listener holds both the image and the cloud (a lazy
subscriber such as the vision node gets its frame without waiting for the rate's next tick)."""
from __future__ import annotations

import math
from dataclasses import dataclass

#: s of simulated time the arm stands still, with no command, before the world is at rest.
SETTLE_AFTER_STOP_S = 0.25
#: Comparisons of simulated times allow this much (s): steps are 1/240 s.
EPS_S = 1e-9


class RestTracker:
    """Since when the arm has stood still and when the last command came (simulated s)."""

    def __init__(self, settle_s: float = SETTLE_AFTER_STOP_S) -> None:
        self.settle_s = settle_s
        self.still_since: float | None = None
        self.last_command_s = -math.inf

    def command(self, sim_s: float) -> None:
        self.last_command_s = sim_s

    def update(self, still: bool, sim_s: float) -> None:
        """Record one physics step: whether the arm stands still at `sim_s`."""
        if not still:
            self.still_since = None
        elif self.still_since is None:
            self.still_since = sim_s

    def at_rest(self, sim_s: float) -> bool:
        return (self.still_since is not None and sim_s - self.still_since >= self.settle_s - EPS_S
                and sim_s - self.last_command_s >= self.settle_s - EPS_S)


@dataclass
class CameraSchedule:
    """When the next frame is due. period_s: the camera's period (simulated s); min_wall_s: the
    least wall time between frames sent at the rate."""

    period_s: float
    min_wall_s: float
    next_frame_s: float = 0.0
    last_frame_wall_s: float = -math.inf
    served_listeners: tuple[int, int] = (0, 0)   # (image, cloud) listener counts at the last frame
    rest_frame_done: bool = True                  # the frame of this rest was sent

    def due(self, listeners: tuple[int, int], at_rest: bool, sim_s: float, wall_s: float) -> bool:
        """Is a frame due now? `listeners`: how many subscribers have ever connected to the
        image and to the cloud. Marks a new listener pair or the rest's frame as served."""
        if listeners[0] > self.served_listeners[0] and listeners[1] > self.served_listeners[1]:
            self.served_listeners = listeners
            return True
        if at_rest and not self.rest_frame_done:
            self.rest_frame_done = True
            return True
        return sim_s >= self.next_frame_s - EPS_S and wall_s - self.last_frame_wall_s >= self.min_wall_s

    def moved(self) -> None:
        """The arm moves: the next rest gets its frame."""
        self.rest_frame_done = False

    def sent(self, stamp_s: float, wall_s: float) -> None:
        self.next_frame_s = stamp_s + self.period_s
        self.last_frame_wall_s = wall_s

    def skipped(self, sim_s: float) -> None:
        """No one listens: the frame is not made, the next one is a period later."""
        self.next_frame_s = sim_s + self.period_s

    def reset(self, sim_s: float) -> None:
        """A new scene: a frame is due at once."""
        self.next_frame_s = sim_s


class Pacer:
    """How long the loop sleeps after a step (wall s): at real time always (`realtime`), or at
    real time while at rest (`rest_realtime`), else not at all (as fast as the CPU allows)."""

    def __init__(self, realtime: bool, rest_realtime: bool, sim0_s: float, wall0_s: float) -> None:
        self.realtime, self.rest_realtime = realtime, rest_realtime
        self._start = (wall0_s, sim0_s)
        self._rest_anchor: tuple[float, float] | None = None   # (wall, sim) s when the rest began

    def sleep_s(self, at_rest: bool, sim_s: float, wall_s: float) -> float:
        if self.realtime:
            ahead = (sim_s - self._start[1]) - (wall_s - self._start[0])
        elif self.rest_realtime and at_rest:
            if self._rest_anchor is None:
                self._rest_anchor = (wall_s, sim_s)
            ahead = (sim_s - self._rest_anchor[1]) - (wall_s - self._rest_anchor[0])
        else:
            self._rest_anchor, ahead = None, 0.0
        return ahead if ahead > 0.002 else 0.0
