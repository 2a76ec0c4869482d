(* FB_UwmlAstSmcEso - the ASTSMC-ESO joint controller of the uwml library as a PLCopen-style
   function block (IEC 61131-3 Structured Text, TwinCAT 3 and CODESYS). Call it once per cycle
   of a task whose period equals Params.h (1 ms for the paper's gains). Its behaviour is
   modelled statement for statement in C (crates/uwml_ffi/c/fb_uwml.h) and tested there.

   Enable    rising edge: check the ABI version and the cycle time, then initialise with Params
             (rigid nominal model of the paper leg). FALSE: outputs off, Tau = 0, errors cleared.
   Valid     Tau holds this cycle's torque.         Busy   the controller is running.
   Error     latched until Enable falls; ErrorID = UWML_E_* code (uwml.h / UwmlTypes.st).
   ApplyParams  rising edge: Params is applied bumplessly before this cycle's step (a cycle
             boundary; the observer, integrators and adaptive gains are kept). A rejected set
             keeps the old parameters running and reports ParamsErrorID.
   CycleTime the task's period [s] (TwinCAT: _TaskInfo[GETCURTASKINDEXEX()].CycleTime * 1E-7;
             CODESYS: the task configuration's interval); |CycleTime - h| > CycleTolerance * h
             is an error (UWML_E_CYCLE_TIME), checked at enable and in every cycle. *)
FUNCTION_BLOCK FB_UwmlAstSmcEso
VAR_INPUT
    Enable : BOOL;
    Params : UwmlAstSmcEsoParams;
    ApplyParams : BOOL;
    CycleTime : LREAL := 0.001;       (* [s] *)
    CycleTolerance : LREAL := 0.05;   (* [1], relative to h *)
    q : ARRAY[0..2] OF LREAL;         (* measured joint angles [rad] *)
    dq : ARRAY[0..2] OF LREAL;        (* measured joint rates [rad/s] *)
    qRef : ARRAY[0..2] OF LREAL;      (* reference [rad] *)
    dqRef : ARRAY[0..2] OF LREAL;     (* [rad/s] *)
    ddqRef : ARRAY[0..2] OF LREAL;    (* [rad/s^2] *)
END_VAR
VAR_OUTPUT
    Valid : BOOL;
    Busy : BOOL;
    Error : BOOL;
    ErrorID : UDINT;
    ParamsApplied : BOOL;             (* TRUE in the cycle new parameters took effect *)
    ParamsErrorID : UDINT;            (* code of the last rejected parameter set, 0 = none *)
    Tau : ARRAY[0..2] OF LREAL;       (* joint torque command [N.m], 0 unless Valid *)
    Diag : UwmlDiagnostics;
END_VAR
VAR
    enablePrev : BOOL;
    applyPrev : BOOL;
    active : BOOL;
    rising : BOOL;
    applyRising : BOOL;
    h : LREAL;
    rc : DINT;
    ctrl : UwmlAstSmcEso;             (* the controller state (12 KiB), owned by this instance *)
END_VAR

rising := Enable AND NOT enablePrev;
applyRising := ApplyParams AND NOT applyPrev;
enablePrev := Enable;
applyPrev := ApplyParams;
ParamsApplied := FALSE;

IF NOT Enable THEN
    active := FALSE;
    Valid := FALSE;
    Busy := FALSE;
    Error := FALSE;
    ErrorID := 0;
    ParamsErrorID := 0;
    Tau[0] := 0.0;
    Tau[1] := 0.0;
    Tau[2] := 0.0;
    RETURN;
END_IF

IF rising THEN
    Error := FALSE;
    ErrorID := 0;
    ParamsErrorID := 0;
    active := FALSE;
    IF SHR(uwml_abi_version(), 16) <> UWML_ABI_VERSION_MAJOR THEN
        Error := TRUE;
        ErrorID := DINT_TO_UDINT(UWML_E_ABI_VERSION);
    ELSIF ABS(CycleTime - Params.h) > CycleTolerance * Params.h THEN
        Error := TRUE;
        ErrorID := DINT_TO_UDINT(UWML_E_CYCLE_TIME);
    ELSE
        rc := uwml_astsmc_eso_init(ADR(ctrl), ADR(Params));
        IF rc <> UWML_OK THEN
            Error := TRUE;
            ErrorID := DINT_TO_UDINT(rc);
        ELSE
            active := TRUE;
            h := Params.h;
        END_IF
    END_IF
ELSIF active AND applyRising THEN
    (* cycle boundary: the new parameters act from this cycle's step on *)
    rc := uwml_astsmc_eso_set_params(ADR(ctrl), ADR(Params));
    IF rc = UWML_OK THEN
        ParamsApplied := TRUE;
        ParamsErrorID := 0;
        h := Params.h;
    ELSE
        ParamsErrorID := DINT_TO_UDINT(rc);
    END_IF
END_IF

IF active AND ABS(CycleTime - h) > CycleTolerance * h THEN
    active := FALSE;
    Error := TRUE;
    ErrorID := DINT_TO_UDINT(UWML_E_CYCLE_TIME);
END_IF

IF active THEN
    rc := uwml_astsmc_eso_step(ADR(ctrl), ADR(q[0]), ADR(dq[0]), ADR(qRef[0]), ADR(dqRef[0]),
                               ADR(ddqRef[0]), ADR(Tau[0]));
    uwml_astsmc_eso_diagnostics(ADR(ctrl), ADR(Diag));
    IF rc <> UWML_OK THEN
        active := FALSE;
        Error := TRUE;
        ErrorID := DINT_TO_UDINT(rc);
    END_IF
END_IF

Busy := active;
Valid := active;
IF NOT active THEN
    Tau[0] := 0.0;
    Tau[1] := 0.0;
    Tau[2] := 0.0;
END_IF
END_FUNCTION_BLOCK
