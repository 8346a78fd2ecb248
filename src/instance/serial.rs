//! The serialized FMU state (`fmi2SerializeFMUstate`): self-contained little-endian bytes.
//!
//! Layout: magic `LSFMUST\0`, format version (u32), model identifier (u16 length + UTF-8),
//! the payload (all variable values, experiment set-up, time, input derivatives, and, after
//! initialization, the integrator state, the mode, the step-size memory and the counters; for
//! Model Exchange the offsets of the zero-free event indicators, the reference event indicators,
//! the decisions at the current instant and the angle drive's jump bookkeeping; after an FMI 3.0
//! step that returned early at an event, the restart hint slot of that event), and
//! an FNV-1a 64-bit checksum of everything before it. Deserialization checks all of it before
//! it builds anything, reads nothing out of bounds, and re-validates the parameters.

use super::model_exchange::MeData;
use super::Instance;
use leadscrew_kernel::data::NG;
use leadscrew_kernel::simulation::{Simulation, SimulationState};
use leadscrew_kernel::{Mode, NY};
use leadscrew_models::values::{Values, NV};
use leadscrew_models::{defs, ModelKind};
use leadscrew_numerics::integrator::{Integrator, Stats, HINTS};

const MAGIC: &[u8; 8] = b"LSFMUST\0";
/// Format version; bump it whenever the layout or the meaning of a field changes (2: the
/// variable table gained `max_steps`; 3: the angle offset of the integrator's positions and its
/// time origin; 4: the integrator's restart hints; 5: the torque drive, with its variables, the
/// input derivative of tau_motor and the rotor's two integrator states; the end stops' state of
/// the mode, 20 restart hints, and the variables of the lead, the thread form and the end stops;
/// 6: Model Exchange's reference event indicators, decisions at the instant, and the work and
/// anchor of the angle drive's jumps; 7: the offsets of Model Exchange's zero-free indicators).
pub const VERSION: u32 = 7;

/// The tag of the optional last section: the restart hint slot of the event an FMI 3.0 step
/// returned early at (`SimulationState::restart`), one byte. A state without it (every FMI 2.0
/// state) has the layout of format 7 as it was before the section existed.
const RESTART_TAG: u8 = b'R';

/// Largest counter value a state may carry (see `from_bytes`).
const COUNTER_MAX: u64 = 1 << 62;

fn fnv1a(data: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

struct W(Vec<u8>);

impl W {
    fn f(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn i32(&mut self, x: i32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn b(&mut self, x: bool) {
        self.0.push(u8::from(x));
    }
    fn i8(&mut self, x: i8) {
        self.0.push(x as u8);
    }
}

struct R<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> R<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                format!(
                    "truncated data: needs {} bytes at offset {}, has {}",
                    n,
                    self.pos,
                    self.data.len()
                )
            })?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    fn f(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.arr()?))
    }
    fn finite(&mut self, what: &str) -> Result<f64, String> {
        let x = self.f()?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!("{what} = {x} is not finite"))
        }
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.arr()?))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.arr()?))
    }
    fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.arr()?))
    }
    fn b(&mut self) -> Result<bool, String> {
        match self.arr::<1>()?[0] {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(format!(
                "invalid boolean byte {v} at offset {}",
                self.pos - 1
            )),
        }
    }
    fn sign(&mut self, what: &str) -> Result<i8, String> {
        let v = self.arr::<1>()?[0] as i8;
        if (-1..=1).contains(&v) {
            Ok(v)
        } else {
            Err(format!("{what} = {v} is not -1, 0 or 1"))
        }
    }
}

/// Bytes of the instance.
pub fn to_bytes(inst: &Instance) -> Vec<u8> {
    let mut w = W(Vec::with_capacity(64 + NV * 13 + NY * 8 + 128));
    w.0.extend_from_slice(MAGIC);
    w.0.extend_from_slice(&VERSION.to_le_bytes());
    let id = inst.kind.def().identifier.as_bytes();
    w.0.extend_from_slice(&(id.len() as u16).to_le_bytes());
    w.0.extend_from_slice(id);
    for x in inst.values.real {
        w.f(x);
    }
    for x in inst.values.int {
        w.i32(x);
    }
    for x in inst.values.boolean {
        w.b(x);
    }
    w.f(inst.tolerance);
    w.f(inst.start_time);
    w.b(inst.stop_time.is_some());
    w.f(inst.stop_time.unwrap_or(0.0));
    w.f(inst.time);
    w.b(inst.initialized);
    for x in inst.input_der {
        w.f(x);
    }
    for x in inst.input_der_set {
        w.b(x);
    }
    w.f(inst.theta_i);
    w.b(inst.sim.is_some());
    if let Some(sim) = &inst.sim {
        let st = sim.state();
        for x in st.y {
            w.f(x);
        }
        let m = &st.mode;
        for x in m.slip {
            w.i8(x);
        }
        w.i8(m.flank);
        w.i8(m.side);
        w.0.push(m.implied);
        w.i8(m.stop);
        w.f(st.integ.h);
        w.f(st.integ.err_old);
        for h in st.integ.hints {
            w.f(h);
        }
        let s = st.integ.stats;
        for x in [s.rhs, s.steps, s.rejected, s.event_evals] {
            w.u64(x);
        }
        w.f(st.t);
        w.u64(st.events);
        w.b(st.fresh);
        w.f(st.offset);
        for (a, l) in st.anchors {
            w.f(a);
            w.f(l);
        }
        w.f(st.t_origin);
        w.f(st.tau);
    }
    w.b(inst.me.is_some());
    if let Some(me) = &inst.me {
        for x in me.ind.offset {
            w.f(x);
        }
        for x in me.ind.reference {
            w.f(x);
        }
        w.u64(u64::from(me.decisions));
        w.f(me.jump_work);
        w.f(me.anchor.0);
        w.f(me.anchor.1);
    }
    if let Some(slot) = inst.sim.as_ref().and_then(|s| s.state().restart) {
        // (only after an FMI 3.0 step that returned early at an event: FMI 2.0's states never
        // have this section, so their bytes are those of before it existed)
        w.0.push(RESTART_TAG);
        w.0.push(slot as u8);
    }
    let sum = fnv1a(&w.0);
    w.u64(sum);
    w.0
}

