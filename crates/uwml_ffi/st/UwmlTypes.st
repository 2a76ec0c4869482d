(* uwml - the C ABI's types and codes in IEC 61131-3 Structured Text (TwinCAT 3 / CODESYS).
   Mirrors crates/uwml_ffi/include/uwml.h, ABI version 1.0: the same fields in the same order.
   The C structs have no implicit padding (explicit _reserved tails), so these STRUCTs have the
   same layout under 8-byte packing (TwinCAT 3 x64, CODESYS 64-bit targets). *)

TYPE UwmlAstSmcEsoParams :
STRUCT
    h : LREAL;                       (* control period [s], (0, 1] *)
    omega0 : LREAL;                  (* ESO bandwidth [rad/s], eq. (9) *)
    lambda1 : ARRAY[0..2] OF LREAL;  (* sliding-surface slope [1/s], eq. (15) *)
    k10 : ARRAY[0..2] OF LREAL;      (* linear gain [1/s], eq. (21) *)
    k20 : ARRAY[0..2] OF LREAL;      (* integral linear gain [1/s^2], eq. (21) *)
    alpha0 : ARRAY[0..2] OF LREAL;   (* super-twisting gain, eq. (21) *)
    beta0 : ARRAY[0..2] OF LREAL;    (* integral switching gain [rad/s^3], eq. (21) *)
    t_lp : ARRAY[0..2] OF LREAL;     (* low-pass time constant [s], eq. (31) *)
    a : ARRAY[0..2] OF LREAL;        (* a of eq. (35) [1] *)
    l0 : ARRAY[0..2] OF LREAL;       (* initial adaptive value [1], eq. (32) *)
    rho0 : ARRAY[0..2] OF LREAL;     (* first-layer adaptation rate [1/s], eq. (33) *)
    gamma : ARRAY[0..2] OF LREAL;    (* second-layer adaptation gain, eq. (34) *)
    delta0 : ARRAY[0..2] OF LREAL;   (* dead zone [1], eq. (36) *)
    epsilon : ARRAY[0..2] OF LREAL;  (* floor of L [1], eq. (35) *)
    tau_max : ARRAY[0..2] OF LREAL;  (* torque limit [N.m]; +INF = no limit *)
    observer_init : USINT;           (* UWML_OBSERVER_INIT_MEASURED or _ZERO *)
    delay_periods : USINT;           (* 0 or 1 *)
    _reserved : ARRAY[0..5] OF BYTE;
END_STRUCT
END_TYPE

(* The controller state: opaque fixed-size storage, declared as a variable of the block. *)
TYPE UwmlAstSmcEso :
STRUCT
    _opaque : ARRAY[0..1535] OF ULINT;  (* UWML_ASTSMC_ESO_WORDS = 1536 *)
END_STRUCT
END_TYPE

TYPE UwmlDiagnostics :
STRUCT
    tau : ARRAY[0..2] OF LREAL;            (* torque after the limit [N.m] *)
    tau_unlimited : ARRAY[0..2] OF LREAL;  (* torque before the limit [N.m] *)
    s : ARRAY[0..2] OF LREAL;              (* sliding variable [rad/s], eq. (15) *)
    x_hat : ARRAY[0..2, 0..2] OF LREAL;    (* observer state rows x1 [rad], x2 [rad/s], x3 [rad/s^2] *)
    l_gain : ARRAY[0..2] OF LREAL;         (* adaptive function L [1], eq. (32) *)
    pressure_mpa : LREAL;                  (* operating point of the underwater terms [MPa] *)
    temperature_c : LREAL;                 (* oil temperature [degC] *)
    steps : ULINT;                         (* steps since init *)
    last_code : DINT;                      (* return code of the last step *)
    underwater_terms : UDINT;              (* UWML_TERM_* bits *)
    saturated : ARRAY[0..2] OF USINT;      (* 1 = the limit clipped this joint *)
    input_fault : USINT;                   (* 1 = non-finite input refused *)
    _reserved : ARRAY[0..3] OF BYTE;
END_STRUCT
END_TYPE

(* Return codes (ErrorID) and constants of uwml.h. *)
VAR_GLOBAL CONSTANT
    UWML_ABI_VERSION_MAJOR : UDINT := 1;
    UWML_OBSERVER_INIT_MEASURED : USINT := 0;
    UWML_OBSERVER_INIT_ZERO : USINT := 1;
    UWML_TERMS_ALL : UDINT := 31;
    UWML_OK : DINT := 0;
    UWML_E_NULL : DINT := 1;
    UWML_E_NOT_INITIALISED : DINT := 2;
    UWML_E_INPUT_NOT_FINITE : DINT := 3;
    UWML_E_OUTPUT_NOT_FINITE : DINT := 4;
    UWML_E_OBSERVER_INIT : DINT := 5;
    UWML_E_TERMS : DINT := 6;
    UWML_E_PRESSURE : DINT := 7;
    UWML_E_TEMPERATURE : DINT := 8;
    UWML_E_CYCLE_TIME : DINT := 9;
    UWML_E_INTERNAL : DINT := 10;
    UWML_E_ABI_VERSION : DINT := 11;   (* block only: the library's ABI major differs *)
    (* 100..120: UWML_E_PARAM_<field> of uwml.h, the first invalid parameter field *)
END_VAR
