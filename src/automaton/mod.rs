//! Specs to minimal symbolic automata (docs/compiler.md).
//!
//! The pipeline: `construct` explores formula progression symbolically (decision
//! diagrams over the predicates, `dd`), on obligations kept canonical by `obligations`;
//! `minimize` runs Moore refinement on those diagrams, once with the initial state
//! accepting and once rejecting (its verdict on the empty trace is free), keeping the
//! smaller; then the rejecting sink is trimmed and each transition gets its guard as
//! an irredundant sum of products and as its Blake canonical form. The result, an
//! `Automaton` (`graph`), is held in a petgraph graph; `export` writes and reads it.

mod alphabet;
mod compare;
mod construct;
mod dd;
pub mod export;
mod factored;
mod graph;
mod guard;
mod minimize;
mod obligations;
mod reading;
mod trim;
mod undefined;
mod warnings;

use rustc_hash::FxHashMap as HashMap;
use std::fmt;

pub use alphabet::{may_hold, Affine, Alphabet, Coefficients, Exclusions, Shape, UnknownAlphabet};
pub use compare::{equivalent, minimal_size};
pub use dd::{Cube, Literal};
pub use factored::Factored;
pub use graph::{Automaton, StateId};
pub use guard::{cover_holds, Guard, FACTOR_PAST_PRIMES};
pub use reading::Reader;
pub use undefined::UndefinedValue;
pub use warnings::warnings;

use crate::logic::{NamedProduct, Nnf, Predicate, Program, Spec, Tape};
use construct::{construct, ConstructionLimit};
use dd::{Dd, NodeId, NodeLimitExceeded};
use trim::ClassGraph;

/// What `compile` may use.
#[derive(Clone, Copy, Debug)]
pub struct CompileOptions {
    /// States the construction may create before it stops (before minimisation).
    pub max_states: usize,
    /// Decision-diagram nodes, which bound the memory.
    pub max_nodes: usize,
    /// Transitions of the automaton before minimisation (one per state and successor),
    /// and the candidate successors of one state: what bounds the output and the
    /// time when the states stay few but each has very many successors.
    pub max_transitions: usize,
    /// Prime implicants listed per guard: a guard whose Blake form has more is kept
    /// factored (docs/compiler.md section 5); at most
    /// [`FACTOR_PAST_PRIMES`] by default.
    pub max_primes: usize,
    /// Atomic predicates per spec. A guard's products are lists of literals built
    /// and memoised per diagram node, so a product over n predicates costs O(n^2)
    /// memory (3.5 GB for 30 000); this bounds that before the construction starts.
    pub max_predicates: usize,
    /// Which letters the automaton is built over (semantics.md section 1).
    pub alphabet: Alphabet,
}

impl Default for CompileOptions {
    fn default() -> Self {
        CompileOptions {
            max_states: 100_000,
            max_nodes: 5_000_000,
            max_transitions: 2_000_000,
            max_primes: FACTOR_PAST_PRIMES,
            max_predicates: 10_000,
            alphabet: Alphabet::Realisable,
        }
    }
}

/// Why a spec could not be compiled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CompileError {
    kind: CompileErrorKind,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum CompileErrorKind {
    States { spec: String, limit: usize },
    Nodes { spec: String, limit: usize },
    Transitions { spec: String, limit: usize },
    Successors { spec: String, limit: usize },
    FactoredLiterals { spec: String, limit: usize },
    Predicates { spec: String, count: usize, limit: usize },
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            CompileErrorKind::States { spec, limit } => write!(
                f,
                "spec `{spec}`: the automaton exceeds the limit of {limit} states (raise it with --max-states, or shorten the windows)"
            ),
            CompileErrorKind::Nodes { spec, limit } => {
                write!(f, "spec `{spec}`: the construction exceeds the limit of {limit} decision-diagram nodes (raise it with --max-nodes)")
            }
            CompileErrorKind::Transitions { spec, limit } => write!(
                f,
                "spec `{spec}`: the automaton exceeds the limit of {limit} transitions (raise it with --max-transitions; a state of a conjunction of n independent `F`s has up to 2^n successors)"
            ),
            CompileErrorKind::Successors { spec, limit } => write!(
                f,
                "spec `{spec}`: the construction makes more than {limit} candidate states (four per state of --max-states; raise that); a conjunction of n independent `F`s has 2^n"
            ),
            CompileErrorKind::FactoredLiterals { spec, limit } => write!(
                f,
                "spec `{spec}`: a guard too large to list as products has no factored form within {limit} literals and four diagram nodes searched per literal (raise both with --max-nodes)"
            ),
            CompileErrorKind::Predicates { spec, count, limit } => write!(
                f,
                "spec `{spec}` has {count} distinct atomic predicates, more than the {limit} specc compiles in one spec; split the task into smaller specs, or raise the limit with --max-predicates"
            ),
        }
    }
}

