//! Exported controllers against the tool, bit for bit: every case's controller in C
//! (compiled with the system C compiler as ISO C99 and in GCC's GNU mode, for the machine's
//! own instruction set), Python (run with python3) and Rust (compiled with
//! rustc), each language's whole batch of cases in one compile and one run, evaluates u(x)
//! at more than 10 000 points per case; every component must have the bits of the tool's
//! u(x) (`Evaluator::h_value`, then `Evaluator::input` of u⁺ or u⁻, or the regularised
//! blend), a NaN only a NaN (its payload is not compared: the three languages and the tool
//! may carry different ones).
//!
//! The points of a case: uniform in C_d (both sides of Σ), pairs bisected onto Σ down to
//! adjacent floats (along a coordinate and along segments, so H is exactly 0 at some), every
//! combination of special values per coordinate (±0, subnormals, the smallest normal, ±1,
//! ±800, 710, −745, ±1e100, ±1e300, ±∞, NaN) or as many random ones, C_d points with some
//! coordinates special, and C_d's corners, centre and zeros.

use std::path::{Path, PathBuf};
use std::process::Command;

use contraction_lab::core::design::codegen::{self, ControllerOptions, Lang};
use contraction_lab::core::model::measure::NormKind;
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::shipped::{SHIPPED, shipped};
use contraction_lab::core::model::system::{Evaluator, Field, System};
use contraction_lab::core::sim::transition;

/// Points per case at least.
const POINTS: usize = 10_000;

fn workdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cl-codegen-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A fixed LCG on [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn below(&mut self, k: usize) -> usize {
        ((self.next() * k as f64) as usize).min(k - 1)
    }
}

/// Values that break naive code: signed zeros, subnormals, overflow, infinities, NaN.
const SPECIAL: [f64; 22] = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-310,
    -1e-310,
    2.2250738585072014e-308,
    1.0,
    -1.0,
    0.5,
    800.0,
    -800.0,
    710.0,
    -745.0,
    1e100,
    -1e100,
    1e300,
    -1e300,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    f64::MAX,
];

/// The tool's u(x): u⁺ where H > 0, u⁻ elsewhere, or the simulator's regularised blend.
fn tool_u(ev: &mut Evaluator<'_>, m: usize, x: &[f64], eps: Option<f64>) -> Vec<f64> {
    let h = ev.h_value(x);
    let (mut up, mut um) = (vec![0.0; m], vec![0.0; m]);
    ev.input(Field::Plus, x, &mut up);
    ev.input(Field::Minus, x, &mut um);
    match eps {
        None => {
            if h > 0.0 {
                up
            } else {
                um
            }
        }
        Some(e) => {
            let phi = transition(h / e);
            let (wp, wm) = (0.5 * (1.0 + phi), 0.5 * (1.0 - phi));
            up.iter().zip(&um).map(|(p, m)| wp * p + wm * m).collect()
        }
    }
}

/// How many points of each class a case was tried at.
#[derive(Debug, Default)]
struct Classes {
    random: usize,
    s_plus: usize,
    sigma: usize,
    h_zero: usize,
    special: usize,
    mixed: usize,
    marks: usize,
}

