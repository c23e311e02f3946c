//! Profiling aid: simulates the Example 1 pair many times (run under callgrind or perf).
use contraction_lab::core::model::shipped::shipped;
use contraction_lab::core::model::system::System;
use contraction_lab::core::sim::{SimOptions, simulate};

fn main() {
    let sys = System::new(&shipped("example1")).unwrap();
    let opts = SimOptions {
        t_end: 3.0,
        dt: 3.0,
        rtol: 1e-9,
        atol: 1e-6,
        ..SimOptions::default()
    };
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let mut steps = 0;
    for _ in 0..reps {
        steps += simulate(&sys, &[1.0, 4.0], &opts).stats.steps
            + simulate(&sys, &[2.0, 5.0], &opts).stats.steps;
    }
    println!("{steps} steps");
}
