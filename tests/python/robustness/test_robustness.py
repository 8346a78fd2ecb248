"""Robustness of the packaged FMUs from Python: the C ABI through ctypes (call
sequences generated from the state table of src/fmi2/states.rs, bad pointers, bad numbers for
every Real parameter and input named in the packaged modelDescription.xml, damaged FMU states,
a freed component), and fmpy's FMU2Slave as an ordinary master (a run with an FMU-state round
trip, and refused NaN)."""

from __future__ import annotations

import ctypes as C
import math
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fmi2ctypes import (
    DISCARD, DO_STEP_STATUS, ERROR, LAST_SUCCESSFUL_TIME, LOGGER, OK, PENDING_STATUS, TERMINATED,
    WARNING, Callbacks, Instance, parse_state_table,
)

TABLE, STATES = parse_state_table()
BACKLASH = "LeadScrewBacklash"
# value references (the same in every model: crates/models/models.toml)
R_M, THETA_IN, OMEGA_IN, F_LOAD, THETA, MODE, IN_CONTACT = 1, 20, 21, 22, 30, 40, 66


def guid_of(models, identifier):
    return next(g for (i, g, _) in models if i == identifier)


def vrs(*v):
    return (C.c_uint * len(v))(*v)


def reals(*x):
    return (C.c_double * len(x))(*x)


def drive(lib, guid, state):
    """A new instance driven into `state` by legal calls (None: not reachable)."""
    i = Instance(lib, guid)
    if state == "error":
        assert i.set_real(R_M, math.nan) == ERROR
    elif state in ("initializationMode", "stepComplete", "terminated"):
        assert lib.fmi2SetupExperiment(i.c, 0, 0.0, 0.0, 0, 0.0) == OK
        assert lib.fmi2EnterInitializationMode(i.c) == OK
        if state != "initializationMode":
            assert lib.fmi2ExitInitializationMode(i.c) == OK
        if state == "terminated":
            assert lib.fmi2Terminate(i.c) == OK
    elif state != "instantiated":
        i.free()
        return None
    i.log.clear()
    return i


