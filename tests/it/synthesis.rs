//! LP synthesis of u⁺: the paper's two designs come out by themselves.

use approx::assert_relative_eq;
use contraction_lab::core::design::synthesis::{
    Basis, Objective, SynthesisError, SynthesisOptions, synthesize,
};
use contraction_lab::core::model::measure::NormKind;
use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::verify::certify::Verdict;

fn opts(basis: &str, objective: Objective) -> SynthesisOptions {
    SynthesisOptions {
        basis: basis.parse::<Basis>().unwrap(),
        objective,
        ..Default::default()
    }
}

#[test]
fn example1_gain_on_x2_is_minus_ten_at_minimal_effort() {
    // Column 2 of μ1(∂F⁺/∂x) is 2·x2 − 6 + 2θ + |θ| ≤ −2 on 2 ≤ x2 ≤ 7, i.e. θ ≤ −10; the
    // smallest |θ| (either effort) is θ = −10.
    for objective in [Objective::MaxAbs, Objective::SumAbs] {
        let s = synthesize(&shipped("example1"), &opts("x2", objective)).unwrap();
        eprintln!(
            "{objective:?}: {:?} rounds {} pts {}",
            s.u_plus, s.rounds, s.constraint_points
        );
        assert_relative_eq!(s.theta[0][0], -10.0, epsilon = 1e-9);
        assert_eq!(s.u_plus, vec!["-10*x2"]);
        assert!(s.check.holds, "{:?}", s.check);
        assert_eq!(s.certificate.as_ref().unwrap().verdict, Verdict::Certified);
    }
}

#[test]
fn example2_sparsest_law_is_the_papers_quadratic() {
    // On the box |x2| ≤ R the condition is (1 + θ) x2 ≤ 2 on 2 ≤ x2 ≤ R for u⁺ = θ x2²:
    // θ* = −1 + 2/R (R = 50: −0.96), → −1 (the paper's u⁺ = −x2²) as R → ∞. With all
    // monomials up to degree 2 and the Σ|θ| effort the LP picks x2² alone.
    let s = synthesize(
        &shipped("example2"),
        &opts("monomials:2", Objective::SumAbs),
    )
    .unwrap();
    eprintln!(
        "{:?} {:?} rounds {} pts {}",
        s.u_plus, s.theta, s.rounds, s.constraint_points
    );
    let basis = &s.basis;
    for (k, t) in s.theta[0].iter().enumerate() {
        if basis[k] == "x2^2" {
            assert_relative_eq!(*t, -1.0 + 2.0 / 50.0, epsilon = 1e-7);
        } else {
            assert!(t.abs() < 1e-9, "{} has {t}", basis[k]);
        }
    }
    assert!(s.check.holds, "{:?}", s.check);
    assert_eq!(s.certificate.as_ref().unwrap().verdict, Verdict::Certified);
}

#[test]
fn example2_peak_effort_law_vanishes_on_sigma() {
    // Minimising max |u⁺| over 2 ≤ x2 ≤ 50: u⁺(2) ≤ 0 (condition 3) and ∂u⁺/∂x2 ≤ 4 − 2·x2
    // (condition 1) force u⁺(50) ≤ −48², attained only by u⁺ = −(x2 − 2)².
    let s = synthesize(
        &shipped("example2"),
        &opts("monomials:2", Objective::MaxAbs),
    )
    .unwrap();
    eprintln!(
        "{:?} {:?} rounds {} pts {}",
        s.u_plus, s.theta, s.rounds, s.constraint_points
    );
    let want = |t: &str| match t {
        "1" => -4.0,
        "x2" => 4.0,
        "x2^2" => -1.0,
        _ => 0.0,
    };
    for (k, t) in s.theta[0].iter().enumerate() {
        assert_relative_eq!(*t, want(&s.basis[k]), epsilon = 1e-6, max_relative = 1e-6);
    }
    assert_relative_eq!(s.effort, 48.0 * 48.0, max_relative = 1e-6);
    assert!(s.check.holds);
}

