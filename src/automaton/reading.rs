//! Guards as people read them: each product written over the spec's `pred` names where
//! it holds a whole pred (`red & !blue`), and over the comparisons' own words where it
//! does not (`x < 0.0`); never a bare `p_i`. Machines read the signed literals of the
//! compiled JSON; this is for listings, DOT, `monitor --explain` and warnings.

use super::{CompiledSpec, Factored, Guard, Literal};
use crate::logic::{NamedProduct, Predicate};

/// Reads one spec's products, literals and letters by name.
pub struct Reader<'a> {
    predicates: &'a [Predicate],
    /// Longest products first, so that `red` is preferred to a pred made of one of its
    /// sides; file order among equals.
    names: Vec<&'a NamedProduct>,
}

impl CompiledSpec {
    /// How people read this spec's guards.
    pub fn reader(&self) -> Reader<'_> {
        let mut names: Vec<&NamedProduct> = self.names.iter().collect();
        names.sort_by_key(|n| std::cmp::Reverse(n.literals.len()));
        Reader { predicates: &self.predicates, names }
    }
}

impl Reader<'_> {
    /// A literal in the comparison's own words (`x >= 0.0`, `x < 0.0`); `p_i` only for
    /// a literal whose predicate this spec does not have.
    pub fn literal(&self, l: Literal) -> String {
        match self.predicates.get(l.var as usize) {
            Some(p) if l.positive => p.holds.clone(),
            Some(p) => p.fails.clone(),
            None => format!("{}p{}", if l.positive { "" } else { "!" }, l.var),
        }
    }

    /// A product: the names of the preds it holds whole, then what is left in the
    /// comparisons' words, joined by ` & `; `true` for the empty product.
    pub fn product(&self, cube: &[Literal]) -> String {
        if cube.is_empty() {
            return "true".into();
        }
        let has = |(i, positive): (usize, bool)| cube.iter().any(|l| l.var as usize == i && l.positive == positive);
        let mut covered = vec![false; cube.len()];
        let mut parts: Vec<(usize, String)> = Vec::new();
        let cover = |i: usize, positive: bool, covered: &mut [bool]| {
            let at = cube.iter().position(|l| l.var as usize == i && l.positive == positive);
            at.map(|k| std::mem::replace(&mut covered[k], true))
        };
        for name in &self.names {
            if name.literals.iter().all(|&l| has(l)) {
                let fresh = name.literals.iter().filter(|&&(i, p)| cover(i, p, &mut covered) == Some(false)).count();
                if fresh > 0 {
                    parts.push((name.literals[0].0, name.name.clone()));
                }
            }
        }
        for (l, _) in cube.iter().zip(&covered).filter(|(_, &done)| !done) {
            // A one-literal pred read the other way round: `!blue`.
            let negated = self.names.iter().find(|n| n.literals == [(l.var as usize, !l.positive)]);
            let text = match negated {
                Some(n) => format!("!{}", n.name),
                None => self.literal(*l),
            };
            parts.push((l.var as usize, text));
        }
        parts.sort_by_key(|(first, _)| *first);
        parts.into_iter().map(|(_, text)| text).collect::<Vec<_>>().join(" & ")
    }

    /// Each product of a guard as `product` reads it; none for `false`.
    pub fn products(&self, cubes: &[Vec<Literal>]) -> Vec<String> {
        cubes.iter().map(|c| self.product(c)).collect()
    }

    /// A guard: its products joined by ` | `, `false` for none.
    pub fn guard(&self, cubes: &[Vec<Literal>]) -> String {
        if cubes.is_empty() {
            return "false".into();
        }
        self.products(cubes).join(" | ")
    }

    /// Any guard, as `guard` reads products and `factored` trees.
    pub fn read_guard(&self, g: &Guard) -> String {
        match g {
            Guard::Products { cover, .. } => self.guard(cover),
            Guard::Factored(tree) => self.factored(tree),
        }
    }

    /// A guard in lines for a label: one product a line, or a factored tree's
    /// conjuncts a few to a line (each line but the last ending in `&`).
    pub fn guard_lines(&self, g: &Guard) -> Vec<String> {
        const WIDTH: usize = 60;
        match g {
            Guard::Products { cover, .. } => self.products(cover),
            Guard::Factored(Factored::And(parts)) if !parts.is_empty() => {
                let mut lines: Vec<String> = Vec::new();
                for text in self.conjuncts(parts) {
                    match lines.last_mut() {
                        Some(line) if line.chars().count() + text.chars().count() < WIDTH => {
                            line.push_str(" & ");
                            line.push_str(&text);
                        }
                        _ => lines.push(text),
                    }
                }
                let last = lines.len() - 1;
                lines.iter_mut().take(last).for_each(|l| l.push_str(" &"));
                lines
            }
            Guard::Factored(tree) => vec![self.factored(tree)],
        }
    }

    /// A factored tree over the preds' names: an `Or` of the negated sides of a pred
    /// reads `!red`, the literals of an `And` read as `product` reads them.
    pub fn factored(&self, tree: &Factored) -> String {
        match tree {
            Factored::Literal(l) => self.product(&[*l]),
            Factored::And(parts) if parts.is_empty() => "true".into(),
            Factored::Or(parts) if parts.is_empty() => "false".into(),
            Factored::And(parts) => self.conjuncts(parts).join(" & "),
            Factored::Or(parts) => {
                if let Some(name) = self.negated_name(parts) {
                    return format!("!{name}");
                }
                parts
                    .iter()
                    .map(|p| match p {
                        Factored::And(inner) if inner.len() > 1 => format!("({})", self.factored(p)),
                        _ => self.factored(p),
                    })
                    .collect::<Vec<_>>()
                    .join(" | ")
            }
        }
    }

    /// An `And`'s operands as text: its literals together as one product, then each
    /// other operand, parenthesised where it is an `Or` of several.
    fn conjuncts(&self, parts: &[Factored]) -> Vec<String> {
        let mut cube: Vec<Literal> =
            parts.iter().filter_map(|p| if let Factored::Literal(l) = p { Some(*l) } else { None }).collect();
        cube.sort();
        let mut out = Vec::new();
        if !cube.is_empty() {
            out.push(self.product(&cube));
        }
        for p in parts.iter().filter(|p| !matches!(p, Factored::Literal(_))) {
            let text = self.factored(p);
            out.push(match p {
                Factored::Or(inner) if inner.len() > 1 && !text.starts_with('!') => format!("({text})"),
                _ => text,
            });
        }
        out
    }

    /// The pred whose literals are exactly the negations of `parts`, all literals.
    fn negated_name(&self, parts: &[Factored]) -> Option<&str> {
        let mut negated: Vec<(usize, bool)> = Vec::with_capacity(parts.len());
        for p in parts {
            let Factored::Literal(l) = p else { return None };
            negated.push((l.var as usize, !l.positive));
        }
        negated.sort_unstable();
        self.names
            .iter()
            .find(|n| {
                let mut own = n.literals.clone();
                own.sort_unstable();
                own == negated
            })
            .map(|n| n.name.as_str())
    }

    /// The preds (of those that are products) that hold on a letter, in file order of
    /// the spec: what a person asks of a sample ("where was the robot?").
    pub fn holding(&self, holds: &dyn Fn(usize) -> bool) -> Vec<&str> {
        let mut on: Vec<&NamedProduct> = self
            .names
            .iter()
            .copied()
            .filter(|n| n.literals.iter().all(|&(i, positive)| holds(i) == positive))
            .collect();
        on.sort_by_key(|n| n.literals[0].0);
        on.into_iter().map(|n| n.name.as_str()).collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::automaton::{CompileOptions, Literal};

    fn spec(src: &str) -> crate::automaton::CompiledSpec {
        crate::compile_str(src, &Default::default(), &CompileOptions::default())
            .expect("the test spec compiles")
            .remove(0)
    }

    const BOXES: &str =
        "state x, y\npred red = x in [0.0, 0.9] & y in [-1.0, -0.5]\npred blue = dist((x, y), (0, 0)) <= 0.4\n\
                         spec s = F red & G !blue";

    #[test]
    fn a_product_holding_a_whole_pred_says_its_name() {
        let s = spec(BOXES);
        let r = s.reader();
        let lit = |var: u32, positive: bool| Literal { var, positive };
        assert_eq!(r.product(&[lit(0, true), lit(1, true), lit(2, true), lit(3, true), lit(4, false)]), "red & !blue");
        assert_eq!(r.product(&[lit(0, true), lit(4, true)]), "x >= 0.0 & blue");
        assert_eq!(r.product(&[lit(1, false)]), "x > 0.9");
        assert_eq!(r.product(&[]), "true");
        assert_eq!(r.guard(&[]), "false");
        assert_eq!(r.guard(&[vec![lit(2, false)], vec![lit(3, false)]]), "y < -1.0 | y > -0.5");
    }

    #[test]
    fn predicates_know_their_preds_and_the_letter_says_where_it_is() {
        let s = spec(BOXES);
        assert_eq!(s.predicates[0].preds, ["red"]);
        assert_eq!(s.predicates[4].preds, ["blue"]);
        let inside_red = [true, true, true, true, false];
        assert_eq!(s.reader().holding(&|i| inside_red[i]), ["red"]);
        assert!(s.reader().holding(&|i| i == 4).contains(&"blue"));
    }

    #[test]
    fn a_pred_that_is_not_a_product_names_no_guard() {
        let s = spec("state x\npred out = x < 0 | x > 1\nspec s = F out");
        assert!(s.names.is_empty());
        assert_eq!(s.predicates[0].preds, ["out"]);
        assert_eq!(s.reader().product(&[Literal { var: 0, positive: true }]), "x <= 0");
    }
}
