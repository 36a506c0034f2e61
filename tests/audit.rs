//! Issue 29: the tolerance rule, the drift floor, end stops, and the dataset's accuracy audit
//! (docs/MODEL.md, "Solver" and "The accuracy audit"). The reference of every check here is
//! `simulate::audit`: DOP853 at rtol 1e-12 with the absolute tolerances scaled with it, itself
//! checked by a second level at rtol 1e-13.

mod common;
use common::*;
use hydrosweep::model::{Cylinder, Direction, OilCatalog, Params};
use hydrosweep::simulate::{audit, MethodKind, SolverSettings};

fn case(h: f64, dir: Direction, set: &[(&str, &str)]) -> Cylinder {
    let mut p = Params::new(h, dir);
    for (k, v) in set {
        p.set_str(k, v).unwrap();
    }
    p.resolve(&OilCatalog::default()).unwrap()
}

/// Issue 29's friction example (air, Stribeck friction, pressure friction, leakage).
fn friction_case() -> Cylinder {
    case(3.5341, Direction::Hoist, &[
        ("oil", "Skydrol LD-4"), ("bore", "0.3392"), ("k_delta", "5156.02"), ("k_l", "1.003"), ("air_fraction", "0.00559159"),
        ("polytropic_index", "1.167"), ("friction_coulomb", "9898.4"), ("friction_breakaway_ratio", "1.305"),
        ("friction_v_breakaway", "0.00186229"), ("friction_pressure", "6.7294e-06"), ("leak_internal", "7.45339e-12"),
        ("leak_external_upper", "3.27816e-13"), ("leak_external_lower", "3.38179e-13"),
    ])
}

/// Issue 29's first example: end stops, air and leakage, the stop 7 mm from the upper end; the
/// swing decays onto the leakage's drift.
fn drift_case() -> Cylinder {
    case(9.830859613333335, Direction::Hoist, &[
        ("oil", "ISO VG32"), ("bore", "0.2925"), ("k_delta", "4048.38"), ("k_l", "0.8686"), ("stop_stiffness", "593333000.0"),
        ("stop_damping", "0.0"), ("air_fraction", "0.0091212"), ("polytropic_index", "1.143"), ("leak_internal", "4.90119e-12"),
    ])
}

#[test]
fn rtol_alone_converges_to_the_reference() {
    // No atol set: SolverSettings::at_rtol scales them with rtol. The worst ratio to bound must
    // fall as rtol tightens and be far inside the bounds at 1e-12.
    for (name, cyl) in [("friction", friction_case()), ("drift", drift_case())] {
        let mut last = f64::INFINITY;
        for rtol in [1e-6, 1e-8, 1e-10, 1e-12] {
            let s = SolverSettings { method: MethodKind::Dop853, ..SolverSettings::at_rtol(rtol) };
            let a = audit::audit(&cyl, &s);
            assert!(a.converged, "{name}: the reference did not converge");
            let w = a.worst();
            eprintln!("{name} rtol {rtol:e}: worst ratio {w:e}");
            assert!(w < last || w < 1e-3, "{name} rtol {rtol:e}: {w:e} after {last:e}: no convergence");
            last = w;
        }
        assert!(last < 1e-3, "{name}: rtol 1e-12 alone is not a reference ({last:e})");
    }
    // The defaults are what the rule gives at 2e-8, bit for bit.
    assert_eq!(SolverSettings::at_rtol(2e-8), SolverSettings::default());
}

#[test]
fn the_flags_and_the_spec_scale_an_unset_atol_with_rtol() {
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--rtol", "1e-12", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "t.toml", "name = \"t\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\n[solver]\nrtol = 1e-12\natol_p = 1e-3\n");
    let plan = hydrosweep::study::Plan::from_file(&spec, true).unwrap();
    let s = plan.solver();
    let r = SolverSettings::at_rtol(1e-12);
    assert_eq!((s.atol_x, s.atol_v, s.atol_p), (r.atol_x, r.atol_v, 1e-3));
}

