"""The YuMi as drawn in the GUI: the simulator's own MJCF, posed at home by MuJoCo's forward
kinematics and turned into one triangle mesh per colour.

The geometry comes from :func:`craft_ui.robot.sim.yumi.yumi_mjcf`, the model the
simulation runs, so the GUI never shows a robot the simulator does not have.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any, cast

import numpy as np
import numpy.typing as npt
import trimesh

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class RobotMesh:
    """Triangles in the robot frame (metres) and their colour (RGB 0–255)."""

    vertices: npt.NDArray[np.float32]
    faces: npt.NDArray[np.int32]
    rgb: tuple[int, int, int]


def _geom_mesh(kind: int, size: npt.NDArray[np.float64], mujoco_mod: Any) -> trimesh.Trimesh | None:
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


def yumi_home_meshes() -> tuple[RobotMesh, ...]:
    """The YuMi at ABB's home pose in the robot frame, merged per colour.

    Returns an empty tuple where the simulator's model is not available (the GUI then
    draws only the robot's base frame).
    """
    try:
        import mujoco as _mujoco

        from craft_ui.robot.sim import yumi
    except Exception as err:
        log.info("no YuMi model to draw: %s", err)
        return ()
    mujoco: Any = _mujoco  # the bindings' attributes are not visible to the type checker
    frag = yumi.yumi_mjcf()
    xml = f'<mujoco model="yumi_view"><compiler angle="radian"/><worldbody>{frag.worldbody}</worldbody></mujoco>'
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for arm in frag.arms:
        for k, q in enumerate(yumi.abb_home_rad(arm)):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, yumi.joint_name(arm, k))
            if jid >= 0:
                data.qpos[model.jnt_qposadr[jid]] = q
    mujoco.mj_forward(model, data)
    by_rgb: dict[tuple[int, int, int], list[trimesh.Trimesh]] = {}
    for g in range(model.ngeom):
        mesh = _geom_mesh(int(model.geom_type[g]), model.geom_size[g], mujoco)
        if mesh is None:
            continue
        T = np.eye(4)
        T[:3, :3] = data.geom_xmat[g].reshape(3, 3)
        T[:3, 3] = data.geom_xpos[g]
        mesh.apply_transform(T)
        rgba = model.geom_rgba[g]
        rgb = (int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255))
        by_rgb.setdefault(rgb, []).append(mesh)
    out = []
    for rgb, parts in by_rgb.items():
        m = cast(trimesh.Trimesh, trimesh.util.concatenate(parts))
        out.append(
            RobotMesh(np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int32), rgb)
        )
    return tuple(out)
