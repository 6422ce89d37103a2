"""The MuJoCo scene of a board: board and hole grid, the five fixtures, the cable, the YuMi
and its two caging grippers, built and running. The scene owns MuJoCo's data: what the
backend asks of the physics (pinch, release, jaw, arm commands, time, the cable, stepping) are
its named operations, so nothing else indexes ``MjData``.

The MJCF world frame *is the board frame* (origin at hole (1, 1), z up, board top at z = 0),
so fixture, cable and TCP positions need no conversion; the robot's foot is placed by the
inverse of ``board.placement``.

Cable: a 1-D ``flexcomp`` rod (MuJoCo 4 has no cable composite; notes/mujoco.md §1) with
discrete-elastic-rod bending and torsion, inextensible edges, clamped at F0's exit by
``pin id="0 1"`` (position and tangent), laid along the seeded lay
(:func:`craft_ui.robot.sim.lay.seeded_lay`: in the overhead camera's view, off the robot) and
let settle. Integrator ``discrete`` with Newton and pyramidal cones; every constraint
(edges, contacts, cage weld, pinch) uses solref = 2·timestep, the stiffest that stays safe,
because the default mass-scaled softness lets a light cable tunnel through a peg.

Collision bits: board and fixtures 1, cages 2, cable 3 (so the cable touches both, and a
cage never touches the board or a fixture). The arms collide with nothing.
"""


# pyright: reportAttributeAccessIssue=false
# (mujoco's compiled bindings ship no type information pyright can read)

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import tempfile
import threading
from collections.abc import Iterator
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported (notes/mujoco.md §1.6)

import mujoco
import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.geometry import arc_lengths
from craft_ui.planner.plan import ARMS, Arm
from craft_ui.robot.sim import gripper as grip
from craft_ui.robot.sim import yumi
from craft_ui.robot.sim.config import SimConfig, SimError
from craft_ui.robot.sim.ik import ArmIk
from craft_ui.robot.sim.lay import given_lay, seeded_lay
from craft_ui.robot.sim.world import (
    board_texture,
    fixture_body_name,
    latch_name,
    scene_xml,
)
from craft_ui.robot.yumi.model import HOME_RAD, tool_down_rotation

Array = npt.NDArray[np.float64]


READY_TCP_ROBOT_M: dict[Arm, tuple[float, float, float]] = {
    "right": (0.30, -0.34, 0.20),
    "left": (0.30, 0.34, 0.20),
}
"""Where each arm parks its TCP (robot frame, tool down) when the scene is built: beside the
board, out of the overhead camera's view of the cable."""


TAUT_CAGE_LOAD_N = 8.0
"""A cage the cable presses with more than this (summed over its walls) holds it taut: a
cable sliding through bears a few newtons (2–5 N on a lead wrapping a peg), a bight pulled
across the tunnel 10–30 N before it slid out."""

TAUT_SUBSTEPS = 2
"""How many shorter steps replace one physics step while a cage is pulled taut."""


def park_position(board: Board, arm: Arm) -> Array:
    """Where an arm parks its TCP (:data:`READY_TCP_ROBOT_M`) in the board frame."""
    return np.asarray(board.placement.board_from_robot(READY_TCP_ROBOT_M[arm]), dtype=np.float64)


# --------------------------------------------------------------------------------------
# Scene


