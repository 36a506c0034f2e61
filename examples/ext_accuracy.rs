//! The accuracy of the default settings on random cases of each class of issue 29 (extension
//! terms and the paper model's hard corners), against the audit's reference
//! (`simulate::audit`): `cargo run --release --example ext_accuracy -- [N_PER_CLASS] [SEED]`.
//! Prints each class's worst ratio per output and every case over its bound.
use hydrosweep::model::{Direction, OilCatalog, Params};
use hydrosweep::simulate::{audit, SolverSettings};
use rayon::prelude::*;

struct Lcg(u64);
impl Lcg {
    fn u(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.u()
    }
    fn log(&mut self, a: f64, b: f64) -> f64 {
        (a.ln() + (b.ln() - a.ln()) * self.u()).exp()
    }
}

/// A random case of class `class` (the table of issue 29), as (H, direction, sets).
fn random_case(class: usize, r: &mut Lcg) -> (f64, Direction, Vec<(String, String)>) {
    let dir = if r.u() < 0.5 { Direction::Hoist } else { Direction::Lower };
    let oils = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"];
    let mut s: Vec<(String, String)> = vec![
        ("oil".into(), oils[(r.u() * 3.0) as usize % 3].into()),
        ("bore".into(), format!("{}", r.range(0.25, 0.35))),
        ("k_delta".into(), format!("{}", r.log(2e3, 4e4))),
        ("k_l".into(), format!("{}", r.range(0.5, 2.0))),
    ];
    let mut h = r.range(0.5, 9.5);
    fn put(s: &mut Vec<(String, String)>, k: &str, v: f64) {
        s.push((k.to_string(), format!("{v}")));
    }
    match class {
        0 => {
            put(&mut s, "air_fraction", r.log(1e-3, 2e-2));
            put(&mut s, "polytropic_index", r.range(1.0, 1.4));
            put(&mut s, "friction_coulomb", r.range(500.0, 1e4));
            put(&mut s, "friction_breakaway_ratio", r.range(1.0, 1.5));
            put(&mut s, "friction_v_breakaway", r.log(5e-4, 5e-3));
            put(&mut s, "friction_viscous", r.log(1e2, 1e5));
            put(&mut s, "friction_pressure", r.log(1e-6, 1e-5));
            put(&mut s, "leak_internal", r.log(1e-13, 1e-11));
            put(&mut s, "leak_external_lower", r.log(1e-14, 1e-12));
            put(&mut s, "wall_compliance", r.log(1e-11, 1e-9));
        }
        1 => {
            put(&mut s, "air_fraction", r.log(1e-3, 2e-2));
            put(&mut s, "polytropic_index", r.range(1.0, 1.4));
            put(&mut s, "leak_internal", r.log(1e-13, 1e-11));
            put(&mut s, "leak_external_upper", r.log(1e-14, 1e-12));
            put(&mut s, "wall_compliance", r.log(1e-11, 1e-9));
        }
        2 => {
            // End stops; the stop within 0-3 mm of an end (x_stop = H ± speed·t_move).
            let travel = (2.0 / 60.0) * 5.0;
            let gap = r.range(0.0, 3e-3);
            h = if dir == Direction::Hoist { 10.0 - gap - travel } else { gap + travel };
            put(&mut s, "stop_stiffness", r.log(1e8, 1e10));
            put(&mut s, "stop_damping", if r.u() < 0.5 { 0.0 } else { r.log(1e4, 1e6) });
            put(&mut s, "air_fraction", r.log(1e-3, 1e-2));
            put(&mut s, "leak_internal", r.log(1e-13, 1e-11));
        }
        3 => {
            s.push(("hold".into(), "rod_vented".into()));
            put(&mut s, "vent_conductance", r.log(1e-12, 1e-8));
            put(&mut s, "air_fraction", r.log(1e-3, 1e-2));
        }
        _ => {
            // The paper model, nearly undamped, near a stroke end.
            let travel = (2.0 / 60.0) * 5.0;
            let gap = r.range(5e-3, 0.2);
            h = if dir == Direction::Hoist { 10.0 - gap - travel } else { gap + travel };
            s.truncate(1);
            put(&mut s, "dead_length", r.range(2e-3, 2e-2));
            put(&mut s, "k_delta", 10.0);
            put(&mut s, "k_l", 0.01);
            put(&mut s, "viscosity_cst", r.log(0.1, 30.0));
        }
    }
    (h, dir, s)
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(12);
    let seed: u64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(29);
    let names = ["air+friction+leak+wall", "air+leak+wall", "end stops near an end", "vented hold", "paper, low zeta near an end"];
    for (class, name) in names.iter().enumerate() {
        let mut r = Lcg(seed * 1000 + class as u64);
        let cases: Vec<_> = (0..n).map(|_| random_case(class, &mut r)).collect();
        let results: Vec<_> = cases
            .par_iter()
            .map(|(h, dir, sets)| {
                let mut p = Params::new(*h, *dir);
                for (k, v) in sets {
                    p.set_str(k, v).unwrap();
                }
                let cyl = p.resolve(&OilCatalog::default()).unwrap();
                (audit::audit(&cyl, &SolverSettings::default()), h, dir, sets)
            })
            .collect();
        let mut worst = [0.0f64; 9];
        let mut over = 0;
        let mut unconverged = 0;
        for (a, h, dir, sets) in &results {
            for (k, c) in a.checks.iter().enumerate() {
                worst[k] = worst[k].max(c.ratio);
            }
            if !a.converged {
                unconverged += 1;
            }
            if a.worst() > 1.0 {
                over += 1;
                let bad: Vec<String> = a.checks.iter().filter(|c| c.ratio > 1.0).map(|c| format!("{} {:.3}x ({} vs {})", c.output, c.ratio, c.value, c.reference)).collect();
                let args: Vec<String> = sets.iter().map(|(k, v)| format!("--set {k}='{v}'")).collect();
                println!("  over: --H {h} --direction {} {} : {} {}", if **dir == Direction::Hoist { "hoist" } else { "lower" }, args.join(" "), bad.join(", "), if a.converged { "" } else { "[reference not converged]" });
                println!("        message: {}", a.run.message);
            }
        }
        let w: Vec<String> = audit::OUTPUTS.iter().zip(worst).map(|((o, _), w)| format!("{o} {w:.2e}")).collect();
        println!("{name}: {n} cases, {over} over a bound, {unconverged} references not converged; worst: {}", w.join(", "));
    }
}
