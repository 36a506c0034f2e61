//! The hard regimes of issue 19 (and, issue 29, every extension term: air, wall compliance,
//! leakage, the vented rod chamber, seal friction with MODEL.md's creep filter and stuck rule)
//! against an independent reference: classic RK4 at a fixed step
//! (Kahan-compensated state updates, end stops' contact and release located by bisection of
//! the step) on the right-hand side written here from docs/MODEL.md (Eq. 1-3 and the end
//! stops), with the metrics of MODEL.md ("Simulated", choices 1, 4, 12) computed here from its
//! extrema. Each reference is run at h and h/2 and must agree with itself within 1 % of every
//! bound (converged); the code's default outputs must then meet the MODEL.md bounds
//! (`bench::Accuracy::within_bounds`: f_sim 1e-6, x_amplitude and v_max 1e-4, x_center 1e-4 of
//! x_amplitude, pressure extremes 1e-4 of the chamber's largest |p|, zeta_sim 1e-2).

use hydrosweep::model::{Cylinder, Direction, Hold, OilCatalog, Params};
use hydrosweep::simulate::{MethodKind, RunOutput};
use hydrosweep::{simulate, SolverSettings, Status};
use std::f64::consts::PI;

fn case(h: f64, dir: Direction, set: &[(&str, &str)]) -> Cylinder {
    let mut p = Params::new(h, dir);
    for (k, v) in set {
        p.set_str(k, v).unwrap();
    }
    p.resolve(&OilCatalog::default()).unwrap()
}

/// MODEL.md's right-hand side (the paper model and every extension term: air, wall
/// compliance, leakage, the vented rod chamber, seal friction, end stops), with the valve
/// command u, written here from docs/MODEL.md ("Model extensions": the formulas as printed
/// there, libm's tanh, exp and powf, not the engine's forms).
struct Model {
    m: f64,
    al: f64,
    au: f64,
    c: f64,
    e: f64,
    l0: f64,
    s: f64,
    q: f64,
    mg: f64,
    ks: f64,
    ds: f64,
    /// Air: α, n, p_a; wall compliance C_w.
    alpha: f64,
    n: f64,
    pa: f64,
    cw: f64,
    /// Leakage: C_i, C_eL, C_eU; the vent G (0 unless rod_vented) and p_t.
    ci: f64,
    cel: f64,
    ceu: f64,
    g_vent: f64,
    p_tank: f64,
    /// Seal friction: F_C0, f_p, r_b, v_brk, f_v.
    fc0: f64,
    fp: f64,
    rb: f64,
    vbrk: f64,
    fv: f64,
    /// The creep filter's speed (MODEL.md: 0.2 v_brk) when friction is on, else 0.
    creep: f64,
}

