//! The alphabet S the compiler works over (semantics.md section 1): every letter some
//! state can give. The oracle proves products of literals empty from the predicates'
//! geometry (`shape`, `feasible`); the letters outside S are those that satisfy one
//! of the proved exclusions, and construction, minimisation and guards treat them as
//! absent. With the independent alphabet there are no exclusions.

mod feasible;
mod shape;

use std::fmt;
use std::str::FromStr;

use rustc_hash::FxHashMap as HashMap;

use super::dd::{Cube, Literal};
use crate::logic::Predicate;
use feasible::{Ball, Regions};
pub use shape::{Affine, Coefficients, Shape};

/// Which letters the compiler may assume absent.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub enum Alphabet {
    /// Only letters some state realises (the default): disjoint regions exclude
    /// each other.
    #[default]
    Realisable,
    /// Every valuation of the predicates, as if they were independent propositions
    /// (the paper's automata).
    Independent,
}

impl Alphabet {
    /// The name `--alphabet` and scenarios write.
    pub fn name(self) -> &'static str {
        match self {
            Alphabet::Realisable => "realisable",
            Alphabet::Independent => "independent",
        }
    }
}

impl fmt::Display for Alphabet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Alphabet {
    type Err = UnknownAlphabet;
    fn from_str(s: &str) -> Result<Alphabet, UnknownAlphabet> {
        match s {
            "realisable" => Ok(Alphabet::Realisable),
            "independent" => Ok(Alphabet::Independent),
            other => Err(UnknownAlphabet(other.to_string())),
        }
    }
}

/// An alphabet name that is neither `realisable` nor `independent`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownAlphabet(String);

impl fmt::Display for UnknownAlphabet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown alphabet `{}` (expected `realisable` or `independent`)", self.0)
    }
}

impl std::error::Error for UnknownAlphabet {}

/// Feasibility questions a spec's oracle may ask. The proof is sound whenever it
/// stops: every exclusion found is kept, and the letters not yet examined stay in S.
/// Sized so that 20 boxes in one plane (80 half-planes) are searched in full, while
/// a thousand thresholds on one component (half a million irreducible pairs) stop
/// after about a tenth of a second.
const QUESTION_BUDGET: usize = 60_000;

/// Groups of more predicates than this that are all thresholds on one component get
/// their exclusions from the order of the thresholds (`threshold_chain`) instead of
/// the search, whose prefixes grow with the square of the group and whose every step
/// scans what it found: the x-sides of 100 boxes took 0.7 s and stopped incomplete.
const SEARCH_AT_MOST: usize = 24;

/// What the oracle proved about a spec's predicates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exclusions {
    /// Products of literals no state satisfies, each irreducible (dropping any
    /// literal makes it satisfiable or unproved), none containing another, sorted.
    pub cubes: Vec<Cube>,
    /// Feasibility questions asked (the oracle's cost).
    pub questions: usize,
    /// Whether every letter was examined. When not, S may keep letters no state gives
    /// (sound, but the automaton may be larger than over the realisable letters).
    pub complete: bool,
}