#[test]
fn a_swing_that_turns_into_a_drift_meets_its_bounds_and_says_so() {
    let a = audit::audit(&drift_case(), &SolverSettings::default());
    assert!(a.converged);
    assert!(a.worst() <= 1.0, "{:?}", a.checks);
    assert!(a.run.message.contains("turned into a drift"), "{}", a.run.message);
    assert!(a.reference.message.contains("turned into a drift"), "{}", a.reference.message);
}

#[test]
fn end_stops_bouncing_every_cycle_meet_their_bounds() {
    // Three hoists that bounce on the upper stop every cycle (examples/ext_accuracy, class 2):
    // f_sim was 10-34x its bound before the contact's time scale capped the step.
    for (h, oil, bore, kd, kl, ks, ds, air, leak) in [
        (9.830980140643222, "Skydrol LD-4", "0.2673525211308645", "13471.96351071022", "0.5178718707762274", "1509347875.4254718", "434198.09776176786", "0.0013145416582518439", "1.8151348565995273e-13"),
        (9.830366813328633, "Skydrol LD-4", "0.31774527675675857", "9332.861585589682", "1.4255009897421957", "162505385.4842009", "0", "0.0019613357500519305", "2.1622028576497645e-12"),
        (9.831106430777236, "ISO VG32", "0.3240446924630085", "15372.440176800226", "1.1288487304952286", "2282264564.315334", "76557.90439356002", "0.0063933598254590955", "3.9830566064052445e-13"),
    ] {
        let cyl = case(h, Direction::Hoist, &[("oil", oil), ("bore", bore), ("k_delta", kd), ("k_l", kl), ("stop_stiffness", ks), ("stop_damping", ds), ("air_fraction", air), ("leak_internal", leak)]);
        let a = audit::audit(&cyl, &SolverSettings::default());
        assert!(a.converged, "H {h}");
        assert!(a.worst() <= 1.0, "H {h}: {:?}", a.checks.iter().filter(|c| c.ratio > 1.0).collect::<Vec<_>>());
    }
}

const LOOSE: &str = "name = \"loose\"\n[[grid]]\nH = { linspace = [0.5, 9.5, 10] }\ndirection = [\"hoist\", \"lower\"]\n[solver]\nmethod = \"dopri5\"\nrtol = 1e-3\n";
const GOOD: &str = "name = \"good\"\n[[grid]]\nH = { linspace = [0.5, 9.5, 10] }\ndirection = [\"hoist\", \"lower\"]\n";

