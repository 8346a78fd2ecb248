//! DOP853: the explicit Runge–Kutta method 8(5,3) of Dormand & Prince with its 7th-order dense
//! output (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.10, the `dop853.f` code), used by
//! [`Integrator::advance_carried`] at tight tolerances (rtol ≤ [`super::DOP853_BELOW`]).
//!
//! Why it is here: at rtol 1e-10 the 5th-order DOPRI5 needs many more right-hand-side
//! evaluations per simulated second than an 8th-order method, and its global error is much
//! larger than that of an 8th-order method at the same rtol. DOP853 costs 12 evaluations per
//! step (11 stages + the first-same-as-last f(t1, y1)), 3 more for the dense output, which is
//! only built for a step where an event function changed sign (the only place it is used).
//!
//! The semantics are those of the DOPRI5 path: stop at the first event, located with
//! [`illinois`](super::illinois) on the dense output, the state returned at the right end of
//! the bracket; the same error scales, step limit, truncation of the last step, carry and
//! start (and restart hints). The step size controller is that of `dop853.f` (no PI term); the
//! error estimate is the 5th-order embedded one against ten times the tolerance, with
//! `dop853.f`'s combined estimate as a floor (see `step`).
//!
//! Coefficients: `dop853.f` (E. Hairer, G. Wanner, version of 2004), as reproduced digit for
//! digit in SciPy's `scipy/integrate/_ivp/dop853_coefficients.py` (stage numbers here are
//! dop853's, 1-based: stage j of dop853 is row/column j−1 of SciPy's arrays).

// The coefficients are written with the 30 digits of dop853.f.
#![allow(clippy::excessive_precision)]

use super::{Carry, Integrator, Interpolant, Ode, Start, Stop};

const C2: f64 = 0.526001519587677318785587544488e-01;
const C3: f64 = 0.789002279381515978178381316732e-01;
const C4: f64 = 0.118350341907227396726757197510e+00;
const C5: f64 = 0.281649658092772603273242802490e+00;
const C6: f64 = 0.333333333333333333333333333333e+00;
const C7: f64 = 0.25e+00;
const C8: f64 = 0.307692307692307692307692307692e+00;
const C9: f64 = 0.651282051282051282051282051282e+00;
const C10: f64 = 0.6e+00;
const C11: f64 = 0.857142857142857142857142857142e+00;
const C14: f64 = 0.1e+00;
const C15: f64 = 0.2e+00;
const C16: f64 = 0.777777777777777777777777777778e+00;

const B1: f64 = 5.42937341165687622380535766363e-2;
const B6: f64 = 4.45031289275240888144113950566e0;
const B7: f64 = 1.89151789931450038304281599044e0;
const B8: f64 = -5.8012039600105847814672114227e0;
const B9: f64 = 3.1116436695781989440891606237e-1;
const B10: f64 = -1.52160949662516078556178806805e-1;
const B11: f64 = 2.01365400804030348374776537501e-1;
const B12: f64 = 4.47106157277725905176885569043e-2;

// 3rd-order error estimate: b − bhh (bhh on stages 1, 9, 12)

// 5th-order error estimate
const ER1: f64 = 0.1312004499419488073250102996e-01;
const ER6: f64 = -0.1225156446376204440720569753e+01;
const ER7: f64 = -0.4957589496572501915214079952e+00;
const ER8: f64 = 0.1664377182454986536961530415e+01;
const ER9: f64 = -0.3503288487499736816886487290e+00;
const ER10: f64 = 0.3341791187130174790297318841e+00;
const ER11: f64 = 0.8192320648511571246570742613e-01;
const ER12: f64 = -0.2235530786388629525884427845e-01;

