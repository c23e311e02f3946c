//! Robustness margins against truth: disturbed pairs stay in the contraction tube for every
//! signal, bound and seed tried; the tube's gain is a true upper bound of |g_w| on C_d; the
//! rate under a mis-measured H is never more than its closed form.

use contraction_lab::core::model::reference::shipped;
use contraction_lab::core::model::scenario::DisturbanceSpec;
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
