//! The circuit's forward pass for a log-sum-exp (+) (soft-max-plus) in split form:
//! each gate's weight v as e^(v/tau) = m 2^e (`semiring::split_exp`). A literal
//! takes one exp; a product multiplies mantissas and adds exponents; a sum aligns
//! its operands to the larger exponent and adds them, and the first operand's share
//! of the sum is its softmax weight, kept for `Circuit::backward_batch`. Sums and
//! products take no exp and no log.
//!
//! Where the literals of a trace are small against tau, every weight of every gate
//! is a normal float as e^(v/tau) itself (the circuit's degree bounds how far a
//! product can go), and the pass runs plain: products and sums of floats, the
//! exponents all 0, the same values to rounding at a third of the work.

use super::{Circuit, Gate};
use crate::semiring::{align, exp, normalize, split_exp, Semiring, SPLIT_LIMIT};
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

/// Past this, e^(degree L / tau) might leave the normal floats (e^(+-708)), with room
/// for sums of many products.
const PLAIN_RANGE: f64 = 600.0;

/// What `Circuit::eval_batch_split` did: whether it ran plain, and whether no gate
/// weight is 0~ anywhere (no literal is), so that the backward pass need not ask.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct SplitPass {
    pub plain: bool,
    pub zero_free: bool,
}

/// What `Circuit::backward_batch` reads of a split pass besides the mantissas.
#[derive(Clone, Copy)]
pub(crate) struct SoftAdjoint<'a> {
    pub sum_weights: &'a [f64],
    pub zero_free: bool,
}

/// Adds one gate's adjoint row `g` into its operands' rows, `ra` for the first and
/// `rb` for the second (`same`: one operand twice, whose row is `ra`), after a split
/// pass: a sum passes g w and g (1 - w), w its first operand's softmax weight, a
/// product g to both, and nothing where the gate's weight is 0~ (`value`, its
/// mantissa, is 0; a product's where an operand's is). `rows` are (weights, value,
/// first operand's value, second's), each this gate's step row.
#[inline(always)]
pub(super) fn soft_adjoint(
    sum: bool,
    same: bool,
    zero_free: bool,
    rows: (&[f64], &[f64], &[f64], &[f64]),
    g: &[f64],
    ra: &mut [f64],
    rb: &mut [f64],
) {
    let (w, value, va, vb) = rows;
    let n = g.len();
    let live = |t: usize| zero_free || if sum { value[t] != 0.0 } else { va[t] != 0.0 && vb[t] != 0.0 };
    match (sum, same) {
        (true, true) => (0..n).for_each(|t| ra[t] += if live(t) { g[t] * (w[t] + (1.0 - w[t])) } else { 0.0 }),
        (false, true) => (0..n).for_each(|t| ra[t] += if live(t) { g[t] * 2.0 } else { 0.0 }),
        (true, false) => {
            for t in 0..n {
                let (da, db) = if live(t) { (w[t], 1.0 - w[t]) } else { (0.0, 0.0) };
                ra[t] += g[t] * da;
                rb[t] += g[t] * db;
            }
        }
        (false, false) => {
            for t in 0..n {
                let d = if live(t) { 1.0 } else { 0.0 };
                ra[t] += g[t] * d;
                rb[t] += g[t] * d;
            }
        }
    }
}

/// Where `Circuit::eval_batch_split` writes, one row of n per gate each: the
/// mantissas (0 for 0~), the exponents, and for sum gates the first operand's
/// softmax weight.
pub(crate) struct SplitRows<'a> {
    pub mantissas: &'a mut [f64],
    pub exponents: &'a mut [f64],
    pub sum_weights: &'a mut [f64],
}