impl std::error::Error for CompileError {}

/// Which compile limit a spec passed (`CompileError::limit`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LimitKind {
    /// `CompileOptions::max_states`.
    States,
    /// `CompileOptions::max_nodes`.
    Nodes,
    /// `CompileOptions::max_transitions`.
    Transitions,
    /// Candidate successor states while expanding: four per state allowed.
    Successors,
    /// `CompileOptions::max_predicates`.
    Predicates,
}

impl CompileError {
    /// The limit passed, and its value.
    pub fn limit(&self) -> (LimitKind, usize) {
        match &self.kind {
            CompileErrorKind::States { limit, .. } => (LimitKind::States, *limit),
            CompileErrorKind::Nodes { limit, .. } => (LimitKind::Nodes, *limit),
            CompileErrorKind::Transitions { limit, .. } => (LimitKind::Transitions, *limit),
            CompileErrorKind::Successors { limit, .. } => (LimitKind::Successors, *limit),
            CompileErrorKind::FactoredLiterals { limit, .. } => (LimitKind::Nodes, *limit),
            CompileErrorKind::Predicates { limit, .. } => (LimitKind::Predicates, *limit),
        }
    }

    /// The spec that passed it.
    pub fn spec(&self) -> &str {
        match &self.kind {
            CompileErrorKind::States { spec, .. }
            | CompileErrorKind::Nodes { spec, .. }
            | CompileErrorKind::Transitions { spec, .. }
            | CompileErrorKind::Successors { spec, .. }
            | CompileErrorKind::FactoredLiterals { spec, .. }
            | CompileErrorKind::Predicates { spec, .. } => spec,
        }
    }

    /// Whether the state limit (or the candidate states it allows) was passed: the
    /// one a caller raises with `max_states`.
    pub fn is_state_limit(&self) -> bool {
        matches!(self.limit().0, LimitKind::States | LimitKind::Successors)
    }
}

/// A spec compiled for planners: its predicates and its automaton.
#[derive(Clone, Debug)]
pub struct CompiledSpec {
    /// The spec's name.
    pub name: String,
    /// Names of the state components the predicates read, in order.
    pub state: Vec<String>,
    /// p_0, p_1, ...: what the guards' literals read.
    pub predicates: Vec<Predicate>,
    /// The spec's `pred`s that are products of its predicates: how guards are read.
    pub names: Vec<NamedProduct>,
    /// The minimal automaton over the predicates.
    pub automaton: Automaton,
}

impl CompiledSpec {
    /// Every predicate's `mu` on one tape over the spec's state: output i is p_i.
    pub fn tape(&self) -> Tape {
        self.tape_over(self.state.len())
    }

    /// The same tape over rows of `width` components whose first are the spec's state
    /// (a rollout's rows, with the model's other components after them).
    pub fn tape_over(&self, width: usize) -> Tape {
        let mus: Vec<_> = self.predicates.iter().map(|p| p.mu.clone()).collect();
        Tape::new(&mus, width)
    }

    /// The regions its named preds describe (boxes and balls), with their names, in
    /// the order of `names`: what a picture of a plan draws.
    pub fn regions(&self) -> Vec<(String, crate::logic::region::Region)> {
        self.names
            .iter()
            .filter_map(|named| {
                let atoms: Option<Vec<_>> =
                    named.literals.iter().map(|&(i, holds)| Some((&self.predicates.get(i)?.mu, holds))).collect();
                Some((named.name.clone(), crate::logic::region::recognise(&atoms?)?))
            })
            .collect()
    }
}

/// Compiles every spec of a checked program.
pub fn compile_program(program: &Program, options: &CompileOptions) -> Result<Vec<CompiledSpec>, CompileError> {
    program.specs.iter().map(|s| compile_spec(program, s, options)).collect()
}

/// Compiles one spec of a checked program.
pub fn compile_spec(program: &Program, spec: &Spec, options: &CompileOptions) -> Result<CompiledSpec, CompileError> {
    let named = |kind: Limit| CompileError { kind: kind.named(&spec.name) };
    if spec.predicates.len() > options.max_predicates {
        return Err(named(Limit::Predicates { count: spec.predicates.len(), limit: options.max_predicates }));
    }
    let excluded = alphabet::exclusions(&spec.predicates, program.state.len(), options.alphabet);
    let nnf = spec.nnf();
    let proved_some = !excluded.cubes.is_empty();
    let automaton = match compile_nnf(&nnf, spec.predicates.len(), options, excluded.cubes) {
        // Past the node limit over S, S is every letter, which is sound (it holds every
        // realisable one): an automaton minimal over that S beats a refusal.
        Err(Limit::Nodes(_)) if proved_some => compile_nnf(&nnf, spec.predicates.len(), options, Vec::new()),
        other => other,
    }
    .map_err(named)?;
    Ok(CompiledSpec {
        name: spec.name.clone(),
        state: program.state.clone(),
        predicates: spec.predicates.clone(),
        names: spec.names.clone(),
        automaton,
    })
}