const A21: f64 = 5.26001519587677318785587544488e-2;
const A31: f64 = 1.97250569845378994544595329183e-2;
const A32: f64 = 5.91751709536136983633785987549e-2;
const A41: f64 = 2.95875854768068491816892993775e-2;
const A43: f64 = 8.87627564304205475450678981324e-2;
const A51: f64 = 2.41365134159266685502369798665e-1;
const A53: f64 = -8.84549479328286085344864962717e-1;
const A54: f64 = 9.24834003261792003115737966543e-1;
const A61: f64 = 3.7037037037037037037037037037e-2;
const A64: f64 = 1.70828608729473871279604482173e-1;
const A65: f64 = 1.25467687566822425016691814123e-1;
const A71: f64 = 3.7109375e-2;
const A74: f64 = 1.70252211019544039314978060272e-1;
const A75: f64 = 6.02165389804559606850219397283e-2;
const A76: f64 = -1.7578125e-2;
const A81: f64 = 3.70920001185047927108779319836e-2;
const A84: f64 = 1.70383925712239993810214054705e-1;
const A85: f64 = 1.07262030446373284651809199168e-1;
const A86: f64 = -1.53194377486244017527936158236e-2;
const A87: f64 = 8.27378916381402288758473766002e-3;
const A91: f64 = 6.24110958716075717114429577812e-1;
const A94: f64 = -3.36089262944694129406857109825e0;
const A95: f64 = -8.68219346841726006818189891453e-1;
const A96: f64 = 2.75920996994467083049415600797e1;
const A97: f64 = 2.01540675504778934086186788979e1;
const A98: f64 = -4.34898841810699588477366255144e1;
const A101: f64 = 4.77662536438264365890433908527e-1;
const A104: f64 = -2.48811461997166764192642586468e0;
const A105: f64 = -5.90290826836842996371446475743e-1;
const A106: f64 = 2.12300514481811942347288949897e1;
const A107: f64 = 1.52792336328824235832596922938e1;
const A108: f64 = -3.32882109689848629194453265587e1;
const A109: f64 = -2.03312017085086261358222928593e-2;
const A111: f64 = -9.3714243008598732571704021658e-1;
const A114: f64 = 5.18637242884406370830023853209e0;
const A115: f64 = 1.09143734899672957818500254654e0;
const A116: f64 = -8.14978701074692612513997267357e0;
const A117: f64 = -1.85200656599969598641566180701e1;
const A118: f64 = 2.27394870993505042818970056734e1;
const A119: f64 = 2.49360555267965238987089396762e0;
const A1110: f64 = -3.0467644718982195003823669022e0;
const A121: f64 = 2.27331014751653820792359768449e0;
const A124: f64 = -1.05344954667372501984066689879e1;
const A125: f64 = -2.00087205822486249909675718444e0;
const A126: f64 = -1.79589318631187989172765950534e1;
const A127: f64 = 2.79488845294199600508499808837e1;
const A128: f64 = -2.85899827713502369474065508674e0;
const A129: f64 = -8.87285693353062954433549289258e0;
const A1210: f64 = 1.23605671757943030647266201528e1;
const A1211: f64 = 6.43392746015763530355970484046e-1;

// The three extra stages of the dense output (stage 13 is f(t0 + h, y1)).
const A141: f64 = 5.61675022830479523392909219681e-2;
const A147: f64 = 2.53500210216624811088794765333e-1;
const A148: f64 = -2.46239037470802489917441475441e-1;
const A149: f64 = -1.24191423263816360469010140626e-1;
const A1410: f64 = 1.5329179827876569731206322685e-1;
const A1411: f64 = 8.20105229563468988491666602057e-3;
const A1412: f64 = 7.56789766054569976138603589584e-3;
const A1413: f64 = -8.298e-3;
const A151: f64 = 3.18346481635021405060768473261e-2;
const A156: f64 = 2.83009096723667755288322961402e-2;
const A157: f64 = 5.35419883074385676223797384372e-2;
const A158: f64 = -5.49237485713909884646569340306e-2;
const A1511: f64 = -1.08347328697249322858509316994e-4;
const A1512: f64 = 3.82571090835658412954920192323e-4;
const A1513: f64 = -3.40465008687404560802977114492e-4;
const A1514: f64 = 1.41312443674632500278074618366e-1;
const A161: f64 = -4.28896301583791923408573538692e-1;
const A166: f64 = -4.69762141536116384314449447206e0;
const A167: f64 = 7.68342119606259904184240953878e0;
const A168: f64 = 4.06898981839711007970213554331e0;
const A169: f64 = 3.56727187455281109270669543021e-1;
const A1613: f64 = -1.39902416515901462129418009734e-3;
const A1614: f64 = 2.9475147891527723389556272149e0;
const A1615: f64 = -9.15095847217987001081870187138e0;

