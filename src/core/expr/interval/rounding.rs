//! Outward rounding of single operations: a result's float moved by an ulp only when it was
//! inexact (the exact error from TwoSum or FMA), relative margins for libm's functions and
//! integer powers.

/// How many ulps transcendental functions are widened by.
pub(super) const TRANSCENDENTAL_ULPS: u32 = 4;

pub(super) fn down(v: f64) -> f64 {
    if v.is_nan() {
        f64::NEG_INFINITY
    } else {
        v.next_down()
    }
}

pub(super) fn up(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v.next_up()
    }
}

/// |p| below this may have lost bits to underflow: FMA's residual is no longer exact.
pub(super) const EXACT_RESIDUAL_MIN: f64 = 1e-290;

/// The float nearest the exact value `v + err` (where `err` is the exact rounding error
/// of `v`), rounded towards −∞ (`down`) or +∞.
pub(super) fn directed(v: f64, err: f64, toward_down: bool) -> f64 {
    if err.is_nan() {
        return if toward_down { down(v) } else { up(v) };
    }
    if toward_down {
        if err < 0.0 { v.next_down() } else { v }
    } else if err > 0.0 {
        v.next_up()
    } else {
        v
    }
}

/// a + b rounded towards −∞ (`toward_down`) or +∞: exact when the float sum is.
pub(super) fn add_dir(a: f64, b: f64, toward_down: bool) -> f64 {
    let s = a + b;
    if !(a.is_finite() && b.is_finite()) {
        return s;
    }
    if s.is_infinite() {
        // Overflow: the exact sum is finite.
        return if toward_down == (s > 0.0) {
            s.signum() * f64::MAX
        } else {
            s
        };
    }
    // TwoSum: a + b = s + err exactly.
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    directed(s, err, toward_down)
}

/// a · b rounded towards −∞ or +∞: exact when the float product is.
pub(super) fn mul_dir(a: f64, b: f64, toward_down: bool) -> f64 {
    let (lo, hi) = mul_both(a, b);
    if toward_down { lo } else { hi }
}

/// |a|, |b| in [2⁻⁴⁵⁰, 2⁴⁵⁰]: Dekker's product is exact there (no split overflows, every
/// partial product is a float).
const DEKKER_MIN: f64 = 3.5e-136;
const DEKKER_MAX: f64 = 2.9e135;

/// The exact rounding error of p = fl(a · b) (a · b = p + err), for |p| ≥
/// [`EXACT_RESIDUAL_MIN`] and a, b finite: Dekker's product (Veltkamp's split) where both
/// factors are in its exact range, FMA otherwise.
fn product_error(a: f64, b: f64, p: f64) -> f64 {
    let in_range = |v: f64| (DEKKER_MIN..=DEKKER_MAX).contains(&v.abs());
    if !(in_range(a) && in_range(b)) {
        return a.mul_add(b, -p);
    }
    const SPLIT: f64 = 134_217_729.0; // 2^27 + 1
    let split = |v: f64| {
        let c = SPLIT * v;
        let hi = c - (c - v);
        (hi, v - hi)
    };
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    ((ah * bh - p) + ah * bl + al * bh) + al * bl
}

/// a · b rounded towards −∞ and towards +∞ (the pair [`mul_dir`] gives), from one product
/// and one exact error.
pub(super) fn mul_both(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || b == 0.0 {
        return (0.0, 0.0);
    }
    let p = a * b;
    if !(a.is_finite() && b.is_finite()) {
        return (p, p);
    }
    if p.is_infinite() {
        let big = p.signum() * f64::MAX;
        return if p > 0.0 { (big, p) } else { (p, big) };
    }
    if p.abs() < EXACT_RESIDUAL_MIN {
        return (down(p), up(p));
    }
    let err = product_error(a, b, p);
    (directed(p, err, true), directed(p, err, false))
}

/// a / b rounded towards −∞ or +∞ (b ≠ 0): exact when the float quotient is.
pub(super) fn div_dir(a: f64, b: f64, toward_down: bool) -> f64 {
    let q = a / b;
    if a == 0.0 && b != 0.0 {
        return 0.0;
    }
    if !(a.is_finite() && b.is_finite()) || q == 0.0 {
        return if toward_down { down(q) } else { up(q) };
    }
    if q.is_infinite() {
        return if toward_down == (q > 0.0) {
            q.signum() * f64::MAX
        } else {
            q
        };
    }
    if q.abs() < EXACT_RESIDUAL_MIN || (q * b).abs() < EXACT_RESIDUAL_MIN {
        return if toward_down { down(q) } else { up(q) };
    }
    // a − q b exactly; the true quotient is q + r / b.
    let r = (-q).mul_add(b, a);
    let err = if r == 0.0 { 0.0 } else { r * b.signum() };
    directed(q, err, toward_down)
}

/// v^k (k ≥ 1) rounded towards −∞ or +∞: repeated directed multiplication of |v| (monotone
/// on [0, ∞), so each rounding keeps the bound), the sign restored for odd k. Exact when every
/// product is.
pub(super) fn pow_dir(v: f64, k: i32, toward_down: bool) -> f64 {
    if v.is_nan() {
        return if toward_down {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
    }
    if v < 0.0 {
        return if k % 2 == 0 {
            pow_dir(-v, k, toward_down)
        } else {
            -pow_dir(-v, k, !toward_down)
        };
    }
    if k > 64 {
        // Long products: the libm power with a relative margin.
        let p = v.powi(k);
        let margin = 2.0 * k as f64 + 2.0;
        return if toward_down {
            down_rel(p, margin).max(0.0)
        } else {
            up_rel(p, margin)
        };
    }
    let mut acc = v;
    for _ in 1..k {
        acc = mul_dir(acc, v, toward_down);
    }
    acc
}

pub(super) fn down_n(mut v: f64, n: u32) -> f64 {
    for _ in 0..n {
        v = down(v);
    }
    v
}

pub(super) fn up_n(mut v: f64, n: u32) -> f64 {
    for _ in 0..n {
        v = up(v);
    }
    v
}

/// v − |v|·k·ε − tiny: a lower bound for a result computed with relative error ≤ k ε.
fn down_rel(v: f64, k: f64) -> f64 {
    down(v - v.abs() * k * f64::EPSILON - f64::MIN_POSITIVE)
}

fn up_rel(v: f64, k: f64) -> f64 {
    up(v + v.abs() * k * f64::EPSILON + f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dekker's error and FMA's agree wherever the former is used.
    #[test]
    fn the_product_error_is_fmas() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..200_000 {
            let m = |r: u64| (r >> 11) as f64 / (1u64 << 53) as f64 + 0.5;
            let (ra, rb) = (next(), next());
            let ea = (ra % 900) as i32 - 450;
            let eb = (rb % 900) as i32 - 450;
            let sa = if ra & 1 == 0 { 1.0 } else { -1.0 };
            let a = sa * m(next()) * 2f64.powi(ea);
            let b = m(next()) * 2f64.powi(eb);
            let p = a * b;
            if p.abs() < EXACT_RESIDUAL_MIN || !p.is_finite() {
                continue;
            }
            assert_eq!(product_error(a, b, p), a.mul_add(b, -p), "{a:e} · {b:e}");
            let (lo, hi) = mul_both(a, b);
            assert!(lo <= p && p <= hi && (lo == hi) == (a.mul_add(b, -p) == 0.0));
        }
    }
}