/// The instance of `kind` from bytes; every problem is named in the error.
pub fn from_bytes(kind: ModelKind, bytes: &[u8]) -> Result<Instance, String> {
    if bytes.len() < MAGIC.len() + 4 + 2 + 8 {
        return Err(format!(
            "{} bytes are too few for an FMU state",
            bytes.len()
        ));
    }
    if &bytes[..8] != MAGIC {
        return Err("not an FMU state of leadscrew-fmu (wrong magic number)".into());
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    let mut r = R { data: body, pos: 8 };
    let version = r.u32()?;
    if version != VERSION {
        return Err(format!(
            "format version {version}, this FMU reads version {VERSION}"
        ));
    }
    let n = u16::from_le_bytes(r.arr()?) as usize;
    let id = r.take(n)?;
    let want = kind.def().identifier;
    if id != want.as_bytes() {
        return Err(format!(
            "the state is of model {:?}, this instance is {want}",
            String::from_utf8_lossy(id)
        ));
    }
    let mut sum = [0u8; 8];
    sum.copy_from_slice(tail);
    if u64::from_le_bytes(sum) != fnv1a(body) {
        return Err("checksum mismatch: the data is corrupt".into());
    }
    let mut inst = Instance::new(kind);
    let mut values = Values {
        real: [0.0; NV],
        int: [0; NV],
        boolean: [false; NV],
    };
    for x in values.real.iter_mut() {
        *x = r.f()?;
    }
    for x in values.int.iter_mut() {
        *x = r.i32()?;
    }
    for x in values.boolean.iter_mut() {
        *x = r.b()?;
    }
    for v in kind.variables() {
        let x = values.real[v.vr as usize];
        if !x.is_finite() {
            return Err(format!("variable {} = {x} is not finite", v.name));
        }
    }
    inst.values = values;
    inst.tolerance = r.finite("tolerance")?;
    if !(super::MIN_TOLERANCE..=super::MAX_TOLERANCE).contains(&inst.tolerance) {
        return Err(format!("tolerance = {} is out of range", inst.tolerance));
    }
    inst.start_time = r.finite("startTime")?;
    let has_stop = r.b()?;
    let stop = r.f()?;
    if has_stop && !(stop.is_finite() && stop >= inst.start_time) {
        return Err(format!(
            "stopTime = {stop} is not finite or before startTime = {}",
            inst.start_time
        ));
    }
    inst.stop_time = if has_stop { Some(stop) } else { None };
    inst.time = r.finite("time")?;
    inst.initialized = r.b()?;
    for x in inst.input_der.iter_mut() {
        *x = r.finite("input derivative")?;
    }
    for x in inst.input_der_set.iter_mut() {
        *x = r.b()?;
    }
    inst.theta_i = r.finite("theta_i")?;
    let has_sim = r.b()?;
    if has_sim != inst.initialized {
        return Err(
            "inconsistent state: simulation present without initialization or vice versa".into(),
        );
    }
    if has_sim {
        let mut y = [0.0; NY];
        for x in y.iter_mut() {
            *x = r.finite("integrator state")?;
        }
        let mut mode = Mode {
            slip: [0; NG],
            flank: 0,
            side: 0,
            implied: 0,
            stop: 0,
        };
        for x in mode.slip.iter_mut() {
            *x = r.sign("slip mode")?;
        }
        mode.flank = r.sign("flank")?;
        mode.side = r.sign("contact side")?;
        mode.implied = r.arr::<1>()?[0];
        if mode.implied >= 1 << NG {
            return Err(format!(
                "implied-stick mask {} is out of range",
                mode.implied
            ));
        }
        mode.stop = r.arr::<1>()?[0] as i8;
        if !(-2..=2).contains(&mode.stop) {
            return Err(format!(
                "end stop state {} is not -2, -1, 0, 1 or 2",
                mode.stop
            ));
        }
        let mut integ = Integrator {
            h: r.finite("step size")?,
            err_old: r.finite("error norm")?,
            hints: [0.0; HINTS],
            stats: Stats::default(),
        };
        for h in &mut integ.hints {
            *h = r.finite("restart hint")?;
            // a negative hint would be a negative first step (0 means none)
            if *h < 0.0 {
                return Err(format!("restart hint {h} is negative"));
            }
        }
        if integ.h < 0.0 {
            return Err(format!("step size {} is negative", integ.h));
        }
        // The controller takes err_old^0.04: a negative one is NaN, and a NaN step never ends.
        if integ.err_old < 0.0 {
            return Err(format!("error norm {} is negative", integ.err_old));
        }
        integ.stats = Stats {
            rhs: r.u64()?,
            steps: r.u64()?,
            rejected: r.u64()?,
            event_evals: r.u64()?,
        };
        let t = r.finite("simulation time")?;
        // The instance's time is the simulation's (a step that fails ends both at the last
        // time reached): a state whose two times differ does not say where the FMU is.
        if t != inst.time {
            return Err(format!(
                "simulation time {t} s is not the instance's time {} s",
                inst.time
            ));
        }
        let events = r.u64()?;
        // The counters only grow by small amounts per step: anything near the top of u64 is
        // not a state this FMU wrote (2^62 steps take millennia), and would overflow.
        let s = integ.stats;
        for (name, x) in [
            ("RHS evaluations", s.rhs),
            ("integrator steps", s.steps),
            ("rejected steps", s.rejected),
            ("event evaluations", s.event_evals),
            ("events", events),
        ] {
            if x > COUNTER_MAX {
                return Err(format!("counter of {name} = {x} is beyond 2^62"));
            }
        }
        let fresh = r.b()?;
        let offset = r.finite("angle offset")?;
        if offset.fract() != 0.0 {
            return Err(format!(
                "angle offset {offset} is not a whole number of radians"
            ));
        }
        let mut anchors = [(0.0, 0.0); 2];
        for (a, l) in anchors.iter_mut() {
            // NaN: no anchor yet
            *a = r.f()?;
            *l = r.f()?;
            if a.is_nan() != l.is_nan() || a.is_infinite() || l.is_infinite() {
                return Err(format!(
                    "angle anchor ({a}, {l}) is not a pair of finite numbers"
                ));
            }
        }
        let t_origin = r.finite("time origin")?;
        let tau = r.finite("time since the origin")?;
        if (t_origin + tau - t).abs() > 8.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(format!(
                "time origin {t_origin} s + time since the origin {tau} s is not the simulation time {t} s"
            ));
        }
        let md = defs::build(kind, &inst.values)?;
        if md.stops.is_none() && mode.stop != 0 {
            return Err(format!(
                "end stop state {} in a model without end stops",
                mode.stop
            ));
        }
        inst.flank_factor = defs::calculated(&inst.values)?.flank_factor;
        for g in md.ng..NG {
            if mode.slip[g] != 0 {
                return Err(format!(
                    "slip mode of friction group {g}, which the model does not have"
                ));
            }
        }
        let exc = inst.excitation(t);
        let state = SimulationState {
            t,
            y,
            mode,
            integ,
            events,
            fresh,
            offset,
            anchors,
            t_origin,
            tau,
            restart: None,
        };
        let mut sim = Simulation::from_state(md, state, &exc);
        if inst.event_logging {
            sim.set_event_log(true);
        }
        inst.sim = Some(sim);
    }
    if r.b()? {
        let mut me = MeData::default();
        for x in me.ind.offset.iter_mut() {
            *x = r.finite("offset of a zero-free event indicator")?;
        }
        for x in me.ind.reference.iter_mut() {
            *x = r.f()?;
            if x.is_nan() {
                return Err("reference event indicator is NaN".into());
            }
        }
        let decisions = r.u64()?;
        // one past the Zeno limit is the most an instance reaches (the next decision fails)
        if decisions > u64::from(leadscrew_kernel::simulation::ZENO_LIMIT) + 1 {
            return Err(format!(
                "{decisions} mode decisions at one instant are beyond the Zeno limit"
            ));
        }
        me.decisions = decisions as u32;
        me.jump_work = r.finite("input work of the angle jumps")?;
        me.anchor = (r.finite("anchor time")?, r.finite("anchor angle")?);
        inst.me = Some(me);
    }
    if r.pos < body.len() && body[r.pos] == RESTART_TAG {
        r.pos += 1;
        let slot = r.arr::<1>()?[0] as usize;
        if slot >= HINTS {
            return Err(format!(
                "restart hint slot {slot} is out of range (fewer than {HINTS})"
            ));
        }
        let Some(sim) = inst.sim.as_mut() else {
            return Err("a restart hint without a simulation".into());
        };
        sim.set_restart(Some(slot));
    }
    if r.pos != body.len() {
        return Err(format!(
            "{} bytes left over after the state",
            body.len() - r.pos
        ));
    }
    Ok(inst)
}
