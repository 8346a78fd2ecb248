//! Fuzz target: random call sequences through the 34 exported `fmi2*` C functions (linked from
//! the crate's rlib, the same code as the packaged `.so`), on two instance slots, with FMU-state
//! pointers that are live, freed, foreign or junk, serialized buffers that are intact, truncated,
//! bit-flipped or of another model, and values that are NaN/±Inf/huge.
//!
//! The input is a byte program: one opcode byte per call (the function: its row of the
//! standard's table, `leadscrew_testkit::fmi2::TABLE`), then the bytes its arguments need
//! (missing bytes read as 0). An oracle follows the state machine of the standard
//! (`leadscrew_testkit::fmi2`, with the FMU's declared deviations) and checks after every call:
//! - a call the table forbids returns fmi2Error and logs "Illegal call sequence"; one it allows
//!   never logs that, and the state afterwards is what the standard gives for its status;
//! - FMU-state functions succeed exactly for live snapshots of the same instance; a damaged or
//!   foreign serialized state never deserializes;
//! - no call panics inside the FMU (its panic guard would log "internal error": the logger
//!   aborts then, which libFuzzer reports as a crash), and every logged message has its '%'
//!   escaped.
//!
//! Run (stable toolchain; RUSTC_BOOTSTRAP=1 lets cargo-fuzz's -Z flags through):
//!
//! ```sh
//! cd tests/fuzz
//! mkdir -p corpus/call_sequence && cp seeds/call_sequence/* corpus/call_sequence/
//! RUSTC_BOOTSTRAP=1 nice cargo fuzz run --fuzz-dir . call_sequence corpus/call_sequence \
//!     -- -max_total_time=600 -timeout=10 -max_len=512
//! ```
#![no_main]

use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::ptr;

// The 34 functions are the rlib's, linked (`ffi::linked` declares them): the very code the
// fuzzer instruments.
use leadscrew_fmu as _;
use leadscrew_models::ModelKind;
use leadscrew_testkit::ffi::linked::*;
use leadscrew_testkit::ffi::{self, Callbacks, Comp, FmuState, Vr, DISCARD, ERROR, OK, WARNING};
use leadscrew_testkit::fmi2::{
    expected_after, expected_after_forbidden, Func, Recorded, State, TABLE,
};
use libfuzzer_sys::fuzz_target;

// ----------------------------------------------------------------------------------- logging

thread_local! {
    /// Messages logged since the last `take_log`.
    static LOG: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

extern "C" fn logger(
    _env: *mut c_void,
    _name: *const c_char,
    _status: c_int,
    _category: *const c_char,
    message: *const c_char,
) {
    if message.is_null() {
        std::process::abort();
    }
    // SAFETY: the FMU passes a NUL-terminated string.
    let m = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    if m.contains("internal error") {
        eprintln!("panic inside the FMU: {m}");
        std::process::abort();
    }
    if m.replace("%%", "").contains('%') {
        eprintln!("unescaped '%' in a logged format: {m}");
        std::process::abort();
    }
    LOG.with(|l| l.borrow_mut().push(m));
}

fn take_log() -> Vec<String> {
    LOG.with(|l| std::mem::take(&mut *l.borrow_mut()))
}

// -------------------------------------------------------------------------------- the program

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.u8() as usize % items.len()]
    }
}

const REALS: [f64; 16] = [
    0.0,
    1.0,
    -1.0,
    2.0,
    -50.0,
    1e-3,
    0.5,
    1e6,
    -1e6,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    5e-324,
    1e-20,
    100.0,
];
const INTS: [c_int; 8] = [0, 1, 2, 3, -1, 4, c_int::MAX, c_int::MIN];
const STEPS: [f64; 10] = [
    1e-3,
    1e-2,
    1e-4,
    0.0,
    -1e-3,
    f64::NAN,
    f64::INFINITY,
    1e-12,
    0.05,
    2e-3,
];

struct Slot {
    c: Comp,
    kind: ModelKind,
    state: State,
    /// Whether the instance has left initialization mode since it was instantiated or reset (the
    /// FMU restores an initialized snapshot to stepComplete: `fmi2::Deviation`)
    initialized: bool,
    /// Whether it was given a logger (else the log checks are skipped)
    logged: bool,
}

struct Snap {
    slot: usize,
    p: FmuState,
    /// The state it was recorded in, and whether the instance was initialized then
    recorded: Recorded,
}

struct Buffer {
    bytes: Vec<u8>,
    kind: ModelKind,
    recorded: Recorded,
}

