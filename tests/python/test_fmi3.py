"""FMI 3.0: the seven models packaged as FMI 3.0 FMUs (target/fmu3), driven by fmpy, against the
FMI 2.0 FMU of the same model (target/fmu): fmpy's validator (with the FMI 3.0 schema) finds no
problem; the model description is the table's; Co-Simulation without early return is FMI 2.0's
bit for bit; with event mode the step returns at every event the `events` output counts, at the
instants FMI 2.0's logEvents reports, and the run ends where FMI 2.0's ends; an input set in
event mode acts from the event on; Model Exchange through CVODE is FMI 2.0 Model Exchange's
result and agrees with Co-Simulation."""

from __future__ import annotations

import re
import shutil
import zipfile
from ctypes import byref

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64
from fmpy.validation import validate_fmu

from fmuhelp import (
    BASIC,
    FMU_DIR,
    MODELS,
    Slave,
    demo_start_values,
    fmu_path,
    variables,
)

FMU3_DIR = FMU_DIR.parent / "fmu3"


def fmu3_path(identifier: str):
    return FMU3_DIR / f"{identifier}.fmu"


@pytest.fixture(scope="module")
def unzipped3(tmp_path_factory):
    """{identifier: directory} with each FMI 3.0 FMU extracted."""
    missing = [str(fmu3_path(m)) for m in MODELS if not fmu3_path(m).is_file()]
    assert not missing, "FMI 3.0 FMUs missing (cargo run --release -p packaging): " + ", ".join(missing)
    root = tmp_path_factory.mktemp("fmus3")
    dirs = {}
    for m in MODELS:
        d = root / m
        with zipfile.ZipFile(fmu3_path(m)) as z:
            z.extractall(d)
        dirs[m] = d
    yield dirs
    shutil.rmtree(root, ignore_errors=True)


@pytest.mark.parametrize("model", MODELS)
def test_validate_fmu_reports_no_problems(model, unzipped3):
    problems = validate_fmu(str(fmu3_path(model)))
    assert problems == [], f"{model}: validate_fmu found:\n" + "\n".join(problems)


@pytest.mark.parametrize("model", MODELS)
def test_model_description_is_the_tables(model, unzipped3):
    md = read_model_description(str(fmu3_path(model)), validate=True)
    assert md.fmiVersion == "3.0"
    cs = md.coSimulation
    assert cs is not None and cs.modelIdentifier == model
    assert md.modelExchange is not None and md.modelExchange.modelIdentifier == model
    assert cs.hasEventMode and cs.mightReturnEarlyFromDoStep and cs.providesIntermediateUpdate
    assert cs.canReturnEarlyAfterIntermediateUpdate and cs.canHandleVariableCommunicationStepSize
    packaged = {v.name: v.valueReference for v in md.modelVariables}
    assert packaged == {v["name"]: v["vr"] for v in variables(model, fmi=3)}
    two = read_model_description(str(fmu_path(model)))
    units2 = {v.name: (v.unit, v.min, v.max) for v in two.modelVariables}
    for v in md.modelVariables:
        if v.name in units2:
            assert (v.unit, v.min, v.max) == units2[v.name], v.name
    indep = [v.name for v in md.modelVariables if v.causality == "independent"]
    assert indep == ["time"]
    assert len(md.eventIndicators) == two.numberOfEventIndicators == 10
    assert len(md.derivatives) == len(two.derivatives)
    assert md.instantiationToken != two.guid
    names = {z for z in zipfile.ZipFile(fmu3_path(model)).namelist()}
    assert f"binaries/x86_64-linux/{model}.so" in names
    assert "documentation/index.html" in names
    page = zipfile.ZipFile(fmu3_path(model)).read("documentation/index.html").decode()
    assert "FMI 3.0 FMU" in page and "FMI 2.0 FMU" not in page
    assert "fmi3DoStep" in page and "event_indicator_1" in page


OUT = ["theta", "omega", "x", "tau_coupling", "E_dissipated", "events"]


