"""The YuMi SmartGripper through the StateMachine add-in's ``TRobSG`` routine, over RWS.

A command is two RAPID variables of module ``TRobSG`` in the arm's task (``command_input``,
``target_position_input`` in mm), then a pulse on ``RUN_SG_ROUTINE``; the RAPID side
(``rapid/TRobSG.mod``, or the add-in's own module) runs it and sets ``command_input`` back
to NONE. Completion is read from the gripper itself: its measured opening
(``hand_ActualPosition``) against the target, never from the command being accepted, so a
gripper that does not move fails with where it stayed.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time

from craft_ui.planner.plan import Arm
from craft_ui.robot.backend import GripperState
from craft_ui.robot.real.config import SGCommand, YuMiConfig
from craft_ui.robot.real.errors import ControllerError
from craft_ui.robot.real.rws import RwsLink, RwsRefused

log = logging.getLogger(__name__)

_POLL_S = 0.03
_STILL_READS = 3


@dataclasses.dataclass(frozen=True)
class GripperCommand:
    """What one gripper state is on the SmartGripper: the command and its target (mm)."""

    command: SGCommand
    target_mm: float


class SmartGripper:
    """Both SmartGrippers of one controller (see the module docstring)."""

    def __init__(self, config: YuMiConfig, rws: RwsLink, stop: threading.Event) -> None:
        self._config = config
        self._rws = rws
        self._stop = stop

    def command_for(self, state: GripperState) -> GripperCommand:
        sg = self._config.gripper
        if state is GripperState.CAGE:
            width = min(sg.open_mm, 2000.0 * self._config.cable_radius_m + sg.cage_clearance_mm)
            return GripperCommand(SGCommand.MOVE_TO, round(width, 1))
        if state is GripperState.GRIP:
            return GripperCommand(SGCommand.GRIP_IN, 0.0)
        return GripperCommand(SGCommand.GRIP_OUT, sg.open_mm)

    def opening_mm(self, arm: Arm) -> float:
        sg = self._config.gripper
        counts = self._rws.get_signal(
            sg.signal(sg.actual_position_signal, arm), sg.hand_network, sg.signal(sg.hand_unit, arm)
        )
        return 1000.0 * counts / sg.actual_position_per_m

    def calibrated(self, arm: Arm) -> bool:
        sg = self._config.gripper
        value = self._rws.get_signal(
            sg.signal(sg.calibrated_signal, arm), sg.hand_network, sg.signal(sg.hand_unit, arm)
        )
        return value >= 0.5

    def send(self, arm: Arm, command: SGCommand, target_mm: float = 0.0) -> None:
        """Write the command into the arm's ``TRobSG`` and pulse ``RUN_SG_ROUTINE``."""
        sg, task = self._config.gripper, self._config.task(arm)
        self._rws.set_rapid_num(task, sg.module, sg.target_var, target_mm)
        self._rws.set_rapid_num(task, sg.module, sg.command_var, int(command))
        # The routine runs on the rising edge: make sure there is one.
        self._rws.set_digital(sg.run_signal, False, sg.run_network, sg.run_unit)
        self._rws.set_digital(sg.run_signal, True, sg.run_network, sg.run_unit)
        self._rws.set_digital(sg.run_signal, False, sg.run_network, sg.run_unit)

    def calibrate_if_needed(self, arm: Arm) -> None:
        """Calibrate the arm's gripper unless it reports calibrated; wait until it does.

        Where the controller has no calibration status signal, the gripper is calibrated
        on every connect, done when the routine has set ``command_input`` back to NONE
        (the routine waits for the calibration before it does).

        Raises:
            ControllerError: still not calibrated after ``calibrate_timeout_s``.
        """
        sg, task = self._config.gripper, self._config.task(arm)
        try:
            status_known = True
            if self.calibrated(arm):
                return
        except RwsRefused as err:
            status_known = False
            log.warning("%s: calibrating the %s gripper on every connect", err, arm)
        self.send(arm, SGCommand.CALIBRATE)
        deadline = time.monotonic() + sg.calibrate_timeout_s

        def done() -> bool:
            if status_known:
                return self.calibrated(arm)
            return self._rws.get_rapid_num(task, sg.module, sg.command_var) == SGCommand.NONE

        while not done():
            if self._stop.is_set():
                return
            if time.monotonic() > deadline:
                raise ControllerError(
                    f"the {arm} SmartGripper did not report calibrated "
                    f"({sg.signal(sg.calibrated_signal, arm)}) within {sg.calibrate_timeout_s:g} s "
                    f"of the CALIBRATE command: check that {self._config.task(arm)} runs the "
                    f"{sg.module} routine and that the gripper is powered"
                )
            time.sleep(_POLL_S)

    def run(self, arm: Arm, state: GripperState) -> str | None:
        """Drive the gripper to ``state`` and wait until its opening says it is there.

        Returns:
            None when done (or STOP came), else one line saying where the gripper stayed.
        """
        cfg, sg = self._config, self._config.gripper
        cmd = self.command_for(state)
        self.send(arm, cmd.command, cmd.target_mm)
        grip_max_mm = 2000.0 * cfg.cable_radius_m + sg.grip_margin_mm
        deadline = time.monotonic() + cfg.gripper_timeout_s
        last, still = float("nan"), 0
        while True:
            if self._stop.is_set():
                return None
            pos = self.opening_mm(arm)
            still = still + 1 if abs(pos - last) < 0.05 else 0
            last = pos
            if cmd.command is SGCommand.GRIP_IN:
                # The fingers stop on the cable: closed to about its diameter, and still.
                if pos <= grip_max_mm and still >= _STILL_READS:
                    return None
            elif abs(pos - cmd.target_mm) <= sg.position_tol_mm:
                return None
            if time.monotonic() > deadline:
                want = (
                    f"at most {grip_max_mm:.1f} mm"
                    if cmd.command is SGCommand.GRIP_IN
                    else f"{cmd.target_mm:.1f} mm"
                )
                return (
                    f"the {arm} gripper's {cmd.command.name} did not finish within "
                    f"{cfg.gripper_timeout_s:g} s: its opening is {pos:.1f} mm, wanted {want} "
                    f"(is it calibrated, and does {cfg.task(arm)} run the {sg.module} routine?)"
                )
            time.sleep(_POLL_S)
