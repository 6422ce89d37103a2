"""The YuMi as drawn in the GUI: the simulator's own MJCF, posed by MuJoCo's forward
kinematics.

The geometry comes from :func:`craft_ui.robot.sim.yumi.yumi_mjcf`, generated from the one
YuMi model (:mod:`craft_ui.robot.yumi.model`) that both backends' IK use, so the GUI never
shows a robot the backends do not have. Each body's
geoms are merged (per colour) into meshes in the body's frame, sent once; posing the
robot then only moves the body frames.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping, Sequence
from typing import Any, cast

import numpy as np
import numpy.typing as npt
import trimesh

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class RobotMesh:
    """Triangles (metres) in the frame of body ``body`` and their colour (RGB 0–255)."""

    vertices: npt.NDArray[np.float32]
    faces: npt.NDArray[np.int32]
    rgb: tuple[int, int, int]
    body: str = ""


@dataclasses.dataclass(frozen=True)
class BodyPose:
    """A body frame in the robot frame: position (m) and orientation (w, x, y, z)."""

    position: tuple[float, float, float]
    wxyz: tuple[float, float, float, float]


def geom_mesh(kind: int, size: npt.NDArray[np.float64], mujoco_mod: Any) -> trimesh.Trimesh | None:
    """A MuJoCo primitive geom as a triangle mesh in its own frame (None for other kinds)."""
    gt = mujoco_mod.mjtGeom
    if kind == gt.mjGEOM_BOX:
        return trimesh.creation.box(extents=2.0 * size[:3])
    if kind == gt.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=(10, 10))
    if kind == gt.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=20)
    if kind == gt.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    return None


class YumiModel:
    """The simulator's YuMi: its meshes per body and their poses for given joint angles.

    Raises ImportError (or whatever compiling the model raises) where MuJoCo or the
    simulator's model is not available; :func:`load_yumi` turns that into None.
    """

    def __init__(self) -> None:
        import mujoco as _mujoco

        from craft_ui.robot.sim import yumi
        from craft_ui.robot.yumi.model import HOME_RAD

        self._mj: Any = _mujoco  # the bindings' attributes are not visible to the type checker
        mj = self._mj
        frag = yumi.yumi_mjcf()
        xml = (
            '<mujoco model="yumi_view"><compiler angle="radian"/>'
            f"<worldbody>{frag.worldbody}</worldbody></mujoco>"
        )
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        self.arms = frag.arms
        self._qadr: dict[str, list[int]] = {}
        for arm in frag.arms:
            adr = []
            for k in range(7):
                jid = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_JOINT, yumi.joint_name(arm, k))
                adr.append(int(self.model.jnt_qposadr[jid]))
            self._qadr[arm] = adr
        self.home_rad: dict[str, tuple[float, ...]] = {
            arm: tuple(float(v) for v in HOME_RAD[arm]) for arm in frag.arms
        }
        self.meshes = self._body_meshes()
        self.bodies = tuple(sorted({m.body for m in self.meshes}))

    def _body_name(self, b: int) -> str:
        mj = self._mj
        return mj.mj_id2name(self.model, mj.mjtObj.mjOBJ_BODY, b) or f"body{b}"

    def _body_meshes(self) -> tuple[RobotMesh, ...]:
        mj, model = self._mj, self.model
        parts: dict[tuple[str, tuple[int, int, int]], list[trimesh.Trimesh]] = {}
        for g in range(model.ngeom):
            mesh = geom_mesh(int(model.geom_type[g]), model.geom_size[g], mj)
            if mesh is None:
                continue
            T = np.eye(4)
            w, x, y, z = model.geom_quat[g]
            T[:3, :3] = trimesh.transformations.quaternion_matrix([w, x, y, z])[:3, :3]
            T[:3, 3] = model.geom_pos[g]
            mesh.apply_transform(T)
            rgba = model.geom_rgba[g]
            rgb = (int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255))
            parts.setdefault((self._body_name(int(model.geom_bodyid[g])), rgb), []).append(mesh)
        out = []
        for (body, rgb), ms in parts.items():
            m = cast(trimesh.Trimesh, trimesh.util.concatenate(ms))
            out.append(
                RobotMesh(
                    np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int32), rgb, body
                )
            )
        return tuple(out)

    def pose(self, q_by_arm: Mapping[str, Sequence[float]] | None = None) -> dict[str, BodyPose]:
        """The frames of the drawn bodies for the arms' joint angles (physical order,
        radians); an arm not given stands at ABB's home pose."""
        mj, model, data = self._mj, self.model, self.data
        for arm in self.arms:
            q = (q_by_arm or {}).get(arm, self.home_rad[arm])
            for adr, v in zip(self._qadr[arm], q, strict=True):
                data.qpos[adr] = float(v)
        mj.mj_kinematics(model, data)
        out: dict[str, BodyPose] = {}
        for b in range(model.nbody):
            name = self._body_name(b)
            if name in self.bodies:
                p, qt = data.xpos[b], data.xquat[b]
                out[name] = BodyPose(
                    (float(p[0]), float(p[1]), float(p[2])),
                    (float(qt[0]), float(qt[1]), float(qt[2]), float(qt[3])),
                )
        return out


def load_yumi() -> YumiModel | None:
    """The simulator's YuMi, or None where it is not available (the GUI then draws only
    the robot's base frame)."""
    try:
        return YumiModel()
    except Exception as err:
        log.info("no YuMi model to draw: %s", err)
        return None
