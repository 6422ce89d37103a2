"""A connector as a route's last item: :class:`FreeEnd` puts the cable's free end into its socket.

The paper gives no motion for it. The leader lets go; the free end is fetched toward the
socket, looked at again after each fetch where views of the cable are given, then taken
``END_GRIP_M`` from its end and lowered into the slot. It holds the choice of the arm that
takes it, the fetch points in comfortable reach and the fetches themselves; the rest of the
route is :mod:`craft_ui.planner.craft`'s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.board import Z0_M
from craft_ui.geometry import arc_lengths, point_at_arc, points_at_arcs
from craft_ui.planner._steps import (
    XY,
    StepWriter,
    Stop,
    along,
    dist,
    heading_from,
    unit_from,
)
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Arm
from craft_ui.planner.swap import side_arm

MAX_FETCHES = 3
"""How many times the free end is fetched closer (each time seen again) before it is taken
wherever the last look expects it."""

END_GRIP_M = 0.025
"""How far from its free end the leader pinches the cable to put the end into a socket."""

FETCH_MARGIN_M = 0.04
"""A traced cable point is taken as in reach when this much around it is."""

FETCH_FROM_END_M = 0.08
"""Before a final connector, the cable is fetched toward the socket by the point this far
from its free end (or further, where the trace saw that out of reach)."""


class _FetchPoint(NamedTuple):
    """Where an arm takes the cable to fetch its free end (board frame)."""

    xy: XY
    from_end_m: float
    """How far from the free end along the cable."""
    tangent: npt.NDArray[np.float64]
    """The cable's unit direction there, shape (2,)."""


