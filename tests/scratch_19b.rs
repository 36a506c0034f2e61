use hydrosweep::model::{Cylinder, Direction, OilCatalog, Params};
use hydrosweep::simulate::{simulate_taylor_all_terms, SolverSettings, Workspace};
fn case(h: f64, dir: Direction, set: &[(&str, &str)]) -> Cylinder {
    let mut p = Params::new(h, dir);
    for (k, v) in set { p.set_str(k, v).unwrap(); }
    p.resolve(&OilCatalog::default()).unwrap()
}
#[test]
fn scratch() {
    let cyl = case(1.0005, Direction::Lower, &[("speed", "0.2"), ("stop_stiffness", "5e9"), ("stop_damping", "1e6")]);
    let mut lists = vec![];
    for rtol in [1e-11, 1e-12] {
        let s = SolverSettings { rtol, atol_x: rtol * 0.1, atol_v: rtol * 0.01, atol_p: rtol * 1e6, ..SolverSettings::default() };
        let mut ws = Workspace::default();
        let _ = simulate_taylor_all_terms(&cyl, &s, &mut ws, None);
        lists.push(ws.extrema.iter().map(|e| (e.t, e.x, e.is_max)).collect::<Vec<_>>());
    }
    eprintln!("{} vs {}", lists[0].len(), lists[1].len());
    for i in 0..lists[0].len().max(lists[1].len()) {
        let a = lists[0].get(i); let b = lists[1].get(i);
        if a.map(|a| a.0) != b.map(|b| b.0) { eprintln!("{i}: {a:?} {b:?}"); }
        if i > 5 && i < 300 && a.is_some() && b.is_some() && (a.unwrap().0 - b.unwrap().0).abs() > 1e-6 { eprintln!("first diff {i}: {a:?} {b:?}"); break; }
    }
}