def call(lib, i, name, snapshot):
    """`name` on instance i with harmless valid arguments; the status (None: void)."""
    c = i.c
    r = (C.c_double * 4)()
    n = (C.c_int * 4)()
    s = (C.c_char_p * 4)()
    st = C.c_void_p()
    size = C.c_size_t()
    buf = C.create_string_buffer(1 << 16)
    f = {
        "fmi2SetDebugLogging": lambda: lib.fmi2SetDebugLogging(c, 1, 0, None),
        "fmi2FreeInstance": lambda: lib.fmi2FreeInstance(c),
        "fmi2SetupExperiment": lambda: lib.fmi2SetupExperiment(c, 1, 1e-6, 0.0, 1, 10.0),
        "fmi2EnterInitializationMode": lambda: lib.fmi2EnterInitializationMode(c),
        "fmi2ExitInitializationMode": lambda: lib.fmi2ExitInitializationMode(c),
        "fmi2Terminate": lambda: lib.fmi2Terminate(c),
        "fmi2Reset": lambda: lib.fmi2Reset(c),
        "fmi2GetReal": lambda: lib.fmi2GetReal(c, vrs(THETA, R_M), 2, r),
        "fmi2GetInteger": lambda: lib.fmi2GetInteger(c, vrs(MODE), 1, n),
        "fmi2GetBoolean": lambda: lib.fmi2GetBoolean(c, vrs(IN_CONTACT), 1, n),
        "fmi2GetString": lambda: lib.fmi2GetString(c, None, 0, s),
        "fmi2SetReal": lambda: lib.fmi2SetReal(c, vrs(THETA_IN), 1, reals(0.25)),
        "fmi2SetInteger": lambda: lib.fmi2SetInteger(c, None, 0, None),
        "fmi2SetBoolean": lambda: lib.fmi2SetBoolean(c, None, 0, None),
        "fmi2SetString": lambda: lib.fmi2SetString(c, None, 0, None),
        "fmi2GetFMUstate": lambda: lib.fmi2GetFMUstate(c, C.byref(st)),
        "fmi2SetFMUstate": lambda: lib.fmi2SetFMUstate(c, snapshot),
        "fmi2FreeFMUstate": lambda: lib.fmi2FreeFMUstate(c, C.byref(C.c_void_p(snapshot.value))),
        "fmi2SerializedFMUstateSize": lambda: lib.fmi2SerializedFMUstateSize(c, snapshot, C.byref(size)),
        "fmi2SerializeFMUstate": lambda: lib.fmi2SerializeFMUstate(c, snapshot, buf, len(buf)),
        "fmi2DeSerializeFMUstate": lambda: lib.fmi2DeSerializeFMUstate(c, buf, 0, C.byref(st)),
        "fmi2GetDirectionalDerivative": lambda: lib.fmi2GetDirectionalDerivative(
            c, vrs(THETA), 1, vrs(THETA_IN), 1, reals(1.0), r),
        "fmi2SetRealInputDerivatives": lambda: lib.fmi2SetRealInputDerivatives(
            c, vrs(THETA_IN), 1, (C.c_int * 1)(1), reals(0.0)),
        "fmi2GetRealOutputDerivatives": lambda: lib.fmi2GetRealOutputDerivatives(
            c, vrs(THETA), 1, (C.c_int * 1)(1), r),
        "fmi2DoStep": lambda: lib.fmi2DoStep(c, 0.0, 1e-3, 0),
        "fmi2CancelStep": lambda: lib.fmi2CancelStep(c),
        "fmi2GetStatus": lambda: lib.fmi2GetStatus(c, DO_STEP_STATUS, n),
        "fmi2GetRealStatus": lambda: lib.fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, r),
        "fmi2GetIntegerStatus": lambda: lib.fmi2GetIntegerStatus(c, DO_STEP_STATUS, n),
        "fmi2GetBooleanStatus": lambda: lib.fmi2GetBooleanStatus(c, TERMINATED, n),
        "fmi2GetStringStatus": lambda: lib.fmi2GetStringStatus(c, PENDING_STATUS, s),
    }[name]
    result = f()
    if name == "fmi2FreeInstance":
        i.c = None
    return result


MATRIX = ["instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error"]
NO_INSTANCE = {"fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate"}


def test_state_table_parsed():
    assert STATES[:9] == ["instantiated", "initializationMode", "stepComplete", "stepInProgress",
                          "stepFailed", "stepCanceled", "terminated", "error", "fatal"]
    assert TABLE["fmi2DoStep"] == {"stepComplete"}
    assert TABLE["fmi2CancelStep"] == {"stepInProgress"}


@pytest.mark.parametrize("state", MATRIX)
def test_call_matrix(lib, models, state):
    """The state machine: every function in `state`: forbidden ones return fmi2Error and log
    "<fn>: Illegal call sequence (state <state>)"; allowed ones never log that. After any error,
    fmi2Reset brings the instance back (it initializes and steps)."""
    guid = guid_of(models, BACKLASH)
    probe = drive(lib, guid, state)
    if probe is None:
        assert state == "stepFailed"  # unreachable: see test_step_failed_is_unreachable
        return
    probe.free()
    for name, allowed in TABLE.items():
        if name in NO_INSTANCE:
            continue
        i = drive(lib, guid, state)
        snap = i.snapshot()
        i.log.clear()
        st = call(lib, i, name, snap)
        illegal = [m for (_, _, m, _) in i.log if "Illegal call sequence" in m]
        if state in allowed:
            assert not illegal, (name, state, i.log)
            if name == "fmi2FreeInstance":
                continue
            assert st in (OK, WARNING, DISCARD, ERROR), (name, st)
            if st == ERROR:
                assert i.has_error(name), (name, i.log)
        else:
            assert st == ERROR, (name, state)
            assert illegal == [f"{name}: Illegal call sequence (state {state})"], i.log
        if i.c:
            assert lib.fmi2Reset(i.c) == OK
            i.init([(OMEGA_IN, 2.0)])
            assert lib.fmi2DoStep(i.c, 0.0, 1e-3, 0) == OK, i.errors()
            i.free()


