"""(d) FMU state through fmpy's FMU2Slave on the packaged basic model: get/set gives a
bit-identical re-run, a serialized state continues bit-identically in a fresh instance, and
corrupted bytes are rejected with fmi2Error and a log line that says why."""

from __future__ import annotations

import numpy as np
import pytest

from fmuhelp import ANTIBACKLASH, BASIC, DEMO_INPUTS, ERROR, FMICallException, Slave

H = 1e-3
N_STEPS = 20


def output_names(slave: Slave):
    reals = [v.name for v in slave.md.modelVariables if v.causality == "output" and v.type == "Real"]
    ints = [v.name for v in slave.md.modelVariables if v.causality == "output" and v.type == "Integer"]
    return reals, ints


def run(slave: Slave, n: int = N_STEPS) -> bytes:
    """n steps of H; the outputs after each step, as raw bytes (bit-exact comparison)."""
    reals, ints = output_names(slave)
    rows_r, rows_i = [], []
    for _ in range(n):
        slave.step(H)
        rows_r.append(slave.get_reals(reals))
        rows_i.append(slave.get_ints(ints))
    return np.asarray(rows_r, dtype=np.float64).tobytes() + np.asarray(rows_i, dtype=np.int64).tobytes()


@pytest.fixture
def first(unzipped):
    with Slave(unzipped[BASIC], "first") as s:
        s.initialize(**DEMO_INPUTS)
        run(s)  # 20 ms: past the first breakaway
        yield s


def test_get_set_fmu_state_repeats_bit_identically(first):
    t0 = first.time
    state = first.fmu.getFMUstate()
    a = run(first)
    first.fmu.setFMUstate(state)
    first.time = t0
    b = run(first)
    first.fmu.freeFMUstate(state)
    assert a == b, "the run after setFMUstate differs from the run after getFMUstate"
    # the stretch is not trivial: the outputs change over it
    assert len(set(np.frombuffer(a[: N_STEPS * 8 * 3], dtype=np.float64))) > 3


def test_serialized_state_continues_in_a_fresh_instance(first, unzipped):
    t0 = first.time
    state = first.fmu.getFMUstate()
    data = first.fmu.serializeFMUstate(state)
    first.fmu.freeFMUstate(state)
    assert isinstance(data, bytes) and len(data) > 0
    expected = run(first)

    with Slave(unzipped[BASIC], "second") as second:
        second.initialize()  # default start values: the state brings the inputs along
        restored = second.fmu.deSerializeFMUstate(data)
        second.fmu.setFMUstate(restored)
        second.fmu.freeFMUstate(restored)
        second.time = t0
        got = run(second)
    assert got == expected, "the fresh instance's continuation differs from the first instance's"


def corrupt_flip(data: bytes) -> bytes:
    b = bytearray(data)
    b[len(b) // 2] ^= 0xFF
    return bytes(b)


@pytest.mark.parametrize(
    "how, damage, words",
    [
        ("flipped byte", corrupt_flip, ("checksum",)),
        ("truncated to half", lambda d: d[: len(d) // 2], ("checksum", "truncated")),
        ("truncated by one byte", lambda d: d[:-1], ("checksum", "truncated")),
        ("truncated to 5 bytes", lambda d: d[:5], ("checksum", "truncated", "too few")),
    ],
)
def test_corrupted_state_is_rejected(first, unzipped, how, damage, words):
    state = first.fmu.getFMUstate()
    data = first.fmu.serializeFMUstate(state)
    first.fmu.freeFMUstate(state)
    bad = damage(data)
    assert bad != data
    with Slave(unzipped[BASIC], "victim") as s:
        s.initialize(**DEMO_INPUTS)
        with pytest.raises(FMICallException) as info:
            s.fmu.deSerializeFMUstate(bad)
        assert info.value.status == ERROR, str(info.value)
        errors = s.log.errors()
        assert any(any(w in m.lower() for w in words) for m in errors), (
            f"{how}: the log does not mention {' or '.join(words)}:\n{s.log.text()}"
        )


def test_state_of_another_model_is_rejected(first, unzipped):
    state = first.fmu.getFMUstate()
    data = first.fmu.serializeFMUstate(state)
    first.fmu.freeFMUstate(state)
    with Slave(unzipped[ANTIBACKLASH], "other") as s:
        s.initialize()
        with pytest.raises(FMICallException) as info:
            s.fmu.deSerializeFMUstate(data)
        assert info.value.status == ERROR
        assert any(BASIC in m for m in s.log.errors()), s.log.text()
