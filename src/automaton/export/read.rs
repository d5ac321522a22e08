//! Reads the compiled JSON back (`from_json`): every field checked, each error with
//! its path in the document, expressions however deep `compile` wrote them.

use std::fmt;
use std::sync::Arc;

use serde::Deserialize;
use serde_json::Value;

use super::layout::outside_strings;
use super::record::{SignedLiteral, SpecRecord, StateIndex};
use super::shared::{self, Unreadable};
use super::{FactoredRecord, GuardRecord, PrimesRecord, FORMAT, FORMAT_FACTORED, FORMAT_SHARED, FORMAT_SHARED_PRIMES};
use crate::automaton::{Alphabet, Automaton, CompiledSpec, Cube, Factored, Guard, Literal, StateId};
use crate::logic::{NamedProduct, Predicate};

/// Why a compiled JSON document was refused: where in the document, and what is
/// wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    kind: LoadErrorKind,
    path: String,
    message: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LoadErrorKind {
    NotJson,
    TooDeep,
    Format,
    Invalid,
}

impl LoadError {
    /// Where in the document, such as `specs[0].automaton.transitions[3].to`; empty for
    /// the document as a whole.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// What is wrong there.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// Whether the text is not JSON at all (or is cut short).
    pub fn is_not_json(&self) -> bool {
        self.kind == LoadErrorKind::NotJson
    }

    /// Whether the JSON nests deeper than [`MAX_JSON_DEPTH`].
    pub fn is_too_deep(&self) -> bool {
        self.kind == LoadErrorKind::TooDeep
    }