// Dense output: rows 4..7 of contd8, on stages 1, 6..16 (columns 0, 5..15 of SciPy's D).
const D: [[f64; 12]; 4] = [
    [
        -0.84289382761090128651353491142e+01,
        0.56671495351937776962531783590e+00,
        -0.30689499459498916912797304727e+01,
        0.23846676565120698287728149680e+01,
        0.21170345824450282767155149946e+01,
        -0.87139158377797299206789907490e+00,
        0.22404374302607882758541771650e+01,
        0.63157877876946881815570249290e+00,
        -0.88990336451333310820698117400e-01,
        0.18148505520854727256656404962e+02,
        -0.91946323924783554000451984436e+01,
        -0.44360363875948939664310572000e+01,
    ],
    [
        0.10427508642579134603413151009e+02,
        0.24228349177525818288430175319e+03,
        0.16520045171727028198505394887e+03,
        -0.37454675472269020279518312152e+03,
        -0.22113666853125306036270938578e+02,
        0.77334326684722638389603898808e+01,
        -0.30674084731089398182061213626e+02,
        -0.93321305264302278729567221706e+01,
        0.15697238121770843886131091075e+02,
        -0.31139403219565177677282850411e+02,
        -0.93529243588444783865713862664e+01,
        0.35816841486394083752465898540e+02,
    ],
    [
        0.19985053242002433820987653617e+02,
        -0.38703730874935176555105901742e+03,
        -0.18917813819516756882830838328e+03,
        0.52780815920542364900561016686e+03,
        -0.11573902539959630126141871134e+02,
        0.68812326946963000169666922661e+01,
        -0.10006050966910838403183860980e+01,
        0.77771377980534432092869265740e+00,
        -0.27782057523535084065932004339e+01,
        -0.60196695231264120758267380846e+02,
        0.84320405506677161018159903784e+02,
        0.11992291136182789328035130030e+02,
    ],
    [
        -0.25693933462703749003312586129e+02,
        -0.15418974869023643374053993627e+03,
        -0.23152937917604549567536039109e+03,
        0.35763911791061412378285349910e+03,
        0.93405324183624310003907691704e+02,
        -0.37458323136451633156875139351e+02,
        0.10409964950896230045147246184e+03,
        0.29840293426660503123344363579e+02,
        -0.43533456590011143754432175058e+02,
        0.96324553959188282948394950600e+02,
        -0.39177261675615439165231486172e+02,
        -0.14972683625798562581422125276e+03,
    ],
];

// The 3rd-order embedded solution (dop853.f's bhh1..3), and the multiple of the tolerance the
// 5th-order estimate may use (see `step`).
const BHH1: f64 = 0.244094488188976377952755905512;
const BHH2: f64 = 0.733846688281611857341361741547;
const BHH3: f64 = 0.220588235294117647058823529412e-01;
const GUARD: f64 = 10.0;

// Step size control of dop853.f: h_new = h / fac, fac = err^(1/8) / safe within
// [1/fac2, 1/fac1] (the step grows at most 6×, shrinks at most 3×).
const SAFE: f64 = 0.9;
const FAC1: f64 = 0.333;
const FAC2: f64 = 6.0;

/// The stages of one step: `k[j]` is stage j + 1 of dop853 (k[0] = f(t0, y0), k[12] =
/// f(t0 + h, y1), k[13..16] the dense output's extra stages).
pub(super) type Stages<const NY: usize> = [[f64; NY]; 16];

/// The 7th-order interpolant of one accepted step (dop853's `contd8`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Dense8<const NY: usize> {
    t0: f64,
    h: f64,
    n: usize,
    r: [[f64; NY]; 8],
}