#[derive(Default)]
struct World {
    slots: [Option<Slot>; 2],
    snaps: Vec<Snap>,
    dead: Vec<FmuState>,
    buffers: Vec<Buffer>,
    junk: u64,
}

const NAMES: [&CStr; 4] = [c"inst", c"in%s%n%%st", c"", c"x"];
const RESOURCES: [Option<&CStr>; 6] = [
    None,
    Some(c"file:///tmp/fmu/resources/"),
    Some(c"file:/tmp/fmu/resources"),
    Some(c"file:///tmp/a%20b/res%25"),
    Some(c"http://example.invalid/"),
    Some(c""),
];
const CATEGORIES: [&CStr; 5] = [
    c"logEvents",
    c"logCalls",
    c"logStatusError",
    c"logStatusWarning",
    c"log%sBogus",
];

fn vr_for(kind: ModelKind, b: &mut Bytes) -> Vr {
    let sel = b.u8();
    match sel % 8 {
        0 => [0, 9999, u32::MAX, 1000][(sel / 8) as usize % 4],
        _ => {
            let vars: Vec<_> = kind.variables().collect();
            vars[b.u8() as usize % vars.len()].vr
        }
    }
}

/// The status an FMU-state call must return, given whether the state machine allows it.
fn check_status(
    func: Func,
    state: State,
    status: c_int,
    log: &[String],
    logged: bool,
    want: Option<c_int>,
) {
    let illegal = log.iter().any(|m| m.contains("Illegal call sequence"));
    if func.allowed_in(state) {
        assert!(!illegal, "{func:?} allowed in {state:?} but: {log:?}");
        assert!(
            matches!(status, OK | WARNING | DISCARD | ERROR),
            "{func:?}: {status}"
        );
        if let Some(w) = want {
            assert_eq!(status, w, "{func:?} in {state:?}: {log:?}");
        }
    } else {
        assert_eq!(status, ERROR, "{func:?} forbidden in {state:?}");
        assert!(illegal || !logged, "{func:?} in {state:?}: {log:?}");
    }
}

impl World {
    fn live(&self, slot: usize, p: FmuState) -> Option<usize> {
        self.snaps.iter().position(|s| s.slot == slot && s.p == p)
    }

    /// A snapshot pointer to hand to slot `slot`: live (of any slot), freed, NULL or junk.
    fn pointer(&mut self, b: &mut Bytes) -> FmuState {
        let sel = b.u8() as usize;
        match sel % 4 {
            0 | 1 if !self.snaps.is_empty() => self.snaps[sel / 4 % self.snaps.len()].p,
            2 if !self.dead.is_empty() => self.dead[sel / 4 % self.dead.len()],
            3 => (&mut self.junk as *mut u64).cast(),
            _ => ptr::null_mut(),
        }
    }

    fn free_slot(&mut self, k: usize) {
        if let Some(s) = self.slots[k].take() {
            // SAFETY: a live instance, freed once.
            unsafe { fmi2FreeInstance(s.c) };
            for snap in self.snaps.iter().filter(|s| s.slot == k) {
                self.dead.push(snap.p);
            }
            self.snaps.retain(|s| s.slot != k);
        }
        take_log();
    }

