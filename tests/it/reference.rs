//! Reference problems with answers that can be re-derived by hand: each returns
//! `(problem, exact_solution)`. The tests' oracles (the simulator's tests; the benchmark
//! includes this file for its error column), kept out of the library's API.

use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::shipped::shipped;

/// An exact event of a reference trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactEvent {
    /// Time (s).
    pub t: f64,
    /// "crossing", "sliding_start" or "sliding_end".
    pub kind: &'static str,
    /// State.
    pub state: Vec<f64>,
}

/// The exact solution of a reference trajectory problem.
pub struct ExactSolution {
    /// Initial state.
    pub x0: Vec<f64>,
    /// Final time.
    pub t_end: f64,
    /// Events in order.
    pub events: Vec<ExactEvent>,
    /// The state at any t in [0, t_end].
    pub state: Box<dyn Fn(f64) -> Vec<f64>>,
}

/// Solution of the Bernoulli equation x' = s·x² − a·x with x(t0) = x0 (s = ±1).
fn bernoulli(s: f64, a: f64, x0: f64, dt: f64) -> f64 {
    // w = 1/x: w' = −s + a w  ⇒  w = s/a + (1/x0 − s/a) e^{a dt}.
    let w = s / a + (1.0 / x0 - s / a) * (a * dt).exp();
    1.0 / w
}

/// ∫_0^T e^{4s} q(s) ds by composite 8-point Gauss–Legendre (q smooth).
fn gauss_integral(q: &dyn Fn(f64) -> f64, t_end: f64, panels: usize) -> f64 {
    const X: [f64; 4] = [
        0.1834346424956498,
        0.525_532_409_916_329,
        0.7966664774136267,
        0.9602898564975363,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.3137066458778873,
        0.2223810344533745,
        0.1012285362903763,
    ];
    let h = t_end / panels as f64;
    let mut s = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for k in 0..4 {
            for sgn in [-1.0, 1.0] {
                let t = mid + sgn * X[k] * h / 2.0;
                s += W[k] * q(t) * h / 2.0;
            }
        }
    }
    s
}

/// Example 1/2 of the paper from x0 with x2₀ > 2: one crossing of Σ = {x2 = 2}.
/// `a_plus` and `s_plus` give x2' = s·x2² − a·x2 in S⁺ (Example 1: s = 1, a = 26;
/// Example 2: s = −1, a = 6); `u_plus` is u⁺ as a function of x2.
fn paper_crossing(
    x0: [f64; 2],
    t_end: f64,
    s_plus: f64,
    a_plus: f64,
    u_plus: fn(f64) -> f64,
) -> ExactSolution {
    let x20 = x0[1];
    // Crossing time: x2(tc) = 2.
    let w2 = 0.5;
    let tc = ((w2 - s_plus / a_plus) / (1.0 / x20 - s_plus / a_plus)).ln() / a_plus;
    let x2_plus = move |t: f64| bernoulli(s_plus, a_plus, x20, t);
    // x1' = −4 x1 + u⁺(x2): x1(t) = e^{−4t}(x1₀ + ∫_0^t e^{4s} u⁺(x2(s)) ds).
    let x1_plus = move |t: f64| {
        let q = |s: f64| (4.0 * s).exp() * u_plus(x2_plus(s));
        (-4.0 * t).exp() * (x0[0] + gauss_integral(&q, t, 200))
    };
    let x1c = x1_plus(tc);
    let state = move |t: f64| -> Vec<f64> {
        if t <= tc {
            vec![x1_plus(t), x2_plus(t)]
        } else {
            vec![
                x1c * (-4.0 * (t - tc)).exp(),
                bernoulli(1.0, 6.0, 2.0, t - tc),
            ]
        }
    };
    ExactSolution {
        x0: x0.to_vec(),
        t_end,
        events: vec![ExactEvent {
            t: tc,
            kind: "crossing",
            state: vec![x1c, 2.0],
        }],
        state: Box::new(state),
    }
}

/// Example 1 from x0 (x2₀ ∈ (2, 26)): crossing at t = ln(12/(26/x2₀ − 1))/26.
pub fn example1_crossing(x0: [f64; 2], t_end: f64) -> (Scenario, ExactSolution) {
    (
        shipped("example1"),
        paper_crossing(x0, t_end, 1.0, 26.0, |x2| -10.0 * x2),
    )
}