/// Proves what it can about the letters of `predicates` over `dims` state components.
pub fn exclusions(predicates: &[Predicate], dims: usize, alphabet: Alphabet) -> Exclusions {
    if alphabet == Alphabet::Independent {
        return Exclusions::default();
    }
    let shapes: Vec<Shape> = predicates.iter().map(|p| Shape::of(&p.mu, dims)).collect();
    let mut oracle = Oracle { shapes: &shapes, dims, memo: HashMap::default(), questions: 0 };
    let mut found = Exclusions { complete: true, ..Exclusions::default() };
    let mut budget = QUESTION_BUDGET;
    let mut chains: Vec<Vec<Cube>> = Vec::new();
    for group in groups(&shapes, dims) {
        if group.len() > SEARCH_AT_MOST {
            if let Some(chain) = threshold_chain(&shapes, &group) {
                chains.push(chain);
                continue;
            }
        }
        let mut search =
            Search { oracle: &mut oracle, group: &group, found: Vec::new(), with: HashMap::default(), budget };
        let complete = search.run(0, &mut Vec::new(), 0);
        budget = search.budget;
        found.cubes.append(&mut search.found);
        if !complete {
            // The pairs first: they carry what a planner needs most (two disjoint
            // regions, one inside another).
            found.complete = false;
            found.cubes.extend(pairwise(&mut oracle, &group, &mut budget));
        }
    }
    // The letters outside S are one decision diagram, ordered as the predicates are
    // numbered (box by box): the thresholds of several components interleaved there
    // make it grow as the product of their counts (30 boxes: past 5 million nodes).
    // Each component's chain is kept while that diagram stays small; the others stay
    // out, and S then keeps letters no state gives (sound: the automaton is still
    // exact on every trace of states, only not minimal over S).
    for chain in chains {
        let mut with = found.cubes.clone();
        with.extend(chain.iter().cloned());
        if fits_in(&with, CHAIN_NODES) {
            found.cubes = with;
        } else {
            found.complete = false;
        }
    }
    found.cubes = irredundant(found.cubes);
    found.questions = oracle.questions;
    found
}

/// Decision-diagram nodes the letters outside S may take when threshold chains are
/// among the exclusions (`exclusions`).
const CHAIN_NODES: usize = 2_000;

/// Whether the disjunction of `cubes` is a diagram of at most `nodes` nodes.
fn fits_in(cubes: &[Cube], nodes: usize) -> bool {
    let mut dd = super::dd::Dd::new(nodes);
    let diagrams: Result<Vec<_>, _> = cubes.iter().map(|c| dd.cube(c)).collect();
    diagrams.and_then(|d| super::dd::fold_balanced(&d, &mut |a, b| dd.or(a, b))).is_ok()
}

/// Whether some state may satisfy the product `cube` of `predicates`' literals: false
/// only when the oracle proves that none does.
pub fn may_hold(predicates: &[Predicate], dims: usize, cube: &[Literal]) -> bool {
    let shapes: Vec<Shape> = predicates.iter().map(|p| Shape::of(&p.mu, dims)).collect();
    Oracle { shapes: &shapes, dims, memo: HashMap::default(), questions: 0 }.may_hold(cube)
}

/// Predicates that read common state components, transitively: products across
/// groups are realisable exactly when each group's part is. Opaque predicates join
/// no group (the oracle proves nothing of them).
fn groups(shapes: &[Shape], dims: usize) -> Vec<Vec<u32>> {
    let mut root: Vec<usize> = (0..shapes.len()).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for c in 0..dims {
        let mut first = None;
        for (i, s) in shapes.iter().enumerate() {
            if s.reads(c) {
                match first {
                    None => first = Some(i),
                    Some(f) => {
                        let (a, b) = (find(&mut root, f), find(&mut root, i));
                        root[a.max(b)] = a.min(b);
                    }
                }
            }
        }
    }
    let mut by_root: Vec<Vec<u32>> = vec![Vec::new(); shapes.len()];
    for (i, s) in shapes.iter().enumerate() {
        if !matches!(s, Shape::Opaque) {
            let r = find(&mut root, i);
            by_root[r].push(i as u32);
        }
    }
    by_root.into_iter().filter(|g| !g.is_empty()).collect()
}

/// Answers "may some state satisfy this product?", remembering each answer.
struct Oracle<'a> {
    shapes: &'a [Shape],
    dims: usize,
    memo: HashMap<Cube, bool>,
    questions: usize,
}