/// The points of a case and how many of each class.
fn points(sys: &System) -> (Vec<Vec<f64>>, Classes) {
    let n = sys.n;
    let region = sys.scenario.region_box();
    let mut rng = Lcg(0x9E37_79B9_7F4A_7C15);
    let mut ev = sys.evaluator();
    let mut c = Classes::default();
    let uniform = |rng: &mut Lcg| -> Vec<f64> {
        region
            .iter()
            .map(|[lo, hi]| lo + (hi - lo) * rng.next())
            .collect()
    };
    let mut pts: Vec<Vec<f64>> = (0..5000).map(|_| uniform(&mut rng)).collect();
    c.random = pts.len();
    let hs: Vec<f64> = pts.iter().map(|x| ev.h_value(x)).collect();
    let side = |want_plus: bool| -> Vec<Vec<f64>> {
        pts.iter()
            .zip(&hs)
            .filter(|(_, h)| h.is_finite() && (**h > 0.0) == want_plus)
            .map(|(x, _)| x.clone())
            .collect()
    };
    let (plus, minus) = (side(true), side(false));
    c.s_plus = plus.len();
    // Σ by bisection between a point of S⁺ and one of S⁻, along one coordinate (the other
    // coordinates of the S⁺ point) or along the segment.
    for k in 0..plus.len().min(minus.len()).min(1000) {
        let (a, b) = (&plus[k], &minus[k]);
        let axis = (k % 2 == 0).then(|| k / 2 % n);
        let at = |t: f64| -> Vec<f64> {
            match axis {
                Some(j) => {
                    let mut x = a.clone();
                    x[j] = a[j] + t * (b[j] - a[j]);
                    x
                }
                None => a.iter().zip(b).map(|(p, q)| p + t * (q - p)).collect(),
            }
        };
        if axis.is_some_and(|j| ev.h_value(&at(1.0)) > 0.0 || a[j] == b[j]) {
            continue;
        }
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..1100 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if ev.h_value(&at(mid)) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        for x in [at(lo), at(hi)] {
            c.h_zero += usize::from(ev.h_value(&x) == 0.0);
            pts.push(x);
            c.sigma += 1;
        }
    }
    // Special values in every coordinate: all combinations when they are few.
    let combos = SPECIAL.len().pow(n as u32);
    if combos <= 3000 {
        for mut k in 0..combos {
            pts.push(
                (0..n)
                    .map(|_| {
                        let v = SPECIAL[k % SPECIAL.len()];
                        k /= SPECIAL.len();
                        v
                    })
                    .collect(),
            );
        }
        c.special = combos;
    } else {
        for _ in 0..3000 {
            pts.push((0..n).map(|_| SPECIAL[rng.below(SPECIAL.len())]).collect());
        }
        c.special = 3000;
    }
    // C_d points with one or more special coordinates.
    for _ in 0..1000 {
        let mut x = uniform(&mut rng);
        for _ in 0..=rng.below(n) {
            x[rng.below(n)] = SPECIAL[rng.below(SPECIAL.len())];
        }
        pts.push(x);
        c.mixed += 1;
    }
    // Corners, centre and zeros of C_d, mixed per coordinate; then uniform ones to the count.
    while pts.len() < POINTS - 500 {
        pts.push(uniform(&mut rng));
        c.random += 1;
    }
    for _ in 0..500 {
        pts.push(
            region
                .iter()
                .map(|&[lo, hi]| [lo, hi, 0.5 * (lo + hi), 0.0, -0.0][rng.below(5)])
                .collect(),
        );
        c.marks += 1;
    }
    (pts, c)
}

/// One controller to check.
struct Case {
    tag: String,
    sc: Scenario,
    eps: Option<f64>,
    /// Whether the uniform points must fall on both sides of Σ.
    both_sides: bool,
}

impl Case {
    fn new(tag: &str, sc: Scenario, eps: Option<f64>, both_sides: bool) -> Self {
        Self {
            tag: tag.into(),
            sc,
            eps,
            both_sides,
        }
    }
}

