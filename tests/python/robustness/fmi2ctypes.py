"""The FMI 2.0 C ABI of the packaged shared library through ctypes, for the robustness tests:
every one of the 34 functions with its exact signature, a logger that records what the FMU
logs (per instance), and the state table parsed from src/fmi2/states.rs (the table the FMU
itself checks), so that the call-sequence tests are generated from it.

The logger is declared with the five fixed arguments of fmi2CallbackLogger: the FMU never passes
variadic arguments (every '%' of its messages is doubled), and reading the fixed ones through a
non-variadic declaration is fine on x86_64 System V (and AArch64)."""

from __future__ import annotations

import ctypes as C
import re
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
FMU_DIR = ROOT / "target" / "fmu"

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
CO_SIMULATION = 1
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = 0, 1, 2, 3

Comp = C.c_void_p
VrArr = C.POINTER(C.c_uint)
LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)


class Callbacks(C.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", C.c_void_p),
        ("freeMemory", C.c_void_p),
        ("stepFinished", C.c_void_p),
        ("componentEnvironment", C.c_void_p),
    ]


SIGNATURES = {
    "fmi2GetTypesPlatform": (C.c_char_p, []),
    "fmi2GetVersion": (C.c_char_p, []),
    "fmi2SetDebugLogging": (C.c_int, [Comp, C.c_int, C.c_size_t, C.POINTER(C.c_char_p)]),
    "fmi2Instantiate": (
        Comp,
        [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.POINTER(Callbacks), C.c_int, C.c_int],
    ),
    "fmi2FreeInstance": (None, [Comp]),
    "fmi2SetupExperiment": (
        C.c_int,
        [Comp, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double],
    ),
    "fmi2EnterInitializationMode": (C.c_int, [Comp]),
    "fmi2ExitInitializationMode": (C.c_int, [Comp]),
    "fmi2Terminate": (C.c_int, [Comp]),
    "fmi2Reset": (C.c_int, [Comp]),
    "fmi2GetReal": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_double)]),
    "fmi2GetInteger": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_int)]),
    "fmi2GetBoolean": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_int)]),
    "fmi2GetString": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_char_p)]),
    "fmi2SetReal": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_double)]),
    "fmi2SetInteger": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_int)]),
    "fmi2SetBoolean": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_int)]),
    "fmi2SetString": (C.c_int, [Comp, VrArr, C.c_size_t, C.POINTER(C.c_char_p)]),
    "fmi2GetFMUstate": (C.c_int, [Comp, C.POINTER(C.c_void_p)]),
    "fmi2SetFMUstate": (C.c_int, [Comp, C.c_void_p]),
    "fmi2FreeFMUstate": (C.c_int, [Comp, C.POINTER(C.c_void_p)]),
    "fmi2SerializedFMUstateSize": (C.c_int, [Comp, C.c_void_p, C.POINTER(C.c_size_t)]),
    "fmi2SerializeFMUstate": (C.c_int, [Comp, C.c_void_p, C.c_void_p, C.c_size_t]),
    "fmi2DeSerializeFMUstate": (
        C.c_int,
        [Comp, C.c_void_p, C.c_size_t, C.POINTER(C.c_void_p)],
    ),
    "fmi2GetDirectionalDerivative": (
        C.c_int,
        [Comp, VrArr, C.c_size_t, VrArr, C.c_size_t, C.POINTER(C.c_double), C.POINTER(C.c_double)],
    ),
    "fmi2SetRealInputDerivatives": (
        C.c_int,
        [Comp, VrArr, C.c_size_t, C.POINTER(C.c_int), C.POINTER(C.c_double)],
    ),
    "fmi2GetRealOutputDerivatives": (
        C.c_int,
        [Comp, VrArr, C.c_size_t, C.POINTER(C.c_int), C.POINTER(C.c_double)],
    ),
    "fmi2DoStep": (C.c_int, [Comp, C.c_double, C.c_double, C.c_int]),
    "fmi2CancelStep": (C.c_int, [Comp]),
    "fmi2GetStatus": (C.c_int, [Comp, C.c_int, C.POINTER(C.c_int)]),
    "fmi2GetRealStatus": (C.c_int, [Comp, C.c_int, C.POINTER(C.c_double)]),
    "fmi2GetIntegerStatus": (C.c_int, [Comp, C.c_int, C.POINTER(C.c_int)]),
    "fmi2GetBooleanStatus": (C.c_int, [Comp, C.c_int, C.POINTER(C.c_int)]),
    "fmi2GetStringStatus": (C.c_int, [Comp, C.c_int, C.POINTER(C.c_char_p)]),
}


def extract_library(dest: Path) -> Path:
    """The .so inside the packaged LeadScrewBasic.fmu (every FMU holds the same library)."""
    fmu = FMU_DIR / "LeadScrewBasic.fmu"
    with zipfile.ZipFile(fmu) as z:
        data = z.read("binaries/linux64/LeadScrewBasic.so")
    path = dest / "LeadScrewBasic.so"
    path.write_bytes(data)
    return path


