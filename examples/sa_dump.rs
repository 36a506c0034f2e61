//! Dumps sensitivity designs, the Ishigami function's outputs on them and hydrosweep's
//! indices as JSON, for the SALib cross-check `analysis/tests/test_salib_math.py`.
//!
//!     cargo run --release --example sa_dump -- OUT_DIR
//!
//! Writes `OUT_DIR/sobol.json` (Saltelli design with second order, N = 1024), `sobol_nan.json`
//! (the same with failed rows) and `morris.json` (r = 50, p = 4).

use std::f64::consts::PI;
use std::path::PathBuf;

use hydrosweep::sensitivity::*;
use serde_json::json;

fn ishigami(x: &[f64]) -> f64 {
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

fn indices_json(si: &SobolIndices) -> serde_json::Value {
    json!({
        "n": si.n,
        "n_used": si.n_used,
        "S1": si.s1.iter().map(|e| e.value).collect::<Vec<_>>(),
        "ST": si.st.iter().map(|e| e.value).collect::<Vec<_>>(),
        "S1_conf": si.s1.iter().map(|e| e.conf).collect::<Vec<_>>(),
        "ST_conf": si.st.iter().map(|e| e.conf).collect::<Vec<_>>(),
        "S2": si.s2.iter().map(|p| json!([p.i, p.j, p.estimate.value])).collect::<Vec<_>>(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).ok_or("usage: sa_dump OUT_DIR")?);
    std::fs::create_dir_all(&dir)?;
    let factors: Vec<Factor> = ["x1", "x2", "x3"]
        .iter()
        .map(|n| Factor::new(*n, Dist::Uniform { a: -PI, b: PI }))
        .collect::<Result<_, _>>()?;
    let opts = BootstrapOptions { resamples: 100, conf_level: 0.95, seed: 1 };

    // Sobol' / Saltelli.
    let design = SobolDesign::new(3, 1024, true, 7)?;
    let mut unit = Vec::new();
    let mut x = Vec::new();
    let mut meta = Vec::new();
    let mut y = Vec::new();
    for id in 0..design.len() {
        let row = design.row(id)?;
        let xv: Vec<f64> = (0..3).map(|i| factors[i].ppf_f64(row.unit[i]).unwrap()).collect();
        y.push(ishigami(&xv));
        meta.push(json!([row.meta.sample, row.meta.matrix.as_str(), row.meta.factor]));
        unit.push(row.unit);
        x.push(xv);
    }
    let si = sobol_indices("y", design.layout(), &y, &opts)?;
    let doc = json!({
        "d": 3, "n": design.n(), "second_order": true,
        "unit": unit, "X": x, "meta": meta, "Y": y, "ours": indices_json(&si),
    });
    std::fs::write(dir.join("sobol.json"), serde_json::to_string(&doc)?)?;

    // The same with failed runs (NaN) in a few base points.
    let step = design.layout().step();
    let mut y_nan = y.clone();
    for (k, j) in [5usize, 99, 500, 1023].into_iter().enumerate() {
        y_nan[j * step + (3 * k) % step] = f64::NAN;
    }
    let si = sobol_indices("y", design.layout(), &y_nan, &opts)?;
    let y_json: Vec<Option<f64>> = y_nan.iter().map(|v| v.is_finite().then_some(*v)).collect();
    let doc = json!({ "d": 3, "second_order": true, "Y": y_json, "ours": indices_json(&si) });
    std::fs::write(dir.join("sobol_nan.json"), serde_json::to_string(&doc)?)?;

    // Morris.
    let md = MorrisDesign::new(3, 50, 4, 7)?;
    let mut unit = Vec::new();
    let mut y = Vec::new();
    for id in 0..md.len() {
        let row = md.row(id)?;
        let xv: Vec<f64> = (0..3).map(|i| factors[i].ppf_f64(row.unit[i]).unwrap()).collect();
        y.push(ishigami(&xv));
        unit.push(row.unit);
    }
    let mi = morris_indices("y", &md, &y, &opts)?;
    let doc = json!({
        "d": 3, "r": 50, "levels": 4, "unit": unit, "Y": y,
        "ours": {
            "mu": mi.mu,
            "mu_star": mi.mu_star.iter().map(|e| e.value).collect::<Vec<_>>(),
            "sigma": mi.sigma,
        },
    });
    std::fs::write(dir.join("morris.json"), serde_json::to_string(&doc)?)?;
    println!("wrote {}", dir.display());
    Ok(())
}