fn check(cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("could not start {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn write_f64s(path: &Path, v: impl Iterator<Item = f64>) {
    let bytes: Vec<u8> = v.flat_map(f64::to_le_bytes).collect();
    std::fs::write(path, bytes).unwrap();
}

fn read_f64s(path: &Path) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

/// Compiles and runs the batch in one language: case k reads `in{k}.bin` (its points'
/// coordinates, little-endian f64) and writes `{lang}{k}.bin` (u at each point).
fn run_language(lang: Lang, codes: &[String], dims: &[(usize, usize)], dir: &Path) {
    let k_count = codes.len();
    match lang {
        Lang::C => {
            let mut driver = String::from(
                "#include <stdio.h>\n#include <stdlib.h>\ntypedef void (*law_fn)(const double *, double *);\n",
            );
            let mut sources = Vec::new();
            for (k, code) in codes.iter().enumerate() {
                let path = dir.join(format!("law{k}.c"));
                std::fs::write(&path, code).unwrap();
                sources.push(path);
                driver.push_str(&format!("void law{k}(const double *x, double *u);\n"));
            }
            let laws: Vec<String> = (0..k_count).map(|k| format!("law{k}")).collect();
            let ns: Vec<String> = dims.iter().map(|d| d.0.to_string()).collect();
            let ms: Vec<String> = dims.iter().map(|d| d.1.to_string()).collect();
            driver.push_str(&format!(
                "static const law_fn laws[] = {{{}}};\nstatic const int ns[] = {{{}}}, ms[] = {{{}}};\n",
                laws.join(", "),
                ns.join(", "),
                ms.join(", ")
            ));
            driver.push_str(
                r#"int main(int argc, char **argv) {
    if (argc != 2) return 2;
    for (int k = 0; k < (int)(sizeof laws / sizeof laws[0]); k++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/in%d.bin", argv[1], k);
        FILE *in = fopen(path, "rb");
        snprintf(path, sizeof path, "%s/" PREFIX "%d.bin", argv[1], k);
        FILE *out = fopen(path, "wb");
        if (!in || !out) return 3;
        double x[64], u[64];
        while (fread(x, sizeof(double), (size_t)ns[k], in) == (size_t)ns[k]) {
            laws[k](x, u);
            if (fwrite(u, sizeof(double), (size_t)ms[k], out) != (size_t)ms[k]) return 4;
        }
        fclose(in);
        if (fclose(out) != 0) return 5;
    }
    return 0;
}
"#,
            );
            let main = dir.join("main.c");
            std::fs::write(&main, driver).unwrap();
            // ISO C and GCC's GNU mode (where only the code's pragma stops contraction);
            // -march=native, so that fma is there to contract into where the machine has it.
            for (prefix, std) in [("c", "-std=c99"), ("cgnu", "-std=gnu99")] {
                let bin = dir.join(format!("{prefix}.bin"));
                check(
                    Command::new("cc")
                        .args([std, "-O2", "-march=native", "-Wall", "-Wextra", "-Werror"])
                        .arg(format!("-DPREFIX=\"{prefix}\""))
                        .arg("-o")
                        .arg(&bin)
                        .arg(&main)
                        .args(&sources)
                        .arg("-lm"),
                );
                check(Command::new(bin).arg(dir));
            }
        }
        Lang::Python => {
            for (k, code) in codes.iter().enumerate() {
                std::fs::write(dir.join(format!("law{k}.py")), code).unwrap();
            }
            let dims: Vec<String> = dims.iter().map(|(n, m)| format!("({n}, {m})")).collect();
            let driver = format!(
                r#"import importlib.util, struct, sys
d = sys.argv[1]
for k, (n, m) in enumerate([{}]):
    spec = importlib.util.spec_from_file_location(f"law{{k}}", f"{{d}}/law{{k}}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    law = getattr(mod, f"law{{k}}")
    data = open(f"{{d}}/in{{k}}.bin", "rb").read()
    xs = struct.unpack(f"<{{len(data) // 8}}d", data)
    out = []
    for i in range(0, len(xs), n):
        u = law(xs[i:i + n])
        assert len(u) == m
        out.extend(u)
    open(f"{{d}}/python{{k}}.bin", "wb").write(struct.pack(f"<{{len(out)}}d", *out))
"#,
                dims.join(", ")
            );
            check(Command::new("python3").args(["-c", &driver]).arg(dir));
        }
        Lang::Rust => {
            let mut src = String::new();
            let mut calls = String::new();
            for (k, (code, (n, m))) in codes.iter().zip(dims).enumerate() {
                std::fs::write(dir.join(format!("law{k}.rs")), code).unwrap();
                src.push_str(&format!("mod law{k} {{ include!(\"law{k}.rs\"); }}\n"));
                calls.push_str(&format!(
                    "    run(&dir, {k}, {n}, &|x| law{k}::law{k}(x.try_into().unwrap()).to_vec(), {m});\n"
                ));
            }
            src.push_str(&format!(
                r#"
fn run(dir: &str, k: usize, n: usize, law: &dyn Fn(&[f64]) -> Vec<f64>, m: usize) {{
    let bytes = std::fs::read(format!("{{dir}}/in{{k}}.bin")).unwrap();
    let xs: Vec<f64> = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect();
    let mut out = Vec::with_capacity(xs.len() / n * m * 8);
    for x in xs.chunks_exact(n) {{
        let u = law(x);
        assert_eq!(u.len(), m);
        out.extend(u.iter().flat_map(|v| v.to_le_bytes()));
    }}
    std::fs::write(format!("{{dir}}/rust{{k}}.bin"), out).unwrap();
}}

fn main() {{
    let dir = std::env::args().nth(1).unwrap();
{calls}}}
"#
            ));
            let main = dir.join("main.rs");
            std::fs::write(&main, src).unwrap();
            check(
                Command::new("rustc")
                    .args(["--edition", "2021", "-O", "-D", "warnings", "-o"])
                    .arg(dir.join("r.bin"))
                    .arg(main),
            );
            check(Command::new(dir.join("r.bin")).arg(dir));
        }
    }
}

/// Adds a line to `bad` for every component of `got` (m per point) that is not `want`'s.
fn compare(
    run: &str,
    pts: &[Vec<f64>],
    want: &[Vec<f64>],
    got: &[f64],
    m: usize,
    bad: &mut Vec<String>,
) {
    assert_eq!(got.len(), pts.len() * m, "{run}: one answer per point");
    for ((x, want), u) in pts.iter().zip(want).zip(got.chunks_exact(m)) {
        for (g, w) in u.iter().zip(want) {
            if !(g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan())) {
                bad.push(format!(
                    "{run} at x = {x:?}: {g:?} ({:#018x}) vs the tool's {w:?} ({:#018x})",
                    g.to_bits(),
                    w.to_bits()
                ));
            }
        }
    }
}

