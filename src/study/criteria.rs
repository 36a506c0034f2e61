//! Design criteria: the `[criteria]` table of a spec, one grammar for every use (the
//! exceedance probabilities of `hydrosweep analyze` and the design envelope of
//! `hydrosweep envelope`).
//!
//! ```toml
//! [criteria]
//! x_amplitude      = { max = 3e-3 }    # pass when x_amplitude <= 3e-3
//! p_upper_min      = { min = -1e5 }    # pass when p_upper_min >= -1e5
//! resonance_margin = { min = 0.05 }
//! f_d_lin          = { min = 2.0, max = 9.0 }
//! ```
//!
//! Each key is a numeric output column of the dataset (for a test-function model, `y`); each
//! value is an inline table with `min`, `max` or both (finite numbers, `min <= max`). The rule is
//! **inclusive**: a value passes a limit when it lies on it (`value <= max`, `value >= min`). A
//! value that is not a number (NaN: a failed run, or a metric that is undefined for the run)
//! passes no limit. A limit is *exceeded* on the side it guards: `max` on the side `above`
//! (P(value > max)), `min` on the side `below` (P(value < min)).

/// Which side of its threshold a limit guards against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// A `max` limit: values above the threshold fail.
    Above,
    /// A `min` limit: values below the threshold fail.
    Below,
}

impl Side {
    /// `above` or `below`, as written in the output tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Above => "above",
            Side::Below => "below",
        }
    }
}

/// One limit of one criterion: a threshold and the side that fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// The threshold, in the column's unit.
    pub threshold: f64,
    /// The failing side.
    pub side: Side,
}

impl Limit {
    /// Whether `value` violates this limit (strictly beyond the threshold, or not a number).
    pub fn exceeded(&self, value: f64) -> bool {
        match self.side {
            Side::Above => !(value <= self.threshold),
            Side::Below => !(value >= self.threshold),
        }
    }

    /// Signed margin of `value` to this limit in the column's unit: positive inside (passing),
    /// zero on the threshold, negative beyond it; NaN for NaN.
    pub fn margin(&self, value: f64) -> f64 {
        match self.side {
            Side::Above => self.threshold - value,
            Side::Below => value - self.threshold,
        }
    }
}

/// One criterion: an output column with a lower limit, an upper limit or both.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// The output column.
    pub column: String,
    /// `min`: the smallest passing value (inclusive).
    pub min: Option<f64>,
    /// `max`: the largest passing value (inclusive).
    pub max: Option<f64>,
    /// Line of the key in the spec (1-based).
    pub line: usize,
}

impl Criterion {
    /// The criterion's limits: `min` (side below) first, then `max` (side above).
    pub fn limits(&self) -> Vec<Limit> {
        let mut v = Vec::with_capacity(2);
        if let Some(t) = self.min {
            v.push(Limit { threshold: t, side: Side::Below });
        }
        if let Some(t) = self.max {
            v.push(Limit { threshold: t, side: Side::Above });
        }
        v
    }

    /// Whether `value` passes every limit (inclusive; NaN never passes).
    pub fn passes(&self, value: f64) -> bool {
        self.limits().iter().all(|l| !l.exceeded(value))
    }

    /// The margin of the binding limit: the smallest [`Limit::margin`] (negative: fails by that much).
    pub fn margin(&self, value: f64) -> f64 {
        self.limits().iter().map(|l| l.margin(value)).fold(f64::INFINITY, |a, b| if b.is_nan() || a.is_nan() { f64::NAN } else { a.min(b) })
    }

    /// Which value of the column is the worst for this criterion over a set of runs: `max`-only
    /// criteria take the largest, `min`-only the smallest, two-sided the one with the least margin.
    pub fn worst_of(&self, a: f64, b: f64) -> f64 {
        if a.is_nan() {
            return a;
        }
        if b.is_nan() {
            return b;
        }
        if self.margin(b) < self.margin(a) {
            b
        } else {
            a
        }
    }

    /// The criterion as spec text, e.g. `x_amplitude = { max = 0.003 }`.
    pub fn to_spec(&self) -> String {
        let mut parts = Vec::new();
        if let Some(t) = self.min {
            parts.push(format!("min = {}", fmt_num(t)));
        }
        if let Some(t) = self.max {
            parts.push(format!("max = {}", fmt_num(t)));
        }
        format!("{} = {{ {} }}", self.column, parts.join(", "))
    }
}

/// A number as shortest round-trip TOML text (`3e-3` prints as `0.003`, `25e6` as `25000000.0`).
pub fn fmt_num(x: f64) -> String {
    let s = format!("{x:?}");
    s
}

