#!/usr/bin/env python3
"""Writes the call-sequence seeds of the fuzz target `call_sequence` (see the byte format in
fuzz_targets/call_sequence.rs): opcode = row of STATE_TABLE (| 0x80 for the second instance
slot), then the bytes of its arguments. Run from tests/fuzz: python3 seeds/make_call_sequences.py
"""
import os

F = dict(types=0, version=1, debug=2, inst=3, free=4, setup=5, enter=6, exit=7, term=8,
         reset=9, getr=10, geti=11, getb=12, gets=13, setr=14, seti=15, setb=16, sets=17,
         getst=18, setst=19, freest=20, size=21, ser=22, deser=23, dird=24, setder=25,
         getder=26, step=27, cancel=28, status=29, rstatus=30)


def inst(kind, slot=0, name=0, res=1, flags=0):
    return [F['inst'] | slot, kind, name, res, flags]


def call(f, n=0, nulls=0, extra=(), slot=0):
    return [F[f] | slot, n, nulls, *extra]


def init(slot=0):
    # setup(tol=1e-3 defined, t0=0, stop=100 defined), enter, omega_in=2 (vr 21 via table
    # index is model-dependent: use a raw selection), exit
    return (call('setup', 0, 12, (5, 0, 15), slot) + call('enter', slot=slot)
            + call('exit', slot=slot))


def steps(k, slot=0, h=0):
    out = []
    for _ in range(k):
        out += call('step', 0, 0, (3, h), slot)
    return out


seeds = {
    # the normal life of one instance, with a snapshot round trip
    'life-basic': inst(0) + init() + steps(5) + call('getst') + call('ser', 0, 0, (0,))
    + call('deser', 0, 0, (0, 0, 0, 0)) + steps(2) + call('setst', 0, 0, (0,))
    + steps(2) + call('term') + call('reset'),
    # every model once, values read in every phase
    'models': sum((inst(k) + call('getr', 3, 0, (1, 1, 2, 5, 3, 9))
                   + init() + call('geti', 2, 0, (1, 3, 1, 7)) + steps(1)
                   + call('getb', 1, 0, (1, 4)) for k in range(7)), []),
    # two instances, foreign snapshots and damaged buffers
    'two': inst(0) + inst(3, 0x80) + init() + init(0x80) + call('getst') + call('getst', slot=0x80)
    + call('ser', 0, 0, (0,)) + call('deser', 0, 0, (0, 1, 0, 9), 0x80)
    + call('deser', 0, 0, (0, 2, 1, 3)) + call('setst', 0, 0, (4,), 0x80) + call('reset', slot=0x80)
    + call('freest', 0, 0, (0,)) + call('setst', 0, 0, (2,)) + call('reset'),
    # illegal calls everywhere, bad numbers
    'illegal': inst(1, name=1, res=3, flags=3) + call('step', 0, 0, (3, 0)) + call('exit')
    + call('setr', 1, 0, (1, 0, 9)) + call('reset') + call('setup', 0, 4, (14, 0, 0))
    + call('enter') + call('setr', 2, 0, (1, 1, 1, 2, 10, 11)) + call('exit') + call('reset')
    + init() + call('step', 0, 0, (0, 0)) + call('reset') + init() + call('step', 0, 0, (3, 4))
    + call('reset') + init() + call('cancel') + call('status', 0, 0, (0,))
    + call('rstatus', 0, 0, (2,)) + call('term') + call('step', 0, 0, (3, 0)),
    # the torque drive (drive = 3, vr index 14 of the basic model's variables; tau_motor 34,
    # theta_motor 35, omega_motor 36): the rotor through steps and a snapshot round trip
    'torque': inst(0) + call('seti', 1, 0, (1, 14, 3)) + call('setr', 1, 0, (1, 17, 3))
    + init() + call('setr', 1, 0, (1, 34, 6)) + steps(5) + call('getr', 2, 0, (1, 35, 1, 36))
    + call('getst') + call('ser', 0, 0, (0,)) + call('deser', 0, 0, (0, 0, 0, 0)) + steps(2)
    + call('setst', 0, 0, (0,)) + steps(2) + call('getr', 2, 0, (1, 35, 1, 36)) + call('term'),
    # logging on and off, '%' in names and categories
    'logging': inst(2, name=1, flags=2) + call('debug', 2, 4, (0, 4)) + call('debug', 1, 4, (1,))
    + init() + steps(3) + call('debug', 0, 0) + steps(3) + call('free'),
}

os.makedirs('seeds/call_sequence', exist_ok=True)
for name, prog in seeds.items():
    with open(f'seeds/call_sequence/{name}.bin', 'wb') as f:
        f.write(bytes(b & 0xff for b in prog))