/// Every case's controller in every language agrees with the tool bit for bit at each of
/// its points (NaN with NaN).
fn bitwise(cases: &[Case], batch: &str) {
    let dir = workdir(batch);
    let mut codes: [Vec<String>; 3] = Default::default();
    let mut dims = Vec::new();
    let mut wants = Vec::new();
    let mut all_pts = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let sys = System::new(&case.sc).unwrap_or_else(|e| panic!("{}: {e}", case.tag));
        let (pts, classes) = points(&sys);
        assert!(pts.len() >= POINTS, "{}: {} points", case.tag, pts.len());
        assert!(
            !case.both_sides || (20..=classes.random - 20).contains(&classes.s_plus),
            "{}: {} of {} uniform points in S+; the case needs both sides",
            case.tag,
            classes.s_plus,
            classes.random
        );
        eprintln!("{batch}/{}: {} points: {classes:?}", case.tag, pts.len());
        let mut ev = sys.evaluator();
        wants.push(
            pts.iter()
                .map(|x| tool_u(&mut ev, sys.m, x, case.eps))
                .collect::<Vec<_>>(),
        );
        write_f64s(
            &dir.join(format!("in{k}.bin")),
            pts.iter().flatten().copied(),
        );
        let opts = ControllerOptions {
            name: format!("law{k}"),
            regularized_eps: case.eps,
            ..ControllerOptions::default()
        };
        for (l, lang) in Lang::ALL.into_iter().enumerate() {
            codes[l].push(
                codegen::controller(&case.sc, lang, &opts)
                    .unwrap_or_else(|e| panic!("{}: {e}", case.tag)),
            );
        }
        dims.push((sys.n, sys.m));
        all_pts.push(pts);
    }
    let mut bad = Vec::new();
    for (l, lang) in Lang::ALL.into_iter().enumerate() {
        run_language(lang, &codes[l], &dims, &dir);
        let prefixes: &[&str] = match lang {
            Lang::C => &["c", "cgnu"],
            _ => &[lang.as_str()],
        };
        for (k, case) in cases.iter().enumerate() {
            for prefix in prefixes {
                let got = read_f64s(&dir.join(format!("{prefix}{k}.bin")));
                let run = format!("{} {lang:?} ({prefix})", case.tag);
                compare(&run, &all_pts[k], &wants[k], &got, dims[k].1, &mut bad);
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} components differ from the tool, the first:\n{}",
        bad.len(),
        bad[..bad.len().min(12)].join("\n")
    );
}

