//! Interval branch-and-bound certificates: the paper's Example 1 design is proved on the
//! whole box, a weaker gain is refuted at a proved point.

use contraction_lab::core::certify::{CertifyOptions, Verdict, certify};
use contraction_lab::core::reference::shipped;
use contraction_lab::core::system::System;

fn ex1_with(u_plus: &str) -> System {
    let mut s = shipped("example1");
    s.u_plus = Some(vec![u_plus.into()]);
    System::new(&s).unwrap()
}

#[test]
fn example1_switched_design_is_certified_at_rate_c_bar_minus_delta() {
    let sys = ex1_with("-10*x2");
    let cert = certify(&sys, &CertifyOptions::default()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert_eq!(cert.undecided, 0);
    assert!(cert.counterexample.is_none());
    approx::assert_relative_eq!(cert.rate, 2.0 - 1e-6, epsilon = 1e-15);
    approx::assert_relative_eq!(cert.certified_fraction, 1.0, epsilon = 1e-12);
}

#[test]
fn example1_is_proved_at_exactly_c_bar_because_its_arithmetic_is_exact() {
    // The design has zero margin at x2 = 7 (column 2 of μ1 is 2·x2 − 16 = −2 there). The
    // interval arithmetic rounds only inexact results, and these are exact, so δ = 0
    // proves rate 2 itself — which is true.
    let sys = ex1_with("-10*x2");
    let opts = CertifyOptions {
        delta: 0.0,
        max_depth: 20,
        ..Default::default()
    };
    let cert = certify(&sys, &opts).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert_eq!(cert.rate, 2.0);
}

#[test]
fn a_design_that_misses_c_bar_by_an_ulp_is_never_certified_at_c_bar() {
    // u⁺ = −9.999999999999998·x2: column 2 of μ1 is 2·x2 − 16 + 2ε′ > −2 at x2 = 7.
    let sys = ex1_with("-9.999999999999998*x2");
    let opts = CertifyOptions {
        delta: 0.0,
        max_depth: 30,
        time_limit_secs: 2.0,
        ..Default::default()
    };
    let cert = certify(&sys, &opts).unwrap();
    assert_ne!(cert.verdict, Verdict::Certified, "{cert:#?}");
}

#[test]
fn example1_with_gain_five_has_a_proved_counterexample() {
    let sys = ex1_with("-5*x2");
    let cert = certify(&sys, &CertifyOptions::default()).unwrap();
    assert_eq!(cert.verdict, Verdict::Counterexample);
    let cx = cert.counterexample.unwrap();
    assert_eq!(cx.condition, 1);
    // μ1(∂F⁺/∂x) = max(−4, 2 x2 − 11) > −2 exactly for x2 > 4.5 (and x2 ≤ 7 in C_d).
    assert!(cx.x[1] > 4.5 && cx.x[1] <= 7.0, "{:?}", cx.x);
    approx::assert_relative_eq!(cx.mu_lower, 2.0 * cx.x[1] - 11.0, epsilon = 1e-9);
    assert!(cx.mu_lower > cx.limit);
}

#[test]
fn example2_global_design_is_certified_on_its_box() {
    let sys = System::new(&shipped("example2")).unwrap();
    let cert = certify(&sys, &CertifyOptions::default()).unwrap();
    assert_eq!(
        cert.verdict,
        Verdict::Certified,
        "{:?}",
        cert.counterexample
    );
}

#[test]
fn condition_three_failure_is_found_on_sigma() {
    // u⁺ = 40 − 10·x2 satisfies condition 1 (μ1 = max(−4, 2·x2 − 16) ≤ −2 on x2 ≤ 7) but
    // not condition 3: on Σ (x2 = 2) u⁺ = 20 and μ1(g u⁺ ∇Hᵀ) = 4u⁺ + 2|u⁺| = 120 > 0.
    let sys = ex1_with("40 - 10*x2");
    let opts = CertifyOptions {
        max_depth: 24,
        time_limit_secs: 5.0,
        ..Default::default()
    };
    let cert = certify(&sys, &opts).unwrap();
    assert_eq!(cert.verdict, Verdict::Counterexample);
    let cx = cert.counterexample.unwrap();
    assert_eq!(cx.condition, 3);
    // On Σ (x2 = 2): u⁺ = 20 and μ1 = 4u⁺ + 2|u⁺| = 120.
    assert!((cx.x[1] - 2.0).abs() < 1e-9, "{:?}", cx.x);
    assert!(cx.h_residual.unwrap() < 1e-9);
    approx::assert_relative_eq!(cx.mu_lower, 120.0, max_relative = 1e-6);
    // Mapped exhaustively, nothing along Σ is certified.
    let opts = CertifyOptions {
        stop_at_counterexample: false,
        ..opts
    };
    let cert = certify(&sys, &opts).unwrap();
    for b in cert
        .boxes
        .iter()
        .filter(|b| b.verdict == Verdict::Certified)
    {
        assert!(!(b.lo[1] <= 2.0 && b.hi[1] >= 2.0), "{b:?}");
    }
}

#[test]
fn certificate_counts_add_up() {
    let sys = ex1_with("-10*x2");
    let cert = certify(&sys, &CertifyOptions::default()).unwrap();
    eprintln!(
        "leaves {} evaluated {} depth {} {:.4}s",
        cert.boxes.len(),
        cert.evaluated,
        cert.max_depth_reached,
        cert.elapsed_secs
    );
    assert_eq!(
        cert.boxes.len(),
        cert.certified + cert.undecided + cert.counterexample_boxes
    );
}
