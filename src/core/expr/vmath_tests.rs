//! The stated accuracy of `vmath` against libm: 10⁶ points per function on its domain
//! (uniform, log-spaced magnitudes and the hard cases of each reduction), and the special
//! values, which must match libm exactly.

use super::*;

/// Distance in units in the last place (0 for equal values, ±0 and NaN against NaN).
fn ulps(a: f64, b: f64) -> u64 {
    if a == b || (a.is_nan() && b.is_nan()) {
        return 0;
    }
    if a.is_nan() || b.is_nan() {
        return u64::MAX;
    }
    let ord = |x: f64| {
        let i = x.to_bits() as i64;
        if i < 0 { i64::MIN.wrapping_sub(i) } else { i }
    };
    ord(a).abs_diff(ord(b))
}

/// A small deterministic generator (splitmix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// ±10^e, e uniform in [lo, hi).
    fn log_spaced(&mut self, lo: f64, hi: f64) -> f64 {
        let v = 10f64.powf(self.uniform(lo, hi));
        if self.next() & 1 == 0 { v } else { -v }
    }
}

const N: usize = 1_000_000;

fn stated(name: &str) -> u64 {
    MAX_ULPS.iter().find(|(n, _)| *n == name).unwrap().1
}

/// The largest ulp error of `vector` against `libm` over `xs`, with the worst input.
fn worst(xs: &[f64], vector: fn(&[f64], &mut [f64]), libm: fn(f64) -> f64) -> (u64, f64) {
    let mut out = vec![0.0; xs.len()];
    // Odd chunk lengths exercise the loops' remainders.
    for (a, d) in xs.chunks(61).zip(out.chunks_mut(61)) {
        vector(a, d);
    }
    xs.iter()
        .zip(&out)
        .map(|(&x, &v)| (ulps(v, libm(x)), x))
        .fold((0, 0.0), |w, e| if e.0 > w.0 { e } else { w })
}

fn check(name: &str, xs: &[f64], vector: fn(&[f64], &mut [f64]), libm: fn(f64) -> f64) {
    assert!(xs.len() >= N);
    let (u, x) = worst(xs, vector, libm);
    eprintln!("{name}: max {u} ulp (at {x:e}) over {} points", xs.len());
    assert!(
        u <= stated(name),
        "{name}({x:e}): {u} ulp > {}",
        stated(name)
    );
}

/// Points for sin and cos: uniform near the origin and over the domain, log-spaced
/// magnitudes, and the doubles nearest to k·π/2 (the reduction's cancellations).
fn trig_points() -> Vec<f64> {
    let mut r = Rng(1);
    let mut xs = Vec::with_capacity(N + 4000);
    for i in 0..N {
        xs.push(match i % 4 {
            0 => r.uniform(-10.0, 10.0),
            1 => r.uniform(-TRIG_DOMAIN, TRIG_DOMAIN),
            2 => r.log_spaced(-300.0, 6.0),
            _ => r.uniform(-100.0, 100.0),
        });
    }
    for k in (1..1000).chain((1..1000).map(|k| k * 600)) {
        let x = k as f64 * std::f64::consts::FRAC_PI_2;
        xs.push(x);
        xs.push(f64::from_bits(x.to_bits() + 1));
        xs.push(f64::from_bits(x.to_bits() - 1));
        xs.push(-x);
    }
    xs
}

#[test]
fn sin_and_cos_are_within_their_stated_ulps_of_libm() {
    let xs = trig_points();
    check("sin", &xs, sin, f64::sin);
    check("cos", &xs, cos, f64::cos);
    // The fused pair gives the same values as the two alone.
    let (mut s, mut c, mut s1, mut c1) = (vec![0.0; 64], vec![0.0; 64], [0.0; 64], [0.0; 64]);
    for a in xs.chunks(64).take(2000) {
        let n = a.len();
        sin_cos(a, &mut s[..n], &mut c[..n]);
        super::sin(a, &mut s1[..n]);
        super::cos(a, &mut c1[..n]);
        assert_eq!(s[..n], s1[..n]);
        assert_eq!(c[..n], c1[..n]);
    }
}

#[test]
fn exp_is_within_its_stated_ulps_of_libm() {
    let mut r = Rng(2);
    let xs: Vec<f64> = (0..N)
        .map(|i| match i % 3 {
            0 => r.uniform(-EXP_DOMAIN, EXP_DOMAIN),
            1 => r.uniform(-5.0, 5.0),
            _ => r.log_spaced(-300.0, 2.85),
        })
        .collect();
    check("exp", &xs, exp, f64::exp);
}

#[test]
fn ln_is_within_its_stated_ulps_of_libm() {
    let mut r = Rng(3);
    let xs: Vec<f64> = (0..N)
        .map(|i| match i % 3 {
            // Any positive normal double: a random exponent and mantissa.
            0 => f64::from_bits((r.next() % (0x7fe0_0000_0000_0000 - (1 << 52))) + (1 << 52)),
            1 => r.uniform(0.0, 10.0).max(f64::MIN_POSITIVE),
            // Near 1, where ln is small.
            _ => 1.0 + r.log_spaced(-16.0, -0.5).max(-0.99),
        })
        .collect();
    check("ln", &xs, ln, f64::ln);
}

#[test]
fn tanh_is_within_its_stated_ulps_of_libm() {
    let mut r = Rng(4);
    let xs: Vec<f64> = (0..N)
        .map(|i| match i % 4 {
            0 => r.uniform(-25.0, 25.0),
            1 => r.uniform(-1.0, 1.0),
            2 => r.log_spaced(-300.0, 2.0),
            _ => r.uniform(0.6, 0.65),
        })
        .collect();
    check("tanh", &xs, tanh, f64::tanh);
}

#[test]
fn special_values_are_libm_s_own() {
    let specials = [
        0.0,
        -0.0,
        f64::NAN,
        -f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        1e-310,
        f64::MAX,
        f64::MIN,
        1.0,
        -1.0,
        TRIG_DOMAIN,
        -TRIG_DOMAIN,
        f64::from_bits(TRIG_DOMAIN.to_bits() + 1),
        EXP_DOMAIN,
        -EXP_DOMAIN,
        709.78,
        -745.2,
        -746.0,
        0.625,
        -0.625,
        20.0,
        1e300,
    ];
    type Pair = (&'static str, fn(&[f64], &mut [f64]), fn(f64) -> f64);
    let fs: [Pair; 5] = [
        ("sin", sin, f64::sin),
        ("cos", cos, f64::cos),
        ("exp", exp, f64::exp),
        ("ln", ln, f64::ln),
        ("tanh", tanh, f64::tanh),
    ];
    for (name, vector, libm) in fs {
        let mut out = vec![0.0; specials.len()];
        vector(&specials, &mut out);
        for (&x, &v) in specials.iter().zip(&out) {
            let want = libm(x);
            let exact = matches!(x.abs(), 0.0 | f64::INFINITY) || x.is_nan() || !x.is_finite();
            if exact || want == 0.0 || want.is_infinite() || want.is_nan() {
                assert!(
                    (v.is_nan() && want.is_nan()) || v.to_bits() == want.to_bits(),
                    "{name}({x:e}) = {v:e}, libm {want:e}"
                );
            } else {
                assert!(
                    ulps(v, want) <= stated(name),
                    "{name}({x:e}) = {v:e}, libm {want:e}"
                );
            }
        }
    }
}
