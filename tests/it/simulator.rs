//! The Filippov simulator against references that can be re-derived by hand.

use crate::reference::{self, ExactSolution};
use approx::assert_abs_diff_eq;
use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::model::system::System;
use contraction_lab::core::sim::{self, EventKind, Method, SimOptions, TerminationKind};

fn tight(t_end: f64) -> SimOptions {
    SimOptions {
        t_end,
        dt: 0.5,
        rtol: 1e-12,
        atol: 1e-18,
        ..SimOptions::default()
    }
}

fn assert_matches(
    sys: &System,
    exact: &ExactSolution,
    opts: &SimOptions,
    event_tol: f64,
    state_rel: f64,
) {
    let traj = sim::simulate(sys, &exact.x0, opts);
    assert_eq!(
        traj.termination.kind,
        TerminationKind::Completed,
        "{:?}",
        traj.termination
    );
    assert_eq!(traj.events.len(), exact.events.len(), "{:?}", traj.events);
    for (got, want) in traj.events.iter().zip(&exact.events) {
        let kind = serde_json::to_value(got.kind).unwrap();
        assert_eq!(kind.as_str().unwrap(), want.kind);
        assert_abs_diff_eq!(got.t, want.t, epsilon = event_tol);
        for (a, b) in got.state.iter().zip(&want.state) {
            assert_abs_diff_eq!(*a, *b, epsilon = event_tol.max(1e-9));
        }
    }
    let last = traj.states.last().unwrap();
    let want = (exact.state)(exact.t_end);
    assert_abs_diff_eq!(*traj.t.last().unwrap(), exact.t_end, epsilon = 1e-12);
    for (a, b) in last.iter().zip(&want) {
        let err = (a - b).abs() / b.abs().max(1e-300);
        assert!(
            err < state_rel,
            "state {a} vs exact {b}: relative error {err:e}"
        );
    }
}

#[test]
fn example1_crossing_time_and_final_state() {
    let (sc, exact) = reference::example1_crossing([1.0, 4.0], 3.0);
    let sys = System::new(&sc).unwrap();
    assert_abs_diff_eq!(exact.events[0].t, 0.030006098, epsilon = 1e-9);
    assert_matches(&sys, &exact, &tight(3.0), 1e-10, 1e-9);
}

#[test]
fn example1_with_the_dopri5_pair_too() {
    let (sc, exact) = reference::example1_crossing([1.0, 4.0], 3.0);
    let sys = System::new(&sc).unwrap();
    let opts = SimOptions {
        integrator: sim::Integrator::Dopri5,
        ..tight(3.0)
    };
    assert_matches(&sys, &exact, &opts, 1e-10, 1e-9);
}

#[test]
fn example1_other_initial_conditions() {
    for x0 in [[2.0, 5.0], [-3.0, 6.5], [0.5, 2.5]] {
        let (sc, exact) = reference::example1_crossing(x0, 3.0);
        let sys = System::new(&sc).unwrap();
        assert_matches(&sys, &exact, &tight(3.0), 1e-10, 1e-9);
    }
}

#[test]
fn example2_crossing_time_and_final_state() {
    let (sc, exact) = reference::example2_crossing([1.0, 8.0], 3.0);
    let sys = System::new(&sc).unwrap();
    let tc = (4.0f64 / (1.0 + 6.0 / 8.0)).ln() / 6.0;
    assert_abs_diff_eq!(exact.events[0].t, tc, epsilon = 1e-14);
    assert_matches(&sys, &exact, &tight(3.0), 1e-10, 1e-9);
}

#[test]
fn sliding_with_entry_and_tangential_exit() {
    let (sc, exact) = reference::sliding_tangent_exit(0.3, 2.0);
    let sys = System::new(&sc).unwrap();
    assert_matches(&sys, &exact, &tight(2.0), 1e-8, 1e-8);
}

#[test]
fn sliding_on_a_curved_manifold_stays_on_it() {
    let (sc, exact) = reference::sliding_circle(2.0, 1.5, 0.7, 6.0);
    let sys = System::new(&sc).unwrap();
    let opts = SimOptions {
        dt: 0.05,
        ..tight(6.0)
    };
    assert_matches(&sys, &exact, &opts, 1e-8, 1e-8);
    let traj = sim::simulate(&sys, &exact.x0, &opts);
    let te = exact.events[0].t;
    for (t, s) in traj.t.iter().zip(&traj.states) {
        if *t > te {
            assert_abs_diff_eq!(s[0].hypot(s[1]), 1.0, epsilon = 1e-10);
        }
    }
}

#[test]
fn regularized_solution_converges_to_filippov_as_eps_shrinks() {
    let (sc, exact) = reference::sliding_tangent_exit(0.3, 2.0);
    let sys = System::new(&sc).unwrap();
    let want = (exact.state)(2.0);
    let mut errors = Vec::new();
    for eps in [1e-1, 1e-2, 1e-3] {
        let opts = SimOptions {
            method: Method::Regularized { eps },
            rtol: 1e-10,
            atol: 1e-12,
            ..tight(2.0)
        };
        let t = sim::simulate(&sys, &exact.x0, &opts);
        assert_eq!(
            t.termination.kind,
            TerminationKind::Completed,
            "{:?}",
            t.termination
        );
        let s = t.states.last().unwrap();
        errors.push((s[0] - want[0]).abs() + (s[1] - want[1]).abs());
    }
    assert!(errors[1] < errors[0] && errors[2] < errors[1], "{errors:?}");
    assert!(errors[2] < 5e-3, "{errors:?}");
}

