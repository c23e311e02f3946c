//! Vectorisable sin, cos, exp, tanh and ln over slices, for the batch evaluator of maps.
//!
//! Each function is one branch-free kernel per lane (range reduction, then a minimax
//! polynomial or rational function: fdlibm's for sin, cos, exp and ln, Cephes' for tanh),
//! run over a slice so that LLVM's loop vectoriser turns it into f64×2 instructions (SSE2,
//! the x86_64 baseline; wasm `simd128` where the build enables it; f64×4 with AVX2 where
//! the build targets it). No fused multiply-add is used, so every target gives the same
//! bits. Lanes outside the stated domain
//! (and NaN, ±∞, zeros where the sign matters) are recomputed by libm in a second pass.
//!
//! Stated accuracy against libm (`f64::sin` …), each on its domain, checked by the tests
//! below on 10⁶ points per function plus edge cases ([`MAX_ULPS`]):
//!
//! | function | domain (others: libm) | max error vs libm |
//! |---|---|---|
//! | sin, cos | \|x\| ≤ 10⁶ | 2 ulp |
//! | exp | \|x\| ≤ 708 | 2 ulp |
//! | ln | positive normal finite x | 2 ulp |
//! | tanh | all finite x | 4 ulp |
//!
//! The point evaluator (`Program::eval_point`) and the certificate's interval arithmetic
//! never use these: they stay on libm.

// The coefficients are written as their sources publish them (more digits than an f64 holds).
#![allow(clippy::excessive_precision)]

/// The accuracy this module states: (function, max ulps against libm).
pub const MAX_ULPS: [(&str, u64); 5] = [("sin", 2), ("cos", 2), ("exp", 2), ("ln", 2), ("tanh", 4)];

/// Largest |x| for which sin and cos use the vector kernel.
pub const TRIG_DOMAIN: f64 = 1.0e6;
/// Largest |x| for which exp uses the vector kernel.
pub const EXP_DOMAIN: f64 = 708.0;

/// 1.5·2⁵²: adding it rounds to an integer held in the low mantissa bits.
const MAGIC: f64 = 6_755_399_441_055_744.0;

// π/2 in four parts (fdlibm's __rem_pio2): the first three of 33 bits each.
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;

// fdlibm's __kernel_sin and __kernel_cos on [−π/4, π/4].
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

// fdlibm's exp.
const INV_LN2: f64 = std::f64::consts::LOG2_E;
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
const P1: f64 = 1.666_666_666_666_660_190_37e-1;
const P2: f64 = -2.777_777_777_701_559_338_42e-3;
const P3: f64 = 6.613_756_321_437_934_361_17e-5;
const P4: f64 = -1.653_390_220_546_525_153_90e-6;
const P5: f64 = 4.138_136_797_057_238_460_39e-8;

// fdlibm's log.
const LG1: f64 = 6.666_666_666_666_735_130e-1;
const LG2: f64 = 3.999_999_999_940_941_908e-1;
const LG3: f64 = 2.857_142_874_366_239_149e-1;
const LG4: f64 = 2.222_219_843_214_978_396e-1;
const LG5: f64 = 1.818_357_216_161_805_012e-1;
const LG6: f64 = 1.531_383_769_920_937_332e-1;
const LG7: f64 = 1.479_819_860_511_658_591e-1;

// Cephes' tanh on |x| ≤ 0.625: x + x³·P(x²)/Q(x²).
const TP0: f64 = -9.643_991_794_250_522_386_28e-1;
const TP1: f64 = -9.928_772_310_019_185_865_64e1;
const TP2: f64 = -1.614_687_684_417_084_479_52e3;
const TQ0: f64 = 1.128_116_784_916_329_314_02e2;
const TQ1: f64 = 2.235_488_390_601_004_485_83e3;
const TQ2: f64 = 4.844_063_053_251_254_860_48e3;

/// `x` rounded to the nearest integer (ties to even) and that integer's low bits, for
/// |x| < 2⁵¹.
#[inline(always)]
fn round_magic(x: f64) -> (f64, i64) {
    let t = x + MAGIC;
    (
        t - MAGIC,
        (t.to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64),
    )
}