impl Model {
    fn new(cyl: &Cylinder) -> Model {
        let p = &cyl.inputs;
        let al = PI * p.bore * p.bore / 4.0;
        let au = PI * (p.bore * p.bore - p.rod * p.rod) / 4.0;
        let sign = if p.direction == Direction::Hoist { 1.0 } else { -1.0 };
        let c = PI * p.density * p.viscosity_cst * 1e-6 * p.k_delta * p.k_l * p.bore;
        let friction = p.friction_coulomb > 0.0 || p.friction_pressure > 0.0 || p.friction_viscous > 0.0;
        Model {
            m: p.mass,
            al,
            au,
            c,
            e: p.bulk_modulus,
            l0: p.dead_length,
            s: p.stroke,
            q: sign * p.speed,
            mg: p.mass * p.g,
            ks: p.stop_stiffness,
            ds: p.stop_damping,
            alpha: p.air_fraction,
            n: p.polytropic_index,
            pa: p.p_atm,
            cw: p.wall_compliance,
            ci: p.leak_internal,
            cel: p.leak_external_lower,
            ceu: p.leak_external_upper,
            g_vent: if p.hold == Hold::RodVented { p.vent_conductance } else { 0.0 },
            p_tank: p.p_tank,
            fc0: p.friction_coulomb,
            fp: p.friction_pressure,
            rb: p.friction_breakaway_ratio,
            vbrk: p.friction_v_breakaway,
            fv: p.friction_viscous,
            creep: if friction { 0.2 * p.friction_v_breakaway } else { 0.0 },
        }
    }
    /// E_eff(p): Simscape's entrained-air modulus as MODEL.md prints it, then the wall.
    fn e_eff(&self, p: f64) -> f64 {
        let e_air = if self.alpha > 0.0 {
            let pabs = p + self.pa;
            let n = self.n;
            self.e * (1.0 + self.alpha * (self.pa / pabs).powf(1.0 / n))
                / (1.0 + self.alpha * self.e * self.pa.powf(1.0 / n) / (n * pabs.powf((n + 1.0) / n)))
        } else {
            self.e
        };
        if self.cw > 0.0 { 1.0 / (1.0 / e_air + self.cw) } else { e_air }
    }
    /// F_f(v, p_L, p_U) of MODEL.md's seal friction.
    fn friction(&self, v: f64, pl: f64, pu: f64) -> f64 {
        let fc = self.fc0 + self.fp * (pl.max(0.0) + pu.max(0.0));
        let (v_st, v_coul) = (2f64.sqrt() * self.vbrk, self.vbrk / 10.0);
        let fbrk = self.rb * fc;
        (2.0 * std::f64::consts::E).sqrt() * (fbrk - fc) * (-(v / v_st).powi(2)).exp() * (v / v_st) + fc * (v / v_coul).tanh() + self.fv * v
    }
    fn y0(&self, cyl: &Cylinder) -> [f64; 4] {
        let p = &cyl.inputs;
        [p.h, 0.0, (self.mg + p.p_back * self.au) / self.al, p.p_back]
    }
    /// Which contact is on at state y: [lower, upper] (the force max(0, −K_s x − D_s v) acts iff
    /// x < 0 and K_s x + D_s v < 0; the upper one iff x > S and K_s (x − S) + D_s v > 0).
    fn branch(&self, y: &[f64; 4]) -> [bool; 2] {
        let g = self.g(y);
        [self.ks > 0.0 && g[0] < 0.0, self.ks > 0.0 && g[1] > 0.0]
    }
    /// The switching functions of the contact force (on/off), continuous.
    fn g(&self, y: &[f64; 4]) -> [f64; 2] {
        if self.ks == 0.0 {
            return [1.0, -1.0];
        }
        let d = y[0] - self.s;
        [y[0].max(self.ks * y[0] + self.ds * y[1]), d.min(self.ks * d + self.ds * y[1])]
    }
    /// The right-hand side on the branch `br` (each contact's force law extended smoothly
    /// beyond its switch, so that a step that lands on a switch integrates one smooth field).
    fn f(&self, u: f64, y: &[f64; 4], br: [bool; 2]) -> [f64; 4] {
        let [x, v, pl, pu] = *y;
        let stop = if br[0] {
            -self.ks * x - self.ds * v
        } else if br[1] {
            -self.ks * (x - self.s) - self.ds * v
        } else {
            0.0
        };
        // Flows (MODEL.md, "Leakage and the vented rod chamber"), as volume rates; the vent
        // is open after the stop (u = 0 here: the reference has no ramp).
        let qi = self.ci * (pl - pu);
        let (qel, qeu) = (self.cel * pl, self.ceu * pu);
        let qv = if u == 0.0 { self.g_vent * (pu - self.p_tank) } else { 0.0 };
        let q = self.q * u;
        [
            v,
            (pl * self.al - pu * self.au - self.mg - self.c * v - self.friction(v, pl, pu) + stop) / self.m,
            self.e_eff(pl) / ((x + self.l0) * self.al) * (q * self.al - v * self.al - qi - qel),
            self.e_eff(pu) / ((self.s - x + self.l0) * self.au) * (v * self.au - q * self.au + qi - qeu - qv),
        ]
    }
    fn rk4(&self, u: f64, y: &[f64; 4], h: f64, br: [bool; 2]) -> [f64; 4] {
        let add = |y: &[f64; 4], k: &[f64; 4], s: f64| -> [f64; 4] { std::array::from_fn(|i| y[i] + s * k[i]) };
        let k1 = self.f(u, y, br);
        let k2 = self.f(u, &add(y, &k1, 0.5 * h), br);
        let k3 = self.f(u, &add(y, &k2, 0.5 * h), br);
        let k4 = self.f(u, &add(y, &k3, h), br);
        std::array::from_fn(|i| h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }
}

#[derive(Debug, Clone, Copy)]
struct Ext {
    t: f64,
    x: f64,
    is_max: bool,
}

/// What the reference records: x extrema after the stop (with friction, MODEL.md's creep
/// filter applied), v_max, the pressure extremes, (x, v) at t_end and, with friction, whether
/// the piston stuck after its last kept extremum (|v| never again above the filter's speed).
#[derive(Debug, Default)]
struct Record {
    ext: Vec<Ext>,
    v_max: f64,
    pl: (f64, f64),
    pu: (f64, f64),
    n_events: usize,
    end: (f64, f64),
    stuck: bool,
    creep: f64,
}

/// Root of the cubic Hermite interpolant of g on [0, h] (values g0, g1, slopes d0, d1), by
/// bisection.
fn hermite_root(g0: f64, g1: f64, d0: f64, d1: f64, h: f64) -> f64 {
    let herm = |s: f64| {
        let (h00, h10, h01, h11) = (2.0 * s * s * s - 3.0 * s * s + 1.0, s * s * s - 2.0 * s * s + s, -2.0 * s * s * s + 3.0 * s * s, s * s * s - s * s);
        h00 * g0 + h10 * h * d0 + h01 * g1 + h11 * h * d1
    };
    let (mut a, mut b) = (0.0, 1.0);
    for _ in 0..80 {
        let mid = 0.5 * (a + b);
        if (herm(mid) > 0.0) == (g0 > 0.0) {
            a = mid;
        } else {
            b = mid;
        }
    }
    0.5 * (a + b) * h
}

fn hermite(y0: f64, y1: f64, d0: f64, d1: f64, h: f64, tau: f64) -> f64 {
    let s = tau / h;
    let (h00, h10, h01, h11) = (2.0 * s * s * s - 3.0 * s * s + 1.0, s * s * s - 2.0 * s * s + s, -2.0 * s * s * s + 3.0 * s * s, s * s * s - s * s);
    h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1
}

/// RK4 at (about) step `h` over [0, T] (u = 1) and [T, t_end] (u = 0), τ = 0 only.
fn reference(cyl: &Cylinder, h: f64) -> Record {
    let p = &cyl.inputs;
    assert_eq!(p.t_ramp, 0.0);
    let md = Model::new(cyl);
    let mut y = md.y0(cyl);
    let mut comp = [0.0; 4];
    let mut r = Record { v_max: 0.0, pl: (y[2], y[2]), pu: (y[3], y[3]), creep: md.creep, ..Default::default() };
    // The creep filter's max |v| since the last kept extremum (MODEL.md: with seal friction an
    // extremum is kept only if |v| rose above 0.2 v_brk since the last kept one and it is not
    // of the same kind as that one).
    let mut v_swing = 0.0f64;
    for (ta, tb, u) in [(0.0, p.t_move, 1.0), (p.t_move, p.t_end, 0.0)] {
        let n = ((tb - ta) / h).ceil();
        let hs = (tb - ta) / n;
        let mut t = ta;
        let mut k = 0.0;
        while t < tb {
            let mut step = if k + 1.0 >= n { tb - t } else { (ta + (k + 1.0) * hs) - t };
            if step <= 0.0 {
                k += 1.0;
                continue;
            }
            let br = md.branch(&y);
            let mut dy = md.rk4(u, &y, step, br);
            let mut y1: [f64; 4] = std::array::from_fn(|i| y[i] + dy[i]);
            // A contact switch inside the step: shorten it to the switch (bisection), landing
            // just past it.
            let (g0, g1) = (md.g(&y), md.g(&y1));
            let mut event = false;
            for j in 0..2 {
                if g0[j] != 0.0 && g1[j] != 0.0 && (g0[j] > 0.0) != (g1[j] > 0.0) {
                    let (mut a, mut b) = (0.0, step);
                    while b - a > 1e-15 * step.max(1e-300) && b - a > 1e-16 {
                        let mid = 0.5 * (a + b);
                        let dm = md.rk4(u, &y, mid, br);
                        let ym: [f64; 4] = std::array::from_fn(|i| y[i] + dm[i]);
                        if (md.g(&ym)[j] > 0.0) == (g0[j] > 0.0) {
                            a = mid;
                        } else {
                            b = mid;
                        }
                    }
                    if b < step {
                        step = b;
                        event = true;
                    }
                }
            }
            if event {
                dy = md.rk4(u, &y, step, br);
                y1 = std::array::from_fn(|i| y[i] + dy[i]);
                r.n_events += 1;
            }
            // Kahan-compensated update of the state.
            let mut yn = [0.0; 4];
            for i in 0..4 {
                let d = dy[i] - comp[i];
                yn[i] = y[i] + d;
                comp[i] = (yn[i] - y[i]) - d;
            }
            let _ = y1;
            let (f0, f1) = (md.f(u, &y, br), md.f(u, &yn, br));
            if t >= p.t_move {
                let (v0, v1) = (y[1], yn[1]);
                let is_max = v0 > 0.0 && v1 <= 0.0;
                let is_min = v0 < 0.0 && v1 >= 0.0;
                if is_max || is_min {
                    let tau = if v1 == 0.0 { step } else { hermite_root(v0, v1, f0[1], f1[1], step) };
                    let x = hermite(y[0], yn[0], v0, v1, step, tau);
                    let creep = md.creep > 0.0 && r.ext.last().is_some_and(|l: &Ext| l.is_max == is_max || v_swing < md.creep);
                    if !creep {
                        r.ext.push(Ext { t: t + tau, x, is_max });
                        v_swing = 0.0;
                    }
                    r.pl = (r.pl.0.min(hermite(y[2], yn[2], f0[2], f1[2], step, tau)), r.pl.1.max(hermite(y[2], yn[2], f0[2], f1[2], step, tau)));
                    r.pu = (r.pu.0.min(hermite(y[3], yn[3], f0[3], f1[3], step, tau)), r.pu.1.max(hermite(y[3], yn[3], f0[3], f1[3], step, tau)));
                }
            }
            if t >= p.t_move {
                v_swing = v_swing.max(yn[1].abs());
            }
            y = yn;
            r.v_max = r.v_max.max(y[1].abs());
            r.pl = (r.pl.0.min(y[2]), r.pl.1.max(y[2]));
            r.pu = (r.pu.0.min(y[3]), r.pu.1.max(y[3]));
            t += step;
            if !event {
                k += 1.0;
            }
        }
    }
    r.end = (y[0], y[1]);
    r.stuck = md.creep > 0.0 && v_swing < md.creep;
    r
}

/// The metrics MODEL.md defines, from the reference's extrema (with choice 12's counting
/// rules: the end gap, then the noise floor).
#[derive(Debug, Clone, Copy)]
struct Metrics {
    f_sim: f64,
    zeta_sim: f64,
    x_amplitude: f64,
    x_center: f64,
    v_max: f64,
    pl: (f64, f64),
    pu: (f64, f64),
    n_ext: usize,
}

fn metrics(r: &Record, t_end: f64) -> Metrics {
    let gap = 1e-9 * t_end.max(1.0);
    let mut ext: Vec<Ext> = r.ext.iter().copied().filter(|e| e.t < t_end - gap).collect();
    if ext.len() >= 2 {
        let floor = 1e-6 * (ext[1].x - ext[0].x).abs();
        // The noise floor (1e-6 of the first half-swing) and the drift floor (a half-swing
        // below 0.1 of the one before it), MODEL.md choice 12.
        let half = |i: usize| (ext[i].x - ext[i - 1].x).abs();
        if let Some(i) = (2..ext.len()).find(|&i| half(i) < floor || half(i) < 0.1 * half(i - 1)) {
            ext.truncate(i);
        }
    }
    let cut = ext.len() < r.ext.iter().filter(|e| e.t < t_end - gap).count();
    let maxima: Vec<&Ext> = ext.iter().filter(|e| e.is_max).collect();
    let minima: Vec<&Ext> = ext.iter().filter(|e| !e.is_max).collect();
    // The stuck rule (MODEL.md): with friction, nothing cut and the piston stuck after its
    // last kept extremum, f_sim leaves out that extremum when it is a maximum.
    let stuck_max = r.stuck && !cut && ext.last().is_some_and(|e| e.is_max);
    let swing = &maxima[..maxima.len() - usize::from(stuck_max)];
    let f_sim = if swing.len() >= 3 { (swing.len() - 1) as f64 / (swing[swing.len() - 1].t - swing[0].t) } else { f64::NAN };
    let mut a = Vec::new();
    for (k, e) in ext.iter().enumerate() {
        if e.is_max {
            if let Some(m) = ext[k + 1..].iter().find(|m| !m.is_max) {
                if e.x - m.x > 0.0 {
                    a.push((e.x - m.x).ln());
                }
            }
        }
    }
    let zeta_sim = if a.len() >= 3 {
        let n = a.len() as f64;
        let (si, sii) = ((0..a.len()).map(|i| i as f64).sum::<f64>(), (0..a.len()).map(|i| (i * i) as f64).sum::<f64>());
        let (sl, sil) = (a.iter().sum::<f64>(), a.iter().enumerate().map(|(i, l)| i as f64 * l).sum::<f64>());
        let delta = -(n * sil - si * sl) / (n * sii - si * si);
        delta / (4.0 * PI * PI + delta * delta).sqrt()
    } else {
        f64::NAN
    };
    let big = maxima.iter().map(|e| e.x).fold(f64::NEG_INFINITY, f64::max);
    let small = minima.iter().map(|e| e.x).fold(f64::INFINITY, f64::min);
    // Without a maximum and a minimum (MODEL.md choice 3): at rest at t_end (|v| below the
    // creep filter's speed), the rest position and the overshoot past it.
    let at_rest = r.end.1.abs() < r.creep;
    let x_amplitude = if big.is_finite() && small.is_finite() {
        0.5 * (big - small)
    } else if ext.is_empty() {
        0.0
    } else if at_rest {
        ext.iter().map(|e| (e.x - r.end.0).abs()).fold(0.0, f64::max)
    } else {
        f64::NAN
    };
    let x_center = match (maxima.last(), minima.last()) {
        (Some(a), Some(b)) => 0.5 * (a.x + b.x),
        _ if at_rest => r.end.0,
        _ => f64::NAN,
    };
    Metrics { f_sim, zeta_sim, x_amplitude, x_center, v_max: r.v_max, pl: r.pl, pu: r.pu, n_ext: ext.len() }
}

/// Errors in units of each MODEL.md bound (≤ 1 meets it): f_sim, zeta_sim, x_amplitude,
/// x_center, v_max, pressure extremes. A NaN against a finite number is infinite; NaN against
/// NaN is 0 (both say "not measurable").
fn errors(o: &Metrics, r: &Metrics) -> [f64; 6] {
    let rel = |a: f64, b: f64, scale: f64, bound: f64| {
        if a.is_nan() && b.is_nan() {
            0.0
        } else if a.is_nan() || b.is_nan() {
            f64::INFINITY
        } else {
            (a - b).abs() / scale.abs() / bound
        }
    };
    let pls = r.pl.0.abs().max(r.pl.1.abs());
    let pus = r.pu.0.abs().max(r.pu.1.abs());
    let p = [rel(o.pl.0, r.pl.0, pls, 1e-4), rel(o.pl.1, r.pl.1, pls, 1e-4), rel(o.pu.0, r.pu.0, pus, 1e-4), rel(o.pu.1, r.pu.1, pus, 1e-4)];
    [
        rel(o.f_sim, r.f_sim, r.f_sim, 1e-6),
        rel(o.zeta_sim, r.zeta_sim, r.zeta_sim, 1e-2),
        rel(o.x_amplitude, r.x_amplitude, r.x_amplitude, 1e-4),
        rel(o.x_center, r.x_center, r.x_amplitude, 1e-4),
        rel(o.v_max, r.v_max, r.v_max, 1e-4),
        p.iter().copied().fold(0.0, f64::max),
    ]
}

fn show(e: &[f64; 6]) -> String {
    e.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>().join(" ")
}

fn of_output(o: &RunOutput) -> Metrics {
    Metrics {
        f_sim: o.f_sim,
        zeta_sim: o.zeta_sim,
        x_amplitude: o.x_amplitude,
        x_center: o.x_center,
        v_max: o.v_max,
        pl: (o.p_lower_min, o.p_lower_max),
        pu: (o.p_upper_min, o.p_upper_max),
        n_ext: 0,
    }
}

/// The reference at h and h/2 (converged: within 1 % of every bound of each other).
fn converged_reference(cyl: &Cylinder, h: f64) -> Metrics {
    let (a, b) = (metrics(&reference(cyl, h), cyl.inputs.t_end), metrics(&reference(cyl, 0.5 * h), cyl.inputs.t_end));
    let e = errors(&a, &b);
    println!("reference h = {h:e} vs h/2: {} (units of the bounds); {b:?}", show(&e));
    assert!(e.iter().all(|&x| x <= 1e-2), "the reference is not converged: {e:?}");
    assert_eq!(a.n_ext, b.n_ext);
    b
}

fn settings(method: MethodKind, rtol: Option<f64>) -> SolverSettings {
    let mut s = SolverSettings { method, ..SolverSettings::default() };
    if let Some(r) = rtol {
        s.rtol = r;
    }
    s
}

fn check(name: &str, cyl: &Cylinder, s: &SolverSettings, r: &Metrics) -> [f64; 6] {
    let o = simulate(cyl, s);
    assert_eq!(o.status, Status::Ok, "{name}: {}", o.message);
    let e = errors(&of_output(&o), r);
    println!("{name}: errors in units of the bounds (f, zeta, amp, center, v_max, p) {}, steps {}, message '{}'", show(&e), o.stats.n_steps, o.message);
    e
}

/// A fixed-seed generator (Knuth's 64-bit LCG, the top 53 bits), so every run of a random test
/// sees the same cases.
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// (a) A strongly nonlinear hold near a stroke end: the swing (2.4 mm) larger than the dead
/// length (2 mm), at 134 Hz (f_d_lin 151 Hz): the case, f_sim was 3.3x its bound.
#[test]
fn nonlinear_hold_near_a_stroke_end_meets_the_bounds() {
    let set = [("speed", "1.892361"), ("dead_length", "0.002"), ("mass", "50000"), ("t_move", "2"), ("t_end", "6"), ("stroke", "20")];
    let cyl = case(3.784722001, Direction::Lower, &set);
    let r = converged_reference(&cyl, 4e-7);
    let e = check("taylor default", &cyl, &SolverSettings::default(), &r);
    assert!(e.iter().all(|&x| x <= 1.0), "{e:?}");
}

/// (a) More such holds: lowering onto the lower end (x_nom within 1e-6 m of 0) at 1-2 m/s
/// into a dead length of 1-2 mm, the swing 0.6-2.4 dead lengths (before the pressure
/// tolerances followed the motion, 4 of 10 random such cases were outside a bound against
/// DOP853 at rtol 1e-12; measured here: the largest error 0.23 of the f_sim bound).
#[test]
fn nonlinear_holds_at_random_meet_the_bounds() {
    let mut rng = Lcg(0x9e37_79b9_7f4a_7c15);
    let mut uniform = |lo: f64, hi: f64| rng.uniform(lo, hi);
    for _ in 0..4 {
        let l0 = if uniform(0.0, 1.0) < 0.5 { 0.001 } else { 0.002 };
        let (speed, tm) = (uniform(1.0, 2.0), uniform(1.0, 2.5));
        let h = speed * tm + uniform(0.0, 1e-6);
        let set = [("speed", speed.to_string()), ("dead_length", l0.to_string()), ("mass", "50000".into()), ("t_move", tm.to_string()), ("t_end", (tm + 3.0).to_string()), ("stroke", "20".into())];
        let set: Vec<(&str, &str)> = set.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let cyl = case(h, Direction::Lower, &set);
        let r = converged_reference(&cyl, 4e-7);
        assert!(r.x_amplitude > 0.5 * l0, "not a strongly nonlinear hold: swing {} at L0 {l0}", r.x_amplitude);
        let e = check(&format!("H {h} speed {speed} t_move {tm} L0 {l0}"), &cyl, &SolverSettings::default(), &r);
        assert!(e.iter().all(|&x| x <= 1.0), "{e:?}");
    }
}

/// (b) Very low physical damping: zeta_lin 3.4e-12 (the case) and 1e-10; zeta_sim was
/// 2.8x zeta_lin from the series' own damping and the noise of its extrema.
#[test]
fn very_low_damping_meets_the_zeta_bound() {
    for (kd, expect_zeta) in [("10", 3.4e-12), ("294", 1.0e-10)] {
        let cyl = case(5.0, Direction::Hoist, &[("k_delta", kd), ("k_l", "0.01"), ("viscosity_cst", "0.1")]);
        let zl = hydrosweep::model::linear::analyse(&cyl).unwrap().zeta_lin;
        assert!((zl / expect_zeta - 1.0).abs() < 0.03, "zeta_lin {zl}");
        let r = converged_reference(&cyl, 1e-4);
        // The reference agrees with linear theory (the hold is weakly nonlinear).
        assert!((r.zeta_sim / zl - 1.0).abs() < 1e-2, "reference zeta {} vs zeta_lin {zl}", r.zeta_sim);
        let e = check(&format!("k_delta {kd}"), &cyl, &SolverSettings::default(), &r);
        assert!(e.iter().all(|&x| x <= 1.0), "k_delta {kd}: {e:?}");
    }
}

/// (c) End stops (K_s 5e9, D_s 1e6) with the piston bouncing on the lower stop every cycle:
/// DOP853 converges as rtol tightens (no step-size underflow at 1e-12) to the reference, and
/// the default meets the bounds.
#[test]
fn end_stops_converge_to_the_reference() {
    let cyl = case(0.1667, Direction::Lower, &[("stop_stiffness", "5e9"), ("stop_damping", "1e6"), ("t_end", "8")]);
    let rec = reference(&cyl, 1e-6);
    assert!(rec.n_events > 50, "the case should bounce on the stop: {} contact switches", rec.n_events);
    let r = converged_reference(&cyl, 1e-6);
    let mut last = f64::INFINITY;
    for rtol in [1e-8, 1e-10, 1e-12] {
        let mut s = settings(MethodKind::Dop853, Some(rtol));
        s.atol_x = 1e-14;
        s.atol_v = 1e-14;
        s.atol_p = 1e-6;
        let e = check(&format!("dop853 rtol {rtol:e}"), &cyl, &s, &r);
        let worst = e.iter().copied().fold(0.0, f64::max);
        assert!(worst <= 1.0, "rtol {rtol:e}: {e:?}");
        assert!(worst < last || worst < 1e-2, "rtol {rtol:e}: no convergence ({worst:e} after {last:e})");
        last = worst;
    }
    assert!(last < 0.05, "rtol 1e-12 is not converged: {last:e}");
    let e = check("default", &cyl, &SolverSettings::default(), &r);
    assert!(e.iter().all(|&x| x <= 1.0), "{e:?}");
}

/// (d) Heavy damping (ζ 0.34): the swing decays into rounding within the record. Every method
/// counts the extrema above the noise floor (MODEL.md choice 12) and so agrees with the
/// reference within the bounds, or says NaN with a message.
#[test]
fn heavy_damping_noise_floor_every_method() {
    for (h, dir) in [(5.0, Direction::Hoist), (2.0, Direction::Lower)] {
        let cyl = case(h, dir, &[("k_delta", "1e6"), ("viscosity_cst", "1000")]);
        let r = converged_reference(&cyl, 1e-4);
        let raw = reference(&cyl, 1e-4);
        assert!(r.n_ext < raw.ext.len(), "{dir} H={h}: the noise floor should cut ({} of {})", r.n_ext, raw.ext.len());
        for m in [MethodKind::Taylor, MethodKind::Dop853, MethodKind::Dopri5] {
            let o = simulate(&cyl, &settings(m, None));
            assert_eq!(o.status, Status::Ok);
            let e = errors(&of_output(&o), &r);
            println!("{dir} H={h} {m:?}: {} '{}'", show(&e), o.message);
            // DOPRI5 misses the bounds at the default tolerances in general (MODEL.md, Solver:
            // "Why not DOPRI5"); here it must count the same extrema (f_sim within 1e-4).
            let allowed = if m == MethodKind::Dopri5 { 100.0 } else { 1.0 };
            for (k, x) in e.iter().enumerate() {
                assert!(*x <= allowed, "{dir} H={h} {m:?}: metric {k} is {x:e} times its bound");
            }
            if o.f_sim.is_nan() || o.zeta_sim.is_nan() {
                assert!(o.message.contains("noise floor") || o.message.contains("no oscillation"), "{m:?}: NaN without a message");
            }
        }
    }
}

/// (d) An extremum within 1e-12 s of t_end: every method drops it (choice 12's end gap), so the
/// counts agree.
#[test]
fn an_extremum_at_t_end_is_counted_by_no_method() {
    let cyl = case(5.0, Direction::Hoist, &[]);
    let rec = reference(&cyl, 1e-4);
    let last_max = rec.ext.iter().rev().find(|e| e.is_max).unwrap().t;
    for dt in [-4e-13, 0.0, 4e-13] {
        let set = [("t_end", format!("{}", last_max + dt))];
        let cyl = case(5.0, Direction::Hoist, &[(set[0].0, set[0].1.as_str())]);
        let r = metrics(&reference(&cyl, 1e-4), cyl.inputs.t_end);
        for m in [MethodKind::Taylor, MethodKind::Dop853, MethodKind::Dopri5] {
            let o = simulate(&cyl, &settings(m, None));
            // The same number of maxima as the reference: f_sim within its bound (one maximum
            // more or less moves it by ~1/150 = 7e-3).
            let f_err = (o.f_sim - r.f_sim).abs() / r.f_sim;
            println!("t_end = t_max {dt:+e}: {m:?} f_sim {} vs {} ({f_err:.1e})", o.f_sim, r.f_sim);
            assert!(f_err < 1e-5, "{m:?}, t_end = last max {dt:+e}: f_sim {} vs reference {}", o.f_sim, r.f_sim);
        }
    }
}

/// The largest local angular frequency of the oil springs (ω² = E (A_L/(x + L0) + A_U/(S − x +
/// L0))/m, MODEL.md, Solver) over the travel from H to x_nom, where it is largest at an end.
fn omega_max(cyl: &Cylinder) -> f64 {
    let md = Model::new(cyl);
    let p = &cyl.inputs;
    let sign = if p.direction == Direction::Hoist { 1.0 } else { -1.0 };
    let w2 = |x: f64| md.e * (md.al / (x + md.l0) + md.au / (md.s - x + md.l0)) / md.m;
    let x_nom = p.h + sign * p.speed * p.t_move;
    w2(p.h).max(w2(x_nom)).sqrt()
}

/// (b) Very low physical damping over random cases (issue 19 part 2(b): "with k_delta scaled by
/// 0.005 over random cases, 10 of 160 single runs fail"): 160 cases uniform over the bench
/// workload's ranges (H 0.2-9.8 m, bore 0.25-0.35 m, k_delta (2e3-4e4) × 0.005, k_l 0.5-1.5,
/// either direction, each built-in oil; zeta_lin 1.7e-9 to 1.6e-6), and 12 more with k_l =
/// 0.01, viscosity 0.1 cSt and k_delta set for zeta_lin log-uniform in 1e-10 to 1e-9. Each
/// against the RK4 reference (converged: h and h/2 within 1 % of every bound, ω_max·h ≤
/// 2.5e-3), every default output within its MODEL.md bound. All failing cases are listed
/// before the test fails.
///
/// Measured 2026-12-17 (`cargo test --release --features fault-injection --test hard_regimes
/// very_low_damping_at_random -- --nocapture`, 17 s): all 172 meet every bound, the largest
/// errors 0.29 and 0.25 of the zeta_sim bound (#163, #171: zeta_lin 4.0e-10 and 7.5e-10),
/// then 0.22 (#126, zeta_lin 1.4e-7). #12 (lower from H = 0.26988 m, Skydrol LD-4, bore
/// 0.25200 m, k_delta 127.77, k_l 0.54247, zeta_lin 4.1702e-8, the stop at x_nom = 0.103 m near
/// the lower end) was outside before model version 8: zeta_sim 4.1109e-8, 1.42x its 1e-2 bound,
/// the step set by the series' error bound; the Taylor method's rtol now follows the known
/// damping for 1e-8 <= zeta < 3e-7 (docs/MODEL.md, Solver), and its error is 4.5e-3 of the
/// bound. Scaling rtol below zeta = 1e-8 too made #163 and #170 fail (2-5x): there the step
/// angle does the work.
#[test]
fn very_low_damping_at_random_meets_the_bounds() {
    let oils = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"];
    let mut rng = Lcg(0x2545_f491_4f6c_dd1d);
    let mut failures = Vec::new();
    let (mut zmin, mut zmax, mut worst) = (f64::INFINITY, 0.0_f64, 0.0_f64);
    for k in 0..172 {
        let h = rng.uniform(0.2, 9.8);
        let dir = if rng.uniform(0.0, 1.0) < 0.5 { Direction::Hoist } else { Direction::Lower };
        let oil = oils[(rng.uniform(0.0, 3.0) as usize).min(2)];
        let bore = rng.uniform(0.25, 0.35);
        let mut set = vec![("oil", oil.to_string()), ("bore", bore.to_string())];
        if k < 160 {
            set.push(("k_delta", (0.005 * rng.uniform(2e3, 4e4)).to_string()));
            set.push(("k_l", rng.uniform(0.5, 1.5).to_string()));
        } else {
            // zeta_lin ∝ k_delta: scale a first guess to the target.
            let target = 10f64.powf(rng.uniform(-10.0, -9.0));
            let base = [("oil", oil), ("bore", &*bore.to_string()), ("k_delta", "1"), ("k_l", "0.01"), ("viscosity_cst", "0.1")];
            let z1 = hydrosweep::model::linear::analyse(&case(h, dir, &base)).unwrap().zeta_lin;
            set.push(("k_delta", (target / z1).to_string()));
            set.push(("k_l", "0.01".into()));
            set.push(("viscosity_cst", "0.1".into()));
        }
        let set_ref: Vec<(&str, &str)> = set.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let cyl = case(h, dir, &set_ref);
        let zl = hydrosweep::model::linear::analyse(&cyl).unwrap().zeta_lin;
        zmin = zmin.min(zl);
        zmax = zmax.max(zl);
        let name = format!("#{k}: H {h} {dir} {set:?} (zeta_lin {zl:.3e})");
        let r = converged_reference(&cyl, (2.5e-3 / omega_max(&cyl)).min(1e-4));
        let e = check(&name, &cyl, &SolverSettings::default(), &r);
        let meets = e.iter().all(|&x| x <= 1.0);
        worst = e.iter().copied().fold(worst, f64::max);
        if !meets {
            failures.push(format!("{name}: errors in units of the bounds (f, zeta, amp, center, v_max, p) {}", show(&e)));
        }
    }
    println!("zeta_lin {zmin:.2e} to {zmax:.2e}; the largest error {worst:.3e} of its bound");
    assert!(zmin < 1.5e-10 && zmax > 1e-6, "zeta_lin {zmin:e} to {zmax:e}");
    assert!(failures.is_empty(), "{} of 172 cases:\n{}", failures.len(), failures.join("\n"));
}

/// Every case at the default settings against its converged RK4 reference at step `h`, one
/// thread each: (name, errors in units of the bounds, the run's output). A run must be `ok`.
fn default_against_reference(cases: &[(String, Cylinder)], h: f64) -> Vec<(String, [f64; 6], RunOutput)> {
    std::thread::scope(|sc| {
        let handles: Vec<_> = cases
            .iter()
            .map(|(name, cyl)| {
                sc.spawn(move || {
                    let r = converged_reference(cyl, h);
                    let o = simulate(cyl, &SolverSettings::default());
                    assert_eq!(o.status, Status::Ok, "{name}: {}", o.message);
                    (name.clone(), errors(&of_output(&o), &r), o)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

/// A random case of an extension class of issue 29 (fixed seed), as `--set` pairs.
fn random_extension_case(class: usize, r: &mut Lcg) -> (f64, Direction, Vec<(&'static str, String)>) {
    let dir = if r.uniform(0.0, 1.0) < 0.5 { Direction::Hoist } else { Direction::Lower };
    let log = |r: &mut Lcg, a: f64, b: f64| (a.ln() + (b.ln() - a.ln()) * r.uniform(0.0, 1.0)).exp();
    let lin = |r: &mut Lcg, a: f64, b: f64| a + (b - a) * r.uniform(0.0, 1.0);
    let oils = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"];
    let mut s: Vec<(&'static str, String)> = vec![
        ("oil", oils[(r.uniform(0.0, 1.0) * 3.0) as usize % 3].to_string()),
        ("bore", format!("{}", lin(r, 0.25, 0.35))),
        ("k_delta", format!("{}", log(r, 2e3, 4e4))),
        ("k_l", format!("{}", lin(r, 0.5, 2.0))),
    ];
    let h = lin(r, 0.5, 9.5);
    fn put(s: &mut Vec<(&'static str, String)>, k: &'static str, v: f64) {
        s.push((k, format!("{v}")));
    }
    match class {
        0 => {
            put(&mut s, "air_fraction", log(r, 1e-3, 2e-2));
            put(&mut s, "polytropic_index", lin(r, 1.0, 1.4));
            put(&mut s, "friction_coulomb", lin(r, 500.0, 1e4));
            put(&mut s, "friction_breakaway_ratio", lin(r, 1.0, 1.5));
            put(&mut s, "friction_v_breakaway", log(r, 1e-3, 5e-3));
            put(&mut s, "friction_viscous", log(r, 1e2, 1e5));
            put(&mut s, "friction_pressure", log(r, 1e-6, 1e-5));
            put(&mut s, "leak_internal", log(r, 1e-13, 1e-11));
            put(&mut s, "leak_external_lower", log(r, 1e-14, 1e-12));
            put(&mut s, "wall_compliance", log(r, 1e-11, 1e-9));
        }
        1 => {
            put(&mut s, "air_fraction", log(r, 1e-3, 2e-2));
            put(&mut s, "polytropic_index", lin(r, 1.0, 1.4));
            put(&mut s, "leak_internal", log(r, 1e-13, 1e-11));
            put(&mut s, "leak_external_upper", log(r, 1e-14, 1e-12));
            put(&mut s, "wall_compliance", log(r, 1e-11, 1e-9));
        }
        _ => {
            s.push(("hold", "rod_vented".to_string()));
            put(&mut s, "vent_conductance", log(r, 1e-12, 1e-8));
            put(&mut s, "air_fraction", log(r, 1e-3, 1e-2));
        }
    }
    (h, dir, s)
}

fn case_of(h: f64, dir: Direction, set: &[(&str, String)]) -> Cylinder {
    let pairs: Vec<(&str, &str)> = set.iter().map(|(k, v)| (*k, v.as_str())).collect();
    case(h, dir, &pairs)
}

/// Issue 29: every default output of the extension classes within its MODEL.md bound against
/// this file's RK4 on the extended right-hand side (converged: h and h/2 within 1 % of every
/// bound). The three commands of the issue, hoists that bounce on the upper stop every cycle,
/// and random cases (seed 29) of "air + friction + leakage + wall", "air + leakage + wall" and
/// "vented hold".
#[test]
fn extension_terms_meet_the_bounds_against_the_independent_reference() {
    let mut cases: Vec<(String, Cylinder)> = vec![
        ("issue 29 (1): stops, air, leakage; a drift".into(), case(9.830859613333335, Direction::Hoist, &[
            ("oil", "ISO VG32"), ("bore", "0.2925"), ("k_delta", "4048.38"), ("k_l", "0.8686"), ("stop_stiffness", "593333000.0"),
            ("stop_damping", "0.0"), ("air_fraction", "0.0091212"), ("polytropic_index", "1.143"), ("leak_internal", "4.90119e-12"),
        ])),
        ("issue 29 (3): air, Stribeck and pressure friction, leakage".into(), case(3.5341, Direction::Hoist, &[
            ("oil", "Skydrol LD-4"), ("bore", "0.3392"), ("k_delta", "5156.02"), ("k_l", "1.003"), ("air_fraction", "0.00559159"),
            ("polytropic_index", "1.167"), ("friction_coulomb", "9898.4"), ("friction_breakaway_ratio", "1.305"),
            ("friction_v_breakaway", "0.00186229"), ("friction_pressure", "6.7294e-06"), ("leak_internal", "7.45339e-12"),
            ("leak_external_upper", "3.27816e-13"), ("leak_external_lower", "3.38179e-13"),
        ])),
        ("bouncing on the upper stop".into(), case(9.830980140643222, Direction::Hoist, &[
            ("oil", "Skydrol LD-4"), ("bore", "0.2673525211308645"), ("k_delta", "13471.96351071022"), ("k_l", "0.5178718707762274"),
            ("stop_stiffness", "1509347875.4254718"), ("stop_damping", "434198.09776176786"), ("air_fraction", "0.0013145416582518439"),
            ("leak_internal", "1.8151348565995273e-13"),
        ])),
    ];
    // A piston resting on its lower stop (in contact, leakage drifting it), where the audit's
    // first choice of reference (the Taylor series of the one right-hand side) was wrong.
    cases.push(("resting on the lower stop".into(), case(0.16680380976777723, Direction::Lower, &[
        ("oil", "Skydrol LD-4"), ("bore", "0.32691644394675373"), ("k_delta", "35667.400795047884"), ("k_l", "1.080469860728074"),
        ("stop_stiffness", "1329989293.8844218"), ("stop_damping", "473235.7384621984"), ("air_fraction", "0.006009725555745273"),
        ("leak_internal", "1.7027302776286215e-13"),
    ])));
    let mut rng = Lcg(29);
    for class in 0..3 {
        for k in 0..3 {
            let (h, dir, set) = random_extension_case(class, &mut rng);
            cases.push((format!("class {class} case {k}: H {h} {dir:?} {set:?}"), case_of(h, dir, &set)));
        }
    }
    let results: Vec<(String, [f64; 6], RunOutput)> = default_against_reference(&cases, 1e-5);
    for (name, e, o) in &results {
        println!("{name}: {} ('{}')", show(e), o.message);
    }
    for (name, e, _) in &results {
        assert!(e.iter().all(|&x| x <= 1.0), "{name}: {}", show(e));
    }
}

/// Issue 29's Taylor corner: the paper model nearly undamped (ζ_lin 1e-12 to 1e-10) near a
/// stroke end, where the series' error bound, not the cap, sets the step. Below ζ 1e-8 the
/// damping scaling now takes the absolute tolerances with rtol (`model::taylor_atol_scaled`):
/// the case (zeta_sim 7.77e-11 against 1.0001e-10 before) and random ones (seed 29)
/// meet every bound against the RK4 reference.
#[test]
fn nearly_undamped_holds_near_an_end_meet_the_bounds() {
    let mut cases: Vec<(String, Cylinder)> = vec![(
        "issue 29 (2)".into(),
        case(9.813333333333334, Direction::Hoist, &[("dead_length", "0.002"), ("k_delta", "10.0"), ("k_l", "0.01"), ("viscosity_cst", "26.7747")]),
    )];
    let mut rng = Lcg(2929);
    let oils = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"];
    for k in 0..5 {
        let dir = if rng.uniform(0.0, 1.0) < 0.5 { Direction::Hoist } else { Direction::Lower };
        let oil = oils[(rng.uniform(0.0, 3.0)) as usize % 3];
        let gap = rng.uniform(5e-3, 0.2);
        let travel = (2.0 / 60.0) * 5.0;
        let h = if dir == Direction::Hoist { 10.0 - gap - travel } else { gap + travel };
        let dead = format!("{}", rng.uniform(2e-3, 2e-2));
        let visc = format!("{}", (0.5f64.ln() + (30f64.ln() - 0.5f64.ln()) * rng.uniform(0.0, 1.0)).exp());
        let set = [("oil", oil), ("dead_length", dead.as_str()), ("k_delta", "10"), ("k_l", "0.01"), ("viscosity_cst", visc.as_str())];
        cases.push((format!("case {k}: H {h} {dir:?} {set:?}"), case(h, dir, &set)));
    }
    let results: Vec<(String, f64, [f64; 6])> =
        default_against_reference(&cases, 5e-6).into_iter().map(|(name, e, o)| (name, o.linear.zeta_lin, e)).collect();
    for (name, z, e) in &results {
        println!("{name} (zeta_lin {z:.3e}): {}", show(e));
    }
    for (name, z, e) in &results {
        assert!(*z < 1e-9, "{name}: zeta_lin {z:e} is not in the corner");
        assert!(e.iter().all(|&x| x <= 1.0), "{name}: {}", show(e));
    }
}
