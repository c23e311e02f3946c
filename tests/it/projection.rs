//! The worst over the hidden states (n > 2): the sampled projection is the maximum over its
//! hidden slices (the slice maps' own code), and every cell the interval guard proves holds
//! under dense random sampling of the cell × the hidden states' ranges.

use std::sync::Arc;

use contraction_lab::core::analysis::{Slice, h_map, mu_map, project};
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::model::system::{Loop, System};
use contraction_lab::core::verify::guard::Guard;
use contraction_lab::jobs::Resumable;
use contraction_lab::jobs::projection::{GUARD_CELLS, ProjectionJob, Worst};

/// The consecutive-reaction reactor with its cooling law scaled by `k` (k < 1: weaker).
fn reactor(k: f64) -> Scenario {
    let mut sc = shipped("cstr_consecutive");
    let law = sc.u_plus.as_ref().expect("a law")[0].clone();
    sc.u_plus = Some(vec![format!("{k}*({law})")]);
    sc
}

#[test]
fn the_projection_is_the_maximum_over_its_hidden_slices() {
    let sys = System::new(&reactor(0.5)).unwrap();
    let window = Slice::from_system(&sys);
    let (nx, ny) = (24, 20);
    let p = project(&sys, &window, nx, ny, 24 * 20 * 9);
    assert_eq!(p.hidden.axes.len(), 1);
    assert_eq!(p.hidden.per_axis, 9);
    for i in 0..nx * ny {
        let mut open = f64::NEG_INFINITY;
        let (mut plus, mut minus) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for k in 0..p.hidden.len() {
            let mut s = window.clone();
            for (&a, v) in p.hidden.axes.iter().zip(p.hidden.values(k)) {
                s.base[a] = v;
            }
            let at = |g: contraction_lab::core::analysis::Grid| g.values[i];
            let h = at(h_map(&sys, &s, nx, ny));
            open = open.max(at(mu_map(&sys, Loop::Open, &s, nx, ny)));
            if h >= 0.0 {
                plus = plus.max(at(mu_map(&sys, Loop::Plus, &s, nx, ny)));
            }
            if h <= 0.0 {
                minus = minus.max(at(mu_map(&sys, Loop::Minus, &s, nx, ny)));
            }
        }
        assert_eq!(p.open.values[i].to_bits(), open.to_bits(), "point {i}");
        assert_eq!(p.plus.values[i].to_bits(), plus.to_bits(), "point {i}");
        assert_eq!(p.minus.values[i].to_bits(), minus.to_bits(), "point {i}");
    }
}

/// A small deterministic generator (xorshift), so that failures reproduce.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, r: [f64; 2]) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        r[0] + (r[1] - r[0]) * (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn a_weaker_law_breaks_conditions_for_hidden_states_and_proved_cells_hold_under_dense_sampling() {
    for k in [1.0, 0.5] {
        let sys = Arc::new(System::new(&reactor(k)).unwrap());
        let window = Slice::from_system(&sys);
        let mut job = ProjectionJob::new(Arc::clone(&sys), window.clone(), 64, 64);
        while !job.advance(f64::INFINITY) {}
        let w = job.finish();
        assert_eq!(w.proved.len(), GUARD_CELLS * GUARD_CELLS);
        if k == 1.0 {
            // The shipped law is certified on C_d: nothing breaks, most cells are proved.
            assert_eq!(w.breaking(), 0);
            assert!(
                w.proved_cells() > w.proved.len() / 2,
                "{}",
                w.proved_cells()
            );
        } else {
            // Half the cooling: some hidden temperature breaks condition 1 in the plane.
            assert!(w.breaking() > 0, "the weaker law breaks nothing");
        }
        // Every proved cell holds at random points of the cell × the hidden ranges.
        let mut ev = sys.evaluator();
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let limit = -(sys.c_bar() - 1e-6);
        for cy in 0..GUARD_CELLS {
            for cx in 0..GUARD_CELLS {
                if !w.proved[cy * GUARD_CELLS + cx] {
                    continue;
                }
                let region = Worst::cell_box(&sys, &window, cx, cy);
                for _ in 0..40 {
                    let x: Vec<f64> = region.iter().map(|&r| rng.uniform(r)).collect();
                    let h = ev.h_value(&x);
                    if h >= 0.0 {
                        assert!(ev.mu(Loop::Plus, &x) <= limit + 1e-12, "k = {k}: at {x:?}");
                    }
                    if h <= 0.0 {
                        assert!(ev.mu(Loop::Minus, &x) <= limit + 1e-12, "k = {k}: at {x:?}");
                    }
                }
                // And the guard agrees with itself on the cell (deterministic).
                let mut g = Guard::new(&sys, 1e-6).unwrap();
                assert!(g.proves(&region, 64));
            }
        }
        // A cell where a sample breaks a condition is never proved.
        let p = &w.projection;
        let (nx, ny) = (p.open.nx, p.open.ny);
        for iy in 0..ny {
            for ix in 0..nx {
                if p.breaks(iy * nx + ix, sys.c_bar()).contains(&true) {
                    assert!(
                        !w.proved_at(ix, iy),
                        "k = {k}: a breaking point's cell is proved"
                    );
                }
            }
        }
    }
}
