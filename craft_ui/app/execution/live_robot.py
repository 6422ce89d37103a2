"""The run drawn live under ``/execution``: the robot at its measured joints, the cable as
the backend reports it, and a status marker per route item."""

from __future__ import annotations

import itertools
import logging
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.planner.plan import ARMS
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import RobotState

from .views import ExecutionView, item_at, item_fixtures

if TYPE_CHECKING:
    import viser

log = logging.getLogger(__name__)


class LiveRobot:
    """The YuMi drawn from measured joints under ``/execution/robot``.

    Uses the simulator's model geometry (one mesh per geom, posed by MuJoCo's forward
    kinematics) when MuJoCo and the model are available; otherwise a stick figure through
    the joint origins from :mod:`craft_ui.robot.yumi_kinematics`.
    """

    def __init__(self, scene: viser.SceneApi, root: str = "/execution/robot") -> None:
        self.scene = scene
        self.root = root
        self._mj: Any = None
        self._handles: list[Any] = []
        self._qadr: dict[str, list[int]] = {}
        self._last_q: tuple[float, ...] | None = None
        self._visible = False
        try:
            self._build_mujoco()
        except Exception as err:  # no MuJoCo or no model: draw sticks
            log.info("live robot drawn as sticks: %s", err)
            self._mj = None

    def _build_mujoco(self) -> None:
        import mujoco as _mujoco

        from craft_ui.app.robot_model import geom_mesh
        from craft_ui.robot.sim import yumi

        mujoco: Any = _mujoco
        frag = yumi.yumi_mjcf()
        xml = (
            '<mujoco model="yumi_live"><compiler angle="radian"/>'
            f"<worldbody>{frag.worldbody}</worldbody></mujoco>"
        )
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        for arm in frag.arms:
            adr = []
            for k in range(7):
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, yumi.joint_name(arm, k))
                adr.append(int(model.jnt_qposadr[jid]) if jid >= 0 else -1)
            self._qadr[arm] = adr
        self._mj = (mujoco, model, data)
        for g in range(model.ngeom):
            mesh = geom_mesh(int(model.geom_type[g]), model.geom_size[g], mujoco)
            if mesh is None:
                self._handles.append(None)
                continue
            rgba = model.geom_rgba[g]
            self._handles.append(
                self.scene.add_mesh_simple(
                    f"{self.root}/g{g}",
                    np.asarray(mesh.vertices, np.float32),
                    np.asarray(mesh.faces, np.int32),
                    color=(int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255)),
                    flat_shading=False,
                    visible=False,
                )
            )

    def update(self, robot: RobotState | None) -> None:
        """Pose the robot at ``robot``'s joints; hide it when None."""
        if robot is None:
            if self._visible:
                self._set_visible(False)
            return
        q_all = tuple(v for arm in ARMS for v in robot.arms[arm].joints_rad)
        if q_all == self._last_q and self._visible:
            return
        self._last_q = q_all
        if self._mj is None:
            self._draw_sticks(robot)
        else:
            self._pose_mujoco(robot)
        if not self._visible:
            self._set_visible(True)

    def _set_visible(self, visible: bool) -> None:
        self._visible = visible
        for h in self._handles:
            if h is not None:
                h.visible = visible

    def _pose_mujoco(self, robot: RobotState) -> None:
        mujoco, model, data = self._mj
        for arm, adr in self._qadr.items():
            q = robot.arms[arm].joints_rad  # type: ignore[index]
            for a, v in zip(adr, q, strict=True):
                if a >= 0:
                    data.qpos[a] = v
        mujoco.mj_kinematics(model, data)
        quat = np.empty(4)
        for g, h in enumerate(self._handles):
            if h is None:
                continue
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            h.position = tuple(float(v) for v in data.geom_xpos[g])
            h.wxyz = tuple(float(v) for v in quat)

    def _draw_sticks(self, robot: RobotState) -> None:
        segments = []
        for arm in ARMS:
            frames = yk.joint_frames(arm, robot.arms[arm].joints_rad)
            pts = [f[:3, 3] for f in frames]
            segments.extend(np.stack([a, b]) for a, b in itertools.pairwise(pts))
        h = self.scene.add_line_segments(
            f"{self.root}/sticks",
            np.asarray(segments, np.float32),
            colors=(60, 60, 70),
            thickness=0.02,
        )
        self._handles = [h]


def _status_color(routed: bool | None, current: bool) -> tuple[int, int, int]:
    if routed is True:
        return (40, 170, 70)
    if routed is False:
        return (220, 40, 40)
    return (240, 170, 30) if current else (150, 150, 150)