    fn instantiate(&mut self, k: usize, b: &mut Bytes) {
        self.free_slot(k);
        let kind = b.pick(ModelKind::ALL);
        let name = b.pick(&NAMES);
        let res = b.pick(&RESOURCES);
        let flags = b.u8();
        let guid = std::ffi::CString::new(kind.def().guid).expect("guid");
        let bad_guid = flags & 8 != 0;
        let cb = Callbacks {
            logger: if flags & 4 != 0 {
                None
            } else {
                // fixed arguments read through the variadic type (x86_64 SysV)
                Some(ffi::as_logger(logger))
            },
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: ptr::null_mut(),
        };
        let fmu_type = if flags & 16 != 0 { 0 } else { 1 };
        // SAFETY: valid (or deliberately NULL) strings and a callback struct.
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmu_type,
                if bad_guid {
                    c"{nope%s}".as_ptr()
                } else {
                    guid.as_ptr()
                },
                res.map_or(ptr::null(), CStr::as_ptr),
                &cb,
                c_int::from(flags & 1 != 0),
                c_int::from(flags & 2 != 0),
            )
        };
        take_log();
        let should = !bad_guid && !name.is_empty();
        assert_eq!(!c.is_null(), should, "fmi2Instantiate");
        if !c.is_null() && fmu_type == 0 {
            // this target follows Co-Simulation's state table; Model Exchange call sequences are
            // the hostile harness's `me` cases (tests/hostile_harness.rs)
            // SAFETY: the instance just made.
            unsafe { fmi2FreeInstance(c) };
            take_log();
            return;
        }
        if !c.is_null() {
            self.slots[k] = Some(Slot {
                c,
                kind,
                state: State::Instantiated,
                initialized: false,
                logged: cb.logger.is_some(),
            });
        }
    }

    /// One call of the program.
    fn step(&mut self, b: &mut Bytes) {
        let op = b.u8();
        let k = usize::from(op & 0x80 != 0);
        let func = TABLE[(op & 0x7f) as usize % 34].func;
        match func {
            Func::Instantiate => return self.instantiate(k, b),
            Func::FreeInstance => return self.free_slot(k),
            Func::GetTypesPlatform | Func::GetVersion => {
                // SAFETY: static strings.
                unsafe {
                    assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()), c"default");
                    assert_eq!(CStr::from_ptr(fmi2GetVersion()), c"2.0");
                }
                return;
            }
            _ => {}
        }
        let Some(slot) = &self.slots[k] else {
            return self.instantiate(k, b);
        };
        let (c, kind, state, initialized, logged) =
            (slot.c, slot.kind, slot.state, slot.initialized, slot.logged);
        let mut reals = [0.0f64; 4];
        let mut ints = [0 as c_int; 4];
        let mut strs = [ptr::null::<c_char>(); 4];
        let n = (b.u8() % 4) as usize;
        let nulls = b.u8();
        let mut vrs = [0 as Vr; 4];
        for v in vrs.iter_mut().take(n) {
            *v = vr_for(kind, b);
        }
        let vp = if nulls & 1 != 0 {
            ptr::null()
        } else {
            vrs.as_ptr()
        };
        let null_vals = nulls & 2 != 0;
        let mut want = None;
        let mut new_initialized = initialized;
        let here = Recorded { state, initialized };
        // the snapshot fmi2SetFMUstate restores
        let mut restored = None;
        // SAFETY: every array has at least the length given (or is NULL on purpose); the
        // component is live; snapshot pointers may be stale or junk: the FMU checks its own list
        // before it dereferences one.
        let status = unsafe {
            match func {
                Func::SetDebugLogging => {
                    let cats: Vec<*const c_char> =
                        (0..n).map(|_| b.pick(&CATEGORIES).as_ptr()).collect();
                    let p = if null_vals {
                        ptr::null()
                    } else {
                        cats.as_ptr()
                    };
                    fmi2SetDebugLogging(c, c_int::from(nulls & 4 != 0), n, p)
                }
                Func::SetupExperiment => fmi2SetupExperiment(
                    c,
                    c_int::from(nulls & 4 != 0),
                    b.pick(&REALS),
                    b.pick(&REALS),
                    c_int::from(nulls & 8 != 0),
                    b.pick(&REALS),
                ),
                Func::EnterInitializationMode => fmi2EnterInitializationMode(c),
                Func::ExitInitializationMode => fmi2ExitInitializationMode(c),
                Func::Terminate => fmi2Terminate(c),
                Func::Reset => fmi2Reset(c),
                Func::GetReal => fmi2GetReal(c, vp, n, out(&mut reals, null_vals)),
                Func::GetInteger => fmi2GetInteger(c, vp, n, out(&mut ints, null_vals)),
                Func::GetBoolean => fmi2GetBoolean(c, vp, n, out(&mut ints, null_vals)),
                Func::GetString => fmi2GetString(c, vp, n, out(&mut strs, null_vals)),
                Func::SetReal => {
                    for x in reals.iter_mut() {
                        *x = b.pick(&REALS);
                    }
                    fmi2SetReal(c, vp, n, inp(&reals, null_vals))
                }
                Func::SetInteger => {
                    for x in ints.iter_mut() {
                        *x = b.pick(&INTS);
                    }
                    fmi2SetInteger(c, vp, n, inp(&ints, null_vals))
                }
                Func::SetBoolean => {
                    for x in ints.iter_mut() {
                        *x = b.pick(&INTS);
                    }
                    fmi2SetBoolean(c, vp, n, inp(&ints, null_vals))
                }
                Func::SetString => {
                    strs = [c"x".as_ptr(); 4];
                    fmi2SetString(c, vp, n, inp(&strs, null_vals))
                }
                Func::GetFMUstate => {
                    let mut p = if nulls & 4 != 0 {
                        self.pointer(b)
                    } else {
                        ptr::null_mut()
                    };
                    let before = p;
                    let live = self.live(k, p);
                    let st = if nulls & 8 != 0 {
                        fmi2GetFMUstate(c, ptr::null_mut())
                    } else {
                        fmi2GetFMUstate(c, &mut p)
                    };
                    if nulls & 8 != 0 {
                        want = Some(ERROR);
                    } else if before.is_null() {
                        want = Some(OK);
                        if st == OK && func.allowed_in(state) {
                            assert!(!p.is_null());
                            if self.snaps.len() < 8 {
                                self.snaps.push(Snap {
                                    slot: k,
                                    p,
                                    recorded: here,
                                });
                            } else {
                                // keep the pool small: free it again
                                let mut q = p;
                                assert_eq!(fmi2FreeFMUstate(c, &mut q), OK);
                            }
                        }
                    } else if let Some(i) = live {
                        want = Some(OK);
                        if st == OK {
                            self.snaps[i].recorded = here;
                        }
                    } else {
                        want = Some(ERROR);
                    }
                    st
                }
                Func::SetFMUstate => {
                    let p = self.pointer(b);
                    let live = self.live(k, p);
                    let st = fmi2SetFMUstate(c, p);
                    match live {
                        Some(i) => {
                            want = Some(OK);
                            new_initialized = self.snaps[i].recorded.initialized;
                            restored = Some(self.snaps[i].recorded);
                        }
                        None => want = Some(ERROR),
                    }
                    st
                }
                Func::FreeFMUstate => {
                    let mut p = self.pointer(b);
                    let before = p;
                    let live = self.live(k, p);
                    let st = fmi2FreeFMUstate(c, &mut p);
                    if before.is_null() {
                        want = Some(OK);
                    } else if let Some(i) = live {
                        want = Some(OK);
                        if st == OK {
                            assert!(p.is_null());
                            self.snaps.swap_remove(i);
                            if self.dead.len() < 8 {
                                self.dead.push(before);
                            }
                        }
                    } else {
                        want = Some(ERROR);
                    }
                    st
                }
                Func::SerializedFMUstateSize => {
                    let p = self.pointer(b);
                    let mut size = 0usize;
                    want = Some(if self.live(k, p).is_some() { OK } else { ERROR });
                    fmi2SerializedFMUstateSize(c, p, &mut size)
                }
                Func::SerializeFMUstate => {
                    let p = self.pointer(b);
                    let live = self.live(k, p);
                    let mut size = 0usize;
                    if live.is_some() && func.allowed_in(state) {
                        assert_eq!(fmi2SerializedFMUstateSize(c, p, &mut size), OK);
                    }
                    let short = nulls & 4 != 0 && size > 0;
                    let cap = if short {
                        size - 1 - (b.u8() as usize % size)
                    } else {
                        size
                    };
                    let mut buf = vec![0u8; cap.max(1)];
                    let st = fmi2SerializeFMUstate(c, p, buf.as_mut_ptr().cast(), cap);
                    want = Some(if live.is_some() && !short { OK } else { ERROR });
                    if st == OK && live.is_some() && !short && self.buffers.len() < 8 {
                        buf.truncate(cap);
                        self.buffers.push(Buffer {
                            bytes: buf,
                            kind,
                            recorded: self.snaps[live.unwrap_or(0)].recorded,
                        });
                    }
                    st
                }
                Func::DeSerializeFMUstate => {
                    let mut p: FmuState = ptr::null_mut();
                    if self.buffers.is_empty() {
                        let st = fmi2DeSerializeFMUstate(c, ptr::null(), 0, &mut p);
                        want = Some(ERROR); // 0 bytes: too few for a state
                        st
                    } else {
                        let i = b.u8() as usize % self.buffers.len();
                        let mut bytes = self.buffers[i].bytes.clone();
                        let damage = b.u8();
                        let at = (b.u8() as usize) << 8 | b.u8() as usize;
                        match damage % 4 {
                            0 => {}
                            1 => bytes.truncate(at % bytes.len()),
                            _ => {
                                let j = at % bytes.len();
                                bytes[j] ^= 1 << (damage % 8) | u8::from(damage.is_multiple_of(8));
                            }
                        }
                        let intact = damage.is_multiple_of(4) && self.buffers[i].kind == kind;
                        let st =
                            fmi2DeSerializeFMUstate(c, bytes.as_ptr().cast(), bytes.len(), &mut p);
                        want = Some(if intact { OK } else { ERROR });
                        if st == OK && func.allowed_in(state) {
                            let recorded = self.buffers[i].recorded;
                            if self.snaps.len() < 8 {
                                self.snaps.push(Snap {
                                    slot: k,
                                    p,
                                    recorded,
                                });
                            } else {
                                assert_eq!(fmi2FreeFMUstate(c, &mut p), OK);
                            }
                        }
                        st
                    }
                }
                Func::GetDirectionalDerivative => {
                    let dk = [1.0f64; 4];
                    fmi2GetDirectionalDerivative(c, vp, n, vp, n, dk.as_ptr(), reals.as_mut_ptr())
                }
                Func::SetRealInputDerivatives => {
                    for x in ints.iter_mut() {
                        *x = b.pick(&[1, 1, 1, 0, 2, -1]);
                    }
                    for x in reals.iter_mut() {
                        *x = b.pick(&REALS);
                    }
                    fmi2SetRealInputDerivatives(c, vp, n, ints.as_ptr(), inp(&reals, null_vals))
                }
                Func::GetRealOutputDerivatives => {
                    ints = [1; 4];
                    if nulls & 4 != 0 {
                        ints[0] = b.pick(&INTS);
                    }
                    fmi2GetRealOutputDerivatives(
                        c,
                        vp,
                        n,
                        ints.as_ptr(),
                        out(&mut reals, null_vals),
                    )
                }
                Func::DoStep => {
                    let mut t = 0.0;
                    if func.allowed_in(state) {
                        assert_eq!(fmi2GetRealStatus(c, 2, &mut t), OK);
                    }
                    let t = match b.u8() % 8 {
                        0 => f64::NAN,
                        1 => t + 1.0,
                        2 => -1.0,
                        _ => t,
                    };
                    fmi2DoStep(c, t, b.pick(&STEPS), c_int::from(nulls & 4 != 0))
                }
                Func::CancelStep => fmi2CancelStep(c),
                Func::GetStatus => fmi2GetStatus(c, b.pick(&[0, 1, 2, 3, 7, -1]), &mut ints[0]),
                Func::GetRealStatus => {
                    fmi2GetRealStatus(c, b.pick(&[0, 1, 2, 3, 7, -1]), &mut reals[0])
                }
                Func::GetIntegerStatus => {
                    fmi2GetIntegerStatus(c, b.pick(&[0, 1, 2, 3, 7, -1]), &mut ints[0])
                }
                Func::GetBooleanStatus => {
                    fmi2GetBooleanStatus(c, b.pick(&[0, 1, 2, 3, 7, -1]), &mut ints[0])
                }
                Func::GetStringStatus => {
                    fmi2GetStringStatus(c, b.pick(&[0, 1, 2, 3, 7, -1]), &mut strs[0])
                }
                Func::Instantiate
                | Func::FreeInstance
                | Func::GetTypesPlatform
                | Func::GetVersion => unreachable!(),
            }
        };
        let log = take_log();
        assert!(logged || log.is_empty(), "a NULL logger gets nothing");
        check_status(func, state, status, &log, logged, want);
        // the state afterwards
        let after = if !func.allowed_in(state) {
            expected_after_forbidden(state)
        } else {
            if matches!(status, OK | WARNING) {
                match func {
                    Func::ExitInitializationMode => new_initialized = true,
                    Func::Reset => new_initialized = false,
                    _ => {}
                }
            }
            expected_after(func, state, status, restored)
        };
        if let Some(s) = &mut self.slots[k] {
            s.state = after;
            if func.allowed_in(state) && status != ERROR {
                s.initialized = new_initialized;
            }
        }
    }
}

fn out<T>(a: &mut [T; 4], null: bool) -> *mut T {
    if null {
        ptr::null_mut()
    } else {
        a.as_mut_ptr()
    }
}

fn inp<T>(a: &[T; 4], null: bool) -> *const T {
    if null {
        ptr::null()
    } else {
        a.as_ptr()
    }
}

impl Drop for World {
    fn drop(&mut self) {
        self.free_slot(0);
        self.free_slot(1);
    }
}

fuzz_target!(|data: &[u8]| {
    let mut world = World::default();
    let mut b = Bytes(data);
    let mut calls = 0;
    while !b.0.is_empty() && calls < 200 {
        world.step(&mut b);
        calls += 1;
    }
});