#[test]
fn two_norm_synthesis_by_second_order_cone_matches_the_closed_form() {
    // f = (−2·x1, x2²), g = (0, 1), μ2, c̄ = 1: H = max(−2, 2·x2) + 1, Σ at x2 = −½.
    // With u⁺ = a + θ·x2, ∂F⁺/∂x = diag(−2, 2·x2 + θ): condition 1 on −½ ≤ x2 ≤ 3 is
    // θ ≤ −7; condition 3 (μ2 of diag(0, 2u⁺) ≤ 0) is u⁺(−½) ≤ 0. The smallest peak
    // |u⁺| puts u⁺(−½) = 0: u⁺ = −7·x2 − 3.5, peak 24.5.
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["-2*x1", "x2^2"]
g = [["0"], ["1"]]
[measure]
norm = "2"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 3.0]
"#,
    )
    .unwrap();
    let s = synthesize(&sc, &opts("1, x2", Objective::MaxAbs)).unwrap();
    eprintln!("{:?} {:?}", s.u_plus, s.theta);
    assert_relative_eq!(s.theta[0][0], -3.5, epsilon = 1e-6);
    assert_relative_eq!(s.theta[0][1], -7.0, epsilon = 1e-6);
    assert_relative_eq!(s.effort, 24.5, max_relative = 1e-6);
    assert!(s.check.holds, "{:?}", s.check);
}

/// The largest θ with λmax(sym(A) + θ e_n e_nᵀ) ≤ −c̄, by bisection on nalgebra's
/// symmetric eigenvalues (λmax is nondecreasing in θ): the reference for the LMI solver.
fn bisected_gain(a: &nalgebra::DMatrix<f64>, c_bar: f64) -> f64 {
    let n = a.nrows();
    let lmax = |theta: f64| {
        let mut s = (a + a.transpose()) * 0.5;
        s[(n - 1, n - 1)] += theta;
        nalgebra::SymmetricEigen::new(s).eigenvalues.max()
    };
    let (mut lo, mut hi) = (-1e4, 1e4);
    assert!(lmax(lo) <= -c_bar && lmax(hi) > -c_bar);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if lmax(mid) <= -c_bar {
            lo = mid
        } else {
            hi = mid
        }
    }
    lo
}

#[test]
fn two_norm_synthesis_for_three_and_four_states_matches_a_bisection() {
    // f = A x with A coupled (μ2(A) > 0), g = e_n, u⁺ = θ·x_n: ∂F⁺/∂x = A + θ e_n e_nᵀ, a
    // 3×3 / 4×4 matrix inequality solved by cutting planes; the smallest |θ| is the largest
    // θ ≤ 0 with λmax = −c̄, which a bisection on eigenvalues finds independently.
    let cases: [(&[&str], &str); 2] = [
        (
            &[
                "-1*x1 + 2*x2 + 0.5*x3",
                "-3*x1 - 2*x2 + 1*x3",
                "0.7*x1 + 1.5*x2 + 1*x3",
            ],
            "x1, x2, x3",
        ),
        (
            &[
                "-2*x1 + 1*x2 + 0*x3 + 0.5*x4",
                "1*x1 - 2*x2 + 2*x3 - 1*x4",
                "0.5*x1 - 2*x2 - 3*x3 + 1*x4",
                "1*x1 + 0.5*x2 - 1*x3 + 2*x4",
            ],
            "x1, x2, x3, x4",
        ),
    ];
    for (f, states) in cases {
        let n = f.len();
        let names: Vec<String> = states.split(", ").map(String::from).collect();
        let mut g = vec![vec!["0".to_string()]; n];
        g[n - 1][0] = "1".into();
        let toml = format!(
            "states = {names:?}\nf = {f:?}\ng = {g:?}\nswitching = \"1\"\n[measure]\nnorm = \"2\"\nc_bar = 0.5\n[region]\n{}",
            names
                .iter()
                .map(|s| format!("{s} = [-1.0, 1.0]\n"))
                .collect::<String>()
        );
        let sc = contraction_lab::core::model::scenario::Scenario::from_toml(&toml).unwrap();
        let sys = contraction_lab::core::model::system::System::new(&sc).unwrap();
        let mut j = vec![0.0; n * n];
        sys.evaluator().jacobian(
            contraction_lab::core::model::system::Loop::Open,
            &vec![0.0; n],
            &mut j,
        );
        let a = nalgebra::DMatrix::from_row_slice(n, n, &j);
        // The cutting planes aim δ = 1e-3·c̄ inside and stop once the limit holds: the gain
        // lies between the bisected gains for c̄ and c̄ + δ.
        let (reference, tightened) = (bisected_gain(&a, 0.5), bisected_gain(&a, 0.5005));
        let last = names[n - 1].clone();
        let mut o = opts(&last, Objective::SumAbs);
        o.certify = None;
        let s = synthesize(&sc, &o).unwrap();
        let theta = s.theta[0][0];
        eprintln!("n = {n}: {theta} in [{tightened}, {reference}]");
        assert!(theta <= reference + 1e-9, "{theta} > {reference}");
        assert!(
            theta >= tightened - 1e-6 * tightened.abs(),
            "{theta} < {tightened}"
        );
        assert!(s.check.holds, "{:?}", s.check);
        // Designed to be certified, the law gets the first margin step (2% of c̄), shrunk
        // to a quarter or a half of it while the certificate still proves the law: it is
        // certified, with less effort than the full step would cost (the cutting planes aim
        // 1e-3 of c̄ + margin inside).
        let s = synthesize(&sc, &opts(&last, Objective::SumAbs)).unwrap();
        let theta = s.theta[0][0];
        assert!(theta <= reference + 1e-9, "{theta} > {reference}");
        assert!(
            theta >= bisected_gain(&a, 0.505 * 1.001) - 1e-6,
            "{theta}: more than half the first margin step"
        );
        assert!(
            theta > bisected_gain(&a, 0.51),
            "{theta}: the full margin's effort"
        );
        assert_eq!(s.certificate.as_ref().unwrap().verdict, Verdict::Certified);
        assert!(s.holds);
    }
}

