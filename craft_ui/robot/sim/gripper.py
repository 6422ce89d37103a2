"""Caging grippers: a tunnel the cable slides through, a jaw that closes it, a pinch.

Each arm carries one cage (notes/caging.md): a *dynamic* free body welded to a mocap target,
so contact friction sees the true sliding velocity; four overlapping box walls form a
tunnel along the cage's local x axis (the cable direction), and the bottom wall is a jaw on
a slide joint that goes in under the cable. Cage geoms touch only the cable (collision bit
2), so the open cage can dip below the board surface to close around a cable lying on it.

The cage's frame is the TCP frame: x along the tunnel, z out of the tool (down when the tool
points down), so the jaw (the bottom wall) sits at local +z and the top wall at local -z.

Coupling to the arm: every physics step the mocap target is set to the simulated arm's TCP
site pose, so the cage rides on the arm through a stiff weld (the weld also keeps the cable's
load off the arm's servos, whose URDF inertias are placeholders).

Modes: ``open`` (jaw out), ``cage`` (jaw closed, the cable slides with the cage friction),
``grip`` (jaw closed and a ``connect`` equality pins the nearest cable vertex to the cage).
The friction is the gripper's parameter: low for CRAFT's roller jaws, higher for a plain
caging gripper (MOTORCYCLE-like).
"""

from __future__ import annotations

import dataclasses
from typing import Literal

from craft_ui.errors import ParamError
from craft_ui.planner.plan import Arm
from craft_ui.robot.sim.yumi import ARM_SUFFIX

GripperKind = Literal["craft", "caging"]
GRIPPER_KINDS: tuple[GripperKind, ...] = ("craft", "caging")


@dataclasses.dataclass(frozen=True)
class CageSpec:
    """Geometry and contact of a cage, metres.

    Attributes:
        friction: sliding friction of the cable against the jaws.
        inner_m: side of the square tunnel opening.
        wall_m: wall thickness.
        length_m: tunnel length along the cable.
        jaw_travel_m: how far the jaw slides out when open.
    """

    friction: float
    inner_m: float = 0.010
    wall_m: float = 0.003
    length_m: float = 0.020
    jaw_travel_m: float = 0.020

    @property
    def capture_height_m(self) -> float:
        """Height of the cage centre that puts the jaw's top face 1.5 mm below the board, so
        that closing it scoops up a cable lying on the board. (Closer than the cage's 1 mm
        contact margin, a rough jaw would drag the cable sideways as it slides in.)"""
        return self.inner_m / 2.0 - 0.0015


def cage_spec(kind: str, friction_scale: float = 1.0) -> CageSpec:
    """The cage of a gripper kind: ``craft`` (rollers, friction 0.05) or ``caging`` (plain
    jaws, friction 0.8), its friction times ``friction_scale`` (a benchmark trial varies it).

    Raises:
        ParamError: an unknown kind.
    """
    if kind == "craft":
        return CageSpec(friction=0.05 * friction_scale)
    if kind == "caging":
        return CageSpec(friction=0.8 * friction_scale)
    raise ParamError(f"gripper {kind!r} is not known; valid options: {', '.join(GRIPPER_KINDS)}")


CAGE_CONTACT_BIT = 2
"""The collision bit cage geoms and the cable share (nothing else has it)."""


def cage_body_name(arm: Arm) -> str:
    return f"cage_{ARM_SUFFIX[arm]}"


def cage_target_name(arm: Arm) -> str:
    return f"cage_target_{ARM_SUFFIX[arm]}"


def jaw_joint_name(arm: Arm) -> str:
    return f"jaw_{ARM_SUFFIX[arm]}"


def jaw_geom_name(arm: Arm) -> str:
    return f"cage_bottom_{ARM_SUFFIX[arm]}"


def pinch_name(arm: Arm) -> str:
    return f"pinch_{ARM_SUFFIX[arm]}"


def cage_mjcf(
    arm: Arm, spec: CageSpec, pos: tuple[float, float, float], timestep_s: float
) -> tuple[str, str, str, str]:
    """MJCF fragments of one arm's cage: (worldbody, equality, actuator, contact)."""
    sfx = ARM_SUFFIX[arm]
    a = spec.inner_m / 2.0
    t = spec.wall_m / 2.0
    hl = spec.length_m / 2.0
    ref = f"{2.0 * timestep_s:.6g} 1"
    contact = (
        f'contype="{CAGE_CONTACT_BIT}" conaffinity="{CAGE_CONTACT_BIT}" priority="1" condim="3" friction="{spec.friction:g} 0.005 0.0001" '
        f'solref="{ref}" solimp="0.95 0.99 0.001" margin="0.001" group="0" rgba="0.2 0.75 0.3 1"'
    )
    x, y, z = pos
    body = f"""
<body name="{cage_target_name(arm)}" mocap="true" pos="{x} {y} {z}"/>
<body name="{cage_body_name(arm)}" pos="{x} {y} {z}" gravcomp="1">
  <freejoint name="cage_free_{sfx}"/>
  <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
  <geom name="cage_top_{sfx}" type="box" size="{hl} {a + 2 * t} {t}" pos="0 0 {-(a + t)}" {contact}/>
  <geom name="cage_left_{sfx}" type="box" size="{hl} {t} {a + 2 * t}" pos="0 {a + t} 0" {contact}/>
  <geom name="cage_right_{sfx}" type="box" size="{hl} {t} {a + 2 * t}" pos="0 {-(a + t)} 0" {contact}/>
  <body name="jaw_{sfx}" gravcomp="1">
    <joint name="{jaw_joint_name(arm)}" type="slide" axis="0 1 0" range="0 {spec.jaw_travel_m}" damping="5"
           limited="true" solreflimit="{ref}" solimplimit="0.95 0.99 0.001" armature="0.01"/>
    <inertial pos="0 0 {a + t}" mass="0.03" diaginertia="1e-6 1e-6 1e-6"/>
    <geom name="{jaw_geom_name(arm)}" type="box" size="{hl} {a + 2 * t} {t}" pos="0 0 {a + t}" {contact}/>
  </body>
</body>"""
    equality = (
        f'<weld name="drive_{sfx}" body1="{cage_target_name(arm)}" body2="{cage_body_name(arm)}" '
        f'relpose="0 0 0 1 0 0 0" solref="{ref}"/>\n'
        f'<connect name="{pinch_name(arm)}" body1="{cage_body_name(arm)}" body2="cable_2" anchor="0 0 0" '
        f'solref="{ref}" solimp="0.99 0.999 0.001" active="false"/>'
    )
    actuator = (
        f'<position name="act_jaw_{sfx}" joint="{jaw_joint_name(arm)}" kp="1000" '
        f'ctrlrange="0 {spec.jaw_travel_m}" ctrllimited="true"/>'
    )
    contact_ex = f'<exclude body1="{cage_body_name(arm)}" body2="jaw_{sfx}"/>'
    return body, equality, actuator, contact_ex
