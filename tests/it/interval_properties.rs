//! Property tests of the certified layer: interval enclosures contain every sampled value
//! (operations and whole expressions), the symbolic measures agree with the numeric ones, and
//! a certificate never contradicts a dense grid.

use contraction_lab::core::expr::interval::{Decoration, Interval, IntervalProgram, Registers};
use contraction_lab::core::expr::{Graph, Scope};
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::system::{Field, Loop, System};
use contraction_lab::core::verify::certify::{CertifyOptions, Verdict, certify};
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
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
            // Functions with domains and jumps: the decorations must say so.
            inner.clone().prop_map(|a| format!("sqrt({a})")),
            inner.clone().prop_map(|a| format!("ln({a})")),
            inner.clone().prop_map(|a| format!("({a})^2.5")),
            inner.clone().prop_map(|a| format!("sign({a})")),
            inner.clone().prop_map(|a| format!("sat({a})")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("atan2({a}, {b})")),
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
        let scope = Scope { states: vec!["x1".into(), "x2".into()], params: vec![], uncertain: vec![] };
        let mut g = Graph::new();
        let Ok(id) = g.parse(&e, &scope) else { return Ok(()); };
        let p = IntervalProgram::new(&g, &[id]);
        let mut regs = Registers::default();
        let mut out = [Interval::ENTIRE];
        let mut deco = [Decoration::Undefined];
        p.eval_decorated(&[b1, b2], &mut regs, &mut out, &mut deco);
        for i in 0..=6 {
            for j in 0..=6 {
                let x = [inside(b1, i as f64 / 6.0), inside(b2, j as f64 / 6.0)];
                let v = g.eval(id, &x);
                if v.is_finite() {
                    prop_assert!(out[0].contains(v), "{e} at {x:?}: {v} not in {:?}", out[0]);
                } else if v.is_nan() {
                    // Undefined at a point of the box: the decoration must not claim otherwise.
                    prop_assert_eq!(deco[0], Decoration::Undefined, "{} at {:?}", e, x);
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
                ev.field(contraction_lab::core::model::system::Field::Plus, &cx.x, &mut fp, &mut u);
                ev.field(contraction_lab::core::model::system::Field::Minus, &cx.x, &mut fm, &mut u);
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

/// Smooth and non-smooth pieces of the language, as perturbations of a contracting field.
fn piece() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1.0f64..1.0).prop_map(|c| format!("sin(x1 + ({c:.3}))*x2")),
        Just("x1*x2".to_string()),
        Just("x2^2".to_string()),
        Just("abs(x1 - x2)".to_string()),
        Just("max(x1, x2)".to_string()),
        Just("sat(x1 + x2)".to_string()),
        Just("tanh(x2)".to_string()),
        (-1.0f64..1.0).prop_map(|c| format!("sign(x1 - ({c:.3}))")),
        (-1.0f64..1.0).prop_map(|c| format!("sign(x2 - ({c:.3}))*x1")),
        Just("atan2(x2, x1)".to_string()),
        (-1.5f64..1.5).prop_map(|c| format!("sqrt(x1 + ({c:.3}))")),
        (-1.5f64..1.5).prop_map(|c| format!("(x2 + ({c:.3}))^2.5")),
        (-1.5f64..1.5).prop_map(|c| format!("ln(x1 + ({c:.3}))")),
        (-1.5f64..1.5).prop_map(|c| format!("1/(x2 + ({c:.3}))")),
    ]
}

/// A random scenario: f = −a·x + ε·pieces, g = (0, 1) or (1, 1), u⁺ = −k·x2 + ε·piece,
/// automatic or typed H, any norm, a random box; `a` and the plant's gain `s` on the
/// pieces are parameters, uncertain over random ranges in half the cases.
fn random_scenario() -> impl Strategy<Value = String> {
    let f = (1.0f64..4.0, 0.0f64..0.6, piece(), piece());
    let u = (0.0f64..6.0, 0.0f64..0.6, piece());
    let rest = (
        prop_oneof![Just("1"), Just("2"), Just("inf")],
        0.2f64..1.5,
        prop_oneof![
            Just("auto".to_string()),
            (-1.0f64..1.0).prop_map(|c| format!("x2 - ({c:.3})")),
            (-1.0f64..1.0).prop_map(|c| format!("(x2 - ({c:.3}))^3")),
            (-1.0f64..1.0).prop_map(|c| format!("x1 + x2 - ({c:.3})")),
        ],
        prop_oneof![Just("[\"0\"], [\"1\"]"), Just("[\"1\"], [\"1\"]")],
        (-2.0f64..0.0, 0.5f64..3.0, -2.0f64..0.0, 0.5f64..3.0),
    );
    let ranges = (any::<bool>(), 0.0f64..1.0, 0.0f64..0.5);
    (f, u, rest, ranges).prop_map(|((a, e, p1, p2), (k, e2, p3), (norm, c_bar, h, g, b), (ranged, wa, ws))| {
        let params = if ranged {
            format!(
                "a = {{ value = {a:.3}, range = [{:.3}, {:.3}] }}\ns = {{ value = 1.0, range = [{:.3}, {:.3}] }}",
                a - wa * 0.5, a + wa * 0.5 + 0.001, 1.0 - ws, 1.0 + ws
            )
        } else {
            format!("a = {a:.3}\ns = 1.0")
        };
        format!(
            r#"
states = ["x1", "x2"]
f = ["-a*x1 + s*({e:.3})*({p1})", "-a*x2 + ({e:.3})*({p2})"]
g = [{g}]
u_plus = ["-({k:.3})*x2 + ({e2:.3})*({p3})"]
switching = "{h}"
[params]
{params}
[measure]
norm = "{norm}"
c_bar = {c_bar:.3}
[region]
x1 = [{:.3}, {:.3}]
x2 = [{:.3}, {:.3}]
"#,
            b.0,
            b.0 + b.1,
            b.2,
            b.2 + b.3
        )
    })
}

