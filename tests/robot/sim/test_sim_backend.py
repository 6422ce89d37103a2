"""The simulated backend: IK reach and limits, caging vs gripping, stop() from a thread."""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np
import pytest

from craft_ui.board import Arrangement, Board, CableSpec, Fixture, FixtureType, Grid
from craft_ui.geometry import arc_lengths, point_at_arc, wrap_pi
from craft_ui.planner.plan import Pose, Step
from craft_ui.robot.backend import BackendError, GripperState
from craft_ui.robot.sim import SimBackend, SimScene, build_scene, render_overhead
from craft_ui.robot.sim import backend as sim_backend
from craft_ui.robot.sim import grasp as sim_grasp
from craft_ui.robot.sim.grasp import stretch_nearest_along
from craft_ui.robot.sim.ik import ArmIk
from craft_ui.robot.sim.yaw import HoldAhead, hold_wrist_margin_rad, within_of
from craft_ui.robot.yumi.model import HOME_RAD, JOINT_LOWER_RAD, JOINT_UPPER_RAD, tool_down_rotation
from craft_ui.robot.yumi.wrist import HOLD_MARGIN_RAD


def _board() -> Board:
    return Board(
        name="sim-test",
        grid=Grid(30, 40, 0.0125),
        fixtures=Arrangement(
            (
                Fixture(0, FixtureType.CONNECTOR, (2, 4), 0.0),
                Fixture(1, FixtureType.PEG, (22, 30)),
            )
        ),
    )


def test_yumi_forward_kinematics_matches_the_urdf_home_tcp() -> None:
    ik = ArmIk("right")
    p, _ = ik.fk(HOME_RAD["right"])
    # notes/mujoco.md §2.2: home TCP of the right arm from the URDF (mesh model and ikpy).
    np.testing.assert_allclose(p, (0.1029, -0.1527, 0.2394), atol=5e-4)


def test_ik_reaches_a_board_target_within_limits() -> None:
    ik = ArmIk("right")
    target = np.array([0.35, -0.15, 0.03])
    res = ik.solve(target, tool_down_rotation(0.4), HOME_RAD["right"])
    assert res.ok, res
    q = np.asarray(res.q_rad)
    assert np.all(q >= ik.lower - 1e-9) and np.all(q <= ik.upper + 1e-9)
    p, _ = ik.fk(q)
    assert np.linalg.norm(p - target) < 2e-3


def test_dls_fallback_reaches_the_same_target() -> None:
    ik = ArmIk("right")
    target = np.array([0.35, -0.15, 0.03])
    R = tool_down_rotation(0.4)
    res = ik.solve(target, R, HOME_RAD["right"], solver="dls", max_iters=400)
    assert res.ok and res.solver == "dls", res
    q = np.asarray(res.q_rad)
    assert np.all(q >= ik.lower - 1e-9) and np.all(q <= ik.upper + 1e-9)


def test_ik_reports_an_unreachable_target() -> None:
    ik = ArmIk("right")
    res = ik.solve((0.9, -0.2, 0.02), tool_down_rotation(0.0), HOME_RAD["right"])
    assert not res.ok
    assert res.position_error_m > 0.1


def test_ik_step_respects_velocity_limits() -> None:
    ik = ArmIk("right")
    q0 = np.asarray(HOME_RAD["right"])
    dt = 0.01
    q1 = ik.step(q0, np.array([0.4, -0.2, 0.02]), tool_down_rotation(0.0), dt)
    assert np.all(np.abs(q1 - q0) <= ik.vmax * dt * 1.001)


@pytest.fixture(scope="module")
def backend() -> SimBackend:
    b = SimBackend(_board(), seed=1)
    b.connect()
    return b


def test_unreachable_step_fails_clearly_and_moves_nothing(backend: SimBackend) -> None:
    before = backend.state()
    far = Step(0, "right", "lead", "unimanual", 1, 1, "G3", "move", Pose(0.30, -0.45, 0.05), 0.1)
    res = backend.execute(far)
    assert not res.ok and not res.stopped
    assert res.failure is not None and "right arm" in res.failure
    after = backend.state()
    np.testing.assert_allclose(
        after.arms["right"].joints_rad, before.arms["right"].joints_rad, atol=1e-3
    )


def _cable_point_near(backend: SimBackend, xy: tuple[float, float] = (0.16, 0.08)) -> np.ndarray:
    """The simulated cable's vertex nearest a board point (on the lay of ``_board()``)."""
    cable = backend.cable_xyz()
    return cable[int(np.argmin(np.linalg.norm(cable[:, :2] - np.array(xy), axis=1)))]


def _vertex_at_gripper(backend: SimBackend) -> int:
    """Index of the cable vertex nearest the right gripper's TCP."""
    cable = backend.cable_xyz()
    tcp = np.array(backend.state().arms["right"].tcp.xyz)
    return int(np.argmin(np.linalg.norm(cable - tcp, axis=1)))


