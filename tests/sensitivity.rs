//! Sensitivity math core (issue 9) on analytic test functions, evaluated directly (no runner).

use std::f64::consts::PI;

use hydrosweep::sensitivity::*;

fn ishigami(x: &[f64]) -> f64 {
    let (a, b) = (7.0, 0.1);
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// Analytic Ishigami indices (a = 7, b = 0.1): (S1, ST, S13).
fn ishigami_analytic() -> ([f64; 3], [f64; 3], f64) {
    let (a, b) = (7.0f64, 0.1f64);
    let pi4 = PI.powi(4);
    let pi8 = PI.powi(8);
    let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * pi8 * 8.0 / 225.0;
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v], v13 / v)
}

fn factors_ishigami() -> Vec<Factor> {
    ["x1", "x2", "x3"]
        .iter()
        .map(|n| Factor::new(*n, Dist::Uniform { a: -PI, b: PI }).unwrap())
        .collect()
}

fn eval_sobol(design: &SobolDesign, factors: &[Factor], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let d = design.dims();
    let mut u = vec![0.0; d];
    let mut x = vec![0.0; d];
    (0..design.len())
        .map(|id| {
            design.row_into(id, &mut u).unwrap();
            for i in 0..d {
                x[i] = factors[i].ppf_f64(u[i]).unwrap();
            }
            f(&x)
        })
        .collect()
}

#[test]
fn ishigami_second_order_n16384() {
    let design = SobolDesign::new(3, 1 << 14, true, 7).unwrap();
    let y = eval_sobol(&design, &factors_ishigami(), ishigami);
    let opts = BootstrapOptions { seed: 3, ..Default::default() };
    let si = sobol_indices("ishigami", design.layout(), &y, &opts).unwrap();
    let (s1, st, s13) = ishigami_analytic();
    assert!((s1[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4);
    assert_eq!((si.n, si.n_used), (1 << 14, 1 << 14));
    for i in 0..3 {
        let (e1, et) = (si.s1[i], si.st[i]);
        eprintln!("S1[{i}] = {:.4} ± {:.4}  ST[{i}] = {:.4} ± {:.4}", e1.value, e1.conf, et.value, et.conf);
        assert!((e1.value - s1[i]).abs() < 0.01, "S1[{i}] {e1:?} vs {}", s1[i]);
        assert!((et.value - st[i]).abs() < 0.01, "ST[{i}] {et:?} vs {}", st[i]);
        assert!(e1.normal_covers(s1[i]) && e1.percentile_covers(s1[i]), "S1[{i}] CI {e1:?}");
        assert!(et.normal_covers(st[i]) && et.percentile_covers(st[i]), "ST[{i}] CI {et:?}");
    }
    let pairs = [((0, 1), 0.0), ((0, 2), s13), ((1, 2), 0.0)];
    assert_eq!(si.s2.len(), 3);
    for ((i, j), want) in pairs {
        let e = si.s2(i, j).unwrap();
        eprintln!("S2[{i}{j}] = {:.4} ± {:.4}", e.value, e.conf);
        assert!((e.value - want).abs() < 0.02, "S2[{i}{j}] {e:?} vs {want}");
        assert!(e.normal_covers(want) && e.percentile_covers(want), "S2[{i}{j}] CI {e:?}");
    }
}

#[test]
fn sobol_g_function() {
    // Sobol' G on [0,1]^8: V_i = 1/(3(1+a_i)^2), S_i = V_i/V, ST_i = V_i Π_{j≠i}(1+V_j)/V.
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];
    let g = |x: &[f64]| -> f64 {
        x.iter().zip(&a).map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai)).product()
    };
    let vi: Vec<f64> = a.iter().map(|ai| 1.0 / (3.0 * (1.0 + ai) * (1.0 + ai))).collect();
    let v = vi.iter().map(|x| 1.0 + x).product::<f64>() - 1.0;
    let factors: Vec<Factor> =
        (0..8).map(|i| Factor::new(format!("x{i}"), Dist::Uniform { a: 0.0, b: 1.0 }).unwrap()).collect();
    let design = SobolDesign::new(8, 1 << 14, false, 1).unwrap();
    let y = eval_sobol(&design, &factors, g);
    let si = sobol_indices("g", design.layout(), &y, &BootstrapOptions::default()).unwrap();
    assert!(si.s2.is_empty());
    for i in 0..8 {
        let s1 = vi[i] / v;
        let st = vi[i] * vi.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, x)| 1.0 + x).product::<f64>() / v;
        eprintln!("G: S1[{i}] {:.4} ({s1:.4})  ST[{i}] {:.4} ({st:.4})", si.s1[i].value, si.st[i].value);
        assert!((si.s1[i].value - s1).abs() < 0.01, "S1[{i}] {:?} vs {s1}", si.s1[i]);
        assert!((si.st[i].value - st).abs() < 0.01, "ST[{i}] {:?} vs {st}", si.st[i]);
    }
}

