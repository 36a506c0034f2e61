//! Paths of the batched (SIMD-lane) runner that only special inputs or machines reach, run
//! through the binary: a batch with a failing lane, and every dispatch path of the batched step
//! loop (AVX2 and generic), which must give the same dataset bit for bit.

mod common;
use common::*;
use std::path::Path;

/// The column `name` of a dataset row, as f64 (rows hold floats by their bits).
fn f(row: &[String], name: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(&row[col(name)], 16).unwrap_or_else(|_| panic!("{name} = {} is not a float", row[col(name)])))
}

/// `hydrosweep case ... --json` for one hoist from `h` with `--set` overrides. Numbers are
/// read from the text with `str::parse` (correctly rounded; serde_json's default float parser
/// may be 1 ulp off), NaN for null.
fn single(h: f64, sets: &[&str], env: &[(&str, &str)]) -> Single {
    let h = h.to_string();
    // The collapsing case needs a soft oil (1 MPa) outside the plausible range.
    let mut args = vec!["case", "--H", &h, "--direction", "hoist", "--json", "--allow-implausible"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = bin().args(&args).envs(env.iter().copied()).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut numbers = std::collections::HashMap::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        if let Some((k, v)) = line.trim().trim_end_matches(',').split_once("\": ") {
            let v = if v == "null" { Some(f64::NAN) } else { v.parse::<f64>().ok() };
            if let Some(v) = v {
                numbers.insert(k.trim_start_matches('"').to_string(), v);
            }
        }
    }
    Single { json, numbers }
}

struct Single {
    json: serde_json::Value,
    numbers: std::collections::HashMap<String, f64>,
}

/// A number of the single-path output, exactly as printed.
fn j(s: &Single, name: &str) -> f64 {
    *s.numbers.get(name).unwrap_or_else(|| panic!("no number {name} in the case output"))
}

/// Four runs with one valve schedule, so the runner puts them in one batch (MODEL.md, "Batched
/// runs"): hoists from H = 2, `second`, 5 and 7 m.
fn four_runs(second: &str) -> String {
    format!("name = \"one-batch\"\nallow_implausible = true\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = [2.0]\n{second}\n[[grid]]\nH = [5.0, 7.0]\n")
}

/// A fast hoist stopping 1 cm below the top on a soft oil (E = 1 MPa) collapses the upper
/// chamber (as in tests/physics.rs).
const COLLAPSE: &str = "[[grid]]\nH = [9.0]\nspeed = [0.198]\ndead_length = [0.001]\nbulk_modulus = [1.0e6]";
const COLLAPSE_SET: [&str; 3] = ["speed=0.198", "dead_length=0.001", "bulk_modulus=1.0e6"];

fn sweep(dir: &Path, name: &str, spec: &str, env: &[(&str, &str)]) -> Vec<Vec<String>> {
    let spec = write_spec(dir, &format!("{name}.toml"), spec);
    let out = dir.join(name);
    let o = bin().args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).envs(env.iter().copied()).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    rows(&out, "runs")
}

/// The dispatch paths of the batched step loop, selected by the environment
/// (`hydrosweep::simulate::batch::SimdPath`): (label, environment, the path it must take, or
/// `None` for the default, the widest the CPU has). A path this CPU cannot run is reported as
/// skipped, never silently passed.
const DISPATCH: &[(&str, &[(&str, &str)], Option<&str>)] = &[
    ("default (the widest the CPU has)", &[], None),
    ("generic", &[("HYDROSWEEP_SIMD", "generic")], Some("generic")),
    ("avx2", &[("HYDROSWEEP_SIMD", "avx2")], Some("avx2")),
    ("avx512", &[("HYDROSWEEP_SIMD", "avx512")], Some("avx512")),
    ("generic by the older HYDROSWEEP_NO_AVX2", &[("HYDROSWEEP_NO_AVX2", "1")], Some("generic")),
];

/// The path the binary takes under `env`, as `hydrosweep bench` reports it ("simd: NAME (...").
fn path_taken(env: &[(&str, &str)]) -> String {
    let o = bin().args(["bench", "--runs", "4", "--repeat", "1", "--threads", "1"]).envs(env.iter().copied()).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let line = out.lines().find(|l| l.starts_with("simd: ")).unwrap_or_else(|| panic!("no simd line in:\n{out}"));
    line["simd: ".len()..].split_whitespace().next().unwrap().to_string()
}

/// The dispatch paths this CPU runs, each checked to take the path it asks for; the others
/// are reported as skipped on stderr.
fn runnable_paths(test: &str) -> Vec<(&'static str, &'static [(&'static str, &'static str)])> {
    let mut v = Vec::new();
    for &(label, env, want) in DISPATCH {
        let taken = path_taken(env);
        match want {
            Some(w) if w != taken => {
                // Required by the environment (a CI machine that has the path proves it): fail.
                assert!(!required_paths().iter().any(|r| r == w), "{test}: HYDROSWEEP_REQUIRE_SIMD asks for the {w} path, but the binary took {taken}");
                // Otherwise shown as an ignored test of its own (the_PATH_path_runs_here).
                eprintln!("{test}: SKIPPED the {label} path: this CPU cannot run it (the binary took {taken})");
                continue;
            }
            _ => v.push((label, env)),
        }
    }
    v
}

/// The paths `HYDROSWEEP_REQUIRE_SIMD` names (comma-separated), which must run here.
fn required_paths() -> Vec<String> {
    std::env::var("HYDROSWEEP_REQUIRE_SIMD").unwrap_or_default().split(',').map(|s| s.trim().to_ascii_lowercase()).filter(|s| !s.is_empty()).collect()
}