class FreeEnd:
    """The final connector's steps in one planning run, and where the next look is wanted."""

    def __init__(
        self,
        params: PlannerParams,
        writer: StepWriter,
        cable: npt.NDArray[np.float64],
        views: list[npt.NDArray[np.float64]],
    ) -> None:
        self.p = params
        self.w = writer
        self.cable = cable  # as traced before the run: where the free end is expected
        self.views = views  # as seen before a final connector and after its fetches
        self.next_look: int | None = None

    def insert_end(self, stop: Stop) -> None:
        """A connector as the last item: the cable's free end goes into its socket.

        DEVIATION: the paper names the connector an end point routed unimanually but gives
        no motion for it, and the leader's cage is wherever the last primitive left it along
        the cable, often tens of centimetres short of the free end (sliding the cage on
        along the cable does not help: the cable slides through the low-friction cage
        rather than being dragged straight across the board, and the cage runs off the
        end). So the leader lets go; the end is fetched toward the socket (:meth:`_fetch_end`)
        and taken :data:`END_GRIP_M` from its end (a grasp with ``from_end_m``: the backend
        finds the end), carried over the socket pointing in (along −yaw of the connector,
        whose socket opens along +yaw) and lowered into the slot, the end at the socket's
        centre. The arm on the connector's side of the robot does it, if either must.

        The route's motions move the tail from where the first trace saw it, so these steps
        are meant to be planned again from views of the cable (``self.views``): the first
        before the leader lets go, the next after each fetch (:meth:`_seen_end`); in the
        band about the mid-plane the first view picks the arm that reaches nearer the end.
        ``self.next_look`` is the step the next view is wanted before.
        """
        w, p = self.w, self.p
        w.working_on(stop, "unimanual")
        views = self.views
        if not views:
            self.next_look = len(w.steps)  # look at the cable before anything moves
        w.release(w.lead, "end")
        arm = side_arm(w.reach, stop, p.side_band_m)
        why = f"{stop.where} lies on its side of the robot"
        if arm is None and views:
            # Either arm can plug it in: the one that can take the cable nearest its end.
            other: Arm = "left" if w.lead == "right" else "right"
            arm = min((w.lead, other), key=lambda a: self._fetch_point(a, views[0]).from_end_m)
            why = "it reaches the cable nearer its free end"
        arm = arm or w.lead
        if arm != w.lead:
            w.notes.append(f"the {arm} arm takes the free end: {why}")
            w.lead = arm
        phi = stop.fixture.yaw_rad
        a = (math.cos(phi), math.sin(phi))
        S = along(stop.xy, a, END_GRIP_M)
        guess = self._seen_end(arm, S) if views else self._fetch_end(arm, S, self.cable, None)
        w.grasp(arm, "end", guess, Z0_M, heading_from(S, guess), "grip", from_end_m=END_GRIP_M)
        yaw_in = phi + math.pi  # the end points into the socket
        v = p.approach_speed_m_s
        w.add(arm, "end", "move", *guess, w.z_travel, yaw_in, v, holds_yaw=True)
        w.add(arm, "G2", "move", *S, w.z_travel, yaw_in, v, holds_yaw=True)
        z_over = Z0_M + stop.geometry.height_m + 0.01
        w.add(arm, "G2", "move", *S, z_over, yaw_in, v, holds_yaw=True)
        w.add(arm, "insert", "move", *S, Z0_M, yaw_in, p.insert_speed_m_s, holds_yaw=True)

    def _seen_end(self, arm: Arm, toward: XY) -> XY:
        """Where ``arm`` will take the free end, as the views of the cable show it: where it
        lies, once a view shows it in ``arm``'s comfortable reach; until then each view
        fetches it closer (:meth:`_fetch_end`), and the next look is wanted after the last
        fetch, up to :data:`MAX_FETCHES` of them (a fetch that took the cable far from its
        end leaves the end anywhere that far around the drop)."""
        guess = toward  # (there is always a view: the loop sets it)
        for k, view in enumerate(self.views):
            pt, back, _ = self._fetch_point(arm, view)
            if back <= END_GRIP_M:
                self.w.notes.append(
                    f"the free end lies in the {arm} arm's reach: taken where it lies"
                )
                return pt
            guess = self._fetch_end(arm, toward, view, arm)
            if k == len(self.views) - 1 and k + 1 < MAX_FETCHES:
                self.next_look = len(self.w.steps)
        return guess

    def _comfortable(self, pt: XY, arm: Arm | None = None) -> bool:
        """In reach at the board with :data:`FETCH_MARGIN_M` to spare all around (a traced
        point is only where the cable was); of ``arm`` alone where it is given."""
        m = FETCH_MARGIN_M
        reach = self.w.reach
        return all(
            (
                reach.contains(pt[0] + dx, pt[1] + dy, Z0_M)
                if arm is None
                else reach.arm_contains(arm, pt[0] + dx, pt[1] + dy, Z0_M)
            )
            for dx, dy in ((0, 0), (m, 0), (-m, 0), (0, m), (0, -m))
        )

    def _fetch_point(
        self, arm: Arm | None, cable: npt.NDArray[np.float64], from_end_m: float = END_GRIP_M
    ) -> _FetchPoint:
        """The point of ``cable`` nearest its free end, ``from_end_m`` or further from it, in
        comfortable reach (of ``arm``, or of either arm where None): (point, its distance
        from the end along the cable, the cable's direction there); the cable's start where
        no point is."""
        cum = arc_lengths(cable)
        length = float(cum[-1])
        backs = [min(from_end_m, length)]
        while backs[-1] < length:
            backs.append(min(backs[-1] + 0.01, length))
        # Every candidate at once (a few hundred along a 1.5 m cable), then the first that
        # is in reach; only that one's tangent is needed.
        candidates = points_at_arcs(cable, [length - b for b in backs], cum_m=cum)
        back = backs[-1]
        for b, (x, y) in zip(backs, candidates.tolist(), strict=True):
            if self._comfortable((x, y), arm):
                back = b
                break
        pt_a, tan = point_at_arc(cable, length - back, cum_m=cum)
        return _FetchPoint((float(pt_a[0]), float(pt_a[1])), back, tan)

    def _fetch_end(
        self, arm: Arm, toward: XY, cable: npt.NDArray[np.float64], by: Arm | None
    ) -> XY:
        """Bring the free end near ``toward`` and say where to look for it.

        The route's motions drag the tail about, so the end is seldom where the trace saw
        it, and may lie out of reach. ``arm`` takes the cable :data:`FETCH_FROM_END_M` from
        its end, or further where the trace saw that out of reach (the nearest point that
        was comfortably in reach; a grasp with ``from_end_m``, so it is found wherever it
        lies now), carries it at the travel height toward ``toward`` by as much cable as lies
        beyond it and 5 cm (at most all the way), the end pointing back the way it came, and
        lets go; the tail then lies behind it. ``cable`` is where it looks (the trace, or
        the cable as seen); ``by``, whose reach counts (either arm's where None: a trace
        says little of where the cable lies by now)."""
        w, p = self.w, self.p
        pt, back, tan = self._fetch_point(by, cable, FETCH_FROM_END_M)
        yaw = math.atan2(float(tan[1]), float(tan[0]))
        if not self._comfortable(pt, by) or not self._takes(arm, pt, toward, yaw):
            pt = self._into_reach(pt, toward, arm, yaw)
        d = min(back + 0.05, dist(pt, toward))
        drop = along(pt, unit_from(pt, toward), d)
        w.grasp(arm, "fetch", pt, Z0_M, yaw, "grip", from_end_m=back)
        v = p.approach_speed_m_s
        # The end trails straight behind: turned with the cable instead, the tunnel swung the
        # tail round past the socket, out of reach.
        trail = heading_from(drop, pt)
        w.add(arm, "fetch", "move", *pt, w.z_travel, trail, v, holds_yaw=True)
        w.add(arm, "fetch", "move", *drop, w.z_travel, trail, v, holds_yaw=True)
        w.add(arm, "fetch", "move", *drop, Z0_M, trail, v, holds_yaw=True)
        w.release(arm, "fetch")
        return self._into_reach(along(drop, unit_from(drop, pt), min(back, d)), toward, arm)

    def _takes(self, arm: Arm, c: XY, toward: XY, yaw: float | None = None) -> bool:
        """Whether ``arm`` takes the cable at ``c`` and carries it off toward ``toward``:
        on the board and at the travel height, with its jaws along that way (and at
        ``yaw``, the cable's there, if given)."""
        w = self.w
        yaws = [heading_from(c, toward)] + ([] if yaw is None else [yaw])
        return w.in_reach(c[0], c[1], w.z_travel) and all(
            w.reaches(arm, c[0], c[1], z, y) for z in (Z0_M, w.z_travel) for y in yaws
        )

    def _into_reach(self, pt: XY, toward: XY, arm: Arm, yaw: float | None = None) -> XY:
        """``pt``, or the point nearest it on the way to ``toward`` that ``arm`` takes the
        cable at (a waypoint must be in its reach; :meth:`_takes`)."""
        d = dist(pt, toward)
        n = max(1, math.ceil(d / 0.01))
        for q in range(n + 1):
            c = along(pt, unit_from(pt, toward), d * q / n)
            if self._takes(arm, c, toward, yaw):
                return c
        return toward
