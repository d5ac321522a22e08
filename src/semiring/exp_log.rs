//! `exp` and `ln_1p` for soft-max-plus, written so that a loop over them vectorises.
//!
//! libm's functions are calls with branches inside, so a loop of soft sums runs one
//! value at a time whatever the CPU offers. These are straight-line f64 and u64
//! arithmetic (no table, no branch, no call, no float-to-int conversion the baseline
//! x86-64 lacks): inlined into a loop over lanes or time, the compiler turns them
//! into vector instructions, and a scalar call computes the same bits as each lane.
//! Accuracy: within 2 ulp of the correctly rounded value on the ranges soft-max-plus
//! uses (the tests measure it against the standard library).

/// 1.5 * 2^52: adding it rounds a float below 2^51 in magnitude to an integer, which
/// then sits in the low bits of the sum's representation.
const ROUND: f64 = 6_755_399_441_055_744.0;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// ln 2 split so that k * LN2_HI is exact for |k| < 2^11 (fdlibm's constants).
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// Taylor coefficients 1/j! for j = 2..=13: on |r| <= ln(2)/2 the remainder is below
/// 5e-18, under a tenth of an ulp.
const EXP_COEFFICIENTS: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// e^x: 0 below -745.2, +inf above 709.8, NaN for NaN, as the standard library.
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    // Clamped so that the exponent arithmetic below stays in range; outside, the
    // result is 0 or inf either way. NaN passes through and makes the result NaN.
    let (p, k) = reduced_exp(x.clamp(-746.0, 710.0));
    // 2^k in two factors, each a normal number for k in [-1077, 1025]: the result
    // may be subnormal or overflow, the factors never. The halves are split in
    // floating point because x86 has no vector arithmetic shift of 64-bit integers.
    let half = (k * 0.5 + ROUND) - ROUND;
    p * power_of_two(half) * power_of_two(k - half)
}

/// e^x = p 2^k with k the integer nearest x / ln 2 and p = e^r, |r| <= ln(2)/2, for
/// |x| < 2^50 (k must fit the rounding trick).
#[inline(always)]
fn reduced_exp(x: f64) -> (f64, f64) {
    let k = (x * LOG2_E + ROUND) - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    // sum_j c_j r^j as its even and odd halves in r^2: two chains half as long,
    // which the CPU runs side by side.
    let r2 = r * r;
    let (mut even, mut odd) = (EXP_COEFFICIENTS[10], EXP_COEFFICIENTS[11]);
    for j in (0..5).rev() {
        even = even * r2 + EXP_COEFFICIENTS[2 * j];
        odd = odd * r2 + EXP_COEFFICIENTS[2 * j + 1];
    }
    (1.0 + r * (1.0 + r * (even + r * odd)), k)
}

/// The exponent 0 is kept with in split form (below): aligned to any other value's
/// exponent it scales to 0, and sums of a few of them stay finite.
pub(crate) const ZERO_EXPONENT: f64 = -4_611_686_018_427_387_904.0;

/// Past this |x|, `split_exp` saturates: e^x is 0 (or a value no sum can reach).
pub(crate) const SPLIT_LIMIT: f64 = 1e15;

/// e^x in split form (m, e), e^x = m 2^e with m in [1, 2) and e an integer-valued
/// float: the range of e^x is that of e, so nothing under- or overflows where e^x as
/// one float would (e^(v / tau) at tau = 1e-6). 0 for x = -inf is (0, `ZERO_EXPONENT`).
/// Accuracy: m within 2 ulp of e^(x - e ln 2) for |x| < 2^11; beyond, r loses
/// |x| 2^-53 absolutely, which is v's own rounding once multiplied back by tau.
#[inline(always)]
pub(crate) fn split_exp(x: f64) -> (f64, f64) {
    let (p, k) = reduced_exp(x.clamp(-SPLIT_LIMIT, SPLIT_LIMIT));
    let (m, e) = normalize(p, k);
    if x < -SPLIT_LIMIT {
        (0.0, ZERO_EXPONENT)
    } else {
        (m, e)
    }
}

/// The bits of the mantissa field, and of 1.0.
const MANTISSA_BITS: u64 = (1 << 52) - 1;
const ONE_BITS: u64 = 0x3ff0_0000_0000_0000;

