(* uwml - external declarations for CODESYS V3 (C integration).
   Each FUNCTION below is declared in a CODESYS library with the object property
   "External implementation" set (Properties > Build), so the runtime binds it at download to the
   C symbol of the same name from libuwml_ffi (linked into the runtime as a component, or loaded
   as a shared object by CODESYS Control for Linux SL; docs/plc.md). No body: the
   implementation is the C function. Pointers are passed with ADR(); arrays as POINTER TO LREAL
   to their first element, as uwml.h's `const double *`. *)

FUNCTION uwml_abi_version : UDINT
END_FUNCTION

FUNCTION uwml_astsmc_eso_params_table3 : DINT
VAR_INPUT
    out : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_params_table6 : DINT
VAR_INPUT
    out : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_init : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    p : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_step : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    q : POINTER TO LREAL;
    dq : POINTER TO LREAL;
    q_ref : POINTER TO LREAL;
    dq_ref : POINTER TO LREAL;
    ddq_ref : POINTER TO LREAL;
    tau : POINTER TO LREAL;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_reset : BOOL   (* void in C; the return value is meaningless *)
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_set_params : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    p : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_set_underwater : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    terms : UDINT;
    pressure_mpa : LREAL;
    temperature_c : LREAL;
END_VAR
END_FUNCTION

FUNCTION uwml_astsmc_eso_diagnostics : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    out : POINTER TO UwmlDiagnostics;
END_VAR
END_FUNCTION
