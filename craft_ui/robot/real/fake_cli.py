"""Run the fake YuMi controller on its own: ``python -m craft_ui.robot.real.fake_cli``.

For demos of the GUI's real backend without a robot; see
:mod:`craft_ui.robot.real.fake_controller`.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.real.errors import ControllerError
from craft_ui.robot.real.fake_controller import LOOPBACK, FakeYuMiController


def main(argv: list[str] | None = None) -> int:
    """Run a fake controller until interrupted: ``python -m craft_ui.robot.real.fake_cli``.

    Point the real backend at it with ``craft-ui run BOARD --backend real --controller
    127.0.0.1:PORT`` (PORT is ``--rws-port``); it sends EGM to the backend's default ports.
    """
    parser = argparse.ArgumentParser(
        prog="python -m craft_ui.robot.real.fake_cli",
        description="A fake ABB YuMi controller (EGM + RWS) on 127.0.0.1, for demos without a robot.",
    )
    parser.add_argument("--rws-port", type=int, default=8081, help="RWS HTTP port on 127.0.0.1")
    parser.add_argument(
        "--egm-left", type=int, default=6511, help="the backend's EGM port, left arm"
    )
    parser.add_argument(
        "--egm-right", type=int, default=6512, help="the backend's EGM port, right arm"
    )
    parser.add_argument("--drop", type=float, default=0.0, help="packet-loss probability, 0–1")
    parser.add_argument("--lag-ms", type=float, default=0.0, help="extra feedback delay, ms")
    parser.add_argument(
        "--at-ready",
        action="store_true",
        help="start the arms at the ready pose instead of ABB's calibration pose",
    )
    args = parser.parse_args(argv)
    if not 0.0 <= args.drop < 1.0:
        sys.stderr.write(f"fake_controller: error: --drop {args.drop} must be in [0, 1)\n")
        return 2
    fake = FakeYuMiController(
        egm_ports={"left": args.egm_left, "right": args.egm_right},
        initial_q_rad=yk.READY_RAD if args.at_ready else None,
        rws_port=args.rws_port,
    )
    fake.drop_probability = args.drop
    fake.lag_s = args.lag_ms / 1000.0
    try:
        fake.start()
    except ControllerError as err:
        sys.stderr.write(f"fake_controller: error: {err}\n")
        return 2
    print(
        f"fake YuMi controller: RWS on http://{LOOPBACK}:{fake.rws_port}, EGM to "
        f"{LOOPBACK}:{args.egm_left} (left) and :{args.egm_right} (right); Ctrl+C stops",
        flush=True,
    )
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        done.wait()
    except KeyboardInterrupt:
        pass
    finally:
        fake.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