@pytest.mark.parametrize("model", MODELS)
def test_co_simulation_without_early_return_is_fmi2s_bit_for_bit(model, unzipped3):
    kw = dict(
        stop_time=0.01,
        output_interval=1e-4,
        start_values=demo_start_values(model),
        output=OUT,
        fmi_type="CoSimulation",
    )
    two = fmpy.simulate_fmu(str(fmu_path(model)), **kw)
    three = fmpy.simulate_fmu(str(unzipped3[model]), **kw)
    assert two["events"][-1] >= 1, "the scenario sticks and slips"
    assert len(two) == len(three)
    for name in ["time"] + OUT:
        assert np.array_equal(two[name], three[name]), f"{model}: {name}"


EVENT_TIME = re.compile(r"^t = ([0-9.e+-]+) s \(event (\d+)\)")


def fmi2_events(model, unzipped, t_end, h, **start):
    """The FMI 2.0 run on the grid of h: the event times its logEvents reports, and the final
    theta and events."""
    with Slave(unzipped[model]) as s:
        s.fmu.setDebugLogging(True, ["logEvents"])
        s.initialize(tolerance=1e-8, **{**demo_start_values(model), **start})
        for _ in range(round(t_end / h)):
            s.step(h)
        times = [
            float(m.group(1))
            for _, c, text in s.log.records
            if c == "logEvents" and (m := EVENT_TIME.match(text))
        ]
        (theta,) = s.get_reals(["theta"])
        (events,) = s.get_ints(["events"])
    return times, theta, events


class EventModeMaster:
    """An FMI 3.0 Co-Simulation master with event mode and early return: steps on the grid of
    h, enters event mode at each event the FMU returns at, calls `at_event` there, goes on."""

    def __init__(self, unzipdir, model):
        md = read_model_description(str(unzipdir))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU3Slave(
            guid=md.instantiationToken,
            unzipDirectory=str(unzipdir),
            modelIdentifier=model,
            instanceName="eventmode",
        )
        self.fmu.instantiate(eventModeUsed=True, earlyReturnAllowed=True)

    def run(self, t_end, h, start, at_event=None):
        f = self.fmu
        f.enterInitializationMode(tolerance=1e-8, startTime=0.0)
        for name, value in start.items():
            f.setFloat64([self.vr[name]], [float(value)])
        f.exitInitializationMode()
        f.updateDiscreteStates()
        f.enterStepMode()
        t, k, returns = 0.0, 1, []
        n = round(t_end / h)
        while k <= n:
            target = k * h
            event, terminate, early, last = f.doStep(t, target - t)
            assert not terminate
            if event:
                assert early and last < target
                returns.append(last)
                f.enterEventMode()
                if at_event is not None:
                    at_event(self, last)
                f.updateDiscreteStates()
                f.enterStepMode()
            else:
                assert not early and last == target
                k += 1
            t = last
        return returns

    def get(self, name):
        return self.fmu.getFloat64([self.vr[name]])[0]

    def events(self):
        return self.fmu.getInt32([self.vr["events"]])[0]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(scope="module")
def unzipped2(tmp_path_factory):
    root = tmp_path_factory.mktemp("fmus2")
    dirs = {}
    for m in MODELS:
        d = root / m
        with zipfile.ZipFile(fmu_path(m)) as z:
            z.extractall(d)
        dirs[m] = d
    yield dirs
    shutil.rmtree(root, ignore_errors=True)


@pytest.mark.parametrize("model", MODELS)
def test_event_mode_returns_at_every_event_where_fmi2_logs_it(model, unzipped2, unzipped3):
    t_end, h = 0.01, 1e-3
    times2, theta2, events2 = fmi2_events(model, unzipped2, t_end, h)
    master = EventModeMaster(unzipped3[model], model)
    try:
        returns = master.run(t_end, h, demo_start_values(model))
        assert events2 >= 1
        assert master.events() == events2
        assert len(returns) == events2 == len(times2)
        # the log prints 15 significant digits
        assert np.max(np.abs(np.array(returns) - np.array(times2))) < 1e-12
        assert abs(master.get("theta") - theta2) < 1e-12
    finally:
        master.close()


