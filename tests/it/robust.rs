//! Robustness margins against truth: disturbed pairs stay in the contraction tube for every
//! signal, bound and seed tried; the tube's gain is a true upper bound of |g_w| on C_d; the
//! rate under a mis-measured H is never more than its closed form.

use contraction_lab::core::model::scenario::DisturbanceSpec;
use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::model::system::System;
use contraction_lab::core::verify::robust::{self, Disturbance};
use contraction_lab::ui::simulate_pair;

#[test]
fn disturbed_pairs_stay_in_the_tube_for_every_signal_bound_and_seed() {
    for (signal, bound, seed) in [
        ("random", 0.2, 0),
        ("random", 1.0, 1),
        ("random", 3.0, 2),
        ("random", 1.5, 11),
        ("plus", 1.0, 0),
        ("minus", 2.0, 0),
    ] {
        let mut sc = shipped("example1");
        sc.disturbance = Some(DisturbanceSpec {
            input: "u".into(),
            bound,
            signal: signal.into(),
            seed,
        });
        let sys = std::sync::Arc::new(System::new(&sc).unwrap());
        for (x0, y0) in [
            ([1.0, 4.0], [2.0, 5.0]),
            ([-5.0, 6.0], [4.0, -3.0]),
            ([8.0, 1.0], [-8.0, 1.5]),
        ] {
            let p = simulate_pair(&sys, [&x0, &y0], 3.0, false);
            let d = p.disturbed.expect("a disturbed pair");
            assert_eq!(
                d.outside_at, None,
                "{signal} w̄ = {bound} seed {seed} from {x0:?}: left the tube"
            );
            assert_eq!(
                d.left_cd_at, None,
                "{signal} from {x0:?}: the check covered the whole run"
            );
            // The tube is not vacuous: the disturbance moved x.
            let moved =
                d.x.states
                    .iter()
                    .zip(&p.x.states)
                    .any(|(a, b)| (a[0] - b[0]).abs() + (a[1] - b[1]).abs() > 1e-3 * bound);
            assert!(moved, "{signal}: the disturbance changed x(t)");
        }
    }
}

#[test]
fn the_gain_bound_is_above_every_sampled_column_norm() {
    // A state-dependent column: g = (sin(x1), x2/3); the bound must cover a dense sample.
    let mut sc = shipped("example1");
    sc.g = Some(vec![vec!["sin(x1)".into()], vec!["x2/3".into()]]);
    for norm in ["1", "2", "inf"] {
        sc.measure.norm = norm.parse().unwrap();
        let sys = System::new(&sc).unwrap();
        let g = robust::gain_bound(&sys, 0);
        let mut sampled = 0.0f64;
        for i in 0..=200 {
            for j in 0..=200 {
                let (x1, x2) = (-10.0 + 0.1 * i as f64, -10.0 + 0.085 * j as f64);
                let v = [x1.sin(), x2 / 3.0];
                let n = match norm {
                    "1" => v[0].abs() + v[1].abs(),
                    "2" => v[0].hypot(v[1]),
                    _ => v[0].abs().max(v[1].abs()),
                };
                sampled = sampled.max(n);
            }
        }
        assert!(
            g >= sampled,
            "{norm}: bound {g} below the sampled {sampled}"
        );
        assert!(
            g <= sampled * 1.2,
            "{norm}: bound {g} needlessly loose against {sampled}"
        );
    }
}

#[test]
fn the_measurement_margin_keeps_a_rate_it_can_prove() {
    let sys = System::new(&shipped("example1")).unwrap();
    let m = robust::measurement_margin(&sys, 1.0, 3000).unwrap();
    // c(η) = 2 − η for Example 1: the largest η keeping rate 1 is 1.
    assert!(m.eta_max <= 1.0 + 1e-9 && m.eta_max >= 0.95, "{m:?}");
    for (eta, rate) in &m.table {
        assert!(*rate <= 2.0 - eta + 1e-12, "{eta}: {rate}");
    }
    assert!(Disturbance::of(&shipped("example1")).unwrap().is_none());
}

