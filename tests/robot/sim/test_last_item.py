"""The route's last peg: the leader's pull before it lets go draws the cable tight round it."""

from __future__ import annotations

from pathlib import Path

from craft_ui.board import load_board
from craft_ui.robot.sim.config import SimConfig
from craft_ui.robot.sim.harness import simulate

DATA = Path(__file__).parent / "data"


def test_the_last_pegs_pull_takes_up_the_slack_the_wrap_dragged_along() -> None:
    """A board drawn for tier 1 (seed 2019) as its bench trial shifted it, with that
    trial's lay and jaw friction: the cable from the first peg to the leader bowed 2 cm
    below the last one while the wrap dragged it round, and a pull through the cage left
    the bow there (not routed: 21 mm off the peg). The simulator's own cable is read
    (``truth``): what is tested is the pull, not the looks."""
    board = load_board(DATA / "last_peg_t1_s2019.json")
    run = simulate(
        board,
        None,
        seed=779496224,
        config=SimConfig(gripper_friction_scale=0.986478),
        look="truth",
    )
    assert run.failure is None, run.failure
    assert run.routed == (True, True)
