//! Semirings for automaton weights (docs/runtime.md).
//!
//! A weight lives in `f64` in every semiring here (0~ of the tropical ones is -inf).
//! Besides (+), (x), 0~ and 1~, a semiring states the partial derivatives of (+) and
//! (x), how a literal's slack becomes a weight (`literal`, with its derivative), and
//! its algebraic properties, so that an algorithm can refuse a semiring it is not
//! valid for. The operator requires (x) to be commutative: it reorders products when
//! it factors guards.
//!
//! Derivatives are the ones of the computation as written: for `max` the operand that
//! wins (the left one on a tie), for `min` likewise; every operation with a 0~ operand
//! that yields 0~ has a zero gradient, never NaN.
//!
//! A user-defined semiring implements the trait; for example the probability-like
//! semiring (max, x) over [0, 1] with literal weight `exp(min(v, 0))`:
//!
//! ```
//! use specc::semiring::Semiring;
//!
//! #[derive(Clone, Copy)]
//! struct MaxTimes;
//!
//! impl Semiring for MaxTimes {
//!     fn name(&self) -> &'static str { "max-times" }
//!     fn zero(&self) -> f64 { 0.0 }
//!     fn one(&self) -> f64 { 1.0 }
//!     fn add(&self, a: f64, b: f64) -> f64 { a.max(b) }
//!     fn mul(&self, a: f64, b: f64) -> f64 { a * b }
//!     fn d_add(&self, a: f64, b: f64) -> (f64, f64) { if a >= b { (1.0, 0.0) } else { (0.0, 1.0) } }
//!     fn d_mul(&self, a: f64, b: f64) -> (f64, f64) { (b, a) }
//!     fn literal(&self, slack: f64) -> f64 { slack.min(0.0).exp() }
//!     fn d_literal(&self, slack: f64) -> f64 { if slack < 0.0 { slack.exp() } else { 0.0 } }
//!     fn is_idempotent(&self) -> bool { true }
//! }
//!
//! let s = MaxTimes;
//! assert_eq!(s.mul(s.literal(-1.0), s.one()), (-1.0f64).exp());
//! ```

mod exp_log;

pub(crate) use exp_log::{align, exp, normalize, split_exp, split_ln, SPLIT_LIMIT, ZERO_EXPONENT};

/// A commutative semiring over `f64` with the derivatives the gradient needs.
pub trait Semiring: Copy + Send + Sync {
    /// The name semantics.md and the command line use.
    fn name(&self) -> &'static str;
    /// 0~, the identity of (+) and annihilator of (x).
    fn zero(&self) -> f64;
    /// 1~, the identity of (x).
    fn one(&self) -> f64;
    /// a (+) b.
    fn add(&self, a: f64, b: f64) -> f64;
    /// a (x) b.
    fn mul(&self, a: f64, b: f64) -> f64;
    /// (d(a (+) b)/da, d(a (+) b)/db).
    fn d_add(&self, a: f64, b: f64) -> (f64, f64);
    /// (d(a (x) b)/da, d(a (x) b)/db).
    fn d_mul(&self, a: f64, b: f64) -> (f64, f64);
    /// The weight of a literal whose slack is `slack` (mu - m for p, -mu - m for !p).
    fn literal(&self, slack: f64) -> f64;
    /// d literal(slack) / d slack.
    fn d_literal(&self, slack: f64) -> f64;
    /// Whether a (+) a = a; merging equivalent paths is sound only then.
    fn is_idempotent(&self) -> bool;
    /// Whether a (+) b is always a or b, the first on a tie, with derivative 1 for
    /// the one it is (unless both are 0~): `max`. The gradient then follows one
    /// operand of every sum, which the operator exploits.
    fn is_selective(&self) -> bool {
        false
    }
    /// `Some(tau)` when a (+) b = tau ln(e^(a/tau) + e^(b/tau)) and (x) = +, 0~ = -inf
    /// (soft-max-plus): the operator then keeps each weight v as e^(v/tau), a mantissa
    /// and a binary exponent, so its sums and products take no exp or log (one exp per
    /// literal, one log for the final weight), and keeps the softmax weights as the
    /// sums' derivatives. The value is the pairwise fold's up to a few ulp of
    /// e^(v/tau); `add` and `d_add` are not called on that path.
    fn log_sum_exp_temperature(&self) -> Option<f64> {
        None
    }
    /// Whether the weight of a trace is 1~ exactly when the automaton accepts it (at
    /// margin 0, away from predicate boundaries).
    fn decides_acceptance(&self) -> bool {
        self.is_idempotent()
    }
}

