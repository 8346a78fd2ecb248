//! The generic kernel's accelerations against reduced equations derived by hand (Newton's law on
//! each body with N eliminated), at random slipping states: (5.18) for 5.3 (docs/physics.md
//! §4.1), the reduced equation of 5.4 from docs/physics.md §4.2, (5.44)/(5.45) as corrected in docs/physics.md §4.7
//! and §10.3 for 5.8, and the two-equation form of 5.6 derived in the comments below.

use leadscrew_kernel::{Excitation, Kernel, Mode, NY};
use leadscrew_models::values::Values;
use leadscrew_models::{defs, vr, ModelKind};

/// A small deterministic generator (xorshift), so that failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn mu(v: f64) -> f64 {
    0.2 + 0.08 * ((-v.abs() / 0.005).exp() - 1.0) + 0.002 * v.abs()
}

fn xi(mu_s: f64, tl: f64) -> f64 {
    (mu_s - tl) / (1.0 + mu_s * tl)
}

/// Solves the kernel in the slipping mode with the consistent flank; returns (p̈, N, flank).
fn kernel_slip(k: &Kernel, y: &[f64; NY], slip: [i8; 3], exc: &Excitation) -> ([f64; 3], f64, i8) {
    for flank in [1i8, -1] {
        let m = Mode {
            slip,
            flank,
            side: 0,
            implied: 0,
            stop: 0,
        };
        let s = k.solve(0.0, y, &m, exc);
        if f64::from(flank) * s.normal > 0.0 {
            return (s.pdd, s.normal, flank);
        }
    }
    panic!("no consistent flank at {y:?}");
}

struct Setup {
    k: Kernel,
    r_m: f64,
    tl: f64,
    cl: f64,
}

fn setup(kind: ModelKind, tweak: &[(u32, f64)]) -> Setup {
    let mut v = Values::start(kind);
    for &(r, x) in tweak {
        v.real[r as usize] = x;
    }
    let md = defs::build(kind, &v).expect("valid parameters");
    // λ = atan(|l| / (2π r_m)) (docs/physics.md §11.1)
    let lambda = (v.real[vr::LEAD as usize].abs()
        / (2.0 * std::f64::consts::PI * v.real[vr::R_M as usize]))
        .atan();
    Setup {
        k: Kernel::new(md),
        r_m: v.real[vr::R_M as usize],
        tl: lambda.tan(),
        cl: lambda.cos(),
    }
}

#[test]
fn basic_model_matches_5_18() {
    let s = setup(ModelKind::Basic, &[]);
    let (i_, m, k, c, c_x, t0, f0) = (2e-6, 5.0, 100.0, 1e-4, 10.0, 0.005, 2.0);
    let mut rng = Rng(0x1234_5678);
    for _ in 0..200 {
        let (th, w, th_i, load) = (
            rng.range(-1.0, 1.0),
            rng.range(-30.0, 30.0),
            rng.range(-1.0, 1.0),
            rng.range(-80.0, 80.0),
        );
        let sg = if w > 0.0 { 1i8 } else { -1 };
        let mut y = [0.0; NY];
        y[0] = th;
        y[1] = w;
        let exc = Excitation {
            t0: 0.0,
            theta: [th_i, 0.0, 0.0],
            load: [load, 0.0],
            torque: [0.0; 2],
        };
        let (pdd, n, _) = kernel_slip(&s.k, &y, [sg, 0, 0], &exc);
        let v_s = s.r_m * w / s.cl;
        let mu_s = mu(v_s) * (v_s * n).signum();
        let x = xi(mu_s, s.tl);
        let sf = f64::from(sg);
        let rhs = k * th_i
            - k * th
            - (c - s.r_m * s.r_m * s.tl * x * c_x) * w
            - s.r_m * x * (load - f0 * sf)
            - t0 * sf;
        let acc = rhs / (i_ - s.r_m * s.r_m * s.tl * x * m);
        assert!(
            (pdd[0] - acc).abs() <= 1e-9 * acc.abs().max(1.0),
            "theta'' {} vs (5.18) {acc}",
            pdd[0]
        );
    }
}

