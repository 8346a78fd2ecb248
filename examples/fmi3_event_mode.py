"""The stick-slip events of the basic lead screw at their own times, inside 1 ms communication
steps: an FMI 3.0 Co-Simulation master with event mode against one that only looks at its grid.

    venv/bin/python examples/fmi3_event_mode.py [--fmu target/fmu3/LeadScrewBasic.fmu] [--t-end 0.02]

The FMU runs its default stick-slip scenario (omega_in = 2 rad/s against F_load = -50 N). The
event-mode master (eventModeUsed, earlyReturnAllowed) gets fmi3DoStep back at every event that
changes the thread's friction mode, at the event's time, and reads the new mode there; the grid
master steps 1 ms at a time and sees the mode only at its communication points. A controller
that reacts to a stall (mode 0, stuck) learns of it up to a whole step late on the grid, and
misses the stick phases that begin and end inside one step altogether.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FMU = ROOT / "target" / "fmu3" / "LeadScrewBasic.fmu"
MODE = {1: "slipping forward", 0: "stuck", -1: "slipping backward"}


def _instance(unzipdir: Path, event_mode: bool) -> tuple[FMU3Slave, dict]:
    md = read_model_description(str(unzipdir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(
        guid=md.instantiationToken,
        unzipDirectory=str(unzipdir),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="event_mode" if event_mode else "grid",
    )
    fmu.instantiate(eventModeUsed=event_mode, earlyReturnAllowed=event_mode)
    fmu.enterInitializationMode(tolerance=1e-8, startTime=0.0)
    fmu.exitInitializationMode()
    if event_mode:
        fmu.updateDiscreteStates()
        fmu.enterStepMode()
    return fmu, vr


def event_mode_master(unzipdir: Path, t_end: float, h: float) -> tuple[list[tuple[float, int]], int]:
    """(time, new mode) of every event, and the FMU's event count at the end."""
    fmu, vr = _instance(unzipdir, True)
    events = []
    t, k, n = 0.0, 1, round(t_end / h)
    while k <= n:
        event, _, _, last = fmu.doStep(t, k * h - t)
        if event:
            fmu.enterEventMode()
            events.append((last, fmu.getInt32([vr["mode"]])[0]))
            fmu.updateDiscreteStates()
            fmu.enterStepMode()
        else:
            k += 1
        t = last
    count = fmu.getInt32([vr["events"]])[0]
    fmu.terminate()
    fmu.freeInstance()
    return events, count


def grid_master(unzipdir: Path, t_end: float, h: float) -> list[tuple[float, int]]:
    """(time, mode) at every communication point where the mode differs from the last one."""
    fmu, vr = _instance(unzipdir, False)
    seen, mode = [], fmu.getInt32([vr["mode"]])[0]
    for k in range(1, round(t_end / h) + 1):
        fmu.doStep((k - 1) * h, h)
        m = fmu.getInt32([vr["mode"]])[0]
        if m != mode:
            seen.append((k * h, m))
            mode = m
    fmu.terminate()
    fmu.freeInstance()
    return seen


def compare(fmu_path: Path, t_end: float = 0.02, h: float = 1e-3) -> dict:
    """Both masters on the same FMU; the stalls and how late the grid master learns of them."""
    tmp = Path(tempfile.mkdtemp())
    try:
        with zipfile.ZipFile(fmu_path) as z:
            z.extractall(tmp)
        events, count = event_mode_master(tmp, t_end, h)
        seen = grid_master(tmp, t_end, h)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    stalls = [t for t, m in events if m == 0]
    # the stalls the grid master sees: at its first communication point after each (the last
    # stall before that point is the one it sees)
    seen_stalls = [t for t, m in seen if m == 0]
    delays = [t - max(s for s in stalls if s <= t) for t in seen_stalls]
    return {
        "events": events,
        "count": count,
        "seen": seen,
        "stalls": stalls,
        "delays": delays,
        "missed": len(stalls) - len(seen_stalls),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmu", type=Path, default=DEFAULT_FMU)
    p.add_argument("--t-end", type=float, default=0.02)
    p.add_argument("--step", type=float, default=1e-3)
    a = p.parse_args()
    r = compare(a.fmu, a.t_end, a.step)
    print(f"{len(r['events'])} events in {a.t_end * 1e3:g} ms (the FMU counts {r['count']}), "
          f"communication step {a.step * 1e3:g} ms:")
    for t, m in r["events"]:
        print(f"  t = {t * 1e3:9.5f} ms  now {MODE.get(m, m)}")
    if r["stalls"] and r["delays"]:
        print(f"{len(r['stalls'])} stalls: the event-mode master reacts to each at its time; the grid "
              f"master never sees {r['missed']} of them (stuck and slipping again inside one step) "
              f"and learns of the other {len(r['delays'])} {min(r['delays']) * 1e6:.0f} to "
              f"{max(r['delays']) * 1e6:.0f} us late")


if __name__ == "__main__":
    main()
