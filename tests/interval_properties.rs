//! Property tests of the certified layer: interval enclosures contain every sampled value
//! (operations and whole expressions), the symbolic measures agree with the numeric ones, and
//! a certificate never contradicts a dense grid.

use contraction_lab::core::certify::{CertifyOptions, Verdict, certify};
use contraction_lab::core::expr::{Graph, Scope};
use contraction_lab::core::interval::{Interval, IntervalProgram, Registers};
use contraction_lab::core::scenario::Scenario;
use contraction_lab::core::system::{Loop, System};
use proptest::prelude::*;

fn interval() -> impl Strategy<Value = Interval> {
    (-50.0f64..50.0, 0.0f64..20.0).prop_map(|(a, w)| Interval::new(a, a + w))
}

fn inside(i: Interval, t: f64) -> f64 {
    (i.lo + t * (i.hi - i.lo)).clamp(i.lo, i.hi)
}

/// Random expressions in x1, x2 from the language's operators and functions.
fn expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("x1".to_string()),
        Just("x2".to_string()),
        (-5.0f64..5.0).prop_map(|c| format!("({c:.3})")),
    ];
    leaf.prop_recursive(4, 24, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} / {b})")),
            (inner.clone(), 0i32..5).prop_map(|(a, k)| format!("({a})^{k}")),
            inner.clone().prop_map(|a| format!("sin({a})")),
            inner.clone().prop_map(|a| format!("cos({a})")),
            inner.clone().prop_map(|a| format!("exp(({a})/10)")),
            inner.clone().prop_map(|a| format!("abs({a})")),
            inner.clone().prop_map(|a| format!("tanh({a})")),
            inner.clone().prop_map(|a| format!("atan({a})")),
            inner.clone().prop_map(|a| format!("sqrt(abs({a}))")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("max({a}, {b})")),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn operations_enclose_their_point_values(a in interval(), b in interval(), s in 0.0f64..1.0, t in 0.0f64..1.0) {
        let (x, y) = (inside(a, s), inside(b, t));
        prop_assert!((a + b).contains(x + y));
        prop_assert!((a - b).contains(x - y));
        prop_assert!((a * b).contains(x * y));
        if !b.contains(0.0) {
            prop_assert!((a / b).contains(x / y));
        }
        prop_assert!(a.sin().contains(x.sin()));
        prop_assert!(a.cos().contains(x.cos()));
        prop_assert!(a.abs().contains(x.abs()));
        prop_assert!(a.powi(3).contains(x.powi(3)));
        prop_assert!(a.powi(4).contains(x.powi(4)));
        prop_assert!(a.max(b).contains(x.max(y)));
        prop_assert!(a.unary(contraction_lab::core::expr::Un::Tanh).contains(x.tanh()));
        prop_assert!(Interval::new(a.lo / 10.0, a.hi / 10.0).exp().contains((x / 10.0).exp()));
    }

    #[test]
    fn expressions_are_enclosed_over_boxes(e in expr(), b1 in interval(), b2 in interval()) {
        let scope = Scope { states: vec!["x1".into(), "x2".into()], params: vec![] };
        let mut g = Graph::new();
        let Ok(id) = g.parse(&e, &scope) else { return Ok(()); };
        let p = IntervalProgram::new(&g, &[id]);
        let mut regs = Registers::default();
        let mut out = [Interval::ENTIRE];
        p.eval(&[b1, b2], &mut regs, &mut out);
        for i in 0..=6 {
            for j in 0..=6 {
                let x = [inside(b1, i as f64 / 6.0), inside(b2, j as f64 / 6.0)];
                let v = g.eval(id, &x);
                if v.is_finite() {
                    prop_assert!(out[0].contains(v), "{e} at {x:?}: {v} not in {:?}", out[0]);
                }
            }
        }
    }

    #[test]
    fn certificates_agree_with_a_dense_grid(a11 in -5.0f64..-0.5, a12 in -3.0f64..3.0, a21 in -3.0f64..3.0,
                                            q in -1.0f64..1.0, k in 0.0f64..6.0) {
        // f = A x + (0, q·x2²), u⁺ = −k·x2 through g = (0, 1), μ1, c̄ = 0.5.
        let text = format!(r#"
states = ["x1", "x2"]
f = ["({a11})*x1 + ({a12})*x2", "({a21})*x1 - x2 + ({q})*x2^2"]
g = [["0"], ["1"]]
u_plus = ["-({k})*x2"]
[measure]
c_bar = 0.5
[region]
x1 = [-2.0, 2.0]
x2 = [-2.0, 2.0]
"#);
        let sys = System::new(&Scenario::from_toml(&text).unwrap()).unwrap();
        let opts = CertifyOptions { max_depth: 24, time_limit_secs: 2.0, ..Default::default() };
        let cert = certify(&sys, &opts).unwrap();
        let mut ev = sys.evaluator();
        if std::env::var_os("SHOW_VERDICTS").is_some() {
            eprintln!("verdict {:?} evaluated {}", cert.verdict, cert.evaluated);
        }
        match cert.verdict {
            Verdict::Certified => {
                // No grid point may violate condition 1 or 2 by more than δ.
                let mut j = [0.0; 4];
                for i in 0..=40 {
                    for l in 0..=40 {
                        let x = [-2.0 + 0.1 * i as f64, -2.0 + 0.1 * l as f64];
                        let h = ev.h_value(&x);
                        let lim = -cert.rate + 1e-9;
                        if h >= 0.0 {
                            ev.jacobian(Loop::Plus, &x, &mut j);
                            prop_assert!(sys.norm.mu(&j, 2) <= lim, "F+ at {x:?}");
                        }
                        if h <= 0.0 {
                            ev.jacobian(Loop::Minus, &x, &mut j);
                            prop_assert!(sys.norm.mu(&j, 2) <= lim, "F- at {x:?}");
                        }
                    }
                }
            }
            Verdict::Counterexample if cert.counterexample.as_ref().is_some_and(|c| c.condition == 3) => {
                // On Σ: μ1(g (u⁺ − u⁻) ∇Hᵀ) exceeds δ in floating point too.
                let cx = cert.counterexample.unwrap();
                prop_assert!(ev.h_value(&cx.x).abs() < 1e-9, "{cx:?}");
                let (mut fp, mut fm, mut u, mut g) = ([0.0; 2], [0.0; 2], [0.0; 1], [0.0; 2]);
                ev.field(contraction_lab::core::system::Field::Plus, &cx.x, &mut fp, &mut u);
                ev.field(contraction_lab::core::system::Field::Minus, &cx.x, &mut fm, &mut u);
                ev.grad_h(&cx.x, &mut g);
                let m: Vec<f64> = (0..4).map(|k| (fp[k / 2] - fm[k / 2]) * g[k % 2]).collect();
                prop_assert!(sys.norm.mu(&m, 2) > cx.limit, "{cx:?}");
            }
            Verdict::Counterexample => {
                let cx = cert.counterexample.unwrap();
                let l = if cx.condition == 1 { Loop::Plus } else { Loop::Minus };
                let mut j = [0.0; 4];
                ev.jacobian(l, &cx.x, &mut j);
                prop_assert!(sys.norm.mu(&j, 2) > cx.limit, "{cx:?}");
                let h = ev.h_value(&cx.x);
                let on_its_side = if cx.condition == 1 { h > 0.0 } else { h < 0.0 };
                prop_assert!(on_its_side, "H = {h} at {:?}", cx.x);
            }
            Verdict::Undecided => {}
        }
    }
}