    /// Whether `format` is missing or names another format than this specc reads.
    pub fn is_unsupported_format(&self) -> bool {
        self.kind == LoadErrorKind::Format
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "at {}: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for LoadError {}

fn refused(kind: LoadErrorKind, path: &str, message: String) -> LoadError {
    LoadError { kind, path: path.to_string(), message }
}

fn err(path: &str, message: impl Into<String>) -> LoadError {
    refused(LoadErrorKind::Invalid, path, message.into())
}

/// Reads compiled specs from JSON text: the `{"format", "specs": [...]}` document, or
/// one spec object on its own.
///
/// Reads what `compile` writes however deep its expressions (a chain of `def`s nests
/// as deep as it is long): nesting is measured first, refused past
/// [`MAX_JSON_DEPTH`], and the file is read on a stack sized for it.
pub fn from_json(text: &str) -> Result<Vec<CompiledSpec>, LoadError> {
    let depth = nesting_depth(text);
    if depth > MAX_JSON_DEPTH {
        let message = format!("the JSON nests {depth} levels deep, more than the {MAX_JSON_DEPTH} specc reads");
        return Err(refused(LoadErrorKind::TooDeep, "", message));
    }
    // Parsing, reading the expressions and dropping the parsed document each recurse
    // once per level; a generous bound per level, as the stack is only reserved.
    let stack = (1 << 20) + depth * STACK_PER_LEVEL;
    stacker::grow(stack, || from_json_within(text))
}

/// Nesting of a compiled file that `from_json` reads: what a chain of 100 000 `def`s
/// makes, far past the default `--max-expanded`.
pub const MAX_JSON_DEPTH: usize = 100_000;
const STACK_PER_LEVEL: usize = 4 << 10;

/// The deepest nesting of `[` and `{` in JSON text, strings skipped.
fn nesting_depth(text: &str) -> usize {
    let (mut depth, mut deepest) = (0usize, 0usize);
    for (_, b) in outside_strings(text) {
        match b {
            b'[' | b'{' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

fn from_json_within(text: &str) -> Result<Vec<CompiledSpec>, LoadError> {
    let mut reader = serde_json::Deserializer::from_str(text);
    // Depth is bounded above, and the stack sized for it.
    reader.disable_recursion_limit();
    let doc = Value::deserialize(&mut reader).and_then(|doc| reader.end().map(|()| doc));
    let doc = doc.map_err(|e| refused(LoadErrorKind::NotJson, "", format!("not valid JSON: {e}")))?;
    let specs = match doc.get("specs") {
        Some(list) => {
            match doc.get("format").and_then(Value::as_str) {
                Some(FORMAT | FORMAT_SHARED | FORMAT_FACTORED | FORMAT_SHARED_PRIMES) => {}
                Some(other) => {
                    let message = format!(
                        "unsupported format `{other}`; this specc reads `{FORMAT}`, `{FORMAT_SHARED}`, `{FORMAT_FACTORED}` and `{FORMAT_SHARED_PRIMES}`"
                    );
                    return Err(refused(LoadErrorKind::Format, "format", message));
                }
                None => {
                    let message = format!("missing field `format` (expected `{FORMAT}`)");
                    return Err(refused(LoadErrorKind::Format, "", message));
                }
            }
            list.as_array()
                .ok_or_else(|| err("specs", "expected an array"))?
                .iter()
                .enumerate()
                .map(|(i, s)| spec_from_json(s, &format!("specs[{i}]")))
                .collect::<Result<Vec<_>, _>>()?
        }
        None => vec![spec_from_json(&doc, "")?],
    };
    Ok(specs)
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn spec_from_json(v: &Value, path: &str) -> Result<CompiledSpec, LoadError> {
    let record: SpecRecord = serde_path_to_error::deserialize(v).map_err(|e| {
        // The path below the spec, as `automaton.transitions[3].to` (`.` when at the spec).
        let below = e.path().to_string();
        let at = if below == "." { path.to_string() } else { join(path, &below) };
        err(&at, e.into_inner().to_string())
    })?;
    spec_from_record(record, path)
}

fn spec_from_record(record: SpecRecord, path: &str) -> Result<CompiledSpec, LoadError> {
    let SpecRecord {
        name,
        state,
        shared: shared_records,
        predicates: predicate_records,
        shared_primes: shared_prime_records,
        names: name_records,
        alphabet,
        exclusions,
        automaton,
    } = record;
    let shared_path = join(path, "shared");
    let mut shared = Vec::with_capacity(shared_records.len());
    for (k, tree) in shared_records.into_iter().enumerate() {
        let e = shared::read(tree, &shared, state.len()).map_err(|u| unreadable(u, &format!("{shared_path}[{k}]")))?;
        shared.push(std::sync::Arc::new(e));
    }
    let preds_path = join(path, "predicates");
    let mut predicates = Vec::new();
    for (i, p) in predicate_records.into_iter().enumerate() {
        let pp = format!("{preds_path}[{i}]");
        let mu = shared::read(p.expr, &shared, state.len()).map_err(|u| unreadable(u, &join(&pp, "expr")))?;
        let mut predicate = Predicate::from_mu(mu, p.text, &state);
        // Files from before the readings existed read each predicate by its `mu`.
        if let (Some(holds), Some(fails)) = (p.holds, p.fails) {
            (predicate.holds, predicate.fails) = (holds, fails);
        }
        if let Some(preds) = p.preds {
            predicate.preds = preds;
        }
        predicates.push(predicate);
    }
    let k = predicates.len();
    let names_path = join(path, "names");
    let names = name_records
        .into_iter()
        .enumerate()
        .map(|(i, n)| {
            let product = cube(&n.product, &|| format!("{names_path}[{i}].product"), k)?;
            let literals = product.iter().map(|l| (l.var as usize, l.positive)).collect();
            Ok(NamedProduct { name: n.name, literals })
        })
        .collect::<Result<Vec<_>, LoadError>>()?;
    let primes_path = join(path, "shared_primes");
    let shared_primes = shared_prime_records
        .iter()
        .enumerate()
        .map(|(j, list)| cubes(list, &format!("{primes_path}[{j}]"), k).map(Arc::from))
        .collect::<Result<Vec<Arc<[Cube]>>, LoadError>>()?;
    let apath = join(path, "automaton");
    let states_path = join(&apath, "states");
    let n = automaton.states.len();
    if n == 0 {
        return Err(err(&states_path, "an automaton has at least one state"));
    }
    if index(automaton.initial, &join(&apath, "initial"), n, "state")? != 0 {
        return Err(err(&join(&apath, "initial"), "specc automata start in state 0"));
    }
    let mut accepting = vec![false; n];
    let acc_path = join(&apath, "accepting");
    for (i, &s) in automaton.accepting.iter().enumerate() {
        accepting[index(s, &format!("{acc_path}[{i}]"), n, "state")?] = true;
    }
    for (i, s) in automaton.states.iter().enumerate() {
        if s.id.0 != i as u64 {
            return Err(err(
                &format!("{states_path}[{i}].id"),
                format!("state {i} has id {}: ids are the indices", s.id.0),
            ));
        }
        if s.accepting != accepting[i] {
            let listed = if accepting[i] { "is" } else { "is not" };
            return Err(err(
                &format!("{states_path}[{i}].accepting"),
                format!("disagrees with `accepting`, where state {i} {listed} listed"),
            ));
        }
    }
    let tpath = join(&apath, "transitions");
    let mut edges = Vec::new();
    for (i, t) in automaton.transitions.iter().enumerate() {
        let p = format!("{tpath}[{i}]");
        let from = index(t.from, &join(&p, "from"), n, "state")?;
        let to = index(t.to, &join(&p, "to"), n, "state")?;
        let guard = match &t.guard {
            GuardRecord::Products(products) => {
                let cover: Arc<[Cube]> = cubes(products, &join(&p, "guard"), k)?.into();
                let primes = match &t.primes {
                    Some(PrimesRecord::Listed(pr)) => cubes(pr, &join(&p, "primes"), k)?.into(),
                    Some(PrimesRecord::Shared(j)) => {
                        let entry = usize::try_from(*j).ok().and_then(|j| shared_primes.get(j));
                        entry.cloned().ok_or_else(|| {
                            let there = shared_primes.len();
                            err(&join(&p, "primes"), format!("names entry {j} of `shared_primes`, which has {there}"))
                        })?
                    }
                    None => cover.clone(),
                };
                Guard::Products { cover, primes }
            }
            GuardRecord::Factored(tree) => {
                if t.primes.is_some() {
                    return Err(err(
                        &join(&p, "primes"),
                        "a factored guard has no `primes`: it is weighed as its tree",
                    ));
                }
                Guard::Factored(factored(tree, &join(&p, "guard"), k)?)
            }
        };
        edges.push((StateId::from_index(from), StateId::from_index(to), guard));
    }
    // Files from before the alphabet existed were compiled over every letter.
    let alphabet = match alphabet {
        None => Alphabet::Independent,
        Some(name) => {
            name.parse().map_err(|_| err(&join(path, "alphabet"), "expected \"realisable\" or \"independent\""))?
        }
    };
    let exclusions = cubes(&exclusions, &join(path, "exclusions"), k)?;
    super::guards::check(&edges, &exclusions).map_err(|f| err(&format!("{tpath}[{}]", f.transition), f.message))?;
    let automaton = Automaton::from_parts(accepting, edges, k, alphabet, exclusions);
    Ok(CompiledSpec { name, state, predicates, names, automaton })
}

fn index(i: StateIndex, path: &str, below: usize, what: &str) -> Result<usize, LoadError> {
    match usize::try_from(i.0) {
        Ok(i) if i < below => Ok(i),
        _ => Err(err(path, format!("{what} {} does not exist (there are {below})", i.0))),
    }
}

fn cubes(records: &[Vec<SignedLiteral>], path: &str, k: usize) -> Result<Vec<Cube>, LoadError> {
    records.iter().enumerate().map(|(i, c)| cube(c, &|| format!("{path}[{i}]"), k)).collect()
}

/// A factored guard's tree over `k` predicates; `path` names the node (operand i of
/// a junction is `.and[i]` or `.or[i]`).
fn factored(record: &FactoredRecord, path: &str, k: usize) -> Result<Factored, LoadError> {
    match record {
        FactoredRecord::Literal(l) => {
            let (var, positive) = l.predicate();
            if var >= k as u64 {
                return Err(err(path, format!("literal {} names predicate p{var}, but there are {k} predicates", l.0)));
            }
            Ok(Factored::Literal(Literal { var: var as u32, positive }))
        }
        FactoredRecord::And(parts) | FactoredRecord::Or(parts) => {
            let conj = matches!(record, FactoredRecord::And(_));
            let key = if conj { "and" } else { "or" };
            if !conj && parts.is_empty() {
                return Err(err(path, "an empty `or` is false, and a false guard is written as no transition"));
            }
            let parts = parts
                .iter()
                .enumerate()
                .map(|(i, p)| factored(p, &format!("{path}.{key}[{i}]"), k))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(if conj { Factored::And(parts) } else { Factored::Or(parts) })
        }
    }
}

/// A product of literals over `k` predicates, sorted; no predicate twice. `path` is
/// made only for an error: a large automaton has millions of literals, and formatting
/// each one's path was a quarter of reading it.
fn cube(literals: &[SignedLiteral], path: &dyn Fn() -> String, k: usize) -> Result<Cube, LoadError> {
    let mut cube: Cube = Vec::with_capacity(literals.len());
    for (j, &l) in literals.iter().enumerate() {
        let lp = || format!("{}[{j}]", path());
        let (var, positive) = l.predicate();
        if var >= k as u64 {
            return Err(err(&lp(), format!("literal {} names predicate p{var}, but there are {k} predicates", l.0)));
        }
        if cube.iter().any(|x| u64::from(x.var) == var) {
            return Err(err(&lp(), format!("predicate p{var} appears twice in one product")));
        }
        cube.push(Literal { var: var as u32, positive });
    }
    cube.sort();
    Ok(cube)
}

/// The error for a tree that does not read, its path going down to the offending
/// node (operand i of a tree is item i + 1 of its array).
fn unreadable(u: Unreadable, path: &str) -> LoadError {
    let at: String = u.trail.iter().map(|k| format!("[{k}]")).collect();
    err(&format!("{path}{at}"), u.message)
}