#[test]
fn a_loose_tolerance_is_caught_by_the_audit_and_exits_4() {
    let d = tempfile::tempdir().unwrap();
    let good = write_spec(d.path(), "good.toml", GOOD);
    let out = d.path().join("G");
    let o = run(&["run", good.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("accuracy audit: 8 runs"), "{}", text(&o));
    assert!(out.join("audit.parquet").is_file());
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(0), "{}", text(&st));
    assert!(text(&st).contains("within its MODEL.md bound"), "{}", text(&st));
    // Every ratio of the good dataset's audit is at most 1, and the file holds 8 runs × 9 outputs.
    let audited = rows_of_file(&out.join("audit.parquet"));
    assert_eq!(audited.len(), 8 * audit::OUTPUTS.len());

    let loose = write_spec(d.path(), "loose.toml", LOOSE);
    let out = d.path().join("L");
    let o = run(&["run", loose.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(text(&o).contains("not vouched for") && text(&o).contains("f_sim"), "{}", text(&o));
    // Complete all the same: every run is there.
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(4), "{}", text(&st));
    assert!(text(&st).contains("not vouched for"), "{}", text(&st));
    assert_eq!(rows(&out, "runs").len(), 20);
    // A damaged audit is an error (exit 1), not a pass.
    let p = out.join("audit.parquet");
    let mut bytes = std::fs::read(&p).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 1;
    std::fs::write(&p, bytes).unwrap();
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(1), "{}", text(&st));
    assert!(text(&st).contains("checksum record"), "{}", text(&st));
    // --resume writes it again (the same runs, the same bytes as a fresh audit).
    let o = run(&["run", loose.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--quiet"]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(4), "{}", text(&st));
}

#[test]
fn the_audit_sample_is_spread_over_the_plan_and_the_same_on_every_shard() {
    use hydrosweep::runner::audit::{default_count, ranks};
    assert_eq!(default_count(20), 8);
    assert_eq!(default_count(5), 5);
    assert_eq!(default_count(100_000), 100);
    let r = ranks(1000, 8);
    assert_eq!(r, vec![62, 187, 312, 437, 562, 687, 812, 937]);
    // Two shards of one plan audit 8 runs together, each its own.
    let d = tempfile::tempdir().unwrap();
    let good = write_spec(d.path(), "good.toml", &format!("{GOOD}[output]\nchunk_runs = 2\n"));
    let out = d.path().join("S");
    for i in 0..2 {
        let o = run(&["run", good.to_str().unwrap(), "--out", out.to_str().unwrap(), "--shard", &format!("{i}/2"), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    }
    let n: usize = (0..2).map(|i| rows_of_file(&out.join(format!("audit-shard-{i}-of-2.parquet"))).len()).sum();
    assert_eq!(n, 8 * audit::OUTPUTS.len());
}

#[test]
fn case_audit_prints_the_run_beside_its_reference_and_exits_4_over_a_bound() {
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--audit"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains("accuracy audit: reference dop853 at rtol 1e-12") && t.contains("converged"), "{t}");
    for (name, _) in audit::OUTPUTS {
        assert!(t.lines().any(|l| l.starts_with(name)), "{name} in {t}");
    }
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--audit", "--json", "--method", "dopri5", "--rtol", "1e-3"]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["audit"]["worst_ratio"].as_f64().unwrap() > 1.0, "{v}");
    assert_eq!(v["audit"]["checks"].as_array().unwrap().len(), audit::OUTPUTS.len());
}

#[test]
fn every_default_spec_audits_within_its_bounds() {
    // The specs in sweeps/ (not the measurement and cluster ones): each run's audit has every
    // ratio at most 1, and run and status exit 0.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut specs: Vec<std::path::PathBuf> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).collect();
    specs.extend(std::fs::read_dir(root.join("sensitivity")).unwrap().map(|e| e.unwrap().path()));
    specs.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    specs.sort();
    assert!(specs.len() >= 10, "{specs:?}");
    let d = tempfile::tempdir().unwrap();
    for (k, spec) in specs.iter().enumerate() {
        let out = d.path().join(format!("d{k}"));
        let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}: {}", spec.display(), text(&o));
        let is_cylinder = !std::fs::read_to_string(spec).unwrap().contains("model = \"");
        if is_cylinder {
            assert!(text(&o).contains("accuracy audit:") && out.join("audit.parquet").is_file(), "{}: {}", spec.display(), text(&o));
            let st = run(&["status", out.to_str().unwrap()]);
            assert_eq!(st.status.code(), Some(0), "{}: {}", spec.display(), text(&st));
            assert!(text(&st).contains("within its MODEL.md bound"), "{}: {}", spec.display(), text(&st));
        }
    }
}

#[test]
fn the_realistic_spec_at_rtol_1e_3_is_caught() {
    // The deliberately loose tolerance on the realistic spec (air, friction, leakage,
    // end stops: DOP853 with no step cap from friction): the audit sees f_sim 15x its bound.
    // (The paper model at rtol 1e-3 stays within its bounds: its steps are capped by the
    // swing's frequency, and the audit says so rather than crying wolf.)
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let body = std::fs::read_to_string(root.join("realistic.toml")).unwrap();
    assert!(!body.contains("[solver]"));
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "loose.toml", &format!("{body}\n[solver]\nrtol = 1e-3\n"));
    let out = d.path().join("R");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(text(&o).contains("f_sim") && text(&o).contains("its bound"), "{}", text(&o));
}
