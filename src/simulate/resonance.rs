//! Resonance margins: how far a design's hold frequencies are from the bands where the gate and
//! the structure have their natural frequencies (the paper's reason to exist).
//!
//! The relative distance of a frequency f to a band [lo, hi] is (lo − f)/f below it,
//! (f − hi)/f above it, and −min(f − lo, hi − f)/f inside it (negative: how deep inside). The
//! margin of a run is the smallest distance of f_d_lin, and of f_sim where it exists, to any
//! band; the run is resonant when the margin is ≤ 0 (touching a band counts).

/// One band of structural natural frequencies, Hz.
pub type Band = (f64, f64);

/// The relative distance of `f` to `band` (negative inside).
pub fn distance(f: f64, (lo, hi): Band) -> f64 {
    if f < lo {
        (lo - f) / f
    } else if f > hi {
        (f - hi) / f
    } else {
        -(f - lo).min(hi - f) / f
    }
}

/// The margin of a run with linear frequency `f_lin` and simulated frequency `f_sim` (NaN when
/// it has none) against `bands`: (margin, index of the nearest band). NaN and `None` when
/// `f_lin` is not finite or there are no bands.
pub fn margin(f_lin: f64, f_sim: f64, bands: &[Band]) -> (f64, Option<usize>) {
    let mut best = (f64::NAN, None);
    for f in [f_lin, f_sim] {
        if !(f.is_finite() && f > 0.0) {
            continue;
        }
        for (i, &b) in bands.iter().enumerate() {
            let d = distance(f, b);
            if best.1.is_none() || d < best.0 {
                best = (d, Some(i));
            }
        }
    }
    if !(f_lin.is_finite() && f_lin > 0.0) {
        return (f64::NAN, None);
    }
    best
}

/// A band as text, e.g. `3-4.5 Hz`.
pub fn band_name((lo, hi): Band) -> String {
    format!("{lo}-{hi} Hz")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_below_inside_above_and_at_the_edge() {
        let b = (3.0, 4.5);
        assert_eq!(distance(2.0, b), 0.5);
        assert_eq!(distance(6.0, b), 0.25);
        assert_eq!(distance(4.0, b), -0.125); // 0.5 Hz from the top edge, of 4 Hz
        assert_eq!(distance(3.0, b), 0.0);
        assert_eq!(margin(2.0, f64::NAN, &[b, (11.0, 13.0)]), (0.5, Some(0)));
        assert_eq!(margin(10.0, f64::NAN, &[b, (11.0, 13.0)]), (0.1, Some(1)));
        // f_sim counts where it exists: the nearer of the two.
        assert_eq!(margin(2.0, 2.5, &[b]).0, 0.2);
        assert!(margin(f64::NAN, 2.0, &[b]).0.is_nan());
    }
}
