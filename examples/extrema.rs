//! The x extrema of one case at the default settings and at the reference, side by side:
//! `cargo run --release --example extrema -- H DIRECTION [KEY=VALUE ...]`.
use hydrosweep::model::{Direction, OilCatalog, Params};
use hydrosweep::simulate::{simulate_with, MethodKind, SolverSettings, Workspace};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let h: f64 = a[0].parse().unwrap();
    let dir = if a[1] == "hoist" { Direction::Hoist } else { Direction::Lower };
    let mut p = Params::new(h, dir);
    for kv in &a[2..] {
        let (k, v) = kv.split_once('=').unwrap();
        p.set_str(k, v).unwrap();
    }
    let cyl = p.resolve(&OilCatalog::default()).unwrap();
    let mut ws = Workspace::default();
    let d = simulate_with(&cyl, &SolverSettings::default(), &mut ws, None);
    let ed = ws.extrema.clone();
    let r = simulate_with(&cyl, &SolverSettings::reference(MethodKind::Dop853), &mut ws, None);
    let er = ws.extrema.clone();
    println!("default f_sim {} n_ext {} | reference f_sim {} n_ext {}", d.f_sim, ed.len(), r.f_sim, er.len());
    for k in 0..ed.len().max(er.len()) {
        let f = |e: Option<&hydrosweep::simulate::tracker::Extremum>| e.map(|e| format!("{:.9} {:.9} {}", e.t, e.x, if e.is_max { "max" } else { "min" })).unwrap_or_default();
        println!("{k:4} {:40} {}", f(ed.get(k)), f(er.get(k)));
    }
}