/// sin and cos of one lane, |x| ≤ [`TRIG_DOMAIN`].
#[inline(always)]
fn sin_cos_lane(x: f64) -> (f64, f64) {
    let (k, q) = round_magic(x * INV_PIO2);
    // x − k·π/2 as y0 + y1 (fdlibm's three-step medium case, unconditionally).
    let r0 = x - k * PIO2_1;
    let w0 = k * PIO2_2;
    let r1 = r0 - w0;
    // (The second step's tail is refined by the third: PIO2_3 + PIO2_3T.)
    let w2 = k * PIO2_3;
    let r2 = r1 - w2;
    let w3 = k * PIO2_3T - ((r1 - r2) - w2);
    let y0 = r2 - w3;
    let y1 = (r2 - y0) - w3;
    let z = y0 * y0;
    let v = z * y0;
    let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * S1);
    let w = z * z;
    let rc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_hz = 1.0 - hz;
    let c = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y0 * y1));
    // Quadrant q: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s); as selects and sign
    // flips so that the lanes stay branch-free.
    // Bit selects, not comparisons: SSE2 has no 64-bit integer compare.
    let odd = 0u64.wrapping_sub((q as u64) & 1);
    let (sb, cb, ncb) = (s.to_bits(), c.to_bits(), (-s).to_bits());
    let s1 = f64::from_bits((cb & odd) | (sb & !odd));
    let c1 = f64::from_bits((ncb & odd) | (cb & !odd));
    let flip = ((q as u64) & 2) << 62;
    (
        f64::from_bits(s1.to_bits() ^ flip),
        f64::from_bits(c1.to_bits() ^ flip),
    )
}

/// exp of one lane, |x| ≤ [`EXP_DOMAIN`].
#[inline(always)]
fn exp_lane(x: f64) -> f64 {
    let (k, ki) = round_magic(x * INV_LN2);
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 + (r * c / (2.0 - c) - lo + hi);
    y * f64::from_bits(((ki + 1023) as u64) << 52)
}

/// ln of one lane, x positive, normal and finite.
#[inline(always)]
fn ln_lane(x: f64) -> f64 {
    let bits = x.to_bits();
    // x = 2^k (1 + f) with √2/2 < 1 + f < √2.
    let hx = (bits >> 32) + (0x3ff0_0000 - 0x3fe6_a09e);
    let k = (hx >> 20) as i64 - 0x3ff;
    let hx = (hx & 0x000f_ffff) + 0x3fe6_a09e;
    let m = f64::from_bits((hx << 32) | (bits & 0xffff_ffff));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let dk = f64::from_bits(MAGIC.to_bits().wrapping_add(k as u64)) - MAGIC;
    s * (hfsq + t1 + t2) + dk * LN2_LO - hfsq + f + dk * LN2_HI
}

/// tanh of one lane, x finite (±∞ too: the large branch saturates).
#[inline(always)]
fn tanh_lane(x: f64) -> f64 {
    let a = x.abs();
    // Large: 1 − 2/(e^{2a} + 1); tanh(20) rounds to 1, so larger a are clamped there.
    let e = exp_lane(2.0 * a.min(20.0));
    let large = 1.0 - 2.0 / (e + 1.0);
    let s = a * a;
    let p = (TP0 * s + TP1) * s + TP2;
    let q = ((s + TQ0) * s + TQ1) * s + TQ2;
    let small = a + a * s * (p / q);
    let t = if a > 0.625 { large } else { small };
    t.copysign(x)
}

/// Recomputes by `f` the lanes of `out` whose input `keep` rejects.
#[inline(always)]
fn fix_up(a: &[f64], out: &mut [f64], keep: impl Fn(f64) -> bool, f: impl Fn(f64) -> f64) {
    // A branch-free scan first (it vectorises); lanes are revisited only if one is out.
    if a.iter().fold(true, |all, &x| all & keep(x)) {
        return;
    }
    for (o, &x) in out.iter_mut().zip(a) {
        if !keep(x) {
            *o = f(x);
        }
    }
}

#[inline(always)]
fn trig_ok(x: f64) -> bool {
    // Zero goes to libm for the sign of sin(−0).
    x.abs() <= TRIG_DOMAIN && x != 0.0
}

#[inline(always)]
fn exp_ok(x: f64) -> bool {
    x.abs() <= EXP_DOMAIN
}