/// A failure before the spec's name is attached.
#[derive(Debug)]
pub(crate) enum Limit {
    States(usize),
    Nodes(usize),
    Transitions(usize),
    Successors(usize),
    /// A factored guard's literals, bounded by `max_nodes`.
    FactoredLiterals(usize),
    Predicates {
        count: usize,
        limit: usize,
    },
}

impl Limit {
    fn named(self, spec: &str) -> CompileErrorKind {
        let spec = spec.to_string();
        match self {
            Limit::States(limit) => CompileErrorKind::States { spec, limit },
            Limit::Nodes(limit) => CompileErrorKind::Nodes { spec, limit },
            Limit::Transitions(limit) => CompileErrorKind::Transitions { spec, limit },
            Limit::Successors(limit) => CompileErrorKind::Successors { spec, limit },
            Limit::FactoredLiterals(limit) => CompileErrorKind::FactoredLiterals { spec, limit },
            Limit::Predicates { count, limit } => CompileErrorKind::Predicates { spec, count, limit },
        }
    }
}

impl From<NodeLimitExceeded> for Limit {
    fn from(e: NodeLimitExceeded) -> Self {
        Limit::Nodes(e.0)
    }
}

impl From<ConstructionLimit> for Limit {
    fn from(e: ConstructionLimit) -> Self {
        match e {
            ConstructionLimit::States(n) => Limit::States(n),
            ConstructionLimit::Nodes(n) => Limit::Nodes(n),
            ConstructionLimit::Transitions(n) => Limit::Transitions(n),
            ConstructionLimit::Successors(n) => Limit::Successors(n),
        }
    }
}

/// The unminimised automaton, for tests that compare languages.
/// The automaton before minimisation (trimming nothing), for tests that compare
/// languages; `None` past the limits.
/// With the realisable alphabet the states are those reachable on letters of S.
pub fn construct_unminimized(program: &Program, spec: &Spec, options: &CompileOptions) -> Option<Automaton> {
    let excluded = alphabet::exclusions(&spec.predicates, program.state.len(), options.alphabet).cubes;
    let mut dd = Dd::new(options.max_nodes);
    let letters = Letters::new(&mut dd, spec.predicates.len(), options.alphabet, excluded).ok()?;
    let dfa = construct(&mut dd, &spec.nnf(), letters.inside, options).ok()?;
    let keep: Vec<bool> = vec![true; dfa.transitions.len()];
    let order: Vec<u32> = (0..dfa.transitions.len() as u32).collect();
    let unrestricted = |dd: &mut Dd, s: usize, target: u32| -> Result<Option<NodeId>, NodeLimitExceeded> {
        let Some(&raw) = dfa.unrestricted.get(s) else { return Ok(None) };
        let to = |leaf: u32| (dfa.state_of_leaf.get(&leaf) == Some(&target)) as u32;
        dd.map_leaves(raw, &mut HashMap::default(), &to).map(Some)
    };
    build(&mut dd, &dfa.transitions, &dfa.accepting, &keep, &order, &letters, &unrestricted, options).ok()
}

/// The alphabet S inside the diagram store: the predicates p_0..p_{k-1}, and the
/// letters outside S as one diagram.
struct Letters {
    predicates: usize,
    alphabet: Alphabet,
    exclusions: Vec<Cube>,
    /// The letters outside S (FALSE for the independent alphabet).
    outside: NodeId,
    /// The letters of S, its complement.
    inside: NodeId,
}

impl Letters {
    fn new(
        dd: &mut Dd,
        predicates: usize,
        alphabet: Alphabet,
        exclusions: Vec<Cube>,
    ) -> Result<Letters, NodeLimitExceeded> {
        let cubes = exclusions.iter().map(|c| dd.cube(c)).collect::<Result<Vec<_>, _>>()?;
        let outside = dd::fold_balanced(&cubes, &mut |a, b| dd.or(a, b))?.unwrap_or(NodeId::FALSE);
        let inside = dd.not(outside)?;
        Ok(Letters { predicates, alphabet, exclusions, outside, inside })
    }
}

