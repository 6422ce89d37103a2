"""Scene drawing: turns :class:`~craft_ui.app.state.AppState` snapshots into viser nodes.

:class:`SceneView` only draws. :meth:`SceneView.draw` compares the new snapshot with the
one it drew last and touches only the parts that changed (one fixture added redraws one
fixture), inside ``server.atomic()`` so a change lands in the browser in one piece.

Scene tree (world = robot frame, metres)::

    /robot/<body>          the YuMi (the simulator's model), at home or at the current
                           step's joints once the arms' IK along the plan is solved
    /board                 the board frame, at ``board.placement``
      /plate | /raw_photo  board texture (photo warped through H, or the drawn hole grid);
                           the raw photo while calibrating
      /fixtures/f<id>      one group per fixture, with its label
      /selection           ring round the selected fixture
      /route/flat, /route/3d   the desired route over the photo and at cable height
      /trace               the traced cable and the chosen grasp points
      /plan/<arm>/...      waypoints per arm, pose frames; /plan_current (the one label)
      /calib               calibration references and the pending click
    /execution             reserved for the execution panel
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
import viser

from craft_ui.board import Board, Fixture
from craft_ui.planner import Plan

from .arm_preview import ArmPose
from .board_view import (
    RAW_PHOTO_WXYZ,
    PlateExtent,
    drawn_plate_texture,
    plate_extent,
    points_to_segments,
    raw_photo_geometry,
    route_direction_marks,
    route_path_xy,
    warp_photo_to_board,
    yaw_to_wxyz,
)
from .meshes import FIXTURE_RGB, fixture_mesh, ring_mesh
from .reach import reach_outline
from .robot_model import YumiModel
from .state import AppState
from .step_words import step_label

ARM_RGB: dict[str, tuple[int, int, int]] = {"left": (40, 110, 235), "right": (235, 70, 50)}
ROUTE_RGB = (250, 200, 0)
TRACE_RGB = (20, 200, 220)
ROUTE_LIFT_M = 0.0008
"""The flat route is drawn just above the plate, so it is never hidden inside it."""


RAW_PHOTO_MAX_PX = 2048
"""The raw photo is sent to the browser at most this large (viser maps pixels by their
fraction of the image, so the pixel ↔ board map does not change)."""


def _display_size(rgb: np.ndarray) -> np.ndarray:
    h, w = rgb.shape[:2]
    k = RAW_PHOTO_MAX_PX / max(h, w)
    if k >= 1.0:
        return rgb
    return cv2.resize(rgb, (round(w * k), round(h * k)), interpolation=cv2.INTER_AREA)


def _reach_key(s: AppState) -> tuple[object, ...]:
    return (s.board.grid, s.board.placement, s.board.workspace)


def _calib_key(s: AppState) -> tuple[object, ...]:
    return (s.calib_points, s.calib_pending_uv, s.calib_fit, s.mode, s.board.grid)


def _plate_key(s: AppState) -> tuple[object, ...]:
    return (s.board.grid, s.photo, s.board.camera, s.mode)


@dataclasses.dataclass
class _CurrentStep:
    """The current step's marker nodes, moved in place as the timeline moves."""

    rgb: tuple[int, int, int]
    frame: viser.FrameHandle
    jaws: tuple[viser.BoxHandle, ...]
    label: viser.LabelHandle


