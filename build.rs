//! Which SIMD paths of the batched step loop the machine that builds (and, in CI, tests) can
//! run: `cfg(hs_cpu_avx2)` and `cfg(hs_cpu_avx512)`, read by `tests/lanes_paths.rs` so that a
//! path this CPU lacks shows as an *ignored* test with the reason, not as a pass.
//! `HYDROSWEEP_REQUIRE_SIMD=avx512` (or `avx2`, comma-separated) sets the cfg whatever the CPU:
//! the test then runs and fails on a machine without the path, so a CI machine that has it
//! proves it. The library itself does not read these cfgs (it detects the CPU at run time).
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=HYDROSWEEP_REQUIRE_SIMD");
    println!("cargo::rustc-check-cfg=cfg(hs_cpu_avx2)");
    println!("cargo::rustc-check-cfg=cfg(hs_cpu_avx512)");
    let required = std::env::var("HYDROSWEEP_REQUIRE_SIMD").unwrap_or_default();
    let required: Vec<String> = required.split(',').map(|s| s.trim().to_ascii_lowercase()).filter(|s| !s.is_empty()).collect();
    let (mut avx2, mut avx512) = (false, false);
    // Detect only when the build host is the target (no cross build).
    #[cfg(target_arch = "x86_64")]
    if std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() == Ok("x86_64") && std::env::var("HOST") == std::env::var("TARGET") {
        avx2 = std::is_x86_feature_detected!("avx2");
        avx512 = avx2 && std::is_x86_feature_detected!("avx512f");
    }
    if avx2 || required.iter().any(|r| r == "avx2") {
        println!("cargo:rustc-cfg=hs_cpu_avx2");
    }
    if avx512 || required.iter().any(|r| r == "avx512") {
        println!("cargo:rustc-cfg=hs_cpu_avx512");
    }
}
