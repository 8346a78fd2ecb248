//! The floor the benchmark compares with: the basic stick-slip integrated by a minimal
//! Dormand–Prince 5(4) with events, in plain Rust, without the FMI layer, the generic kernel or
//! any of the FMU's integrator machinery (no carried stages, no restart hints, no DOP853).
//!
//! The model is that of `benches/scipy_peer.py`, ported line for line (the reduced equation
//! (5.18) in a mode: slipping in direction s on flank σ, or stuck; events for slip stop, flank
//! change and breakaway), so the floor, the FMU and the scipy peer solve the same problem. The
//! integrator is the textbook one: DOPRI5 with its embedded 4th-order error estimate, Hairer's
//! scaled RMS norm with atol = rtol · 1e-3 rad (as the peer), the step controller
//! h · clamp(0.9 err^(-1/5), 0.2, 10), first step 1e-6 s after every start and event, events
//! located by Illinois on the 4th-order dense output to 1e-15 s.

use leadscrew_testkit::oracle::{self, xi, Tustin};

/// What one run of the floor gives.
#[derive(Clone, Copy, Debug)]
pub struct FloorRun {
    pub theta: f64,
    pub omega: f64,
    pub rhs: u64,
    pub steps: u64,
    pub events: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Stick,
    /// slipping in direction s on flank sigma
    Slip(f64, f64),
}

/// The basic model (5.3) with the FMU's default parameters (the variable table's start values,
/// `leadscrew_testkit::oracle::Basic::defaults`, as the benchmark's closed forms).
struct Model {
    omega_in: f64,
    load: f64,
    r_m: f64,
    i: f64,
    m: f64,
    k: f64,
    c: f64,
    t0: f64,
    c_x: f64,
    f0: f64,
    tustin: Tustin,
    tl: f64,
    cl: f64,
    sl: f64,
    rt: f64,
}

impl Model {
    fn new(omega_in: f64, load: f64) -> Model {
        let p = oracle::Basic::defaults();
        Model {
            omega_in,
            load,
            r_m: p.r_m,
            i: p.inertia,
            m: p.m,
            k: p.k,
            c: p.c,
            t0: p.t0,
            c_x: p.c_x,
            f0: p.f0,
            tustin: p.tustin,
            tl: p.lambda.tan(),
            cl: p.lambda.cos(),
            sl: p.lambda.sin(),
            rt: p.r_m * p.lambda.tan(),
        }
    }

    /// θ̈, N and the effective inertia while slipping in direction s on flank sigma: the
    /// reduced equation (5.18) and N (5.19) corrected (docs/physics.md §4.1), in the peer's
    /// order of operations.
    fn slip_terms(&self, theta: f64, omega: f64, t: f64, s: f64, sigma: f64) -> (f64, f64, f64) {
        let (r_m, i, m, k, c, t0, c_x, f0) = (
            self.r_m, self.i, self.m, self.k, self.c, self.t0, self.c_x, self.f0,
        );
        // the thread friction at the sliding speed s v_s, the sign held by the mode (§2.4)
        let mu = self.tustin.mu_held(s * r_m * omega / self.cl);
        let mu_s = mu * s * sigma;
        let xi = xi(mu_s, self.tl);
        let i_eff = i - r_m * r_m * self.tl * xi * m;
        let th_i = self.omega_in * t;
        let num = k * (th_i - theta)
            - (c - r_m * r_m * self.tl * xi * c_x) * omega
            - r_m * xi * (self.load - f0 * s)
            - t0 * s;
        let n_num = (self.load - f0 * s) * i - i * c_x * self.rt * omega
            + m * self.rt * (k * (theta - th_i) + c * omega + t0 * s);
        let normal = n_num / ((self.cl + mu_s * self.sl) * i_eff);
        (num / i_eff, normal, i_eff)
    }