/// Every shipped scenario, as a switch and regularised: all of them export (the automatic μ2
/// H for n ≥ 3 would have no closed form; none ships).
fn shipped_cases(eps: Option<f64>) -> Vec<Case> {
    let mut cases = Vec::new();
    for (stem, _) in SHIPPED {
        let sc = shipped(stem);
        if codegen::controller(&sc, Lang::C, &ControllerOptions::default()).is_err() {
            // Only the automatic μ2 H for n ≥ 3 has no closed form.
            assert!(sc.n() >= 3 && sc.measure.norm == NormKind::Two, "{stem}");
            continue;
        }
        // Some have Σ outside C_d (all of it S⁻, e.g. the weighted-norm example).
        let both = ["example1", "example2", "sliding_mode", "three_state"].contains(stem);
        cases.push(Case::new(stem, sc, eps, both));
    }
    cases
}

#[test]
fn every_shipped_controller_is_the_tools_bit_for_bit() {
    bitwise(&shipped_cases(None), "shipped");
}

#[test]
fn every_shipped_regularised_controller_is_the_tools_bit_for_bit() {
    bitwise(&shipped_cases(Some(0.5)), "shipped-eps");
}

fn example1_with(params: &[(&str, f64)], u_plus: &str, u_minus: &str, switching: &str) -> Scenario {
    let mut sc = shipped("example1");
    for (k, v) in params {
        sc.params.insert((*k).into(), (*v).into());
    }
    sc.u_plus = Some(vec![u_plus.into()]);
    sc.u_minus = Some(vec![u_minus.into()]);
    sc.switching = switching.into();
    sc
}