#[test]
fn morris_linear_function() {
    // y = Σ c_i u_i on the unit cube: every elementary effect is c_i exactly.
    let c = [1.5, -2.0, 0.25, 0.0, 7.0];
    let design = MorrisDesign::new(5, 50, 4, 9).unwrap();
    let y: Vec<f64> = (0..design.len())
        .map(|id| design.row(id).unwrap().unit.iter().zip(&c).map(|(u, c)| u * c).sum())
        .collect();
    let mi = morris_indices("lin", &design, &y, &BootstrapOptions::default()).unwrap();
    assert_eq!((mi.r, mi.r_used), (50, 50));
    for i in 0..5 {
        assert!((mi.mu_star[i].value - c[i].abs()).abs() < 1e-12, "{i}: {:?}", mi.mu_star[i]);
        assert!((mi.mu[i] - c[i]).abs() < 1e-12);
        assert!(mi.sigma[i] < 1e-12);
        assert!(mi.mu_star[i].conf < 1e-12);
    }
    // Factor units: EE = c_i (b_i − a_i) for y = Σ c_i x_i, x_i uniform on [a_i, b_i].
    let f = Factor::new("H", Dist::Uniform { a: 0.5, b: 9.5 }).unwrap();
    let y: Vec<f64> = (0..design.len())
        .map(|id| 3.0 * f.ppf_f64(design.row(id).unwrap().unit[0]).unwrap())
        .collect();
    let mi = morris_indices("lin", &design, &y, &BootstrapOptions::default()).unwrap();
    assert!((mi.mu_star[0].value - 27.0).abs() < 1e-10);
}

#[test]
fn morris_nonlinear_and_failures() {
    let design = MorrisDesign::new(3, 40, 6, 2).unwrap();
    let factors = factors_ishigami();
    let mut y: Vec<f64> = (0..design.len())
        .map(|id| {
            let u = design.row(id).unwrap().unit;
            let x: Vec<f64> = (0..3).map(|i| factors[i].ppf_f64(u[i]).unwrap()).collect();
            ishigami(&x)
        })
        .collect();
    let full = morris_indices("y", &design, &y, &BootstrapOptions::default()).unwrap();
    assert!(full.mu_star.iter().all(|e| e.value > 0.0 && e.conf > 0.0 && e.lo <= e.value && e.value <= e.hi));
    assert!(full.sigma.iter().all(|s| s.is_finite() && *s > 0.0));
    y[4 * 5 + 2] = f64::NAN; // trajectory 5 (4 rows per trajectory with D = 3)
    let part = morris_indices("y", &design, &y, &BootstrapOptions::default()).unwrap();
    assert_eq!((part.r, part.r_used, part.r_dropped()), (40, 39, 1));
    // A prefix of whole trajectories is accepted.
    let pre = morris_indices("y", &design, &y[..10 * 4], &BootstrapOptions::default()).unwrap();
    assert_eq!(pre.r, 10);
    assert!(morris_indices("y", &design, &y[..10 * 4 + 1], &BootstrapOptions::default()).is_err());
}