def test_step_failed_is_unreachable(lib, models):
    """stepFailed needs fmi2DoStep to return fmi2Discard, which it never does: every failing
    step is fmi2Error (bad sizes, wrong time, past stopTime, numerics giving up)."""
    guid = guid_of(models, BACKLASH)
    for t, h in [(0.0, 0.0), (0.0, -1.0), (0.0, math.nan), (0.0, math.inf), (1.0, 1e-3),
                 (0.0, 10.0)]:
        i = Instance(lib, guid)
        assert lib.fmi2SetupExperiment(i.c, 0, 0.0, 0.0, 1, 1.0) == OK
        assert lib.fmi2EnterInitializationMode(i.c) == OK
        assert lib.fmi2ExitInitializationMode(i.c) == OK
        assert lib.fmi2DoStep(i.c, t, h, 0) == ERROR, (t, h)
        assert i.has_error("fmi2DoStep"), i.log
        i.free()
    i = Instance(lib, guid_of(models, "LeadScrewBasic"))
    i.init([(5, 1e30), (OMEGA_IN, 2.0)])  # k = 1e30: the step size falls below round-off
    assert lib.fmi2DoStep(i.c, 0.0, 1e-3, 0) == ERROR
    assert i.has_error("round-off"), i.log
    i.free()


def test_null_component(lib):
    """Bad arguments: NULL for the component of every function: fmi2Error, no crash."""
    for name in TABLE:
        if name in NO_INSTANCE:
            continue
        fake = type("I", (), {"c": None})()
        st = call(lib, fake, name, C.c_void_p())
        if name != "fmi2FreeInstance":
            assert st == ERROR, name


def test_null_arrays_with_counts(lib, models):
    """Bad arguments: NULL vr[] or value[] with nvr > 0: fmi2Error naming the argument."""
    guid = guid_of(models, BACKLASH)
    for name, args in [
        ("fmi2GetReal", lambda c: (c, None, 1, reals(0.0))),
        ("fmi2GetReal", lambda c: (c, vrs(THETA), 1, None)),
        ("fmi2SetReal", lambda c: (c, None, 2, reals(0.0, 1.0))),
        ("fmi2SetReal", lambda c: (c, vrs(THETA_IN), 1, None)),
        ("fmi2GetInteger", lambda c: (c, vrs(MODE), 1, None)),
        ("fmi2GetBoolean", lambda c: (c, None, 1, (C.c_int * 1)())),
    ]:
        i = drive(lib, guid, "stepComplete")
        assert getattr(lib, name)(*args(i.c)) == ERROR
        assert i.has_error(name) and (i.has_error("vr[]") or i.has_error("value[]")), i.log
        assert lib.fmi2Reset(i.c) == OK
        i.free()


def test_unknown_and_wrong_type_vrs(lib, models):
    """Bad arguments: unknown value references and wrong types, for every model."""
    for ident, guid, md in models:
        i = Instance(lib, guid)
        assert lib.fmi2EnterInitializationMode(i.c) == OK
        out = (C.c_double * 1)()
        for vr in (9999, 2**32 - 1):
            assert lib.fmi2GetReal(i.c, vrs(vr), 1, out) == ERROR
            assert i.has_error(f"unknown value reference {vr}"), i.log
        ints = [v for v in md.modelVariables if v.type in ("Integer", "Enumeration")]
        assert lib.fmi2GetReal(i.c, vrs(ints[0].valueReference), 1, out) == ERROR
        assert i.has_error("not an fmi2Real"), i.log
        i.free()