/// A number as short TOML text for people: plain between 1e-3 and 1e6 (`9.8`, `0.003`,
/// `50010`), else with an exponent (`1e9`, `2e-8`, `-1.5e6`).
pub fn spec_num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-3..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Spec;

    const HEAD: &str = "name = \"c\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\n";

    fn parse(criteria: &str) -> Result<Vec<Criterion>, crate::study::SpecError> {
        Spec::parse(&format!("{HEAD}[criteria]\n{criteria}\n"), "c.toml").map(|s| s.criteria)
    }

    #[test]
    fn inclusive_edges_and_nan() {
        let c = Criterion { column: "x_amplitude".into(), min: None, max: Some(3e-3), line: 1 };
        assert!(c.passes(3e-3), "the threshold itself passes");
        assert!(!c.passes(3e-3 + 1e-18));
        assert!(!c.passes(f64::NAN));
        assert_eq!(c.margin(1e-3), 2e-3);
        let lo = Criterion { column: "p_upper_min".into(), min: Some(-1e5), max: None, line: 1 };
        assert!(lo.passes(-1e5) && !lo.passes(-1.000001e5));
        assert_eq!(lo.worst_of(-2e4, -9e4), -9e4);
        assert_eq!(c.worst_of(1e-3, 2e-3), 2e-3);
        let both = Criterion { column: "f_d_lin".into(), min: Some(2.0), max: Some(9.0), line: 1 };
        assert_eq!(both.margin(8.5), 0.5);
        assert_eq!(both.margin(2.25), 0.25);
        assert_eq!(both.worst_of(8.5, 2.25), 2.25);
        assert!(Limit { threshold: 1.0, side: Side::Above }.exceeded(f64::NAN));
    }

    #[test]
    fn parses_the_grammar_in_order() {
        let c = parse("x_amplitude = { max = 3e-3 }\np_upper_min = { min = -1e5 }\nf_d_lin = { min = 2, max = 9.0 }").unwrap();
        assert_eq!(c.len(), 3);
        assert_eq!((c[0].column.as_str(), c[0].min, c[0].max, c[0].line), ("x_amplitude", None, Some(3e-3), 6));
        assert_eq!((c[1].min, c[1].max), (Some(-1e5), None));
        assert_eq!((c[2].min, c[2].max), (Some(2.0), Some(9.0)));
        assert_eq!(c[2].limits().iter().map(|l| l.side).collect::<Vec<_>>(), vec![Side::Below, Side::Above]);
        assert_eq!(c[0].to_spec(), "x_amplitude = { max = 0.003 }");
    }

    #[test]
    fn bad_criteria_name_file_line_key_and_range() {
        let e = parse("x_amplitud = { max = 3e-3 }").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("criteria.x_amplitud"));
        assert!(e.message.contains("did you mean `x_amplitude`"), "{e}");
        assert_eq!(e.line, Some(6));
        let e = parse("x_amplitude = { maximum = 3e-3 }").unwrap_err();
        assert!(e.message.contains("allowed keys: min, max"), "{e}");
        let e = parse("f_d_lin = { min = 9, max = 2 }").unwrap_err();
        assert!(e.message.contains("min <= max"), "{e}");
        let e = parse("f_d_lin = {}").unwrap_err();
        assert!(e.message.contains("empty criterion"), "{e}");
        let e = parse("f_d_lin = 3.0").unwrap_err();
        assert!(e.message.contains("inline table"), "{e}");
        let e = parse("f_d_lin = { max = inf }").unwrap_err();
        assert!(e.message.contains("finite"), "{e}");
        let e = parse("status = { max = 1 }").unwrap_err();
        assert!(e.message.contains("not a numeric output column"), "{e}");
    }

    #[test]
    fn spec_numbers_for_people() {
        assert_eq!(spec_num(9.8), "9.8");
        assert_eq!(spec_num(0.003), "0.003");
        assert_eq!(spec_num(1e9), "1e9");
        assert_eq!(spec_num(-1e5), "-100000");
        assert_eq!(spec_num(2e-8), "2e-8");
        assert_eq!(spec_num(-1.5e6), "-1.5e6");
        for x in [9.8, 1e9, 2e-8, 0.1 + 0.2, -123456789.5] {
            assert_eq!(spec_num(x).parse::<f64>().unwrap(), x, "round trip");
        }
    }

    #[test]
    fn criteria_do_not_change_the_plan() {
        let a = Spec::parse(HEAD, "a.toml").unwrap();
        let b = Spec::parse(&format!("{HEAD}[criteria]\nx_amplitude = {{ max = 3e-3 }}\n"), "b.toml").unwrap();
        assert_eq!(a.plan_sha256(false), b.plan_sha256(false));
    }
}