impl<const NY: usize> Interpolant<NY> for Dense8<NY> {
    #[inline]
    fn eval(&self, t: f64, y: &mut [f64; NY]) {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let r = &self.r;
        for i in 0..self.n {
            let conpar = r[4][i] + s * (r[5][i] + s1 * (r[6][i] + s * r[7][i]));
            y[i] = r[0][i] + s * (r[1][i] + s1 * (r[2][i] + s * (r[3][i] + s1 * conpar)));
        }
    }
}

/// One DOP853 step of size `h` from (t0, y) with `k[0]` = f(t0, y): fills stages 2..12 of `k`
/// and `y1`, and returns dop853's error norm (not yet compared with 1). `t1` is the right end,
/// t0 + h, or exactly t_end for a truncated last step. f(t1, y1) (stage 13) is not evaluated.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn step<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
    ode: &mut O,
    rtol: f64,
    t0: f64,
    t1: f64,
    h: f64,
    y: &[f64; NY],
    k: &mut Stages<NY>,
    y1: &mut [f64; NY],
) -> f64 {
    // The stage sums with the dimension as a constant, so that the compiler unrolls them, for
    // the dimensions the models have (2 d + 2 states, d = 1, 2, 3, and two more for the rotor of
    // the torque drive).
    match ode.dim() {
        4 => step_n::<NY, NEV, O, 4>(ode, rtol, t0, t1, h, y, k, y1),
        6 => step_n::<NY, NEV, O, 6>(ode, rtol, t0, t1, h, y, k, y1),
        8 => step_n::<NY, NEV, O, 8>(ode, rtol, t0, t1, h, y, k, y1),
        10 => step_n::<NY, NEV, O, 10>(ode, rtol, t0, t1, h, y, k, y1),
        _ => step_n::<NY, NEV, O, 0>(ode, rtol, t0, t1, h, y, k, y1),
    }
}