#[test]
fn antibacklash_matches_reduced_form() {
    // (I − r_m² tan λ ξ1 m) θ̈ + kθ + (c − r_m² tan λ ξ1 c_x) θ̇
    //     = kθ_i − r_m ξ1 (R − F0 s) − T0 s − r_m (ξ1 + ξ2) P
    let s = setup(ModelKind::Antibacklash, &[(vr::DELTA_N, 1e-2)]);
    let p = 1e5 * 1e-2;
    let (i_, m, k, c, c_x, t0, f0) = (2e-6, 5.0, 100.0, 1e-4, 10.0, 0.005, 2.0);
    let mut rng = Rng(0xdead_beef);
    let mut checked = 0;
    for _ in 0..200 {
        let (th, w, th_i, load) = (
            rng.range(-0.1, 0.1),
            rng.range(-30.0, 30.0),
            rng.range(-0.1, 0.1),
            rng.range(-500.0, 500.0),
        );
        let sg = if w > 0.0 { 1i8 } else { -1 };
        let mut y = [0.0; NY];
        y[0] = th;
        y[1] = w;
        let exc = Excitation {
            t0: 0.0,
            theta: [th_i, 0.0, 0.0],
            load: [load, 0.0],
            torque: [0.0; 2],
        };
        let m1 = Mode {
            slip: [sg, 0, 0],
            flank: 1,
            side: 0,
            implied: 0,
            stop: 0,
        };
        let sol = s.k.solve(0.0, &y, &m1, &exc);
        if sol.normal <= 0.0 {
            continue; // outside the model's domain (N1 > 0)
        }
        checked += 1;
        let v_s = s.r_m * w / s.cl;
        let sf = f64::from(sg);
        let mu_s = mu(v_s) * sf; // sgn(v_s N1), N1 > 0
        let x1 = xi(mu_s, s.tl);
        let x2 = (mu_s + s.tl) / (1.0 - mu_s * s.tl);
        let rhs = k * th_i
            - k * th
            - (c - s.r_m * s.r_m * s.tl * x1 * c_x) * w
            - s.r_m * x1 * (load - f0 * sf)
            - t0 * sf
            - s.r_m * (x1 + x2) * p;
        let acc = rhs / (i_ - s.r_m * s.r_m * s.tl * x1 * m);
        assert!(
            (sol.pdd[0] - acc).abs() <= 1e-9 * acc.abs().max(1.0),
            "theta'' {} vs reduced {acc}",
            sol.pdd[0]
        );
        // N2 = P / (cos λ − μ s sin λ)
        let n2 = p / (s.cl - mu_s * s.tl * s.cl);
        assert!((sol.n2 - n2).abs() <= 1e-12 * n2);
    }
    assert!(checked > 50);
}

#[test]
fn support_compliance_matches_two_equation_form() {
    // Rigid threads, screw axially on k1, c1 (5.6); x = r_m tan λ θ + x1 (ℓ = r_m tan λ).
    // Eliminating N from the nut's equation, (cos λ + μ_s sin λ) N = R − c_x ẋ − F0 s_x − m ẍ, gives
    //   (I − r_m ξ m ℓ) θ̈ − r_m ξ m ẍ1 = k(θ_i − θ) − c θ̇ − T0 s − r_m ξ (R − c_x ẋ − F0 s_x)
    //   m ℓ θ̈ + (m + m1) ẍ1          = −k1 x1 − c1 ẋ1 + R − c_x ẋ − F0 s_x
    let s = setup(ModelKind::SupportCompliance, &[]);
    let (i_, m, m1, k, c, c_x, t0, f0, k1, c1) =
        (2e-6, 5.0, 0.5, 100.0, 1e-4, 10.0, 0.005, 2.0, 1e8, 200.0);
    let l = s.r_m * s.tl;
    let mut rng = Rng(0x5eed);
    for _ in 0..200 {
        let (th, w, x1, v1, th_i, load) = (
            rng.range(-1.0, 1.0),
            rng.range(-30.0, 30.0),
            rng.range(-1e-6, 1e-6),
            rng.range(-1e-3, 1e-3),
            rng.range(-1.0, 1.0),
            rng.range(-80.0, 80.0),
        );
        let xd = l * w + v1;
        let (sg, sx) = (
            if w > 0.0 { 1i8 } else { -1 },
            if xd > 0.0 { 1i8 } else { -1 },
        );
        // groups: threads + supports (θ̇), nut bearing (ẋ)
        let y = {
            let mut y = [0.0; NY];
            y[0] = th;
            y[1] = x1;
            y[2] = w;
            y[3] = v1;
            y
        };
        let gk = &s.k.md;
        let g_nut = gk.group_of[2];
        let g_thr = gk.group_of[0];
        assert_eq!(
            gk.group_of[1], g_thr,
            "threads and supports slip together in 5.6"
        );
        let mut slip = [0i8; 3];
        slip[g_thr] = sg;
        slip[g_nut] = sx * gk.alpha[2].signum() as i8;
        let exc = Excitation {
            t0: 0.0,
            theta: [th_i, 0.0, 0.0],
            load: [load, 0.0],
            torque: [0.0; 2],
        };
        let (pdd, n, _) = kernel_slip(&s.k, &y, slip, &exc);
        let v_s = s.r_m * w / s.cl;
        let mu_s = mu(v_s) * (v_s * n).signum();
        let x = xi(mu_s, s.tl);
        let (sf, sxf) = (f64::from(sg), f64::from(sx));
        let a = [[i_ - s.r_m * x * m * l, -s.r_m * x * m], [m * l, m + m1]];
        let b = [
            k * (th_i - th) - c * w - t0 * sf - s.r_m * x * (load - c_x * xd - f0 * sxf),
            -k1 * x1 - c1 * v1 + load - c_x * xd - f0 * sxf,
        ];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let thdd = (b[0] * a[1][1] - a[0][1] * b[1]) / det;
        let x1dd = (a[0][0] * b[1] - a[1][0] * b[0]) / det;
        assert!(
            (pdd[0] - thdd).abs() <= 1e-8 * thdd.abs().max(1.0),
            "theta'' {} vs {thdd}",
            pdd[0]
        );
        assert!(
            (pdd[1] - x1dd).abs() <= 1e-8 * x1dd.abs().max(1e-3),
            "x1'' {} vs {x1dd}",
            pdd[1]
        );
    }
}