impl Oracle<'_> {
    fn may_hold(&mut self, cube: &[Literal]) -> bool {
        if let Some(&known) = self.memo.get(cube) {
            return known;
        }
        self.questions += 1;
        let mut regions = Regions::default();
        for l in cube {
            match (&self.shapes[l.var as usize], l.positive) {
                (Shape::HalfSpace(f), true) => regions.half_spaces.push(f.clone()),
                (Shape::HalfSpace(f), false) => {
                    regions.half_spaces.push(Affine { a: f.a.iter().map(|a| -a).collect(), b: -f.b })
                }
                (Shape::Ball { rows, radius, inside }, positive) => {
                    let ball = Ball { rows: std::borrow::Cow::Borrowed(rows), radius: *radius };
                    if *inside == positive {
                        regions.inside.push(ball);
                    } else {
                        regions.outside.push(ball);
                    }
                }
                (Shape::Opaque, _) => {}
            }
        }
        let answer = regions.may_meet(self.dims);
        self.memo.insert(cube.to_vec(), answer);
        answer
    }
}

/// Depth-first over a group's predicates in order: a prefix proved empty is an
/// exclusion (made irreducible), and nothing below it is visited.
struct Search<'a, 'b> {
    oracle: &'a mut Oracle<'b>,
    group: &'a [u32],
    found: Vec<Cube>,
    /// For each literal, the exclusions in `found` that hold it.
    with: HashMap<Literal, Vec<usize>>,
    budget: usize,
}

impl Search<'_, '_> {
    /// False when the budget ran out. `prefix` passed the test below when `found` had
    /// `known` entries.
    fn run(&mut self, depth: usize, prefix: &mut Cube, known: usize) -> bool {
        let Some(&var) = self.group.get(depth) else { return true };
        for positive in [false, true] {
            let literal = Literal { var, positive };
            prefix.push(literal);
            // Whether a known exclusion is inside the prefix. One without the new
            // literal is inside the shorter prefix, which none of the first `known`
            // was: so only the exclusions with the literal and the later ones are
            // tried (scanning every exclusion at every step was most of a search).
            let with_literal = self.with.get(&literal).map_or(&[][..], Vec::as_slice);
            let excluded = with_literal.iter().any(|&e| contains(prefix, &self.found[e]))
                || self.found[known..].iter().any(|e| contains(prefix, e));
            if !excluded {
                if self.budget == 0 {
                    return false;
                }
                self.budget -= 1;
                if self.oracle.may_hold(prefix) {
                    if !self.run(depth + 1, prefix, self.found.len()) {
                        return false;
                    }
                } else {
                    let irreducible = shrink(self.oracle, prefix.clone());
                    self.budget = self.budget.saturating_sub(prefix.len());
                    for &l in &irreducible {
                        self.with.entry(l).or_default().push(self.found.len());
                    }
                    self.found.push(irreducible);
                }
            }
            prefix.pop();
        }
        true
    }
}

/// Exclusions for a group of thresholds on one state component (`x >= t` or `x <= t`,
/// any affine form of one component), or `None` if some predicate of the group is
/// anything else. Each predicate has a literal that reads `x >= t` (its negation, the
/// closed `x <= t`, as the oracle reads negations); sorted by t, a letter is realisable
/// exactly when no "x >= t" literal holds beside a failing one of a smaller t, and
/// the pairs of neighbouring thresholds (every pair across two neighbouring values
/// where thresholds tie) say that by transitivity. Exact, sound, no LP asked, and
/// 2(m - 1) products for m distinct thresholds where the search lists every
/// irreducible pair.
fn threshold_chain(shapes: &[Shape], group: &[u32]) -> Option<Vec<Cube>> {
    let mut levels: Vec<(f64, Literal)> = Vec::with_capacity(group.len());
    let mut component = None;
    for &var in group {
        let Shape::HalfSpace(f) = &shapes[var as usize] else { return None };
        let mut nonzero = f.a.iter().enumerate().filter(|(_, &a)| a != 0.0);
        let (c, &a) = nonzero.next()?;
        if nonzero.next().is_some() || *component.get_or_insert(c) != c || !a.is_finite() || !f.b.is_finite() {
            return None;
        }
        // a x + b >= 0 is x >= -b/a for a > 0, x <= -b/a for a < 0.
        levels.push((-f.b / a, Literal { var, positive: a > 0.0 }));
    }
    levels.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut blocks: Vec<&[(f64, Literal)]> = Vec::new();
    let mut start = 0;
    for i in 1..=levels.len() {
        if i == levels.len() || levels[i].0 != levels[start].0 {
            blocks.push(&levels[start..i]);
            start = i;
        }
    }
    let mut out = Vec::new();
    for pair in blocks.windows(2) {
        for &(_, above) in pair[1] {
            for &(_, below) in pair[0] {
                let not_below = Literal { var: below.var, positive: !below.positive };
                let mut cube = vec![above, not_below];
                cube.sort();
                out.push(cube);
            }
        }
    }
    Some(out)
}

