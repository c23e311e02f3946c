//! The paper's numbers, from the library: Example 1 with μ1 and c̄ = 2 has Σ = {x2 = 2},
//! holds on C_d = {x2 ≤ 7} and fails beyond; Example 2 holds on the whole (boxed) plane.

use approx::assert_abs_diff_eq;
use contraction_lab::core::analysis::{self, Slice};
use contraction_lab::core::model::measure::NormKind;
use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::model::system::{Loop, System};

#[test]
fn example1_sigma_is_the_line_x2_equals_2() {
    let sys = System::new(&shipped("example1")).unwrap();
    let slice = Slice::from_system(&sys);
    let h = analysis::h_map(&sys, &slice, 101, 120);
    let lines = analysis::sigma_polylines(&h);
    assert!(!lines.is_empty());
    for line in &lines {
        for p in line {
            assert_abs_diff_eq!(p[1], 2.0, epsilon = 1e-9);
        }
    }
    // It spans the whole x1 range of the window.
    let xs: Vec<f64> = lines.iter().flatten().map(|p| p[0]).collect();
    assert_abs_diff_eq!(
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        -10.0,
        epsilon = 1e-9
    );
    assert_abs_diff_eq!(
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        10.0,
        epsilon = 1e-9
    );
}

#[test]
fn example1_conditions_hold_on_cd_with_rate_2() {
    let sys = System::new(&shipped("example1")).unwrap();
    let r = analysis::check_conditions(&sys, 121);
    assert!(r.holds, "{r:#?}");
    assert_abs_diff_eq!(r.rate.unwrap(), 2.0, epsilon = 1e-9);
    // Condition 1 is tight at the top edge x2 = 7: μ1(∂F⁺/∂x) = 2·7 − 16 = −2.
    let c1 = &r.conditions[0];
    assert_abs_diff_eq!(c1.worst.unwrap(), -2.0, epsilon = 1e-9);
    assert_abs_diff_eq!(c1.at.as_ref().unwrap()[1], 7.0, epsilon = 1e-9);
    assert!(r.sigma_points > 0);
    assert_abs_diff_eq!(r.conditions[2].worst.unwrap(), 0.0, epsilon = 1e-12);
}

#[test]
fn example1_conditions_fail_beyond_x2_equals_7() {
    let mut sc = shipped("example1");
    sc.region.insert("x2".into(), [-10.0, 9.0]);
    let sys = System::new(&sc).unwrap();
    let r = analysis::check_conditions(&sys, 121);
    assert!(!r.holds);
    let c1 = &r.conditions[0];
    assert!(!c1.holds);
    // Worst at the top edge: 2·9 − 16 = 2.
    assert_abs_diff_eq!(c1.worst.unwrap(), 2.0, epsilon = 1e-9);
    assert_abs_diff_eq!(c1.at.as_ref().unwrap()[1], 9.0, epsilon = 1e-9);
}

#[test]
fn example1_with_mu_inf_breaks_condition_3() {
    let sc = shipped("example1");
    let mut sys = System::new(&sc).unwrap();
    sys.norm = sc.norm_of_kind(NormKind::Inf).unwrap();
    let r = analysis::check_conditions(&sys, 81);
    assert!(!r.conditions[2].holds);
}

#[test]
fn example1_weaker_gain_breaks_condition_1_near_x2_7() {
    // u⁺ = −5·x2: μ1(∂F⁺/∂x) = max(−4, 2x2 − 6 − 10 + 5) = 2x2 − 11 > −2 for x2 > 4.5.
    let mut sc = shipped("example1");
    sc.u_plus = Some(vec!["-5*x2".into()]);
    let sys = System::new(&sc).unwrap();
    let r = analysis::check_conditions(&sys, 121);
    let c1 = &r.conditions[0];
    assert!(!c1.holds);
    assert_abs_diff_eq!(c1.worst.unwrap(), 3.0, epsilon = 1e-9);
}

#[test]
fn example2_holds_on_the_whole_plane() {
    let sys = System::new(&shipped("example2")).unwrap();
    let r = analysis::check_conditions(&sys, 201);
    assert!(r.holds, "{r:#?}");
    assert_abs_diff_eq!(r.rate.unwrap(), 2.0, epsilon = 1e-9);
}

#[test]
fn open_loop_contracts_only_below_x2_equals_2() {
    let sys = System::new(&shipped("example1")).unwrap();
    let slice = Slice::from_system(&sys);
    let g = analysis::mu_map(&sys, Loop::Open, &slice, 21, 18);
    for iy in 0..18 {
        let x2 = analysis::lerp(slice.y, iy, 18);
        for ix in 0..21 {
            assert_abs_diff_eq!(
                g.values[iy * 21 + ix],
                f64::max(-4.0, 2.0 * x2 - 6.0),
                epsilon = 1e-12
            );
        }
    }
}

#[test]
fn three_state_scenario_is_checked_over_the_3d_box() {
    let sys = System::new(&shipped("three_state")).unwrap();
    let r = analysis::check_conditions(&sys, 31);
    let total: usize = r.conditions[0].points + r.conditions[1].points - r.sigma_points;
    assert!(total >= 31 * 31 * 31, "{total}");
}

#[test]
fn weighted_norm_shows_contraction_that_the_plain_norm_misses() {
    let sc = shipped("weighted_norm");
    let weighted = System::new(&sc).unwrap();
    let r = analysis::check_conditions(&weighted, 81);
    assert!(r.conditions[1].holds, "{r:#?}");
    let mut plain = sc.clone();
    plain.measure.weights = None;
    let plain = System::new(&plain).unwrap();
    let slice = Slice::from_system(&plain);
    let g = analysis::mu_map(&plain, Loop::Open, &slice, 11, 11);
    assert!(g.values.iter().any(|&v| v > 0.0));
}
