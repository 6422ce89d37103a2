"""The MJCF text of a board's scene: board and hole grid (a texture), the five fixtures, the
cable, the YuMi (:mod:`craft_ui.robot.sim.yumi`) and its two caging grippers.

The MJCF world frame *is the board frame* (origin at hole (1, 1), z up, board top at z = 0);
the robot's foot is placed by the inverse of ``board.placement``. See
:mod:`craft_ui.robot.sim.scene` for the cable model and the collision bits.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Fixture, FixtureGeometry, FixtureType
from craft_ui.planner.plan import ARMS
from craft_ui.robot.sim import gripper as grip
from craft_ui.robot.sim import yumi
from craft_ui.robot.sim.config import SimConfig
from craft_ui.robot.sim.shapes import (
    C_CLIP_RING_THICKNESS_M,
    c_clip_post_radius,
    wall_thickness,
)

Array = npt.NDArray[np.float64]

OVERHEAD_CAMERA_HEIGHT_M = 1.2
BOARD_MARGIN_M = 0.06

LOOK_IMAGE_SIZE_PX = (1920, 1080)
"""The simulated overhead camera's image size (width, height) for the looks at the cable
(:func:`craft_ui.robot.looks.sim_capture`; the GUI's refiner uses it too): with
:data:`LOOK_VIEW_MARGIN_M` of table in view the board has about the pixels per metre of a
1280×720 view of the board and 6 cm, which the tracer's and the grasp selector's defaults
suit (a 0.25 m view at 1600×1200, a fifth fewer, lost tier2_zigzag's and tier3_loop's clip
grasps)."""

LOOK_VIEW_MARGIN_M = 0.2
"""How much of the table around the board the looks' view sees along the image's shorter
side (more along the longer): as far as the seeded lay spills for a long cable on a
crowded board, which keeps to this view (:mod:`craft_ui.robot.sim.lay`); the tracer
follows the cable onto the table there (``TraceOptions.table_m``). At 6 cm a 2.2 m cable
(tier4_long) lay along itself in the little room left and its end grip dropped."""


def _fmt(v: npt.ArrayLike) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.asarray(v, dtype=float).ravel())


def _yaw_quat(yaw_rad: float) -> str:
    return _fmt([math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)])


# --------------------------------------------------------------------------------------
# Fixture shapes


_FIXTURE_RGBA = {
    FixtureType.PEG: "0.15 0.35 0.8 1",
    FixtureType.C_CLIP: "0.75 0.2 0.7 1",
    FixtureType.U_CLIP: "0.95 0.6 0.1 1",
    FixtureType.Y_CLIP: "0.2 0.7 0.75 1",
    FixtureType.CONNECTOR: "0.25 0.25 0.28 1",
}


def fixture_body_name(fixture_id: int) -> str:
    return f"fixture_{fixture_id}"


def _fixture_xml(f: Fixture, g: FixtureGeometry, xy: Array, friction: float, solref: str) -> str:
    name = fixture_body_name(f.id)
    rgba = _FIXTURE_RGBA[f.type]
    col = f'contype="1" conaffinity="1" condim="3" friction="{friction} 0.005 0.0001" solref="{solref}" solimp="0.95 0.99 0.001"'
    out = [f'<body name="{name}" pos="{_fmt([xy[0], xy[1], 0.0])}" quat="{_yaw_quat(f.yaw_rad)}">']
    h = g.height_m
    if f.type is FixtureType.PEG:
        out.append(
            f'<geom name="{name}_peg" type="cylinder" size="{g.radius_m} {h / 2}" pos="0 0 {h / 2}" {col} rgba="{rgba}"/>'
        )
    elif f.type is FixtureType.C_CLIP:
        r_post = c_clip_post_radius(g)
        t = C_CLIP_RING_THICKNESS_M
        out.append(
            f'<geom name="{name}_post" type="cylinder" size="{r_post} {h / 2}" pos="0 0 {h / 2}" {col} rgba="{rgba}"/>'
        )
        # The ring: capsules around the post at its top, open over the clip's yaw (+x here).
        r_ring = g.radius_m - t / 2.0
        gap_half = math.asin(min(g.slot_width_m / (2.0 * r_ring), 0.95))
        n = 10
        span = 2.0 * math.pi - 2.0 * gap_half
        for k in range(n):
            a0 = gap_half + span * k / n
            a1 = gap_half + span * (k + 1) / n
            p0 = (r_ring * math.cos(a0), r_ring * math.sin(a0), h - t / 2.0)
            p1 = (r_ring * math.cos(a1), r_ring * math.sin(a1), h - t / 2.0)
            out.append(
                f'<geom type="capsule" fromto="{_fmt(p0)} {_fmt(p1)}" size="{t / 2}" {col} rgba="{rgba}"/>'
            )
        # A spoke opposite the opening holds the ring on the post.
        out.append(
            f'<geom type="box" size="{(r_ring - r_post) / 2 + 0.001} {t / 2} {t / 2}" '
            f'pos="{-(r_post + r_ring) / 2} 0 {h - t / 2}" {col} rgba="{rgba}"/>'
        )
    elif f.type in (FixtureType.U_CLIP, FixtureType.Y_CLIP):
        w = wall_thickness(g)
        hl = g.length_m / 2.0
        off = g.slot_width_m / 2.0 + w / 2.0
        for side, sy in (("a", 1.0), ("b", -1.0)):
            out.append(
                f'<geom name="{name}_wall_{side}" type="box" size="{hl} {w / 2} {h / 2}" '
                f'pos="0 {sy * off} {h / 2}" {col} rgba="{rgba}"/>'
            )
        # A flared mouth on top of the walls (45°, 5 mm): the cable held by two cages has a
        # few millimetres of play across the 6.5 mm slot, and the lips funnel it in.
        lip = 0.005
        lt = 0.0015
        for side, sy in (("a", 1.0), ("b", -1.0)):
            r = math.pi / 4.0
            cy = sy * (g.slot_width_m / 2.0 + lip / 2.0 * math.sin(r) + lt / 2.0)
            cz = h + lip / 2.0 * math.cos(r)
            q = _fmt([math.cos(sy * r / 2.0), -math.sin(sy * r / 2.0), 0.0, 0.0])
            out.append(
                f'<geom name="{name}_lip_{side}" type="box" size="{hl} {lt / 2} {lip / 2}" '
                f'pos="0 {cy} {cz}" quat="{q}" {col} rgba="{rgba}"/>'
            )
        if f.type is FixtureType.Y_CLIP:
            # Flared entry on the -x end: two walls opening 30° outward, so a cable lowered a
            # little off the axis is funnelled into the slot.
            flare = math.radians(30.0)
            fl = hl
            for side, sy in (("a", 1.0), ("b", -1.0)):
                cx = -hl - fl / 2.0 * math.cos(flare)
                cy = sy * (off + fl / 2.0 * math.sin(flare))
                q = _yaw_quat(-sy * flare)
                out.append(
                    f'<geom name="{name}_flare_{side}" type="box" size="{fl / 2} {w / 2} {h / 2}" '
                    f'pos="{cx} {cy} {h / 2}" quat="{q}" {col} rgba="{rgba}"/>'
                )
    elif f.type is FixtureType.CONNECTOR:
        hl = g.length_m / 2.0
        w = max(g.radius_m - g.slot_width_m / 2.0, 0.002)
        off = g.slot_width_m / 2.0 + w / 2.0
        if f.id == 0:
            # F0 holds the cable's fixed end: a solid block the cable leaves at +x.
            out.append(
                f'<geom name="{name}_block" type="box" size="{hl} {g.radius_m} {h / 2}" '
                f'pos="0 0 {h / 2}" {col} rgba="{rgba}"/>'
            )
        else:
            # A socket open at +x: back wall and two side walls; the free end goes in.
            out.append(
                f'<geom name="{name}_back" type="box" size="{hl / 4} {g.radius_m} {h / 2}" '
                f'pos="{-hl * 0.75} 0 {h / 2}" {col} rgba="{rgba}"/>'
            )
            for side, sy in (("a", 1.0), ("b", -1.0)):
                out.append(
                    f'<geom name="{name}_side_{side}" type="box" size="{hl * 0.75} {w / 2} {h / 2}" '
                    f'pos="{hl * 0.25} {sy * off} {h / 2}" {col} rgba="{rgba}"/>'
                )
    out.append("</body>")
    return "\n".join(out)


def latch_name(fixture_id: int) -> str:
    return f"latch_{fixture_id}"


def f0_exit(board: Board) -> tuple[Array, float]:
    """Board-frame xy of the point where the cable leaves F0, and the exit yaw."""
    f0 = board.fixtures.by_id(0)
    g0 = board.fixture_geometry[FixtureType.CONNECTOR]
    yaw = f0.yaw_rad
    xy = board.grid.xy_of_hole(f0.hole) + (g0.length_m / 2.0) * np.array(
        [math.cos(yaw), math.sin(yaw)]
    )
    return xy, yaw


def overhead_view_m(
    board: Board, width: int, height: int, margin_m: float = BOARD_MARGIN_M
) -> tuple[Array, Array]:
    """The board-plane rectangle (lo, hi), board frame, that the overhead camera sees in an
    image of this size framed on the board with ``margin_m`` around it: the board and its
    margin along the image's tighter side, more table along the other."""
    nx, ny = board.grid.size_m
    half_x = nx / 2.0 + margin_m
    half_y = ny / 2.0 + margin_m
    aspect = width / height
    half_v = max(half_y, half_x / aspect)
    half = np.array([half_v * aspect, half_v])
    centre = np.array([nx / 2.0, ny / 2.0])
    return centre - half, centre + half


def board_texture(board: Board, px_per_m: float = 2000.0) -> npt.NDArray[np.uint8]:
    """The board's top as an image (rows from +y down to -y, as MuJoCo maps a plane's
    texture): light surface with a dark disc at every hole."""
    nx, ny = board.grid.size_m
    hx, hy = nx / 2.0 + BOARD_MARGIN_M, ny / 2.0 + BOARD_MARGIN_M
    w, h = round(2 * hx * px_per_m), round(2 * hy * px_per_m)
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:] = (237, 237, 230)
    r_px = 0.0022 * px_per_m
    yy, xx = np.mgrid[-4:5, -4:5]
    disc = (xx**2 + yy**2) <= r_px**2
    for x, y in board.grid.holes_xy():
        u = round((x - (nx / 2.0 - hx)) * px_per_m)
        v = round(((ny / 2.0 + hy) - y) * px_per_m)
        patch = img[v - 4 : v + 5, u - 4 : u + 5]
        if patch.shape[:2] == disc.shape:
            patch[disc] = (90, 90, 90)
    return img