#[test]
fn sobol_nan_robustness() {
    let design = SobolDesign::new(3, 256, true, 5).unwrap();
    let step = design.layout().step();
    let mut y = eval_sobol(&design, &factors_ishigami(), ishigami);
    let bad = [3usize, 17, 100, 255];
    for (k, &j) in bad.iter().enumerate() {
        y[j * step + k % step] = f64::NAN; // A, AB_1, AB_2, AB_3 rows
    }
    y[100 * step + 7] = f64::NAN; // and B of a base point already dropped
    let opts = BootstrapOptions { seed: 11, ..Default::default() };
    let si = sobol_indices("y", design.layout(), &y, &opts).unwrap();
    assert_eq!((si.n, si.n_used, si.n_dropped()), (256, 252, 4));
    assert!((si.dropped_fraction() - 4.0 / 256.0).abs() < 1e-15);
    // Identical to analysing the remaining base points alone (estimates and intervals).
    let kept: Vec<f64> = (0..256)
        .filter(|j| !bad.contains(j))
        .flat_map(|j| y[j * step..(j + 1) * step].to_vec())
        .collect();
    let alone = sobol_indices("y", design.layout(), &kept, &opts).unwrap();
    assert_eq!(alone.n_used, 252);
    assert_eq!((si.s1.clone(), si.st.clone(), si.s2.clone()), (alone.s1, alone.st, alone.s2));
    // Nothing left: the error names the output.
    let all_nan = vec![f64::NAN; y.len()];
    let e = sobol_indices("p_max_bar", design.layout(), &all_nan, &opts).unwrap_err();
    assert!(matches!(e, SensitivityError::NoValidSamples { n: 256, .. }));
    assert!(e.to_string().contains("p_max_bar"));
    let e = sobol_indices("f_sim", design.layout(), &y[..step * 3 + 1], &opts).unwrap_err();
    assert!(e.to_string().contains("f_sim"));
    // A constant output gives zeros, not NaN.
    let c = sobol_indices("c", design.layout(), &vec![2.0; y.len()], &opts).unwrap();
    assert!(c.constant && c.s1.iter().chain(&c.st).all(|e| e.value == 0.0));
}

#[test]
fn bootstrap_is_deterministic_across_threads() {
    let design = SobolDesign::new(3, 512, true, 5).unwrap();
    let y = eval_sobol(&design, &factors_ishigami(), ishigami);
    let opts = BootstrapOptions { seed: 42, resamples: 200, conf_level: 0.9 };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| sobol_indices("y", design.layout(), &y, &opts).unwrap())
    };
    let (one, two, four) = (run(1), run(2), run(4));
    assert_eq!(one, two);
    assert_eq!(one, four);
    let other = sobol_indices("y", design.layout(), &y, &BootstrapOptions { seed: 43, ..opts }).unwrap();
    assert_ne!(one.s1[0].conf, other.s1[0].conf);
    assert_eq!(one.s1[0].value, other.s1[0].value);

    let md = MorrisDesign::new(3, 30, 4, 1).unwrap();
    let ym: Vec<f64> = (0..md.len()).map(|id| md.row(id).unwrap().unit.iter().map(|u| u * u).sum()).collect();
    let m = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| morris_indices("y", &md, &ym, &opts).unwrap())
    };
    assert_eq!(m(1), m(2));
}