/// The scenarios made to break an exporter that is not the tool: folded parameters, a
/// parameter exponent, reassociated constants, μ2's hypot, the nonsmooth functions at 0,
/// every operation, NaN and ∞ paths, weights, one and nine states, two inputs.
fn adversarial() -> Vec<Case> {
    let mut cases = vec![
        // q = 0: the graph folds q·exp(x1) to 0, so u⁺ is finite at x1 = 800 (exp = ∞).
        Case::new(
            "zero-param-times-exp",
            example1_with(&[("q", 0.0)], "q*exp(x1) - 10*x2", "q*exp(x2)", "auto"),
            None,
            true,
        ),
        // x^k with parameters: powi by squaring for integer k (negative too), pow otherwise.
        Case::new(
            "param-exponents",
            example1_with(
                &[("k", 3.0), ("j", -2.0), ("r", 2.5), ("big", 40.0)],
                "x1^k - x2^r + x2^big",
                "x1^j + (x1 + x2)^k",
                "auto",
            ),
            None,
            true,
        ),
        // (x2 + a) + b folds to x2 + (a + b) in the graph: Σ moves by an ulp against the
        // unfolded sum.
        Case::new(
            "params-folded-sum",
            example1_with(
                &[("a", 0.1), ("b", 0.2)],
                "-10*(x2 + a + b)",
                "x1 + a + b",
                "x2 + a + b - 3",
            ),
            None,
            true,
        ),
    ];
    // The automatic μ2 H (n = 2): hypot of the half difference and the half off-diagonal
    // sum, plain, with diagonal weights and (shipped) with a metric.
    let mut mu2 = shipped("example1");
    mu2.measure.norm = NormKind::Two;
    mu2.f = vec!["-4*x1 + 0.3*x2^2".into(), "x2^2 - 6*x2 + sin(x1)".into()];
    cases.push(Case::new("auto-mu2", mu2.clone(), None, true));
    cases.push(Case::new("auto-mu2-eps", mu2.clone(), Some(0.25), true));
    let mut mu2w = mu2.clone();
    mu2w.measure.weights = Some(vec![1.0, 3.0]);
    cases.push(Case::new("auto-mu2-weighted", mu2w, None, false));
    let mut muinf = mu2.clone();
    muinf.measure.norm = NormKind::Inf;
    muinf.measure.weights = Some(vec![0.7, 3.0]);
    cases.push(Case::new("auto-muinf-weighted", muinf, None, false));
    // sign, step (in the Jacobian of abs, sat, min and max), sat, min, max, abs at 0 and ±0.
    let mut nonsmooth = example1_with(
        &[],
        "sign(x1) + sat(x2) + min(x1, x2) + max(x1, -x2) + abs(x1) + min(x1, 0) + max(x2, 0)",
        "sign(x2 - x1) + sat(x1 - x2) - max(-x1, 0)",
        "auto",
    );
    nonsmooth.f = vec![
        "-4*x1 + 0.5*abs(x2) + sat(x1)".into(),
        "max(x1, x2) - 6*x2 + min(x1, 0) + sign(x1)*x2".into(),
    ];
    cases.push(Case::new(
        "nonsmooth-at-zero",
        nonsmooth.clone(),
        None,
        false,
    ));
    cases.push(Case::new(
        "nonsmooth-at-zero-eps",
        nonsmooth,
        Some(0.5),
        false,
    ));
    // Every function and operator of the language, with a typed H.
    let ops = example1_with(
        &[("k", 2.5), ("w", 0.3)],
        "-k*x2 + sin(x1)*cos(x2) - tan(w*x1) + exp(-abs(x1)) + ln(1 + x2^2) + sqrt(abs(x1*x2)) \
         + sign(x1 - 1) + tanh(x2) + sinh(w*x1) - cosh(w*x2) + atan(x1) + sat(x2 - 3) \
         + atan2(x2, x1) + min(x1, x2) - max(x1, -x2) + x1^-2 + abs(x2)^1.5 + x1/(1 + x2^2)",
        "w*x1 - k + x2^0.5 + 2^x1 + x1^x2 + pi*e",
        "x2 - 2 + 0.1*sin(k*x1)",
    );
    cases.push(Case::new("every-operation", ops.clone(), None, true));
    cases.push(Case::new("every-operation-eps", ops, Some(0.5), true));
    // NaN through min/max, ±0 to negative powers (on Σ too: x2 = 2), logs and roots of
    // negatives, overflow. (A zero base to a variable power, 0^(x1 − 20), is now a located
    // error: its derivative folds to 0^(…)·ln 0, undefined everywhere.)
    cases.push(Case::new(
        "nan-and-infinity",
        example1_with(
            &[("k", -10.0)],
            "max(x1, sqrt(x2)) + min(ln(x2), x1)",
            "abs(x1)^(-0.5) + x1^-1 + exp(100*x2) + k*x2 + (x2 - 2)^-3",
            "x2 - 2",
        ),
        None,
        true,
    ));
    // H exactly 0 on a whole line of floats (x1 = x2).
    cases.push(Case::new(
        "ties",
        example1_with(&[], "x1 - 2*x2", "x2*x1", "x1 - x2"),
        None,
        true,
    ));
    cases.push(Case::new("signed-zeros", signed_zeros(), None, true));
    cases.extend(four_states());
    cases.push(Case::new(
        "one-state-mu2",
        one_state(NormKind::Two),
        None,
        false,
    ));
    cases.push(Case::new(
        "one-state-mu1",
        one_state(NormKind::One),
        None,
        false,
    ));
    cases.push(Case::new("nine-states-muinf", nine_states(), None, false));
    cases.push(Case::new(
        "states-named-like-keywords-and-locals",
        awkward_state_names(),
        None,
        false,
    ));
    cases
}

/// States named as Python keywords, as the generated code's own locals (x, h, t0) and as
/// the locals' fallback: the Python export must keep them apart.
fn awkward_state_names() -> Scenario {
    Scenario::from_toml(
        r#"
states = ["lam", "x_2", "h", "t0"]
inputs = ["u"]
f = ["-lam + x_2", "-2*x_2 + h*t0", "-3*h", "-t0 + sin(lam)"]
g = [["1"], ["0"], ["1"], ["0"]]
u_plus = ["-x_2 - t0"]
u_minus = ["0"]
switching = "auto"
[region]
lam = [-1.0, 1.0]
x_2 = [-1.0, 1.0]
h = [-1.0, 1.0]
t0 = [-1.0, 1.0]
"#,
    )
    .unwrap()
}