/// Drops literals while the product stays proved empty.
fn shrink(oracle: &mut Oracle<'_>, mut cube: Cube) -> Cube {
    let mut i = 0;
    while i < cube.len() {
        let mut smaller = cube.clone();
        smaller.remove(i);
        if !oracle.may_hold(&smaller) {
            cube = smaller;
        } else {
            i += 1;
        }
    }
    cube
}

/// The fallback for a group too large to search: single literals and pairs, while
/// the budget lasts.
fn pairwise(oracle: &mut Oracle<'_>, group: &[u32], budget: &mut usize) -> Vec<Cube> {
    let mut out = Vec::new();
    let lit = |var: u32, positive: bool| Literal { var, positive };
    let mut ask = |cube: &[Literal]| -> Option<bool> {
        *budget = budget.checked_sub(1)?;
        Some(oracle.may_hold(cube))
    };
    for (k, &i) in group.iter().enumerate() {
        for pi in [false, true] {
            match ask(&[lit(i, pi)]) {
                None => return out,
                Some(false) => {
                    out.push(vec![lit(i, pi)]);
                    continue;
                }
                Some(true) => {}
            }
            for &j in &group[k + 1..] {
                for pj in [false, true] {
                    let pair = vec![lit(i, pi), lit(j, pj)];
                    match ask(&pair) {
                        None => return out,
                        Some(false) => out.push(pair),
                        Some(true) => {}
                    }
                }
            }
        }
    }
    out
}

/// Whether every literal of `small` is in `big` (both sorted by variable).
fn contains(big: &[Literal], small: &[Literal]) -> bool {
    small.iter().all(|l| big.contains(l))
}