#[test]
fn nut_compliance_matches_corrected_5_44_5_45() {
    // (I − ξ m r_m² tan λ) θ̈ + ξ m r_m² tan λ θ̈2 = k(θ_i − θ) − cθ̇ − r_m ξ (R − F0 sgn ẋ) − T0 sgn θ̇
    // (I2 − ξ m r_m² tan λ) θ̈2 + ξ m r_m² tan λ θ̈ = −k2 θ2 − c2 θ̇2 + r_m ξ (R − F0 sgn ẋ)
    // with ẋ = r_m tan λ (θ̇ − θ̇2); these forms drop c_x (docs/physics.md §3.1), so it is zero
    // here.
    let s = setup(ModelKind::NutCompliance, &[(vr::C_X, 0.0)]);
    let (i_, i2, m, k, c, t0, f0, k2, c2) = (2e-6, 1e-5, 5.0, 100.0, 1e-4, 0.005, 2.0, 1e4, 0.1);
    let mut rng = Rng(0xabcdef);
    for _ in 0..200 {
        let (th, w, th2, w2, th_i, load) = (
            rng.range(-1.0, 1.0),
            rng.range(-30.0, 30.0),
            rng.range(-1e-3, 1e-3),
            rng.range(-5.0, 5.0),
            rng.range(-1.0, 1.0),
            rng.range(-80.0, 80.0),
        );
        let y = {
            let mut y = [0.0; NY];
            y[0] = th;
            y[1] = th2;
            y[2] = w;
            y[3] = w2;
            y
        };
        let gk = &s.k.md;
        let g_thr = gk.group_of[0];
        let g_sup = gk.group_of[1];
        assert_eq!(
            gk.group_of[2], g_thr,
            "threads and nut bearing slip together in 5.8"
        );
        let rel = w - w2;
        let mut slip = [0i8; 3];
        slip[g_thr] = if rel * gk.alpha[0] > 0.0 { 1 } else { -1 };
        slip[g_sup] = if w * gk.alpha[1] > 0.0 { 1 } else { -1 };
        let exc = Excitation {
            t0: 0.0,
            theta: [th_i, 0.0, 0.0],
            load: [load, 0.0],
            torque: [0.0; 2],
        };
        let (pdd, n, _) = kernel_slip(&s.k, &y, slip, &exc);
        let v_s = s.r_m * rel / s.cl;
        let mu_s = mu(v_s) * (v_s * n).signum();
        let x = xi(mu_s, s.tl);
        let e = x * m * s.r_m * s.r_m * s.tl;
        let sx = rel.signum(); // sgn ẋ
        let a = [[i_ - e, e], [e, i2 - e]];
        let b = [
            k * (th_i - th) - c * w - s.r_m * x * (load - f0 * sx) - t0 * w.signum(),
            -k2 * th2 - c2 * w2 + s.r_m * x * (load - f0 * sx),
        ];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let thdd = (b[0] * a[1][1] - a[0][1] * b[1]) / det;
        let th2dd = (a[0][0] * b[1] - a[1][0] * b[0]) / det;
        assert!(
            (pdd[0] - thdd).abs() <= 1e-8 * thdd.abs().max(1.0),
            "theta'' {} vs {thdd}",
            pdd[0]
        );
        assert!(
            (pdd[1] - th2dd).abs() <= 1e-8 * th2dd.abs().max(1.0),
            "theta2'' {} vs {th2dd}",
            pdd[1]
        );
    }
}