@pytest.mark.slow
@pytest.mark.parametrize("action", ["cage", "grip"])
def test_caged_cable_slides_and_gripped_cable_does_not(action: str) -> None:
    b = SimBackend(_board(), seed=1)
    with b:
        cable = b.cable_xyz()
        exit_xy = cable[0, :2]
        k = int(np.argmin(np.linalg.norm(cable[:, :2] - np.array([0.16, 0.08]), axis=1)))
        s0 = float(arc_lengths(cable)[k])
        p, _ = point_at_arc(cable, s0)
        u = (p[:2] - exit_xy) / np.linalg.norm(p[:2] - exit_xy)
        if action == "cage":
            # Pull away from F0 to s0 + 6 cm: an inextensible cable must run through the jaws.
            end_xy = exit_xy + u * (s0 + 0.06)
        else:
            # Toward F0, where there is slack: a pinched cable moves with the gripper.
            end_xy = p[:2] - 0.05 * u
        steps = [
            Step(0, "right", "lead", "initial", 1, 1, "G0", action, Pose(p[0], p[1], 0.0), 0.15),  # type: ignore[arg-type]
            Step(1, "right", "lead", "initial", 1, 1, "G1", "move", Pose(p[0], p[1], 0.05), 0.1),
            Step(
                2,
                "right",
                "lead",
                "initial",
                1,
                1,
                "G2",
                "slide",
                Pose(end_xy[0], end_xy[1], 0.05),
                0.1,
            ),
        ]
        first = b.execute(steps[0])
        assert first.ok, first.failure
        # The material point of the cable that is in the jaws now...
        k_grasp = _vertex_at_gripper(b)
        for st in steps[1:]:
            r = b.execute(st)
            assert r.ok, r.failure
        expected = GripperState.CAGE if action == "cage" else GripperState.GRIP
        assert b.state().arms["right"].gripper is expected
        # ... is still there when gripped, and has run out of the jaws when caged.
        tcp = np.array(b.state().arms["right"].tcp.xyz)
        offset = float(np.linalg.norm(b.cable_xyz()[k_grasp] - tcp))
        if action == "cage":
            assert offset > 0.04
        else:
            assert offset < 0.015
        x, y, _ = b.state().arms["right"].tcp.xyz
        rel = b.execute(
            Step(3, "right", "lead", "initial", 1, 1, "G3", "release", Pose(x, y, 0.1), 0.1)
        )
        assert rel.ok and b.state().arms["right"].gripper is GripperState.OPEN


def test_closing_on_nothing_is_reported(backend: SimBackend) -> None:
    # A board-level grasp far from any cable: the jaws close on air.
    cable = backend.cable_xyz()
    spot = np.array([0.20, 0.25])
    assert np.min(np.linalg.norm(cable[:, :2] - spot, axis=1)) > 0.05
    res = backend.execute(
        Step(0, "left", "follow", "initial", 1, 1, "GF", "cage", Pose(spot[0], spot[1], 0.0), 0.15)
    )
    assert not res.ok and res.failure is not None and "closed on nothing" in res.failure
    backend.execute(
        Step(
            1,
            "left",
            "follow",
            "initial",
            1,
            1,
            "GF",
            "release",
            Pose(spot[0], spot[1], 0.08),
            0.15,
        )
    )


def test_stop_from_another_thread_halts_a_running_step() -> None:
    b = SimBackend(_board(), seed=1)
    with b:
        x, y, z = b.state().arms["right"].tcp.xyz
        slow = Step(0, "right", "lead", "unimanual", 1, 1, "G1", "move", Pose(x + 0.1, y, z), 0.01)
        out: list = []
        worker = threading.Thread(target=lambda: out.append(b.execute(slow)))
        worker.start()
        deadline = time.monotonic() + 20
        while not b.state().moving and time.monotonic() < deadline:
            time.sleep(0.002)
        time.sleep(0.1)
        t_stop = b.state().time_s
        b.stop()
        worker.join(5.0)
        assert not worker.is_alive()
        assert out[0].stopped and not out[0].ok
        # Halted at once: at most one control period of simulated time after stop().
        assert b.state().time_s - t_stop <= 0.05
        with pytest.raises(BackendError):
            b.execute(slow)
        b.connect()
        assert b.execute(
            Step(1, "right", "lead", "unimanual", 1, 1, "G1", "move", Pose(x, y, z + 0.01), 0.1)
        ).ok


def test_render_overhead_maps_fixtures_to_their_pixels() -> None:
    board = _board()
    sc = build_scene(board, 0, settle=False)
    rgb, H = render_overhead(sc, 320, 240)
    assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8
    xy = board.xy_of(1)
    u, v, w = H @ np.array([xy[0], xy[1], 1.0])
    # The peg (blue) is drawn where the homography says.
    px = rgb[round(v / w), round(u / w)].astype(int)
    assert px[2] > px[0] + 40, px
    assert math.isfinite(float(np.sum(H)))


class _BrokenGl:
    """A renderer whose GL context fails once it draws."""

    def update_scene(self, *_args: object, **_kwargs: object) -> None:
        pass

    def render(self) -> None:
        raise RuntimeError("EGL_BAD_SURFACE")

    def enable_segmentation_rendering(self) -> None:
        pass

    def disable_segmentation_rendering(self) -> None:
        pass


