"""The MuJoCo scene of a board: board and hole grid, the five fixtures, the cable, the YuMi
and its two caging grippers; and the overhead renderer.

The MJCF world frame *is the board frame* (origin at hole (1, 1), z up, board top at z = 0),
so fixture, cable and TCP positions need no conversion; the robot's foot is placed by the
inverse of ``board.placement``.

Cable: a 1-D ``flexcomp`` rod (MuJoCo 4 has no cable composite; notes/mujoco.md §1) with
discrete-elastic-rod bending and torsion, inextensible edges, clamped at F0's exit by
``pin id="0 1"`` (position and tangent), laid along ``random_cable_lay(board, seed)`` and
let settle. Integrator ``discrete`` with Newton and pyramidal cones; every constraint
(edges, contacts, cage weld, pinch) uses solref = 2·timestep, the stiffest that stays safe,
because the default mass-scaled softness lets a light cable tunnel through a peg.

Collision bits: board and fixtures 1, cages 2, cable 3 (so the cable touches both, and a
cage never touches the board or a fixture). The arms collide with nothing.
"""

# pyright: reportAttributeAccessIssue=false
# (mujoco's compiled bindings ship no type information pyright can read)

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import threading
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported (notes/mujoco.md §1.6)

import mujoco
import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Fixture, FixtureGeometry, FixtureType
from craft_ui.errors import CraftError, ParamError
from craft_ui.geometry import arc_lengths, random_cable_lay
from craft_ui.planner.plan import ARMS, Arm
from craft_ui.robot.sim import gripper as grip
from craft_ui.robot.sim import yumi
from craft_ui.robot.sim.ik import ArmIk, tool_down_rotation
from craft_ui.robot.sim.shapes import (
    C_CLIP_RING_THICKNESS_M,
    c_clip_post_radius,
    wall_thickness,
)

Array = npt.NDArray[np.float64]


class SimError(CraftError):
    """The simulation cannot be built or run as asked (the message says what to change)."""


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Numerical settings of the simulation (defaults tuned in notes/mujoco.md §1.5).

    Attributes:
        timestep_s: physics step. 2 ms keeps edge strain ≤ 3 % and peg penetration ≈ 1 mm.
        segment_m: cable element length (2 cm: about 2.5× faster than 1 cm, same routing).
        young_pa: Young's modulus of the cable (EI = E·π·r⁴/4).
        cable_mass_kg_m: linear density of the cable.
        friction: cable–board and cable–fixture sliding friction.
        settle_s: simulated time the laid cable is left to settle when the scene is built.
        control_period_s: how often IK and the motion profile update the arm targets.
    """

    timestep_s: float = 0.002
    segment_m: float = 0.02
    young_pa: float = 5e6
    cable_mass_kg_m: float = 0.03
    friction: float = 0.5
    settle_s: float = 0.8
    control_period_s: float = 0.01

    def __post_init__(self) -> None:
        if not 0.0005 <= self.timestep_s <= 0.005:
            raise ParamError(
                f"timestep_s = {self.timestep_s:g} is out of range; valid range [0.0005, 0.005]"
            )
        if not 0.005 <= self.segment_m <= 0.05:
            raise ParamError(
                f"segment_m = {self.segment_m:g} is out of range; valid range [0.005, 0.05]"
            )
        ratio = self.control_period_s / self.timestep_s
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ParamError("control_period_s must be a whole multiple of timestep_s")

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period_s / self.timestep_s)


READY_TCP_ROBOT_M: dict[Arm, tuple[float, float, float]] = {
    "right": (0.30, -0.34, 0.20),
    "left": (0.30, 0.34, 0.20),
}
"""Where each arm parks its TCP (robot frame, tool down) when the scene is built: beside the
board, out of the overhead camera's view of the cable."""

OVERHEAD_CAMERA_HEIGHT_M = 1.2
BOARD_MARGIN_M = 0.06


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


# --------------------------------------------------------------------------------------
# Scene


@dataclasses.dataclass
class SimScene:
    """A built simulation: the compiled model and its data, plus the indices the backend
    needs. Mutable by design (it is the simulator state); guard it with ``lock`` when several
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
        return self.data.qpos[self.arm_qpos_adr[arm]].copy()

    # -- writing ------------------------------------------------------------------------

    def follow_tcp(self) -> None:
        """Put each cage's mocap target on its arm's TCP (the arm–cage coupling)."""
        for arm in ARMS:
            sid = self.tcp_site[arm]
            mid = self.mocap[arm]
            self.data.mocap_pos[mid] = self.data.site_xpos[sid]
            mujoco.mju_mat2Quat(self.data.mocap_quat[mid], self.data.site_xmat[sid])

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps, the cages following the arms.

        Raises:
            SimError: the physics diverged (MuJoCo's bad-acceleration warning fired).
        """
        for _ in range(n):
            self.follow_tcp()
            mujoco.mj_step(self.model, self.data)
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise SimError(
                "the physics diverged (MuJoCo bad-acceleration warning); try a smaller timestep_s"
            )

    def forward(self) -> None:
        """Recompute positions and contacts from ``data.qpos`` without stepping time (after
        writing state directly; call under :attr:`lock`)."""
        mujoco.mj_forward(self.model, self.data)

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
    spec = grip.cage_spec(gripper)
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