    /// The breakaway numerator for slipping from rest in direction s (with that trial's flank):
    /// the coupling torque less the breakaway torque (docs/physics.md §9, check 1 with μ(0)).
    fn breakaway(&self, theta: f64, t: f64, s: f64) -> f64 {
        let (r_m, i, m, k, t0, f0) = (self.r_m, self.i, self.m, self.k, self.t0, self.f0);
        let th_i = self.omega_in * t;
        let n_num = (self.load - f0 * s) * i + m * self.rt * (k * (theta - th_i) + t0 * s);
        let sigma = if n_num >= 0.0 { 1.0 } else { -1.0 };
        let mu_s = self.tustin.mu_coulomb * s * sigma;
        let xi = xi(mu_s, self.tl);
        k * (th_i - theta) - r_m * xi * (self.load - f0 * s) - t0 * s
    }

    fn flank_at(&self, theta: f64, omega: f64, t: f64, s: f64) -> Result<f64, String> {
        for sigma in [1.0, -1.0] {
            let (_, normal, i_eff) = self.slip_terms(theta, omega, t, s, sigma);
            if i_eff > 0.0 && normal * sigma >= 0.0 {
                return Ok(sigma);
            }
        }
        Err(format!("no consistent N at t = {t}"))
    }

    /// The mode from rest: slip forward, backward, or stick.
    fn after_rest(&self, theta: f64, t: f64) -> Result<Mode, String> {
        let ap = self.breakaway(theta, t, 1.0);
        let am = self.breakaway(theta, t, -1.0);
        if ap > 0.0 && am < 0.0 {
            return Err(format!("ambiguous breakaway at t = {t}"));
        }
        if ap > 0.0 {
            return Ok(Mode::Slip(1.0, self.flank_at(theta, 0.0, t, 1.0)?));
        }
        if am < 0.0 {
            return Ok(Mode::Slip(-1.0, self.flank_at(theta, 0.0, t, -1.0)?));
        }
        Ok(Mode::Stick)
    }

    fn rhs(&self, mode: Mode, t: f64, y: &[f64; 2]) -> [f64; 2] {
        match mode {
            Mode::Stick => [0.0, 0.0],
            Mode::Slip(s, sigma) => [y[1], self.slip_terms(y[0], y[1], t, s, sigma).0],
        }
    }

    /// The event functions of the mode (an event is a fall through zero).
    fn events(&self, mode: Mode, t: f64, y: &[f64; 2]) -> [f64; 3] {
        match mode {
            Mode::Stick => [
                -self.breakaway(y[0], t, 1.0),
                self.breakaway(y[0], t, -1.0),
                1.0,
            ],
            Mode::Slip(s, sigma) => {
                let (_, normal, i_eff) = self.slip_terms(y[0], y[1], t, s, sigma);
                [s * y[1], sigma * normal, i_eff]
            }
        }
    }
}

// Dormand–Prince 5(4) and its dense output (Hairer, Nørsett & Wanner, II.5 and II.6).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A: [[f64; 6]; 6] = [
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// The interpolant of one accepted step (contd5).
struct Dense {
    t0: f64,
    h: f64,
    r: [[f64; 2]; 5],
}

impl Dense {
    fn eval(&self, t: f64) -> [f64; 2] {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let r = &self.r;
        let mut y = [0.0; 2];
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])));
        }
        y
    }
}