/// [`step`] for an ODE of dimension `N` (0: the dimension `ode.dim()` at run time).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn step_n<const NY: usize, const NEV: usize, O: Ode<NY, NEV>, const N: usize>(
    ode: &mut O,
    rtol: f64,
    t0: f64,
    t1: f64,
    h: f64,
    y: &[f64; NY],
    k: &mut Stages<NY>,
    y1: &mut [f64; NY],
) -> f64 {
    let n = if N == 0 { ode.dim() } else { N };
    let mut yt = [0.0; NY];
    macro_rules! stage {
        ($j:expr, $c:expr, $a0:ident * $s0:expr $(, $a:ident * $s:expr)*) => {
            for i in 0..n {
                yt[i] = y[i] + h * ($a0 * k[$s0 - 1][i] $(+ $a * k[$s - 1][i])*);
            }
            ode.rhs(t0 + $c * h, &yt, &mut k[$j - 1]);
        };
    }
    stage!(2, C2, A21 * 1);
    stage!(3, C3, A31 * 1, A32 * 2);
    stage!(4, C4, A41 * 1, A43 * 3);
    stage!(5, C5, A51 * 1, A53 * 3, A54 * 4);
    stage!(6, C6, A61 * 1, A64 * 4, A65 * 5);
    stage!(7, C7, A71 * 1, A74 * 4, A75 * 5, A76 * 6);
    stage!(8, C8, A81 * 1, A84 * 4, A85 * 5, A86 * 6, A87 * 7);
    stage!(9, C9, A91 * 1, A94 * 4, A95 * 5, A96 * 6, A97 * 7, A98 * 8);
    stage!(
        10,
        C10,
        A101 * 1,
        A104 * 4,
        A105 * 5,
        A106 * 6,
        A107 * 7,
        A108 * 8,
        A109 * 9
    );
    stage!(
        11,
        C11,
        A111 * 1,
        A114 * 4,
        A115 * 5,
        A116 * 6,
        A117 * 7,
        A118 * 8,
        A119 * 9,
        A1110 * 10
    );
    for i in 0..n {
        yt[i] = y[i]
            + h * (A121 * k[0][i]
                + A124 * k[3][i]
                + A125 * k[4][i]
                + A126 * k[5][i]
                + A127 * k[6][i]
                + A128 * k[7][i]
                + A129 * k[8][i]
                + A1210 * k[9][i]
                + A1211 * k[10][i]);
    }
    ode.rhs(t1, &yt, &mut k[11]);
    let mut err5 = 0.0;
    let mut err3 = 0.0;
    for i in 0..n {
        let b = B1 * k[0][i]
            + B6 * k[5][i]
            + B7 * k[6][i]
            + B8 * k[7][i]
            + B9 * k[8][i]
            + B10 * k[9][i]
            + B11 * k[10][i]
            + B12 * k[11][i];
        y1[i] = y[i] + h * b;
        let sc = rtol * (ode.scale(i) + y[i].abs().max(y1[i].abs()));
        let e5 = ER1 * k[0][i]
            + ER6 * k[5][i]
            + ER7 * k[6][i]
            + ER8 * k[7][i]
            + ER9 * k[8][i]
            + ER10 * k[9][i]
            + ER11 * k[10][i]
            + ER12 * k[11][i];
        err5 += (e5 / sc) * (e5 / sc);
        let e3 = b - BHH1 * k[0][i] - BHH2 * k[8][i] - BHH3 * k[11][i];
        err3 += (e3 / sc) * (e3 / sc);
    }
    // The error estimate. dop853.f's own is its 5th-order embedded estimate err5 divided by
    // √(1 + 0.01 err3/err5), err3 its 3rd-order one: asymptotically err5²/err3 ~ h^8, the order
    // of the solution propagated. That quotient is only an estimate where both embedded
    // estimates are in their asymptotic regime; far from it (a step far too large, as the first
    // one after a breakaway can be) err3 grows faster than err5², the quotient comes out small
    // and a grossly wrong step is accepted, with a global error far above rtol.
    //
    // So the estimate here is the larger of that quotient and err5 / GUARD: err5 estimates the
    // error of the 5th-order embedded solution, an upper bound of the 8th-order one's wherever
    // it is asymptotic, and it may use GUARD times the tolerance. In practice the second term
    // decides almost every step: this is err5 against 10 × rtol, with dop853.f's quotient as a
    // floor. It keeps the global error below rtol on every model's stick-slip at about three
    // quarters of the work of err5 against rtol itself; a larger GUARD let the 3-DOF model
    // drift (docs/performance.md, "DOP853 error estimate").
    let deno = if err5 + 0.01 * err3 > 0.0 {
        err5 + 0.01 * err3
    } else {
        1.0
    };
    let combined = h * err5 * (1.0 / (n as f64 * deno)).sqrt();
    combined.max(h * (err5 / n as f64).sqrt() / GUARD)
}

/// The dense output of an accepted step (y → y1 over [t0, t0 + h], `k[12]` = f(t0 + h, y1)):
/// three more right-hand-side evaluations (stages 14..16).
#[inline(never)]
pub(super) fn dense<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
    ode: &mut O,
    t0: f64,
    h: f64,
    y: &[f64; NY],
    y1: &[f64; NY],
    k: &mut Stages<NY>,
) -> Dense8<NY> {
    let n = ode.dim();
    let mut d = Dense8 {
        t0,
        h,
        n,
        r: [[0.0; NY]; 8],
    };
    let mut yt = [0.0; NY];
    for i in 0..n {
        yt[i] = y[i]
            + h * (A141 * k[0][i]
                + A147 * k[6][i]
                + A148 * k[7][i]
                + A149 * k[8][i]
                + A1410 * k[9][i]
                + A1411 * k[10][i]
                + A1412 * k[11][i]
                + A1413 * k[12][i]);
    }
    ode.rhs(t0 + C14 * h, &yt, &mut k[13]);
    for i in 0..n {
        yt[i] = y[i]
            + h * (A151 * k[0][i]
                + A156 * k[5][i]
                + A157 * k[6][i]
                + A158 * k[7][i]
                + A1511 * k[10][i]
                + A1512 * k[11][i]
                + A1513 * k[12][i]
                + A1514 * k[13][i]);
    }
    ode.rhs(t0 + C15 * h, &yt, &mut k[14]);
    for i in 0..n {
        yt[i] = y[i]
            + h * (A161 * k[0][i]
                + A166 * k[5][i]
                + A167 * k[6][i]
                + A168 * k[7][i]
                + A169 * k[8][i]
                + A1613 * k[12][i]
                + A1614 * k[13][i]
                + A1615 * k[14][i]);
    }
    ode.rhs(t0 + C16 * h, &yt, &mut k[15]);
    for i in 0..n {
        let ydiff = y1[i] - y[i];
        let bspl = h * k[0][i] - ydiff;
        d.r[0][i] = y[i];
        d.r[1][i] = ydiff;
        d.r[2][i] = bspl;
        d.r[3][i] = ydiff - h * k[12][i] - bspl;
        for (row, dr) in D.iter().enumerate() {
            let mut s = dr[0] * k[0][i];
            for (j, c) in dr[1..].iter().enumerate() {
                s += c * k[5 + j][i];
            }
            d.r[4 + row][i] = h * s;
        }
    }
    d
}

