//! What `from_json` checks of a document's guards beyond their syntax, on decision
//! diagrams over the letters of the alphabet S (those that satisfy no exclusion): the
//! automaton is deterministic (no letter of S satisfies two guards leaving one state),
//! and each guard's `primes` are implicants of the guard modulo the letters outside S
//! that cover it on S (semantics.md section 2: the operator weighs the primes, so
//! primes that contradict the guard would weigh another formula than the one decided).

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use crate::automaton::dd::{Dd, NodeId, NodeLimitExceeded};
use crate::automaton::{Cube, Guard, StateId};

/// Decision nodes the checks may build: far more than any guard the compiler writes
/// (it builds the same diagrams within its own limits), and a bound on the memory a
/// hostile document can take (about 100 MB).
const CHECK_NODES: usize = 1 << 21;

/// Why a document's guards were refused: the transition (its index in the file) and
/// what is wrong.
pub(super) struct GuardFault {
    pub transition: usize,
    pub message: String,
}

fn sum(dd: &mut Dd, cubes: &[Cube]) -> Result<NodeId, NodeLimitExceeded> {
    let mut f = NodeId::FALSE;
    for c in cubes {
        let c = dd.cube(c)?;
        f = dd.or(f, c)?;
    }
    Ok(f)
}

/// Covers already built: a counter's automaton repeats a few guards on thousands of
/// transitions (long_6013: 137 distinct guards on 27 131), and building each again
/// was most of the load.
type Built<'a> = HashMap<&'a [Cube], NodeId>;

fn diagram<'a>(dd: &mut Dd, guard: &'a Guard, built: &mut Built<'a>) -> Result<NodeId, NodeLimitExceeded> {
    match guard {
        Guard::Products { cover, .. } => {
            if let Some(&f) = built.get(&cover[..]) {
                return Ok(f);
            }
            let f = sum(dd, cover)?;
            built.insert(cover, f);
            Ok(f)
        }
        Guard::Factored(tree) => dd.tree(tree),
    }
}

/// Checks the transitions `(from, to, guard)` in file order against the exclusions.
pub(super) fn check(edges: &[(StateId, StateId, Guard)], exclusions: &[Cube]) -> Result<(), GuardFault> {
    let mut dd = Dd::new(CHECK_NODES);
    let too_large = |transition: usize| GuardFault {
        transition,
        message: format!(
            "the guards are too large to check (more than {CHECK_NODES} decision nodes); specc writes none so large"
        ),
    };
    let excluded = sum(&mut dd, exclusions).map_err(|_| too_large(0))?;
    let realisable = dd.not(excluded).map_err(|_| too_large(0))?;
    // Per source state: the letters of S its guards read so far, and the first
    // transition to read each (for the message).
    let mut seen: Vec<Option<(NodeId, usize)>> = Vec::new();
    let mut built: Built<'_> = HashMap::default();
    let mut primes_checked: HashSet<(&[Cube], &[Cube])> = HashSet::default();
    for (i, (from, _, guard)) in edges.iter().enumerate() {
        let g = diagram(&mut dd, guard, &mut built).map_err(|_| too_large(i))?;
        let on_s = dd.and(g, realisable).map_err(|_| too_large(i))?;
        if seen.len() <= from.index() {
            seen.resize(from.index() + 1, None);
        }
        if let Some((before, first)) = seen[from.index()] {
            if dd.and(on_s, before).map_err(|_| too_large(i))? != NodeId::FALSE {
                return Err(GuardFault {
                    transition: i,
                    message: format!(
                        "state {} has two transitions some letter satisfies (this one and transitions[{first}] or a later one): the automaton is not deterministic",
                        from.index()
                    ),
                });
            }
            seen[from.index()] = Some((dd.or(before, on_s).map_err(|_| too_large(i))?, first));
        } else {
            seen[from.index()] = Some((on_s, i));
        }
        if let Guard::Products { cover, primes } = guard {
            // The same cover with the same primes is checked once.
            if !primes_checked.insert((cover, primes)) {
                continue;
            }
            let allowed = dd.or(g, excluded).map_err(|_| too_large(i))?;
            for (k, p) in primes.iter().enumerate() {
                let p = dd.cube(p).map_err(|_| too_large(i))?;
                if !dd.implies(p, allowed) {
                    return Err(GuardFault {
                        transition: i,
                        message: format!("primes[{k}] holds on a letter of the alphabet the guard does not"),
                    });
                }
            }
            let primes = sum(&mut dd, primes).map_err(|_| too_large(i))?;
            let primes_on_s = dd.and(primes, realisable).map_err(|_| too_large(i))?;
            if primes_on_s != on_s {
                return Err(GuardFault {
                    transition: i,
                    message: "the primes do not cover the guard: some letter of the alphabet satisfies the guard and no prime".into(),
                });
            }
        }
    }
    Ok(())
}
