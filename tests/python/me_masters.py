"""Two Model Exchange masters written here, on fmpy's FMU2Model, as the simplest masters others
write them: forward Euler at a fixed step that compares the event indicators' signs only between
steps (the FMU Compliance Checker's and fmusim's `euler`), and CVODE (fmpy's CVodeSolver) that
locates the state events but is re-initialised only where the FMU says the states changed
(Reference-FMUs' fmusim). Both follow FMI 2.0.5 §3.2: event mode is entered at a sign change of an
indicator or where fmi2CompletedIntegratorStep asks for it, then fmi2NewDiscreteStates until no
new one is needed, taking the states again when they changed.

They return the screw angle at sample times, the final energies and the event count, for the
tests of test_model_exchange_masters.py."""

from __future__ import annotations

import math
from ctypes import POINTER, c_double
from dataclasses import dataclass, field

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.sundials import CVodeSolver

from fmuhelp import LogCapture, fmu_path


@dataclass
class Run:
    """What a master's run gives: θ at the sample times, the final values, its counts."""

    times: np.ndarray
    theta: np.ndarray
    final: dict = field(default_factory=dict)
    state_events: int = 0
    reinits: int = 0
    events: int = 0


FINAL = ["theta", "E_stored", "E_dissipated", "W_input"]


class MeInstance:
    """One Model Exchange instance of a packaged FMU, initialised with `start` values."""

    def __init__(self, identifier: str, start: dict, tolerance: float | None = None):
        self.md = read_model_description(str(fmu_path(identifier)))
        self.dir = extract(str(fmu_path(identifier)))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = LogCapture()
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier,
                             instanceName=identifier)
        self.fmu.instantiate(callbacks=self.log.callbacks)
        self.fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
        for name, x in start.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(x)])
            else:
                self.fmu.setInteger([v.valueReference], [int(x)])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.nx = self.md.numberOfContinuousStates
        self.nz = self.md.numberOfEventIndicators
        self.x = np.zeros(self.nx)
        self.dx = np.zeros(self.nx)
        self.z = np.zeros(self.nz)
        self.px = self.x.ctypes.data_as(POINTER(c_double))
        self.pdx = self.dx.ctypes.data_as(POINTER(c_double))
        self.pz = self.z.ctypes.data_as(POINTER(c_double))
        self.event_iteration()
        self.fmu.getContinuousStates(self.px, self.nx)
        self.e0 = self.real("E_stored")

    def real(self, name: str) -> float:
        return self.fmu.getReal([self.vars[name].valueReference])[0]

    def integer(self, name: str) -> int:
        return self.fmu.getInteger([self.vars[name].valueReference])[0]

    def event_iteration(self) -> bool:
        """Event mode at the current instant: fmi2NewDiscreteStates until no new one is needed,
        then continuous-time mode; whether the states changed (and were taken again)."""
        changed = False
        for _ in range(100):
            info = self.fmu.newDiscreteStates()
            need, _, _, values_changed = info[:4]
            if values_changed:
                changed = True
                self.fmu.getContinuousStates(self.px, self.nx)
            if not need:
                self.fmu.enterContinuousTimeMode()
                return changed
        raise AssertionError("the event iteration does not end")

    def indicators(self) -> np.ndarray:
        self.fmu.getEventIndicators(self.pz, self.nz)
        return self.z.copy()

    def final(self) -> dict:
        """The final values, with the initial stored energy `E0`."""
        return ({n: self.real(n) for n in FINAL}
                | {"events": self.integer("events"), "E0": self.e0})

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def euler(identifier: str, start: dict, h: float, stop: float, sample: float) -> Run:
    """Forward Euler at the fixed step `h`: x += h f(t, x); after each step
    fmi2CompletedIntegratorStep and the indicators' signs against those after the last step."""
    m = MeInstance(identifier, start)
    f = m.fmu
    n = int(round(stop / h))
    every = int(round(sample / h))
    times, theta = [0.0], [m.real("theta")]
    z_prev = m.indicators()
    events = 0
    for k in range(1, n + 1):
        f.getDerivatives(m.pdx, m.nx)
        m.x += h * m.dx
        t = k * h
        f.setTime(t)
        f.setContinuousStates(m.px, m.nx)
        enter, _ = f.completedIntegratorStep()
        z = m.indicators()
        if enter or np.any((z > 0) != (z_prev > 0)):
            f.enterEventMode()
            m.event_iteration()
            events += 1
            z = m.indicators()
        z_prev = z
        if k % every == 0:
            times.append(t)
            theta.append(m.real("theta"))
    run = Run(np.array(times), np.array(theta), m.final(), state_events=events)
    m.free()
    return run


