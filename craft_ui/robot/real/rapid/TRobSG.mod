MODULE TRobSG
    !***********************************************************************************
    ! The SmartGripper routine, with the interface of ABB's StateMachine add-in: craft_ui's
    ! backend (craft_ui/robot/real/gripper.py) writes command_input and
    ! target_position_input of this module in the arm's task over RWS, then pulses the
    ! digital input RUN_SG_ROUTINE. Every motion task whose command_input is not NONE runs
    ! its command and sets command_input back to NONE. Completion is read by the PC from
    ! the gripper's own signals (hand_ActualPosition_L/R, hand_StatusCalibrated_L/R).
    !
    ! Load it into T_ROB_L and T_ROB_R with CraftEGM.mod, which calls SGSetup once. On a
    ! controller where the StateMachine add-in is installed, its own TRobSG serves the
    ! same variables and signal: do not load this module there (two modules named TRobSG
    ! cannot coexist in a task), and see docs/real_yumi.md on running CraftEGM with it.
    !
    ! It runs in a trap routine, so a command is taken while EGMRunJoint streams; the
    ! Hand_ instructions are started with \NoWait and the trap returns at once.
    !
    ! Not run on a controller: check the Hand_ instructions' arguments against the
    ! "Product manual - YuMi SmartGripper" of your RobotWare version.
    !***********************************************************************************

    ! command_input codes (the add-in's; craft_ui.robot.real.config.SGCommand).
    CONST num SG_NONE := 0;
    CONST num SG_INITIALIZE := 1;
    CONST num SG_CALIBRATE := 2;
    CONST num SG_MOVE_TO := 3;
    CONST num SG_GRIP_IN := 4;
    CONST num SG_GRIP_OUT := 5;
    ! 6..13: blow and vacuum on/off of the suction tools (not used by craft_ui).

    PERS num command_input := 0;
    ! Target opening for MOVE_TO, mm (0..25).
    PERS num target_position_input := 0;
    ! Grip force, N, and the fingers' speed, mm/s.
    PERS num hold_force_input := 10;
    PERS num max_speed_input := 20;

    VAR intnum sg_run_int;

    PROC SGSetup()
        IDelete sg_run_int;
        CONNECT sg_run_int WITH SGRun;
        ! Rising edge of RUN_SG_ROUTINE (a DI without device, access level All).
        ISignalDI RUN_SG_ROUTINE, 1, sg_run_int;
    ENDPROC

    TRAP SGRun
        TEST command_input
        CASE SG_NONE:
            ! Not for this arm.
        CASE SG_INITIALIZE:
            Hand_Initialize \maxSpd:=max_speed_input \holdForce:=hold_force_input \Calibrate;
        CASE SG_CALIBRATE:
            Hand_Initialize \Calibrate;
        CASE SG_MOVE_TO:
            Hand_MoveTo target_position_input \NoWait;
        CASE SG_GRIP_IN:
            Hand_GripInward \holdForce:=hold_force_input \NoWait;
        CASE SG_GRIP_OUT:
            Hand_GripOutward \NoWait;
        DEFAULT:
            TPWrite "TRobSG: command " + NumToStr(command_input, 0) + " not handled here";
        ENDTEST
        command_input := SG_NONE;
    ERROR
        ! A gripper error (not calibrated, no power) must not stop the EGM stream:
        ! report it; the PC sees that the fingers did not move and fails the step.
        ErrWrite \W, "TRobSG", "SmartGripper command " + NumToStr(command_input, 0) + " failed";
        command_input := SG_NONE;
        RETURN;
    ENDTRAP
ENDMODULE