impl Integrator {
    /// The DOP853 path of [`Integrator::advance_carried`] (same arguments and semantics).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn advance_dop853<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
        &mut self,
        ode: &mut O,
        t: &mut f64,
        y: &mut [f64; NY],
        t_end: f64,
        rtol: f64,
        start: Start,
        step_limit: u64,
        carry: &mut Carry<NY, NEV>,
    ) -> Stop {
        let nev = ode.nev();
        let mut k: Stages<NY> = [[0.0; NY]; 16];
        // the previous accepted step's start and event values, within this run or carried from
        // the call that ended at this very state: where an event function has no slope of its
        // own (a breakaway trial), the parabola through its last three values gives the slopes
        // of the dip test
        let mut prev: Option<(f64, [f64; NEV])> =
            if carry.holds(*t, y) { carry.prev } else { None };
        let (k1, mut g_old, mut dg_old, mut record) =
            self.begin(ode, *t, y, t_end, rtol, start, 1.0 / 8.0, carry);
        k[0] = k1;
        let mut y1 = [0.0; NY];
        let mut g_new = [0.0; NEV];
        let mut dg_new = [f64::NAN; NEV];
        let mut reject = false;
        loop {
            let (h, last) = match self.next_step(t, t_end, step_limit) {
                Ok(step) => step,
                Err(stop) => return stop,
            };
            let t0 = *t;
            let t1 = if last { t_end } else { t0 + h };
            let err = step(ode, rtol, t0, t1, h, y, &mut k, &mut y1);
            self.stats.rhs += 11;
            // err^(1/8) as three square roots: the same number to an ulp, at a tenth of the cost
            // of the general powf.
            let fac11 = err.sqrt().sqrt().sqrt();
            if err.is_nan() || err > 1.0 {
                // rejected (also when err is NaN: halve)
                self.stats.rejected += 1;
                let fac = if err.is_finite() {
                    (fac11 / SAFE).min(1.0 / FAC1)
                } else {
                    2.0
                };
                self.h = h / fac;
                reject = true;
                continue;
            }
            // Accepted: stage 13, the first stage of the next step, with the events there.
            self.remember(&mut record, h, fac11, last);
            // the event functions whose dips the step's ends may not show (`Ode::dips_unseen`)
            let unseen: [bool; NEV] = std::array::from_fn(|i| i < nev && ode.dips_unseen(i));
            ode.rhs_events(t1, &y1, &mut k[12], &mut g_new);
            self.stats.rhs += 1;
            if nev > 0 {
                self.stats.event_evals += 1;
                ode.event_slopes(t1, &y1, &k[12], &mut dg_new);
                let mut interp: Option<Dense8<NY>> = None;
                let mut make = |ode: &mut O| dense(ode, t0, h, y, &y1, &mut k);
                let (mut d0, mut d1) = (dg_old, dg_new);
                let (g0, g1) = ((t0, &g_old), (t1, &g_new));
                if let Some((tp, gp)) = &prev {
                    parabola_slopes([(*tp, gp), g0, g1], (t0, t1), &mut d0, &mut d1, &unseen);
                } else if unseen.contains(&true) {
                    // the first step of a run, with no earlier value: the third point is the
                    // middle of the step, on the dense output (which a crossing needs anyway)
                    let d = interp.insert(make(ode));
                    self.stats.rhs += 3;
                    let tm = t0 + 0.5 * h;
                    let mut ym = [0.0; NY];
                    let mut gm = [0.0; NEV];
                    d.eval(tm, &mut ym);
                    ode.events(tm, &ym, &mut gm);
                    self.stats.event_evals += 1;
                    parabola_slopes([g0, (tm, &gm), g1], (t0, t1), &mut d0, &mut d1, &unseen);
                }
                let first = self.scan(
                    ode,
                    &mut interp,
                    &mut make,
                    3,
                    (t0, t1, h),
                    (&g_old, &g_new),
                    (&d0, &d1),
                    Some(&unseen),
                    rtol,
                );
                if let (Some((index, _a, b)), Some(d)) = (first, interp.as_ref()) {
                    // Restart just past the crossing; the step size stays as a hint.
                    d.eval(b, y);
                    *t = b;
                    self.stats.steps += 1;
                    return Stop::Event { index };
                }
            }
            self.stats.steps += 1;
            *t = t1;
            *y = y1;
            k[0] = k[12];
            prev = Some((t0, g_old));
            g_old = g_new;
            dg_old = dg_new;
            let fac = (fac11 / SAFE).clamp(1.0 / FAC2, 1.0 / FAC1);
            // An event function without a slope of its own (a breakaway trial) that fell over
            // this step is sampled again no later than just past the zero its fall points to,
            // in this call or the next: the step size is chosen by the state's error, not by
            // the event functions, and a step much longer than the fall's remaining time can
            // hide a crossing and its return (a slip excursion shorter than the step) at both
            // of its ends.
            let mut h_fall = f64::INFINITY;
            for i in 0..nev {
                let start = prev.map_or(f64::NAN, |(_, gp)| gp[i]);
                if unseen[i] && g_old[i] > 0.0 && start > g_old[i] {
                    let to_zero = g_old[i] / (start - g_old[i]) * h;
                    h_fall = h_fall.min((1.5 * to_zero).max(0.1 * h));
                }
            }
            let reached = self.accepted(
                h / fac,
                h,
                err,
                &mut reject,
                last,
                t,
                t_end,
                y,
                &k[0],
                &g_old,
                carry,
            );
            self.h = self.h.min(h_fall);
            if reached {
                carry.prev = prev;
                return Stop::Reached;
            }
            if ode.pause_after_step() {
                let stop = Self::pause(carry, *t, y, &k[0], &g_old);
                carry.prev = prev;
                return stop;
            }
        }
    }
}