def test_an_input_set_in_event_mode_acts_from_the_event():
    """At the first event the master doubles the load; the FMI 2.0 reference steps to the event
    time itself (ending a step there) and sets the load then: the same state afterwards."""
    model = BASIC
    d3 = FMU3_DIR.parent / "fmu3-unzipped-input"
    shutil.rmtree(d3, ignore_errors=True)
    with zipfile.ZipFile(fmu3_path(model)) as z:
        z.extractall(d3)
    seen = []

    def at_event(m, t):
        if not seen:
            seen.append(t)
            m.fmu.setFloat64([m.vr["F_load"]], [-100.0])

    master = EventModeMaster(d3, model)
    try:
        master.run(0.005, 1e-3, demo_start_values(model), at_event)
        theta3 = master.get("theta")
        assert master.get("F_load") == -100.0
    finally:
        master.close()
    shutil.rmtree(d3, ignore_errors=True)
    assert seen
    # the same without event mode: steps to the event, the load set there, then the grid
    d2 = FMU3_DIR.parent / "fmu2-unzipped-input"
    shutil.rmtree(d2, ignore_errors=True)
    with zipfile.ZipFile(fmu_path(model)) as z:
        z.extractall(d2)
    try:
        with Slave(d2) as s:
            s.initialize(tolerance=1e-8, **demo_start_values(model))
            k = 1
            while k * 1e-3 < seen[0]:
                s.step(1e-3)
                k += 1
            s.fmu.doStep(currentCommunicationPoint=s.time, communicationStepSize=seen[0] - s.time)
            s.time = seen[0]
            s.set(F_load=-100.0)
            while k <= 5:
                s.fmu.doStep(currentCommunicationPoint=s.time, communicationStepSize=k * 1e-3 - s.time)
                s.time = k * 1e-3
                k += 1
            (theta2,) = s.get_reals(["theta"])
    finally:
        shutil.rmtree(d2, ignore_errors=True)
    assert abs(theta3 - theta2) < 1e-9, (theta3, theta2)


@pytest.mark.parametrize("model", MODELS)
def test_model_exchange_is_fmi2s_and_agrees_with_co_simulation(model, unzipped3):
    kw = dict(
        stop_time=0.02,
        output_interval=1e-4,
        start_values=demo_start_values(model),
        relative_tolerance=1e-10,
        output=OUT,
    )
    me2 = fmpy.simulate_fmu(str(fmu_path(model)), fmi_type="ModelExchange", **kw)
    me3 = fmpy.simulate_fmu(str(unzipped3[model]), fmi_type="ModelExchange", **kw)
    cs3 = fmpy.simulate_fmu(str(unzipped3[model]), fmi_type="CoSimulation", **kw)
    assert me3["events"][-1] == me2["events"][-1] == cs3["events"][-1] >= 1
    g2, g3, gc = on_grid(me2), on_grid(me3), on_grid(cs3)
    assert g2.keys() == g3.keys() == gc.keys()
    assert max(abs(g3[k] - g2[k]) for k in g2) < 1e-12
    assert max(abs(g3[k] - gc[k]) for k in g2) < 1e-8


def on_grid(result, h=1e-4):
    """{k: theta} at the output points k h (the last sample there: fmpy also samples the events
    of Model Exchange)."""
    out = {}
    for t, theta in zip(result["time"], result["theta"]):
        k = round(t / h)
        if abs(t - k * h) < 1e-12:
            out[k] = theta
    return out


def test_errors_name_fmi3_functions(unzipped3):
    records = []

    def log(env, status, category, message):  # fmi3LogMessageCallback
        records.append((int(status), message.decode()))

    with pytest.raises(Exception):
        fmpy.simulate_fmu(
            str(unzipped3[BASIC]),
            fmi_type="CoSimulation",
            stop_time=0.01,
            start_values={"k": -1.0},
            logger=log,
        )
    errors = [m for s, m in records if s >= 3]
    assert errors and all("fmi2" not in e for e in errors), records
    assert any(e.startswith("fmi3") and "k = -1" in e for e in errors), records


