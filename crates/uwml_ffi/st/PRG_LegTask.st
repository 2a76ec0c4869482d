(* PRG_LegTask - the 1 kHz task program wiring FB_UwmlAstSmcEso to the CANopen drives
   (docs/plc.md, docs/canopen.md): the fieldbus master copies the drives' TPDOs (position,
   velocity) into the inputs before the task runs and sends the RPDOs (target torque) after it,
   once per SYNC. Positions arrive in encoder counts, torques leave in per mille of the rated
   torque (docs/canopen.md, "Scaling"). The reference comes from the gait generator of the application. *)
PROGRAM PRG_LegTask
VAR
    fbCtrl : FB_UwmlAstSmcEso;
    bInit : BOOL := TRUE;
    bEnable : BOOL;                          (* from the state machine of the application *)
    aPosCounts : ARRAY[0..2] OF DINT;        (* 0x6064 position actual value, from TPDO1 *)
    aVelCounts : ARRAY[0..2] OF DINT;        (* 0x606C velocity actual value, from TPDO1 *)
    aTorqueCmd : ARRAY[0..2] OF INT;         (* 0x6071 target torque [per mille of rated], RPDO1 *)
    (* 4096 counts per motor revolution x gear 160 / (2 pi): the example configuration of
       docs/canopen.md; take the real figures (and the direction) from the drive configuration. *)
    aCountsPerRad : ARRAY[0..2] OF LREAL := [104303.78, 104303.78, 104303.78];
    (* Rated torque at the joint [N.m] that 1000 per mille of 0x6071 means (CiA 402): a
       PLACEHOLDER, set it from the drive configuration. *)
    aRatedTorque : ARRAY[0..2] OF LREAL := [100.0, 100.0, 100.0];
    aQRef : ARRAY[0..2] OF LREAL;
    aDqRef : ARRAY[0..2] OF LREAL;
    aDdqRef : ARRAY[0..2] OF LREAL;
    i : INT;
    rc : DINT;
END_VAR

IF bInit THEN
    rc := uwml_astsmc_eso_params_table6(ADR(fbCtrl.Params));
    fbCtrl.CycleTime := 0.001;
    bInit := FALSE;
END_IF

FOR i := 0 TO 2 DO
    fbCtrl.q[i] := DINT_TO_LREAL(aPosCounts[i]) / aCountsPerRad[i];
    fbCtrl.dq[i] := DINT_TO_LREAL(aVelCounts[i]) / aCountsPerRad[i];
    fbCtrl.qRef[i] := aQRef[i];
    fbCtrl.dqRef[i] := aDqRef[i];
    fbCtrl.ddqRef[i] := aDdqRef[i];
END_FOR

fbCtrl(Enable := bEnable);

FOR i := 0 TO 2 DO
    aTorqueCmd[i] := LREAL_TO_INT(LIMIT(-1000.0, 1000.0 * fbCtrl.Tau[i] / aRatedTorque[i], 1000.0));
END_FOR
END_PROGRAM