#[test]
fn prefix_stability_and_convergence() {
    let factors = factors_ishigami();
    let small = SobolDesign::new(3, 1 << 9, false, 21).unwrap();
    let big = SobolDesign::new(3, 1 << 12, false, 21).unwrap();
    for id in (0..small.len()).step_by(7) {
        assert_eq!(small.row(id).unwrap(), big.row(id).unwrap());
    }
    let y_big = eval_sobol(&big, &factors, ishigami);
    let y_small = eval_sobol(&small, &factors, ishigami);
    assert_eq!(&y_big[..y_small.len()], &y_small[..]);
    let opts = BootstrapOptions::default();
    let conv = sobol_convergence("y", big.layout(), &y_big, &opts).unwrap();
    assert_eq!(conv.iter().map(|c| c.n).collect::<Vec<_>>(), [512, 1024, 2048, 4096]);
    // The N/8 prefix is the small design, and the last entry is the full analysis.
    assert_eq!(conv[0], sobol_indices("y", small.layout(), &y_small, &opts).unwrap());
    assert_eq!(conv[3], sobol_indices("y", big.layout(), &y_big, &opts).unwrap());
    // The sequence behind it is prefix-stable as well: points do not depend on N.
    let seq = SobolSequence::new(6, 21).unwrap();
    let (a, b) = big.base_point(77);
    let mut p = [0.0; 6];
    seq.point(77, &mut p);
    assert_eq!([a, b].concat(), p.to_vec());
}

#[test]
fn mapped_distributions_have_right_moments() {
    // Sobol' points through the inverse CDFs reproduce known means (quasi-MC, n = 4096).
    let seq = SobolSequence::new(4, 3).unwrap();
    let fs = [
        Factor::new("ln", Dist::LogUniform { a: 2e3, b: 4e4 }).unwrap(),
        Factor::new("tn", Dist::Normal { mu: 1.25e9, sigma: 5e7, truncate: Some((1.2e9, 1.5e9)) }).unwrap(),
        Factor::new("tri", Dist::Triangular { a: 0.0, mode: 1.0, b: 4.0 }).unwrap(),
        Factor::new("n", Dist::Normal { mu: 2.0, sigma: 3.0, truncate: None }).unwrap(),
    ];
    let n = 4096;
    let mut sums = [0.0; 4];
    let mut p = [0.0; 4];
    for i in 0..n {
        seq.point(i, &mut p);
        for k in 0..4 {
            let x = fs[k].ppf_f64(p[k]).unwrap();
            assert!(fs[k].support().contains(&FactorValue::Number(x)));
            sums[k] += x;
        }
    }
    let means: Vec<f64> = sums.iter().map(|s| s / n as f64).collect();
    let ln_mean = (4e4 - 2e3) / (4e4f64 / 2e3).ln();
    // Truncated normal mean: mu + sigma (φ(α) − φ(β)) / (Φ(β) − Φ(α)), α = −1, β = 5.
    let phi = |z: f64| (-0.5 * z * z).exp() / (2.0 * PI).sqrt();
    let cdf = |z: f64| 0.5 * statrs_free_erfc(-z / 2f64.sqrt());
    let tn_mean = 1.25e9 + 5e7 * (phi(-1.0) - phi(5.0)) / (cdf(5.0) - cdf(-1.0));
    assert!((means[0] / ln_mean - 1.0).abs() < 1e-3, "{} vs {ln_mean}", means[0]);
    assert!((means[1] / tn_mean - 1.0).abs() < 1e-4, "{} vs {tn_mean}", means[1]);
    assert!((means[2] - 5.0 / 3.0).abs() < 1e-3, "{}", means[2]);
    assert!((means[3] - 2.0).abs() < 1e-2, "{}", means[3]);
}