class ExecutionScene:
    """Mirrors an :class:`ExecutionView` into the 3-D scene: the live robot (the plan
    preview's robot at ``home_robot`` is hidden while it shows), the cable, the route
    items' status markers, before a run that starts with one the TCP paths of the move to
    the ready pose (orange), and the rehearsal's simulated cable at the timeline's step
    (violet). Only what changed since the last draw is sent."""

    def __init__(self, scene: viser.SceneApi, home_robot: str = "/robot") -> None:
        self.scene = scene
        self.home_robot = home_robot
        self.robot = LiveRobot(scene)
        self._status_nodes: dict[int, Any] = {}
        self._cable: Any = None
        self._ready_nodes: list[Any] = []
        self._predicted: Any = None
        self._last: dict[str, Any] = {}

    def draw(self, view: ExecutionView, board: Board) -> None:
        connected = view.connection == "connected"
        self.robot.update(view.robot if connected else None)
        self._draw_home_robot(visible=not connected or view.robot is None)
        self._draw_cable(view, board)
        self._draw_item_status(view, board)
        self._draw_ready_move(view)

    def draw_predicted_cable(
        self, cable_xyz_m: npt.NDArray[np.float64] | None, board: Board
    ) -> None:
        """The rehearsal's simulated cable at the timeline's step (violet), or none."""
        key = None if cable_xyz_m is None else id(cable_xyz_m)
        if self._last.get("predicted") == key:
            return
        self._last["predicted"] = key
        if self._predicted is not None:
            self._predicted.remove()
            self._predicted = None
        if cable_xyz_m is None:
            return
        pts = board.placement.robot_from_board(cable_xyz_m)
        self._predicted = self.scene.add_spline_catmull_rom(
            "/execution/rehearsal/cable", pts, color=(140, 70, 230), thickness=0.004
        )

    def _draw_ready_move(self, view: ExecutionView) -> None:
        """The TCPs' paths of the move to the ready pose the next run starts with."""
        move = view.ready_move if view.connection == "connected" else None
        key = None if move is None else id(move)
        if self._last.get("ready") == key:
            return
        self._last["ready"] = key
        for h in self._ready_nodes:
            h.remove()
        self._ready_nodes = []
        if move is None:
            return
        for arm, path in move.tcp_path_robot_m.items():
            pts = np.asarray(path, dtype=np.float32)
            if len(pts) < 2:
                continue
            self._ready_nodes.append(
                self.scene.add_line_segments(
                    f"/execution/ready_move/{arm}",
                    np.stack([pts[:-1], pts[1:]], axis=1),
                    colors=(245, 130, 20),
                    thickness=0.004,
                )
            )

    def _draw_home_robot(self, *, visible: bool) -> None:
        if self._last.get("home_visible") == visible:
            return
        handle = self.scene.get_handle_by_name(self.home_robot)
        if handle is not None:
            handle.visible = visible
            self._last["home_visible"] = visible

    def _draw_cable(self, view: ExecutionView, board: Board) -> None:
        robot = view.robot
        cable = robot.cable_xyz_m if robot is not None and view.connection == "connected" else None
        if cable is None:
            if self._cable is not None:
                self._cable.remove()
                self._cable = None
            return
        key = (cable.shape, float(cable.sum()))
        if self._last.get("cable") == key:
            return
        self._last["cable"] = key
        pts = board.placement.robot_from_board(cable)
        self._cable = self.scene.add_spline_catmull_rom(
            "/execution/cable", pts, color=(30, 90, 230), thickness=0.005
        )

    def _draw_item_status(self, view: ExecutionView, board: Board) -> None:
        sup, plan = view.supervisor, view.plan
        if sup is None or plan is None:
            for h in self._status_nodes.values():
                h.remove()
            self._status_nodes.clear()
            self._last.pop("item_status", None)
            return
        current = item_at(plan, sup.next_step)
        key = (id(plan), sup.item_routed, current)
        if self._last.get("item_status") == key:
            return
        self._last["item_status"] = key
        fixture_of = item_fixtures(plan)
        for k, routed in enumerate(sup.item_routed, start=1):
            fid = fixture_of.get(k)
            if fid is None or fid not in board.fixtures:
                continue
            x, y = board.xy_of(fid)
            h = board.geometry_of(fid).height_m
            xyz = board.placement.robot_from_board((float(x), float(y), h + 0.03))
            self._status_nodes[k] = self.scene.add_icosphere(
                f"/execution/status/item{k}",
                radius=0.008,
                color=_status_color(routed, k == current),
                position=np.asarray(xyz, dtype=float),
            )
