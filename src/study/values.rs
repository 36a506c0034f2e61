//! Value generators of grid axes: linspace, logspace and range.

/// The most values one grid axis may hold (generators included).
pub const MAX_AXIS_VALUES: usize = 1_000_000;

/// `n` points from `a` to `b` inclusive (numpy's linspace): a + (b − a)·i/(n − 1), the last
/// exactly b.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![a],
        _ => (0..n).map(|i| if i == n - 1 { b } else { a + (b - a) * i as f64 / (n - 1) as f64 }).collect(),
    }
}

/// `n` points from `a` to `b`, geometric: a·(b/a)^(i/(n−1)); first exactly a, last exactly b.
pub fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![a],
        _ => (0..n)
            .map(|i| match i {
                0 => a,
                _ if i == n - 1 => b,
                _ => a * (b / a).powf(i as f64 / (n - 1) as f64),
            })
            .collect(),
    }
}

/// The values a + i·step that do not pass b (b included, exactly, when hit to within
/// 1e-9·|step|). `Err` explains a zero or wrong-sign step or too many values.
pub fn range(a: f64, b: f64, step: f64) -> Result<Vec<f64>, String> {
    if step == 0.0 {
        return Err("range step must not be zero".into());
    }
    if b != a && (b - a).signum() != step.signum() {
        return Err(format!(
            "range step = {step} has the wrong sign: from a = {a} to b = {b} it must be {}",
            if b > a { "positive" } else { "negative" }
        ));
    }
    let tol = 1e-9 * step.abs();
    let q = (b - a) / step;
    if q + 1.0 > MAX_AXIS_VALUES as f64 {
        return Err(format!("range gives {} values, more than the limit of {MAX_AXIS_VALUES} per axis", q.floor() + 1.0));
    }
    let within = |i: usize| (a + i as f64 * step - b) * step.signum() <= tol;
    let mut n = (q + 1e-9).floor().max(0.0) as usize + 1;
    while n > 1 && !within(n - 1) {
        n -= 1;
    }
    while within(n) {
        n += 1;
    }
    let mut v: Vec<f64> = (0..n).map(|i| a + i as f64 * step).collect();
    if let Some(last) = v.last_mut() {
        if (*last - b).abs() <= tol {
            *last = b;
        }
    }
    Ok(v)
}

