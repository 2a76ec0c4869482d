(* uwml - the TwinCAT 3 side. TwinCAT PLC code cannot call a C function directly: the C ABI is
   wrapped by a TwinCAT C++ module (a TcCOM object built with the TwinCAT C++ wizard, linking
   libuwml_ffi.a built for the TwinCAT kernel target; docs/plc.md), which implements the
   interface I_UwmlAstSmcEso below and is instantiated in the TwinCAT project. The PLC gets the
   interface pointer once (FW_ObjMgr_GetObjectInstance with the object id of the instance) and
   the functions below forward to it, so FB_UwmlAstSmcEso is the same source on TwinCAT and on
   CODESYS. The C++ methods are one-line calls of the uwml_astsmc_eso_* functions. *)

(* The interface and its methods, in the textual form of a TwinCAT 3 export (methods follow
   the interface's END_INTERFACE, as TwinCAT stores them as children of the interface object). *)
INTERFACE I_UwmlAstSmcEso
END_INTERFACE

METHOD AbiVersion : UDINT
END_METHOD
METHOD Init : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    p : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_METHOD
METHOD Step : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    q : POINTER TO LREAL;
    dq : POINTER TO LREAL;
    q_ref : POINTER TO LREAL;
    dq_ref : POINTER TO LREAL;
    ddq_ref : POINTER TO LREAL;
    tau : POINTER TO LREAL;
END_VAR
END_METHOD
METHOD SetParams : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    p : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_METHOD
METHOD ParamsTable3 : DINT
VAR_INPUT
    out : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_METHOD

METHOD ParamsTable6 : DINT
VAR_INPUT
    out : POINTER TO UwmlAstSmcEsoParams;
END_VAR
END_METHOD

METHOD Reset : BOOL
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
END_VAR
END_METHOD

METHOD SetUnderwater : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    terms : UDINT;
    pressure_mpa : LREAL;
    temperature_c : LREAL;
END_VAR
END_METHOD

METHOD Diagnostics : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    out : POINTER TO UwmlDiagnostics;
END_VAR
END_METHOD

VAR_GLOBAL
    (* Set at start-up from the TcCOM instance; 0 = module missing (every call returns
       UWML_E_NULL, and FB_UwmlAstSmcEso reports it as its ErrorID). *)
    ipUwml : I_UwmlAstSmcEso;
END_VAR

FUNCTION uwml_abi_version : UDINT
IF ipUwml <> 0 THEN
    uwml_abi_version := ipUwml.AbiVersion();
ELSE
    uwml_abi_version := 0;
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_init : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    p : POINTER TO UwmlAstSmcEsoParams;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_init := ipUwml.Init(c, p);
ELSE
    uwml_astsmc_eso_init := UWML_E_NULL;
END_IF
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
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_step := ipUwml.Step(c, q, dq, q_ref, dq_ref, ddq_ref, tau);
ELSE
    uwml_astsmc_eso_step := UWML_E_NULL;
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_set_params : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    p : POINTER TO UwmlAstSmcEsoParams;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_set_params := ipUwml.SetParams(c, p);
ELSE
    uwml_astsmc_eso_set_params := UWML_E_NULL;
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_diagnostics : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    out : POINTER TO UwmlDiagnostics;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_diagnostics := ipUwml.Diagnostics(c, out);
ELSE
    uwml_astsmc_eso_diagnostics := UWML_E_NULL;
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_params_table3 : DINT
VAR_INPUT
    out : POINTER TO UwmlAstSmcEsoParams;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_params_table3 := ipUwml.ParamsTable3(out);
ELSE
    uwml_astsmc_eso_params_table3 := UWML_E_NULL;
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_params_table6 : DINT
VAR_INPUT
    out : POINTER TO UwmlAstSmcEsoParams;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_params_table6 := ipUwml.ParamsTable6(out);
ELSE
    uwml_astsmc_eso_params_table6 := UWML_E_NULL;
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_reset : BOOL
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_reset := ipUwml.Reset(c);
END_IF
END_FUNCTION

FUNCTION uwml_astsmc_eso_set_underwater : DINT
VAR_INPUT
    c : POINTER TO UwmlAstSmcEso;
    terms : UDINT;
    pressure_mpa : LREAL;
    temperature_c : LREAL;
END_VAR
IF ipUwml <> 0 THEN
    uwml_astsmc_eso_set_underwater := ipUwml.SetUnderwater(c, terms, pressure_mpa, temperature_c);
ELSE
    uwml_astsmc_eso_set_underwater := UWML_E_NULL;
END_IF
END_FUNCTION