#[test]
fn the_three_state_scenario_gets_a_certified_two_norm_design() {
    // The shipped 2-norm variant (H = x3 − 0.5 typed, so ∇H ∥ g): its law is what this
    // synthesis returns, and it is certified on the whole 3-D box.
    let sc = shipped("three_state_two_norm");
    let mut o = opts("monomials:1", Objective::MaxAbs);
    o.margin = 0.05;
    let s = synthesize(&sc, &o).unwrap();
    eprintln!(
        "{:?} rounds {} warnings {:?}",
        s.u_plus, s.rounds, s.warnings
    );
    assert!(s.check.holds, "{:?}", s.check);
    assert_eq!(s.certificate.as_ref().unwrap().verdict, Verdict::Certified);
    assert!(s.holds);
    assert_eq!(s.u_plus, sc.u_plus.unwrap());
    // With the automatic H, ∇H is not along g on Σ, so condition 3 asks u⁺ = 0 at every Σ
    // point: no affine law does that on the curved Σ (infeasible), and a quadratic one that
    // holds on the grid cannot be certified (no closed form of λmax for n = 3): never
    // "holds".
    let mut auto = shipped("three_state");
    auto.measure.norm = NormKind::Two;
    let e = synthesize(&auto, &opts("monomials:1", Objective::MaxAbs)).unwrap_err();
    assert!(e.to_string().contains("condition 3"), "{e}");
    match synthesize(&auto, &opts("monomials:2", Objective::MaxAbs)) {
        Ok(s) => {
            assert!(!s.holds, "{:?}", s.warnings);
            assert!(
                s.warnings
                    .iter()
                    .any(|w| w.contains("type H") || w.contains("type an H")),
                "{:?}",
                s.warnings
            );
        }
        // Infeasible, or the cone solver giving up on the ~300 equalities u⁺(x_σ) = 0: no
        // law, never a false one.
        Err(e) => assert!(
            matches!(
                e,
                SynthesisError::Infeasible { .. } | SynthesisError::Solver(_)
            ),
            "{e}"
        ),
    }
}

#[test]
fn refinement_finds_the_binding_point_between_grid_points() {
    // ∂F⁺₂/∂x2 = 1 − (x2 − c)² + θ peaks at x2 = c = 1.2345, on neither grid: the first LP
    // (17 points per axis) gives θ ≤ −2 − 1 + (1.125 − c)²; the check grid and then the
    // certificate's counterexample push it to θ* = −2, which the certificate proves.
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["-4*x1", "x2 - (x2 - 1.2345)^3/3"]
g = [["0"], ["1"]]
switching = "1"
[measure]
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-3.0, 3.0]
"#,
    )
    .unwrap();
    let s = synthesize(&sc, &opts("x2", Objective::SumAbs)).unwrap();
    eprintln!("{:?} rounds {}", s.theta, s.rounds);
    assert!(s.rounds >= 2, "refined: {} rounds", s.rounds);
    assert_relative_eq!(s.theta[0][0], -2.0, epsilon = 1e-6);
    assert_eq!(s.certificate.as_ref().unwrap().verdict, Verdict::Certified);
}

