//! A transition's guard in the form the compiler keeps it: listed as sums of products
//! (an irredundant cover and the Blake form weights are defined on), or factored as an
//! and/or tree where the list would be too long (docs/compiler.md section 5).

use std::sync::Arc;

use super::dd::{self, Dd, NodeId, NodeLimitExceeded};
use super::{CompileOptions, Cube, Factored, Letters, Limit};

/// Whether some product of `cover` holds for the truth values `letter(i)`.
pub fn cover_holds(cover: &[Cube], letter: impl Fn(usize) -> bool) -> bool {
    cover.iter().any(|c| c.iter().all(|l| letter(l.var as usize) == l.positive))
}

/// A transition's guard: a Boolean function of the predicates, as a sum of products or,
/// where that would be too large to list, as a factored tree.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Guard {
    /// The guard as sums of products.
    Products {
        /// An irredundant sum of prime implicants: what people and the JSON read.
        cover: Arc<[Cube]>,
        /// Every prime implicant (the Blake canonical form): what weights are defined on.
        /// Shared: the transitions of a long task's counter repeat a few guards
        /// thousands of times (long_6013: 7 895 transitions, 23 Blake forms).
        primes: Arc<[Cube]>,
    },
    /// An and/or tree equal to the guard on every letter of S, weighed as it stands
    /// (docs/compiler.md section 5): kept where the Blake form has more than
    /// [`FACTOR_PAST_PRIMES`] products.
    Factored(Factored),
}

/// A guard whose Blake form has more prime implicants than this is kept factored.
pub const FACTOR_PAST_PRIMES: usize = 4096;

impl Guard {
    /// Whether the guard holds for the truth values `letter(i)` of the predicates.
    pub fn holds(&self, letter: &dyn Fn(usize) -> bool) -> bool {
        match self {
            Guard::Products { cover, .. } => cover_holds(cover, letter),
            Guard::Factored(tree) => tree.holds(letter),
        }
    }

    /// Total number of literals in the cover (or the tree), the size reported in
    /// listings.
    pub fn size(&self) -> usize {
        match self {
            Guard::Products { cover, .. } => cover.iter().map(Vec::len).sum(),
            Guard::Factored(tree) => tree.literals(),
        }
    }

    /// The irredundant cover, for a guard kept as products.
    pub fn cover(&self) -> Option<&[Cube]> {
        match self {
            Guard::Products { cover, .. } => Some(cover),
            Guard::Factored(_) => None,
        }
    }

    /// The Blake canonical form, for a guard kept as products.
    pub fn primes(&self) -> Option<&[Cube]> {
        match self {
            Guard::Products { primes, .. } => Some(primes),
            Guard::Factored(_) => None,
        }
    }

    /// The tree, for a factored guard.
    pub fn factored(&self) -> Option<&Factored> {
        match self {
            Guard::Products { .. } => None,
            Guard::Factored(tree) => Some(tree),
        }
    }

    /// Whether some product of the guard is `true` (the guard always holds).
    pub fn is_true(&self) -> bool {
        match self {
            Guard::Products { cover, .. } => cover.iter().any(|c| c.is_empty()),
            Guard::Factored(Factored::And(parts)) => parts.is_empty(),
            Guard::Factored(_) => false,
        }
    }

    /// A product of the guard that holds on `letter`, if the guard does.
    pub fn product_holding(&self, letter: &dyn Fn(usize) -> bool) -> Option<Cube> {
        match self {
            Guard::Products { cover, .. } => {
                cover.iter().find(|c| c.iter().all(|l| letter(l.var as usize) == l.positive)).cloned()
            }
            Guard::Factored(tree) => tree.product_holding(letter),
        }
    }
}

/// Guards with don't-cares and at most this many primes get their cover picked from
/// the primes (`Dd::greedy_cover_within`).
const GREEDY_COVER_PRIMES: usize = 512;

/// One guard's forms: its Blake form and an irredundant cover where the Blake form has
/// at most `max_primes` products, else a factored tree.
/// `unrestricted` gives the guard as the construction made it before it was
/// constrained to S, where it kept that.
pub(super) fn forms(
    dd: &mut Dd,
    g: NodeId,
    letters: &Letters,
    options: &CompileOptions,
    unrestricted: &mut dyn FnMut(&mut Dd) -> Result<Option<NodeId>, NodeLimitExceeded>,
) -> Result<Guard, Limit> {
    // Primes first: their count decides the form, and an irredundant cover of primes
    // has no more cubes than there are primes, so a guard past the bound stops before
    // its cover is made (parity of 20 atoms: 18 s and 0.9 GB of cover-making before).
    let Some(primes) = dd.prime_implicants_within(g, letters.outside, options.max_primes)? else {
        // The letters outside S are don't-cares. The guard before constraining to S
        // equals it on S and holds no test of S's (which ties every threshold on x to
        // every other): it is what the formula says, "outside n boxes" a chain of n
        // clauses, and factors into that product of sums.
        let source = unrestricted(dd)?.unwrap_or(g);
        let tree = dd.factor(source, options.max_nodes).map_err(|e| match e {
            dd::FactorError::Nodes(e) => Limit::from(e),
            dd::FactorError::Literals(limit) => Limit::FactoredLiterals(limit),
        })?;
        return Ok(Guard::Factored(tree));
    };
    let cover = if letters.outside != NodeId::FALSE && primes.len() <= GREEDY_COVER_PRIMES {
        dd.greedy_cover_within(g, letters.outside, &primes)?
    } else {
        dd.irredundant_cover_within(g, letters.outside)?
    };
    Ok(Guard::Products { cover: cover.into(), primes: primes.into() })
}
