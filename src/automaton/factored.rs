//! Guards kept factored: an and/or tree over literals that equals the guard on every
//! letter of the alphabet S (docs/compiler.md section 5). The compiler keeps
//! a guard so when its Blake form would be too large to list ("outside n boxes" is a
//! product of n sums of 4 literals, 4^n products expanded); the tree is weighed as it
//! stands, (x) at each `And`, (+) at each `Or`, which by distributivity equals the
//! weight of its full expansion in every semiring.

use super::{Cube, Literal};

/// An and/or tree over literals. `And(vec![])` is `true`, `Or(vec![])` is `false`;
/// the compiler writes neither inside a larger tree, and never an `And` directly
/// inside an `And` (nor an `Or` inside an `Or`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Factored {
    /// `p_var` or `!p_var`.
    Literal(Literal),
    /// All of the operands.
    And(Vec<Factored>),
    /// Any of the operands.
    Or(Vec<Factored>),
}

impl Factored {
    /// Whether the tree holds for the truth values `letter(i)` of the predicates.
    pub fn holds(&self, letter: &dyn Fn(usize) -> bool) -> bool {
        match self {
            Factored::Literal(l) => letter(l.var as usize) == l.positive,
            Factored::And(parts) => parts.iter().all(|p| p.holds(letter)),
            Factored::Or(parts) => parts.iter().any(|p| p.holds(letter)),
        }
    }

    /// How many literals the tree holds: its size in listings, and the work of
    /// weighing it.
    pub fn literals(&self) -> usize {
        match self {
            Factored::Literal(_) => 1,
            Factored::And(parts) | Factored::Or(parts) => parts.iter().map(Factored::literals).sum(),
        }
    }

    /// A product of the tree's expansion that holds on `letter`, if the tree does:
    /// at each `Or` the first operand that holds, at each `And` every operand. What
    /// `monitor --explain` names as the reason a step moved.
    pub fn product_holding(&self, letter: &dyn Fn(usize) -> bool) -> Option<Cube> {
        let mut cube = Vec::new();
        self.collect_holding(letter, &mut cube).then(|| {
            cube.sort();
            cube.dedup();
            cube
        })
    }

    fn collect_holding(&self, letter: &dyn Fn(usize) -> bool, cube: &mut Cube) -> bool {
        match self {
            Factored::Literal(l) => {
                cube.push(*l);
                letter(l.var as usize) == l.positive
            }
            Factored::And(parts) => parts.iter().all(|p| p.collect_holding(letter, cube)),
            Factored::Or(parts) => parts.iter().any(|p| {
                let mark = cube.len();
                let held = p.collect_holding(letter, cube);
                if !held {
                    cube.truncate(mark);
                }
                held
            }),
        }
    }

    /// Up to `limit` consistent products of the tree's expansion (no literal beside its
    /// negation), in the order the tree lists its operands: a sample of the guard for
    /// those that search inside it (the guided planner's waypoints), never the whole
    /// expansion.
    pub fn some_products(&self, limit: usize) -> Vec<Cube> {
        let mut out = Vec::new();
        if limit > 0 {
            let mut expand = Expansion { limit, out: &mut out, visits: 0 };
            expand.products(&mut vec![self], &mut Vec::new());
        }
        out
    }

    /// The tree as text: literals through `literal`, `&` binding tighter than `|`,
    /// parentheses where an `Or` sits inside an `And`.
    pub fn text(&self, literal: &dyn Fn(Literal) -> String) -> String {
        match self {
            Factored::Literal(l) => literal(*l),
            Factored::And(parts) if parts.is_empty() => "true".into(),
            Factored::Or(parts) if parts.is_empty() => "false".into(),
            Factored::And(parts) => parts
                .iter()
                .map(|p| match p {
                    Factored::Or(inner) if inner.len() > 1 => format!("({})", p.text(literal)),
                    _ => p.text(literal),
                })
                .collect::<Vec<_>>()
                .join(" & "),
            Factored::Or(parts) => parts.iter().map(|p| p.text(literal)).collect::<Vec<_>>().join(" | "),
        }
    }
}

/// The depth-first walk of `some_products`: `pending` are the operands of the
/// product being built still to expand, `cube` its literals so far.
struct Expansion<'a> {
    limit: usize,
    out: &'a mut Vec<Cube>,
    /// Steps taken: bounds the walk where most branches contradict themselves.
    visits: usize,
}

impl Expansion<'_> {
    const MAX_VISITS: usize = 100_000;

    fn products(&mut self, pending: &mut Vec<&Factored>, cube: &mut Cube) {
        self.visits += 1;
        if self.out.len() >= self.limit || self.visits > Self::MAX_VISITS {
            return;
        }
        let Some(next) = pending.pop() else {
            let mut c = cube.clone();
            c.sort();
            c.dedup();
            self.out.push(c);
            return;
        };
        match next {
            Factored::Literal(l) => {
                if !cube.iter().any(|c| c.var == l.var && c.positive != l.positive) {
                    cube.push(*l);
                    self.products(pending, cube);
                    cube.pop();
                }
            }
            Factored::And(parts) => {
                let mark = pending.len();
                pending.extend(parts.iter().rev());
                self.products(pending, cube);
                pending.truncate(mark);
            }
            Factored::Or(parts) => {
                for p in parts {
                    pending.push(p);
                    self.products(pending, cube);
                    pending.pop();
                }
            }
        }
        pending.push(next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lit(var: u32, positive: bool) -> Factored {
        Factored::Literal(Literal { var, positive })
    }

    /// `!(p0 & p1) & !(p2 & p3)` as a product of sums.
    fn outside_two() -> Factored {
        Factored::And(vec![
            Factored::Or(vec![lit(0, false), lit(1, false)]),
            Factored::Or(vec![lit(2, false), lit(3, false)]),
        ])
    }

    #[test]
    fn holds_as_the_boolean_tree_reads() {
        let t = outside_two();
        for letter in 0..16u32 {
            let v = |i: usize| letter >> i & 1 == 1;
            assert_eq!(t.holds(&v), !(v(0) && v(1) || v(2) && v(3)), "{letter:#06b}");
        }
        assert!(Factored::And(vec![]).holds(&|_| false));
        assert!(!Factored::Or(vec![]).holds(&|_| true));
    }

    #[test]
    fn the_expansion_sample_is_consistent_and_bounded() {
        let t = Factored::And(vec![lit(0, true), Factored::Or(vec![lit(0, false), lit(1, false)]), outside_two()]);
        let all = t.some_products(100);
        // p0 excludes !p0: (p0 & !p1) & (!p0 | !p1)... leaves !p1 with either side of the second.
        assert_eq!(all.len(), 2);
        for c in &all {
            assert!(c.windows(2).all(|w| w[0].var != w[1].var), "{c:?}");
        }
        assert_eq!(t.some_products(1).len(), 1);
    }

    #[test]
    fn a_holding_product_names_the_literals_that_hold() {
        let t = outside_two();
        let letter = |i: usize| i == 0 || i == 3;
        let c = t.product_holding(&letter).expect("the tree holds");
        assert_eq!(c, vec![Literal { var: 1, positive: false }, Literal { var: 2, positive: false }]);
        assert_eq!(t.product_holding(&|_| true), None);
        assert_eq!(
            t.text(&|l| format!("{}p{}", if l.positive { "" } else { "!" }, l.var)),
            "(!p0 | !p1) & (!p2 | !p3)"
        );
    }
}