/// d/dτ⁺ |v + τ u| at τ = 0 for the plain p-norms (the upper semi-inner product / |v|).
fn norm_derivative(norm: &str, v: &[f64], u: &[f64]) -> f64 {
    match norm {
        "1" => v
            .iter()
            .zip(u)
            .map(|(&vi, &ui)| {
                if vi == 0.0 {
                    ui.abs()
                } else {
                    vi.signum() * ui
                }
            })
            .sum(),
        "inf" => {
            let top = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            v.iter()
                .zip(u)
                .filter(|(vi, _)| vi.abs() == top)
                .map(|(&vi, &ui)| {
                    if vi == 0.0 {
                        ui.abs()
                    } else {
                        vi.signum() * ui
                    }
                })
                .fold(f64::NEG_INFINITY, f64::max)
        }
        _ => {
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.iter().zip(u).map(|(a, b)| a * b).sum::<f64>() / nv
        }
    }
}

fn norm_of(norm: &str, v: &[f64]) -> f64 {
    match norm {
        "1" => v.iter().map(|x| x.abs()).sum(),
        "inf" => v.iter().fold(0.0f64, |a, x| a.max(x.abs())),
        _ => v.iter().map(|x| x * x).sum::<f64>().sqrt(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// The soundness harness: random systems of the language (jumps, domains, kinks, typed
    /// H with a singular Σ) on random boxes. A "certified" must survive dense sampling of
    /// the three conditions, of the regularity of Σ, and of the one-sided Lipschitz bound
    /// of F± along segments (which a hidden jump or a wrong derivative breaks); a
    /// "counterexample" must be a true violation.
    #[test]
    fn random_systems_get_only_true_verdicts(text in random_scenario()) {
        let Ok(sc) = Scenario::from_toml(&text) else { return Ok(()); };
        let Ok(sys) = System::new(&sc) else { return Ok(()); };
        let norm = sc.measure.norm.as_str();
        let opts = CertifyOptions { max_depth: 30, time_limit_secs: 0.5, max_boxes: 40_000, ..Default::default() };
        let Ok(cert) = certify(&sys, &opts) else { return Ok(()); };
        if std::env::var_os("SHOW_VERDICTS").is_some() {
            eprintln!("verdict {:?} {:?}", cert.verdict, cert.obstacles);
        }
        let mut ev = sys.evaluator();
        let region = sc.region_box();
        let k = 30;
        let at = |i: usize, l: usize| [
            region[0][0] + (region[0][1] - region[0][0]) * i as f64 / k as f64,
            region[1][0] + (region[1][1] - region[1][0]) * l as f64 / k as f64,
        ];
        // A verdict over P: "certified" is sampled at P's corners and centre, a
        // counterexample re-evaluated at its own parameter values.
        let p_box: Vec<[f64; 2]> = sys.uncertain_params().iter().map(|(_, _, r)| *r).collect();
        let samples = contraction_lab::core::verify::sweep::parameter_samples(&p_box);
        match cert.verdict {
            Verdict::Certified => for p in &samples {
                ev.set_params(p);
                let lim = -cert.rate + 1e-7;
                let mut j = [0.0; 4];
                let (mut fa, mut fb, mut u) = ([0.0; 2], [0.0; 2], [0.0; 1]);
                for i in 0..=k {
                    for l in 0..=k {
                        let x = at(i, l);
                        let h = ev.h_value(&x);
                        prop_assert!(h.is_finite(), "H undefined at {x:?}\n{text}");
                        for (side, lp, fld) in [(1.0, Loop::Plus, Field::Plus), (-1.0, Loop::Minus, Field::Minus)] {
                            if h * side < 0.0 {
                                continue;
                            }
                            ev.jacobian(lp, &x, &mut j);
                            let mu = sys.norm.mu(&j, 2);
                            prop_assert!(mu <= lim, "μ = {mu} > {lim} at {x:?}\n{text}");
                            // Along the segment to the next point in each axis, inside the
                            // same side: D⁺|x − y| ≤ −c |x − y| for F±.
                            for y in [at(i + 1, l), at(i, l + 1)] {
                                if i == k && y[0] > x[0] || l == k && y[1] > x[1] {
                                    continue;
                                }
                                let inside = (0..=6).all(|s| {
                                    let t = s as f64 / 6.0;
                                    let p = [x[0] + t * (y[0] - x[0]), x[1] + t * (y[1] - x[1])];
                                    ev.h_value(&p) * side > 0.0
                                });
                                if !inside {
                                    continue;
                                }
                                ev.field(fld, &x, &mut fa, &mut u);
                                ev.field(fld, &y, &mut fb, &mut u);
                                let v = [x[0] - y[0], x[1] - y[1]];
                                let du = [fa[0] - fb[0], fa[1] - fb[1]];
                                let d = norm_derivative(norm, &v, &du);
                                let scale = norm_of(norm, &v);
                                prop_assert!(d <= (-cert.rate + 1e-6) * scale + 1e-9,
                                    "F jumps or expands between {x:?} and {y:?}: {d} > {}\n{text}", -cert.rate * scale);
                            }
                        }
                        // Σ on the edge to the right: regular, and condition 3 holds.
                        if i < k {
                            let y = at(i + 1, l);
                            let hy = ev.h_value(&y);
                            if h.is_finite() && hy.is_finite() && (h > 0.0) != (hy > 0.0) && h != 0.0 && hy != 0.0 {
                                let (mut a, mut b) = (x, y);
                                for _ in 0..80 {
                                    let m = [0.5 * (a[0] + b[0]), a[1]];
                                    if (ev.h_value(&m) > 0.0) == (h > 0.0) { a = m } else { b = m }
                                }
                                let s = a;
                                let mut grad = [0.0; 2];
                                ev.grad_h(&s, &mut grad);
                                let gn = grad[0].hypot(grad[1]);
                                prop_assert!(gn > 1e-6, "∇H = {grad:?} vanishes on Σ at {s:?}\n{text}");
                                ev.field(Field::Plus, &s, &mut fa, &mut u);
                                ev.field(Field::Minus, &s, &mut fb, &mut u);
                                let m: Vec<f64> = (0..4).map(|q| (fa[q / 2] - fb[q / 2]) * grad[q % 2]).collect();
                                let mu3 = sys.norm.mu(&m, 2);
                                let size = m.iter().fold(0.0f64, |acc, v| acc.max(v.abs())).max(1.0);
                                prop_assert!(mu3 <= 1e-6 * size, "condition 3: μ = {mu3} at {s:?}\n{text}");
                            }
                        }
                    }
                }
            }
            Verdict::Counterexample => {
                let cx = cert.counterexample.clone().unwrap();
                ev.set_params(&cx.params);
                match cx.condition {
                    1 | 2 => {
                        let (l, side) = if cx.condition == 1 { (Loop::Plus, 1.0) } else { (Loop::Minus, -1.0) };
                        let mut j = [0.0; 4];
                        ev.jacobian(l, &cx.x, &mut j);
                        let mu = sys.norm.mu(&j, 2);
                        prop_assert!(mu > cx.limit - 1e-9, "{cx:?}: μ = {mu}\n{text}");
                        prop_assert!(ev.h_value(&cx.x) * side > -1e-12, "{cx:?}\n{text}");
                    }
                    _ => {
                        prop_assert!(cx.h_residual.unwrap() < 1e-6, "{cx:?}\n{text}");
                        let (mut fa, mut fb, mut u, mut grad) = ([0.0; 2], [0.0; 2], [0.0; 1], [0.0; 2]);
                        ev.field(Field::Plus, &cx.x, &mut fa, &mut u);
                        ev.field(Field::Minus, &cx.x, &mut fb, &mut u);
                        ev.grad_h(&cx.x, &mut grad);
                        let m: Vec<f64> = (0..4).map(|q| (fa[q / 2] - fb[q / 2]) * grad[q % 2]).collect();
                        prop_assert!(sys.norm.mu(&m, 2) > 0.0, "{cx:?}\n{text}");
                    }
                }
            }
            Verdict::Undecided => {}
        }
    }
}