/// m 2^e with its mantissa brought into [1, 2), for m = 0 or m normal (what the
/// split arithmetic makes; never subnormal); NaN and inf pass through.
#[inline(always)]
pub(crate) fn normalize(m: f64, e: f64) -> (f64, f64) {
    let bits = m.to_bits();
    // m >= 0: the top bits are the biased exponent alone, which the rounding trick
    // turns into a float without a conversion instruction.
    let k = f64::from_bits(ROUND.to_bits().wrapping_add(bits >> 52)) - (ROUND + 1023.0);
    let mantissa = f64::from_bits((bits & MANTISSA_BITS) | ONE_BITS);
    if m == 0.0 {
        (0.0, ZERO_EXPONENT)
    } else if m.is_finite() {
        (mantissa, e + k)
    } else {
        (m, e)
    }
}

/// m 2^(e - to) for an exponent e <= to (both integer-valued): a term brought to the
/// scale of the largest of its sum. 0 where it lies below 2^-1022 of it, beyond what
/// a sum with it can show.
#[inline(always)]
pub(crate) fn align(m: f64, e: f64, to: f64) -> f64 {
    let d = e - to;
    let scaled = m * power_of_two(d.max(-1022.0));
    if d < -1022.0 {
        0.0
    } else {
        scaled
    }
}

/// ln(m 2^e) for m in [1, 2): -inf for 0.
#[inline(always)]
pub(crate) fn split_ln(m: f64, e: f64) -> f64 {
    let v = (e * LN2_HI + ln_1p(m - 1.0)) + e * LN2_LO;
    if m == 0.0 {
        f64::NEG_INFINITY
    } else {
        v
    }
}

/// 2^e for an integer-valued e in [-1022, 1023], built from its bits.
#[inline(always)]
fn power_of_two(e: f64) -> f64 {
    // e + ROUND holds e, two's complement, in the low bits of its representation.
    let e = (e + ROUND).to_bits().wrapping_sub(ROUND.to_bits());
    f64::from_bits(e.wrapping_add(1023) << 52)
}

/// sqrt(1/2)'s bits: mantissas are normalised into [sqrt(1/2), sqrt(2)).
const SQRT_HALF_BITS: u64 = 0x3fe6_a09e_667f_3bcd;

/// 2 / (2j + 1) for j = 1..=11: with s = (f - 1) / (f + 1), |s| <= 0.1716,
/// ln f = 2s + s R(s^2), R(z) = sum_j c_j z^j; the remainder is below 1e-18 relative.
const LN_COEFFICIENTS: [f64; 11] = [
    2.0 / 3.0,
    2.0 / 5.0,
    2.0 / 7.0,
    2.0 / 9.0,
    2.0 / 11.0,
    2.0 / 13.0,
    2.0 / 15.0,
    2.0 / 17.0,
    2.0 / 19.0,
    2.0 / 21.0,
    2.0 / 23.0,
];

