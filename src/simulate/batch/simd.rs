//! The instruction-set paths of the batched step loop: [`SimdPath`] (detection, the
//! environment's request, [`force_simd`]), the loop's entry point compiled once per path, and
//! [`lanes_fn`], which hands out the one for a path and a lane count.

use super::lanes::taylor_lanes;
use super::LANES;
use crate::model::Cylinder;
use crate::simulate::tracker::Extremum;
use crate::simulate::{RunOutput, Sampler, SolverSettings};
use std::sync::atomic::{AtomicU8, Ordering};

/// The signature of the batched loop on every path ([`taylor_lanes`]).
pub(super) type LanesFn = fn(&[&Cylinder], &SolverSettings, &mut [Vec<Extremum>], &mut [Option<RunOutput>], Option<Sampler<'_>>);

/// The Taylor-series runs of `cyls` (paper model only) through `L` lanes on the generic path:
/// `out[k]` gets case k's output.
#[inline(never)]
fn taylor_lanes_generic<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
    taylor_lanes::<L>(cyls, settings, ext, out, sampler)
}

/// The entry point `$name` of the batched loop on an x86-64 path: [`taylor_lanes`] compiled
/// with the target features `$features` (in `$imp`), behind a safe signature. Only reached
/// through [`lanes_fn`], for a path the CPU supports.
macro_rules! simd_entry {
    ($name:ident, $imp:ident, $features:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $imp<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
            taylor_lanes::<L>(cyls, settings, ext, out, sampler)
        }

        #[doc = concat!("[`taylor_lanes`] with ", $features, ", for a path the CPU supports.")]
        #[cfg(target_arch = "x86_64")]
        fn $name<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
            // SAFETY: `lanes_fn` only hands this out for a path the CPU supports.
            unsafe { $imp::<L>(cyls, settings, ext, out, sampler) }
        }
    };
}

simd_entry!(taylor_lanes_avx2, taylor_lanes_avx2_impl, "avx2");
simd_entry!(taylor_lanes_avx512, taylor_lanes_avx512_impl, "avx512f,avx2");

/// The batched loop of `path` with `lanes` lanes (1, 2, 4 or 8; `None` for another count or a
/// path this CPU cannot run).
pub(super) fn lanes_fn(path: SimdPath, lanes: usize) -> Option<LanesFn> {
    if !path.supported() {
        return None;
    }
    Some(match (path, lanes) {
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx512, 1) => taylor_lanes_avx512::<1>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx512, 8) => taylor_lanes_avx512::<8>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx2, 1) => taylor_lanes_avx2::<1>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx2, 4) => taylor_lanes_avx2::<4>,
        (_, 1) => taylor_lanes_generic::<1>,
        (_, 2) => taylor_lanes_generic::<2>,
        (_, 4) => taylor_lanes_generic::<4>,
        (_, 8) => taylor_lanes_generic::<8>,
        _ => return None,
    })
}


/// The instruction-set paths of the batched step loop, chosen at run time ([`SimdPath::current`]).
///
/// Each lane is a run of its own (its own steps), so neither the path nor its lane count
/// ([`SimdPath::lanes`]) changes a run's outputs: every path runs the same source with IEEE
/// operations rounded per element (Rust never contracts a multiply and an add into an FMA), so
/// all paths and lane counts give the same bits (tests/lanes.rs, tests/lanes_paths.rs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// Plain x86-64 (SSE2) or whatever the target's baseline is.
    Generic,
    /// AVX2 (x86-64).
    Avx2,
    /// AVX-512F (x86-64).
    Avx512,
}

impl SimdPath {
    /// Every path, from the narrowest.
    pub const ALL: [SimdPath; 3] = [SimdPath::Generic, SimdPath::Avx2, SimdPath::Avx512];

    /// The name `HYDROSWEEP_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Generic => "generic",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path named `s` (as [`SimdPath::name`] gives it).
    pub fn parse(s: &str) -> Option<SimdPath> {
        SimdPath::ALL.into_iter().find(|p| p.name() == s.trim().to_ascii_lowercase())
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            SimdPath::Generic => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The lanes of a batch on this path: one vector of f64 on AVX2 (4) and on AVX-512 (8);
    /// 4 on the generic path (two SSE2 vectors).
    pub fn lanes(self) -> usize {
        match self {
            SimdPath::Avx512 => 8,
            SimdPath::Generic | SimdPath::Avx2 => LANES,
        }
    }

    /// The widest path this CPU runs.
    pub fn best() -> SimdPath {
        SimdPath::ALL.into_iter().rev().find(|p| p.supported()).unwrap_or(SimdPath::Generic)
    }

    /// What the environment asks for: `HYDROSWEEP_SIMD=generic|avx2|avx512`, or the older
    /// `HYDROSWEEP_NO_AVX2` (any value: generic). `Err` names a value that is not a path.
    pub fn requested() -> Result<Option<SimdPath>, String> {
        if let Some(v) = std::env::var_os("HYDROSWEEP_SIMD") {
            let v = v.to_string_lossy();
            return SimdPath::parse(&v).map(Some).ok_or_else(|| format!("HYDROSWEEP_SIMD={v} is not one of generic, avx2, avx512"));
        }
        Ok(std::env::var_os("HYDROSWEEP_NO_AVX2").map(|_| SimdPath::Generic))
    }

    /// The path the batched runs take: [`force_simd`] if set, else the environment's request
    /// ([`SimdPath::requested`]) if this CPU runs it, else [`SimdPath::best`]. A request this
    /// CPU cannot run, or that is not a path, falls back to the best path with one warning on
    /// stderr (the outputs are the same on every path).
    pub fn current() -> SimdPath {
        match FORCED.load(Ordering::Relaxed) {
            1 => return SimdPath::Generic,
            2 => return SimdPath::Avx2,
            3 => return SimdPath::Avx512,
            _ => {}
        }
        *FROM_ENV.get_or_init(|| {
            let best = SimdPath::best();
            match SimdPath::requested() {
                Ok(None) => best,
                Ok(Some(p)) if p.supported() => p,
                Ok(Some(p)) => {
                    eprintln!("hydrosweep: HYDROSWEEP_SIMD={}: this CPU cannot run it; using {}", p.name(), best.name());
                    best
                }
                Err(msg) => {
                    eprintln!("hydrosweep: {msg}; using {}", best.name());
                    best
                }
            }
        })
    }
}

static FORCED: AtomicU8 = AtomicU8::new(0);
static FROM_ENV: std::sync::OnceLock<SimdPath> = std::sync::OnceLock::new();

/// Force the path of every batched run in this process (`None`: back to the environment's or
/// the best). `Err` if this CPU cannot run it. For tests and comparisons; not thread-local.
pub fn force_simd(path: Option<SimdPath>) -> Result<(), String> {
    let code = match path {
        None => 0,
        Some(p) if !p.supported() => return Err(format!("this CPU cannot run the {} path", p.name())),
        Some(SimdPath::Generic) => 1,
        Some(SimdPath::Avx2) => 2,
        Some(SimdPath::Avx512) => 3,
    };
    FORCED.store(code, Ordering::Relaxed);
    Ok(())
}
