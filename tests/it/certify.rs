//! Interval branch-and-bound certificates: the paper's Example 1 design is proved on the
//! whole box, a weaker gain is refuted at a proved point.

use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::model::system::System;
use contraction_lab::core::verify::certify::{CertifyOptions, Verdict, certify};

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

// ---- Regression tests of the soundness issue (#11), one per way a verdict could lie ----

use contraction_lab::core::analysis::check_conditions;
use contraction_lab::core::expr::interval::{Decoration, Interval, IntervalProgram, Registers};
use contraction_lab::core::expr::{Graph, Scope};
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::verify::certify::Obstacle;
use contraction_lab::core::verify::enclosure::{Enclosed, Enclosure};

fn system(toml: &str) -> System {
    System::new(&Scenario::from_toml(toml).unwrap()).unwrap()
}

fn quick() -> CertifyOptions {
    CertifyOptions {
        time_limit_secs: 2.0,
        ..Default::default()
    }
}

#[test]
fn sign_in_f_is_a_jump_not_a_zero_derivative() {
    // ∂f/∂x = −1 a.e., but f has two equilibria (±10): trajectories separate.
    let sys = system(
        r#"
states = ["x1"]
f = ["-x1 + 10*sign(x1)"]
g = [["1"]]
switching = "x1 - 100"
[measure]
c_bar = 0.5
[region]
x1 = [-20.0, 20.0]
"#,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_ne!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert!(cert.obstacles.iter().any(|(o, _)| *o == Obstacle::Jump));
    assert_eq!(sys.discontinuities().len(), 1);
    assert_eq!(sys.discontinuities()[0].field, "f[1]");
    assert_eq!(sys.discontinuities()[0].expression, "sign(x1)");
    let report = check_conditions(&sys, 101);
    assert!(!report.holds);
    assert_eq!(report.discontinuities.len(), 1);
}

#[test]
fn atan2_across_its_cut_keeps_a_true_enclosure_and_blocks_the_certificate() {
    // On the face x1 = −1 of [−1, 1] × [−0.1, 0.1], f1 = atan2(x2, x1) − 3 takes −6.09 at
    // (−1, −0.05): the mean-value form must not be used across the cut.
    let scope = Scope {
        states: vec!["x1".into(), "x2".into()],
        params: vec![],
        uncertain: vec![],
    };
    let mut g = Graph::new();
    let e = g.parse("atan2(x2, x1) - 3", &scope).unwrap();
    let enc = Enclosure::new(&mut g, &[e], 2);
    let mut out = Enclosed::default();
    enc.enclose(&[Interval::point(-1.0), Interval::new(-0.1, 0.1)], &mut out);
    let v = (-0.05f64).atan2(-1.0) - 3.0;
    assert!(out.values[0].contains(v), "{:?} misses {v}", out.values[0]);
    assert_eq!(out.decorations[0], Decoration::Defined);
    let sys = system(
        r#"
states = ["x1", "x2"]
f = ["-x1 + 0.2*atan2(x2, x1)", "-x2"]
g = [["0"], ["1"]]
switching = "x2 - 100"
[measure]
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_ne!(certify(&sys, &quick()).unwrap().verdict, Verdict::Certified);
    assert!(!sys.discontinuities().is_empty());
}

#[test]
fn undefined_values_are_never_laundered() {
    let scope = Scope {
        states: vec!["x1".into()],
        params: vec![],
        uncertain: vec![],
    };
    let bx = [Interval::new(-2.0, -1.0)];
    for src in [
        "x1^2.5",
        "abs(x1^2.5)",
        "sin(ln(x1))",
        "exp(sqrt(x1))",
        "tanh(1/(x1 + 1.5))",
        "sat(x1^0.5)",
    ] {
        let mut g = Graph::new();
        let e = g.parse(src, &scope).unwrap();
        let p = IntervalProgram::new(&g, &[e]);
        let (mut out, mut deco) = ([Interval::ENTIRE], [Decoration::Continuous]);
        p.eval_decorated(&bx, &mut Registers::default(), &mut out, &mut deco);
        assert_eq!(deco[0], Decoration::Undefined, "{src}");
        assert_eq!(out[0], Interval::ENTIRE, "{src}");
    }
    // x1^2.5 is NaN on all of C_d: nothing to certify.
    let sys = system(
        r#"
states = ["x1", "x2"]
f = ["-x1 + 0.1*x1^2.5", "-x2"]
g = [["0"], ["1"]]
switching = "x2 - 100"
[measure]
c_bar = 0.5
[region]
x1 = [-2.0, -1.0]
x2 = [-1.0, 1.0]
"#,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_ne!(cert.verdict, Verdict::Certified);
    assert!(
        cert.obstacles
            .iter()
            .any(|(o, _)| *o == Obstacle::Undefined)
    );
}

#[test]
fn mu2_in_three_states_is_never_refuted_from_an_upper_bound() {
    // f = S x with S = −I + 0.6·K, K = [[0,1,−1],[1,0,1],[−1,1,0]]: μ2 = −0.4 everywhere (a
    // double top eigenvalue of S), so at c̄ = 0.3 condition 2 holds on all of C_d.
    let sys = system(
        r#"
states = ["x1", "x2", "x3"]
f = ["-x1 + 0.6*x2 - 0.6*x3", "0.6*x1 - x2 + 0.6*x3", "-0.6*x1 + 0.6*x2 - x3"]
g = [["0"], ["0"], ["1"]]
switching = "x3 - 100"
[measure]
norm = "2"
c_bar = 0.3
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
x3 = [-1.0, 1.0]
"#,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    let s = [-1.0, 0.6, -0.6, 0.6, -1.0, 0.6, -0.6, 0.6, -1.0];
    let mu = contraction_lab::core::model::measure::mu2(&s, 3);
    assert!((mu + 0.4).abs() < 1e-14, "{mu}");
    // Just above the true rate: a proved counterexample, never a certificate.
    let mut sc = sys.scenario.clone();
    sc.measure.c_bar = 0.41;
    let cert = certify(&System::new(&sc).unwrap(), &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Counterexample, "{cert:#?}");
}

#[test]
fn a_singular_switching_function_is_not_a_regular_sigma() {
    // H = (x2 − 2)³ has Example 1's Σ but ∇H = 0 on it: condition 3 would hold vacuously,
    // and with u⁺ = −10·x2 + 22 a pair violates the bound.
    let mut sc = shipped("example1");
    sc.switching = "(x2 - 2)^3".into();
    sc.u_plus = Some(vec!["-10*x2 + 22".into()]);
    let sys = System::new(&sc).unwrap();
    let cert = certify(&sys, &quick()).unwrap();
    assert_ne!(cert.verdict, Verdict::Certified, "{cert:#?}");
    let report = check_conditions(&sys, 101);
    assert!(!report.holds);
    assert!(report.singular_sigma_points > 0);
}

#[test]
fn condition_three_has_no_slack() {
    // 1-D: a jump η ≤ δ on Σ used to be certified; the bound then fails near grazing.
    let sys = system(
        r#"
states = ["x1"]
f = ["-x1"]
g = [["1"]]
u_plus = ["-1e-7"]
switching = "x1"
[measure]
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
"#,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_ne!(cert.verdict, Verdict::Certified, "{cert:#?}");
    if let Some(cx) = &cert.counterexample {
        assert_eq!(cx.condition, 3);
        assert!(cx.x[0].abs() < 1e-12);
    }
}

#[test]
fn condition_three_in_the_two_norm_is_exact_at_a_double_zero_eigenvalue() {
    // g = e3, H = x3, u⁺ − u⁻ = −2: g(u⁺ − u⁻)∇Hᵀ = −2 e3 e3ᵀ, whose symmetric part has the
    // top eigenvalue 0 twice: μ2 = 0 exactly, condition 3 holds.
    let sys = system(
        r#"
states = ["x1", "x2", "x3"]
f = ["-x1", "-x2 + 0.1*x1", "-x3"]
g = [["0"], ["0"], ["1"]]
u_plus = ["-2"]
switching = "x3"
[measure]
norm = "2"
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
x3 = [-1.0, 1.0]
"#,
    );
    let report = check_conditions(&sys, 21);
    assert!(report.conditions[2].holds, "{:?}", report.conditions[2]);
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
}

#[test]
fn the_active_branch_gradient_is_one_sided_at_an_abs_kink() {
    use contraction_lab::core::model::measure::{Norm, NormKind};
    // Column 1 of μ1 is a11 + |a21| and is active; a21 = 0 there but moves with x.
    let norm = Norm::plain(NormKind::One, 2);
    let a = [1.0, 0.0, 0.0, -5.0];
    let da = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut grad = [0.0; 2];
    assert!(norm.mu_gradient(&a, &da, 2, &mut grad).ambiguous);
}

// ---- Regressions from an independent audit of the certifier ----

fn verdict_of(toml: &str) -> Verdict {
    certify(&system(toml), &quick()).unwrap().verdict
}

#[test]
fn boxes_that_fail_everywhere_are_a_counterexample_even_without_a_proved_point() {
    // abs(max(x1, −5) − x1) ≡ 0 on C_d: ẋ1 = x1 is unstable; at every point the kink's
    // argument is exactly 0, so no point proof succeeds — the box proof must count.
    let v = verdict_of(
        r#"
states = ["x1", "x2"]
f = ["x1 + abs(max(x1, -5) - x1)", "-x2"]
g = [["0"], ["0"]]
switching = "x2 + 5"
[measure]
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_eq!(v, Verdict::Counterexample);
}

#[test]
fn a_kink_on_a_fixed_state_takes_clarkes_gradient() {
    // x3 is fixed at 0, where −2·x3 + 1.5·|x3| has Clarke's derivatives [−3.5, −0.5]:
    // μ1 reaches −0.5 > −1 on the slice.
    let v = verdict_of(
        r#"
states = ["x1", "x2", "x3"]
f = ["-x1", "-x2", "-2*x3 + 1.5*abs(x3)"]
g = [["0"], ["0"], ["0"]]
switching = "x1 + 5"
[measure]
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_ne!(v, Verdict::Certified);
}

#[test]
fn folded_constants_keep_their_exact_value() {
    // 1e17 + 9 rounds to 1e17 + 16 in floating point: the true Jacobian is −9, not −16.
    let one_d = |f: &str, c_bar: f64| {
        format!(
            r#"
states = ["x1"]
f = ["{f}"]
g = [["0"]]
switching = "x1 + 5"
[measure]
c_bar = {c_bar}
[region]
x1 = [-1.0, 1.0]
"#
        )
    };
    assert_ne!(
        verdict_of(&one_d("1e17*x1 - (1e17 + 9)*x1", 10.0)),
        Verdict::Certified
    );
    // 1e17 + 7 rounds to 1e17: the true Jacobian −7 ≤ −5 holds, never a counterexample.
    assert_ne!(
        verdict_of(&one_d("1e17*x1 - (1e17 + 7)*x1", 5.0)),
        Verdict::Counterexample
    );
    // x1/10 is not fl(0.1)·x1: at δ = 0 and c̄ = 0.1 the true μ = −0.1 > −fl(0.1).
    let sys = system(&one_d("-x1/10", 0.1));
    let cert = certify(
        &sys,
        &CertifyOptions {
            delta: 0.0,
            ..quick()
        },
    )
    .unwrap();
    assert_ne!(cert.verdict, Verdict::Certified);
}

#[test]
fn condition_three_is_not_proved_from_a_rounded_fold() {
    // g = (3·0.1, −0.30000000000000004): folded, the column sums are exactly 0; in exact
    // arithmetic 3·fl(0.1) > fl(0.30000000000000004)'s magnitude, so μ1 > 0 on Σ.
    let v = verdict_of(
        r#"
states = ["x1", "x2"]
f = ["-x1", "-x2"]
g = [["3*0.1"], ["-0.30000000000000004"]]
u_plus = ["1"]
switching = "x2 - x1"
[measure]
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_ne!(v, Verdict::Certified);
}

#[test]
fn simplification_does_not_hide_undefined_points() {
    // 0·ln(x1) is undefined for x1 ≤ 0.
    let v = verdict_of(
        r#"
states = ["x1"]
f = ["-x1 + 0*ln(x1)"]
g = [["0"]]
switching = "x1 + 5"
[measure]
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
"#,
    );
    assert_ne!(v, Verdict::Certified);
    let tiny = Interval::point(1e-323).sqrt();
    assert!(tiny.contains(1e-323f64.sqrt()) && tiny.lo * tiny.lo <= 1e-323);
}

#[test]
fn a_non_positive_rate_is_not_a_certificate() {
    let sys = system(
        r#"
states = ["x1"]
f = ["x1"]
g = [["0"]]
switching = "x1 + 5"
[measure]
c_bar = -2.0
[region]
x1 = [-1.0, 1.0]
"#,
    );
    assert!(certify(&sys, &quick()).is_err());
}

#[test]
fn huge_arguments_and_exponents_neither_panic_nor_lie() {
    let x = Interval::new(1e20, 1e20 + 1e5);
    assert_eq!(x.sin(), Interval::new(-1.0, 1.0));
    assert_eq!(x.tan(), Interval::ENTIRE);
    assert_eq!(Interval::new(1.0, 2.0).powi(i32::MIN), Interval::ENTIRE);
    let scope = Scope {
        states: vec!["x1".into()],
        params: vec![],
        uncertain: vec![],
    };
    let mut g = Graph::new();
    // (x1^-2)^64^64^64^64 reaches the exponent i32::MIN if folded naively.
    let e = g.parse("((((x1^(-2))^64)^64)^64)^64", &scope).unwrap();
    let _ = g.diff(e, 0);
}

// ---- Forward invariance rests on unique solutions (#27) ----

fn invariance_of(
    text: &str,
) -> (
    contraction_lab::core::verify::invariance::Invariance,
    System,
) {
    let sc = Scenario::from_toml(text).unwrap();
    let sys = System::new(&sc).unwrap();
    let inv = contraction_lab::core::verify::invariance::check_invariance(
        &sys,
        &sc.region_box(),
        12,
        5.0,
    )
    .unwrap();
    (inv, sys)
}

/// ẋ1 = −|x1|^0.6 vanishes on the face x1 = 0 (non-strictly inward) but is not Lipschitz
/// there: the solution from x1 = 0.5 reaches 0 in finite time and may go on below it, as
/// the tool's own simulation does. No "invariant" may be claimed; the reason is stated.
#[test]
fn a_tangent_field_without_lipschitz_bound_is_not_called_invariant() {
    let (inv, sys) = invariance_of(
        r#"
states = ["x1", "x2"]
f = ["-abs(x1)^0.6", "-x2"]
switching = "x2 + 5"
[measure]
c_bar = 0.1
[region]
x1 = [0.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_ne!(inv.verdict, Verdict::Certified, "{inv:?}");
    assert!(
        inv.notes.iter().any(|n| n.contains("not proved Lipschitz")),
        "{:?}",
        inv.notes
    );
    // The truth: a solution from (0.5, 0) leaves the box.
    let opts = contraction_lab::core::sim::SimOptions {
        t_end: 5.0,
        method: contraction_lab::core::sim::Method::OpenLoop,
        ..Default::default()
    };
    let r = contraction_lab::core::sim::simulate(&sys, &[0.5, 0.0], &opts);
    let lowest = r.states.iter().map(|s| s[0]).fold(f64::INFINITY, f64::min);
    assert!(lowest < 0.0, "the simulation stayed in the box: {lowest}");
}

/// A Lipschitz field tangent to a face (ẋ1 = −x1 on x1 ∈ [0, 1]) keeps the box: the
/// non-strict condition is proved there.
#[test]
fn a_tangent_lipschitz_field_keeps_its_box() {
    let (inv, _) = invariance_of(
        r#"
states = ["x1", "x2"]
f = ["-x1", "-x2 + 0.25*abs(x1)"]
switching = "x2 + 5"
[measure]
c_bar = 0.1
[region]
x1 = [0.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_eq!(inv.verdict, Verdict::Certified, "{inv:?}");
}

// ---- The automatic μ2 H for n ≥ 3: H = λmax(S) + c̄ of the symmetric part of ∂f/∂x ----

use contraction_lab::core::model::system::{Field, Loop};

/// μ2 of a row-major n×n matrix A in the system's norm, by nalgebra (the dense reference):
/// the largest λ with (PA + AᵀP)/2 ≼ λP for the norm's P (I plain, diag(w²) for weights,
/// the metric), as λmax of L⁻¹ ((PA + AᵀP)/2) L⁻ᵀ with P = LLᵀ.
fn lambda_max_sym_in(sys: &System, a: &[f64], n: usize) -> f64 {
    let spec = &sys.scenario.measure;
    let p = if let Some(m) = &spec.metric {
        nalgebra::DMatrix::from_fn(n, n, |i, j| m[i][j])
    } else if let Some(w) = &spec.weights {
        nalgebra::DMatrix::from_fn(n, n, |i, j| if i == j { w[i] * w[i] } else { 0.0 })
    } else {
        nalgebra::DMatrix::identity(n, n)
    };
    let a = nalgebra::DMatrix::from_fn(n, n, |i, j| a[i * n + j]);
    let pa = &p * a;
    let s = (&pa + pa.transpose()) * 0.5;
    let l = p.cholesky().unwrap().l();
    let li = l.try_inverse().unwrap();
    let m = &li * s * li.transpose();
    let m = (&m + m.transpose()) * 0.5;
    nalgebra::SymmetricEigen::new(m).eigenvalues.max()
}

/// The automatic H by the dense reference: λmax(sym ∂f/∂x) + c̄.
fn dense_h(sys: &System, x: &[f64]) -> f64 {
    let n = sys.n;
    let mut j = vec![0.0; n * n];
    sys.evaluator().jacobian(Loop::Open, x, &mut j);
    lambda_max_sym_in(sys, &j, n) + sys.c_bar()
}

/// μ2 of a loop's Jacobian by the dense reference.
fn dense_mu(sys: &System, l: Loop, x: &[f64]) -> f64 {
    let n = sys.n;
    let mut j = vec![0.0; n * n];
    sys.evaluator().jacobian(l, x, &mut j);
    lambda_max_sym_in(sys, &j, n)
}

/// μ2(g(u⁺ − u⁻)∇Hᵀ) at x by the dense reference, ∇H by central differences of `dense_h`.
fn dense_condition3(sys: &System, x: &[f64]) -> f64 {
    let n = sys.n;
    let (mut fp, mut fm, mut u) = (vec![0.0; n], vec![0.0; n], vec![0.0; 8]);
    let mut ev = sys.evaluator();
    ev.field(Field::Plus, x, &mut fp, &mut u);
    ev.field(Field::Minus, x, &mut fm, &mut u);
    let grad: Vec<f64> = (0..n)
        .map(|k| {
            let h = 1e-6 * (1.0 + x[k].abs());
            let (mut a, mut b) = (x.to_vec(), x.to_vec());
            a[k] += h;
            b[k] -= h;
            (dense_h(sys, &a) - dense_h(sys, &b)) / (2.0 * h)
        })
        .collect();
    let m: Vec<f64> = (0..n * n)
        .map(|k| (fp[k / n] - fm[k / n]) * grad[k % n])
        .collect();
    lambda_max_sym_in(sys, &m, n)
}

/// Dense sampling of C_d: H's range, the worst μ2(∂F⁺/∂x) where H ≥ 0, the worst
/// μ2(∂F⁻/∂x) where H ≤ 0, and the worst condition-3 measure at Σ points located by
/// bisection along x1 between grid points where H changes sign.
#[derive(Debug)]
struct Dense {
    h: (f64, f64),
    plus: f64,
    minus: f64,
    sigma: f64,
    sigma_points: usize,
}

fn dense(sys: &System, per: usize) -> Dense {
    let n = sys.n;
    let region = sys.scenario.region_box();
    let mut d = Dense {
        h: (f64::INFINITY, f64::NEG_INFINITY),
        plus: f64::NEG_INFINITY,
        minus: f64::NEG_INFINITY,
        sigma: f64::NEG_INFINITY,
        sigma_points: 0,
    };
    let at = |k: usize, i: usize| {
        region[i][0] + (region[i][1] - region[i][0]) * k as f64 / (per - 1) as f64
    };
    for idx in 0..per.pow(n as u32) {
        let mut rest = idx;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let k = rest % per;
                rest /= per;
                at(k, i)
            })
            .collect();
        let h = dense_h(sys, &x);
        d.h = (d.h.0.min(h), d.h.1.max(h));
        if h >= 0.0 {
            d.plus = d.plus.max(dense_mu(sys, Loop::Plus, &x));
        }
        if h <= 0.0 {
            d.minus = d.minus.max(dense_mu(sys, Loop::Minus, &x));
        }
        // Σ between this point and the next along x1.
        if idx % per + 1 < per {
            let mut y = x.clone();
            y[0] = at(idx % per + 1, 0);
            let hy = dense_h(sys, &y);
            if (h > 0.0) != (hy > 0.0) {
                let (mut a, mut b) = (x.clone(), y);
                for _ in 0..60 {
                    let mut m = a.clone();
                    m[0] = 0.5 * (a[0] + b[0]);
                    if (dense_h(sys, &m) > 0.0) == (h > 0.0) {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                d.sigma = d.sigma.max(dense_condition3(sys, &a));
                d.sigma_points += 1;
            }
        }
    }
    d
}

/// The dense reference agrees with the system's own H (the tool's numeric μ2).
fn h_agrees(sys: &System, x: &[f64]) {
    let h = sys.evaluator().h_value(x);
    assert!(
        (h - dense_h(sys, x)).abs() < 1e-9 * (1.0 + h.abs()),
        "{h} at {x:?}"
    );
}

/// Everything a certificate says, checked against dense sampling (`per` points per axis):
/// a certificate has no sampled violation (beyond δ and rounding), a counterexample is
/// confirmed at its point. Returns the verdict.
fn agrees_with_dense(
    sys: &System,
    cert: &contraction_lab::core::verify::certify::Certificate,
    per: usize,
) -> Verdict {
    let tol = 1e-9;
    eprintln!(
        "{} evaluated {} depth {} {:.3}s obstacles {:?} counterexample {:?}",
        cert.verdict.as_str(),
        cert.evaluated,
        cert.max_depth_reached,
        cert.elapsed_secs,
        cert.obstacles,
        cert.counterexample
    );
    match cert.verdict {
        Verdict::Certified => {
            let d = dense(sys, per);
            assert!(d.plus <= -cert.rate + tol, "{d:?}");
            assert!(d.minus <= -cert.rate + tol, "{d:?}");
            assert!(d.sigma <= 1e-5, "{d:?}");
        }
        Verdict::Counterexample => {
            let cx = cert.counterexample.as_ref().unwrap();
            h_agrees(sys, &cx.x);
            let h = dense_h(sys, &cx.x);
            match cx.condition {
                // Proved bounds against floating point: a few ulps of slack.
                1 => {
                    assert!(h > -1e-12, "{h} {cx:?}");
                    assert!(
                        dense_mu(sys, Loop::Plus, &cx.x) > cx.limit - 1e-12,
                        "{cx:?}"
                    );
                }
                2 => {
                    assert!(h < 1e-12, "{h} {cx:?}");
                    assert!(
                        dense_mu(sys, Loop::Minus, &cx.x) > cx.limit - 1e-12,
                        "{cx:?}"
                    );
                }
                _ => {
                    assert!(h.abs() < 1e-7, "{h} {cx:?}");
                    let m3 = dense_condition3(sys, &cx.x);
                    assert!(m3 > 0.99 * cx.mu_lower - 1e-7 && m3 > 0.0, "{m3} {cx:?}");
                }
            }
        }
        Verdict::Undecided => {}
    }
    cert.verdict
}

fn auto_mu2(f: &[&str], g: &str, u_plus: &str, c_bar: f64, region: &str) -> System {
    let states: Vec<String> = (1..=f.len()).map(|i| format!("\"x{i}\"")).collect();
    let f: Vec<String> = f.iter().map(|e| format!("\"{e}\"")).collect();
    system(&format!(
        r#"
states = [{}]
f = [{}]
g = [{g}]
u_plus = ["{u_plus}"]
[measure]
norm = "2"
c_bar = {c_bar}
[region]
{region}
"#,
        states.join(", "),
        f.join(", ")
    ))
}

const CUBE3: &str = "x1 = [-1.0, 1.0]\nx2 = [-1.0, 1.0]\nx3 = [-1.0, 1.0]";
const CUBE4: &str = "x1 = [-1.0, 1.0]\nx2 = [-1.0, 1.0]\nx3 = [-1.0, 1.0]\nx4 = [-1.0, 1.0]";
const E1_3: &str = r#"["1"], ["0"], ["0"]"#;

#[test]
fn automatic_mu2_h_positive_on_all_of_the_box_is_certified_in_three_and_four_states() {
    // ∂f₁/∂x₁ = 1: λmax of the symmetric part is ≥ 1, so H > 0 on all of C_d (S⁻ and Σ
    // empty); u⁺ = −3·x1 makes ∂F⁺/∂x contract at about 1.15 > c̄.
    let sys = auto_mu2(
        &[
            "x1 + 0.2*sin(x2)",
            "-2*x2 + 0.3*x1*x3",
            "-1.5*x3 + 0.2*x2^2",
        ],
        E1_3,
        "-3*x1",
        0.3,
        CUBE3,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert!(
        cert.notes.iter().any(|n| n.contains("λmax(S) + c̄")),
        "{:?}",
        cert.notes
    );
    let d = dense(&sys, 21);
    assert!(d.h.0 > 1.0, "{d:?}");
    assert_eq!(agrees_with_dense(&sys, &cert, 21), Verdict::Certified);
    h_agrees(&sys, &[0.3, -0.7, 0.2]);

    let sys = auto_mu2(
        &[
            "x1 + 0.2*sin(x2) + 0.1*x4",
            "-2*x2 + 0.3*x1*x3",
            "-1.5*x3 + 0.2*x2^2",
            "-2*x4 + 0.2*x3*x1",
        ],
        r#"["1"], ["0"], ["0"], ["0"]"#,
        "-3*x1",
        0.3,
        CUBE4,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    let d = dense(&sys, 11);
    assert!(d.h.0 > 1.0, "{d:?}");
    assert_eq!(agrees_with_dense(&sys, &cert, 11), Verdict::Certified);
}

#[test]
fn automatic_mu2_h_negative_on_all_of_the_box_is_condition_2_by_construction() {
    let sys = auto_mu2(
        &[
            "-2*x1 + 0.2*sin(x2)",
            "-2*x2 + 0.3*x1*x3",
            "-1.5*x3 + 0.2*x2^2",
        ],
        E1_3,
        "5*x1",
        0.3,
        CUBE3,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert!(cert.notes.iter().any(|n| n.contains("by construction")));
    let d = dense(&sys, 21);
    assert!(d.h.1 < 0.0, "{d:?}");
    assert_eq!(agrees_with_dense(&sys, &cert, 21), Verdict::Certified);
    // With u⁻ = x1² through g, ∂F⁻/∂x ≠ ∂f/∂x: condition 2 is proved box by box, and fails
    // where 2·x1 − 2 ≥ −c̄ is impossible on C_d, so it still holds.
    let mut sc = sys.scenario.clone();
    sc.u_minus = Some(vec!["0.25*x1^2".into()]);
    let sys = System::new(&sc).unwrap();
    let cert = certify(&sys, &quick()).unwrap();
    assert!(!cert.notes.iter().any(|n| n.contains("by construction")));
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert_eq!(agrees_with_dense(&sys, &cert, 21), Verdict::Certified);
}

/// Σ = {λmax(S(x1)) = −c̄} crosses C_d at x1 ≈ 0.5: S depends on x1 alone, so ∇H is
/// exactly along e1 = g and condition 3 is the sign of u⁺ on Σ.
fn sigma_crossing(u_plus: &str) -> System {
    auto_mu2(
        &["0.5*x1^2 - x1", "0.2*x1 - 2*x2", "0.2*x2 - 1.5*x3"],
        E1_3,
        u_plus,
        0.5,
        "x1 = [-1.0, 2.0]\nx2 = [-1.0, 1.0]\nx3 = [-1.0, 1.0]",
    )
}

#[test]
fn automatic_mu2_sigma_is_certified_where_the_top_eigenvalue_is_simple() {
    // u⁺ = −3·x1 < 0 on Σ, and ∇H = (z1², 0, 0): μ2(g u⁺ ∇Hᵀ) = (u⁺ z1² + |u⁺| z1²)/2 = 0.
    let sys = sigma_crossing("-3*x1");
    let cert = certify(
        &sys,
        &CertifyOptions {
            time_limit_secs: 10.0,
            ..Default::default()
        },
    )
    .unwrap();
    let d = dense(&sys, 31);
    assert!(d.h.0 < 0.0 && d.h.1 > 0.0 && d.sigma_points > 0, "{d:?}");
    assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
    assert_eq!(agrees_with_dense(&sys, &cert, 31), Verdict::Certified);
    approx::assert_relative_eq!(cert.certified_fraction, 1.0, epsilon = 1e-12);
}

#[test]
fn automatic_mu2_sigma_is_certified_in_weighted_and_metric_norms() {
    // A diagonal W and a metric with x1 decoupled keep ∇H, in the norm's coordinates,
    // exactly along W g: condition 3 is still the sign of u⁺ on Σ.
    let base = sigma_crossing("-3*x1");
    let mut weighted = base.scenario.clone();
    weighted.measure.weights = Some(vec![1.0, 2.0, 0.5]);
    let mut metric = base.scenario.clone();
    metric.measure.metric = Some(vec![
        vec![1.5, 0.0, 0.0],
        vec![0.0, 2.0, 0.5],
        vec![0.0, 0.5, 1.0],
    ]);
    for sc in [weighted, metric] {
        let sys = System::new(&sc).unwrap();
        h_agrees(&sys, &[0.4, 0.3, -0.2]);
        let cert = certify(&sys, &quick()).unwrap();
        let d = dense(&sys, 21);
        assert!(d.h.0 < 0.0 && d.h.1 > 0.0 && d.sigma_points > 0, "{d:?}");
        assert_eq!(cert.verdict, Verdict::Certified, "{cert:#?}");
        assert_eq!(agrees_with_dense(&sys, &cert, 21), Verdict::Certified);
        // And the violating law is refuted on Σ in these norms too.
        let mut bad = sc.clone();
        bad.u_plus = Some(vec!["3 - 3*x1".into()]);
        let sys = System::new(&bad).unwrap();
        let cert = certify(&sys, &quick()).unwrap();
        assert_eq!(cert.verdict, Verdict::Counterexample, "{cert:#?}");
        assert_eq!(agrees_with_dense(&sys, &cert, 11), Verdict::Counterexample);
    }
}

#[test]
fn automatic_mu2_sigma_violation_is_a_proved_counterexample() {
    // u⁺ = 3 − 3·x1 > 0 on Σ (x1 ≈ 0.5): μ2(g u⁺ ∇Hᵀ) = u⁺ z1² > 0.
    let sys = sigma_crossing("3 - 3*x1");
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Counterexample, "{cert:#?}");
    let cx = cert.counterexample.as_ref().unwrap();
    assert_eq!(cx.condition, 3, "{cx:?}");
    assert_eq!(agrees_with_dense(&sys, &cert, 21), Verdict::Counterexample);
    // Mapped exhaustively, nothing across Σ is certified (dense sampling says where Σ is).
    let opts = CertifyOptions {
        stop_at_counterexample: false,
        ..quick()
    };
    let cert = certify(&sys, &opts).unwrap();
    for b in cert
        .boxes
        .iter()
        .filter(|b| b.verdict == Verdict::Certified)
    {
        let lo = dense_h(&sys, &[b.lo[0], 0.0, 0.0]);
        let hi = dense_h(&sys, &[b.hi[0], 0.0, 0.0]);
        assert!((lo > 0.0) == (hi > 0.0), "{b:?}");
    }
}

#[test]
fn automatic_mu2_sigma_with_a_gradient_off_g_is_never_certified() {
    // S depends on x2 too: ∇H is not along g on Σ, so condition 3 asks u⁺ = 0 there.
    let sys = auto_mu2(
        &[
            "0.5*x1^2 - x1 + 0.3*x2^2",
            "0.2*x1 - 2*x2",
            "0.2*x2 - 1.5*x3",
        ],
        E1_3,
        "-3*x1",
        0.5,
        "x1 = [-1.0, 2.0]\nx2 = [-1.0, 1.0]\nx3 = [-1.0, 1.0]",
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_ne!(cert.verdict, Verdict::Certified, "{cert:#?}");
    let d = dense(&sys, 21);
    assert!(d.sigma > 1e-3, "{d:?}");
    agrees_with_dense(&sys, &cert, 21);
}

#[test]
fn automatic_mu2_condition_1_failure_inside_s_plus_is_a_proved_counterexample() {
    // u⁺ = −0.5·x1: ∂F⁺₁/∂x₁ = 0.5, so μ2(∂F⁺/∂x) ≥ 0.5 > −c everywhere in S⁺ = C_d.
    let sys = auto_mu2(
        &[
            "x1 + 0.2*sin(x2)",
            "-2*x2 + 0.3*x1*x3",
            "-1.5*x3 + 0.2*x2^2",
        ],
        E1_3,
        "-0.5*x1",
        0.3,
        CUBE3,
    );
    let cert = certify(&sys, &quick()).unwrap();
    assert_eq!(cert.verdict, Verdict::Counterexample, "{cert:#?}");
    let cx = cert.counterexample.as_ref().unwrap();
    assert_eq!(cx.condition, 1);
    assert!(cx.mu_lower > cx.limit);
    assert!(
        dense_mu(&sys, Loop::Plus, &cx.x) >= cx.mu_lower - 1e-12,
        "{cx:?}"
    );
    assert_eq!(agrees_with_dense(&sys, &cert, 11), Verdict::Counterexample);
}

/// A term of a random 3-state field: zero (S then depends on x1 alone through that entry),
/// smooth couplings, and a kink.
fn coupling() -> impl Strategy<Value = &'static str> {
    prop_oneof![
        3 => Just("0"),
        1 => Just("x2^2"),
        1 => Just("x1*x3"),
        1 => Just("sin(x2)"),
        1 => Just("tanh(x3)"),
        1 => Just("x2*x3"),
        1 => Just("abs(x2)"),
    ]
}

/// A random 3-state μ2 scenario with the automatic H: f1 = q·x1²/2 + a·x1 + ε·term,
/// f2, f3 contracting with couplings, g = e1 or (1, 1, 0), u⁺ = m − k·x1 + ε·term, a
/// random c̄ and box.
fn random_auto_mu2_general() -> impl Strategy<Value = String> {
    let f1 = (-1.0f64..1.0, -2.5f64..1.0, 0.0f64..0.4, coupling());
    let f23 = (
        -0.5f64..0.5,
        1.0f64..3.0,
        0.0f64..0.4,
        coupling(),
        1.0f64..3.0,
        coupling(),
    );
    let u = (-2.0f64..2.0, 0.0f64..5.0, 0.0f64..0.3, coupling());
    let rest = (
        prop_oneof![
            Just(r#"["1"], ["0"], ["0"]"#),
            Just(r#"["1"], ["1"], ["0"]"#)
        ],
        0.2f64..1.0,
        (-1.5f64..0.0, 0.5f64..3.0, 0.2f64..1.5, 0.2f64..1.5),
    );
    (f1, f23, u, rest).prop_map(
        |((q, a, e1, t1), (c, a2, e2, t2, a3, t3), (m, k, e4, t4), (g, c_bar, b))| {
            scenario_text(
                [
                    format!("({q:.3})*x1^2/2 + ({a:.3})*x1 + ({e1:.3})*({t1})"),
                    format!("({c:.3})*x1 - ({a2:.3})*x2 + ({e2:.3})*({t2})"),
                    format!("0.2*x2 - ({a3:.3})*x3 + 0.1*({t3})"),
                ],
                g,
                format!("({m:.3}) - ({k:.3})*x1 + ({e4:.3})*({t4})"),
                c_bar,
                "",
                b,
            )
        },
    )
}

/// Random 3-state μ2 scenarios whose Σ = {λmax(S(x1)) = −c̄} crosses C_d with S a function
/// of x1 alone (linear couplings, nonlinear terms in x1 only) and g = e1, in the plain or a
/// diagonally weighted norm: ∇H is exactly along W g, so condition 3 is the sign of u⁺ on
/// Σ; with probability 1/2 a small nonlinear coupling breaks that.
fn random_auto_mu2_sigma() -> impl Strategy<Value = String> {
    let f1 = (0.5f64..2.0, -2.0f64..0.0, -0.5f64..0.5);
    let f23 = (
        -0.5f64..0.5,
        -0.3f64..0.3,
        1.5f64..3.0,
        -0.3f64..0.3,
        1.5f64..3.0,
        -0.3f64..0.3,
    );
    let breaker = prop_oneof![Just(0.0f64), 0.05f64..0.3];
    let u = (-1.0f64..1.0, 1.0f64..6.0);
    let rest = (
        0.2f64..1.0,
        prop_oneof![
            Just(String::new()),
            (0.5f64..2.0, 0.5f64..2.0)
                .prop_map(|(w2, w3)| format!("weights = [1.0, {w2:.3}, {w3:.3}]\n"))
        ],
        (-1.5f64..-0.5, 2.0f64..3.5, 0.2f64..1.5, 0.2f64..1.5),
    );
    (f1, f23, breaker, coupling(), u, rest).prop_map(
        |((q, a, e1), (c, r, a2, e2, a3, e3), p, t, (m, k), (c_bar, weights, b))| {
            let t = if t == "0" { "x2*x3" } else { t };
            scenario_text(
                [
                    format!("({q:.3})*x1^2/2 + ({a:.3})*x1 + ({e1:.3})*x2 + ({p:.3})*({t})"),
                    format!("({c:.3})*x1 + ({r:.3})*sin(x1) - ({a2:.3})*x2 + ({e2:.3})*x3"),
                    format!("0.2*x2 - ({a3:.3})*x3 + ({e3:.3})*x1"),
                ],
                r#"["1"], ["0"], ["0"]"#,
                format!("({m:.3}) - ({k:.3})*x1"),
                c_bar,
                &weights,
                b,
            )
        },
    )
}

/// The scenario text of a random case; `b` is (x1's lower end, its width, x2's and x3's
/// half-widths).
fn scenario_text(
    f: [String; 3],
    g: &str,
    u_plus: String,
    c_bar: f64,
    weights: &str,
    b: (f64, f64, f64, f64),
) -> String {
    format!(
        r#"
states = ["x1", "x2", "x3"]
f = ["{}", "{}", "{}"]
g = [{g}]
u_plus = ["{u_plus}"]
[measure]
norm = "2"
c_bar = {c_bar:.3}
{weights}[region]
x1 = [{:.3}, {:.3}]
x2 = [{:.3}, {:.3}]
x3 = [{:.3}, {:.3}]
"#,
        f[0],
        f[1],
        f[2],
        b.0,
        b.0 + b.1,
        -b.2,
        b.2,
        -b.3,
        b.3
    )
}

fn random_auto_mu2() -> impl Strategy<Value = String> {
    prop_oneof![random_auto_mu2_general(), random_auto_mu2_sigma()]
}

use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn automatic_mu2_certificates_in_three_states_agree_with_dense_sampling(text in random_auto_mu2()) {
        let sys = system(&text);
        let opts = CertifyOptions { max_depth: 30, time_limit_secs: 1.0, ..Default::default() };
        let cert = certify(&sys, &opts).unwrap();
        let d = dense(&sys, 9);
        if std::env::var_os("SHOW_VERDICTS").is_some() {
            eprintln!(
                "verdict {} H in [{:.3}, {:.3}] sigma points {} obstacles {:?} evaluated {} {:.3}s condition {:?}",
                cert.verdict.as_str(), d.h.0, d.h.1, d.sigma_points, cert.obstacles, cert.evaluated, cert.elapsed_secs,
                cert.counterexample.as_ref().map(|c| c.condition)
            );
        }
        agrees_with_dense(&sys, &cert, 13);
        // A law dense sampling refutes is never certified.
        if d.plus > -cert.rate + 1e-9 || d.minus > -cert.rate + 1e-9 || d.sigma > 1e-5 {
            prop_assert_ne!(cert.verdict, Verdict::Certified, "{:?}", d);
        }
    }
}

#[test]
fn automatic_mu2_with_a_double_top_eigenvalue_on_sigma_is_undecided_for_its_own_reason() {
    // The symmetric part's top block [[x1 − 1, −x2/2], [−x2/2, −x1 − 1]] has eigenvalues
    // −1 ± √(x1² + x2²/4): at c̄ = 1, H = √(x1² + x2²/4) ≥ 0 vanishes on the line
    // x1 = x2 = 0, where the two eigenvalues meet and H is not differentiable (0 is no
    // regular value). No certificate, and the obstacle says why.
    let sys = system(
        r#"
states = ["x1", "x2", "x3"]
f = ["0.5*x1^2 - x1", "-x1*x2 - x2", "-2*x3"]
inputs = ["u1", "u2"]
g = [["1", "0"], ["0", "1"], ["0", "0"]]
u_plus = ["-3*x1", "-3*x2"]
[measure]
norm = "2"
c_bar = 1.0
[region]
x1 = [-0.5, 0.5]
x2 = [-0.5, 0.5]
x3 = [-1.0, 1.0]
"#,
    );
    let opts = CertifyOptions {
        max_depth: 21,
        ..quick()
    };
    let cert = certify(&sys, &opts).unwrap();
    assert_eq!(cert.verdict, Verdict::Undecided, "{cert:#?}");
    assert!(
        cert.obstacles
            .iter()
            .any(|(o, _)| *o == Obstacle::EigenvalueGap),
        "{:?}",
        cert.obstacles
    );
    assert!(
        cert.notes
            .iter()
            .any(|n| n.contains("no gap between the top two")),
        "{:?}",
        cert.notes
    );
    let d = dense(&sys, 21);
    assert!(d.h.0.abs() < 1e-12 && d.h.1 > 0.0, "{d:?}");
    // Everything away from the line is certified.
    assert!(cert.certified_fraction > 0.9, "{}", cert.certified_fraction);
    for b in cert
        .boxes
        .iter()
        .filter(|b| b.verdict == Verdict::Certified)
    {
        let on_line = b.lo[0] <= 0.0 && b.hi[0] >= 0.0 && b.lo[1] <= 0.0 && b.hi[1] >= 0.0;
        assert!(!on_line, "{b:?}");
    }
}

/// F defined only on the line x2 = 0 (sqrt(−x2²)) points out of the face x1 = 0 there, but
/// ẋ2 = 1 leaves the line at once: no solution starts at (0, 0), so it is no counterexample
/// (continuity is judged on a neighbourhood of the point, not on the point alone).
#[test]
fn an_outward_point_needs_the_field_continuous_around_it() {
    let (inv, _) = invariance_of(
        r#"
states = ["x1", "x2"]
f = ["-1 - sqrt(-x2^2)", "1"]
switching = "1"
[measure]
c_bar = 0.1
[region]
x1 = [0.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    assert_ne!(inv.verdict, Verdict::Counterexample, "{inv:?}");
}
