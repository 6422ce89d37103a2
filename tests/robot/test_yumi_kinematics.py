"""YuMi kinematics: FK against the URDF reference values, the Jacobian against finite differences, IK round trips."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.planner.plan import Arm
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.yumi import model as yumi_model


def test_home_tcp_matches_the_urdf_model() -> None:
    # The converted URDF model's home TCP (notes: MuJoCo and ikpy agree to 0.1 mm).
    np.testing.assert_allclose(
        yk.fk("right", yk.HOME_RAD["right"])[:3, 3], [0.1029, -0.1527, 0.2394], atol=2e-4
    )


def test_the_left_arm_mirrors_the_right() -> None:
    mirror = np.array([-1, 1, -1, 1, -1, 1, -1])
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(yk.JOINT_LOWER_RAD, yk.JOINT_UPPER_RAD) * 0.5
        p_r = yk.fk("right", q)[:3, 3]
        p_l = yk.fk("left", q * mirror)[:3, 3]
        np.testing.assert_allclose(p_l, p_r * [1, -1, 1], atol=2e-3)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_jacobian_matches_finite_differences(arm: Arm) -> None:
    q = yk.READY_RAD[arm] + 0.1
    J = yk.jacobian(arm, q)
    eps = 1e-6
    T0 = yk.fk(arm, q)
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = eps
        T1 = yk.fk(arm, q + dq)
        np.testing.assert_allclose((T1[:3, 3] - T0[:3, 3]) / eps, J[:3, k], atol=1e-5)
        dR = (T1[:3, :3] - T0[:3, :3]) / eps @ T0[:3, :3].T
        omega = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(omega, J[3:, k], atol=1e-5)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_ik_reaches_tool_down_targets_over_the_board(arm: Arm) -> None:
    sign = 1 if arm == "left" else -1
    for x in (0.25, 0.4):
        for y in (0.05, 0.2):
            for yaw in (0.0, 1.2):
                T = yk.tool_down_target([x, sign * y, 0.05], yaw)
                r = yk.solve_ik(arm, T)
                assert r.ok, (x, y, yaw, r)
                assert np.all(r.q_rad >= yk.JOINT_LOWER_RAD) and np.all(
                    r.q_rad <= yk.JOINT_UPPER_RAD
                )
                np.testing.assert_allclose(
                    yk.fk(arm, r.q_rad)[:3, 3], [x, sign * y, 0.05], atol=2e-4
                )
                assert yk.tool_yaw_rad(yk.fk(arm, r.q_rad)[:3, :3]) == pytest.approx(yaw, abs=3e-3)


def test_ik_reports_an_unreachable_target() -> None:
    r = yk.solve_ik("right", yk.tool_down_target([1.5, 0.0, 0.05], 0.0))
    assert not r.ok
    assert r.position_error_m > 0.5


def test_fk_rejects_a_wrong_joint_count() -> None:
    with pytest.raises(ValueError, match="7 joint angles"):
        yk.fk("right", [0.0] * 6)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_fk_matches_the_simulators_model(arm: Arm) -> None:
    """The real backend and the simulator agree on every TCP position and on the gripper
    base's axes; their TCPs turn from it as their grippers hold the cable (the YuMi's
    fingers a quarter turn from the caging gripper's tunnel)."""
    mujoco = pytest.importorskip("mujoco")
    from craft_ui.robot.sim import yumi

    frag = yumi.yumi_mjcf()
    xml = f'<mujoco><compiler angle="radian"/><worldbody>{frag.worldbody}</worldbody></mujoco>'
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, yumi.tcp_site_name(arm))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(yk.JOINT_LOWER_RAD, yk.JOINT_UPPER_RAD) * 0.8
        for k in range(7):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, yumi.joint_name(arm, k))
            data.qpos[model.jnt_qposadr[jid]] = q[k]
        mujoco.mj_kinematics(model, data)
        T = yk.fk(arm, q)
        np.testing.assert_allclose(data.site_xpos[site], T[:3, 3], atol=1e-6)
        R_cage = data.site_xmat[site].reshape(3, 3)
        R_gripper = R_cage @ yumi_model.R_GRIPPER_TCP_CAGE.T
        np.testing.assert_allclose(
            R_gripper @ yumi_model.R_GRIPPER_TCP_FINGERS, T[:3, :3], atol=1e-6
        )


@pytest.mark.parametrize("yaw", [-2.5, -0.3, 0.0, 0.7, 3.0])
def test_tool_down_rotation_puts_the_cable_on_the_tcp_x_axis(yaw: float) -> None:
    R = yumi_model.tool_down_rotation(yaw)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 0], [np.cos(yaw), np.sin(yaw), 0.0], atol=1e-12)
    np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0])
    assert yumi_model.tool_yaw_rad(R) == pytest.approx(yaw)


def test_both_solvers_put_the_cable_axis_at_the_asked_yaw() -> None:
    """The numpy IK and the simulator's mink IK answer the same tool-down target with TCPs
    whose x axis (the cable) points the same way, the real wrist a quarter turn from the
    simulated one."""
    pytest.importorskip("mujoco")
    from craft_ui.robot.sim.ik import MinkToolDownSolver

    xyz, yaw = (0.35, -0.15, 0.05), 0.4
    seed = yumi_model.READY_RAD["right"]
    q = {}
    for name, solver in (("numpy", yk.NumpyToolDownSolver()), ("mink", MinkToolDownSolver())):
        assert isinstance(solver, yumi_model.ToolDownSolver)
        r = solver.solve_tool_down("right", xyz, yaw, seed)
        assert r.ok, (name, r)
        q[name] = r.q_rad
    T = yk.fk("right", q["numpy"])
    assert yk.tool_yaw_rad(T[:3, :3]) == pytest.approx(yaw, abs=3e-3)
    np.testing.assert_allclose(T[:3, 3], xyz, atol=2e-3)
    # The mink solution's gripper base, seen by the numpy FK, is turned a quarter turn.
    T_mink = yk.fk("right", q["mink"])
    R_cage = T_mink[:3, :3] @ yumi_model.R_GRIPPER_TCP_FINGERS.T
    assert yumi_model.tool_yaw_rad(R_cage) == pytest.approx(yaw, abs=0.06)