@dataclasses.dataclass
class SimScene:
    """A built simulation: the compiled model and its data, the indices into them, and the
    named operations everything else uses instead of indexing the data. Mutable by design (it is the simulator state); guard it with ``lock`` when several
    threads touch it.

    Attributes:
        board: the board it was built from.
        seed: the seed of the cable's initial lay.
        gripper: the gripper kind.
        config: numerical settings.
        cage: the cages' geometry and friction.
        model, data: MuJoCo's.
        ik: per-arm IK on robot-only models (same base pose as in the scene).
        n_vertices: cable vertices (segments + 1), F0's end first.
    """

    board: Board
    seed: int
    gripper: str
    config: SimConfig
    cage: grip.CageSpec
    model: Any
    data: Any
    ik: dict[Arm, ArmIk]
    n_vertices: int
    lock: threading.RLock = dataclasses.field(default_factory=threading.RLock)
    arm_qpos_adr: dict[Arm, npt.NDArray[np.int64]] = dataclasses.field(default_factory=dict)
    arm_dof_adr: dict[Arm, npt.NDArray[np.int64]] = dataclasses.field(default_factory=dict)
    arm_act: dict[Arm, npt.NDArray[np.int64]] = dataclasses.field(default_factory=dict)
    tcp_site: dict[Arm, int] = dataclasses.field(default_factory=dict)
    mocap: dict[Arm, int] = dataclasses.field(default_factory=dict)
    cage_body: dict[Arm, int] = dataclasses.field(default_factory=dict)
    cage_qpos_adr: dict[Arm, int] = dataclasses.field(default_factory=dict)
    cage_dof_adr: dict[Arm, int] = dataclasses.field(default_factory=dict)
    jaw_act: dict[Arm, int] = dataclasses.field(default_factory=dict)
    jaw_qpos_adr: dict[Arm, int] = dataclasses.field(default_factory=dict)
    pinch_eq: dict[Arm, int] = dataclasses.field(default_factory=dict)
    jaw_geom: dict[Arm, int] = dataclasses.field(default_factory=dict)
    latch_eq: dict[int, int] = dataclasses.field(default_factory=dict)
    fixture_body: dict[int, int] = dataclasses.field(default_factory=dict)
    vertex_body: npt.NDArray[np.int64] = dataclasses.field(
        default_factory=lambda: np.zeros(0, dtype=np.int64)
    )
    overhead_cam: int = -1
    cage_geoms: dict[Arm, npt.NDArray[np.int64]] = dataclasses.field(default_factory=dict)
    """Each arm's cage geoms (its walls and jaw): what the cable bears on when caged."""
    fine_steps: int = 0
    """Physics steps taken in shorter steps because a cage was pulled taut (see :meth:`step`)."""
    park_q_rad: dict[Arm, Array] = dataclasses.field(default_factory=dict)
    """Each arm's joints at its parking pose as the scene was built: where the lay keeps
    the cable out of the arm's shadow (:mod:`craft_ui.robot.sim.lay`)."""

    # -- reading ------------------------------------------------------------------------

    def cable_xyz(self) -> Array:
        """The cable centreline in the board frame, (N, 3), F0's end first."""
        return np.array(self.data.flexvert_xpos[: self.n_vertices], dtype=float)

    def tcp_pose(self, arm: Arm) -> tuple[Array, Array]:
        """The simulated arm's TCP position and rotation in the board frame."""
        sid = self.tcp_site[arm]
        return self.data.site_xpos[sid].copy(), self.data.site_xmat[sid].reshape(3, 3).copy()

    def cage_pose(self, arm: Arm) -> tuple[Array, Array]:
        """The cage body's position and rotation in the board frame."""
        b = self.cage_body[arm]
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def arm_q(self, arm: Arm) -> Array:
        """An arm's simulated joint angles (physical order)."""
        return self.data.qpos[self.arm_qpos_adr[arm]].copy()

    @property
    def time_s(self) -> float:
        """Simulated time since the model was built, seconds."""
        return float(self.data.time)

    def jaw_opening_m(self, arm: Arm) -> float:
        """How far an arm's jaw is slid out (0: closed; ``cage.jaw_travel_m``: open)."""
        return float(self.data.qpos[self.jaw_qpos_adr[arm]])

    def arm_command(self, arm: Arm) -> Array:
        """An arm's joint servo targets as last commanded (physical order, radians)."""
        return np.array(self.data.ctrl[self.arm_act[arm]], dtype=float)

    def connector_latches(self) -> tuple[int, ...]:
        """The fixtures (connectors other than F0) that can latch the free end."""
        return tuple(self.latch_eq)

    def _pinch_reach_m(self) -> float:
        """How far along the tunnel a pinched vertex may lie from the jaws' centre and still
        count as held (half an element past the tunnel's half width)."""
        return self.cage.inner_m / 2.0 + 0.002 + self.config.segment_m / 2.0

    def holds_cable(self, arm: Arm) -> bool:
        """Whether the cable passes through the closed tunnel of an arm's cage; for a pinch,
        whether the pinched point of the cable is still in the jaws (the cable may fold at
        a pinch and leave the tunnel on the side it came in, held all the same)."""
        lim = self.cage.inner_m / 2.0 + 0.002
        with self.lock:
            if self.data.qpos[self.jaw_qpos_adr[arm]] > 0.5 * self.cage.jaw_travel_m:
                return False
            p, R = self.cage_pose(arm)
            eq = self.pinch_eq[arm]
            if self.data.eq_active[eq]:
                # The pinch pulls the vertex nearest the jaws (at most half an element away
                # along the tunnel when it is made) to their centre.
                pinned = (self.data.xpos[int(self.model.eq_obj2id[eq])] - p) @ R
                along = self._pinch_reach_m()
                return bool(abs(pinned[0]) <= along and np.all(np.abs(pinned[1:]) <= lim))
            local = (self.cable_xyz() - p) @ R
        x = local[:, 0]
        for k in range(len(local) - 1):
            if (x[k] <= 0.0 < x[k + 1]) or (x[k + 1] <= 0.0 < x[k]):
                t = x[k] / (x[k] - x[k + 1])
                q = local[k] + t * (local[k + 1] - local[k])
                if abs(q[1]) <= lim and abs(q[2]) <= lim:
                    return True
        return False

    # -- writing ------------------------------------------------------------------------

    def follow_tcp(self) -> None:
        """Put each cage's mocap target on its arm's TCP (the arm–cage coupling)."""
        for arm in ARMS:
            sid = self.tcp_site[arm]
            mid = self.mocap[arm]
            self.data.mocap_pos[mid] = self.data.site_xpos[sid]
            mujoco.mju_mat2Quat(self.data.mocap_quat[mid], self.data.site_xmat[sid])

    def cage_load_n(self) -> float:
        """The largest normal force (N) the cable bears on one arm's cage now."""
        ncon = int(self.data.ncon)
        if ncon == 0:
            return 0.0
        geoms = np.stack([self.data.contact.geom1[:ncon], self.data.contact.geom2[:ncon]], axis=1)
        load = dict.fromkeys(ARMS, 0.0)
        force = np.zeros(6)
        for arm in ARMS:
            for i in np.flatnonzero(np.isin(geoms, self.cage_geoms[arm]).any(axis=1)):
                mujoco.mj_contactForce(self.model, self.data, int(i), force)
                load[arm] += abs(float(force[0]))
        return max(load.values())

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps, the cages following the arms.

        While the cable bears on a cage with more than :data:`TAUT_CAGE_LOAD_N` (a cage
        pulling a bight, both stretches bent over its mouths), the ``n`` steps are taken as
        :data:`TAUT_SUBSTEPS` times as many steps that short: at the full step the taut
        cable sinks into a wall's end at the mouth until the contact normal flips to the
        end face and the 2 cm element slides out round the corner, out of a closed tunnel
        no real cable leaves. The constraints keep their softness (their time constants
        are the model's), so a run that never pulls a cage taut steps as before.

        Raises:
            SimError: the physics diverged (MuJoCo's bad-acceleration warning fired).
        """
        ts = float(self.model.opt.timestep)
        fine = self.cage_load_n() > TAUT_CAGE_LOAD_N
        if fine:
            self.fine_steps += n
            self.model.opt.timestep = ts / TAUT_SUBSTEPS
        try:
            for _ in range(n * TAUT_SUBSTEPS if fine else n):
                self.follow_tcp()
                mujoco.mj_step(self.model, self.data)
        finally:
            self.model.opt.timestep = ts
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise SimError(
                "the physics diverged (MuJoCo bad-acceleration warning); try a smaller timestep_s"
            )

    def forward(self) -> None:
        """Recompute positions and contacts from ``data.qpos`` without stepping time (after
        writing state directly; call under :attr:`lock`)."""
        mujoco.mj_forward(self.model, self.data)

    def command_arm(self, arm: Arm, q_ctrl_rad: npt.ArrayLike) -> None:
        """Set an arm's joint servo targets (physical order, radians)."""
        with self.lock:
            self.data.ctrl[self.arm_act[arm]] = q_ctrl_rad

    def end_stretch_in_tunnel(self, arm: Arm, from_end_m: float) -> int | None:
        """The free cable vertex about ``from_end_m`` from the free end (within one element
        of it) that lies in ``arm``'s tunnel, nearest the tunnel's centre; None where that
        stretch of cable is not in the tunnel (the test :meth:`holds_cable` makes of a
        pinched vertex)."""
        lim = self.cage.inner_m / 2.0 + 0.002
        with self.lock:
            m = self.model
            p, R = self.cage_pose(arm)
            cable = self.cable_xyz()
            s = arc_lengths(cable)
            local = (cable - p) @ R
            inside = (
                (np.abs((s[-1] - s) - from_end_m) <= self.config.segment_m)
                & (np.abs(local[:, 0]) <= lim + self.config.segment_m / 2.0)
                & np.all(np.abs(local[:, 1:]) <= lim, axis=1)
            )
            best: int | None = None
            for k in np.flatnonzero(inside):
                body = int(self.vertex_body[k])
                if body <= 0 or m.body_jntnum[body] != 3:
                    continue
                if best is None or np.linalg.norm(local[k]) < np.linalg.norm(local[best]):
                    best = int(k)
            return best

    def pinch(self, arm: Arm, from_end_m: float | None = None, *, past: bool = False) -> bool:
        """Pin the free cable vertex nearest an arm's cage to the cage (a ``grip``); False
        where no vertex is free to pin.

        ``from_end_m``: the grip takes the cable this far from its free end; where that
        stretch is in the tunnel its vertex is pinned (:meth:`end_stretch_in_tunnel`), not
        the nearest: where the tail lies across another stretch of the cable, that one may
        pass closer to the tunnel's centre, and pinning it carried a mid-cable point to the
        socket, the end left behind.

        ``past``: the vertex at or past the point of the cable in the jaws (away from F0,
        :func:`pinch_vertex`), so the pinch never holds less cable from F0 than where the
        jaws closed (the nearest vertex can be half an element nearer F0); the nearest where
        that one lies too far along for the hold, a few millimetres short at most."""
        with self.lock:
            m, d = self.model, self.data
            p_cage, _ = self.cage_pose(arm)
            cable = self.cable_xyz()
            order = np.argsort(np.linalg.norm(cable - p_cage, axis=1))
            if past:
                k = pinch_vertex(cable, p_cage)
                # Only as far as the hold reaches (holds_cable): the jaws pull it in.
                if float(np.linalg.norm(cable[k] - p_cage)) < self._pinch_reach_m() - 0.001:
                    order = np.concatenate([[k], order[order != k]])
            if from_end_m is not None:
                k_end = self.end_stretch_in_tunnel(arm, from_end_m)
                if k_end is not None:
                    order = np.concatenate([[k_end], order])
            for k in order:
                body = int(self.vertex_body[k])
                if body > 0 and m.body_jntnum[body] == 3:
                    break
            else:
                return False
            eq = self.pinch_eq[arm]
            m.eq_obj2id[eq] = body
            # Both anchors at the origins: the pinch pulls the nearest vertex (at most half an
            # element away) to the tunnel's centre, where the jaws squeeze it. Anchoring it
            # where it happened to be would pin a point outside the short tunnel, about which
            # a loaded cable could lever itself out.
            m.eq_data[eq, :] = 0.0
            d.eq_active[eq] = 1
            return True

    def unpinch(self, arm: Arm) -> None:
        """Let go of a pinched cable vertex (the jaws stay as they are)."""
        with self.lock:
            self.data.eq_active[self.pinch_eq[arm]] = 0

    def render_overhead_camera(
        self, width: int, height: int, fovy_deg: float, *, show_robot: bool
    ) -> npt.NDArray[np.uint8]:
        """The overhead camera's image at field of view ``fovy_deg`` (see
        :func:`craft_ui.robot.sim.render.render_overhead`).

        Raises:
            SimError: no offscreen OpenGL.
        """
        with (
            self.lock,
            self._overhead_view(width, height, fovy_deg, show_robot=show_robot) as renderer,
        ):
            return np.asarray(renderer.render(), dtype=np.uint8).copy()

    def robot_pixels_overhead(
        self, width: int, height: int, fovy_deg: float
    ) -> npt.NDArray[np.bool_]:
        """Where the arms and their grippers lie in the overhead camera's image at
        ``fovy_deg``: their geometry at their present poses, drawn into the camera (a
        segmentation render), what a real cell would get by projecting the robot model at
        its measured joint angles. Pixels where the cable lies over a gripper are not
        included.

        Raises:
            SimError: no offscreen OpenGL.
        """
        with self.lock:
            with self._overhead_view(width, height, fovy_deg, show_robot=True) as renderer:
                renderer.enable_segmentation_rendering()
                try:
                    seg = np.asarray(renderer.render()).copy()
                finally:
                    renderer.disable_segmentation_rendering()
            robot = self._robot_geoms()
        ids, kinds = seg[:, :, 0], seg[:, :, 1]
        is_geom = (kinds == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
        return is_geom & robot[np.clip(ids, 0, len(robot) - 1)]

    @contextlib.contextmanager
    def _overhead_view(
        self, width: int, height: int, fovy_deg: float, *, show_robot: bool
    ) -> Iterator[Any]:
        """A renderer holding the overhead camera's view at ``fovy_deg`` (call under
        :attr:`lock`); whatever fails while it draws is the missing offscreen OpenGL, a
        SimError."""
        self.model.cam_fovy[self.overhead_cam] = fovy_deg
        try:
            renderer = _renderer(self, width, height)
            opt = mujoco.MjvOption()
            opt.geomgroup[1] = 1 if show_robot else 0
            renderer.update_scene(self.data, camera=self.overhead_cam, scene_option=opt)
            yield renderer
        except Exception as err:  # GL context creation fails in many ways
            raise SimError(
                f"offscreen rendering failed ({type(err).__name__}: {err}); set MUJOCO_GL=egl "
                "(or osmesa) before starting, with Mesa's EGL installed"
            ) from None

    def _robot_geoms(self) -> npt.NDArray[np.bool_]:
        # The arms are visual group 1; the cages and their jaws are bodies of their own
        # (free-floating, driven by a weld), found by their root body.
        cages = np.array(list(self.cage_body.values()), dtype=np.int64)
        root = np.asarray(self.model.body_rootid)[np.asarray(self.model.geom_bodyid)]
        return (np.asarray(self.model.geom_group) == 1) | np.isin(root, cages)

    def set_jaw(self, arm: Arm, *, open_: bool) -> None:
        """Command an arm's jaw open or closed (call under :attr:`lock`).

        An open jaw touches nothing: slid out, its plate lies under the board surface beside
        the cage, under any cable lying there, and would lift that cable as the gripper rises
        (a real jaw opens beside the cable, not under the board). It touches the cable again
        from the moment it is told to close, so it scoops up the cable as it slides in."""
        self.data.ctrl[self.jaw_act[arm]] = self.cage.jaw_travel_m if open_ else 0.0
        g = self.jaw_geom[arm]
        bit = 0 if open_ else grip.CAGE_CONTACT_BIT
        self.model.geom_contype[g] = bit
        self.model.geom_conaffinity[g] = bit

    def latch(self, fixture_id: int) -> None:
        """Latch the cable's free end where it is in a connector's socket, as a plug snaps in
        (call under :attr:`lock`)."""
        eq = self.latch_eq[fixture_id]
        b = self.fixture_body[fixture_id]
        R = self.data.xmat[b].reshape(3, 3)
        end = self.data.xpos[int(self.vertex_body[-1])]
        self.model.eq_data[eq, :] = 0.0
        self.model.eq_data[eq, 0:3] = R.T @ (end - self.data.xpos[b])
        self.data.eq_active[eq] = 1

    def set_arm_q(self, arm: Arm, q_rad: npt.ArrayLike) -> None:
        """Teleport an arm (used only while building the scene) and its cage."""
        q = np.asarray(q_rad, dtype=float)
        self.data.qpos[self.arm_qpos_adr[arm]] = q
        self.data.qvel[self.arm_dof_adr[arm]] = 0.0
        self.data.ctrl[self.arm_act[arm]] = q
        mujoco.mj_kinematics(self.model, self.data)
        p, R = self.tcp_pose(arm)
        adr = self.cage_qpos_adr[arm]
        self.data.qpos[adr : adr + 3] = p
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, R.ravel())
        self.data.qpos[adr + 3 : adr + 7] = quat
        self.follow_tcp()
        self.forward()


def build_scene(
    board: Board,
    seed: int = 0,
    *,
    gripper: str = "craft",
    config: SimConfig | None = None,
    settle: bool = True,
    lay_xy_m: npt.ArrayLike | None = None,
) -> SimScene:
    """Build the simulation of a board: fixtures, the cable laid along
    ``seeded_lay(board, seed)`` (:mod:`craft_ui.robot.sim.lay`), the robot parked beside the
    board with open grippers.

    Args:
        board: the board (its placement puts the robot; its cable sets length and radius).
        seed: seed of the cable's random lay; the same seed gives the same scene.
        gripper: ``craft`` (roller jaws, low friction) or ``caging`` (plain jaws).
        config: numerical settings (:class:`SimConfig` defaults when None).
        settle: let the laid cable settle for ``config.settle_s`` before returning.
        lay_xy_m: lay the cable along this polyline (board frame, F0 first; a traced
            cable, carried on straight to the cable's length) instead of the seeded lay.

    Raises:
        SimError: the cable does not fit the board, or a parking pose is out of reach.
        ParamError: an unknown gripper kind or a bad setting.
    """
    config = config or SimConfig()
    spec = grip.cage_spec(gripper, config.gripper_friction_scale)
    from PIL import Image

    with tempfile.TemporaryDirectory(prefix="craft_ui_scene_") as tmp:
        tex = os.path.join(tmp, "board.png")
        Image.fromarray(board_texture(board)).save(tex)
        xml, n_vertices = scene_xml(board, gripper, config, texture_path=tex)
        try:
            model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as err:
            raise SimError(f"the scene of board '{board.name}' does not compile: {err}") from None
    data = mujoco.MjData(model)
    T = board.placement.T_robot_board
    base_pos = -T[:3, :3].T @ T[:3, 3]
    base_yaw = -math.radians(board.placement.yaw_deg)
    iks: dict[Arm, ArmIk] = {
        arm: ArmIk(arm, base_pos=base_pos, base_yaw_rad=base_yaw) for arm in ARMS
    }
    sc = SimScene(
        board=board,
        seed=seed,
        gripper=gripper,
        config=config,
        cage=spec,
        model=model,
        data=data,
        ik=iks,
        n_vertices=n_vertices,
    )
    _index(sc)
    lay = seeded_lay(board, seed) if lay_xy_m is None else given_lay(board, lay_xy_m)
    _lay_cable(sc, lay)
    for arm in ARMS:
        p_board = park_position(board, arm)
        res = iks[arm].solve(p_board, tool_down_rotation(0.0), HOME_RAD[arm], max_iters=400)
        if not res.ok:
            raise SimError(
                f"the {arm} arm cannot reach its parking pose; check the board placement"
            )
        iks[arm].set_posture(res.q_rad)
        sc.park_q_rad[arm] = np.asarray(res.q_rad, dtype=np.float64).copy()
        sc.set_arm_q(arm, res.q_rad)
        sc.set_jaw(arm, open_=True)
        data.qpos[sc.jaw_qpos_adr[arm]] = spec.jaw_travel_m
    mujoco.mj_forward(model, data)
    if settle:
        sc.step(round(config.settle_s / config.timestep_s))
    return sc


PINCH_TOLERANCE_M = 0.002
"""A pinch ``past`` the jaws' point may hold a vertex this much nearer F0 than that point."""


def pinch_vertex(cable: Array, p: Array) -> int:
    """The vertex of ``cable`` (N, 3), F0 first, at or past (away from F0) its point
    nearest ``p``, within :data:`PINCH_TOLERANCE_M`.

    A pinch holds one vertex of the simulated cable, elements
    :attr:`~craft_ui.robot.sim.config.SimConfig.segment_m` apart, pulled to the jaws'
    centre; the nearest vertex can lie half an element nearer F0 than the point the jaws
    closed on. For G_F's initial grasp that is cable taken from the stretch its carry to M
    lifts out of F0's exit: with F1 about 9 cm from F0 the plan leaves G_F only millimetres
    more than that lift takes, and a pinch a centimetre short pulls the cable taut against
    the connector and tears it out of the jaws. The vertex past the point gives G_F at
    least the cable the plan gives it, as a real gripper holds the cable where its jaws
    close."""
    seg = np.diff(cable, axis=0)
    length2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12)
    t = np.clip(np.einsum("ij,ij->i", p - cable[:-1], seg) / length2, 0.0, 1.0)
    foot = cable[:-1] + t[:, None] * seg
    j = int(np.argmin(np.linalg.norm(foot - p, axis=1)))
    s = arc_lengths(cable)
    at = float(s[j]) + float(t[j]) * math.sqrt(float(length2[j]))
    k = int(np.searchsorted(s, at - PINCH_TOLERANCE_M, side="left"))
    return min(k, len(cable) - 1)


def _index(sc: SimScene) -> None:
    m = sc.model

    def jid(name: str) -> int:
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

    def aid(name: str) -> int:
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    for arm in ARMS:
        joints = [jid(yumi.joint_name(arm, k)) for k in range(7)]
        sc.arm_qpos_adr[arm] = np.array([m.jnt_qposadr[j] for j in joints], dtype=np.int64)
        sc.arm_dof_adr[arm] = np.array([m.jnt_dofadr[j] for j in joints], dtype=np.int64)
        sc.arm_act[arm] = np.array(
            [aid(f"act_{yumi.joint_name(arm, k)}") for k in range(7)], dtype=np.int64
        )
        sc.tcp_site[arm] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, yumi.tcp_site_name(arm))
        tb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, grip.cage_target_name(arm))
        sc.mocap[arm] = int(m.body_mocapid[tb])
        sc.cage_body[arm] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, grip.cage_body_name(arm))
        free = jid(f"cage_free_{yumi.ARM_SUFFIX[arm]}")
        sc.cage_qpos_adr[arm] = int(m.jnt_qposadr[free])
        sc.cage_dof_adr[arm] = int(m.jnt_dofadr[free])
        sc.jaw_act[arm] = aid(f"act_jaw_{yumi.ARM_SUFFIX[arm]}")
        sc.jaw_qpos_adr[arm] = int(m.jnt_qposadr[jid(grip.jaw_joint_name(arm))])
        sc.pinch_eq[arm] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, grip.pinch_name(arm))
        sc.jaw_geom[arm] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, grip.jaw_geom_name(arm))
        body = np.asarray(m.geom_bodyid)
        parent = np.asarray(m.body_parentid)[body]
        cb = sc.cage_body[arm]
        sc.cage_geoms[arm] = np.flatnonzero((body == cb) | (parent == cb)).astype(np.int64)
    for f in sc.board.fixtures:
        sc.fixture_body[f.id] = mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_BODY, fixture_body_name(f.id)
        )
        eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, latch_name(f.id))
        if eq >= 0:
            sc.latch_eq[f.id] = eq
    sc.vertex_body = np.array(m.flex_vertbodyid[: sc.n_vertices], dtype=np.int64)
    sc.overhead_cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "overhead")