/// Compiles a normal-form formula over `predicates` predicates.
pub(crate) fn compile_nnf(
    formula: &Nnf,
    predicates: usize,
    options: &CompileOptions,
    excluded: Vec<Cube>,
) -> Result<Automaton, Limit> {
    if predicates > options.max_predicates {
        return Err(Limit::Predicates { count: predicates, limit: options.max_predicates });
    }
    let mut dd = Dd::new(options.max_nodes);
    let letters = Letters::new(&mut dd, predicates, options.alphabet, excluded)?;
    let dfa = construct(&mut dd, formula, letters.inside, options)?;
    let mut best: Option<(usize, minimize::Quotient, ClassGraph, Vec<bool>)> = None;
    for initial_accepts in [false, true] {
        let mut accepting = dfa.accepting.clone();
        accepting[0] = initial_accepts;
        let q = minimize::minimize(&mut dd, &dfa.transitions, &accepting)?;
        let classes = ClassGraph::new(&dd, &q);
        let live = classes.co_reachable(&q.accepting);
        let size = live.iter().filter(|&&l| l).count().max(1);
        // On a tie the rejecting variant, tried first, stays.
        if best.as_ref().is_none_or(|(b, ..)| size < *b) {
            best = Some((size, q, classes, live));
        }
    }
    let (_, q, classes, live) = best.expect("two variants were tried");
    let order = classes.breadth_first(&live);
    let number: HashMap<u32, u32> = order.iter().enumerate().map(|(i, &c)| (c, i as u32)).collect();
    let renumbered: Vec<NodeId> = {
        let mut memo = HashMap::default();
        let mut out = Vec::with_capacity(order.len());
        for &c in &order {
            let sink = u32::MAX >> 1;
            out.push(
                dd.map_leaves(q.transitions[c as usize], &mut memo, &|t| number.get(&t).copied().unwrap_or(sink))?,
            );
        }
        out
    };
    let accepting: Vec<bool> = order.iter().map(|&c| q.accepting[c as usize]).collect();
    let keep: Vec<bool> = order.iter().map(|&c| live[c as usize]).collect();
    let identity: Vec<u32> = (0..order.len() as u32).collect();
    // A class's guards read from one of its states' transitions before restriction to
    // S: on S they are the class's own.
    let mut representative: HashMap<u32, usize> = HashMap::default();
    for (state, &class) in q.class_of.iter().enumerate() {
        representative.entry(class).or_insert(state);
    }
    let unrestricted = |dd: &mut Dd, s: usize, target: u32| -> Result<Option<NodeId>, NodeLimitExceeded> {
        let Some(&raw) = dfa.unrestricted.get(representative[&order[s]]) else { return Ok(None) };
        let to = |leaf: u32| {
            let state = dfa.state_of_leaf.get(&leaf);
            let class = state.map(|&st| q.class_of[st as usize]);
            (class.and_then(|c| number.get(&c)) == Some(&target)) as u32
        };
        dd.map_leaves(raw, &mut HashMap::default(), &to).map(Some)
    };
    build(&mut dd, &renumbered, &accepting, &keep, &identity, &letters, &unrestricted, options)
}

/// A state's guard into a target (both in the final numbering) read from its
/// transitions before restriction to S, where the construction kept them.
type Unrestricted<'a> = dyn Fn(&mut Dd, usize, u32) -> Result<Option<NodeId>, NodeLimitExceeded> + 'a;

/// Turns per-state diagrams (leaves: state numbers in `order`'s numbering, or any
/// number outside it for the sink) into an `Automaton` with guards.
#[allow(clippy::too_many_arguments)]
fn build(
    dd: &mut Dd,
    transitions: &[NodeId],
    accepting: &[bool],
    keep: &[bool],
    order: &[u32],
    letters: &Letters,
    unrestricted: &Unrestricted<'_>,
    options: &CompileOptions,
) -> Result<Automaton, Limit> {
    let n = order.len();
    let mut edges = Vec::new();
    // Guards are canonical diagrams, and many transitions share one: compute each
    // distinct guard's forms once.
    let mut forms: HashMap<NodeId, Guard> = HashMap::default();
    for s in 0..n {
        if !keep[s] {
            continue;
        }
        let t = transitions[s];
        let mut targets: Vec<u32> =
            dd.leaves(t).into_iter().filter(|&x| (x as usize) < n && keep[x as usize]).collect();
        targets.sort_unstable();
        for target in targets {
            // Exact on S and false outside it, as the forms read a guard.
            let g = dd.map_leaves(t, &mut HashMap::default(), &|x| (x == target) as u32)?;
            let g = dd.and(g, letters.inside)?;
            let guard = match forms.get(&g) {
                Some(known) => known.clone(),
                None => {
                    let guard = guard::forms(dd, g, letters, options, &mut |dd: &mut Dd| unrestricted(dd, s, target))?;
                    forms.insert(g, guard.clone());
                    guard
                }
            };
            edges.push((StateId::from_index(s), StateId::from_index(target as usize), guard));
        }
    }
    Ok(Automaton::from_parts(
        accepting.to_vec(),
        edges,
        letters.predicates,
        letters.alphabet,
        letters.exclusions.clone(),
    ))
}