#[test]
fn a_branch_the_basis_cannot_move_that_fails_makes_the_lp_infeasible() {
    // ∂F⁺/∂x = [[-1, 3], [0, -3]] whatever θ (u⁺ = θ·1 has no Jacobian): column 2 of μ1 is
    // −3 + |3| = 0 > −c̄, through the constant off-diagonal alone. No u⁺ in this span works.
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["-x1 + 3*x2", "-3*x2"]
g = [["0"], ["1"]]
[measure]
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    )
    .unwrap();
    let e = synthesize(&sc, &opts("1", Objective::SumAbs)).unwrap_err();
    assert!(e.to_string().contains("infeasible"), "{e}");
}

fn scenario(toml: &str) -> contraction_lab::core::model::scenario::Scenario {
    contraction_lab::core::model::scenario::Scenario::from_toml(toml).unwrap()
}

#[test]
fn a_branch_equal_to_the_limit_in_exact_arithmetic_is_not_infeasible() {
    // Row 1 of μ∞(∂F⁺/∂x) is −1 + 0.2·x2 + 0.2·|x1|, no coefficient moves it, and at
    // (±1, 2) it is −0.4 exactly but −0.39999999999999997 in floating point.
    let sc = scenario(
        r#"
states = ["x1", "x2"]
f = ["-x1 + 0.2*x1*x2", "x2^2 - x2"]
g = [["0"], ["1"]]
[measure]
norm = "inf"
c_bar = 0.4
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 2.0]
"#,
    );
    let s = synthesize(&sc, &opts("monomials:2", Objective::MaxAbs)).unwrap();
    assert!(s.check.holds, "{:?}", s.check);
}

#[test]
fn a_law_that_fails_between_grid_points_is_refuted_and_refined() {
    // μ∞ with two inputs: the first LP's law fails off its grids (the true worst μ∞ was
    // −0.49995 > −0.5); the certificate's local search refutes it and the LP is re-solved.
    let sc = scenario(
        r#"
states = ["x1", "x2"]
inputs = ["u1", "u2"]
f = ["0.5*x1 + x2*cos(x1)", "x1 + 0.2*x2^2"]
g = [["1", "0"], ["0", "1"]]
[measure]
norm = "inf"
c_bar = 0.5
[region]
x1 = [-1.5, 1.5]
x2 = [-1.5, 1.5]
"#,
    );
    let s = synthesize(&sc, &opts("x1, x2, 1", Objective::MaxAbs)).unwrap();
    let cert = s.certificate.as_ref().unwrap();
    // Whatever comes out is reported as holding only when it is certified.
    assert_eq!(s.holds, s.check.holds && cert.verdict == Verdict::Certified);
    assert_eq!(
        cert.verdict,
        Verdict::Certified,
        "{:?} {:?}",
        s.u_plus,
        s.warnings
    );
    assert!(cert.elapsed_secs < 5.0);
}

#[test]
fn an_uncertified_law_is_not_reported_as_holding() {
    // u⁺ = −(x2 − 0.3)² vanishes on Σ = {x2 = 0.3}, where 0.3 is not a double: condition 3
    // (u⁺ ≤ 0 there, with equality) cannot be proved in floating point.
    let mut sc = scenario(
        r#"
states = ["x1", "x2"]
f = ["-x1 + 0.2*x1*x2", "x2^2 - x2"]
g = [["0"], ["1"]]
[measure]
norm = "inf"
c_bar = 0.4
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 2.0]
"#,
    );
    sc.u_plus = Some(vec!["0.6*x2 - x2^2 - 0.09".into()]);
    let sys = contraction_lab::core::model::system::System::new(&sc).unwrap();
    let cert = contraction_lab::core::verify::certify::certify(
        &sys,
        &contraction_lab::core::verify::certify::CertifyOptions::default(),
    )
    .unwrap();
    assert_ne!(cert.verdict, Verdict::Certified);
}

