"""The shipped RAPID modules say what the backend sends: names, codes, devices, ports."""

from __future__ import annotations

import re
from pathlib import Path

import craft_ui.robot.real as real
from craft_ui.robot.real import SGCommand, YuMiConfig

RAPID = Path(real.__file__).parent / "rapid"


def _code(name: str) -> str:
    # RAPID comments run from '!' to the end of the line.
    text = (RAPID / name).read_text(encoding="utf-8")
    return "\n".join(line.split("!", 1)[0] for line in text.splitlines())


def test_trobsg_has_the_variables_signal_and_command_codes_the_backend_writes() -> None:
    code = _code("TRobSG.mod")
    sg = YuMiConfig().gripper
    assert re.search(rf"^\s*MODULE {sg.module}\b", code, re.M)
    for var in (sg.command_var, sg.target_var):
        assert re.search(rf"\bPERS num {var}\b", code), var
    assert re.search(rf"ISignalDI {sg.run_signal}, 1,", code)
    codes = {m[0]: int(m[1]) for m in re.findall(r"CONST num SG_(\w+) := (\d+);", code)}
    for cmd in (SGCommand.NONE, SGCommand.INITIALIZE, SGCommand.CALIBRATE, SGCommand.MOVE_TO,
                SGCommand.GRIP_IN, SGCommand.GRIP_OUT):  # fmt: skip
        assert codes[cmd.name] == int(cmd), cmd
        if cmd is not SGCommand.NONE:
            assert re.search(rf"CASE SG_{cmd.name}:", code), cmd
    assert re.search(rf"{sg.command_var} := SG_NONE;", code)


def test_craftegm_streams_joints_from_the_tasks_udpuc_device_with_a_timeout_and_restarts() -> None:
    code = _code("CraftEGM.mod")
    cfg = YuMiConfig()
    for task, device in zip(cfg.rapid_tasks, ("ROB_L", "ROB_R"), strict=True):
        assert re.search(rf'GetTaskName\(\) = "{task}" THEN\s+egm_device := "{device}";', code)
    assert re.search(r"EGMGetId egm_id;", code)
    assert re.search(
        r"EGMSetupUC ROB_ID, egm_id, \"default\", egm_device \\Joint \\CommTimeout", code
    )
    act = re.search(r"EGMActJoint egm_id(.*?);", code, re.S)
    assert act is not None
    for arg in ("J1", "J2", "J3", "J4", "J5", "J6", "J7", "SampleRate", "MaxPosDeviation", "MaxSpeedDeviation"):  # fmt: skip
        assert f"\\{arg}" in act.group(1), arg
    sample = re.search(r"CONST num egm_sample_ms := (\d+);", code)
    assert sample is not None and int(sample[1]) == round(1000 * cfg.egm_period_s)
    assert re.search(r"EGMRunJoint egm_id, EGM_STOP_HOLD", code)
    assert re.search(r"IF ERRNO = ERR_UDPUC_COMM THEN", code)
    assert re.search(r"WHILE TRUE DO\s+EgmSession;", code)
    assert "SGSetup;" in code