/// The binary takes `path` when asked for it, and the standard workload on it equals the
/// generic path's bit for bit.
fn path_runs_and_equals_generic(path: &str) {
    assert_eq!(path_taken(&[("HYDROSWEEP_SIMD", path)]), path, "HYDROSWEEP_SIMD={path} did not take the {path} path");
    let d = tempfile::tempdir().unwrap();
    let spec = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/bench.toml")).unwrap();
    let generic = sweep(d.path(), "generic", &spec, &[("HYDROSWEEP_SIMD", "generic")]);
    let this = sweep(d.path(), path, &spec, &[("HYDROSWEEP_SIMD", path)]);
    assert_eq!(generic.len(), 7938);
    for (k, (a, b)) in generic.iter().zip(&this).enumerate() {
        assert_eq!(a, b, "run {k}: the {path} path differs from the generic path");
    }
}

// One test per SIMD path: a path the CPU of the build (and test) machine lacks is an ignored
// test with the reason (build.rs sets the cfgs), never a pass; HYDROSWEEP_REQUIRE_SIMD=avx512
// at build time makes it run, and fail where the CPU lacks it.
#[test]
#[cfg_attr(not(hs_cpu_avx2), ignore = "this CPU lacks AVX2: the avx2 path is not tested here (HYDROSWEEP_REQUIRE_SIMD=avx2 makes this a failure)")]
fn the_avx2_path_runs_here_and_equals_generic() {
    path_runs_and_equals_generic("avx2");
}

#[test]
#[cfg_attr(not(hs_cpu_avx512), ignore = "this CPU lacks AVX-512F: the avx512 path is not tested here (HYDROSWEEP_REQUIRE_SIMD=avx512 makes this a failure)")]
fn the_avx512_path_runs_here_and_equals_generic() {
    path_runs_and_equals_generic("avx512");
}

#[test]
fn a_failing_lane_keeps_its_own_message_and_the_other_three_their_values() {
    let d = tempfile::tempdir().unwrap();
    for (k, (path, env)) in runnable_paths("a_failing_lane_keeps_its_own_message").into_iter().enumerate() {
        // One collapsing chamber among three good runs in one batch: each lane is a run of its
        // own, so the failure is that lane's alone.
        let r = sweep(d.path(), &format!("bad-{k}"), &four_runs(COLLAPSE), env);
        assert_eq!(r.len(), 4);
        let status: Vec<&str> = r.iter().map(|row| row[col("status")].as_str()).collect();
        assert_eq!(status, ["ok", "failed", "ok", "ok"], "{path}");

        // The failure carries its own message: the one the single path gives for that case.
        let alone = single(9.0, &COLLAPSE_SET, env);
        let msg = &r[1][col("message")];
        assert!(msg.starts_with("upper chamber volume reached zero at t = "), "{path}: {msg}");
        assert_eq!(msg, alone.json["message"].as_str().unwrap(), "{path}");
        for name in ["x_stop", "f_sim", "zeta_sim", "x_amplitude", "x_center", "v_max", "p_lower_max", "p_upper_min"] {
            assert!(f(&r[1], name).is_nan(), "{path}: {name} of the failed run");
        }
        assert_eq!(f(&r[1], "k_hyd"), j(&alone, "k_hyd"), "{path}");

        // The three good rows: exactly the single path's values (`hydrosweep case`), the
        // simulated columns and the step statistics included.
        for (row, h) in [(&r[0], 2.0), (&r[2], 5.0), (&r[3], 7.0)] {
            let s = single(h, &[], env);
            let what = format!("{path}: H = {h}");
            assert_eq!(row[col("message")], "", "{what}");
            for name in ["H", "speed", "bulk_modulus", "x_nominal", "k_hyd", "f_d_lin", "zeta_lin", "eig1_im", "x_stop", "f_sim", "zeta_sim", "x_amplitude", "x_center", "v_max", "p_lower_max", "p_lower_min", "p_upper_max", "p_upper_min"] {
                assert_eq!(f(row, name).to_bits(), j(&s, name).to_bits(), "{what}: {name}");
            }
            for name in ["n_steps", "n_rejected", "n_rhs"] {
                assert_eq!(row[col(name)].parse::<f64>().unwrap(), j(&s, name), "{what}: {name}");
            }
        }
    }
}

#[test]
fn every_dispatch_path_gives_the_same_dataset_bit_for_bit() {
    // The standard workload (sweeps/bench.toml, 7,938 runs, all batched) once per dispatch path
    // of the batched step loop: every row equal, every float by its bits, the step statistics
    // included. (The lanes' arithmetic is the same code compiled twice; a path that fused
    // operations or reordered a reduction would change the bits.)
    let d = tempfile::tempdir().unwrap();
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/bench.toml");
    let paths = runnable_paths("every_dispatch_path_gives_the_same_dataset_bit_for_bit");
    let mut first: Option<(&str, Vec<Vec<String>>)> = None;
    for (k, (path, env)) in paths.into_iter().enumerate() {
        let out = d.path().join(format!("out-{k}"));
        let o = bin().args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).envs(env.iter().copied()).output().unwrap();
        assert!(o.status.success(), "{path}: {}", text(&o));
        let r = rows(&out, "runs");
        assert_eq!(r.len(), 7938, "{path}");
        match &first {
            None => first = Some((path, r)),
            Some((first_path, want)) => {
                for (k, (a, b)) in want.iter().zip(&r).enumerate() {
                    if a != b {
                        let cols = hydrosweep::dataset::columns();
                        let diff: Vec<&str> = (0..a.len()).filter(|&i| a[i] != b[i]).map(|i| cols[i].name).collect();
                        panic!("run {k}: the {path} path differs from the {first_path} path in {diff:?}");
                    }
                }
            }
        }
    }
}
