//! The maps' vector kernels (`expr::vmath`) against libm: every shipped scenario's μ maps
//! (open, plus and minus loops) and those of a system with sin, cos, tanh, exp and ln, the
//! batch evaluator against the point evaluator (libm) with the same μ, point by point.
//!
//! Stated bound (docs/performance.md): each map value within `MAP_TOL · (1 + |μ|)` of
//! the libm map. The kernels are within 2 ulp of libm (tanh 4); what the map does after
//! them is the same arithmetic on both sides, so the bound covers the kernels' error
//! carried through the Jacobian's entries and μ.

use contraction_lab::core::analysis::{Slice, lerp, mu_map};
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::system::{Loop, System};

const MAP_TOL: f64 = 1e-13;

/// The largest `|batch − libm| / (1 + |libm|)` over an nx×ny map of loop `l`.
fn worst_relative(sys: &System, l: Loop, slice: &Slice, nx: usize, ny: usize) -> f64 {
    let g = mu_map(sys, l, slice, nx, ny);
    let prog = sys.jacobian_program(l);
    let mut scratch = prog.scratch();
    let mut jac = vec![0.0; sys.n * sys.n];
    let mut worst: f64 = 0.0;
    for iy in 0..ny {
        for ix in 0..nx {
            let mut x = slice.base.clone();
            x[slice.ax] = lerp(slice.x, ix, nx);
            if slice.ay != slice.ax {
                x[slice.ay] = lerp(slice.y, iy, ny);
            }
            prog.eval_point(&mut scratch, &x, &mut jac);
            let want = sys.norm.mu(&jac, sys.n);
            let got = g.values[iy * nx + ix];
            if want.is_nan() || got.is_nan() {
                assert!(
                    want.is_nan() && got.is_nan(),
                    "at {x:?}: {got} against {want}"
                );
                continue;
            }
            if want.is_infinite() || got.is_infinite() {
                assert_eq!(got, want, "at {x:?}");
                continue;
            }
            worst = worst.max((got - want).abs() / (1.0 + want.abs()));
        }
    }
    worst
}

fn check(name: &str, sys: &System) {
    let slice = Slice::from_system(sys);
    for l in [Loop::Open, Loop::Plus, Loop::Minus] {
        // 131 columns: two full batches of 64 and a remainder of 3.
        let w = worst_relative(sys, l, &slice, 131, 37);
        eprintln!("{name} {l:?}: {w:.2e}");
        assert!(w <= MAP_TOL, "{name} {l:?}: {w:e} > {MAP_TOL:e}");
    }
}

#[test]
fn every_shipped_scenario_s_maps_are_within_the_stated_bound_of_libm() {
    let mut files: Vec<_> = std::fs::read_dir("assets/scenarios")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 10);
    for path in files {
        let sc = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
        check(&path.display().to_string(), &System::new(&sc).unwrap());
    }
}

#[test]
fn a_sin_cos_tanh_exp_ln_system_s_maps_are_within_the_stated_bound_of_libm() {
    for norm in ["1", "2", "inf"] {
        let text = format!(
            r#"
states = ["x1", "x2"]
inputs = ["u"]
f = ["-4*x1 + tanh(3*x2) + exp(0.1*x1)", "x2^2 - 6*x2 + sin(x1)*x2 + cos(x2) + ln(1 + x1^2)"]
g = [["1"], ["sin(x2)"]]
u_plus = ["-10*tanh(x2)"]
u_minus = ["cos(x1)"]
switching = "auto"
[measure]
norm = "{norm}"
c_bar = 2.0
[region]
x1 = [-30.0, 30.0]
x2 = [-10.0, 7.0]
"#
        );
        let sys = System::new(&Scenario::from_toml(&text).unwrap()).unwrap();
        check(&format!("trig system, μ{norm}"), &sys);
    }
}
