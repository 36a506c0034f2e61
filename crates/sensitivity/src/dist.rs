//! Factor distributions and their inverse CDFs (unit-cube coordinate → factor value).
//!
//! A [`Dist`] is plain data as a spec would state it; [`Factor::new`] validates it under the
//! factor's name and precomputes what [`Factor::ppf`] needs (the truncated normal's probability
//! interval, the cumulative choice weights).
//!
//! Inverse CDFs accept the closed interval `u ∈ [0, 1]` (Morris grids contain 0 and 1): bounded
//! distributions map 0 and 1 to their bounds; the untruncated normal clamps `u` into
//! `[2⁻⁵³, 1 − 2⁻⁵³]` (±8.2 σ) instead of returning ±∞. Sobol' points never reach either end
//! (see [`super::sobol_seq`]). Normal quantiles use statrs' `erfc` / `erfc_inv` (the same
//! functions as its `Normal::inverse_cdf`).

use serde::Serialize;
use statrs::function::erf::{erfc, erfc_inv};

use super::SensitivityError;

/// The smallest probability given to an unbounded inverse CDF (and 1 minus it, the largest).
pub const U_GUARD: f64 = 1.0 / (1u64 << 53) as f64;

/// Standard normal CDF Φ.
pub fn norm_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Standard normal quantile Φ⁻¹ (`p` in (0, 1)).
pub fn norm_ppf(p: f64) -> f64 {
    -std::f64::consts::SQRT_2 * erfc_inv(2.0 * p)
}

/// A factor's value: a number, or a label (choice factors such as oil names).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum FactorValue {
    /// A numeric value.
    Number(f64),
    /// A categorical label.
    Text(String),
}

impl FactorValue {
    /// The number, if numeric.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            FactorValue::Number(x) => Some(*x),
            FactorValue::Text(_) => None,
        }
    }

    /// The label, if categorical.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            FactorValue::Number(_) => None,
            FactorValue::Text(s) => Some(s),
        }
    }
}

impl std::fmt::Display for FactorValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FactorValue::Number(x) => write!(f, "{x}"),
            FactorValue::Text(s) => write!(f, "{s:?}"),
        }
    }
}

/// A factor's distribution, as stated in a spec.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Dist {
    /// Uniform on `[a, b]`, `a < b`.
    Uniform {
        /// Lower bound.
        a: f64,
        /// Upper bound.
        b: f64,
    },
    /// `ln x` uniform on `[ln a, ln b]`, `0 < a < b`.
    LogUniform {
        /// Lower bound (> 0).
        a: f64,
        /// Upper bound.
        b: f64,
    },
    /// Normal with mean `mu` and standard deviation `sigma > 0`, optionally truncated to
    /// `[lo, hi]` (sampled by the inverse CDF on the restricted probability interval).
    Normal {
        /// Mean.
        mu: f64,
        /// Standard deviation (> 0).
        sigma: f64,
        /// Truncation bounds `(lo, hi)`, `lo < hi`.
        truncate: Option<(f64, f64)>,
    },
    /// Triangular on `[a, b]` with mode `mode`, `a ≤ mode ≤ b`, `a < b`.
    Triangular {
        /// Lower bound.
        a: f64,
        /// Mode.
        mode: f64,
        /// Upper bound.
        b: f64,
    },
    /// A discrete choice among `values` (all numbers or all labels), with equal probabilities
    /// or the given positive `weights`, which are relative: value i has probability
    /// `w_i / Σ w` (`[2, 1, 1]` is `[0.5, 0.25, 0.25]`; `plan` prints the probabilities).
    Choice {
        /// The values, in order (the unit interval is split in this order).
        values: Vec<FactorValue>,
        /// Optional positive weights, one per value.
        weights: Option<Vec<f64>>,
    },
}

/// Where a factor's values lie.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Support {
    /// The closed interval `[lo, hi]` (infinite ends for the untruncated normal).
    Interval {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// One of these values.
    Set(Vec<FactorValue>),
}

impl Support {
    /// Whether `v` lies in the support.
    pub fn contains(&self, v: &FactorValue) -> bool {
        match (self, v) {
            (Support::Interval { lo, hi }, FactorValue::Number(x)) => *lo <= *x && *x <= *hi,
            (Support::Set(vals), v) => vals.contains(v),
            _ => false,
        }
    }
}