#[inline(always)]
fn ln_ok(x: f64) -> bool {
    (f64::MIN_POSITIVE..=f64::MAX).contains(&x)
}

/// The kernels run over whole slices (a module, so that a second copy compiled with
/// `#[target_feature]` can be added where a target's dispatch allows it).
macro_rules! kernels {
    ($vis:vis mod $m:ident $(, $feat:literal)?) => {
        $vis mod $m {
            use super::*;

            $(#[target_feature(enable = $feat)])?
            pub fn sin_cos(a: &[f64], s: &mut [f64], c: &mut [f64]) {
                for ((s, c), &x) in s.iter_mut().zip(c.iter_mut()).zip(a) {
                    let x = if x.abs() <= TRIG_DOMAIN { x } else { 0.0 };
                    (*s, *c) = sin_cos_lane(x);
                }
            }

            $(#[target_feature(enable = $feat)])?
            pub fn sin(a: &[f64], d: &mut [f64]) {
                for (d, &x) in d.iter_mut().zip(a) {
                    let x = if x.abs() <= TRIG_DOMAIN { x } else { 0.0 };
                    *d = sin_cos_lane(x).0;
                }
            }

            $(#[target_feature(enable = $feat)])?
            pub fn cos(a: &[f64], d: &mut [f64]) {
                for (d, &x) in d.iter_mut().zip(a) {
                    let x = if x.abs() <= TRIG_DOMAIN { x } else { 0.0 };
                    *d = sin_cos_lane(x).1;
                }
            }

            $(#[target_feature(enable = $feat)])?
            pub fn exp(a: &[f64], d: &mut [f64]) {
                for (d, &x) in d.iter_mut().zip(a) {
                    let x = if x.abs() <= EXP_DOMAIN { x } else { 0.0 };
                    *d = exp_lane(x);
                }
            }

            $(#[target_feature(enable = $feat)])?
            pub fn ln(a: &[f64], d: &mut [f64]) {
                for (d, &x) in d.iter_mut().zip(a) {
                    let x = if ln_ok(x) { x } else { 1.0 };
                    *d = ln_lane(x);
                }
            }

            $(#[target_feature(enable = $feat)])?
            pub fn tanh(a: &[f64], d: &mut [f64]) {
                for (d, &x) in d.iter_mut().zip(a) {
                    *d = tanh_lane(x);
                }
            }
        }
    };
}

kernels!(mod base);

/// Calls the kernel (one body for every target: f64×2 with SSE2 natively, `simd128` on
/// wasm when the build enables it).
macro_rules! dispatch {
    ($f:ident($($arg:expr),*)) => {
        base::$f($($arg),*)
    };
}

/// `s[i] = sin(a[i])`, `c[i] = cos(a[i])` (see the module's accuracy table).
pub fn sin_cos(a: &[f64], s: &mut [f64], c: &mut [f64]) {
    dispatch!(sin_cos(a, s, c));
    fix_up(a, s, trig_ok, f64::sin);
    fix_up(a, c, |x| x.abs() <= TRIG_DOMAIN, f64::cos);
}

/// `d[i] = sin(a[i])`.
pub fn sin(a: &[f64], d: &mut [f64]) {
    dispatch!(sin(a, d));
    fix_up(a, d, trig_ok, f64::sin);
}

/// `d[i] = cos(a[i])`.
pub fn cos(a: &[f64], d: &mut [f64]) {
    dispatch!(cos(a, d));
    fix_up(a, d, |x| x.abs() <= TRIG_DOMAIN, f64::cos);
}

/// `d[i] = exp(a[i])`.
pub fn exp(a: &[f64], d: &mut [f64]) {
    dispatch!(exp(a, d));
    fix_up(a, d, exp_ok, f64::exp);
}

/// `d[i] = ln(a[i])`.
pub fn ln(a: &[f64], d: &mut [f64]) {
    dispatch!(ln(a, d));
    fix_up(a, d, ln_ok, f64::ln);
}

/// `d[i] = tanh(a[i])`.
pub fn tanh(a: &[f64], d: &mut [f64]) {
    dispatch!(tanh(a, d));
    fix_up(a, d, |x| !x.is_nan(), f64::tanh);
}

#[cfg(test)]
#[path = "vmath_tests.rs"]
mod tests;