/// Sorted, without duplicates and without any cube that contains another.
fn irredundant(mut cubes: Vec<Cube>) -> Vec<Cube> {
    for c in &mut cubes {
        c.sort();
    }
    cubes.sort_by(|a, b| a.len().cmp(&b.len()).then_with(|| a.cmp(b)));
    cubes.dedup();
    let mut kept: Vec<Cube> = Vec::new();
    for c in cubes {
        if !kept.iter().any(|k| contains(&c, k)) {
            kept.push(c);
        }
    }
    kept.sort();
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::CheckOptions;

    fn proved(src: &str) -> (Vec<String>, Exclusions) {
        let program = crate::check_str(src, &CheckOptions::default()).expect("the test spec checks");
        let spec = &program.specs[0];
        let texts = spec.predicates.iter().map(|p| p.text.clone()).collect();
        (texts, exclusions(&spec.predicates, program.state.len(), Alphabet::Realisable))
    }

    fn lit(var: u32, positive: bool) -> Literal {
        Literal { var, positive }
    }

    #[test]
    fn two_disjoint_boxes_exclude_each_other() {
        let (_, e) = proved(
            "state x, y\npred a = x in [0.8, 1.2] & y in [0.8, 1.2]\npred b = x in [-1.2, -0.8] & y in [0.8, 1.2]\nspec s = F (a & F b)\n",
        );
        // p0: x >= 0.8, p1: x <= 1.2, p4: x >= -1.2, p5: x <= -0.8 (b's y bounds are a's: p2, p3).
        assert!(e.cubes.contains(&vec![lit(0, true), lit(5, true)]), "{:?}", e.cubes);
        assert!(e.cubes.contains(&vec![lit(1, false), lit(5, true)]) || e.cubes.iter().any(|c| c.len() == 2));
        assert!(e.cubes.iter().all(|c| c.len() <= 2));
        assert!(e.complete);
    }

    #[test]
    fn many_thresholds_on_one_component_exclude_by_their_order() {
        // 30 intervals on x: the chain must give the letters the search gives.
        let mut src = String::from("state x\n");
        let mut names = Vec::new();
        for i in 0..15 {
            let lo = (i * 37 % 23) as f64 / 10.0 - 1.0;
            src.push_str(&format!("pred b{i} = x in [{lo}, {}]\n", lo + 0.3));
            names.push(format!("F b{i}"));
        }
        src.push_str(&format!("spec s = {}\n", names.join(" & ")));
        let program = crate::check_str(&src, &CheckOptions::default()).expect("the test spec checks");
        let predicates = &program.specs[0].predicates;
        let shapes: Vec<Shape> = predicates.iter().map(|p| Shape::of(&p.mu, 1)).collect();
        let group: Vec<u32> = (0..predicates.len() as u32).collect();
        assert!(group.len() > SEARCH_AT_MOST);
        let chain = threshold_chain(&shapes, &group).expect("thresholds on x");
        // Every letter of 2^30 is too many: sample points and random letters.
        let realisable =
            |letter: &dyn Fn(u32) -> bool| !chain.iter().any(|c| c.iter().all(|l| letter(l.var) == l.positive));
        for k in 0..400 {
            let x = -1.5 + k as f64 * 0.01;
            let truth: Vec<bool> = predicates.iter().map(|p| p.mu.eval(&[x]) >= 0.0).collect();
            assert!(realisable(&|v| truth[v as usize]), "x = {x} is excluded");
        }
        let mut oracle = Oracle { shapes: &shapes, dims: 1, memo: HashMap::default(), questions: 0 };
        let mut seed = 0x9e37_79b9u64;
        for _ in 0..300 {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let bits = seed >> 4;
            let cube: Cube = group.iter().map(|&v| lit(v, bits >> (v % 60) & 1 == 1)).collect();
            assert_eq!(realisable(&|v| bits >> (v % 60) & 1 == 1), oracle.may_hold(&cube), "{cube:?}");
        }
    }

    #[test]
    fn independent_components_and_the_independent_alphabet_prove_nothing() {
        let src = "state x, y\npred a = x > 1\npred b = y > 1\nspec s = F (a & F b)\n";
        assert!(proved(src).1.cubes.is_empty());
        let program = crate::check_str(src, &CheckOptions::default()).unwrap();
        let e = exclusions(&program.specs[0].predicates, 2, Alphabet::Independent);
        assert_eq!(e, Exclusions::default());
    }

    #[test]
    fn a_disk_in_a_box_and_a_box_corner_over_a_disk() {
        // The disk lies inside the box: inside the disk implies inside each face.
        let (_, e) =
            proved("state x, y\npred a = x in [-1, 1] & y in [-1, 1]\npred d = dist((x, y), (0.2, 0)) <= 0.5\nspec s = F (a & d)\n");
        for face in 0..4 {
            assert!(e.cubes.contains(&vec![lit(face, false), lit(4, true)]), "{:?}", e.cubes);
        }
        // The disk covers the box's corner (1, 1): inside both, in the box only, in
        // the disk only (right of the box) all stay letters.
        let (_, e) = proved("state x, y\npred a = x in [0, 1] & y in [0, 1]\npred d = dist((x, y), (1, 1)) <= 0.3\nspec s = F (a & d)\n");
        let letter = |signs: [bool; 5]| -> Vec<Literal> { (0..5).map(|v| lit(v, signs[v as usize])).collect() };
        for kept in [[true, true, true, true, true], [true, true, true, true, false], [true, false, true, true, true]] {
            assert!(!e.cubes.iter().any(|c| contains(&letter(kept), c)), "{kept:?} excluded by {:?}", e.cubes);
        }
        assert!(e.cubes.contains(&vec![lit(0, false), lit(4, true)]), "{:?}", e.cubes);
    }
}