/// Precomputed quantities of a validated distribution.
#[derive(Debug, Clone, PartialEq)]
enum Prepared {
    None,
    /// Standardised truncation and its probability interval; `upper` = reflected (both bounds
    /// above the mean, where Φ near 1 would lose digits).
    TruncNormal { p_lo: f64, p_hi: f64, reflect: bool },
    /// Cumulative probabilities, the last exactly 1.
    Cumulative(Vec<f64>),
}

/// A named, validated factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    name: String,
    dist: Dist,
    prep: Prepared,
}

fn bad(name: &str, reason: String) -> SensitivityError {
    SensitivityError::InvalidFactor { factor: name.to_string(), reason }
}

impl Factor {
    /// Validates `dist` for factor `name`.
    ///
    /// Errors ([`SensitivityError::InvalidFactor`], naming the factor): non-finite parameters,
    /// `a ≥ b`, `a ≤ 0` for log-uniform, `sigma ≤ 0`, a truncation interval that is empty or
    /// carries (numerically) no probability, a mode outside `[a, b]`, an empty choice, mixed
    /// numbers and labels, duplicate values, weights of the wrong length or not positive.
    pub fn new(name: impl Into<String>, dist: Dist) -> Result<Self, SensitivityError> {
        let name = name.into();
        let finite = |what: &str, x: f64| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(bad(&name, format!("{what} = {x} is not finite")))
            }
        };
        let prep = match &dist {
            Dist::Uniform { a, b } => {
                finite("a", *a)?;
                finite("b", *b)?;
                if a >= b {
                    return Err(bad(&name, format!("uniform needs a < b, got [{a}, {b}]")));
                }
                if !(b - a).is_finite() {
                    return Err(bad(
                        &name,
                        format!("uniform [{a:e}, {b:e}]: the width b - a overflows to infinity; allowed: a finite width, b - a <= {:e}", f64::MAX),
                    ));
                }
                Prepared::None
            }
            Dist::LogUniform { a, b } => {
                finite("a", *a)?;
                finite("b", *b)?;
                if *a <= 0.0 {
                    return Err(bad(&name, format!("loguniform needs a > 0, got a = {a}")));
                }
                if a >= b {
                    return Err(bad(&name, format!("loguniform needs a < b, got [{a}, {b}]")));
                }
                Prepared::None
            }
            Dist::Normal { mu, sigma, truncate } => {
                finite("mu", *mu)?;
                finite("sigma", *sigma)?;
                if *sigma <= 0.0 {
                    return Err(bad(&name, format!("normal needs sigma > 0, got {sigma}")));
                }
                if !(mu.abs() + 9.0 * sigma).is_finite() {
                    return Err(bad(&name, format!("normal [{mu}, {sigma}]: mu ± 9 sigma overflows to infinity; allowed: |mu| + 9 sigma <= {:e}", f64::MAX)));
                }
                match truncate {
                    None => Prepared::None,
                    Some((lo, hi)) => {
                        finite("truncate lower bound", *lo)?;
                        finite("truncate upper bound", *hi)?;
                        if lo >= hi {
                            return Err(bad(
                                &name,
                                format!("truncate needs lo < hi, got [{lo}, {hi}]"),
                            ));
                        }
                        let (zl, zh) = ((lo - mu) / sigma, (hi - mu) / sigma);
                        let reflect = zl > 0.0;
                        let (p_lo, p_hi) = if reflect {
                            (norm_cdf(-zh), norm_cdf(-zl))
                        } else {
                            (norm_cdf(zl), norm_cdf(zh))
                        };
                        if !(p_hi > p_lo) || p_hi <= 0.0 {
                            return Err(bad(
                                &name,
                                format!(
                                    "truncate [{lo}, {hi}] lies {:.1} sigma from the mean {mu}: \
                                     no probability left to sample",
                                    zl.abs().min(zh.abs())
                                ),
                            ));
                        }
                        Prepared::TruncNormal { p_lo, p_hi, reflect }
                    }
                }
            }
            Dist::Triangular { a, mode, b } => {
                finite("a", *a)?;
                finite("mode", *mode)?;
                finite("b", *b)?;
                if a >= b {
                    return Err(bad(&name, format!("triangular needs a < b, got [{a}, {b}]")));
                }
                if mode < a || mode > b {
                    return Err(bad(
                        &name,
                        format!("triangular mode {mode} lies outside [{a}, {b}]"),
                    ));
                }
                if !((b - a) * (b - a)).is_finite() {
                    return Err(bad(
                        &name,
                        format!("triangular [{a:e}, {b:e}]: (b - a)² overflows in the inverse CDF; allowed: b - a <= {:e}", f64::MAX.sqrt()),
                    ));
                }
                Prepared::None
            }
            Dist::Choice { values, weights } => {
                if values.is_empty() {
                    return Err(bad(&name, "choice needs at least one value".into()));
                }
                let numbers = values.iter().filter(|v| v.as_f64().is_some()).count();
                if numbers != 0 && numbers != values.len() {
                    return Err(bad(&name, "choice values must be all numbers or all labels".into()));
                }
                for (i, v) in values.iter().enumerate() {
                    if let FactorValue::Number(x) = v {
                        finite("choice value", *x)?;
                    }
                    if values[..i].contains(v) {
                        return Err(bad(&name, format!("choice value {v} appears twice")));
                    }
                }
                let w: Vec<f64> = match weights {
                    None => vec![1.0; values.len()],
                    Some(w) => {
                        if w.len() != values.len() {
                            return Err(bad(
                                &name,
                                format!("{} weights for {} choice values", w.len(), values.len()),
                            ));
                        }
                        if let Some(x) = w.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                            return Err(bad(
                                &name,
                                format!("choice weights must be finite and positive, got {x}"),
                            ));
                        }
                        w.clone()
                    }
                };
                let total: f64 = w.iter().sum();
                let mut acc = 0.0;
                let mut cum: Vec<f64> = w
                    .iter()
                    .map(|x| {
                        acc += x;
                        acc / total
                    })
                    .collect();
                *cum.last_mut().unwrap() = 1.0;
                Prepared::Cumulative(cum)
            }
        };
        Ok(Factor { name, dist, prep })
    }

    /// The factor's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The distribution.
    pub fn dist(&self) -> &Dist {
        &self.dist
    }

    /// Whether the factor takes numbers (everything but a choice among labels).
    pub fn is_numeric(&self) -> bool {
        match &self.dist {
            Dist::Choice { values, .. } => values[0].as_f64().is_some(),
            _ => true,
        }
    }

    /// Whether the support is bounded (all but the untruncated normal). Morris grids reach
    /// u = 0 and 1, where an unbounded factor is clamped to ±8.2 σ; a caller may prefer to
    /// require a truncation there.
    pub fn is_bounded(&self) -> bool {
        !matches!(self.dist, Dist::Normal { truncate: None, .. })
    }

    /// Where the factor's values lie, for validating designs and local base points.
    pub fn support(&self) -> Support {
        match &self.dist {
            Dist::Uniform { a, b } | Dist::LogUniform { a, b } | Dist::Triangular { a, b, .. } => {
                Support::Interval { lo: *a, hi: *b }
            }
            Dist::Normal { truncate: Some((lo, hi)), .. } => Support::Interval { lo: *lo, hi: *hi },
            Dist::Normal { truncate: None, .. } => {
                Support::Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY }
            }
            Dist::Choice { values, .. } => Support::Set(values.clone()),
        }
    }

    /// For a choice, the probability of each value (the weights normalised to sum 1: weights
    /// are relative); `None` for other distributions.
    pub fn probabilities(&self) -> Option<Vec<f64>> {
        match &self.prep {
            Prepared::Cumulative(cum) => Some(cum.iter().scan(0.0, |prev, &c| {
                let p = c - *prev;
                *prev = c;
                Some(p)
            }).collect()),
            _ => None,
        }
    }

    /// For a choice, the index of the value chosen at `u`; `None` for other distributions.
    pub fn choice_index(&self, u: f64) -> Option<usize> {
        match &self.prep {
            Prepared::Cumulative(cum) => {
                let k = cum.partition_point(|&c| c <= u);
                Some(k.min(cum.len() - 1))
            }
            _ => None,
        }
    }

    /// The numeric value at `u` (`None` for a choice among labels). See [`Factor::ppf`].
    pub fn ppf_f64(&self, u: f64) -> Option<f64> {
        let u = if u.is_nan() { u } else { u.clamp(0.0, 1.0) };
        Some(match (&self.dist, &self.prep) {
            (Dist::Uniform { a, b }, _) => {
                if u >= 1.0 {
                    *b
                } else {
                    (a + u * (b - a)).min(*b)
                }
            }
            (Dist::LogUniform { a, b }, _) => {
                if u <= 0.0 {
                    *a
                } else if u >= 1.0 {
                    *b
                } else {
                    (a.ln() + u * (b.ln() - a.ln())).exp().clamp(*a, *b)
                }
            }
            (Dist::Normal { mu, sigma, truncate: None }, _) => {
                mu + sigma * norm_ppf(u.clamp(U_GUARD, 1.0 - U_GUARD))
            }
            (Dist::Normal { mu, sigma, truncate: Some((lo, hi)) }, Prepared::TruncNormal { p_lo, p_hi, reflect }) => {
                // The ends exactly (Φ⁻¹(Φ(z)) does not round-trip to the last bit).
                if u <= 0.0 {
                    return Some(*lo);
                }
                if u >= 1.0 {
                    return Some(*hi);
                }
                let x = if *reflect {
                    mu - sigma * norm_ppf(p_lo + (1.0 - u) * (p_hi - p_lo))
                } else {
                    mu + sigma * norm_ppf(p_lo + u * (p_hi - p_lo))
                };
                // Φ⁻¹(0) = −∞ at a bound far out in the tail: the bound is the limit.
                if x.is_nan() {
                    x
                } else {
                    x.clamp(*lo, *hi)
                }
            }
            (Dist::Triangular { a, mode, b }, _) => {
                let fc = (mode - a) / (b - a);
                let x = if u < fc {
                    a + (u * (b - a) * (mode - a)).sqrt()
                } else {
                    b - ((1.0 - u) * (b - a) * (b - mode)).sqrt()
                };
                x.clamp(*a, *b)
            }
            (Dist::Choice { values, .. }, _) => {
                return values[self.choice_index(u)?].as_f64();
            }
            (Dist::Normal { .. }, _) => unreachable!("validated truncated normal"),
        })
    }

    /// The inverse CDF: the factor value at unit-cube coordinate `u ∈ [0, 1]`.
    pub fn ppf(&self, u: f64) -> FactorValue {
        match &self.dist {
            Dist::Choice { values, .. } => {
                values[self.choice_index(if u.is_nan() { 0.0 } else { u }).unwrap()].clone()
            }
            _ => FactorValue::Number(self.ppf_f64(u).unwrap()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(d: Dist) -> Factor {
        Factor::new("x", d).unwrap()
    }

    #[test]
    fn normal_quantiles() {
        assert!((norm_ppf(0.975) - 1.959963984540054).abs() < 1e-13);
        // statrs 0.18's erfc is good to ~1e-12 absolute here (2e-11 relative), ample for sampling.
        assert!((norm_cdf(1.959963984540054) - 0.975).abs() < 1e-11);
        assert_eq!(norm_ppf(0.5), 0.0);
    }

    #[test]
    fn medians_and_bounds() {
        let u = f(Dist::Uniform { a: 0.5, b: 9.5 });
        assert_eq!(u.ppf_f64(0.5), Some(5.0));
        assert_eq!((u.ppf_f64(0.0), u.ppf_f64(1.0)), (Some(0.5), Some(9.5)));
        let l = f(Dist::LogUniform { a: 2e3, b: 4e4 });
        assert!((l.ppf_f64(0.5).unwrap() - (2e3f64 * 4e4).sqrt()).abs() < 1e-9);
        assert_eq!((l.ppf_f64(0.0), l.ppf_f64(1.0)), (Some(2e3), Some(4e4)));
        let n = f(Dist::Normal { mu: 1.25e9, sigma: 5e7, truncate: None });
        assert_eq!(n.ppf_f64(0.5), Some(1.25e9));
        assert!((n.ppf_f64(0.975).unwrap() - (1.25e9 + 5e7 * 1.959963984540054)).abs() < 1e-3);
        assert!(n.ppf_f64(0.0).unwrap().is_finite() && n.ppf_f64(1.0).unwrap().is_finite());
        assert!(!n.is_bounded());
        let t = f(Dist::Triangular { a: 0.0, mode: 1.0, b: 4.0 });
        // F(mode) = 1/4; median where (4-x)^2/12 = 1/2.
        assert!((t.ppf_f64(0.25).unwrap() - 1.0).abs() < 1e-15);
        assert!((t.ppf_f64(0.5).unwrap() - (4.0 - 6f64.sqrt())).abs() < 1e-14);
        assert_eq!((t.ppf_f64(0.0), t.ppf_f64(1.0)), (Some(0.0), Some(4.0)));
    }

    #[test]
    fn truncated_normal() {
        // Symmetric truncation: median = mu, ends = bounds, CDF consistent inside.
        let n = f(Dist::Normal { mu: 1.25e9, sigma: 5e7, truncate: Some((1.0e9, 1.5e9)) });
        assert!((n.ppf_f64(0.5).unwrap() - 1.25e9).abs() < 1e-3);
        assert_eq!(n.ppf_f64(0.0), Some(1.0e9));
        assert_eq!(n.ppf_f64(1.0), Some(1.5e9));
        assert_eq!(n.support(), Support::Interval { lo: 1.0e9, hi: 1.5e9 });
        // One-sided: the truncated quantile at u is the untruncated one at Φ(a)+u(Φ(b)−Φ(a)).
        let n = f(Dist::Normal { mu: 0.0, sigma: 1.0, truncate: Some((0.0, 1.0)) });
        let (pa, pb) = (0.5, norm_cdf(1.0));
        for u in [0.1, 0.37, 0.9] {
            let want = norm_ppf(pa + u * (pb - pa));
            assert!((n.ppf_f64(u).unwrap() - want).abs() < 1e-14);
        }
        // Far upper tail (reflected branch): stays inside and monotone.
        let n = f(Dist::Normal { mu: 0.0, sigma: 1.0, truncate: Some((9.0, 10.0)) });
        let xs: Vec<f64> = [0.0, 0.25, 0.5, 0.75, 1.0].iter().map(|&u| n.ppf_f64(u).unwrap()).collect();
        assert!(xs.windows(2).all(|w| w[0] < w[1]), "{xs:?}");
        assert!(xs[0] >= 9.0 && xs[4] <= 10.0 && xs[2] < 9.2, "{xs:?}");
        let n = f(Dist::Normal { mu: 0.0, sigma: 1.0, truncate: Some((-10.0, -9.0)) });
        let m = n.ppf_f64(0.5).unwrap();
        assert!(m > -9.2 && m < -9.0, "{m}");
    }

    #[test]
    fn choices() {
        let oils: Vec<FactorValue> = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"]
            .iter()
            .map(|s| FactorValue::Text(s.to_string()))
            .collect();
        let c = f(Dist::Choice { values: oils.clone(), weights: None });
        assert_eq!(c.ppf(0.0), oils[0]);
        assert_eq!(c.ppf(0.34), oils[1]);
        assert_eq!(c.ppf(0.999), oils[2]);
        assert_eq!(c.ppf(1.0), oils[2]);
        assert_eq!(c.ppf_f64(0.5), None);
        assert!(!c.is_numeric());
        let c = f(Dist::Choice { values: oils.clone(), weights: Some(vec![8.0, 1.0, 1.0]) });
        assert_eq!(c.ppf(0.79), oils[0]);
        assert_eq!(c.ppf(0.81), oils[1]);
        assert!(c.support().contains(&oils[2]));
        let c = f(Dist::Choice {
            values: vec![FactorValue::Number(1.0), FactorValue::Number(2.0)],
            weights: None,
        });
        assert_eq!(c.ppf_f64(0.75), Some(2.0));
    }

    #[test]
    fn validation_names_the_factor() {
        let cases = [
            Dist::Uniform { a: 2.0, b: 1.0 },
            Dist::Uniform { a: 1.0, b: f64::NAN },
            Dist::LogUniform { a: 0.0, b: 1.0 },
            Dist::Normal { mu: 0.0, sigma: 0.0, truncate: None },
            Dist::Normal { mu: 0.0, sigma: 1.0, truncate: Some((1.0, 1.0)) },
            Dist::Normal { mu: 0.0, sigma: 1.0, truncate: Some((50.0, 60.0)) },
            Dist::Triangular { a: 0.0, mode: 2.0, b: 1.0 },
            Dist::Choice { values: vec![], weights: None },
            Dist::Choice {
                values: vec![FactorValue::Number(1.0), FactorValue::Text("a".into())],
                weights: None,
            },
            Dist::Choice { values: vec![FactorValue::Number(1.0)], weights: Some(vec![0.0]) },
            Dist::Choice { values: vec![FactorValue::Number(1.0)], weights: Some(vec![1.0, 2.0]) },
            Dist::Choice {
                values: vec![FactorValue::Number(1.0), FactorValue::Number(1.0)],
                weights: None,
            },
        ];
        for d in cases {
            let e = Factor::new("k_delta", d.clone()).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains("k_delta"), "{d:?}: {msg}");
        }
    }
}
