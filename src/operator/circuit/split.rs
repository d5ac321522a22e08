//! The circuit's forward pass for a log-sum-exp (+) (soft-max-plus) in split form:
//! each gate's weight v as e^(v/tau) = m 2^e (`semiring::split_exp`). A literal
//! takes one exp; a product multiplies mantissas and adds exponents; a sum aligns
//! its operands to the larger exponent and adds them, and the first operand's share
//! of the sum is its softmax weight, kept for `Circuit::backward_batch`. Sums and
//! products take no exp and no log, so the circuit costs about what max-plus's does
//! plus one exp per literal and step.

use super::{Circuit, Gate};
use crate::semiring::{align, normalize, split_exp, Semiring};
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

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
    /// batch rows (n values per slot).
    pub fn eval_batch_split<S: Semiring>(
        &self,
        s: &S,
        tau: f64,
        margin: f64,
        rows: &[f64],
        n: usize,
        out: SplitRows<'_>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.eval_split_avx2(s, tau, margin, rows, n, out) };
        }
        self.eval_split(s, tau, margin, rows, n, out)
    }

    /// `eval_split` compiled for AVX2 (`crate::simd_dispatch`).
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
    ) {
        self.eval_split(s, tau, margin, rows, n, out)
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
