"""``craft-ui run``: the plan through the supervisor, headless; against the fake controller."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from collections.abc import Iterator

import pytest

from craft_ui.cli import main
from craft_ui.robot.real import FakeYuMiController


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [int(s.getsockname()[1]) for s in socks]
    finally:
        for s in socks:
            s.close()


@pytest.fixture
def fake_at_home() -> Iterator[tuple[FakeYuMiController, list[int]]]:
    ports = _free_ports(2)
    with FakeYuMiController(egm_ports={"left": ports[0], "right": ports[1]}) as fake:
        yield fake, ports


def _run(*args: str, timeout_s: float = 240.0) -> subprocess.CompletedProcess[str]:
    # A process of its own, as an operator runs it (its EGM threads do not share the fake's GIL).
    return subprocess.run(
        [sys.executable, "-m", "craft_ui.cli", "run", *args],
        capture_output=True,
        check=False,
        text=True,
        timeout=timeout_s,
    )


@pytest.mark.slow  # the move to ready from ABB home at the first-run speed, then three steps
def test_run_real_from_abb_home_moves_to_ready_and_runs_the_first_steps(
    fake_at_home: tuple[FakeYuMiController, list[int]],
) -> None:
    fake, ports = fake_at_home
    p = _run(
        "tier1_pegs",
        "--backend", "real",
        "--controller", f"127.0.0.1:{fake.rws_port}",
        "--egm-ports", f"{ports[0]},{ports[1]}",
        "--egm-watchdog-ms", "3000",  # the fake shares a busy test machine
        "--steps", "3",
        "--json",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert set(out) == {
        "routed", "completion_ratio", "execution_time_s", "wall_time_s", "failure",
        "failure_category", "steps_done", "steps_total",
    }  # fmt: skip
    assert (out["steps_done"], out["steps_total"]) == (3, 3)
    assert out["failure"] is None
    assert all(r is False for r in out["routed"])  # no item reached in three steps
    assert fake.open_sessions == 0
    assert {c[1] for c in fake.sg_commands} >= {2}  # calibrated on connect


def test_run_real_against_an_emergency_stop_exits_2_naming_it(
    fake_at_home: tuple[FakeYuMiController, list[int]],
) -> None:
    fake, ports = fake_at_home
    fake.emergency_stop()
    p = _run(
        "--backend", "real",
        "--controller", f"127.0.0.1:{fake.rws_port}",
        "--egm-ports", f"{ports[0]},{ports[1]}",
        "--json",
    )  # fmt: skip
    assert p.returncode == 2 and p.stdout == ""
    assert "emergency stop" in p.stderr and p.stderr.count("\n") == 1
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--backend", "real", "--controller", "127.0.0.1:1"], "cannot reach the controller"),
        (["--backend", "real", "--controller", "host:http"], "controller address"),
        (["--backend", "real", "--egm-ports", "6511"], "--egm-ports"),
        (["--backend", "real", "--steps", "0"], "--steps must be"),
        (["--backend", "sim", "--camera", "0"], "--camera is for the real backend"),
        (["--backend", "real", "--look", "image"], "--look is for the sim backend"),
        (["--backend", "real", "--route", "0, +9"], ""),
        (["--backend", "moon"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    if "moon" in args:  # argparse's own error
        with pytest.raises(SystemExit) as exit_info:
            main(["run", *args])
        assert exit_info.value.code == 2
    else:
        assert main(["run", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow  # builds and steps the MuJoCo scene
def test_run_sim_goes_through_the_supervisor_and_reports_the_first_steps() -> None:
    p = _run("tier1_pegs", "--backend", "sim", "--steps", "6", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert (out["steps_done"], out["steps_total"]) == (6, 6)
    assert out["failure"] is None and out["execution_time_s"] > 0
    assert out["routed"] and all(isinstance(r, bool) for r in out["routed"])
    assert "plan_loaded" in p.stderr  # the supervisor's events are logged


@pytest.mark.slow  # two short simulated runs of one item
def test_sim_and_run_on_the_sim_backend_give_the_same_run(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # One runner: the same board, route and seed give the same routed items, failure and
    # simulated time (bit for bit: the same steps on the same physics), whichever command.
    args = ["tier1_clip", "--route", "0, +1", "--seed", "3", "--json"]
    assert main(["sim", *args]) == 0
    sim = json.loads(capsys.readouterr().out)
    assert main(["run", *args, "--backend", "sim"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["steps_done"] == run["steps_total"] > 0
    assert set(run) == set(sim) | {"steps_done", "steps_total"}
    for key in ("routed", "completion_ratio", "execution_time_s", "failure", "failure_category"):
        assert run[key] == sim[key], key
    assert sim["execution_time_s"] > 0


def test_a_run_that_ended_early_names_its_failure_category() -> None:
    from craft_ui.robot.failure import FailureCategory as C
    from craft_ui.robot.runner import run_failure_category
    from craft_ui.robot.supervisor import SupervisorState as S

    dropped = "step 7 (right arm, G2): the right gripper dropped the cable"
    assert run_failure_category((True, None), dropped, S.FAILED) is C.DROPPED
    # The same text after a routed check that came back False is that item not routed.
    assert run_failure_category((True, False), "item 2 (fixture 2) not routed", S.FAILED) is (
        C.NOT_ROUTED
    )
    assert run_failure_category((None,), "STOP pressed", S.STOPPED) is C.OTHER
    assert run_failure_category((True, True), None, S.DONE) is None