def test_names_uris_and_null_logger(lib, models):
    """Bad arguments: odd resource URIs and NULL are accepted (no resources are needed); '%' in the
    instance name reaches the logger verbatim and every message is escaped; a NULL logger works."""
    guid = guid_of(models, BACKLASH)
    for uri in [None, b"file:/", b"file:///", b"file:///a%20b/c%25d", b"file:///no/slash", b""]:
        i = Instance(lib, guid, name=b"%s%n%%", logging_on=True, resources=uri)
        i.init([(OMEGA_IN, 2.0)])
        assert lib.fmi2DoStep(i.c, 0.0, 1e-3, 0) == OK
        assert lib.fmi2SetDebugLogging(i.c, 1, 1, (C.c_char_p * 1)(b"%s")) == ERROR
        assert i.log and all(name == "%s%n%%" for (_, _, _, name) in i.log)
        assert all("%" not in m.replace("%%", "") for (_, _, m, _) in i.log), i.log
        i.free()
    q = Instance(lib, guid, with_logger=False)
    assert q.set_real(R_M, math.nan) == ERROR
    assert lib.fmi2Reset(q.c) == OK
    q.init([(OMEGA_IN, 2.0)])
    assert lib.fmi2DoStep(q.c, 0.0, 1e-3, 0) == OK
    q.free()
    callbacks = Callbacks(LOGGER(), None, None, None, None)
    for name in (None, b""):  # NULL and empty names are refused
        assert not lib.fmi2Instantiate(name, 1, guid.encode(), None, C.byref(callbacks), 0, 0)


def test_non_finite_values_for_every_real_parameter_and_input(lib, models):
    """Bad numbers: NaN/±Inf for every Real parameter and input of every model (as the packaged
    modelDescription.xml lists them): fmi2Error with a log naming the variable."""
    count = 0
    for ident, guid, md in models:
        for v in md.modelVariables:
            if v.type != "Real" or v.causality not in ("parameter", "input"):
                continue
            for x in (math.nan, math.inf, -math.inf):
                i = Instance(lib, guid)
                assert i.set_real(v.valueReference, x) == ERROR, (ident, v.name, x)
                assert i.has_error(f"variable {v.name} = "), (ident, v.name, i.log)
                i.free()
                count += 1
    assert count > 300


def test_tolerances_and_steps(lib, models):
    """Bad numbers: tolerance 0/negative refused; 1e-20 and 1 clamped with a warning saying so;
    step sizes 0/negative, a wrong communication point and steps past stopTime refused."""
    guid = guid_of(models, BACKLASH)
    for tol, want, why in [(0.0, ERROR, "must be finite and > 0"),
                           (-1.0, ERROR, "must be finite and > 0"),
                           (1e-20, WARNING, "using 1e-13"), (1.0, WARNING, "using 1e-3")]:
        i = Instance(lib, guid, logging_on=True)
        assert lib.fmi2SetupExperiment(i.c, 1, tol, 0.0, 0, 0.0) == want
        assert any(why in m for (_, _, m, _) in i.log), i.log
        i.free()
    for t, h, why in [(0.0, 0.0, "step size"), (0.0, -1e-3, "step size"),
                      (0.5, 1e-3, "does not match"), (0.0, 2.0, "past stopTime")]:
        i = Instance(lib, guid)
        assert lib.fmi2SetupExperiment(i.c, 0, 0.0, 0.0, 1, 1.0) == OK
        assert lib.fmi2EnterInitializationMode(i.c) == OK
        assert lib.fmi2ExitInitializationMode(i.c) == OK
        assert lib.fmi2DoStep(i.c, t, h, 0) == ERROR
        assert i.has_error(why), i.log
        i.free()