/// The basic stick-slip (θ_i = ω_in t, R = load) from rest over [0, t_end] at rtol.
pub fn simulate(omega_in: f64, load: f64, rtol: f64, t_end: f64) -> Result<FloorRun, String> {
    let model = Model::new(omega_in, load);
    let atol = rtol * 1e-3;
    let mut run = FloorRun {
        theta: 0.0,
        omega: 0.0,
        rhs: 0,
        steps: 0,
        events: 0,
    };
    let (mut t, mut y) = (0.0f64, [0.0f64; 2]);
    let mut mode = model.after_rest(y[0], t)?;
    while t < t_end {
        // (re)start in `mode`
        let mut h = 1e-6f64;
        let mut k1 = model.rhs(mode, t, &y);
        run.rhs += 1;
        let mut g0 = model.events(mode, t, &y).map(|g| g.max(0.0));
        let fired = loop {
            if t >= t_end {
                break None;
            }
            let last = t + h >= t_end;
            if last {
                h = t_end - t;
            }
            let mut k = [[0.0f64; 2]; 7];
            k[0] = k1;
            for j in 1..7 {
                let mut yt = y;
                for i in 0..2 {
                    yt[i] += h * (0..j).map(|m| A[j - 1][m] * k[m][i]).sum::<f64>();
                }
                let c = [0.0, C2, C3, C4, C5, 1.0, 1.0][j];
                k[j] = model.rhs(mode, t + c * h, &yt);
            }
            run.rhs += 6;
            let mut y1 = y;
            for i in 0..2 {
                y1[i] += h * (0..6).map(|m| A[5][m] * k[m][i]).sum::<f64>();
            }
            let mut err = 0.0;
            for i in 0..2 {
                let e = h * (0..7).map(|m| E[m] * k[m][i]).sum::<f64>();
                let sc = atol + rtol * y[i].abs().max(y1[i].abs());
                err += (e / sc) * (e / sc);
            }
            let err = (err / 2.0).sqrt();
            let fac = (0.9 * err.powf(-0.2)).clamp(0.2, 10.0);
            if err.is_nan() || err > 1.0 {
                h *= if err.is_finite() { fac.min(1.0) } else { 0.5 };
                if h < 1e-15 * t.max(1.0) {
                    return Err(format!("step size below round-off at t = {t}"));
                }
                continue;
            }
            run.steps += 1;
            let t1 = if last { t_end } else { t + h };
            let g1 = model.events(mode, t1, &y1);
            if let Some(i) = (0..3).find(|&i| g0[i] >= 0.0 && g1[i] < 0.0) {
                // locate the earliest crossing on the dense output (Illinois)
                let mut dense = Dense {
                    t0: t,
                    h,
                    r: [[0.0; 2]; 5],
                };
                for c in 0..2 {
                    let ydiff = y1[c] - y[c];
                    let bspl = h * k[0][c] - ydiff;
                    dense.r[0][c] = y[c];
                    dense.r[1][c] = ydiff;
                    dense.r[2][c] = bspl;
                    dense.r[3][c] = ydiff - h * k[6][c] - bspl;
                    dense.r[4][c] = h * (0..7).map(|m| D[m] * k[m][c]).sum::<f64>();
                }
                let mut best = (t1, i);
                for j in 0..3 {
                    if !(g0[j] >= 0.0 && g1[j] < 0.0) {
                        continue;
                    }
                    let g = |tt: f64| model.events(mode, tt, &dense.eval(tt))[j];
                    let (mut a, mut fa, mut b, mut fb) = (t, g0[j], t1, g1[j]);
                    let mut side = 0;
                    while b - a > 1e-15f64.max(4.0 * f64::EPSILON * b) {
                        let c = (a * fb - b * fa) / (fb - fa);
                        let c = if c > a && c < b { c } else { 0.5 * (a + b) };
                        let fc = g(c);
                        if fc >= 0.0 {
                            a = c;
                            fa = fc;
                            if side == -1 {
                                fb *= 0.5;
                            }
                            side = -1;
                        } else {
                            b = c;
                            fb = fc;
                            if side == 1 {
                                fa *= 0.5;
                            }
                            side = 1;
                        }
                    }
                    if b < best.0 || (b == best.0 && j < best.1) {
                        best = (b, j);
                    }
                }
                t = best.0;
                y = dense.eval(t);
                break Some(best.1);
            }
            t = t1;
            y = y1;
            k1 = k[6];
            g0 = g1;
            h *= fac;
        };
        let Some(i) = fired else {
            break;
        };
        run.events += 1;
        mode = match (mode, i) {
            (Mode::Stick, 0) => Mode::Slip(1.0, model.flank_at(y[0], 0.0, t, 1.0)?),
            (Mode::Stick, _) => Mode::Slip(-1.0, model.flank_at(y[0], 0.0, t, -1.0)?),
            (Mode::Slip(..), 0) => {
                y[1] = 0.0;
                model.after_rest(y[0], t)?
            }
            (Mode::Slip(s, sigma), 1) => Mode::Slip(s, -sigma),
            _ => return Err(format!("kinematic constraint instability at t = {t}")),
        };
    }
    run.theta = y[0];
    run.omega = y[1];
    Ok(run)
}