def build_scene(
    board: Board,
    seed: int = 0,
    *,
    gripper: str = "craft",
    config: SimConfig | None = None,
    settle: bool = True,
) -> SimScene:
    """Build the simulation of a board: fixtures, the cable laid along
    ``random_cable_lay(board, seed)``, the robot parked beside the board with open grippers.

    Args:
        board: the board (its placement puts the robot; its cable sets length and radius).
        seed: seed of the cable's random lay; the same seed gives the same scene.
        gripper: ``craft`` (roller jaws, low friction) or ``caging`` (plain jaws).
        config: numerical settings (:class:`SimConfig` defaults when None).
        settle: let the laid cable settle for ``config.settle_s`` before returning.

    Raises:
        SimError: the cable does not fit the board, or a parking pose is out of reach.
        ParamError: an unknown gripper kind or a bad setting.
    """
    config = config or SimConfig()
    spec = grip.cage_spec(gripper)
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
    lay = _cable_lay(board, seed)
    _lay_cable(sc, lay)
    for arm in ARMS:
        p_board = board.placement.board_from_robot(READY_TCP_ROBOT_M[arm])
        res = iks[arm].solve(
            p_board, tool_down_rotation(0.0), yumi.abb_home_rad(arm), max_iters=400
        )
        if not res.ok:
            raise SimError(
                f"the {arm} arm cannot reach its parking pose; check the board placement"
            )
        iks[arm].set_posture(res.q_rad)
        sc.set_arm_q(arm, res.q_rad)
        sc.set_jaw(arm, open_=True)
        data.qpos[sc.jaw_qpos_adr[arm]] = spec.jaw_travel_m
    mujoco.mj_forward(model, data)
    if settle:
        sc.step(round(config.settle_s / config.timestep_s))
    return sc


def _cable_lay(board: Board, seed: int) -> Array:
    """The seeded random lay; a long cable on a crowded board may not fit within the default
    margin, so it is then allowed to spill further onto the table around the board, as a
    real one does; and where even that fails (a fixture a few holes straight ahead of F0's
    exit blocks every gradual bend), the lay may bend round what it runs into tightly
    (``tight_bends``) and lie against the fixtures, as a real cable does. The lays that
    fitted before are kept as they were."""
    last: ValueError | None = None
    loose: dict[str, Any] = {}
    tight: dict[str, Any] = {"tight_bends": True, "clearance_m": board.cable.radius_m}
    for kind in (loose, tight):
        for margin in (0.06, 0.12, 0.2):
            try:
                return random_cable_lay(board, seed, margin_m=margin, **kind)
            except ValueError as err:
                last = err
    raise SimError(f"{last}; use a shorter cable or fewer fixtures")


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


# --------------------------------------------------------------------------------------
# Rendering


def render_overhead(
    sim: Any, width: int = 1280, height: int = 720, *, show_robot: bool = False
) -> tuple[npt.NDArray[np.uint8], Array]:
    """Render the scene straight down from above the board centre.

    Args:
        sim: a :class:`SimScene`, or anything with a ``scene`` attribute holding one (the
            :class:`~craft_ui.robot.sim.backend.SimBackend`).
        width, height: image size in pixels (at most 1920 × 1440).
        show_robot: draw the arms too (by default they are left out, as if the camera saw the
            board between two arm motions, so the cable is not hidden under them).

    Returns:
        (rgb, H_pixel_from_board): the image (height × width × 3, uint8) and the 3×3
        homography mapping board-frame metres (x, y, 1) on the board plane z = 0 to pixels
        (u, v, 1), origin top-left.

    Raises:
        SimError: no offscreen OpenGL (set MUJOCO_GL=egl or osmesa before starting).
    """
    sc: SimScene = sim if isinstance(sim, SimScene) else sim.scene
    if not (16 <= width <= 1920 and 16 <= height <= 1440):
        raise SimError(f"render size {width}×{height} is out of range; at most 1920×1440")
    nx, ny = sc.board.grid.size_m
    cx, cy = nx / 2.0, ny / 2.0
    Z = OVERHEAD_CAMERA_HEIGHT_M
    half_x = nx / 2.0 + BOARD_MARGIN_M
    half_y = ny / 2.0 + BOARD_MARGIN_M
    aspect = width / height
    half_v = max(half_y, half_x / aspect)  # vertical half-extent on the board plane
    fovy_rad = 2.0 * math.atan(half_v / Z)
    with sc.lock:
        sc.model.cam_fovy[sc.overhead_cam] = math.degrees(fovy_rad)
        try:
            renderer = _renderer(sc, width, height)
            opt = mujoco.MjvOption()
            opt.geomgroup[1] = 1 if show_robot else 0
            renderer.update_scene(sc.data, camera=sc.overhead_cam, scene_option=opt)
            rgb = np.asarray(renderer.render(), dtype=np.uint8).copy()
        except Exception as err:  # GL context creation fails in many ways
            raise SimError(
                f"offscreen rendering failed ({type(err).__name__}: {err}); set MUJOCO_GL=egl "
                "(or osmesa) before starting, with Mesa's EGL installed"
            ) from None
    f = (height / 2.0) / math.tan(fovy_rad / 2.0)
    u0, v0 = width / 2.0, height / 2.0
    H = np.array([[f / Z, 0.0, u0 - f * cx / Z], [0.0, -f / Z, v0 + f * cy / Z], [0.0, 0.0, 1.0]])
    return rgb, H


_RENDERERS: dict[tuple[int, int, int, int], Any] = {}


def _renderer(sc: SimScene, width: int, height: int) -> Any:
    # A GL context belongs to the thread that made it, so renderers are kept per thread.
    key = (id(sc.model), width, height, threading.get_ident())
    r = _RENDERERS.get(key)
    if r is None:
        if len(_RENDERERS) > 4:
            for old in _RENDERERS.values():
                old.close()
            _RENDERERS.clear()
        r = mujoco.Renderer(sc.model, height, width)
        _RENDERERS[key] = r
    return r