class IntermediateMaster:
    """An FMI 3.0 Co-Simulation master with an intermediate-update callback (no event mode):
    records (time, theta) at every intermediate update, and calls `hook(master, t)` there."""

    def __init__(self, unzipdir, model, early_return=False, hook=None):
        md = read_model_description(str(unzipdir))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.seen = []
        self.hook = hook
        self.fmu = FMU3Slave(
            guid=md.instantiationToken,
            unzipDirectory=str(unzipdir),
            modelIdentifier=model,
            instanceName="intermediate",
        )
        self.fmu.instantiate(
            earlyReturnAllowed=early_return,
            intermediateUpdate=self._update,
            requiredIntermediateVariables=[self.vr["theta"], self.vr["F_load"]],
        )

    def _update(self, env, t, set_requested, get_allowed, finished, can_return_early, requested, at):
        assert get_allowed and finished and set_requested
        self.seen.append((t, self.fmu.getFloat64([self.vr["theta"]])[0]))
        if self.hook is not None:
            early_at = self.hook(self, t)
            if early_at is not None:
                assert can_return_early
                requested[0] = True
                at[0] = early_at

    def run(self, t_end, h, start):
        f = self.fmu
        f.enterInitializationMode(tolerance=1e-8, startTime=0.0)
        for name, value in start.items():
            f.setFloat64([self.vr[name]], [float(value)])
        f.exitInitializationMode()
        t = 0.0
        for k in range(1, round(t_end / h) + 1):
            event, terminate, early, last = f.doStep(t, k * h - t)
            assert not (event or terminate or early) and last == k * h
            t = last

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.mark.parametrize("model", [BASIC, "LeadScrewBacklash"])
def test_the_intermediate_update_sees_every_internal_step_and_changes_nothing(model, unzipped2, unzipped3):
    """Pausing at every accepted internal step and event changes no bit of the result; the
    callback reads theta at increasing times inside the steps."""
    t_end, h = 0.005, 1e-3
    master = IntermediateMaster(unzipped3[model], model)
    try:
        master.run(t_end, h, demo_start_values(model))
        theta3 = master.fmu.getFloat64([master.vr["theta"]])[0]
        events3 = master.fmu.getInt32([master.vr["events"]])[0]
    finally:
        master.close()
    _, theta2, events2 = fmi2_events(model, unzipped2, t_end, h)
    assert theta3 == theta2 and events3 == events2
    times = [t for t, _ in master.seen]
    assert len(times) > 10 * round(t_end / h), "more updates than steps"
    assert all(a <= b for a, b in zip(times, times[1:]))
    assert 0.0 < times[0] and times[-1] <= t_end


def test_an_input_set_in_an_intermediate_update_acts_from_there(unzipped2, unzipped3):
    """The load is doubled at the first intermediate update past 0.4 ms: the same state as an
    FMI 2.0 master that ends a step at that instant and sets the load there."""
    model = BASIC
    when = []

    def hook(m, t):
        if not when and t > 4e-4:
            when.append(t)
            m.fmu.setFloat64([m.vr["F_load"]], [-100.0])

    master = IntermediateMaster(unzipped3[model], model, hook=hook)
    try:
        master.run(0.003, 1e-3, demo_start_values(model))
        theta3 = master.fmu.getFloat64([master.vr["theta"]])[0]
    finally:
        master.close()
    assert when
    with Slave(unzipped2[model]) as s:
        s.initialize(tolerance=1e-8, **demo_start_values(model))
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=when[0])
        s.time = when[0]
        s.set(F_load=-100.0)
        for k in range(1, 4):
            s.fmu.doStep(currentCommunicationPoint=s.time, communicationStepSize=k * 1e-3 - s.time)
            s.time = k * 1e-3
        (theta2,) = s.get_reals(["theta"])
    assert abs(theta3 - theta2) < 1e-9, (theta3, theta2)