/// A drift with a jump, f = (−x1 + sign(x1), −x2): pairs 0.02 apart across x1 = 0 end ~2
/// apart, so no rate may be proved under any measurement error (the margin judges jumps as
/// the certificate does: F± must be continuous where they act).
#[test]
fn no_measurement_margin_is_proved_for_a_drift_that_jumps() {
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["-x1 + sign(x1)", "-x2"]
g = [["0"], ["1"]]
u_plus = ["-x2"]
switching = "x2"
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    )
    .unwrap();
    let sys = System::new(&sc).unwrap();
    for eta in [0.0, 1e-3, 0.1] {
        let r = robust::rate_under_error(&sys, eta, 3000).unwrap();
        assert!(
            r <= 0.0,
            "η = {eta}: a rate {r} was claimed for a jumping drift"
        );
    }
    let m = robust::measurement_margin(&sys, 0.5, 3000).unwrap();
    assert_eq!(m.eta_max, 0.0, "{m:?}");
    assert!(m.table.iter().all(|(_, r)| *r <= 0.0), "{m:?}");
}

/// The tube's radius is w̄ G / c for the rate the certificate proves (c̄ − δ), not c̄: with
/// c̄ = 2e-6 and a true rate of 1.5e-6 the tube at c̄ (radius 0.5) would be left by the
/// disturbed pair (it reaches w̄ G / 1.5e-6 = 0.667); at c̄ − δ = 1e-6 (radius 1) it is not.
#[test]
fn the_tube_uses_the_proved_rate() {
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["-1.5e-6*x1", "-x2"]
g = [["1"], ["0"]]
[measure]
norm = "inf"
c_bar = 2e-6
[region]
x1 = [-2.0, 2.0]
x2 = [-1.0, 1.0]
[disturbance]
input = "u"
bound = 1e-6
signal = "plus"
"#,
    )
    .unwrap();
    let sys = std::sync::Arc::new(System::new(&sc).unwrap());
    let p = simulate_pair(&sys, [&[0.0, 0.0], &[0.0, 0.0]], 3e6, false);
    let d = p.disturbed.expect("a disturbed pair");
    assert_eq!(d.rate, 2e-6 - 1e-6, "the rate the certificate proves");
    let radius = d.bound * d.gain / d.rate;
    assert!((radius - 1.0).abs() < 1e-9, "radius {radius}");
    let reached = d.distance.value.iter().copied().fold(0.0, f64::max);
    assert!(
        reached > 0.6 && reached < 0.667,
        "the pair reached {reached}"
    );
    assert_eq!(d.outside_at, None, "inside the tube of the proved rate");
    assert_eq!(d.left_cd_at, None);
}

/// A certified μ2 design keeps a proved rate under an exact switch (η = 0): condition 3 is
/// judged on the box narrowed to the band and by the certificate's rank-one test, and μ2 for
/// n ≥ 3 by the certificate's λmax enclosure (before, no rate was proved at all). The rate
/// never exceeds what dense sampling of μ on S̄± allows.
#[test]
fn a_certified_two_norm_design_keeps_a_rate_under_an_exact_switch() {
    use contraction_lab::core::model::system::Loop;
    let sys = System::new(&shipped("three_state_two_norm")).unwrap();
    let r = robust::rate_under_error(&sys, 0.0, robust::MARGIN_BOXES).unwrap();
    assert!(r > 0.0, "no rate proved: {r}");
    let region = sys.scenario.region_box();
    let mut ev = sys.evaluator();
    let mut j = vec![0.0; 9];
    let mut worst = f64::NEG_INFINITY;
    let k = 24;
    for a in 0..=k {
        for b in 0..=k {
            for c in 0..=k {
                let x: Vec<f64> = [a, b, c]
                    .iter()
                    .zip(&region)
                    .map(|(&i, [lo, hi])| lo + (hi - lo) * i as f64 / k as f64)
                    .collect();
                let h = ev.h_value(&x);
                for (side, lp) in [(1.0, Loop::Plus), (-1.0, Loop::Minus)] {
                    if h * side >= 0.0 {
                        ev.jacobian(lp, &x, &mut j);
                        worst = worst.max(sys.norm.mu(&j, 3));
                    }
                }
            }
        }
    }
    assert!(
        r <= -worst + 1e-9,
        "proved {r} above the sampled rate {}",
        -worst
    );
}