class _Input:
    """The CVodeSolver's input hook: the inputs are constant here."""

    def apply(self, t):
        pass


def cvode(identifier: str, start: dict, rtol: float, stop: float, sample: float) -> Run:
    """CVODE (BDF, fmpy's wrapper) with the indicators as root functions, re-initialised only
    where fmi2NewDiscreteStates says the continuous states changed (as fmusim does)."""
    m = MeInstance(identifier, start, tolerance=rtol)
    f = m.fmu
    solver = CVodeSolver(
        nx=m.nx, nz=m.nz,
        get_x=f.getContinuousStates, set_x=f.setContinuousStates,
        get_dx=f.getDerivatives, get_z=f.getEventIndicators,
        get_nominals=f.getNominalsOfContinuousStates, set_time=f.setTime,
        input=_Input(), startTime=0.0, relativeTolerance=rtol, maxNumSteps=100000,
    )
    times, theta = [0.0], [m.real("theta")]
    t = 0.0
    k = 0
    run = Run(np.array([]), np.array([]))
    n = int(round(stop / sample))
    while k < n:
        t_next = (k + 1) * sample
        root, _, t = solver.step(t, t_next)
        f.setTime(t)
        enter, _ = f.completedIntegratorStep()
        if root or enter:
            f.enterEventMode()
            run.state_events += 1
            if m.event_iteration():
                run.reinits += 1
                solver.reset(t)
        if not root and math.isclose(t, t_next, rel_tol=0, abs_tol=1e-12):
            k += 1
            times.append(t_next)
            theta.append(m.real("theta"))
    run.times, run.theta, run.final = np.array(times), np.array(theta), m.final()
    m.free()
    return run


def co_simulation(identifier: str, start: dict, rtol: float, stop: float, sample: float) -> Run:
    """The FMU's own Co-Simulation, communication steps of `sample`, as the reference."""
    md = read_model_description(str(fmu_path(identifier)))
    d = extract(str(fmu_path(identifier)))
    vars_ = {v.name: v for v in md.modelVariables}
    log = LogCapture()
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=identifier,
                  instanceName=identifier)
    s.instantiate(callbacks=log.callbacks)
    s.setupExperiment(tolerance=rtol, startTime=0.0)
    for name, x in start.items():
        v = vars_[name]
        if v.type == "Real":
            s.setReal([v.valueReference], [float(x)])
        else:
            s.setInteger([v.valueReference], [int(x)])
    s.enterInitializationMode()
    s.exitInitializationMode()
    vr = lambda name: vars_[name].valueReference  # noqa: E731
    times, theta = [0.0], [s.getReal([vr("theta")])[0]]
    n = int(round(stop / sample))
    for k in range(n):
        s.doStep(currentCommunicationPoint=k * sample, communicationStepSize=sample)
        times.append((k + 1) * sample)
        theta.append(s.getReal([vr("theta")])[0])
    final = {name: s.getReal([vr(name)])[0] for name in FINAL}
    final["events"] = s.getInteger([vr("events")])[0]
    s.terminate()
    s.freeInstance()
    return Run(np.array(times), np.array(theta), final)