#[test]
fn python_locals_are_named_after_the_scenarios_states() {
    let code = codegen::controller(
        &shipped("example1"),
        Lang::Python,
        &ControllerOptions::default(),
    )
    .unwrap();
    assert!(
        code.contains("    x1 = float(x[0])\n    x2 = float(x[1])\n"),
        "{code}"
    );
    assert!(
        !code.contains("x0 = float"),
        "x0 would read as a state the scenario lacks"
    );
    let code = codegen::controller(
        &awkward_state_names(),
        Lang::Python,
        &ControllerOptions::default(),
    )
    .unwrap();
    for line in [
        "    lam = float(x[0])",
        "    x_2 = float(x[1])",
        "    x_3 = float(x[2])",
        "    x_4 = float(x[3])",
    ] {
        assert!(code.contains(line), "{line} in\n{code}");
    }
}

/// The nonsmooth functions alone as the inputs, so a signed zero or a NaN reaches u itself
/// (in a sum it may be absorbed); H = x1 is ±0 on a whole line.
fn signed_zeros() -> Scenario {
    Scenario::from_toml(
        r#"
states = ["x1", "x2"]
inputs = ["u1", "u2", "u3", "u4", "u5", "u6"]
f = ["-x1", "-x2"]
g = [["1", "0", "0", "0", "0", "0"], ["0", "1", "0", "0", "0", "0"]]
u_plus = ["min(x1, x2)", "max(x1, x2)", "sign(x1)", "sat(x2)", "abs(x1)", "-x2"]
u_minus = ["max(x2, x1)", "min(x2, -x1)", "sign(x2)", "sat(x1)", "x1*x2", "x2/x1"]
switching = "x1"
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    )
    .unwrap()
}

fn four_states() -> Vec<Case> {
    let sc = Scenario::from_toml(
        r#"
states = ["a", "b", "c", "d"]
inputs = ["u", "v"]
f = ["-a + 0.1*b", "-2*b + c*d", "-c", "-3*d + sin(a)"]
g = [["1", "0"], ["0", "1"], ["0.5", "0"], ["0", "0"]]
u_plus = ["-k*b", "-c^2"]
u_minus = ["0", "0.25"]
switching = "b - 0.2*a"
params = { k = 4.0 }
[measure]
norm = "inf"
c_bar = 0.5
[region]
a = [-1.0, 1.0]
b = [-1.0, 1.0]
c = [-1.0, 1.0]
d = [-1.0, 1.0]
"#,
    )
    .unwrap();
    let mut auto = sc.clone();
    auto.switching = "auto".into();
    // A law that never reads x still compiles warning-free everywhere.
    let mut constant = sc.clone();
    constant.u_plus = Some(vec!["1".into(), "2".into()]);
    constant.u_minus = Some(vec!["-1".into(), "0".into()]);
    constant.switching = "1".into();
    vec![
        Case::new("four-states-two-inputs", sc, None, true),
        Case::new("four-states-auto-muinf", auto, None, false),
        Case::new("constant-law", constant, None, false),
    ]
}

fn one_state(norm: NormKind) -> Scenario {
    let mut sc = Scenario::from_toml(
        r#"
states = ["x"]
f = ["-x + x^2 - 0.2*x^3"]
g = [["1"]]
u_plus = ["-3*x"]
u_minus = ["0.5*x"]
[measure]
c_bar = 0.25
[region]
x = [-3.0, 3.0]
"#,
    )
    .unwrap();
    sc.measure.norm = norm;
    sc
}

/// Nine states: 81 Jacobian entries, beyond `Norm::mu`'s 64, so H takes the branch search.
fn nine_states() -> Scenario {
    let n = 9;
    let states: Vec<String> = (1..=n).map(|i| format!("\"y{i}\"")).collect();
    let f: Vec<String> = (1..=n)
        .map(|i| {
            format!(
                "\"-y{i} + 0.3*y{}^2 - 0.1*abs(y{})\"",
                i % n + 1,
                (i + 3) % n + 1
            )
        })
        .collect();
    let g: Vec<String> = (1..=n)
        .map(|i| format!("[\"{}\"]", if i == 1 { "1" } else { "0" }))
        .collect();
    let region: Vec<String> = (1..=n).map(|i| format!("y{i} = [-2.0, 2.0]")).collect();
    Scenario::from_toml(&format!(
        "states = [{}]\nf = [{}]\ng = [{}]\nu_plus = [\"-y1 - y2\"]\nu_minus = [\"y9\"]\n[measure]\nnorm = \"inf\"\nc_bar = 0.5\n[region]\n{}\n",
        states.join(", "),
        f.join(", "),
        g.join(", "),
        region.join("\n")
    ))
    .unwrap()
}