def scene_xml(
    board: Board,
    gripper: str = "craft",
    config: SimConfig | None = None,
    *,
    texture_path: str,
) -> tuple[str, int]:
    """The MJCF text of a board's scene, and the number of cable vertices; ``texture_path``
    is a PNG of :func:`board_texture`."""
    config = config or SimConfig()
    spec = grip.cage_spec(gripper, config.gripper_friction_scale)
    ts = config.timestep_s
    solref = f"{2.0 * ts:.6g} 1"
    fr = config.friction
    nx, ny = board.grid.size_m
    cx, cy = nx / 2.0, ny / 2.0
    parts: list[str] = []
    parts.append(
        f'<mujoco model="craft_{board.name}">'
        '<compiler angle="radian"/>'
        f'<option timestep="{ts}" integrator="discrete" solver="Newton" cone="pyramidal" iterations="50"/>'
        '<visual><global offwidth="1920" offheight="1440"/><quality shadowsize="2048"/>'
        '<headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35"/></visual>'
        f'<asset><texture name="board_holes" type="2d" file="{texture_path}"/>'
        '<material name="board_holes" texture="board_holes" texrepeat="1 1" texuniform="false"/></asset>'
        "<worldbody>"
    )
    parts.append(
        '<light name="sun" pos="0 0 2" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" castshadow="false"/>'
    )
    parts.append(
        f'<camera name="overhead" pos="{cx} {cy} {OVERHEAD_CAMERA_HEIGHT_M}" xyaxes="1 0 0 0 1 0" fovy="30"/>'
    )
    # Board: top surface at z = 0.
    half = (nx / 2.0 + BOARD_MARGIN_M, ny / 2.0 + BOARD_MARGIN_M)
    parts.append(
        f'<geom name="board" type="box" size="{half[0]} {half[1]} 0.005" pos="{cx} {cy} -0.0049" '
        f'contype="1" conaffinity="1" condim="3" friction="{fr} 0.005 0.0001" solref="{solref}" '
        f'solimp="0.95 0.99 0.001" rgba="0.93 0.93 0.9 1"/>'
    )
    # The table the board stands on: a long cable may lie beyond the board's edge.
    parts.append(
        f'<geom name="table" type="plane" size="1.5 1.5 0.1" pos="{cx} {cy} 0" '
        f'contype="1" conaffinity="1" condim="3" friction="{fr} 0.005 0.0001" solref="{solref}" '
        f'solimp="0.95 0.99 0.001" rgba="0.55 0.55 0.58 1"/>'
    )
    # The hole grid is a texture on a visual plane just above the board: 1200 small geoms
    # would cost ten times more to render than the rest of the scene.
    parts.append(
        f'<geom name="board_top" type="plane" size="{half[0]} {half[1]} 0.01" pos="{cx} {cy} 0.0002" '
        f'contype="0" conaffinity="0" group="2" material="board_holes"/>'
    )
    for f in board.fixtures:
        parts.append(
            _fixture_xml(
                f, board.fixture_geometry[f.type], board.grid.xy_of_hole(f.hole), fr, solref
            )
        )
    # Cable, clamped at F0's exit and pointing along the exit yaw.
    exit_xy, exit_yaw = f0_exit(board)
    L = board.cable.length_m
    r = board.cable.radius_m
    n_seg = max(round(L / config.segment_m), 4)
    seg = L / n_seg
    parts.append(
        f'<body name="f0_exit" pos="{exit_xy[0]} {exit_xy[1]} {r}" quat="{_yaw_quat(exit_yaw)}">'
    )
    parts.append(
        f'<flexcomp name="cable" type="grid" dim="1" count="{n_seg + 1} 1 1" spacing="{seg} 1 1" '
        f'pos="{L / 2.0} 0 0" radius="{r}" mass="{config.cable_mass_kg_m * L}" rgba="0.9 0.25 0.1 1">'
        '<pin id="0 1"/>'
        f'<edge equality="true" solref="{solref}" solimp="0.95 0.99 0.001"/>'
        f'<elasticity young="{config.young_pa}" poisson="0.3" damping="0.01"/>'
        f'<contact condim="3" selfcollide="none" contype="3" conaffinity="3" '
        f'friction="{fr} 0.005 0.0001" solref="{solref}" solimp="0.95 0.99 0.001"/>'
        "</flexcomp></body>"
    )
    # Robot: its foot at the placement's inverse.
    T = board.placement.T_robot_board
    R_rb = T[:3, :3]
    base_pos = -R_rb.T @ T[:3, 3]
    base_yaw = -math.radians(board.placement.yaw_deg)
    robot = yumi.yumi_mjcf(base_pos=base_pos, base_yaw_rad=base_yaw)
    parts.append(robot.worldbody)
    equality: list[str] = []
    actuators: list[str] = [robot.actuator]
    excludes: list[str] = []
    for k, arm in enumerate(ARMS):
        body, eq, act, ex = grip.cage_mjcf(arm, spec, (cx, cy + 0.3 * (2 * k - 1), 0.3), ts)
        parts.append(body)
        equality.append(eq)
        actuators.append(act)
        excludes.append(ex)
    excludes.append(
        f'<exclude body1="{grip.cage_body_name("left")}" body2="{grip.cage_body_name("right")}"/>'
    )
    parts.append("</worldbody>")
    # A connector other than F0 latches a plugged-in free end (see SimScene.latch_eq).
    for f in board.fixtures:
        if f.type is FixtureType.CONNECTOR and f.id != 0:
            equality.append(
                f'<connect name="{latch_name(f.id)}" body1="{fixture_body_name(f.id)}" body2="cable_{n_seg}" '
                f'anchor="0 0 0" solref="{solref}" solimp="0.95 0.99 0.001" active="false"/>'
            )
    parts.append("<equality>" + "\n".join(equality) + "</equality>")
    parts.append("<actuator>" + "\n".join(actuators) + "</actuator>")
    parts.append("<contact>" + "\n".join(excludes) + "</contact>")
    parts.append("</mujoco>")
    return "\n".join(parts), n_seg + 1