fn clip(v: f64) -> f64 {
    if v < 0.0 {
        v
    } else {
        0.0
    }
}

/// `max` without `f64::max`'s NaN handling: weights are never NaN. Written as
/// `a > b ? a : b` because that is exactly x86's `maxsd` (ties and NaN give `b`), one
/// instruction; `a >= b` differs from it on signed zeros and costs a compare-and-blend.
/// On a tie both operands are the same number, so the value is "the first" either way.
#[inline]
fn max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min` likewise: `a < b ? a : b` is `minsd`.
#[inline]
fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

fn d_clip(v: f64) -> f64 {
    if v < 0.0 {
        1.0
    } else {
        0.0
    }
}

fn argmax(a: f64, b: f64) -> (f64, f64) {
    if a == f64::NEG_INFINITY && b == f64::NEG_INFINITY {
        (0.0, 0.0)
    } else if a >= b {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    }
}

/// ({0, 1}, or, and, 0, 1): a literal weighs 1 iff its slack is >= 0.
#[derive(Clone, Copy, Debug, Default)]
pub struct Boolean;

impl Semiring for Boolean {
    fn name(&self) -> &'static str {
        "boolean"
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn one(&self) -> f64 {
        1.0
    }
    fn add(&self, a: f64, b: f64) -> f64 {
        max(a, b)
    }
    fn mul(&self, a: f64, b: f64) -> f64 {
        min(a, b)
    }
    fn d_add(&self, _: f64, _: f64) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn d_mul(&self, _: f64, _: f64) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn literal(&self, slack: f64) -> f64 {
        if slack >= 0.0 {
            1.0
        } else {
            0.0
        }
    }
    fn d_literal(&self, _: f64) -> f64 {
        0.0
    }
    fn is_idempotent(&self) -> bool {
        true
    }
}

/// ([-inf, 0], max, min, -inf, 0).
#[derive(Clone, Copy, Debug, Default)]
pub struct MaxMin;

impl Semiring for MaxMin {
    fn is_selective(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "max-min"
    }
    fn zero(&self) -> f64 {
        f64::NEG_INFINITY
    }
    fn one(&self) -> f64 {
        0.0
    }
    fn add(&self, a: f64, b: f64) -> f64 {
        max(a, b)
    }
    fn mul(&self, a: f64, b: f64) -> f64 {
        min(a, b)
    }
    fn d_add(&self, a: f64, b: f64) -> (f64, f64) {
        argmax(a, b)
    }
    fn d_mul(&self, a: f64, b: f64) -> (f64, f64) {
        if a == f64::NEG_INFINITY || b == f64::NEG_INFINITY {
            (0.0, 0.0)
        } else if a <= b {
            (1.0, 0.0)
        } else {
            (0.0, 1.0)
        }
    }
    fn literal(&self, slack: f64) -> f64 {
        clip(slack)
    }
    fn d_literal(&self, slack: f64) -> f64 {
        d_clip(slack)
    }
    fn is_idempotent(&self) -> bool {
        true
    }
}

/// ([-inf, 0], max, +, -inf, 0): the tropical semiring the paper recommends.
#[derive(Clone, Copy, Debug, Default)]
pub struct MaxPlus;

impl Semiring for MaxPlus {
    fn is_selective(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "max-plus"
    }
    fn zero(&self) -> f64 {
        f64::NEG_INFINITY
    }
    fn one(&self) -> f64 {
        0.0
    }
    fn add(&self, a: f64, b: f64) -> f64 {
        max(a, b)
    }
    fn mul(&self, a: f64, b: f64) -> f64 {
        a + b
    }
    fn d_add(&self, a: f64, b: f64) -> (f64, f64) {
        argmax(a, b)
    }
    fn d_mul(&self, a: f64, b: f64) -> (f64, f64) {
        if a == f64::NEG_INFINITY || b == f64::NEG_INFINITY {
            (0.0, 0.0)
        } else {
            (1.0, 1.0)
        }
    }
    fn literal(&self, slack: f64) -> f64 {
        clip(slack)
    }
    fn d_literal(&self, slack: f64) -> f64 {
        d_clip(slack)
    }
    fn is_idempotent(&self) -> bool {
        true
    }
}

/// The log semiring scaled by a temperature: a (+) b = tau log(e^(a/tau) + e^(b/tau)),
/// (x) = +. Smooth, not idempotent; tends to `MaxPlus` as tau -> 0.
#[derive(Clone, Copy, Debug)]
pub struct SoftMaxPlus {
    /// The temperature tau > 0.
    pub tau: f64,
}

impl Semiring for SoftMaxPlus {
    fn name(&self) -> &'static str {
        "soft-max-plus"
    }
    fn zero(&self) -> f64 {
        f64::NEG_INFINITY
    }
    fn one(&self) -> f64 {
        0.0
    }
    /// hi + tau ln(1 + e^((lo - hi) / tau)), without a branch, so that loops of it
    /// vectorise (`exp_log`): far apart, e^r is exactly 0 and the sum exactly hi.
    #[inline]
    fn add(&self, a: f64, b: f64) -> f64 {
        let (hi, lo) = (max(a, b), min(a, b));
        let sum = hi + self.tau * exp_log::ln_1p(exp_log::exp((lo - hi) * (1.0 / self.tau)));
        // Both 0~: lo - hi is NaN; the sum is 0~.
        if hi == f64::NEG_INFINITY {
            hi
        } else {
            sum
        }
    }
    fn mul(&self, a: f64, b: f64) -> f64 {
        a + b
    }
    /// The softmax weights, from the difference so that they stay finite: far apart,
    /// e^r is 0 or inf and the weights exactly 1 and 0; a 0~ operand weighs 0.
    #[inline]
    fn d_add(&self, a: f64, b: f64) -> (f64, f64) {
        let wa = 1.0 / (1.0 + exp_log::exp((b - a) * (1.0 / self.tau)));
        if a == f64::NEG_INFINITY && b == f64::NEG_INFINITY {
            (0.0, 0.0)
        } else {
            (wa, 1.0 - wa)
        }
    }
    fn d_mul(&self, a: f64, b: f64) -> (f64, f64) {
        MaxPlus.d_mul(a, b)
    }
    fn literal(&self, slack: f64) -> f64 {
        clip(slack)
    }
    fn d_literal(&self, slack: f64) -> f64 {
        d_clip(slack)
    }
    fn is_idempotent(&self) -> bool {
        false
    }
    fn log_sum_exp_temperature(&self) -> Option<f64> {
        Some(self.tau)
    }
}

/// The semirings of semantics.md by name, for command lines and scenario files.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SemiringName {
    /// `boolean`: [`Boolean`].
    Boolean,
    /// `max-min`: [`MaxMin`].
    MaxMin,
    /// `max-plus`: [`MaxPlus`].
    MaxPlus,
    /// `soft-max-plus`: [`SoftMaxPlus`], its temperature given apart.
    SoftMaxPlus,
}

impl SemiringName {
    /// Every name, in semantics.md's order.
    pub const ALL: [SemiringName; 4] =
        [SemiringName::Boolean, SemiringName::MaxMin, SemiringName::MaxPlus, SemiringName::SoftMaxPlus];

    /// The name as written.
    pub fn as_str(self) -> &'static str {
        match self {
            SemiringName::Boolean => "boolean",
            SemiringName::MaxMin => "max-min",
            SemiringName::MaxPlus => "max-plus",
            SemiringName::SoftMaxPlus => "soft-max-plus",
        }
    }

    /// The semiring a name means, if any.
    pub fn parse(s: &str) -> Option<SemiringName> {
        SemiringName::ALL.into_iter().find(|n| n.as_str() == s)
    }

    /// Runs `work` under the semiring of this name (`tau` is soft-max-plus's
    /// temperature): the one place a name becomes a type, so generic code is written
    /// once and monomorphised for each semiring.
    pub fn run<W: WithSemiring>(self, tau: f64, work: W) -> W::Output {
        match self {
            SemiringName::Boolean => work.run(Boolean),
            SemiringName::MaxMin => work.run(MaxMin),
            SemiringName::MaxPlus => work.run(MaxPlus),
            SemiringName::SoftMaxPlus => work.run(SoftMaxPlus { tau }),
        }
    }
}

impl std::str::FromStr for SemiringName {
    type Err = UnknownSemiring;

    /// The semiring a name means; the error lists the names there are.
    fn from_str(s: &str) -> Result<SemiringName, UnknownSemiring> {
        SemiringName::parse(s).ok_or_else(|| UnknownSemiring(s.to_string()))
    }
}

/// A semiring name that is none of [`SemiringName::ALL`]: the one message for the
/// command line, scenario files and Python.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownSemiring(String);

impl std::fmt::Display for UnknownSemiring {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = SemiringName::ALL.iter().map(|n| n.as_str()).collect();
        write!(f, "unknown semiring `{}`; the semirings are {}", self.0, names.join(", "))
    }
}

impl std::error::Error for UnknownSemiring {}

/// Work generic over the semiring, given one by [`SemiringName::run`]; a closure
/// cannot be generic, so the work is a value with a generic method.
pub trait WithSemiring {
    /// What the work returns.
    type Output;
    /// Does the work under `semiring`.
    fn run<S: Semiring>(self, semiring: S) -> Self::Output;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_an_unknown_one_lists_them() {
        for n in SemiringName::ALL {
            assert_eq!(n.as_str().parse::<SemiringName>(), Ok(n));
        }
        let e = "tropical".parse::<SemiringName>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown semiring `tropical`; the semirings are boolean, max-min, max-plus, soft-max-plus"
        );
    }

    fn check_laws<S: Semiring>(s: S, samples: &[f64]) {
        for &a in samples {
            assert_eq!(s.add(a, s.zero()), a, "{}: 0 is the identity of +", s.name());
            assert_eq!(s.mul(a, s.one()), a, "{}: 1 is the identity of x", s.name());
            assert_eq!(s.mul(a, s.zero()), s.zero(), "{}: 0 annihilates", s.name());
            for &b in samples {
                let (ab, ba) = (s.add(a, b), s.add(b, a));
                assert!(ab == ba || (ab - ba).abs() < 1e-12, "{}: + commutes", s.name());
                assert_eq!(s.mul(a, b), s.mul(b, a));
                for &c in samples {
                    let l = s.mul(a, s.add(b, c));
                    let r = s.add(s.mul(a, b), s.mul(a, c));
                    assert!(l == r || (l - r).abs() < 1e-12, "{}: x distributes over +: {l} vs {r}", s.name());
                }
            }
        }
    }

    #[test]
    fn the_four_semirings_obey_the_laws() {
        let samples = [f64::NEG_INFINITY, -3.5, -1.0, -0.25, 0.0];
        check_laws(MaxMin, &samples);
        check_laws(MaxPlus, &samples);
        check_laws(SoftMaxPlus { tau: 0.5 }, &samples);
        check_laws(Boolean, &[0.0, 1.0]);
    }

    #[test]
    fn soft_add_derivatives_match_finite_differences() {
        let s = SoftMaxPlus { tau: 0.3 };
        let (a, b, h) = (-0.4, -0.9, 1e-6);
        let (da, db) = s.d_add(a, b);
        assert!(((s.add(a + h, b) - s.add(a - h, b)) / (2.0 * h) - da).abs() < 1e-7);
        assert!(((s.add(a, b + h) - s.add(a, b - h)) / (2.0 * h) - db).abs() < 1e-7);
    }

    /// The branch-free sum agrees with the formula written over the standard
    /// library, and far apart it is the larger operand exactly.
    #[test]
    fn soft_add_is_the_formula_and_far_apart_the_larger_operand() {
        let s = SoftMaxPlus { tau: 0.05 };
        for gap in [0.0, 1e-9, 0.3, 1.0, 37.0, 700.0, 745.0, 745.13, 745.2, 745.3, 760.0, 1e6] {
            let (hi, lo) = (-0.3, -0.3 - gap * s.tau);
            let formula = hi + s.tau * ((lo - hi) / s.tau).exp().ln_1p();
            for sum in [s.add(hi, lo), s.add(lo, hi)] {
                assert!((sum - formula).abs() <= 2.0 * f64::EPSILON * formula.abs(), "gap {gap}: {sum} vs {formula}");
            }
            if gap >= 746.0 {
                assert_eq!(s.add(hi, lo), hi, "gap {gap}");
            }
        }
        for r in [-1e6, -745.3, -745.2, -745.0, -700.0, -1.0, 0.0, 2.5, 700.0, 709.7, 709.8, 709.9, 1e6] {
            let (a, b) = (-0.3, -0.3 + r * s.tau);
            let wa = 1.0 / (1.0 + ((b - a) / s.tau).exp());
            let (da, db) = s.d_add(a, b);
            assert!((da - wa).abs() <= 1e-15 && (db - (1.0 - wa)).abs() <= 1e-15, "r {r}: {da} {db} vs {wa}");
        }
        assert_eq!(s.d_add(-0.3, -1e9), (1.0, 0.0));
        assert_eq!(s.d_add(-1e9, -0.3), (0.0, 1.0));
        assert_eq!(s.d_add(f64::NEG_INFINITY, -0.3), (0.0, 1.0));
    }

    #[test]
    fn zero_operands_give_zero_gradients() {
        let z = f64::NEG_INFINITY;
        assert_eq!(MaxPlus.d_mul(z, -1.0), (0.0, 0.0));
        assert_eq!(SoftMaxPlus { tau: 1.0 }.d_add(z, z), (0.0, 0.0));
        assert_eq!(MaxMin.d_add(z, z), (0.0, 0.0));
        assert!(!SoftMaxPlus { tau: 1.0 }.add(z, z).is_nan());
    }
}