@pytest.mark.parametrize("fails", ["making the renderer", "drawing"])
def test_either_overhead_render_reports_failing_gl_as_one_sim_error(
    fails: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import threading

    from craft_ui.robot.sim import scene as sim_scene
    from craft_ui.robot.sim.config import SimError

    def renderer(*_args: object) -> _BrokenGl:
        if fails == "making the renderer":
            raise RuntimeError("EGL_NOT_INITIALIZED")
        return _BrokenGl()

    sc = build_scene(_board(), 0, settle=False)
    monkeypatch.setattr(sim_scene, "_renderer", renderer)
    hint = r"offscreen rendering failed \(RuntimeError: EGL_.*\); set MUJOCO_GL=egl"
    with pytest.raises(SimError, match=hint):
        sc.render_overhead_camera(64, 48, 45.0, show_robot=False)
    with pytest.raises(SimError, match=hint):
        sc.robot_pixels_overhead(64, 48, 45.0)
    # The scene's lock is free again for the physics thread.
    free: list[bool] = []
    t = threading.Thread(target=lambda: free.append(sc.lock.acquire(blocking=False)))
    t.start()
    t.join()
    assert free == [True]


def test_rendering_in_one_thread_never_touches_another_thread_s_renderers() -> None:
    # A thread that renders keeps its GL context current; a second thread that renders more
    # sizes than the cache holds must not close (and so make current) the first one's.
    import threading

    sc = build_scene(_board(), 0, settle=False)
    other_rendered, done = threading.Event(), threading.Event()
    errors: list[BaseException] = []

    def other() -> None:
        try:
            render_overhead(sc, 64, 48)
            other_rendered.set()
            done.wait(60)
            render_overhead(sc, 64, 48)  # its own renderer still works
        except BaseException as err:
            errors.append(err)
            other_rendered.set()

    t = threading.Thread(target=other)
    t.start()
    assert other_rendered.wait(60)
    try:
        for k in range(6):
            rgb, _ = render_overhead(sc, 64 + 8 * k, 48)
            assert rgb.shape == (48, 64 + 8 * k, 3)
    finally:
        done.set()
        t.join(60)
    assert not errors, errors


def test_realtime_paces_to_the_wall_clock() -> None:
    b = SimBackend(_board(), seed=1, realtime=True)
    with b:
        x, y, z = b.state().arms["right"].tcp.xyz
        t0 = time.perf_counter()
        r = b.execute(
            Step(0, "right", "lead", "unimanual", 1, 1, "G1", "move", Pose(x, y, z + 0.04), 0.1)
        )
        wall = time.perf_counter() - t0
        assert r.ok, r.failure
        assert wall >= 0.9 * r.duration_s


@pytest.mark.slow
def test_a_dropped_cable_is_reported() -> None:
    b = SimBackend(_board(), seed=1)
    with b:
        p = _cable_point_near(b)
        r = b.execute(
            Step(0, "right", "lead", "initial", 1, 1, "G0", "cage", Pose(p[0], p[1], 0.0), 0.15)
        )
        assert r.ok, r.failure
        # The jaw fails open (as if its actuator lost power) while the arm lifts.
        sc = b.scene
        sc.data.ctrl[sc.jaw_act["right"]] = sc.cage.jaw_travel_m
        lift = b.execute(
            Step(1, "right", "lead", "initial", 1, 1, "G1", "move", Pose(p[0], p[1], 0.08), 0.1)
        )
        assert not lift.ok
        assert lift.failure is not None and "dropped the cable" in lift.failure


@pytest.mark.slow
def test_a_cage_keeps_a_bight_pulled_taut_across_its_mouths() -> None:
    # Both stretches leaving the tunnel pulled the same way across it, as when the cage
    # carries a bight (the tail dragged round the last peg runs back beside the routed
    # stretch): the cable, bent over the wall's end at both mouths, must stay caged. Stepped
    # at the full 2 ms throughout, it slid out round a mouth's corner under 9 N a stretch.
    b = SimBackend(_board(), seed=1)
    with b:
        p = _cable_point_near(b)
        for k, (action, z) in enumerate((("cage", 0.0), ("move", 0.04))):
            r = b.execute(
                Step(k, "right", "lead", "initial", 1, 1, "G0", action, Pose(p[0], p[1], z), 0.15)  # type: ignore[arg-type]
            )
            assert r.ok, r.failure
        sc = b.scene
        c, R = sc.cage_pose("right")
        local = (sc.cable_xyz() - c) @ R
        at_jaws = [
            k
            for k in range(sc.n_vertices)
            if abs(local[k, 0]) < 0.02 and np.linalg.norm(local[k, 1:]) < 0.01
        ]
        # Three vertices of each stretch beyond the mouths share the pull.
        legs = [*range(min(at_jaws) - 3, min(at_jaws)), *range(max(at_jaws) + 1, max(at_jaws) + 4)]
        across = R[:, 1]
        period_s = 0.1
        for pull_n in np.arange(0.25, 12.01, 0.25):
            with sc.lock:
                for k in legs:
                    sc.data.xfrc_applied[int(sc.vertex_body[k]), :3] = (pull_n / 3.0) * across
                sc.step(round(period_s / sc.config.timestep_s))
            assert sc.holds_cable("right"), f"the cable left the cage under {pull_n:g} N a stretch"
        assert sc.fine_steps > 0


def _grasp_across_the_cable(b: SimBackend) -> tuple[np.ndarray, float, Step]:
    """A point of the cable (on the lay of ``_board()``), the cable's yaw there, and a step
    that grips it there."""
    cable = b.cable_xyz()
    k = int(np.argmin(np.linalg.norm(cable[:, :2] - np.array([0.16, 0.08]), axis=1)))
    p, tangent = point_at_arc(cable, float(arc_lengths(cable)[k]))
    cable_yaw = math.atan2(tangent[1], tangent[0])
    pose = Pose(float(p[0]), float(p[1]), 0.0, cable_yaw)
    return p, cable_yaw, Step(0, "right", "lead", "initial", 1, 1, "G0", "grip", pose, 0.15)


@pytest.mark.slow
@pytest.mark.parametrize("primitive", ["bimanual", "unimanual"])
def test_held_tunnel_takes_the_clip_yaw_beside_a_clip(primitive: str) -> None:
    """Beside a U/Y-clip the jaws must line the cable up with the slot (eq. 6), so a held
    tunnel turns to the plan's yaw; elsewhere it turns with the cable."""
    b = SimBackend(_board(), seed=1)
    with b:
        p, cable_yaw, grasp = _grasp_across_the_cable(b)
        slot_yaw = cable_yaw + math.radians(60.0)
        lift = Step(1, "right", "lead", "initial", 1, 1, "G1", "move", Pose(p[0], p[1], 0.04, cable_yaw), 0.1)  # fmt: skip
        beside = Step(2, "right", "lead", primitive, 2, 2, "G2", "move", Pose(p[0] + 0.02, p[1], 0.04, slot_yaw), 0.1, holds_yaw=primitive == "bimanual")  # type: ignore[arg-type]  # fmt: skip
        for st in (grasp, lift, beside):
            r = b.execute(st)
            assert r.ok, r.failure
        tcp_yaw = b.state().arms["right"].tcp.yaw_rad
        off_slot = abs(math.remainder(tcp_yaw - slot_yaw, math.pi))
        if primitive == "bimanual":
            assert off_slot < math.radians(8.0)
        else:
            assert off_slot > math.radians(30.0)


@pytest.mark.slow
def test_a_held_tunnel_follows_the_cable_no_further_than_60_degrees_from_the_plan() -> None:
    # Where the cable leaves the cage arched or slack its direction says little; followed
    # all the way, it once turned a wrist 140° past the plan into its limit (tier3_loop).
    b = SimBackend(_board(), seed=1)
    with b:
        p, cable_yaw, grasp = _grasp_across_the_cable(b)
        plan_yaw = cable_yaw + math.radians(90.0)
        lift = Step(1, "right", "lead", "initial", 1, 1, "G1", "move", Pose(p[0], p[1], 0.04, plan_yaw), 0.1)  # fmt: skip
        for st in (grasp, lift):
            r = b.execute(st)
            assert r.ok, r.failure
        tcp_yaw = b.state().arms["right"].tcp.yaw_rad
        off_plan = abs(math.remainder(tcp_yaw - plan_yaw, math.pi))
        assert math.radians(40.0) < off_plan < math.radians(62.0)


def test_within_of_limits_the_turn_from_a_reference_modulo_pi() -> None:
    lim = math.radians(60.0)
    assert within_of(0.3, 0.0, lim) == pytest.approx(0.3)
    assert within_of(math.radians(80.0), 0.0, lim) == pytest.approx(lim)
    # 170° is 10° from the reference's other end, 180°.
    assert within_of(math.radians(170.0), 0.0, lim) == pytest.approx(math.radians(170.0))
    assert within_of(math.radians(-100.0), math.radians(10.0), lim) == pytest.approx(
        math.radians(-110.0)
    )


def test_a_grasp_takes_the_stretch_next_to_the_held_point_along_the_cable() -> None:
    # A cable that runs out along y = 0 and comes back along y = 0.01: two stretches pass
    # within the snap radius of the grasp goal at x = 0.30, at arc 0.30 m and about 0.72 m.
    out = np.stack([np.linspace(0.0, 0.5, 51), np.zeros(51), np.zeros(51)], axis=1)
    back = np.stack([np.linspace(0.5, 0.0, 51), np.full(51, 0.01), np.zeros(51)], axis=1)
    cable = np.concatenate([out, back[1:]])
    s = arc_lengths(cable)
    d = np.linalg.norm(cable - np.array([0.30, 0.006, 0.0]), axis=1)
    assert s[int(np.argmin(d))] > 0.6  # the nearest point is on the returning stretch
    # A follower grasps between F0 and a leader held at arc 0.35 m: the outgoing stretch.
    k = stretch_nearest_along(d, s, 0.35, before=True)
    assert abs(cable[k, 0] - 0.30) < 0.006 and cable[k, 1] == 0.0
    # A leader grasps past a follower held at arc 0.60 m: the returning stretch.
    k = stretch_nearest_along(d, s, 0.60, before=False)
    assert abs(cable[k, 0] - 0.30) < 0.006 and cable[k, 1] == 0.01
    # Nothing on the asked side: the nearest point.
    assert stretch_nearest_along(d, s, 0.05, before=True) == int(np.argmin(d))


@pytest.mark.slow
def test_an_open_gripper_leaves_the_cable_straight_up_without_turning() -> None:
    # Turning the open cage while it is still among the cable (or swinging it on a
    # joint-space path) would rake the cable along with it.
    b = SimBackend(_board(), seed=1)
    with b:
        p = _cable_point_near(b)

        def step(i: int, action: str, z: float, yaw: float) -> Step:
            pose = Pose(float(p[0]), float(p[1]), z, yaw)
            return Step(i, "right", "lead", "initial", 1, 1, "G0", action, pose, 0.15)  # type: ignore[arg-type]

        for st in (step(0, "cage", 0.0, 0.0), step(1, "release", 0.0, 0.0)):
            r = b.execute(st)
            assert r.ok, r.failure
        before = b.cable_xyz()
        yaw0 = b.state().arms["right"].tcp.yaw_rad
        # Straight up, asking for a tunnel yaw 90° off the one it has.
        r = b.execute(step(2, "move", 0.06, yaw0 + math.pi / 2))
        assert r.ok, r.failure
        moved = float(np.max(np.linalg.norm(b.cable_xyz() - before, axis=1)))
        assert moved < 0.01
        assert abs(wrap_pi(b.state().arms["right"].tcp.yaw_rad - yaw0)) < math.radians(5)


def test_a_release_opens_in_place_without_turning_to_the_pose_yaw() -> None:
    # A held tunnel turns with the cable, so its yaw differs from the plan's; turning the
    # open cage to the plan's yaw right where it let go swept the cable out of the other
    # gripper 4 cm away (tier3_loop's hand swap).
    b = SimBackend(_board(), seed=1)
    with b:
        p = _cable_point_near(b)
        pose = Pose(float(p[0]), float(p[1]), 0.0, 0.0)
        r = b.execute(Step(0, "right", "lead", "initial", 1, 1, "G0", "cage", pose, 0.15))
        assert r.ok, r.failure
        yaw0 = b.state().arms["right"].tcp.yaw_rad
        before = b.cable_xyz()
        turned = Pose(pose.x_m, pose.y_m, 0.0, wrap_pi(yaw0 + math.pi / 2))
        r = b.execute(Step(1, "right", "lead", "initial", 1, 1, "G0", "release", turned, 0.15))
        assert r.ok, r.failure
        assert abs(wrap_pi(b.state().arms["right"].tcp.yaw_rad - yaw0)) < math.radians(5)
        assert float(np.max(np.linalg.norm(b.cable_xyz() - before, axis=1))) < 0.01


@pytest.mark.slow
def test_a_grasp_from_the_end_pinches_the_cable_that_far_from_its_free_end() -> None:
    board = dataclasses.replace(_board(), cable=CableSpec(0.6))
    b = SimBackend(board, seed=2)
    with b:
        end = b.cable_xyz()[-1]
        # The plan's estimate of the end is 10 cm off; the backend finds the end itself.
        guess = Pose(float(end[0]) - 0.1, float(end[1]), 0.0, 0.0)
        grip = Step(
            0, "right", "lead", "unimanual", 1, 1, "end", "grip", guess, 0.15, from_end_m=0.025
        )
        r = b.execute(grip)
        assert r.ok, r.failure
        cable = b.cable_xyz()
        s = arc_lengths(cable)
        tcp = np.array(b.state().arms["right"].tcp.xyz)
        held = float(s[int(np.argmin(np.linalg.norm(cable - tcp, axis=1)))])
        assert abs((float(s[-1]) - held) - 0.025) <= b.config.segment_m / 2 + 1e-9
        # Pointed along +y, the end sticks out of the cage on that side.
        lift = Pose(tcp[0], tcp[1], 0.05, math.pi / 2)
        move = Step(1, "right", "lead", "unimanual", 1, 1, "end", "move", lift, 0.1, holds_yaw=True)
        r = b.execute(move)
        assert r.ok, r.failure
        cable = b.cable_xyz()
        tcp = np.array(b.state().arms["right"].tcp.xyz)
        assert cable[-1][1] - tcp[1] > 0.015


@pytest.mark.slow
def test_a_held_end_turned_on_and_on_unwinds_the_wrist_the_other_way_round() -> None:
    board = dataclasses.replace(_board(), cable=CableSpec(0.6))
    b = SimBackend(board, seed=2)
    with b:
        end = b.cable_xyz()[-1]
        grip = Step(0, "right", "lead", "unimanual", 1, 1, "end", "grip", Pose(float(end[0]), float(end[1]), 0.0, 0.0), 0.15, from_end_m=0.025)  # fmt: skip
        assert b.execute(grip).ok
        tcp = b.state().arms["right"].tcp
        lift = Pose(tcp.xyz[0], tcp.xyz[1], 0.05, tcp.yaw_rad)
        assert b.execute(Step(1, "right", "lead", "unimanual", 1, 1, "end", "move", lift, 0.1, holds_yaw=True)).ok  # fmt: skip
        goal, turns = tcp.yaw_rad, []
        lower, upper = JOINT_LOWER_RAD[-1], JOINT_UPPER_RAD[-1]
        # Each step asks the end to point 150° further round; the wrist's last joint, which
        # turns the tunnel, has 458° in all, so turning on the short way runs out by the
        # third step, and the wrist must go back round the other way instead.
        for k in range(2, 6):
            goal += math.radians(150.0)
            before = b.state().arms["right"].joints_rad[-1]
            pose = Pose(tcp.xyz[0], tcp.xyz[1], 0.05, goal)
            r = b.execute(Step(k, "right", "lead", "unimanual", 1, 1, "end", "move", pose, 0.1, holds_yaw=True))  # fmt: skip
            assert r.ok, r.failure
            after = b.state().arms["right"].joints_rad[-1]
            assert lower < after < upper
            turns.append(math.degrees(after - before))
        assert all(abs(t) > 90.0 for t in turns), turns
        assert len({math.copysign(1.0, t) for t in turns}) == 2, turns


def test_the_cable_is_looked_at_once_it_has_come_to_rest() -> None:
    b = SimBackend(_board(), seed=2)
    with b:
        sc = b.scene
        with sc.lock:
            # Toss the whole cable up at 0.4 m/s, as a fetched tail is flung about.
            m = sc.model
            for body in sc.vertex_body:
                if body > 0 and m.body_jntnum[body] == 3:
                    adr = int(m.body_dofadr[body])
                    sc.data.qvel[adr : adr + 3] = 0.4 / math.sqrt(3.0)
        t0 = b.state().time_s
        seen = b.settled_cable()
        waited = b.state().time_s - t0
        assert 0.1 < waited <= sim_backend.SETTLE_TIMEOUT_S + 1e-6
        assert float(np.max(seen[:, 2])) < 0.01  # back down on the board
        later = b.settled_cable(timeout_s=0.2, speed_m_s=0.0)  # 0.2 s more, whatever moves
        assert float(np.max(np.linalg.norm(later - seen, axis=1))) < 0.003
        # At rest already, it looks at once.
        t1 = b.state().time_s
        b.settled_cable()
        assert b.state().time_s - t1 < 0.05


def test_a_grasp_from_the_end_fails_clearly_where_no_end_is_near(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The backend looks for the end around the plan's estimate, not anywhere at all.
    monkeypatch.setattr(sim_grasp, "END_SEARCH_M", 0.1)
    board = dataclasses.replace(_board(), cable=CableSpec(0.6))
    b = SimBackend(board, seed=2)
    with b:
        end = b.cable_xyz()[-1]
        far = Pose(float(end[0]) - 0.2, float(end[1]) - 0.1, 0.0, 0.0)
        grip = Step(
            0, "right", "lead", "unimanual", 1, 1, "end", "grip", far, 0.15, from_end_m=0.025
        )
        r = b.execute(grip)
        assert not r.ok and r.failure is not None
        assert "free end" in r.failure and "Traceback" not in r.failure


@pytest.mark.parametrize("open_", [True, False])
def test_an_open_jaw_touches_no_cable(open_: bool) -> None:
    # Slid out, the jaw plate lies under the board surface beside the cage; touching the
    # cable lying there, it carried a stretch of tail up with the rising gripper.
    sc = build_scene(_board(), seed=1, settle=False)
    with sc.lock:
        sc.set_jaw("right", open_=open_)
        sc.forward()
        g = sc.jaw_geom["right"]
        plate = sc.data.geom_xpos[g].copy()
        _place_vertex(sc, sc.n_vertices // 2, plate)  # a cable point inside the plate
        sc.forward()
        touching = [
            k
            for k in range(sc.data.ncon)
            if g in (sc.data.contact[k].geom1, sc.data.contact[k].geom2)
        ]
    assert (not touching) if open_ else touching


@pytest.mark.slow
@pytest.mark.parametrize("latched", [False, True])
def test_a_connector_latch_holds_the_free_end_against_a_pull(latched: bool) -> None:
    board = Board(
        name="latch-test",
        grid=Grid(30, 40, 0.0125),
        fixtures=Arrangement(
            (
                Fixture(0, FixtureType.CONNECTOR, (2, 4), 0.0),
                Fixture(1, FixtureType.CONNECTOR, (20, 30), 90.0),
            )
        ),
        cable=CableSpec(0.6),
    )
    sc = build_scene(board, seed=2)
    with sc.lock:
        if latched:
            sc.latch(1)
        end_body = int(sc.vertex_body[-1])
        before = sc.cable_xyz()[-1].copy()
        sc.data.xfrc_applied[end_body, :3] = (0.0, 0.0, 0.05)  # 0.05 N up, ~8x its weight
        sc.step(round(0.5 / sc.config.timestep_s))
        moved = float(np.linalg.norm(sc.cable_xyz()[-1] - before))
    assert (moved < 0.005) if latched else (moved > 0.02)


def _place_vertex(sc: SimScene, k: int, xyz: np.ndarray) -> None:
    """Put cable vertex k at a board-frame point (its body slides in its parent's frame)."""
    m, d = sc.model, sc.data
    body = int(sc.vertex_body[k])
    parent = int(m.body_parentid[body])
    local = d.xmat[parent].reshape(3, 3).T @ (xyz - d.xpos[parent]) - m.body_pos[body]
    adr = int(m.jnt_qposadr[m.body_jntadr[body]])
    d.qpos[adr : adr + 3] = local


@pytest.mark.slow
def test_a_pinched_cable_folded_at_the_jaws_is_still_held() -> None:
    # Folded at a pinch, the cable leaves the tunnel on the side it came in: it does not
    # cross the tunnel's mid-plane, and is held all the same while the pinched point is in
    # the jaws; pulled out of them, it is dropped.
    b = SimBackend(_board(), seed=1)
    with b:
        p = _cable_point_near(b)
        grip = Step(0, "right", "lead", "initial", 1, 1, "G0", "grip", Pose(p[0], p[1], 0.0), 0.15)
        res = b.execute(grip)
        assert res.ok, res.failure
        sc = b.scene
        c, R = sc.cage_pose("right")
        eq = sc.pinch_eq["right"]
        pinned = next(
            k for k in range(sc.n_vertices) if sc.vertex_body[k] == sc.model.eq_obj2id[eq]
        )
        x, y = R[:, 0], R[:, 1]
        for k, (ax, ay) in {
            pinned - 1: (0.015, -0.004),
            pinned: (0.002, 0.0),
            pinned + 1: (0.015, 0.004),
        }.items():
            _place_vertex(sc, k, c + ax * x + ay * y)
        sc.forward()
        local = (b.cable_xyz()[pinned - 1 : pinned + 2] - c) @ R
        assert np.all(local[:, 0] > 0.0)  # nothing crosses the mid-plane here
        assert sc.holds_cable("right")
        _place_vertex(sc, pinned, c + 0.03 * y)
        sc.forward()
        assert not sc.holds_cable("right")


@pytest.mark.slow
def test_a_grip_on_the_end_pins_the_end_stretch_not_a_nearer_one_across_it() -> None:
    # The tail lying across the routed cable: both stretches in the tunnel, the routed one
    # nearer its centre. A grip from the end pins the end's stretch; a plain grip the nearest.
    board = dataclasses.replace(_board(), cable=CableSpec(0.6))
    for from_end_m in (0.025, None):
        sc = build_scene(board, seed=2, settle=False)
        with sc.lock:
            c, R = sc.cage_pose("right")
            x, y = R[:, 0], R[:, 1]
            n = sc.n_vertices
            mid = n // 2
            _place_vertex(sc, mid, c + 0.001 * y)
            _place_vertex(sc, n - 2, c + 0.006 * x)
            _place_vertex(sc, n - 1, c + 0.006 * x + sc.config.segment_m * y)
            sc.forward()
            assert sc.end_stretch_in_tunnel("right", 0.025) == n - 2
            assert sc.pinch("right", from_end_m)
            body = int(sc.model.eq_obj2id[sc.pinch_eq["right"]])
        pinned = int(np.flatnonzero(sc.vertex_body == body)[0])
        assert pinned == (n - 2 if from_end_m is not None else mid)


@pytest.mark.slow
def test_a_grip_on_the_end_comes_down_again_where_the_end_was_pushed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The cage coming down where the end lies across another stretch pushed the light end
    # aside (5 cm) and closed on the other stretch: the grip opens and takes the end where
    # it now lies, so the carry that follows takes the end, not a mid-cable point.
    board = dataclasses.replace(_board(), cable=CableSpec(0.6))
    b = SimBackend(board, seed=2)
    real_approach = sim_backend.approach
    calls: list[int] = []

    def pushed_aside(sc: SimScene, *args: object, **kwargs: object) -> None:
        real_approach(sc, *args, **kwargs)  # type: ignore[arg-type]
        calls.append(1)
        if len(calls) == 1:
            with sc.lock:
                cable = sc.cable_xyz()
                for k in range(sc.n_vertices - 4, sc.n_vertices):
                    _place_vertex(sc, k, cable[k] + np.array([0.0, 0.05, 0.0]))
                sc.forward()

    monkeypatch.setattr(sim_backend, "approach", pushed_aside)
    with b:
        end = b.cable_xyz()[-1]
        guess = Pose(float(end[0]), float(end[1]), 0.0, 0.0)
        grip = Step(
            0, "right", "lead", "unimanual", 1, 1, "end", "grip", guess, 0.15, from_end_m=0.025
        )
        r = b.execute(grip)
        assert r.ok, r.failure
        assert len(calls) == 2
        assert b.scene.end_stretch_in_tunnel("right", 0.025) is not None


def test_a_free_joint_space_move_must_keep_to_its_line_while_it_is_among_the_cable(
    backend: SimBackend,
) -> None:
    # The same sideways move, as a joint-space interpolation: from just above the board it
    # strays more than 1 cm off the straight line while still low (and would rake the
    # cable), though it never dips below its start; well above the cable it may.
    arm = "right"
    ik = backend.scene.ik[arm]

    def joint_path(p0: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q0 = np.asarray(ik.solve(p0, tool_down_rotation(0.0), ik.posture_rad, max_iters=300).q_rad)
        q1 = np.asarray(ik.solve(target, tool_down_rotation(0.0), q0, max_iters=300).q_rad)
        return q0, q1

    saved = backend.motion.q_cmd[arm].copy()
    try:
        low, up = np.array([0.12, 0.10, 0.005]), np.array([0.30, 0.18, 0.08])
        q0, q1 = joint_path(low, up)
        backend.motion.q_cmd[arm] = q0
        lowest = min(ik.fk(q0 + s * (q1 - q0))[0][2] for s in np.linspace(0.05, 0.95, 19))
        assert lowest >= low[2] - 0.005  # not refused for dipping
        assert not backend.motion.joint_path_stays_high(arm, q1, low, up)
        high, higher = np.array([0.12, 0.10, 0.12]), np.array([0.30, 0.18, 0.20])
        q0, q1 = joint_path(high, higher)
        backend.motion.q_cmd[arm] = q0
        assert backend.motion.joint_path_stays_high(arm, q1, high, higher)
    finally:
        backend.motion.q_cmd[arm] = saved  # the module's backend: leave its command as it was


@pytest.mark.slow
def test_a_grasp_takes_the_yaw_whose_wrist_can_make_the_hold_s_turn() -> None:
    # Of the jaws' two half-turn-symmetric yaws (and the last joint's windings, a whole turn
    # apart), the nearest may leave the wrist's last joint too little room for the turn the
    # hold will make (a peg wrapped 200° the wrong way round for it); knowing the turn, the
    # grasp takes one that keeps it off its limits over the whole hold.
    def grasp_q(turn: tuple[float, float] | None) -> tuple[np.ndarray, float, ArmIk]:
        b = SimBackend(_board(), seed=2)
        with b:
            _, _, grasp = _grasp_across_the_cable(b)
            assert b.execute(dataclasses.replace(grasp, hold_turn_rad=turn)).ok
            arm = b.state().arms["right"]
            return np.array(arm.joints_rad), arm.tcp.yaw_rad, b.scene.ik["right"]

    q_blind, yaw_blind, ik = grasp_q(None)

    def margin(q: np.ndarray, yaw: float, turn: tuple[float, float]) -> float:
        return hold_wrist_margin_rad(ik, q, yaw, HoldAhead(turn, None))

    # The turn's direction the blind grasp's wrist has the least room for.
    worst = min((-1.0, 1.0), key=lambda s: margin(q_blind, yaw_blind, (0.0, s * 3.5)))
    lo, hi = sorted((0.0, worst * math.radians(200.0)))
    assert margin(q_blind, yaw_blind, (lo, hi)) < HOLD_MARGIN_RAD
    q_seen, yaw_seen, _ = grasp_q((lo, hi))
    assert margin(q_seen, yaw_seen, (lo, hi)) >= HOLD_MARGIN_RAD


def test_a_grasp_s_branch_is_chosen_once_and_kept_down_to_the_cable() -> None:
    # Chosen for the hold at the travel height, the grasp's branch is not chosen for it
    # again over the cable (a half turn there on a fresh prediction sweeps the cable away).
    b = SimBackend(_board(), seed=2)
    with b:
        m = b.motion
        offered: list[bool] = []
        choose = m._choose_yaw  # pyright: ignore[reportPrivateUsage]

        def spy(arm, target, yaws, hold_turn, *, swing=False):  # type: ignore[no-untyped-def]
            offered.append(hold_turn is not None)
            return choose(arm, target, yaws, hold_turn, swing=swing)

        m._choose_yaw = spy  # type: ignore[method-assign]  # pyright: ignore[reportPrivateUsage]
        p, cable_yaw, _ = _grasp_across_the_cable(b)
        m.hold_turn["right"] = HoldAhead((0.0, math.radians(90.0)), None)
        m.move("right", np.array([p[0], p[1], 0.06]), cable_yaw, 0.1, follow=False)
        m.move("right", np.array([p[0], p[1], 0.04]), cable_yaw, 0.1, follow=False)
        # Another grasp's hold is chosen for afresh.
        m.hold_turn["right"] = HoldAhead((math.radians(-90.0), 0.0), None)
        m.move("right", np.array([p[0], p[1], 0.06]), cable_yaw, 0.1, follow=False)
        # The first move for a hold chooses with it and compares the plain choice; the next
        # move for the same grasp chooses plainly; a new hold is chosen for again.
        assert offered == [True, False, False, True, False]