impl Circuit {
    /// Gate values at every step in split form, for a semiring whose (+) is a
    /// log-sum-exp at temperature `tau` and whose (x) is +; `rows` are the tape's
    /// batch rows (n values per slot). When the pass ran plain, the mantissa rows
    /// hold e^(v/tau) itself (a normal float) and the exponent rows are not written
    /// (they are 0).
    pub fn eval_batch_split<S: Semiring>(
        &self,
        s: &S,
        tau: f64,
        margin: f64,
        rows: &[f64],
        n: usize,
        out: SplitRows<'_>,
    ) -> SplitPass {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.eval_split_avx2(s, tau, margin, rows, n, out) };
        }
        self.eval_split_or_plain(s, tau, margin, rows, n, out)
    }

    /// `eval_split_or_plain` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_split_avx2<S: Semiring>(
        &self,
        s: &S,
        tau: f64,
        margin: f64,
        rows: &[f64],
        n: usize,
        out: SplitRows<'_>,
    ) -> SplitPass {
        self.eval_split_or_plain(s, tau, margin, rows, n, out)
    }

    #[inline(always)]
    fn eval_split_or_plain<S: Semiring>(
        &self,
        s: &S,
        tau: f64,
        margin: f64,
        rows: &[f64],
        n: usize,
        out: SplitRows<'_>,
    ) -> SplitPass {
        // The largest |literal weight| / tau of the trace (inf or NaN: not plain).
        let inverse = 1.0 / tau;
        let mut largest = 0.0f64;
        for g in &self.gates {
            if let Gate::Literal { slot, positive } = *g {
                let sign = if positive { 1.0 } else { -1.0 };
                let mu = &rows[slot.index() * n..(slot.index() + 1) * n];
                largest = mu.iter().fold(largest, |l, &v| {
                    let x = (s.literal(sign * v - margin) * inverse).abs();
                    if x > l || x.is_nan() {
                        x
                    } else {
                        l
                    }
                });
            }
        }
        let plain = largest * f64::from(self.degree) <= PLAIN_RANGE;
        if plain {
            self.eval_plain(s, inverse, margin, rows, n, out);
        } else {
            self.eval_split(s, tau, margin, rows, n, out);
        }
        // `split_exp` makes 0~ of a literal below -SPLIT_LIMIT only.
        SplitPass { plain, zero_free: largest <= SPLIT_LIMIT }
    }

    /// `eval_split` where every weight is a normal float: e^(v/tau) directly.
    #[inline(always)]
    fn eval_plain<S: Semiring>(&self, s: &S, inverse: f64, margin: f64, rows: &[f64], n: usize, out: SplitRows<'_>) {
        let SplitRows { mantissas: values, sum_weights, .. } = out;
        for (i, g) in self.gates.iter().enumerate() {
            let (before, rest) = values.split_at_mut(i * n);
            let out = &mut rest[..n];
            let row = |j: super::GateId| &before[j.index() * n..(j.index() + 1) * n];
            match *g {
                Gate::One => out.fill(1.0),
                Gate::Literal { slot, positive } => {
                    let mu = &rows[slot.index() * n..(slot.index() + 1) * n];
                    let sign = if positive { 1.0 } else { -1.0 };
                    for (o, &v) in out.iter_mut().zip(mu) {
                        *o = exp(s.literal(sign * v - margin) * inverse);
                    }
                }
                Gate::Sum(a, b) => {
                    let w_out = &mut sum_weights[i * n..(i + 1) * n];
                    for ((o, w), (&x, &y)) in out.iter_mut().zip(w_out.iter_mut()).zip(row(a).iter().zip(row(b))) {
                        let total = x + y;
                        *w = if total > 0.0 { x / total } else { 0.0 };
                        *o = total;
                    }
                }
                Gate::Product(a, b) => {
                    for (o, (&x, &y)) in out.iter_mut().zip(row(a).iter().zip(row(b))) {
                        *o = x * y;
                    }
                }
            }
        }
    }

    #[inline(always)]
    fn eval_split<S: Semiring>(&self, s: &S, tau: f64, margin: f64, rows: &[f64], n: usize, out: SplitRows<'_>) {
        let SplitRows { mantissas, exponents, sum_weights } = out;
        let inverse = 1.0 / tau;
        for (i, g) in self.gates.iter().enumerate() {
            let (m_before, m_rest) = mantissas.split_at_mut(i * n);
            let (e_before, e_rest) = exponents.split_at_mut(i * n);
            let (m_out, e_out) = (&mut m_rest[..n], &mut e_rest[..n]);
            let m_row = |j: super::GateId| &m_before[j.index() * n..(j.index() + 1) * n];
            let e_row = |j: super::GateId| &e_before[j.index() * n..(j.index() + 1) * n];
            match *g {
                Gate::One => {
                    m_out.fill(1.0);
                    e_out.fill(0.0);
                }
                Gate::Literal { slot, positive } => {
                    let mu = &rows[slot.index() * n..(slot.index() + 1) * n];
                    let sign = if positive { 1.0 } else { -1.0 };
                    for ((m, e), &v) in m_out.iter_mut().zip(e_out.iter_mut()).zip(mu) {
                        (*m, *e) = split_exp(s.literal(sign * v - margin) * inverse);
                    }
                }
                Gate::Sum(a, b) => {
                    let w_out = &mut sum_weights[i * n..(i + 1) * n];
                    let operands = m_row(a).iter().zip(e_row(a)).zip(m_row(b).iter().zip(e_row(b)));
                    let outs = m_out.iter_mut().zip(e_out.iter_mut()).zip(w_out.iter_mut());
                    for (((m, e), w), ((&ma, &ea), (&mb, &eb))) in outs.zip(operands) {
                        let top = if ea > eb { ea } else { eb };
                        let (x, y) = (align(ma, ea, top), align(mb, eb, top));
                        let total = x + y;
                        *w = if total > 0.0 { x / total } else { 0.0 };
                        (*m, *e) = normalize(total, top);
                    }
                }
                Gate::Product(a, b) => {
                    let operands = m_row(a).iter().zip(e_row(a)).zip(m_row(b).iter().zip(e_row(b)));
                    for ((m, e), ((&ma, &ea), (&mb, &eb))) in m_out.iter_mut().zip(e_out.iter_mut()).zip(operands) {
                        (*m, *e) = normalize(ma * mb, ea + eb);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::index::{Slot, SlotLiteral};
    use crate::semiring::{split_ln, SoftMaxPlus};

    /// (!p0 | !p1 | !p2 | !p3) & (p4 | !p5) over n steps of made-up slacks.
    fn circuit_and_rows(n: usize) -> (Circuit, super::super::GateId, Vec<f64>) {
        let lit = |slot: usize, positive: bool| SlotLiteral { slot: Slot::new(slot), positive };
        let mut cubes = Vec::new();
        for a in 0..4 {
            cubes.push(vec![lit(a, false), lit(4, true)]);
            cubes.push(vec![lit(a, false), lit(5, false)]);
        }
        let mut c = Circuit::default();
        let out = c.add_sum_of_products(&cubes);
        let rows = (0..6 * n).map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 3.0).collect();
        (c, out, rows)
    }

    /// The pass's gate rows as (mantissa, exponent) per gate and step, normalised,
    /// and its sum weights.
    fn pass(c: &Circuit, s: SoftMaxPlus, rows: &[f64], n: usize, plain: bool) -> (Vec<(f64, f64)>, Vec<f64>) {
        let g = c.gates.len() * n;
        let (mut m, mut e, mut w) = (vec![0.0; g], vec![0.0; g], vec![0.0; g]);
        let out = SplitRows { mantissas: &mut m, exponents: &mut e, sum_weights: &mut w };
        match plain {
            true => c.eval_plain(&s, 1.0 / s.tau, 0.0, rows, n, out),
            false => c.eval_split(&s, s.tau, 0.0, rows, n, out),
        }
        (m.iter().zip(&e).map(|(&m, &e)| normalize(m, if plain { 0.0 } else { e })).collect(), w)
    }

    /// Both passes compute the same mantissas and softmax weights to the bit
    /// (scaling by powers of two is exact for normal floats), equal to the log
    /// domain's weights, and the plain one is taken only where the literals are small
    /// against tau.
    #[test]
    fn the_plain_pass_is_the_split_pass_where_it_is_taken() {
        let n = 7;
        let (c, out, rows) = circuit_and_rows(n);
        let s = SoftMaxPlus { tau: 0.2 };
        let (plain, plain_w) = pass(&c, s, &rows, n, true);
        let (split, split_w) = pass(&c, s, &rows, n, false);
        assert_eq!(plain, split);
        assert_eq!(plain_w, split_w);
        let split: Vec<f64> = split.iter().map(|&(m, e)| s.tau * split_ln(m, e)).collect();
        for t in 0..n {
            let mut v = vec![0.0; c.gates.len()];
            let mu: Vec<f64> = (0..6).map(|k| rows[k * n + t]).collect();
            c.eval(&s, 0.0, &mu, &mut v);
            let x = split[out.index() * n + t];
            assert!((x - v[out.index()]).abs() <= 1e-12, "step {t}: {x} vs {}", v[out.index()]);
        }
        let run = |tau: f64| {
            let g = c.gates.len() * n;
            let (mut m, mut e, mut w) = (vec![0.0; g], vec![0.0; g], vec![0.0; g]);
            let out = SplitRows { mantissas: &mut m, exponents: &mut e, sum_weights: &mut w };
            c.eval_split_or_plain(&SoftMaxPlus { tau }, tau, 0.0, &rows, n, out).plain
        };
        // Literals of magnitude 1.5 at degree 2: plain up to 1.5 * 2 / tau = 600.
        assert!(run(0.2) && run(0.006));
        assert!(!run(0.004) && !run(1e-6));
    }

    /// A gate passes its adjoint to both operands by the kept weights, nothing
    /// where its weight is 0~, and the zero-free pass skips only that question.
    #[test]
    fn soft_adjoints_follow_the_weights_and_stop_at_zero() {
        let (w, g) = ([0.25, 0.5], [2.0, 4.0]);
        let (live, dead) = ([1.5, 1.0], [1.5, 0.0]);
        let run = |sum: bool, same: bool, zero_free: bool, value: &[f64; 2]| {
            let (mut ra, mut rb) = ([0.0; 2], [0.0; 2]);
            soft_adjoint(sum, same, zero_free, (&w, value, value, &live), &g, &mut ra, &mut rb);
            (ra, rb)
        };
        assert_eq!(run(true, false, false, &live), ([0.5, 2.0], [1.5, 2.0]));
        assert_eq!(run(true, false, false, &dead), ([0.5, 0.0], [1.5, 0.0]));
        assert_eq!(run(true, false, true, &live), run(true, false, false, &live));
        assert_eq!(run(false, false, false, &dead), ([2.0, 0.0], [2.0, 0.0]));
        assert_eq!(run(false, true, false, &live), ([4.0, 8.0], [0.0, 0.0]));
        assert_eq!(run(true, true, false, &dead), ([2.0, 0.0], [0.0, 0.0]));
    }
}
