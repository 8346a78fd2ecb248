"""Helpers shared by the pytest suite: where the packaged FMUs are, the variable table
(crates/models/models.toml, read here with tomllib, not from the FMU), the friction law of
docs/physics.md §2.1, and a thin wrapper around fmpy's FMU2Slave that captures the FMU's log."""

from __future__ import annotations

import math
import tomllib
from ctypes import byref
from pathlib import Path

import numpy as np
from fmpy import calloc, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi1 import FMICallException  # fmpy defines it there; fmi2 raises the same class

try:  # the native proxy that formats the variadic log message (as fmpy itself uses)
    from fmpy.logging import addLoggerProxy
except Exception:  # pragma: no cover - fmpy ships it for linux64
    addLoggerProxy = None


ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "target" / "fmu"
TABLE = tomllib.loads((ROOT / "crates" / "models" / "models.toml").read_text())

MODELS = [m["identifier"] for m in TABLE["model"]]
KIND = {m["identifier"]: m["kind"] for m in TABLE["model"]}
SECTION = {m["identifier"]: m["section"] for m in TABLE["model"]}
BASIC = "LeadScrewBasic"
ANTIBACKLASH = "LeadScrewAntibacklash"

# fmi2Status values
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def fmu_path(identifier: str) -> Path:
    return FMU_DIR / f"{identifier}.fmu"


def variables(identifier: str, fmi: int = 2) -> list[dict]:
    """The table's variables of one model (models.toml) in the FMI version `fmi` (2 leaves out
    those that only FMI 3.0 declares: the independent time and the event indicators)."""
    kind = KIND[identifier]
    return [
        v
        for v in TABLE["variable"]
        if (v["models"] == "all" or kind in v["models"]) and (fmi == 3 or not v.get("fmi3_only"))
    ]


def defaults(identifier: str) -> dict:
    """Start values of the model's variables, from models.toml, with the lead angle that the
    FMU calculates from them, atan(|lead| / (2 pi r_m)) (docs/physics.md §11.1)."""
    d = {v["name"]: v["start"] for v in variables(identifier) if "start" in v}
    d["lead_angle"] = lead_angle(d["lead"], d["r_m"])
    return d


def lead_angle(lead: float, r_m: float) -> float:
    """The lead angle of a lead per turn `lead` (m, signed by the hand) on the mean radius `r_m`."""
    return math.atan(abs(lead) / (2.0 * math.pi * r_m))


def vr_of(identifier: str) -> dict:
    return {v["name"]: v["vr"] for v in variables(identifier)}


DEMO_INPUTS = {"omega_in": 2.0, "F_load": -50.0}
"""The stick-slip demonstration: speed drive (the default), 2 rad/s against a 50 N resisting load
(the inputs' start values, stated here so that the tests do not depend on them)."""


def demo_start_values(identifier: str) -> dict:
    sv = dict(DEMO_INPUTS)
    if identifier == ANTIBACKLASH:
        # a preload P = k_n delta_n = 1000 N that holds the main half on its flank (the default)
        sv["delta_n"] = 1e-2
    return sv


# ------------------------------------------------------------------ friction law of docs/physics.md §2.1
def mu(v_s: float, p: dict) -> float:
    """Tustin law (5.1): mu(v) = mu1 + mu2 (exp(-|v|/v0) - 1) + mu3 |v|."""
    return (
        p["mu_coulomb"]
        + p["mu_stribeck"] * (math.exp(-abs(v_s) / p["v_stribeck"]) - 1.0)
        + p["mu_viscous"] * abs(v_s)
    )


def xi(mu_s: float, tan_l: float) -> float:
    """(5.11): xi = (mu_s - tan lambda) / (1 + mu_s tan lambda)."""
    return (mu_s - tan_l) / (1.0 + mu_s * tan_l)


# ------------------------------------------------------------------ FMU2Slave with a log
class LogCapture:
    """Collects the FMU's log as (status, category, message) tuples.

    Pass the object itself as simulate_fmu(logger=...), or use `.callbacks` (an
    fmi2CallbackFunctions with fmpy's native proxy that formats the message) for
    FMU2Slave.instantiate(callbacks=...)."""

    def __init__(self):
        self.records: list[tuple[int, str, str]] = []
        # keep the ctypes objects alive as long as the FMU may call them
        self._logger = fmi2CallbackLoggerTYPE(self.__call__)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        if addLoggerProxy is not None:
            addLoggerProxy(byref(self.callbacks))

    def __call__(self, env, instance_name, status, category, message):
        """Also usable as simulate_fmu(logger=...)."""
        self.records.append(
            (
                int(status),
                (category or b"").decode("utf-8", "replace"),
                (message or b"").decode("utf-8", "replace"),
            )
        )

    def text(self) -> str:
        return "\n".join(f"[{s}] {c}: {m}" for s, c, m in self.records)

    def errors(self) -> list[str]:
        return [m for s, _, m in self.records if s >= ERROR]


class Slave:
    """One co-simulation instance of an unzipped FMU, with its log captured."""

    def __init__(self, unzipdir: Path, name: str = "instance"):
        self.md = read_model_description(str(unzipdir))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = LogCapture()
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=self.log.callbacks)
        self.time = 0.0
        self._closed = False

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, **values):
        for name, x in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(x)])
            elif v.type in ("Integer", "Enumeration"):
                self.fmu.setInteger([v.valueReference], [int(x)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(x)])
            else:  # pragma: no cover
                raise TypeError(name)

    def initialize(self, tolerance=None, start_time=0.0, stop_time=None, **values):
        self.fmu.setupExperiment(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
        self.set(**values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = start_time

    def get_reals(self, names) -> list[float]:
        return list(self.fmu.getReal([self.vr(n) for n in names]))

    def get_ints(self, names) -> list[int]:
        return list(self.fmu.getInteger([self.vr(n) for n in names]))

    def step(self, h: float):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def close(self):
        if not self._closed:
            self._closed = True
            self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def columns(result, names) -> np.ndarray:
    """The named columns of an fmpy result as one float array (rows: samples)."""
    return np.column_stack([np.asarray(result[n], dtype=float) for n in names])


__all__ = [
    "ANTIBACKLASH",
    "BASIC",
    "DEMO_INPUTS",
    "ERROR",
    "FMICallException",
    "FMU_DIR",
    "KIND",
    "LogCapture",
    "MODELS",
    "ROOT",
    "SECTION",
    "Slave",
    "columns",
    "defaults",
    "demo_start_values",
    "fmu_path",
    "lead_angle",
    "mu",
    "variables",
    "vr_of",
    "xi",
]