/// Example 2 from x0 (x2₀ > 2): crossing at t = ln(4/(1 + 6/x2₀))/6.
pub fn example2_crossing(x0: [f64; 2], t_end: f64) -> (Scenario, ExactSolution) {
    (
        shipped("example2"),
        paper_crossing(x0, t_end, -1.0, 6.0, |x2| -x2 * x2),
    )
}

/// Sliding with entry and exit by tangency. H = x2, F⁺ = (1, x1 − 1), F⁻ = (1, 1).
/// From (0, x20), 0 < x20 < ½: enters Σ at t = 1 − sqrt(1 − 2·x20), slides with x2 = 0,
/// x1 = t until x1 = 1 (σ⁺ = 0), then leaves into S⁺ with x2 = (t − 1)²/2.
pub fn sliding_tangent_exit(x20: f64, t_end: f64) -> (Scenario, ExactSolution) {
    let sc = Scenario::from_toml(
        r#"
name = "sliding with tangential exit"
states = ["x1", "x2"]
f = ["1", "1"]
g = [["0"], ["1"]]
u_plus = ["x1 - 2"]
u_minus = ["0"]
switching = "x2"
[region]
x1 = [-1.0, 3.0]
x2 = [-1.0, 1.0]
"#,
    )
    .expect("reference scenario is valid");
    let te = 1.0 - (1.0 - 2.0 * x20).sqrt();
    let state = move |t: f64| -> Vec<f64> {
        if t <= te {
            vec![t, x20 + t * t / 2.0 - t]
        } else if t <= 1.0 {
            vec![t, 0.0]
        } else {
            vec![t, (t - 1.0).powi(2) / 2.0]
        }
    };
    (
        sc,
        ExactSolution {
            x0: vec![0.0, x20],
            t_end,
            events: vec![
                ExactEvent {
                    t: te,
                    kind: "sliding_start",
                    state: vec![te, 0.0],
                },
                ExactEvent {
                    t: 1.0,
                    kind: "sliding_end",
                    state: vec![1.0, 0.0],
                },
            ],
            state: Box::new(state),
        },
    )
}

/// Sliding on a curved Σ: the unit circle. F± = ω(−x2, x1) ∓ k x; from radius r0 > 1 at
/// angle 0 the radius decays as r0 e^{−kt}, reaches Σ at t = ln(r0)/k, then slides round
/// the circle at angular speed ω (the Filippov combination cancels the radial parts).
pub fn sliding_circle(r0: f64, w: f64, k: f64, t_end: f64) -> (Scenario, ExactSolution) {
    let text = format!(
        r#"
name = "sliding on the unit circle"
states = ["x1", "x2"]
f = ["-w*x2", "w*x1"]
g = [["x1"], ["x2"]]
u_plus = ["-k"]
u_minus = ["k"]
switching = "x1^2 + x2^2 - 1"
[params]
w = {w:?}
k = {k:?}
[region]
x1 = [-2.0, 2.0]
x2 = [-2.0, 2.0]
"#
    );
    let sc = Scenario::from_toml(&text).expect("reference scenario is valid");
    let te = r0.ln() / k;
    let state = move |t: f64| -> Vec<f64> {
        let r = if t <= te { r0 * (-k * t).exp() } else { 1.0 };
        let th = w * t;
        vec![r * th.cos(), r * th.sin()]
    };
    let entry = vec![(w * te).cos(), (w * te).sin()];
    (
        sc,
        ExactSolution {
            x0: vec![r0, 0.0],
            t_end,
            events: vec![ExactEvent {
                t: te,
                kind: "sliding_start",
                state: entry,
            }],
            state: Box::new(state),
        },
    )
}

/// ẋ = x² from x0 = 1 blows up at t = 1.
pub fn blowup() -> Scenario {
    Scenario::from_toml(
        r#"
name = "finite-time blow-up"
states = ["x"]
f = ["x^2"]
[region]
x = [-1.0, 2.0]
"#,
    )
    .expect("reference scenario is valid")
}

#[test]
fn example1_crossing_time_matches_the_issue() {
    let (_, ex) = example1_crossing([1.0, 4.0], 3.0);
    assert!((ex.events[0].t - 0.030006098).abs() < 1e-9);
}