/// The slopes dg/dt at `at` = (t0, t1) of the parabola through an event function's values at
/// three increasing times (the last three accepted step ends, or a step's ends and its middle),
/// written into `d0` and `d1` for the functions marked in `unseen` (no slope of their own, and
/// a dip the step's ends would not show) whose three values are finite. The dip test of `scan`
/// then sees the curvature: a breakaway trial that falls steeply and levels off (a slipping
/// group that slows the stuck one's load) can dip below zero and come back within one step,
/// which the two end values alone never show. (The parabola is the Hermite cubic of these
/// slopes, so the test's minimum is the parabola's.)
fn parabola_slopes<const NEV: usize>(
    [(ta, ga), (tb, gb), (tc, gc)]: [(f64, &[f64; NEV]); 3],
    (t0, t1): (f64, f64),
    d0: &mut [f64; NEV],
    d1: &mut [f64; NEV],
    unseen: &[bool; NEV],
) {
    if !(ta < tb && tb < tc) {
        return;
    }
    for i in 0..NEV {
        if !unseen[i] {
            continue;
        }
        let (a, b, c) = (ga[i], gb[i], gc[i]);
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            continue;
        }
        // Newton form: p(t) = a + fab (t − ta) + fabc (t − ta)(t − tb)
        let fab = (b - a) / (tb - ta);
        let fbc = (c - b) / (tc - tb);
        let fabc = (fbc - fab) / (tc - ta);
        let slope = |t: f64| fab + fabc * ((t - ta) + (t - tb));
        d0[i] = slope(t0);
        d1[i] = slope(t1);
    }
}