#[test]
fn blowup_is_reported_with_its_time() {
    let sys = System::new(&reference::blowup()).unwrap();
    let t = sim::simulate(
        &sys,
        &[1.0],
        &SimOptions {
            t_end: 2.0,
            ..SimOptions::default()
        },
    );
    assert_eq!(t.termination.kind, TerminationKind::Blowup);
    assert_abs_diff_eq!(t.termination.t, 1.0, epsilon = 1e-6);
}

#[test]
fn repulsive_sliding_is_reported_as_escaping() {
    // H = x2 with F⁺ pushing up and F⁻ pushing down: starting on Σ is not unique.
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["1", "0"]
g = [["0"], ["1"]]
u_plus = ["1"]
u_minus = ["-1"]
switching = "x2"
"#,
    )
    .unwrap();
    let sys = System::new(&sc).unwrap();
    let t = sim::simulate(&sys, &[0.0, 0.0], &SimOptions::default());
    assert_eq!(t.termination.kind, TerminationKind::Escaping);
}

#[test]
fn chattering_ends_with_a_message_not_a_hang() {
    // A relay with a step-dependent crossing pattern: sign switching of x' = -sign(x) + 0.5 sin(1000 t)-like
    // behaviour is emulated by a fast oscillator crossing Σ = {x1 = 0} many times.
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["x2", "-1e8*x1"]
switching = "x1"
"#,
    )
    .unwrap();
    let sys = System::new(&sc).unwrap();
    let t = sim::simulate(
        &sys,
        &[1e-3, 0.0],
        &SimOptions {
            t_end: 10.0,
            ..SimOptions::default()
        },
    );
    assert_ne!(t.termination.kind, TerminationKind::Completed);
    assert!(!t.termination.message.is_empty());
}

#[test]
fn figure2_pair_stays_under_the_bound_and_a_pair_outside_cd_violates_it() {
    let sc = shipped("example1");
    let sys = System::new(&sc).unwrap();
    let opts = SimOptions {
        t_end: 3.0,
        dt: 0.001,
        rtol: 1e-10,
        atol: 1e-12,
        ..SimOptions::default()
    };
    let x = sim::simulate(&sys, &[1.0, 4.0], &opts);
    let y = sim::simulate(&sys, &[2.0, 5.0], &opts);
    let (d, b) = sim::distance_and_bound(&x, &y, &sys.norm, 2.0);
    assert_abs_diff_eq!(d.value[0], 2.0, epsilon = 1e-12);
    assert_eq!(b.violated_at, None);
    // Outside C_d (x2₀ > 7) the switched law no longer contracts at rate 2 near the start.
    let x = sim::simulate(&sys, &[1.0, 9.0], &opts);
    let y = sim::simulate(&sys, &[1.0, 10.0], &opts);
    let (_, b) = sim::distance_and_bound(&x, &y, &sys.norm, 2.0);
    assert!(b.violated_at.is_some());
}

#[test]
fn effort_of_the_switched_law_is_below_the_continuous_one() {
    let sys = System::new(&shipped("example1")).unwrap();
    let opts = SimOptions {
        t_end: 3.0,
        ..SimOptions::default()
    };
    let sw = sim::simulate(&sys, &[1.0, 4.0], &opts);
    let co = sim::simulate(
        &sys,
        &[1.0, 4.0],
        &SimOptions {
            method: Method::Continuous,
            ..opts
        },
    );
    assert!(
        sw.effort > 0.0 && sw.effort < co.effort,
        "{} vs {}",
        sw.effort,
        co.effort
    );
    // Before the crossing u = −10·x2, after it u = 0: ∫ 100 x2² dt over [0, tc] by quadrature.
    let (_, exact) = reference::example1_crossing([1.0, 4.0], 3.0);
    let tc = exact.events[0].t;
    let n = 2000;
    let mut s = 0.0;
    for k in 0..n {
        let t = (k as f64 + 0.5) * tc / n as f64;
        let x2 = (exact.state)(t)[1];
        s += 100.0 * x2 * x2 * tc / n as f64;
    }
    assert_abs_diff_eq!(sw.effort, s, epsilon = 1e-5 * s);
    assert!(sw.events.iter().all(|e| e.kind == EventKind::Crossing));
}

#[test]
fn backward_time_retraces_the_forward_solution_through_its_crossing() {
    // Forward from x₀ past the crossing at t_c, then backward from x(T) for T: the reversed
    // Filippov system crosses Σ at −(T − t_c) and arrives at x₀ (the closed form says where).
    let t_end = 0.3;
    let (sc, exact) = reference::example1_crossing([1.0, 4.0], t_end);
    let sys = System::new(&sc).unwrap();
    let x_t = (exact.state)(t_end);
    let back = sim::simulate(
        &sys,
        &x_t,
        &SimOptions {
            backward: true,
            dt: 0.01,
            ..tight(t_end)
        },
    );
    assert_eq!(
        back.termination.kind,
        TerminationKind::Completed,
        "{:?}",
        back.termination
    );
    assert!(back.t.windows(2).all(|w| w[1] < w[0]), "times run backward");
    assert_abs_diff_eq!(*back.t.last().unwrap(), -t_end, epsilon = 1e-12);
    assert_eq!(back.events.len(), 1, "{:?}", back.events);
    assert_eq!(back.events[0].kind, EventKind::Crossing);
    assert_abs_diff_eq!(
        back.events[0].t,
        -(t_end - exact.events[0].t),
        epsilon = 1e-9
    );
    for (a, b) in back.states.last().unwrap().iter().zip(&exact.x0) {
        assert_abs_diff_eq!(*a, *b, epsilon = 1e-8);
    }
    // Every sample matches the closed form at t_end + t.
    for (t, x) in back.t.iter().zip(&back.states) {
        let want = (exact.state)(t_end + t);
        for (a, b) in x.iter().zip(&want) {
            assert_abs_diff_eq!(*a, *b, epsilon = 1e-8);
        }
    }
}