/// erfc by its continued-fraction-free Chebyshev fit (Numerical Recipes `erfcc`, |ε| < 1.2e-7),
/// independent of statrs, for the moment check above.
fn statrs_free_erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t * (-z * z - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886807
                            + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
        .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Issue 20, defect 1: the randomized-QMC intervals (R = 8 independent scrambles, Student t)
/// cover the analytic indices at their nominal level, and their width is the actual error.
/// 40 seeds × (6 Ishigami + 16 G) intervals at N = 1024. The pooled coverage of 40 × k
/// intervals has a binomial sd of about sqrt(0.95 · 0.05 / 240) = 1.4 % for Ishigami (less for
/// G); intervals of one seed are correlated, so the band is ±5 % around 0.95 ([0.90, 0.995]),
/// and the per-index coverage (40 seeds, sd 3.4 %) must reach 0.8. The full measurement (200
/// seeds, N = 256 … 8192) is `cargo run --release --example coverage`; docs/MODEL.md.
#[test]
fn rqmc_intervals_cover_at_nominal_level() {
    use hydrosweep::sensitivity::coverage::{measure, TestFunction};
    let z = 1.959963984540054;
    for f in [TestFunction::Ishigami, TestFunction::g8()] {
        let c = measure(&f, 1024, 8, 40, 0.95).unwrap();
        let (cov, ratio) = (c.pooled(), c.mean_width_ratio(z));
        eprintln!("{}: pooled coverage {cov:.3}, half-width / (1.96 rmse) {ratio:.2}", c.function);
        assert!((0.90..=0.995).contains(&cov), "{}: coverage {cov}", c.function);
        assert!((0.7..=1.5).contains(&ratio), "{}: width ratio {ratio}", c.function);
        for ic in &c.per_index {
            assert!(ic.coverage >= 0.8, "{} {} x{}: {ic:?}", c.function, ic.index, ic.factor + 1);
        }
        // The single-scramble bootstrap (R = 1) fails this: it treats the Sobol' points as
        // independent and its intervals are several times the error (issue 20).
        let boot = measure(&f, 1024, 1, 40, 0.95).unwrap();
        assert!(boot.mean_width_ratio(z) > 2.0, "{}: bootstrap width ratio {}", c.function, boot.mean_width_ratio(z));
    }
}

/// Issue 20, factor groups: a grouped design moves a group's columns together in AB_g / BA_g,
/// keeps the A and B points of the ungrouped design, and estimates the group's closed index:
/// Ishigami with {x1, x3} as one group has S1 = ST = (V1 + V13)/V = 1 − S1(x2) = 0.5576, and
/// x2 alone S1 = ST = 0.4424, S2 = 0; the intervals cover them.
#[test]
fn factor_groups_move_together_and_give_closed_indices() {
    let base = SobolDesign::with_replicates(3, 1 << 13, true, 4, 8).unwrap();
    let des = base.clone().with_groups(vec![0, 1, 0]).unwrap();
    assert_eq!((des.layout().d, des.layout().step(), des.dims()), (2, 6, 3));
    let (a, b) = des.base_point(5);
    assert_eq!((a.clone(), b.clone()), base.base_point(5));
    let row = |k: u64| des.row(5 * 6 + k).unwrap().unit;
    assert_eq!(row(0), a);
    assert_eq!(row(1), vec![b[0], a[1], b[2]], "AB_x13");
    assert_eq!(row(2), vec![a[0], b[1], a[2]], "AB_x2");
    assert_eq!(row(3), vec![a[0], b[1], a[2]], "BA_x13");
    assert_eq!(row(5), b);
    assert!(base.clone().with_groups(vec![1, 0, 0]).is_err() && base.with_groups(vec![0, 1]).is_err());
    let y: Vec<f64> = (0..des.len())
        .map(|id| {
            let u = des.row(id).unwrap().unit;
            let x: Vec<f64> = u.iter().map(|v| -PI + 2.0 * PI * v).collect();
            ishigami(&x)
        })
        .collect();
    let si = sobol_indices("y", des.layout(), &y, &BootstrapOptions::default()).unwrap();
    let (s1, _, _) = ishigami_analytic();
    let g = 1.0 - s1[1];
    for (e, want) in [(si.s1[0], g), (si.st[0], g), (si.s1[1], s1[1]), (si.st[1], s1[1]), (si.s2[0].estimate, 0.0)] {
        eprintln!("{e:?} vs {want}");
        assert!((e.value - want).abs() < 0.02, "{e:?} vs {want}");
    }
    for (e, want) in [(si.s1[0], g), (si.st[0], g), (si.s1[1], s1[1]), (si.st[1], s1[1])] {
        assert!(e.normal_covers(want), "{e:?} vs {want}");
    }
}