#[test]
fn adversarial_controllers_are_the_tools_bit_for_bit() {
    bitwise(&adversarial(), "adversarial");
}

#[test]
fn parameters_are_named_but_used_as_the_tool_folded_them() {
    // q = 0 multiplies exp(x1): the tool's graph folds the product to 0, and so does the code.
    let sc = example1_with(&[("q", 0.0), ("k", 10.0)], "q*exp(x1) - k*x2", "0", "auto");
    for lang in Lang::ALL {
        let code = codegen::controller(&sc, lang, &ControllerOptions::default()).unwrap();
        for call in ["exp(x[0])", "_exp(x0)", "x[0].exp()"] {
            assert!(!code.contains(call), "{code}");
        }
        assert!(code.contains("q = 0.0"), "{code}");
    }
    // (x2 + a) + b is x2 + 0.30000000000000004 in the tool: one addition of the folded sum.
    let sc = example1_with(&[("a", 0.1), ("b", 0.2)], "x2 + a + b", "0", "x2 - 2");
    let code = codegen::controller(&sc, Lang::Rust, &ControllerOptions::default()).unwrap();
    assert!(code.contains("x[1] + 0.30000000000000004_f64"), "{code}");
    // x^k with k = 3 is the tool's powi, not pow.
    let sc = example1_with(&[("k", 3.0)], "x1^k", "0", "x2 - 2");
    let code = codegen::controller(&sc, Lang::C, &ControllerOptions::default()).unwrap();
    assert!(
        code.contains("cl_powi(x[0], 3)") && !code.contains("pow(x"),
        "{code}"
    );
    // The automatic μ2 H calls hypot, as Norm::mu does.
    let mut sc = shipped("example1");
    sc.measure.norm = NormKind::Two;
    for lang in Lang::ALL {
        let code = codegen::controller(&sc, lang, &ControllerOptions::default()).unwrap();
        assert!(code.contains("hypot("), "{code}");
        assert!(lang == Lang::Python || !code.contains("sqrt("), "{code}");
    }
}

#[test]
fn bad_requests_are_refused_with_a_reason() {
    let mut sc = shipped("example1");
    sc.measure.norm = NormKind::Two;
    let three = {
        let mut s = shipped("three_state");
        s.measure.norm = NormKind::Two;
        s
    };
    assert!(codegen::controller(&sc, Lang::C, &ControllerOptions::default()).is_ok());
    let e = codegen::controller(&three, Lang::C, &ControllerOptions::default()).unwrap_err();
    assert!(e.to_string().contains("no closed form"), "{e}");
    let bad_name = ControllerOptions {
        name: "2fast".into(),
        ..ControllerOptions::default()
    };
    assert!(codegen::controller(&sc, Lang::Python, &bad_name).is_err());
    for reserved in [
        "double", "fn", "def", "x", "p_k", "t12", "x3", "math", "sin", "len", "hypot", "signbit",
        "ctypes", "std", "cl_pow",
    ] {
        let opts = ControllerOptions {
            name: reserved.into(),
            ..ControllerOptions::default()
        };
        assert!(
            codegen::controller(&sc, Lang::C, &opts).is_err(),
            "{reserved}"
        );
    }
    // Header text with line breaks and @ stays in the comment.
    let mut odd = shipped("example1");
    odd.name = "rig @p3 @é\nsecond line".into();
    odd.switching = "x2 -\n 2".into();
    for lang in Lang::ALL {
        let code = codegen::controller(&odd, lang, &ControllerOptions::default()).unwrap();
        assert!(code.contains("rig @p3 @é second line"), "{code}");
    }
    sc.u_plus = Some(vec!["x1 +".into()]);
    assert!(codegen::controller(&sc, Lang::Rust, &ControllerOptions::default()).is_err());
}