#[test]
fn a_capped_check_grid_is_a_visible_warning() {
    let mut o = opts("x2", Objective::MaxAbs);
    o.verify_grid = 4001;
    o.certify = None;
    let s = synthesize(&shipped("example1"), &o).unwrap();
    assert!(
        s.warnings.iter().any(|w| w.contains("capped")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn the_margin_is_designed_for() {
    // Example 1 with basis {x2}: θ ≤ −10 − margin (column 2 of μ1 is 2·x2 − 6 + θ at x2 = 7).
    let mut o = opts("x2", Objective::MaxAbs);
    o.margin = 0.5;
    let s = synthesize(&shipped("example1"), &o).unwrap();
    assert_relative_eq!(s.theta[0][0], -10.5, epsilon = 1e-6);
    o.margin = -1.0;
    assert!(synthesize(&shipped("example1"), &o).is_err());
}

#[test]
fn the_reactor_scenarios_for_three_and_four_states_ship_the_assistants_certified_laws() {
    // n = 3: the law shipped is what the default synthesis (monomials:2, peak effort, the
    // certificate asked for) returns, certified on the whole box.
    let sc = shipped("cstr_consecutive");
    let s = synthesize(&sc, &SynthesisOptions::default()).unwrap();
    eprintln!(
        "{:?} rounds {} warnings {:?}",
        s.u_plus, s.rounds, s.warnings
    );
    assert!(s.holds, "{:?}", s.warnings);
    assert_eq!(s.certificate.as_ref().unwrap().verdict, Verdict::Certified);
    assert_eq!(s.u_plus, sc.u_plus.clone().unwrap());
    // n = 4 (15 coefficients): designing it again is a benchmark (`cargo bench`); here the
    // shipped law is certified and its pair stays under K e^{−ct}|x₀ − y₀|.
    for stem in ["cstr_consecutive", "cstr_jacketed"] {
        let sys = contraction_lab::core::model::system::System::new(&shipped(stem)).unwrap();
        let cert = contraction_lab::core::verify::certify::certify(
            &sys,
            &contraction_lab::core::verify::certify::CertifyOptions::default(),
        )
        .unwrap();
        assert_eq!(cert.verdict, Verdict::Certified, "{stem}: {:?}", cert.notes);
    }
}

#[test]
fn a_three_state_metric_search_gives_a_metric_the_certificate_proves_at_a_higher_rate() {
    use contraction_lab::core::design::metric::search_metric;
    use contraction_lab::core::model::system::System;
    use contraction_lab::core::verify::certify::{CertifyOptions, certify};
    // The reactor's law in the identity metric contracts at about 0.51 (c̄ = 0.5); a metric
    // found on a 5³ sampling does better, and the certificate proves it on all of C_d.
    let mut sc = shipped("cstr_consecutive");
    let r = search_metric(&sc, 5).unwrap();
    assert!(r.check.holds, "{r:?}");
    assert!(r.rate > 0.6, "{r:?}");
    // Σ's equalities: P g is along ∇H = e3, exactly (the certificate needs the zeros).
    assert_eq!(
        (r.p[0][2], r.p[1][2], r.p[2][0], r.p[2][1]),
        (0.0, 0.0, 0.0, 0.0)
    );
    sc.measure.norm = NormKind::Two;
    sc.measure.metric = Some(r.p.clone());
    sc.measure.c_bar = 0.6;
    let cert = certify(&System::new(&sc).unwrap(), &CertifyOptions::default()).unwrap();
    assert_eq!(cert.verdict, Verdict::Certified, "{:?}", cert.notes);
    // The identity metric does not reach 0.6.
    sc.measure.metric = None;
    let plain = certify(&System::new(&sc).unwrap(), &CertifyOptions::default()).unwrap();
    assert_ne!(plain.verdict, Verdict::Certified);
    // A law designed from u⁺ = 0 in that metric (at the shipped c̄ = 0.5) is certified and
    // needs less peak effort than the shipped law designed in the identity metric.
    let shipped_effort = {
        let s = synthesize(&shipped("cstr_consecutive"), &SynthesisOptions::default()).unwrap();
        s.effort
    };
    sc.measure.metric = Some(r.p.clone());
    sc.measure.c_bar = 0.5;
    sc.u_plus = Some(vec!["0".into()]);
    let s = synthesize(&sc, &SynthesisOptions::default()).unwrap();
    assert!(s.holds, "{:?}", s.warnings);
    assert_eq!(
        s.certificate.as_ref().map(|c| c.verdict),
        Some(Verdict::Certified)
    );
    assert!(
        s.effort < 0.95 * shipped_effort,
        "{} vs {shipped_effort}",
        s.effort
    );
}

// ---- "No law" only within stated limits, and the effort a true peak (#27) ----

/// μ2 with n = 3 and a state u⁺ cannot reach (ẋ1 = −0.5·x1, c̄ = 0.5): condition 1 can be
/// met at −c̄ exactly, never beyond, so the tool's hidden design margin is infeasible while
/// a law exists and the certificate (at c̄ − δ) proves it. It must be returned, and the
/// warning must say the margin was dropped.
#[test]
fn a_design_margin_that_cannot_be_met_is_dropped_not_reported_as_no_law() {
    let sc = scenario(
        r#"
states = ["x1", "x2", "x3"]
f = ["-0.5*x1", "-x2 + x3", "x2 + 0.5*x3"]
g = [["0"], ["0"], ["1"]]
switching = "1"
[measure]
norm = "2"
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
x3 = [-1.0, 1.0]
"#,
    );
    let s = synthesize(&sc, &opts("x2, x3", Objective::SumAbs)).expect("a law exists");
    assert!(
        s.warnings.iter().any(|w| w.contains("infeasible")),
        "{:?}",
        s.warnings
    );
    assert_eq!(
        s.certificate.as_ref().map(|c| c.verdict),
        Some(Verdict::Certified),
        "{:?}",
        s.warnings
    );
    assert!(s.holds);
}

/// A law needs |θ| = 4e6 + 1 > 1e6 (ẋ2 = 4e6·x2, μ∞, c̄ = 1): the coefficients' bound is
/// the tool's, not the problem's, so the law is found and certified.
#[test]
fn the_coefficient_bound_does_not_decide_feasibility() {
    let sc = scenario(
        r#"
states = ["x1", "x2"]
f = ["-2*x1", "4e6*x2"]
g = [["0"], ["1"]]
switching = "1"
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    );
    let s = synthesize(&sc, &opts("x2", Objective::MaxAbs)).expect("a law exists");
    assert!(s.theta[0][0] <= -4e6 - 1.0 + 1e-3, "{:?}", s.theta);
    assert!(
        s.warnings.iter().any(|w| w.contains("widened")),
        "{:?}",
        s.warnings
    );
    assert!(s.holds, "{:?}", s.warnings);
    // Where no law exists, the error names the limits it was found under.
    let mut hopeless = sc.clone();
    hopeless.f[0] = "0.5*x1".into();
    match synthesize(&hopeless, &opts("x2", Objective::MaxAbs)) {
        Err(e @ SynthesisError::Infeasible { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("|θ_k| ≤ 1000000000000") && text.contains("no margin"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// The effort of a max-abs law is a proved upper bound of its peak |u⁺| over S̄⁺ ∩ C_d:
/// never below a dense sample of it (on the shipped 2-state scenarios, where the LP's
/// points are a coarse grid) and within 1e-3 of the sampled peak.
#[test]
fn the_effort_is_the_laws_true_peak_over_the_closed_s_plus() {
    use contraction_lab::core::model::system::{Field, System};
    let mut tried = 0;
    for (stem, _) in contraction_lab::core::model::shipped::SHIPPED {
        let sc = shipped(stem);
        if sc.n() != 2 {
            continue;
        }
        let Ok(s) = synthesize(&sc, &opts("monomials:2", Objective::MaxAbs)) else {
            continue;
        };
        tried += 1;
        let law = contraction_lab::core::design::synthesis::with_u_plus(&sc, &s.u_plus);
        let sys = System::new(&law).unwrap();
        let mut ev = sys.evaluator();
        let region = sc.region_box();
        let mut u = vec![0.0; sys.m];
        let mut sampled = 0.0f64;
        let k = 400;
        for i in 0..=k {
            for j in 0..=k {
                let x = [
                    region[0][0] + (region[0][1] - region[0][0]) * i as f64 / k as f64,
                    region[1][0] + (region[1][1] - region[1][0]) * j as f64 / k as f64,
                ];
                if ev.h_value(&x) >= 0.0 {
                    ev.input(Field::Plus, &x, &mut u);
                    sampled = sampled.max(u.iter().fold(0.0f64, |a, v| a.max(v.abs())));
                }
            }
        }
        let peak = s.peak.clone().expect("max-abs has a peak");
        assert_eq!(s.effort, peak.upper);
        assert!(
            s.effort >= sampled,
            "{stem}: effort {} below the sampled peak {sampled}",
            s.effort
        );
        assert!(
            peak.lower <= peak.upper && peak.lower >= 0.99 * sampled,
            "{stem}: {peak:?}"
        );
        assert!(
            s.effort <= sampled * (1.0 + 1e-3) + 1e-9,
            "{stem}: effort {} needlessly above the sampled peak {sampled}",
            s.effort
        );
    }
    assert!(tried >= 3, "{tried} shipped 2-state scenarios designed");
}

/// A small S⁺ (a disc of radius 0.002) that the design grid misses: u⁺ = 0 is proposed, but
/// "holds" needs the certificate, which finds condition 1 failing inside the disc.
#[test]
fn a_law_is_not_reported_as_holding_when_the_design_grid_misses_s_plus() {
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
inputs = ["u1", "u2"]
f = ["x1", "x2"]
g = [["1", "0"], ["0", "1"]]
u_plus = ["0", "0"]
u_minus = ["-2*x1", "-2*x2"]
switching = "4e-6 - (x1 - 0.0123)^2 - (x2 - 0.0456)^2"
[measure]
norm = "1"
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    )
    .unwrap();
    let s = synthesize(&sc, &SynthesisOptions::default()).unwrap();
    assert!(!s.holds, "{:?}", s.warnings);
    assert_eq!(
        s.certificate.as_ref().map(|c| c.verdict),
        Some(Verdict::Counterexample)
    );
}

/// A 3-state μ2 law with the automatic H (no closed form of λmax): H > 0 on all of C_d, so
/// S⁻ and Σ are empty and eigenvalue bounds prove the law; synthesize must say it holds
/// (before, the certificate refused every such system and the law was "not holding").
#[test]
fn a_three_state_law_with_the_automatic_two_norm_h_is_certified() {
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2", "x3"]
f = ["x1 + 0.2*sin(x2)", "-2*x2 + 0.3*x1*x3", "-1.5*x3 + 0.2*x2^2"]
g = [["1"], ["0"], ["0"]]
[measure]
norm = "2"
c_bar = 0.3
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
x3 = [-1.0, 1.0]
"#,
    )
    .unwrap();
    let s = synthesize(&sc, &opts("x1", Objective::MaxAbs)).unwrap();
    assert_eq!(
        s.certificate.as_ref().map(|c| c.verdict),
        Some(Verdict::Certified),
        "{:?}",
        s.warnings
    );
    assert!(s.holds, "{:?}", s.warnings);
    // The effort is over all of C_d here (H has no expressions to enclose), and says so.
    let peak = s.peak.as_ref().unwrap();
    assert_eq!(
        peak.over,
        contraction_lab::core::design::effort::EffortSet::WholeBox
    );
    assert!(
        peak.upper >= s.theta[0][0].abs() * (1.0 - 1e-12),
        "{peak:?}"
    );
}

#[test]
fn a_robust_design_is_the_least_effort_law_for_every_parameter_value() {
    // g = (1, b) with b ∈ [1.5, 2.5]: column 2 of μ1(∂F⁺/∂x) is 2·x2 − 6 + bθ + |θ| ≤ −2 on
    // 2 ≤ x2 ≤ 7 for every b, i.e. θ ≤ −10/(b − 1) at b = 1.5: θ = −20 (nominal b = 2: −10).
    // The LP's rows are taken at P's corners and centre, a relaxation of "every b", so its
    // optimum is at most the least effort over P; the certificate proves the law for every b,
    // so it is at least that: the two meet (here the closed form, to 1e-9).
    use contraction_lab::core::model::param::Param;
    let mut sc = shipped("example1");
    sc.g = Some(vec![vec!["1".into()], vec!["b".into()]]);
    sc.params
        .insert("b".into(), Param::uncertain(2.0, [1.5, 2.5]));
    let s = synthesize(&sc, &opts("x2", Objective::MaxAbs)).unwrap();
    assert_relative_eq!(s.theta[0][0], -20.0, epsilon = 1e-9);
    let cert = s.certificate.as_ref().unwrap();
    assert_eq!(cert.verdict, Verdict::Certified);
    assert_eq!(cert.parameter_ranges, vec![("b".to_string(), [1.5, 2.5])]);
}