def test_an_early_return_asked_for_in_an_intermediate_update_ends_the_step_then(unzipped3):
    """At the first intermediate update the master asks to return 10 us later: fmi3DoStep ends
    there (earlyReturn, lastSuccessfulTime), and the next step goes on from there."""
    model = BASIC
    asked = []

    def hook(m, t):
        if not asked:
            asked.append(t + 1e-5)
            return asked[0]
        return None

    master = IntermediateMaster(unzipped3[model], model, early_return=True, hook=hook)
    f = master.fmu
    try:
        f.enterInitializationMode(tolerance=1e-8, startTime=0.0)
        f.exitInitializationMode()
        event, terminate, early, last = f.doStep(0.0, 1e-3)
        assert early and not event and not terminate
        assert last == asked[0]
        assert f.getFloat64([master.vr["time"]])[0] == last
        event, terminate, early, last = f.doStep(last, 1e-3 - last)
        assert not early and last == 1e-3
    finally:
        master.close()


def test_event_mode_with_an_intermediate_update_returns_at_the_same_events(unzipped3):
    """Event mode, early return and an intermediate-update callback together: the callback is
    called at every internal step and event, and the step still returns at every event, at
    the instants of event mode without the callback, with the same state."""
    model = BASIC
    t_end, h = 0.005, 1e-3
    plain = EventModeMaster(unzipped3[model], model)
    try:
        want = plain.run(t_end, h, demo_start_values(model))
        theta_want = plain.get("theta")
    finally:
        plain.close()

    md = read_model_description(str(unzipped3[model]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    updates = []
    master = EventModeMaster.__new__(EventModeMaster)
    master.vr = vr
    master.fmu = FMU3Slave(
        guid=md.instantiationToken,
        unzipDirectory=str(unzipped3[model]),
        modelIdentifier=model,
        instanceName="both",
    )

    def update(env, t, set_requested, get_allowed, finished, can_return_early, requested, at):
        updates.append(t)

    master.fmu.instantiate(
        eventModeUsed=True,
        earlyReturnAllowed=True,
        intermediateUpdate=update,
        requiredIntermediateVariables=[vr["theta"]],
    )
    try:
        got = master.run(t_end, h, demo_start_values(model))
        assert got == want and len(got) >= 1
        assert master.get("theta") == theta_want
        assert len(updates) > len(got)
        assert all(t in updates for t in got), "an intermediate update at every event"
    finally:
        master.close()


def test_a_discrete_output_may_be_read_in_the_intermediate_update(unzipped2, unzipped3):
    """Reference-FMUs' fmusim lists every output it records among the
    requiredIntermediateVariables, the discrete `events` too: the FMU accepts it, the count read
    in each intermediate update never falls and never exceeds the FMI 2.0 run's final count,
    and at the end it is that count."""
    model = BASIC
    t_end, h = 0.02, 1e-3
    _, _, want = fmi2_events(model, unzipped2, t_end, h)
    md = read_model_description(str(unzipped3[model]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(
        guid=md.instantiationToken,
        unzipDirectory=str(unzipped3[model]),
        modelIdentifier=model,
        instanceName="discrete",
    )
    seen = []

    def update(env, t, set_requested, get_allowed, finished, can_return_early, requested, at):
        if get_allowed:
            seen.append(fmu.getInt32([vr["events"]])[0])

    fmu.instantiate(
        intermediateUpdate=update,
        requiredIntermediateVariables=[vr["theta"], vr["events"]],
    )
    try:
        fmu.enterInitializationMode(tolerance=1e-8, startTime=0.0)
        for name, value in demo_start_values(model).items():
            fmu.setFloat64([vr[name]], [float(value)])
        fmu.exitInitializationMode()
        t = 0.0
        for k in range(1, round(t_end / h) + 1):
            fmu.doStep(t, k * h - t)
            t = k * h
        assert want >= 3
        assert seen and all(a <= b for a, b in zip(seen, seen[1:])) and max(seen) <= want
        assert fmu.getInt32([vr["events"]])[0] == want
    finally:
        fmu.terminate()
        fmu.freeInstance()


@pytest.mark.parametrize("early_return", [True, False])
def test_the_work_limit_returns_early_or_discards_the_step(early_return, unzipped3):
    """max_steps = 1 cannot finish a 10 ms step: with early return allowed the step ends early
    at the time reached (fmi3Warning naming the limit), without it the step is discarded and the
    FMU stays where it was (fmi3Discard)."""
    model = BASIC
    md = read_model_description(str(unzipped3[model]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    records = []

    def log(env, status, category, message):
        records.append((int(status), message.decode()))

    fmu = FMU3Slave(
        guid=md.instantiationToken,
        unzipDirectory=str(unzipped3[model]),
        modelIdentifier=model,
        instanceName="budget",
    )
    fmu.instantiate(earlyReturnAllowed=early_return, logMessage=log)
    try:
        fmu.setInt32([vr["max_steps"]], [1])
        fmu.enterInitializationMode(tolerance=1e-8, startTime=0.0)
        fmu.exitInitializationMode()
        flags = [fmi3Boolean(), fmi3Boolean(), fmi3Boolean()]
        last = fmi3Float64()
        status = fmu.dll.fmi3DoStep(
            fmu.component, fmi3Float64(0.0), fmi3Float64(0.01), fmi3Boolean(False),
            byref(flags[0]), byref(flags[1]), byref(flags[2]), byref(last),
        )
        time = fmu.getFloat64([vr["time"]])[0]
        if early_return:
            assert status == 1, records  # fmi3Warning
            assert flags[2].value and 0.0 < last.value < 0.01 and time == last.value
            assert any("max_steps" in m and "early" in m for s, m in records if s == 1), records
        else:
            assert status == 2, records  # fmi3Discard
            assert time == 0.0
            assert any("discarded" in m for s, m in records if s == 2), records
            assert fmu.getFloat64([vr["theta"]])[0] == 0.0
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_the_event_mode_example_finds_every_stall_the_grid_misses():
    """examples/fmi3_event_mode.py: the event-mode master sees every event the FMU counts; the
    grid master at 1 ms sees only some of the stalls, each late by less than one step."""
    import importlib.util

    path = FMU_DIR.parents[1] / "examples" / "fmi3_event_mode.py"
    spec = importlib.util.spec_from_file_location("fmi3_event_mode", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    r = example.compare(fmu3_path(BASIC), 0.02, 1e-3)
    assert len(r["events"]) == r["count"] > 10
    assert r["stalls"] and 0 < r["missed"] < len(r["stalls"])
    assert all(0.0 < d < 1e-3 for d in r["delays"])


@pytest.mark.parametrize("model", [BASIC, "LeadScrewBacklash"])
def test_an_fmu_state_taken_at_an_event_return_continues_bit_for_bit(model, unzipped3):
    """In Event Mode after the third event return the master takes the FMU state, serializes it
    and runs on. Restored from the state, the instance is in Event Mode again; restored from its
    bytes (which do not carry the state machine's mode), in Step Mode, with the mode at the event
    already decided. Either way the rest of the run gives the same bits: the restart at the
    event travels with the state."""
    t_end, h = 0.005, 1e-3
    master = EventModeMaster(unzipped3[model], model)
    f = master.fmu
    snapshot = {}

    def at_event(m, t):
        if "t" not in snapshot and m.events() >= 3:
            snapshot["t"] = t
            snapshot["state"] = f.getFMUState()
            snapshot["bytes"] = f.serializeFMUState(snapshot["state"])

    def run_from(t0, in_event_mode):
        """From t0 to the end of the run: (event returns, theta, events)."""
        returns = []
        if in_event_mode:
            f.updateDiscreteStates()
            f.enterStepMode()
        t, k = t0, int(t0 // h) + 1
        while k <= round(t_end / h):
            event, _, early, last = f.doStep(t, k * h - t)
            if event:
                returns.append(last)
                f.enterEventMode()
                f.updateDiscreteStates()
                f.enterStepMode()
            else:
                k += 1
            t = last
        return returns, master.get("theta"), master.events()

    try:
        master.run(t_end, h, demo_start_values(model), at_event)
        assert "state" in snapshot, "three events"
        theta, events = master.get("theta"), master.events()
        f.setFMUState(snapshot["state"])
        a = run_from(snapshot["t"], True)
        restored = f.deserializeFMUState(snapshot["bytes"])
        f.setFMUState(restored)
        b = run_from(snapshot["t"], False)
        assert a == b
        assert a[1] == theta and a[2] == events
        f.freeFMUState(snapshot["state"])
        f.freeFMUState(restored)
    finally:
        master.close()
