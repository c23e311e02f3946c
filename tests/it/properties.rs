//! Property tests: measure identities, symbolic derivatives against central differences, and
//! a fuzz of the parser/evaluator over random strings (never a panic).

use contraction_lab::core::expr::{Graph, Program, Scope, parse};
use contraction_lab::core::model::measure::{Norm, NormKind};
use proptest::prelude::*;

fn matrix(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-10.0f64..10.0, n * n)
}

fn norms(n: usize) -> Vec<Norm> {
    let w: Vec<f64> = (0..n).map(|i| 0.5 + i as f64).collect();
    let mut p = vec![vec![0.0; n]; n];
    for i in 0..n {
        p[i][i] = 2.0 + i as f64;
        if i + 1 < n {
            p[i][i + 1] = 0.5;
            p[i + 1][i] = 0.5;
        }
    }
    vec![
        Norm::plain(NormKind::One, n),
        Norm::plain(NormKind::Two, n),
        Norm::plain(NormKind::Inf, n),
        Norm::diagonal(NormKind::One, &w).unwrap(),
        Norm::diagonal(NormKind::Inf, &w).unwrap(),
        Norm::metric(&p).unwrap(),
    ]
}

/// ‖I + hA‖ for the norm's induced matrix norm.
fn norm_i_plus_ha(norm: &Norm, a: &[f64], n: usize, h: f64) -> f64 {
    let mut m = a.iter().map(|v| h * v).collect::<Vec<_>>();
    for i in 0..n {
        m[i * n + i] += 1.0;
    }
    norm.induced_norm(&m, n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn positive_homogeneity(a in matrix(3), c in 0.0f64..5.0) {
        for norm in norms(3) {
            let ca: Vec<f64> = a.iter().map(|v| c * v).collect();
            let (l, r) = (norm.mu(&ca, 3), c * norm.mu(&a, 3));
            prop_assert!((l - r).abs() <= 1e-9 * (1.0 + r.abs()), "{l} vs {r}");
        }
    }

    #[test]
    fn subadditivity(a in matrix(3), b in matrix(3)) {
        for norm in norms(3) {
            let s: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + y).collect();
            prop_assert!(norm.mu(&s, 3) <= norm.mu(&a, 3) + norm.mu(&b, 3) + 1e-9);
        }
    }

    #[test]
    fn bounded_by_the_induced_norm(a in matrix(2)) {
        for norm in norms(2) {
            let (mu, nn) = (norm.mu(&a, 2), norm.induced_norm(&a, 2));
            prop_assert!(-nn - 1e-9 <= mu && mu <= nn + 1e-9, "{mu} not within ±{nn}");
        }
    }

    #[test]
    fn mu2_is_the_top_eigenvalue_of_the_symmetric_part(a in matrix(4)) {
        let n = 4;
        let s = nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (a[i * n + j] + a[j * n + i]));
        let top = nalgebra::SymmetricEigen::new(s).eigenvalues.max();
        let mu = Norm::plain(NormKind::Two, n).mu(&a, n);
        prop_assert!((mu - top).abs() <= 1e-9 * (1.0 + top.abs()));
    }

    #[test]
    fn measure_is_the_one_sided_derivative_of_the_norm(a in matrix(2)) {
        let h = 1e-7;
        for norm in norms(2) {
            let fd = (norm_i_plus_ha(&norm, &a, 2, h) - 1.0) / h;
            let mu = norm.mu(&a, 2);
            prop_assert!((fd - mu).abs() <= 1e-4 * (1.0 + mu.abs()), "fd {fd} vs μ {mu}");
        }
    }

    #[test]
    fn symbolic_jacobian_equals_central_differences(x1 in -2.0f64..2.0, x2 in 0.2f64..3.0) {
        let scope = Scope { states: vec!["x1".into(), "x2".into()], params: vec![], uncertain: vec![] };
        let exprs = [
            "x2^2 - 6*x2 + sin(x1)*x2",
            "exp(-x1^2)*cosh(x2)/(1 + x2^2)",
            "atan2(x2, x1 + 3) + sqrt(x2)*ln(x2 + 1) - tanh(x1*x2)",
            "x1^3*x2^(-2) + x2^x1 - atan(x1)*sinh(x2)",
        ];
        let mut g = Graph::new();
        for src in exprs {
            let e = g.parse(src, &scope).unwrap();
            for v in 0..2u32 {
                let d = g.diff(e, v);
                let h = 1e-6;
                let mut p = [x1, x2];
                p[v as usize] += h;
                let up = g.eval(e, &p);
                p[v as usize] -= 2.0 * h;
                let dn = g.eval(e, &p);
                let fd = (up - dn) / (2.0 * h);
                let sym = g.eval(d, &[x1, x2]);
                prop_assert!((fd - sym).abs() <= 1e-5 * (1.0 + sym.abs()), "{src} d/dx{}: {sym} vs {fd}", v + 1);
            }
        }
    }

    #[test]
    fn parser_and_evaluator_never_panic(s in "[-+*/^(),.0-9a-z_ ]{0,40}") {
        let scope = Scope { states: vec!["x1".into(), "x2".into()], params: vec![("k".into(), 2.0)], uncertain: vec![] };
        if parse(&s).is_ok() {
            let mut g = Graph::new();
            if let Ok(e) = g.parse(&s, &scope) {
                let d = g.diff(e, 0);
                let p = Program::compile(&g, &[e, d], 2);
                let mut sc = p.scratch();
                let mut out = [0.0; 2];
                p.eval_point(&mut sc, &[0.5, -1.5], &mut out);
                let _ = g.display(d, &scope.states);
            }
        }
    }
}