class SceneView:
    """Draws snapshots into a viser scene (the server's, so every browser sees the same)."""

    def __init__(
        self,
        server: viser.ViserServer,
        *,
        robot: YumiModel | None = None,
        on_fixture_drag: Callable[[int, Any], None] | None = None,
    ) -> None:
        self.server = server
        self.scene = server.scene
        # Operators' laptops often render WebGL in software: an HDRI environment map
        # stalls the page for seconds when first filtered, and shadow passes more than
        # double the frame time (and so the latency of every edit). Plain lights suffice.
        self.scene.configure_environment_map(None)
        self.scene.configure_default_lights(True, cast_shadow=False)
        self._last: AppState | None = None
        self._fixtures_drawn: dict[int, Fixture] = {}
        self._robot = robot
        self._on_fixture_drag = on_fixture_drag
        self._robot_frames: dict[str, Any] = {}
        self._robot_pose_key: object = None
        self._current: _CurrentStep | None = None
        self._robot_body_pose: dict[str, tuple[object, object]] = {}
        self.extent: PlateExtent | None = None
        self.T_board_from_raw_photo: np.ndarray | None = None
        """While calibrating: the 3×3 map from raw photo pixels to board (x, y, 1)."""

    def draw(self, s: AppState) -> None:
        """Bring the scene up to date with ``s``."""
        last = self._last
        with self.server.atomic():
            if last is None:
                self._draw_robot()
            pose = s.arm_pose
            key = None if pose is None else (pose.q_left_rad, pose.q_right_rad)
            if last is None or key != self._robot_pose_key:
                self._pose_robot(pose)
                self._robot_pose_key = key
            if last is None or last.board.placement != s.board.placement:
                T = s.board.placement.T_robot_board
                self.scene.add_frame(
                    "/board",
                    show_axes=False,
                    position=tuple(T[:3, 3]),
                    wxyz=yaw_to_wxyz(math.radians(s.board.placement.yaw_deg)),
                )
            if last is None or _plate_key(last) != _plate_key(s):
                self._draw_plate(s)
            if last is None or _reach_key(last) != _reach_key(s):
                self._draw_reach(s.board)
            # While calibrating, the board's overlays would sit on an unaligned photo:
            # they are taken away, and all drawn afresh once the photo is calibrated.
            overlays = s.mode != "calibrate"
            fresh = last is None or last.mode != s.mode
            if not overlays:
                if fresh:
                    self._clear_overlays()
            else:
                prev = None if fresh else last
                if prev is None or prev.board != s.board or prev.selected != s.selected:
                    self._draw_fixtures(s.board)
                    self._draw_selection(s)
                if prev is None or prev.drag != s.drag:
                    self._draw_drag_target(s)
                if prev is None or prev.route != s.route or prev.board != s.board:
                    self._draw_route(s)
                if prev is None or prev.trace != s.trace:
                    self._draw_trace(s)
                if prev is None or prev.plan is not s.plan:
                    self._draw_plan(s.plan)
                if prev is None or prev.plan is not s.plan or prev.step_index != s.step_index:
                    self._draw_current_step(s)
            if last is None or _calib_key(last) != _calib_key(s):
                self._draw_calibration(s)
        self._last = s

    # -- parts ------------------------------------------------------------------------

    def _clear_overlays(self) -> None:
        for name in (
            "/board/fixtures",
            "/board/selection",
            "/board/drag_target",
            "/board/route",
            "/board/trace",
            "/board/plan",
            "/board/plan_current",
        ):
            self.scene.remove_by_name(name)
        self._fixtures_drawn.clear()
        self._current = None

    def _draw_robot(self) -> None:
        self.scene.add_frame("/robot", show_axes=False)
        if self._robot is None:
            self.scene.add_frame("/robot/base", axes_length=0.1, axes_radius=0.004)
            self.scene.add_label("/robot/base/label", "YuMi base", position=(0.0, 0.0, 0.12))
            return
        for body in self._robot.bodies:
            self._robot_frames[body] = self.scene.add_frame(f"/robot/{body}", show_axes=False)
        for k, m in enumerate(self._robot.meshes):
            self.scene.add_mesh_simple(f"/robot/{m.body}/m{k}", m.vertices, m.faces, color=m.rgb)

    def _pose_robot(self, pose: ArmPose | None) -> None:
        """The YuMi at the current step's joints, or at home without an arm preview."""
        if self._robot is None:
            return
        q = None if pose is None else {"left": pose.q_left_rad, "right": pose.q_right_rad}
        for body, bp in self._robot.pose(q).items():
            h = self._robot_frames.get(body)
            key = (tuple(bp.position), tuple(bp.wxyz))
            # Only the bodies that moved are sent (the base and the still arm are not).
            if h is not None and self._robot_body_pose.get(body) != key:
                h.position = bp.position
                h.wxyz = bp.wxyz
                self._robot_body_pose[body] = key

    def _draw_reach(self, board: Board) -> None:
        """Each arm's reach on the board plane, outlined in its colour (the planner's
        reach model: what lies outside both cannot be planned)."""
        ext = plate_extent(board)
        box = (ext.x_min_m, ext.y_min_m, ext.x_max_m, ext.y_max_m)
        self.scene.remove_by_name("/board/reach")
        for arm in ("left", "right"):
            segs = reach_outline(board, arm, box)
            if len(segs) == 0:
                continue
            pts = np.concatenate([segs, np.full((*segs.shape[:2], 1), 0.0015)], axis=2)
            self.scene.add_line_segments(
                f"/board/reach/{arm}",
                pts.astype(np.float32),
                colors=ARM_RGB[arm],
                thickness=0.0012,
            )

    def _draw_plate(self, s: AppState) -> None:
        ext = plate_extent(s.board)
        self.extent = ext
        self.scene.remove_by_name("/board/plate")
        self.scene.remove_by_name("/board/raw_photo")
        self.T_board_from_raw_photo = None
        if s.mode == "calibrate" and s.photo is not None:
            rw, rh, T = raw_photo_geometry(ext, s.photo.size_px)
            self.T_board_from_raw_photo = T
            cx, cy = ext.centre_xy_m
            self.scene.add_image(
                "/board/raw_photo",
                _display_size(s.photo.rgb),
                rw,
                rh,
                format="jpeg",
                jpeg_quality=90,
                position=(cx, cy, 0.0),
                wxyz=RAW_PHOTO_WXYZ,
                receive_shadow=False,
                cast_shadow=False,
            )
            return
        if s.photo is not None and s.board.camera is not None:
            tex = warp_photo_to_board(s.photo.rgb, s.board.camera.H, ext)
            fmt = "jpeg"
        else:
            tex = drawn_plate_texture(s.board, ext)
            fmt = "png"
        cx, cy = ext.centre_xy_m
        self.scene.add_image(
            "/board/plate",
            tex,
            ext.width_m,
            ext.height_m,
            format=fmt,
            jpeg_quality=90,
            position=(cx, cy, 0.0),
            receive_shadow=False,
            cast_shadow=False,
        )

    def _draw_fixtures(self, board: Board) -> None:
        want = {f.id: f for f in board.fixtures}
        for fid in list(self._fixtures_drawn):
            if fid not in want:
                self.scene.remove_by_name(f"/board/fixtures/f{fid}")
                del self._fixtures_drawn[fid]
        for fid, f in want.items():
            if (
                self._fixtures_drawn.get(fid) == f
                and self._last is not None
                and (self._last.board.fixture_geometry == board.fixture_geometry)
            ):
                continue
            g = board.fixture_geometry[f.type]
            x, y = board.grid.xy_of_hole(f.hole)
            name = f"/board/fixtures/f{fid}"
            self.scene.add_frame(
                name,
                show_axes=False,
                position=(float(x), float(y), 0.0),
                wxyz=yaw_to_wxyz(f.yaw_rad),
            )
            mesh = fixture_mesh(f.type, g)
            body = self.scene.add_mesh_simple(
                f"{name}/body",
                np.asarray(mesh.vertices, np.float32),
                np.asarray(mesh.faces, np.int32),
                color=FIXTURE_RGB[f.type],
            )
            if self._on_fixture_drag is not None:
                body.on_drag("left")(self._drag_handler(fid))
            self.scene.add_label(
                f"{name}/label",
                f"F{fid}",
                position=(0.0, 0.0, g.height_m + 0.012),
                font_screen_scale=0.9,
                anchor="bottom-center",
            )
            self._fixtures_drawn[fid] = f

    def _draw_selection(self, s: AppState) -> None:
        f = s.selected_fixture
        if f is None:
            self.scene.remove_by_name("/board/selection")
            return
        g = s.board.fixture_geometry[f.type]
        x, y = s.board.grid.xy_of_hole(f.hole)
        r = max(g.radius_m, g.length_m / 2.0) + 0.004
        ring = ring_mesh(r, 0.0025)
        self.scene.add_mesh_simple(
            "/board/selection",
            np.asarray(ring.vertices, np.float32),
            np.asarray(ring.faces, np.int32),
            color=(255, 230, 0),
            position=(float(x), float(y), 0.0006),
        )

    def _drag_handler(self, fixture_id: int) -> Callable[[Any], None]:
        callback = self._on_fixture_drag
        assert callback is not None
        return lambda event: callback(fixture_id, event)

    def _draw_drag_target(self, s: AppState) -> None:
        """The hole a dragged fixture would drop into (red when it is taken)."""
        fid, hole = s.drag if s.drag is not None else (None, None)
        if hole is None:
            self.scene.remove_by_name("/board/drag_target")
            return
        other = s.board.fixtures.at_hole(hole)
        taken = other is not None and other.id != fid
        x, y = s.board.grid.xy_of_hole(hole)
        ring = ring_mesh(0.5 * s.board.grid.pitch_m, 0.002)
        self.scene.add_mesh_simple(
            "/board/drag_target",
            np.asarray(ring.vertices, np.float32),
            np.asarray(ring.faces, np.int32),
            color=(230, 40, 40) if taken else (40, 200, 80),
            position=(float(x), float(y), 0.0008),
        )

    def _draw_route(self, s: AppState) -> None:
        if s.route is None or len(s.route) < 2:
            self.scene.remove_by_name("/board/route")
            return
        xy = route_path_xy(s.board, s.route)
        flat = np.concatenate([xy, np.full((len(xy), 1), ROUTE_LIFT_M)], axis=1)
        # In 3D the cable runs at about half a peg's height, where the wraps hold it.
        z_cable = 0.5 * min(g.height_m for g in s.board.fixture_geometry.values())
        lifted = np.concatenate([xy, np.full((len(xy), 1), z_cable)], axis=1)
        self.scene.add_line_segments(
            "/board/route/flat", points_to_segments(flat), colors=ROUTE_RGB, thickness=0.0025
        )
        self.scene.add_line_segments(
            "/board/route/3d", points_to_segments(lifted), colors=(255, 150, 0), thickness=0.003
        )
        marks = route_direction_marks(xy)
        if len(marks):
            arrows = np.concatenate([marks, np.full((*marks.shape[:2], 1), z_cable)], axis=2)
            self.scene.add_arrows(
                "/board/route/arrows",
                arrows.astype(np.float32),
                colors=(255, 150, 0),
                shaft_radius=0.0015,
                head_radius=0.004,
                head_length=0.008,
            )

    def _draw_trace(self, s: AppState) -> None:
        self.scene.remove_by_name("/board/trace")
        tr = s.trace
        if tr is None or len(tr.points_xy_m) < 2:
            return
        xy = np.asarray(tr.points_xy_m, dtype=float)
        pts = np.concatenate([xy, np.full((len(xy), 1), 0.0015)], axis=1)
        self.scene.add_line_segments(
            "/board/trace/cable", points_to_segments(pts), colors=TRACE_RGB, thickness=0.002
        )
        for name, grasp in (("follow", tr.grasp_follow), ("lead", tr.grasp_lead)):
            if grasp is None:
                continue
            gx, gy = grasp.xy_board_m
            self.scene.add_frame(
                f"/board/trace/grasp_{name}",
                axes_length=0.02,
                axes_radius=0.0015,
                position=(gx, gy, 0.002),
                wxyz=yaw_to_wxyz(grasp.jaw_yaw_rad),
            )
            self.scene.add_label(
                f"/board/trace/grasp_{name}/label", f"grasp {name}", position=(0.0, 0.0, 0.01)
            )

    def _draw_plan(self, plan: Plan | None) -> None:
        self.scene.remove_by_name("/board/plan")
        if plan is None or not plan.steps:
            return
        for arm in ("left", "right"):
            steps = [st for st in plan.steps if st.arm == arm]
            if not steps:
                continue
            pos = np.array([st.pose.xyz for st in steps], dtype=np.float32)
            wxyz = np.array([yaw_to_wxyz(st.pose.yaw_rad) for st in steps], dtype=np.float32)
            rgb = ARM_RGB[arm]
            if len(pos) >= 2:
                self.scene.add_line_segments(
                    f"/board/plan/{arm}/path", points_to_segments(pos), colors=rgb, thickness=0.0015
                )
            self.scene.add_batched_axes(
                f"/board/plan/{arm}/frames", wxyz, pos, axes_length=0.012, axes_radius=0.0008
            )
            self.scene.add_point_cloud(
                f"/board/plan/{arm}/points", pos, colors=rgb, point_size=0.004, point_shape="circle"
            )
            # Every step is a small marker; only the current one is labelled (about 45
            # overlapping labels made the board unreadable).

    def _draw_current_step(self, s: AppState) -> None:
        st = s.current_step
        name = "/board/plan_current"
        if st is None:
            self.scene.remove_by_name(name)
            self._current = None
            return
        # While the timeline plays this runs ten times a second: the marker's nodes are
        # made once and then only moved (no geometry sent again), so the browser keeps
        # up and STOP is not queued behind redraws.
        gap = {"release": 0.03, "cage": 0.012, "grip": 0.006}.get(st.action, 0.02)
        rgb = ARM_RGB[st.arm]
        cur = self._current
        if cur is None or cur.rgb != rgb:
            frame = self.scene.add_frame(
                name, axes_length=0.03, axes_radius=0.0018, position=st.pose.xyz
            )
            # Two jaws across the gripper's x axis: open, caging (loose) or gripping (shut).
            jaws = tuple(
                self.scene.add_box(
                    f"{name}/jaw{'p' if side > 0 else 'n'}",
                    color=rgb,
                    dimensions=(0.008, 0.004, 0.025),
                    position=(0.0, side * gap / 2.0, 0.0125),
                )
                for side in (1, -1)
            )
            label = self.scene.add_label(
                f"{name}/label", step_label(st), position=(0.0, 0.0, 0.035), anchor="bottom-center"
            )
            cur = self._current = _CurrentStep(rgb, frame, jaws, label)
        cur.frame.position = st.pose.xyz
        cur.frame.wxyz = yaw_to_wxyz(st.pose.yaw_rad)
        for side, jaw in zip((1, -1), cur.jaws, strict=True):
            jaw.position = (0.0, side * gap / 2.0, 0.0125)
        text = step_label(st)
        if cur.label.text != text:
            cur.label.text = text

    def _draw_calibration(self, s: AppState) -> None:
        self.scene.remove_by_name("/board/calib")
        if s.mode != "calibrate" or self.T_board_from_raw_photo is None:
            return
        T = self.T_board_from_raw_photo
        marks = [(p.uv_px, f"({p.hole[0]}, {p.hole[1]})", (0, 200, 0)) for p in s.calib_points]
        if s.calib_pending_uv is not None:
            marks.append((s.calib_pending_uv, "?", (255, 60, 60)))
        for k, (uv, text, rgb) in enumerate(marks):
            x, y, w = T @ (uv[0], uv[1], 1.0)
            pos = (float(x / w), float(y / w), 0.001)
            self.scene.add_icosphere(f"/board/calib/p{k}", radius=0.003, color=rgb, position=pos)
            self.scene.add_label(f"/board/calib/p{k}/label", text, position=(0.0, 0.0, 0.006))
        if s.calib_fit is not None:
            # Where the fit on offer puts every hole, over the raw photo: the operator
            # accepts it when the dots sit on the holes.
            H = np.asarray(s.calib_fit.H_pixel_from_board, dtype=float)
            holes = s.board.grid.holes_xy()
            uvw = np.concatenate([holes, np.ones((len(holes), 1))], axis=1) @ H.T
            q = np.concatenate([uvw[:, :2] / uvw[:, 2:3], np.ones((len(holes), 1))], axis=1)
            xyw = q @ T.T
            pts = np.concatenate(
                [xyw[:, :2] / xyw[:, 2:3], np.full((len(holes), 1), 0.0012)], axis=1
            )
            self.scene.add_point_cloud(
                "/board/calib/fit_holes",
                pts.astype(np.float32),
                colors=(0, 220, 60),
                point_size=0.12
                * s.board.grid.pitch_m,  # smaller than a hole: it shows round the dot
                point_shape="circle",
            )