def load(path: Path) -> C.CDLL:
    lib = C.CDLL(str(path))
    for name, (res, args) in SIGNATURES.items():
        f = getattr(lib, name)
        f.restype = res
        f.argtypes = args
    return lib


MODEL_EXCHANGE_ONLY = {
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetNominalsOfContinuousStates",
}


def parse_state_table(path: Path = ROOT / "src" / "fmi2" / "states.rs"):
    """({function name: set of allowed state names}, [state names in order]) from states.rs: the
    34 functions of Co-Simulation, which this suite drives (the rows of the Model Exchange
    functions are checked by tests/python/test_model_exchange.py against the standard)."""
    src = path.read_text()
    enum = re.search(r"pub\(crate\) enum State \{(.*?)\n\}", src, re.S).group(1)
    variants = re.findall(r"^\s+([A-Z][A-Za-z]+),", enum, re.M)
    names = dict(re.findall(r"State::([A-Za-z]+) => \"([A-Za-z]+)\"", src))
    letters = dict(re.findall(r"const ([A-Z]): u16 = State::([A-Za-z]+)\.bit\(\);", src))
    masks = {k: {names[v]} for k, v in letters.items()}
    for k, expr in re.findall(r"const ([A-Z_]+): u16 = ([A-Z_| ]+);", src):
        masks[k] = set().union(*(masks[t.strip()] for t in expr.split("|")))
    table = {}
    body = src[src.index("pub(crate) const STATE_TABLE"):]
    for fname, expr in re.findall(r"rule\(\s*Func::\w+,\s*\"(\w+)\",\s*([A-Z_| 0]+),?\s*\)", body):
        allowed = set()
        for t in expr.split("|"):
            t = t.strip()
            if t != "0":
                allowed |= masks[t]
        if fname not in MODEL_EXCHANGE_ONLY:
            table[fname] = allowed
    assert len(table) == 34, sorted(table)
    return table, [names[v] for v in variants]


class Instance:
    """One instance with its own captured log."""

    def __init__(self, lib, guid: str, name: bytes = b"py", logging_on: bool = False,
                 resources: bytes | None = b"file:///nonexistent/", with_logger: bool = True):
        self.lib = lib
        self.log: list[tuple[int, str, str, str]] = []

        def logger(env, inst_name, status, category, message):
            self.log.append((
                status,
                (category or b"").decode(errors="replace"),
                (message or b"").decode(errors="replace"),
                (inst_name or b"").decode(errors="replace"),
            ))

        self._logger = LOGGER(logger) if with_logger else LOGGER()
        self.cb = Callbacks(self._logger, None, None, None, None)
        self.c = lib.fmi2Instantiate(name, CO_SIMULATION, guid.encode(), resources,
                                     C.byref(self.cb), 0, int(logging_on))
        assert self.c, f"fmi2Instantiate failed: {self.log}"

    def errors(self) -> list[str]:
        return [m for (s, cat, m, _) in self.log if cat == "logStatusError"]

    def has_error(self, needle: str) -> bool:
        return any(needle in m for m in self.errors())

    def free(self):
        if self.c:
            self.lib.fmi2FreeInstance(self.c)
            self.c = None

    def set_real(self, vr: int, x: float) -> int:
        return self.lib.fmi2SetReal(self.c, (C.c_uint * 1)(vr), 1, (C.c_double * 1)(x))

    def get_real(self, vr: int) -> float:
        out = (C.c_double * 1)()
        assert self.lib.fmi2GetReal(self.c, (C.c_uint * 1)(vr), 1, out) == OK, self.errors()
        return out[0]

    def init(self, reals=()):
        lib = self.lib
        assert lib.fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0) == OK
        for vr, x in reals:
            assert self.set_real(vr, x) == OK, self.errors()
        assert lib.fmi2EnterInitializationMode(self.c) == OK
        assert lib.fmi2ExitInitializationMode(self.c) == OK, self.errors()

    def snapshot(self):
        s = C.c_void_p()
        assert self.lib.fmi2GetFMUstate(self.c, C.byref(s)) == OK
        return s

    def serialize(self, s) -> bytes:
        n = C.c_size_t()
        assert self.lib.fmi2SerializedFMUstateSize(self.c, s, C.byref(n)) == OK
        buf = C.create_string_buffer(n.value)
        assert self.lib.fmi2SerializeFMUstate(self.c, s, buf, n.value) == OK
        return buf.raw[: n.value]

    def deserialize(self, data: bytes) -> int:
        buf = C.create_string_buffer(data, len(data)) if data else None
        s = C.c_void_p()
        return self.lib.fmi2DeSerializeFMUstate(self.c, buf, len(data), C.byref(s))