/// ln(1 + z) for z in [0, 2^1000], where soft-max-plus calls it (z = e^r, r <= 0).
#[inline(always)]
pub(crate) fn ln_1p(z: f64) -> f64 {
    let u = 1.0 + z;
    // u = 2^k f with f in [sqrt(1/2), sqrt(2)).
    // u >= 1 here, so the offset is not negative and a logical shift gives k.
    let k = u.to_bits().wrapping_sub(SQRT_HALF_BITS) >> 52;
    let f = f64::from_bits(u.to_bits().wrapping_sub(k << 52));
    let k = f64::from_bits(ROUND.to_bits().wrapping_add(k)) - ROUND;
    // fdlibm's arrangement: f - 1 is exact, and ln f = (f - 1) - h + s (h + R) with
    // h = (f - 1)^2 / 2 keeps the rounding of s out of the leading terms.
    let fm = f - 1.0;
    let h = 0.5 * fm * fm;
    let s = fm / (2.0 + fm);
    let z2 = s * s;
    let z4 = z2 * z2;
    let (mut even, mut odd) = (LN_COEFFICIENTS[10], LN_COEFFICIENTS[9]);
    for j in (0..5).rev() {
        even = even * z4 + LN_COEFFICIENTS[2 * j];
        if j > 0 {
            odd = odd * z4 + LN_COEFFICIENTS[2 * j - 1];
        }
    }
    let r = z2 * (even + z2 * odd);
    // What rounding 1 + z lost, to first order: ln(1 + z) = ln u + (z - (u - 1)) / u.
    let lost = (z - (u - 1.0)) / u;
    k * LN2_HI - ((h - (s * (h + r) + (k * LN2_LO + lost))) - fm)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite floats of one sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn exp_is_within_two_ulp_of_the_standard_library() {
        let mut worst = 0;
        let mut x = -745.0;
        while x < 709.7 {
            let (ours, std) = (exp(x), x.exp());
            if std >= f64::MIN_POSITIVE {
                worst = worst.max(ulps(ours, std));
            } else {
                // Subnormal: the absolute error is what a subnormal can show.
                assert!((ours - std).abs() <= 2.0 * 4.9e-324, "exp({x}) = {ours}, std {std}");
            }
            x += 0.012_345_678_9;
        }
        for x in [-1e-300, -1e-10, -0.5, 0.0, 1e-10, 0.346_573_590_279_972_6, -0.346_573_590_279_972_6] {
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        assert!(worst <= 2, "worst error {worst} ulp");
    }

    #[test]
    fn exp_saturates_as_the_standard_library() {
        for x in [f64::NEG_INFINITY, -1e308, -746.0, -745.2] {
            assert_eq!(exp(x), 0.0, "exp({x})");
        }
        for x in [f64::INFINITY, 1e308, 710.0] {
            assert_eq!(exp(x), f64::INFINITY, "exp({x})");
        }
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn split_exp_is_exp_with_the_exponent_apart() {
        let mut x = -745.0;
        while x < 709.0 {
            let (m, e) = split_exp(x);
            assert!((1.0..2.0).contains(&m), "x {x}: mantissa {m}");
            let whole = m * 2f64.powi(e as i32);
            if whole >= f64::MIN_POSITIVE {
                assert!(ulps(whole, x.exp()) <= 2, "x {x}: {whole} vs {}", x.exp());
            }
            // Back to x through the logarithm, to x's own rounding.
            let back = split_ln(m, e);
            assert!((back - x).abs() <= 4.0 * f64::EPSILON * x.abs().max(1.0), "x {x}: ln gives {back}");
            x += 0.098_765_432_1;
        }
        // Far beyond one float's range: e^(-1e6) and e^(1e6) keep their logarithm.
        for x in [-1e6, -123_456.7, 98_765.4, 1e6] {
            let (m, e) = split_exp(x);
            assert!((split_ln(m, e) - x).abs() <= 1e-15 * x.abs(), "x {x}");
        }
        assert_eq!(split_exp(f64::NEG_INFINITY), (0.0, ZERO_EXPONENT));
        assert_eq!(split_ln(0.0, ZERO_EXPONENT), f64::NEG_INFINITY);
        assert_eq!(split_exp(0.0), (1.0, 0.0));
    }

    #[test]
    fn split_sums_align_and_normalise() {
        assert_eq!(normalize(6.0, 3.0), (1.5, 5.0));
        assert_eq!(normalize(0.75, 0.0), (1.5, -1.0));
        assert_eq!(normalize(0.0, 7.0), (0.0, ZERO_EXPONENT));
        assert!(normalize(f64::NAN, 1.0).0.is_nan());
        assert_eq!(align(1.5, -3.0, 0.0), 1.5 / 8.0);
        assert_eq!(align(1.5, -1023.0, 0.0), 0.0);
        assert_eq!(align(1.0, -1022.0, 0.0), f64::MIN_POSITIVE);
        assert_eq!(align(0.0, ZERO_EXPONENT, 12.0), 0.0);
        assert_eq!(align(0.0, ZERO_EXPONENT, ZERO_EXPONENT), 0.0);
    }

    #[test]
    fn ln_1p_is_within_two_ulp_of_the_standard_library() {
        let mut worst = 0;
        let mut z = 0.0;
        while z <= 1.0 {
            if z > 0.0 {
                worst = worst.max(ulps(ln_1p(z), z.ln_1p()));
            }
            z += 0.000_123_456_7;
        }
        for z in [1e-300, 1e-20, 1e-16, 2.2e-16, 1e-8, 0.414, 0.4143, 3.0, 1e10, 1e300] {
            worst = worst.max(ulps(ln_1p(z), z.ln_1p()));
        }
        assert!(worst <= 2, "worst error {worst} ulp");
        assert_eq!(ln_1p(0.0), 0.0);
    }
}
