//! Sweep specs and plans: malformed specs must be reported with file, line and key; good specs
//! must give the documented values, order and run ids.

use hydrosweep::bench;
use hydrosweep::model::{Direction, Params, Value};
use hydrosweep::study::Plan;
use hydrosweep::study::{Spec, SpecError};
use std::path::{Path, PathBuf};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn plan_of(text: &str) -> Result<Plan, SpecError> {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "spec", text);
    Plan::from_file(&path, false)
}

fn plan(text: &str) -> Plan {
    plan_of(text).unwrap_or_else(|e| panic!("{e}"))
}

fn nums(plan: &Plan, block: usize, key: &str) -> Vec<f64> {
    let axis = plan.grid().unwrap().blocks()[block].axes.iter().find(|a| a.key == key).unwrap();
    axis.values
        .iter()
        .map(|v| match v {
            Value::Num(x) => *x,
            other => panic!("{other} is not a number"),
        })
        .collect()
}

/// (label, spec text, expected line, expected key (None: no key), further substrings)
type Case = (&'static str, &'static str, usize, Option<&'static str>, &'static [&'static str]);

const MALFORMED: &[Case] = &[
    (
        "syntax_error",
        "name = \"x\"\n\n[[grid]]\nH = = 5\n",
        4,
        None,
        &["TOML syntax error"],
    ),
    (
        "duplicate_key",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\nH = [2]\n",
        5,
        Some("H"),
        &["duplicate key"],
    ),
    (
        "unknown_top_level_key",
        "nmae = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n",
        1,
        Some("nmae"),
        &["did you mean `name`?"],
    ),
    (
        "unknown_base_key",
        "name = \"x\"\n[base]\ndirection = \"hoist\"\nbroe = 0.3\n[[grid]]\nH = [1]\n",
        4,
        Some("base.broe"),
        &["did you mean `bore`?"],
    ),
    (
        "unknown_grid_key",
        "name = \"x\"\n[base]\nH = 5\ndirection = \"hoist\"\n\n[[grid]]\nbore = [0.3]\nrood = [0.1]\n",
        8,
        Some("grid[0].rood"),
        &["did you mean `rod`?", "parameter keys: mass, stroke"],
    ),
    (
        "unknown_oil_field",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n[oils.thin]\ndensty = 800\nviscosity_cst = 10\nbulk_modulus = 1e9\n",
        6,
        Some("oils.thin.densty"),
        &["did you mean `density`?"],
    ),
    (
        "unknown_solver_key",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n[solver]\nrtoll = 1e-6\n",
        6,
        Some("solver.rtoll"),
        &["did you mean `rtol`?"],
    ),
    (
        "unknown_output_key",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n[output]\ntimeserie = true\n",
        6,
        Some("output.timeserie"),
        &["did you mean `timeseries`?"],
    ),
    (
        "unknown_generator",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = { linspaec = [1, 2, 3] }\n",
        4,
        Some("grid[0].H.linspaec"),
        &["did you mean `linspace`?"],
    ),
    (
        "wrong_type_base",
        "name = \"x\"\n[base]\nbore = \"wide\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n",
        3,
        Some("base.bore"),
        &["a number"],
    ),
    (
        "wrong_type_base_list",
        "name = \"x\"\n[base]\nbore = [0.3, 0.4]\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n",
        3,
        Some("base.bore"),
        &["[[grid]]"],
    ),
    (
        "wrong_type_grid_item",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\noil = [\"ISO VG32\",\n  32]\n",
        6,
        Some("grid[0].oil"),
        &["a string naming an oil"],
    ),
    (
        "wrong_type_skip_invalid",
        "name = \"x\"\nskip_invalid = \"yes\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\n",
        2,
        Some("skip_invalid"),
        &["true or false"],
    ),
    (
        "scalar_in_grid",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = 5\n",
        4,
        Some("grid[0].H"),
        &["a list", "H = [5]", "[base]"],
    ),
    (
        "empty_list",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\nbore = []\n",
        5,
        Some("grid[0].bore"),
        &["empty list"],
    ),
    (
        "linspace_n_zero",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = { linspace = [1, 2, 0] }\n",
        4,
        Some("grid[0].H.linspace"),
        &["n = 0", "[1, 1000000]"],
    ),
    (
        "linspace_n_not_integer",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = { linspace = [1, 2, 2.5] }\n",
        4,
        Some("grid[0].H.linspace"),
        &["integer", "2.5"],
    ),
    (
        "logspace_n_negative",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\nk_delta = { logspace = [1e3, 1e4, -2] }\n",
        5,
        Some("grid[0].k_delta.logspace"),
        &["n = -2", "[1, 1000000]"],
    ),
    (
        "logspace_nonpositive_end",
        "name = \"x\"\n[[grid]]\nH = [1]\ndirection = [\"hoist\"]\nk_delta = { logspace = [0, 1e4, 3] }\n",
        5,
        Some("grid[0].k_delta.logspace"),
        &["(0, inf)", "not exponents"],
    ),
    (
        "range_wrong_sign",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = { range = [1, 5, -0.5] }\n",
        4,
        Some("grid[0].H.range"),
        &["wrong sign", "positive"],
    ),
    (
        "range_zero_step",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = { range = [1, 5, 0] }\n",
        4,
        Some("grid[0].H.range"),
        &["zero"],
    ),
    (
        "rod_not_thinner_than_bore",
        "name = \"x\"\n[base]\nH = 5\ndirection = \"hoist\"\n\n[[grid]]\nbore = [0.3]\nrod = [0.1, 0.35]\n",
        8,
        Some("grid[0].rod"),
        &["1 of 2 grid points are invalid", "skip_invalid", "run 1", "rod = 0.35", "(0, bore = 0.3)"],
    ),
    (
        "h_outside_stroke",
        "name = \"x\"\n[[grid]]\ndirection = [\"lower\"]\n\nH = [5, 12]\n",
        5,
        Some("grid[0].H"),
        &["run 1", "[0, stroke = 10]"],
    ),
    (
        "stop_outside_stroke",
        "name = \"x\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nbore = [0.3]\nH = [1, 9.9]\n",
        6,
        Some("grid[0].H"),
        &["x_nominal", "[0, stroke = 10]", "run 1"],
    ),
    (
        "t_ramp_over_half_t_move",
        "name = \"x\"\n[base]\nt_move = 5\nt_ramp = 3\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n",
        4,
        Some("base.t_ramp"),
        &["the plan's only point is invalid", "[0, t_move/2 = 2.5]"],
    ),
    (
        "unknown_oil",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\noil = [\"ISO VG32\", \"ISO VG46\"]\n",
        5,
        Some("grid[0].oil"),
        &["\"ISO VG46\"", "known oils: \"ISO VG32\", \"Skydrol LD-4\", \"Skydrol 500B-4\""],
    ),
    (
        "custom_oil_missing_field",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n\n[oils.\"My oil\"]\ndensity = 870\nviscosity_cst = 32\n",
        6,
        Some("oils.\"My oil\".bulk_modulus"),
        &["missing"],
    ),
    (
        "custom_oil_nonpositive",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[oils.thin]\ndensity = -870\nviscosity_cst = 32\nbulk_modulus = 1e9\n",
        6,
        Some("oils.thin.density"),
        &["(0, inf)"],
    ),
    (
        "custom_oil_redefines_builtin",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[oils.\"ISO VG32\"]\ndensity = 870\nviscosity_cst = 32\nbulk_modulus = 1e9\n",
        5,
        Some("oils.\"ISO VG32\""),
        &["built-in"],
    ),
    (
        "nan_in_base",
        "name = \"x\"\n[base]\nmass = nan\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n",
        3,
        Some("base.mass"),
        &["not a finite number"],
    ),
    (
        "inf_in_grid",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = [1, +inf]\n",
        4,
        Some("grid[0].H"),
        &["inf is not a finite number"],
    ),
    (
        "inf_in_generator",
        "name = \"x\"\n[[grid]]\ndirection = [\"hoist\"]\nH = { linspace = [1, -inf, 3] }\n",
        4,
        Some("grid[0].H.linspace"),
        &["not a finite number"],
    ),
    (
        "nan_in_oil",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[oils.thin]\ndensity = 800\nviscosity_cst = nan\nbulk_modulus = 1e9\n",
        7,
        Some("oils.thin.viscosity_cst"),
        &["not a finite number"],
    ),
    (
        "too_many_runs",
        "name = \"x\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = { linspace = [1, 9, 1000] }\nk_delta = { linspace = [1e3, 1e4, 1000] }\n\n[[grid]]\nH = [1]\nk_l = { linspace = [0.5, 1.5, 1000] }\nmass = { linspace = [4e4, 6e4, 1000] }\nspeed = { range = [0.01, 0.05, 0.0004] }\n",
        8,
        Some("grid[1]"),
        &["102,000,000 runs", "grid[0]: 1,000,000", "grid[1]: 101,000,000", "100,000,000", "yes"],
    ),
    (
        "missing_name",
        "description = \"no name\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n",
        1,
        Some("name"),
        &["missing"],
    ),
    (
        "empty_name",
        "\nname = \"  \"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n",
        2,
        Some("name"),
        &["empty"],
    ),
    (
        "no_grid",
        "name = \"x\"\n[base]\nH = 5\ndirection = \"hoist\"\n",
        1,
        Some("grid"),
        &["at least one [[grid]]"],
    ),
    (
        "grid_as_single_table",
        "name = \"x\"\n[grid]\nH = [5]\ndirection = [\"hoist\"]\n",
        2,
        Some("grid"),
        &["[[grid]]"],
    ),
    (
        "grid_key_also_in_base",
        "name = \"x\"\n[base]\nH = 5\n[[grid]]\ndirection = [\"hoist\"]\nH = [1, 2]\n",
        6,
        Some("grid[0].H"),
        &["also set in [base] (line 3)"],
    ),
    (
        "missing_direction_in_block",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n\n[[grid]]\nH = [5]\n",
        6,
        Some("grid[1].direction"),
        &["required"],
    ),
    (
        "bad_direction",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\", \"up\"]\n",
        4,
        Some("grid[0].direction"),
        &["\"hoist\" or \"lower\""],
    ),
    (
        "generator_for_string_key",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\noil = { linspace = [1, 2, 3] }\n",
        5,
        Some("grid[0].oil"),
        &["numeric keys"],
    ),
    (
        "unknown_method",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[solver]\nmethod = \"dopri6\"\n",
        6,
        Some("solver.method"),
        &["allowed: dopri5", "did you mean \"dopri5\"?"],
    ),
    (
        "solver_rtol_out_of_range",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[solver]\nmethod = \"dopri5\"\nrtol = 2\n",
        7,
        Some("solver.rtol"),
        &["(1e-15, 1)"],
    ),
    (
        "solver_atol_out_of_range",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[solver]\natol_v = 0\n",
        6,
        Some("solver.atol_v"),
        &["(0, inf)"],
    ),
    (
        "solver_max_steps_fraction",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[solver]\nmax_steps = 10.5\n",
        6,
        Some("solver.max_steps"),
        &["integer"],
    ),
    (
        "output_sample_dt_zero",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[output]\nsample_dt = 0\n",
        6,
        Some("output.sample_dt"),
        &["(0, inf)"],
    ),
    (
        "output_timeseries_wrong_type",
        "name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[output]\ntimeseries = 1\n",
        6,
        Some("output.timeseries"),
        &["true or false"],
    ),
];

#[test]
fn malformed_specs_name_file_line_and_key() {
    assert!(MALFORMED.len() >= 25);
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for &(label, text, line, key, extra) in MALFORMED {
        let path = write(dir.path(), label, text);
        let err = match Plan::from_file(&path, false) {
            Ok(_) => {
                failures.push(format!("{label}: accepted"));
                continue;
            }
            Err(e) => e,
        };
        let msg = err.to_string();
        if std::env::var_os("SHOW_SPEC_ERRORS").is_some() {
            eprintln!("--- {label}\n{msg}");
        }
        let mut expect = format!("{}:{line}: ", path.display());
        if let Some(key) = key {
            expect.push_str(&format!("key `{key}`: "));
        }
        let mut ok = msg.starts_with(&expect) && err.line == Some(line) && err.key.as_deref() == key;
        ok &= err.file == path.display().to_string();
        for s in extra {
            ok &= msg.contains(s);
        }
        if !ok {
            failures.push(format!("{label}: expected prefix {expect:?} and {extra:?}, got\n    {msg}"));
        }
    }
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), MALFORMED.len(), failures.join("\n"));
}

#[test]
fn error_converts_to_exit_code_2() {
    let err = plan_of("name = \"x\"\n").unwrap_err();
    let e: hydrosweep::error::Error = err.into();
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn unreadable_file_is_an_error_without_line() {
    let err = Plan::from_file("/nonexistent/dir/x.toml", false).unwrap_err();
    assert_eq!(err.line, None);
    assert!(err.to_string().starts_with("/nonexistent/dir/x.toml: cannot read"), "{err}");
}

#[test]
fn generators_give_exact_endpoints_and_counts() {
    let p = plan(
        "name = \"gen\"\n[base]\nH = 5\ndirection = \"hoist\"\n[[grid]]\n\
         k_delta = { logspace = [2e3, 4e4, 5] }\n\
         k_l = { linspace = [0.5, 1.5, 7] }\n\
         bore = { range = [0.25, 0.4, 0.05] }\n\
         speed = { range = [0.04, 0.01, -0.01] }\n\
         mass = { linspace = [50010, 60000, 1] }\n\
         p_back = [1e6, 2000000]\n",
    );
    let kd = nums(&p, 0, "k_delta");
    assert_eq!(kd.len(), 5);
    assert_eq!(kd[0], 2e3);
    assert_eq!(kd[4], 4e4);
    for w in kd.windows(2) {
        assert!((w[1] / w[0] - 20f64.powf(0.25)).abs() < 1e-12);
    }
    let kl = nums(&p, 0, "k_l");
    assert_eq!(kl, hydrosweep::study::values::linspace(0.5, 1.5, 7));
    assert_eq!((kl.len(), kl[0], kl[6]), (7, 0.5, 1.5));
    let bore = nums(&p, 0, "bore");
    assert_eq!(bore.len(), 4);
    assert_eq!(bore[0], 0.25);
    assert_eq!(bore[3], 0.4, "b is hit within 1e-9*step and is exact");
    assert_eq!(bore[1], 0.25 + 0.05);
    assert_eq!(bore[2], 0.25 + 2.0 * 0.05, "a + i*step, no accumulation");
    assert_eq!(nums(&p, 0, "speed").len(), 4);
    assert_eq!(*nums(&p, 0, "speed").last().unwrap(), 0.01);
    assert_eq!(nums(&p, 0, "mass"), vec![50010.0]);
    assert_eq!(nums(&p, 0, "p_back"), vec![1e6, 2e6], "TOML integers are numbers");
    assert_eq!(p.total(), 5 * 7 * 4 * 4 * 2);
    // A range that does not hit b stops before it.
    let r = hydrosweep::study::values::range(0.0, 1.0, 0.3).unwrap();
    assert_eq!(r, vec![0.0, 0.3, 0.6, 0.8999999999999999]);
    assert_eq!(hydrosweep::study::values::logspace(1.0, 1000.0, 1), vec![1.0]);
}

#[test]
fn product_order_and_run_ids_across_blocks() {
    let p = plan(
        "name = \"order\"\n[base]\nt_end = 12\n\
         [[grid]]\nH = [1, 2, 3]\ndirection = [\"hoist\", \"lower\"]\nbore = [0.3, 0.4]\n\
         [[grid]]\ndirection = [\"lower\"]\nH = [7, 8]\n\
         [[grid]]\nH = [4]\ndirection = [\"hoist\"]\n",
    );
    assert_eq!(p.grid().unwrap().blocks().len(), 3);
    assert_eq!(p.total(), 12 + 2 + 1);
    assert_eq!(p.len(), 15);
    assert_eq!((p.grid().unwrap().blocks()[1].first_id, p.grid().unwrap().blocks()[1].count), (12, 2));
    let mut expected = Vec::new();
    for h in [1.0, 2.0, 3.0] {
        for d in [Direction::Hoist, Direction::Lower] {
            for bore in [0.3, 0.4] {
                let mut q = Params::new(h, d);
                q.t_end = 12.0;
                q.bore = bore;
                expected.push(q);
            }
        }
    }
    for h in [7.0, 8.0] {
        let mut q = Params::new(h, Direction::Lower);
        q.t_end = 12.0;
        expected.push(q);
    }
    let mut q = Params::new(4.0, Direction::Hoist);
    q.t_end = 12.0;
    expected.push(q);
    let ids: Vec<u64> = p.run_ids().collect();
    assert_eq!(ids, (0..15).collect::<Vec<_>>());
    for (id, e) in expected.iter().enumerate() {
        assert_eq!(&p.params(id as u64), e, "run {id}");
        assert_eq!(p.case(id as u64).unwrap(), e.resolve(p.oils()).unwrap());
    }
    assert_eq!(p.point(5), vec![("H", Value::Num(2.0)), ("direction", Value::Str("hoist".into())), ("bore", Value::Num(0.4))]);
    let d = p.describe();
    assert!(d.contains("15 valid of 15 points in 3 blocks"), "{d}");
    assert!(d.contains("grid[1] (line"), "{d}");
}

#[test]
fn empty_grid_block_is_one_run_of_base() {
    let p = plan("name = \"one\"\n[base]\nH = 5\ndirection = \"lower\"\n[[grid]]\n");
    assert_eq!(p.total(), 1);
    assert_eq!(p.params(0), Params::new(5.0, Direction::Lower));
}

#[test]
fn custom_oil_usable_in_a_grid() {
    let p = plan(
        "name = \"oils\"\n[base]\nH = 5\ndirection = \"hoist\"\n\
         [[grid]]\noil = [\"ISO VG32\", \"My oil\"]\n\
         [oils.\"My oil\"]\ndensity = 870\nviscosity_cst = 32.5\nbulk_modulus = 1.5e9\n",
    );
    assert_eq!(p.len(), 2);
    let c = p.case(1).unwrap();
    assert_eq!(c.inputs.oil, "My oil");
    assert_eq!((c.inputs.density, c.inputs.viscosity_cst, c.inputs.bulk_modulus), (870.0, 32.5, 1.5e9));
    assert_eq!(p.spec().custom_oils.len(), 1);
    assert!(p.describe().contains("oil \"My oil\""));
}

#[test]
fn skip_invalid_drops_exactly_the_invalid_points() {
    // 11 H x 2 directions x 2 bores x 3 rods = 132 points. The stop leaves the stroke for
    // (H = 10, hoist) and (H = 0, lower): 2 of the 22 (H, direction) pairs. rod >= bore for
    // (0.2, 0.2) and (0.2, 0.25): 2 of the 6 (bore, rod) pairs. Valid: 20 x 4 = 80; invalid 52.
    let text = "name = \"skip\"\nskip_invalid = true\n\
                [[grid]]\nH = { linspace = [0, 10, 11] }\ndirection = [\"hoist\", \"lower\"]\n\
                bore = [0.2, 0.3]\nrod = [0.1, 0.2, 0.25]\n\
                [[grid]]\nH = [5]\ndirection = [\"hoist\"]\n";
    let p = plan(text);
    assert_eq!(p.total(), 133);
    assert_eq!(p.n_invalid(), 52);
    assert_eq!(p.len(), 81);
    let ids: Vec<u64> = p.run_ids().collect();
    assert_eq!(ids.len(), 81);
    // The first point (H = 0, hoist, bore 0.2, rod 0.1) is valid; rod 0.2 and 0.25 are not.
    assert_eq!(&ids[..4], &[0, 3, 4, 5]);
    // The second block keeps its id in the full product.
    assert_eq!(*ids.last().unwrap(), 132);
    for id in 0..p.total() {
        assert_eq!(p.is_valid(id), p.case(id).is_ok(), "run {id}");
    }
    assert!(p.describe().contains("invalid points skipped (skip_invalid = true): 52"));
    // Without skip_invalid the same spec is an error that counts them.
    let err = plan_of(&text.replace("skip_invalid = true", "skip_invalid = false")).unwrap_err();
    assert!(err.to_string().contains("52 of 133 grid points are invalid"), "{err}");
    assert!(err.to_string().contains("run 1 "), "{err}");
}

#[test]
fn bench_toml_is_the_bench_workload() {
    let p = Plan::from_file(repo("sweeps/bench.toml"), false).unwrap();
    let w = bench::workload();
    assert_eq!(p.len(), 7938);
    assert_eq!(p.total(), w.len() as u64);
    for (id, expected) in w.iter().enumerate() {
        assert_eq!(&p.params(id as u64), expected, "run {id}");
    }
}

#[test]
fn paper_toml_has_the_18_runs() {
    let p = Plan::from_file(repo("sweeps/paper.toml"), false).unwrap();
    assert_eq!(p.len(), 18);
    assert!(p.output().timeseries);
    assert_eq!(p.output().sample_dt, 0.001);
    let mut seen = Vec::new();
    for id in p.run_ids() {
        let c = p.case(id).unwrap();
        assert_eq!(c.inputs.t_end, 15.0);
        seen.push((c.inputs.direction, c.inputs.h, c.inputs.oil.clone()));
    }
    for (d, hs) in [(Direction::Hoist, [0.0, 5.0, 8.0]), (Direction::Lower, [10.0, 5.0, 2.0])] {
        for h in hs {
            for oil in ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"] {
                assert!(seen.contains(&(d, h, oil.to_string())), "{d} {h} {oil}");
            }
        }
    }
}

#[test]
fn design_space_toml_is_large_and_valid() {
    let p = Plan::from_file(repo("sweeps/design_space.toml"), false).unwrap();
    assert!(p.len() >= 50_000, "{}", p.describe());
    assert_eq!(p.len(), 52_920);
    assert_eq!(p.n_invalid(), 0);
    assert_eq!(p.len(), p.total());
    let keys: Vec<&str> = p.grid().unwrap().blocks()[0].axes.iter().map(|a| a.key).collect();
    for k in ["H", "oil", "bore", "rod", "k_delta", "k_l", "direction"] {
        assert!(keys.contains(&k), "{k}");
    }
    assert!(p.case(p.total() - 1).is_ok());
}

#[test]
fn spec_keeps_text_and_sha256() {
    let path = repo("sweeps/paper.toml");
    let s = Spec::from_file(&path).unwrap();
    assert_eq!(s.text, std::fs::read_to_string(&path).unwrap());
    assert_eq!(s.sha256.len(), 64);
    assert!(s.sha256.chars().all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()));
    let s2 = Spec::parse(&(s.text.clone() + "\n"), &path).unwrap();
    assert_ne!(s.sha256, s2.sha256);
    assert_eq!(s.name, "paper");
}

#[test]
fn solver_and_output_sections() {
    let p = plan(
        "name = \"s\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n\
         [solver]\nmethod = \"dopri5\"\nrtol = 1e-6\natol_p = 1\nmax_steps = 1e5\n\
         [output]\ntimeseries = true\nsample_dt = 0.01\n",
    );
    assert_eq!(p.solver().rtol, 1e-6);
    assert_eq!(p.solver().atol_p, 1.0);
    assert_eq!(p.solver().max_steps, 100_000);
    // atol_x unset: the tolerance rule scales it with rtol (issue 29); atol_p set stays.
    assert_eq!(p.solver().atol_x, hydrosweep::SolverSettings::at_rtol(1e-6).atol_x);
    assert!(p.output().timeseries);
    assert_eq!(p.output().sample_dt, 0.01);
}

#[test]
fn a_million_point_plan_builds() {
    let p = plan(
        "name = \"big\"\n[[grid]]\nH = { linspace = [0.2, 9.8, 100] }\n\
         k_delta = { logspace = [1e3, 5e4, 100] }\nk_l = { linspace = [0.5, 1.5, 50] }\n\
         direction = [\"hoist\", \"lower\"]\n",
    );
    assert_eq!(p.len(), 1_000_000);
    assert_eq!(p.run_ids().count(), 1_000_000);
    for id in [0, 1, 99_999, 500_001, 999_999] {
        assert!(p.case(id).is_ok());
    }
    let d = p.describe();
    assert!(d.contains("1,000,000 valid"), "{d}");
    assert!(d.contains("..."), "long axes are abbreviated: {d}");
}

#[test]
fn readme_examples_are_valid() {
    let readme = std::fs::read_to_string(repo("sweeps/README.md")).unwrap();
    let blocks: Vec<&str> = readme.split("```toml\n").skip(1).map(|b| b.split("```").next().unwrap()).collect();
    assert_eq!(blocks.len(), 6);
    // The sensitivity example is a valid Sobol' study (D = 6, second order: 14 runs per base point).
    let sa = blocks.iter().position(|b| b.contains("[sensitivity]")).expect("the sensitivity example");
    let p = plan(blocks[sa]);
    assert_eq!(p.total(), 1024 * 14);
    let blocks: Vec<&str> = blocks.iter().enumerate().filter(|&(i, _)| i != sa).map(|(_, b)| *b).collect();
    // The layout example parses and builds.
    let p = plan(blocks[0]);
    assert_eq!(p.total(), 49 * 2 * 3 + 5);
    assert_eq!(p.case(p.total() - 1).unwrap().inputs.oil, "My oil");
    // The run-id example numbers the runs as the README says.
    let p = plan(&format!("name = \"ids\"\n{}", blocks[1]));
    let got: Vec<(f64, Direction)> = (0..p.total()).map(|id| {
        let q = p.params(id);
        (q.h.unwrap(), q.direction.unwrap())
    }).collect();
    use Direction::*;
    assert_eq!(got, vec![(1.0, Hoist), (1.0, Lower), (2.0, Hoist), (2.0, Lower), (5.0, Lower)]);
    // The custom-oil example is a valid [oils] table.
    plan(&format!("name = \"oil\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\noil = [\"HLP 46\"]\n{}", blocks[2]));
    // The [criteria] and [envelope] examples are valid together on a grid of their design keys.
    let (crit, env) = (blocks[3], blocks[4]);
    assert!(crit.starts_with("[criteria]") && env.starts_with("[envelope]"), "{crit}{env}");
    let p = plan(&format!(
        "name = \"env\"\n[resonance]\nbands = [[3.0, 4.5]]\n[[grid]]\nH = [2, 5]\ndirection = [\"hoist\"]\nbore = [0.3, 0.32]\nrod = [0.16, 0.2]\np_back = [0.0, 1e6]\n{crit}{env}"
    ));
    let cols: Vec<&str> = p.spec().criteria.iter().map(|c| c.column.as_str()).collect();
    assert_eq!(cols, ["resonance_margin", "x_amplitude", "p_upper_min", "f_d_lin"]);
    assert_eq!(p.spec().envelope.as_ref().map(|e| e.design.clone()), Some(vec!["bore", "rod", "p_back"]));
}