def _lay_cable(sc: SimScene, lay_xy: Array) -> None:
    """Displace the straight flexcomp's vertices onto the lay (resampled at the element length)."""
    m, d = sc.model, sc.data
    mujoco.mj_kinematics(m, d)
    s = arc_lengths(lay_xy)
    L = sc.board.cable.length_m
    targets_s = np.linspace(0.0, min(L, float(s[-1])), sc.n_vertices)
    xy = np.stack(
        [np.interp(targets_s, s, lay_xy[:, 0]), np.interp(targets_s, s, lay_xy[:, 1])], axis=1
    )
    z = sc.board.cable.radius_m
    for i in range(sc.n_vertices):
        b = int(sc.vertex_body[i])
        if b <= 0 or m.body_jntnum[b] != 3:
            continue  # pinned vertices have no body
        parent = int(m.body_parentid[b])
        R_parent = d.xmat[parent].reshape(3, 3)
        ref = d.xpos[b].copy()
        delta = R_parent.T @ (np.array([xy[i, 0], xy[i, 1], z]) - ref)
        j0 = int(m.body_jntadr[b])
        for k in range(3):
            axis = m.jnt_axis[j0 + k]
            d.qpos[m.jnt_qposadr[j0 + k]] = float(axis @ delta)
    mujoco.mj_kinematics(m, d)


class _ThreadRenderers(threading.local):
    """This thread's offscreen renderers, by (model id, width, height)."""

    def __init__(self) -> None:
        self.by_key: dict[tuple[int, int, int], Any] = {}


_PER_THREAD = _ThreadRenderers()
_RENDERERS_PER_THREAD = 4


def _renderer(sc: SimScene, width: int, height: int) -> Any:
    # A GL context belongs to the thread that made it current: each thread keeps its own
    # renderers (thread-local, so a thread that reuses a dead one's ident starts afresh) and
    # only ever closes its own; closing another thread's made it current here, EGL_BAD_ACCESS.
    cache = _PER_THREAD.by_key
    key = (id(sc.model), width, height)
    r = cache.get(key)
    if r is None:
        if len(cache) >= _RENDERERS_PER_THREAD:
            for old in cache.values():
                old.close()
            cache.clear()
        r = mujoco.Renderer(sc.model, height, width)
        cache[key] = r
    return r
