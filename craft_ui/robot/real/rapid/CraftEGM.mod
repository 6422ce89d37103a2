MODULE CraftEGM
    !***********************************************************************************
    ! EGM joint streaming for craft_ui's real YuMi backend (craft_ui/robot/real/backend.py).
    !
    ! Load this module into BOTH motion tasks, T_ROB_L and T_ROB_R, together with
    ! TRobSG.mod (the SmartGripper routine). It picks the task's UdpUc device by the task
    ! name: ROB_L (T_ROB_L, the PC's port 6511) and ROB_R (T_ROB_R, port 6512).
    !
    ! What the PC sends (craft_ui.robot.real.egm): one EgmSensor per EgmRobot packet,
    ! MSGTYPE_CORRECTION, planned.joints = rax_1..rax_6 and planned.externalJoints = eax_a
    ! (the YuMi's 7th axis), degrees. Before any motion it echoes the measured joints, so
    ! the arm holds until the PC moves it. When the PC stops sending (STOP, a crash, a
    ! cable pulled), EGMRunJoint raises ERR_UDPUC_COMM after egm_comm_timeout_s: the arm
    ! stops and this loop sets EGM up again, waiting for the PC.
    !
    ! This module has not been run on a controller. It follows the RobotWare 6
    ! "Application manual - Externally Guided Motion"; check every instruction's
    ! arguments against the manual of your RobotWare version before the first run
    ! (docs/real_yumi.md, first-run checklist).
    !***********************************************************************************

    ! Convergence band of every joint, degrees: EGMRunJoint counts a joint as there when
    ! the commanded and measured positions are this close.
    CONST egm_minmax egm_conv := [-0.5, 0.5];

    ! The controller's EGM cycle in ms (the PC answers every packet: 250 Hz).
    CONST num egm_sample_ms := 4;

    ! Communication timeout in s: no sensor data for this long stops the arm
    ! (ERR_UDPUC_COMM) and restarts the session below.
    CONST num egm_comm_timeout_s := 0.5;

    ! Limits of the guidance: how far (degrees) and how fast (degrees/s) a commanded joint
    ! may deviate from where the arm is; the PC plans within half the joint speed limits.
    CONST num egm_max_pos_dev_deg := 20;
    CONST num egm_max_speed_dev_deg_s := 90;

    ! How long (s) the convergence must hold before EGMRunJoint returns by itself: the PC
    ! holds the arm still between steps for as long as the operator pauses, so this is
    ! long, and the loop simply starts again when it ends.
    CONST num egm_cond_time_s := 3600;

    ! Low-pass filter bandwidth of the correction, Hz (0: none; the PC's trajectory is
    ! already smooth, minimum-jerk time-scaled).
    CONST num egm_lp_filter_hz := 20;

    VAR egmident egm_id;
    VAR string egm_device := "";

    PROC main()
        IF GetTaskName() = "T_ROB_L" THEN
            egm_device := "ROB_L";
        ELSEIF GetTaskName() = "T_ROB_R" THEN
            egm_device := "ROB_R";
        ELSE
            ErrWrite "CraftEGM", "Load CraftEGM.mod into T_ROB_L and T_ROB_R only.";
            Stop;
        ENDIF
        SGSetup;
        WHILE TRUE DO
            EgmSession;
            ! Give a failing setup (no PC yet, wrong address) time before the next try.
            WaitTime 0.2;
        ENDWHILE
    ENDPROC

    ! One EGM session: set up, activate joint guidance, stream until the PC goes silent.
    PROC EgmSession()
        EGMGetId egm_id;
        EGMSetupUC ROB_ID, egm_id, "default", egm_device \Joint \CommTimeout:=egm_comm_timeout_s;
        EGMActJoint egm_id
            \Tool:=tool0 \WObj:=wobj0
            \J1:=egm_conv \J2:=egm_conv \J3:=egm_conv \J4:=egm_conv \J5:=egm_conv
            \J6:=egm_conv \J7:=egm_conv
            \LpFilter:=egm_lp_filter_hz
            \SampleRate:=egm_sample_ms
            \MaxPosDeviation:=egm_max_pos_dev_deg
            \MaxSpeedDeviation:=egm_max_speed_dev_deg_s;
        EGMRunJoint egm_id, EGM_STOP_HOLD
            \J1 \J2 \J3 \J4 \J5 \J6 \J7
            \CondTime:=egm_cond_time_s
            \RampInTime:=0.05
            \PosCorrGain:=1;
        EGMReset egm_id;
    ERROR
        IF ERRNO = ERR_UDPUC_COMM THEN
            ! The PC stopped answering: the arm has stopped and holds. Start over.
            TPWrite "CraftEGM " + egm_device + ": no data from the PC, waiting for it again";
            EGMReset egm_id;
            RETURN;
        ENDIF
        ! Anything else (a configuration error, a limit) is for the operator to read.
        EGMReset egm_id;
        RAISE;
    ENDPROC
ENDMODULE