def test_damaged_states_are_rejected(lib, models):
    """The serialized state: header layout (format 7); every truncation; a bit flip at every byte; another model's
    state; another version (checksum fixed): all fmi2Error."""
    blobs = {}
    for ident, guid, _ in models:
        i = Instance(lib, guid)
        i.init([(OMEGA_IN, 2.0)])
        for k in range(10):
            assert lib.fmi2DoStep(i.c, k * 1e-3, 1e-3, 0) == OK
        data = i.serialize(i.snapshot())
        blobs[ident] = data
        assert data[:8] == b"LSFMUST\0" and struct.unpack("<I", data[8:12]) == (7,)
        (n,) = struct.unpack("<H", data[12:14])
        assert data[14:14 + n] == ident.encode()
        assert i.deserialize(data) == OK
        for length in range(len(data)):
            assert i.deserialize(data[:length]) == ERROR, (ident, length)
        for pos in range(len(data)):
            b = bytearray(data)
            b[pos] ^= 1 << (pos % 8)
            assert i.deserialize(bytes(b)) == ERROR, (ident, pos)
        b = bytearray(data)
        b[8:12] = struct.pack("<I", 2)
        h = 0xCBF29CE484222325
        for x in b[:-8]:
            h = ((h ^ x) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
        b[-8:] = struct.pack("<Q", h)
        i.log.clear()
        assert i.deserialize(bytes(b)) == ERROR
        assert i.has_error("format version 2"), i.log
        i.free()
    idents = list(blobs)
    for a, b in zip(idents, idents[1:] + idents[:1]):
        i = Instance(lib, guid_of(models, a))
        assert i.deserialize(blobs[b]) == ERROR
        assert i.has_error("the state is of model"), i.log
        i.free()


def test_freed_component_is_refused(lib_path, models):
    """The double-free bug (fixed in src/fmi2/component.rs): fmi2Reset after fmi2FreeInstance
    returned fmi2OK and a second fmi2FreeInstance aborted the process. In a subprocess."""
    guid = guid_of(models, BACKLASH)
    code = textwrap.dedent(f"""
        import ctypes as C, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from fmi2ctypes import load, Instance, ERROR
        lib = load({str(lib_path)!r})
        i = Instance(lib, {guid!r})
        c = i.c
        lib.fmi2FreeInstance(c)
        assert lib.fmi2Reset(c) == ERROR
        lib.fmi2FreeInstance(c)
        print("FREED-OK")
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "FREED-OK" in p.stdout, (p.returncode, p.stdout, p.stderr)


def test_fmpy_master_runs_and_refuses_nan(models, tmp_path):
    """fmpy's FMU2Slave as a master: every model instantiates, steps, takes, serializes and
    restores an FMU state; NaN for an input is refused (fmpy raises on fmi2Error)."""
    import zipfile

    from fmpy.fmi2 import FMU2Slave

    from fmi2ctypes import FMU_DIR

    for ident, guid, md in models:
        d = tmp_path / ident
        with zipfile.ZipFile(FMU_DIR / f"{ident}.fmu") as z:
            z.extractall(d)
        fmu = FMU2Slave(guid=guid, unzipDirectory=str(d), modelIdentifier=ident,
                        instanceName="fmpy")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([OMEGA_IN], [2.0])
        fmu.exitInitializationMode()
        for k in range(5):
            fmu.doStep(k * 1e-3, 1e-3)
        state = fmu.getFMUstate()
        data = fmu.serializeFMUstate(state)
        theta = fmu.getReal([THETA])[0]
        fmu.doStep(5e-3, 1e-3)
        restored = fmu.deSerializeFMUstate(data)
        fmu.setFMUstate(restored)
        assert fmu.getReal([THETA])[0] == theta
        with pytest.raises(Exception):
            fmu.setReal([F_LOAD], [math.nan])
        fmu.reset()
        fmu.freeFMUstate(state)
        fmu.freeFMUstate(restored)
        fmu.freeInstance()
