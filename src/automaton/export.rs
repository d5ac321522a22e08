//! Compiled specs to and from text: the versioned JSON a planner loads
//! (`specc-compiled/1`; `/2` with shared expressions, `/3` with factored guards, `/4`
//! with shared Blake forms; docs/compiled-format.md),
//! Graphviz DOT, HOA v1 and a readable listing for people and snapshot tests. Loading
//! validates everything and reports the first problem as a typed error.

use std::fmt::Write as _;

use rustc_hash::FxHashMap as HashMap;
use serde_json::Value;

use super::{Alphabet, Automaton, CompiledSpec, Cube, Factored, Guard, Literal, StateId};
use crate::logic::NamedProduct;

/// The format tag of compiled JSON whose expressions are all trees.
pub const FORMAT: &str = "specc-compiled/1";

/// The format tag of compiled JSON in which some spec has a `shared` list of
/// expressions named by `["ref", k]`.
pub const FORMAT_SHARED: &str = "specc-compiled/2";

/// The format tag of compiled JSON in which some guard is factored (an and/or tree,
/// docs/compiler.md section 5); it may share expressions as `/2` does.
pub const FORMAT_FACTORED: &str = "specc-compiled/3";

/// The format tag of compiled JSON in which some spec has a `shared_primes` list of
/// Blake forms that transitions name by index; it may have what `/2` and `/3` add.
/// Readers refuse tags other than these four.
pub const FORMAT_SHARED_PRIMES: &str = "specc-compiled/4";

/// A Blake form of more literals than this that two transitions of a spec have is
/// written once, in `shared_primes`: a long task's counter repeats a few guards
/// thousands of times (long_6013: 56 MB of JSON, 98% of it primes, 23 distinct).
pub const SHARE_PRIMES_ABOVE: usize = 64;

mod guards;
mod layout;
mod read;
mod record;
mod shared;

use layout::Layout;
pub use read::{from_json, LoadError, MAX_JSON_DEPTH};
pub use record::{
    AutomatonRecord, CompiledFile, ExprTree, FactoredRecord, GuardRecord, NameRecord, Operator, PredicateRecord,
    PrimesRecord, SignedLiteral, SpecRecord, StateIndex, StateRecord, TransitionRecord,
};

fn signed(l: &Literal) -> SignedLiteral {
    SignedLiteral(if l.positive { l.var as i64 } else { -(l.var as i64 + 1) })
}

fn cubes_record(cubes: &[Cube]) -> Vec<Vec<SignedLiteral>> {
    cubes.iter().map(|c| c.iter().map(signed).collect()).collect()
}

fn tree_record(tree: &Factored) -> FactoredRecord {
    match tree {
        Factored::Literal(l) => FactoredRecord::Literal(signed(l)),
        Factored::And(parts) => FactoredRecord::And(parts.iter().map(tree_record).collect()),
        Factored::Or(parts) => FactoredRecord::Or(parts.iter().map(tree_record).collect()),
    }
}

/// A transition's guard and Blake form as written: the Blake form only where it
/// differs from the cover (by its index in `shared` where it is there), a factored
/// guard as its tree.
fn guard_record(g: &Guard, shared: &HashMap<&[Cube], u64>) -> (GuardRecord, Option<PrimesRecord>) {
    match g {
        Guard::Products { cover, primes } => {
            // A reader missing `primes` uses `guard`: written only where they differ.
            let written = (!same_products(primes, cover)).then(|| match shared.get(&primes[..]) {
                Some(&k) => PrimesRecord::Shared(k),
                None => PrimesRecord::Listed(cubes_record(primes)),
            });
            (GuardRecord::Products(cubes_record(cover)), written)
        }
        Guard::Factored(tree) => (GuardRecord::Factored(tree_record(tree)), None),
    }
}

/// The Blake forms of more than [`SHARE_PRIMES_ABOVE`] literals that more than one
/// transition has, in order of first use, and each one's index.
fn shared_primes<'g>(transitions: &[(StateId, StateId, &'g Guard)]) -> (Vec<&'g [Cube]>, HashMap<&'g [Cube], u64>) {
    let mut uses: HashMap<&[Cube], usize> = HashMap::default();
    let mut order = Vec::new();
    for (_, _, g) in transitions {
        if let Guard::Products { cover, primes } = g {
            let literals: usize = primes.iter().map(Vec::len).sum();
            if literals > SHARE_PRIMES_ABOVE && !same_products(primes, cover) {
                let n = uses.entry(&primes[..]).or_insert(0);
                if *n == 0 {
                    order.push(&primes[..]);
                }
                *n += 1;
            }
        }
    }
    let list: Vec<&[Cube]> = order.into_iter().filter(|p| uses[p] > 1).collect();
    let index = list.iter().enumerate().map(|(k, &p)| (p, k as u64)).collect();
    (list, index)
}

/// A guard as people read it: `p0 & !p3 | p1`, `true` for the empty product.
pub fn guard_text(cubes: &[Cube]) -> String {
    if cubes.is_empty() {
        return "false".into();
    }
    cubes
        .iter()
        .map(|c| {
            if c.is_empty() {
                "true".to_string()
            } else {
                c.iter()
                    .map(|l| format!("{}p{}", if l.positive { "" } else { "!" }, l.var))
                    .collect::<Vec<_>>()
                    .join(" & ")
            }
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

/// One compiled spec as its record.
pub fn spec_record(spec: &CompiledSpec) -> SpecRecord {
    let a = &spec.automaton;
    let roots: Vec<&crate::logic::Expr> = spec.predicates.iter().map(|p| &p.mu).collect();
    let (trees, shared) = shared::write(&roots);
    let predicates = spec
        .predicates
        .iter()
        .zip(trees)
        .enumerate()
        .map(|(i, (p, expr))| PredicateRecord {
            index: i,
            text: p.text.clone(),
            holds: Some(p.holds.clone()),
            fails: Some(p.fails.clone()),
            preds: Some(p.preds.clone()),
            mu: p.mu.display(&spec.state).to_string(),
            expr,
        })
        .collect();
    let names = spec
        .names
        .iter()
        .map(|n| NameRecord { name: n.name.clone(), product: product(n).iter().map(signed).collect() })
        .collect();
    let state = |s: StateId| StateIndex(s.as_u32().into());
    let states = a.states().map(|s| StateRecord { id: state(s), accepting: a.is_accepting(s) }).collect();
    let edges = a.transitions();
    let (shared_list, shared_index) = shared_primes(&edges);
    let transitions = edges
        .iter()
        .map(|&(f, t, g)| {
            let (guard, primes) = guard_record(g, &shared_index);
            TransitionRecord { from: state(f), to: state(t), guard, primes }
        })
        .collect();
    SpecRecord {
        name: spec.name.clone(),
        state: spec.state.clone(),
        shared,
        predicates,
        shared_primes: shared_list.into_iter().map(cubes_record).collect(),
        names,
        alphabet: Some(a.alphabet().name().to_string()),
        exclusions: cubes_record(a.exclusions()),
        automaton: AutomatonRecord {
            states,
            initial: state(a.initial()),
            accepting: a.accepting().map(state).collect(),
            transitions,
        },
    }
}

/// The format tag of a file of these specs: one that shares nothing and factors no
/// guard is specc-compiled/1, which older readers read.
fn format_of(specs: &[SpecRecord]) -> &'static str {
    let factored = |s: &SpecRecord| s.automaton.transitions.iter().any(|t| matches!(t.guard, GuardRecord::Factored(_)));
    if specs.iter().any(|s| !s.shared_primes.is_empty()) {
        FORMAT_SHARED_PRIMES
    } else if specs.iter().any(factored) {
        FORMAT_FACTORED
    } else if specs.iter().any(|s| !s.shared.is_empty()) {
        FORMAT_SHARED
    } else {
        FORMAT
    }
}

/// Compiled specs as the JSON document planners load.
pub fn to_json(specs: &[CompiledSpec]) -> Value {
    let specs: Vec<SpecRecord> = specs.iter().map(spec_record).collect();
    let file = CompiledFile { format: format_of(&specs).to_string(), specs };
    serde_json::to_value(file).expect("a compiled file serialises: strings, numbers and arrays")
}

/// The JSON document as `specc compile` writes it: pretty at the top, and every array
/// or object that fits on one line (a transition, a predicate's tree) kept on one, so
/// that a product of twelve literals is one line and not fourteen. Deep trees stay
/// linear in size: below `JSON_DEEPEST` levels a value is written on one line.
pub fn to_json_text(specs: &[CompiledSpec]) -> String {
    let mut records: Vec<SpecRecord> = specs.iter().map(spec_record).collect();
    let format = format_of(&records);
    // The transitions go into the layout one compact string each, never as Values.
    let transitions: Vec<Vec<TransitionRecord>> =
        records.iter_mut().map(|r| std::mem::take(&mut r.automaton.transitions)).collect();
    let file = CompiledFile { format: format.to_string(), specs: records };
    let mut layout =
        Layout::of(serde_json::to_value(file).expect("a compiled file serialises: strings, numbers and arrays"));
    // No specs is `"specs": []`, written as text.
    let spec_layouts = match layout.entry("specs") {
        Some(Layout::Array(specs)) => specs.as_mut_slice(),
        _ => &mut [],
    };
    for (spec, transitions) in spec_layouts.iter_mut().zip(transitions) {
        if transitions.is_empty() {
            continue;
        }
        let text = |t: TransitionRecord| {
            Layout::whole(serde_json::to_string(&t).expect("a transition serialises: numbers and arrays"))
        };
        let items = Layout::Array(transitions.into_iter().map(text).collect());
        if let Some(slot) = spec.entry("automaton").and_then(|a| a.entry("transitions")) {
            *slot = items;
        }
    }
    let mut out = String::new();
    layout.write(0, &mut out);
    out.push('\n');
    out
}

/// A listing for people and snapshots: predicates in the spec's words, the preds that
/// name products, states, and guards read by name with their sizes.
pub fn to_text(spec: &CompiledSpec) -> String {
    let a = &spec.automaton;
    let reader = spec.reader();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "spec {}: {} states, {} transitions, {} predicates, {}",
        spec.name,
        a.num_states(),
        a.num_transitions(),
        spec.predicates.len(),
        alphabet_text(a)
    );
    for (i, p) in spec.predicates.iter().enumerate() {
        let of = if p.preds.is_empty() { String::new() } else { format!("in {}; ", p.preds.join(", ")) };
        let _ = writeln!(out, "  p{i}: {}    ({of}mu = {})", p.holds, p.mu.display(&spec.state));
    }
    for n in &spec.names {
        let literals: Vec<String> =
            n.literals.iter().map(|&(i, positive)| format!("{}p{i}", if positive { "" } else { "!" })).collect();
        let _ = writeln!(out, "  {} = {}", n.name, literals.join(" & "));
    }
    for e in a.exclusions() {
        let _ = writeln!(out, "  never: {}", reader.product(e));
    }
    let transitions = a.transitions();
    for s in 0..a.num_states() {
        let id = StateId::from_index(s);
        let mut tags = Vec::new();
        if id == a.initial() {
            tags.push("initial");
        }
        if a.is_accepting(id) {
            tags.push("accepting");
        }
        let _ = writeln!(
            out,
            "state {s}{}",
            if tags.is_empty() { String::new() } else { format!(" [{}]", tags.join(", ")) }
        );
        for (_, t, g) in leaving(&transitions, id) {
            let forms = match g.primes() {
                Some(primes) => format!("{} primes", primes.len()),
                None => "factored".to_string(),
            };
            let _ = writeln!(out, "  -> {}  {}    (size {}, {forms})", t.0, reader.read_guard(g), g.size());
        }
    }
    out
}

/// The transitions out of `id` in a list sorted by source (`Automaton::transitions`):
/// a slice found by bisection, so that writing every state's is not quadratic (a
/// 99 002-state counter took 18 s to print by filtering the whole list per state).
fn leaving<'a, 'g>(
    transitions: &'a [(StateId, StateId, &'g Guard)],
    id: StateId,
) -> &'a [(StateId, StateId, &'g Guard)] {
    let start = transitions.partition_point(|(f, _, _)| *f < id);
    let end = start + transitions[start..].partition_point(|(f, _, _)| *f == id);
    &transitions[start..end]
}

/// "realisable alphabet (n exclusions)" or "independent alphabet".
fn alphabet_text(a: &Automaton) -> String {
    match a.alphabet() {
        Alphabet::Independent => "independent alphabet".to_string(),
        Alphabet::Realisable => format!("realisable alphabet ({} exclusions)", a.exclusions().len()),
    }
}

/// Graphviz DOT: accepting states double circles, guards as edge labels read by name,
/// one product per line, and a legend of the predicates and the preds that name them.
pub fn to_dot(spec: &CompiledSpec) -> String {
    let a = &spec.automaton;
    let reader = spec.reader();
    let transitions = a.transitions();
    // A self-loop's label sits between its neighbours: the ranks stand apart by its
    // longest line (10 pt text is about 0.07 inch a character).
    let widest = transitions
        .iter()
        .filter(|(f, t, _)| f == t)
        .flat_map(|(_, _, g)| reader.guard_lines(g))
        .map(|p| p.chars().count())
        .max()
        .unwrap_or(0);
    let ranksep = (widest as f64 * 0.07).max(0.5);
    let mut out = format!(
        "digraph \"{}\" {{\n  rankdir=LR;\n  ranksep={ranksep:.2};\n  node [shape=circle];\n  edge [fontsize=10];\n  start [shape=point];\n",
        escape(&spec.name)
    );
    let _ = writeln!(out, "  // {}", alphabet_text(a));
    for s in 0..a.num_states() {
        let shape = if a.is_accepting(StateId::from_index(s)) { "doublecircle" } else { "circle" };
        let _ = writeln!(out, "  q{s} [label=\"{s}\", shape={shape}];");
    }
    let _ = writeln!(out, "  start -> q{};", a.initial().0);
    for (f, t, g) in &transitions {
        // `\l` ends a left-justified line in a Graphviz label.
        let lines: String = reader.guard_lines(g).iter().map(|p| format!("{}\\l", escape(p))).collect();
        let label = if lines.is_empty() { "false".to_string() } else { lines };
        let _ = writeln!(out, "  q{} -> q{} [label=\"{label}\"];", f.0, t.0);
    }
    let mut legend = String::new();
    for n in &spec.names {
        let parts: Vec<String> =
            n.literals.iter().map(|&(i, positive)| reader.literal(Literal { var: i as u32, positive })).collect();
        legend.push_str(&format!("{} = {}\\l", escape(&n.name), escape(&parts.join(" & "))));
    }
    for (i, p) in spec.predicates.iter().enumerate() {
        if !spec.names.iter().any(|n| n.literals.iter().any(|&(j, _)| j == i)) {
            legend.push_str(&format!("{}\\l", escape(&p.holds)));
        }
    }
    if !legend.is_empty() {
        let _ = writeln!(out, "  legend [shape=note, fontsize=10, label=\"{legend}\"];");
    }
    out.push_str("}\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// HOA's atomic proposition names: each predicate as `mu >= 0`, which is what it means
/// and, unlike its source text, tells apart the two predicates of `x in [a, b]` (tools
/// such as Spot refuse an automaton that names one proposition twice). Two predicates
/// whose `mu` print alike (`-(1)` and the constant `-1`, say) get their index added.
fn ap_names(spec: &CompiledSpec) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    spec.predicates
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let name = format!("{} >= 0", p.mu.display(&spec.state));
            if seen.insert(name.clone()) {
                name
            } else {
                format!("{name} (p{i})")
            }
        })
        .collect()
}

/// HOA v1. HOA has no finite-word acceptance, so accepting states carry set 0 under
/// `Inf(0)` and a header comment says that acceptance is on finite words.
pub fn to_hoa(spec: &CompiledSpec) -> String {
    let a = &spec.automaton;
    let k = spec.predicates.len();
    let mut out = String::from("HOA: v1\n");
    let _ = writeln!(out, "name: \"{}\"", escape(&spec.name));
    let _ = writeln!(out, "/* specc: acceptance is on finite words: a finite trace is accepted iff its run ends in a state of set 0. Missing transitions go to a rejecting sink. */");
    let _ = writeln!(out, "/* specc: {}: letters no state gives are don't-cares. */", alphabet_text(a));
    let _ = writeln!(out, "States: {}", a.num_states());
    let _ = writeln!(out, "Start: {}", a.initial().0);
    let aps: Vec<String> = ap_names(spec).iter().map(|name| format!("\"{}\"", escape(name))).collect();
    let _ = writeln!(out, "AP: {k}{}{}", if k > 0 { " " } else { "" }, aps.join(" "));
    let _ = writeln!(out, "Acceptance: 1 Inf(0)");
    let _ = writeln!(out, "acc-name: Buchi");
    let _ = writeln!(out, "properties: trans-labels explicit-labels state-acc deterministic");
    out.push_str("--BODY--\n");
    let transitions = a.transitions();
    for s in 0..a.num_states() {
        let id = StateId::from_index(s);
        let _ = writeln!(out, "State: {s}{}", if a.is_accepting(id) { " {0}" } else { "" });
        for (_, t, g) in leaving(&transitions, id) {
            let hoa_literal = |l: Literal| format!("{}{}", if l.positive { "" } else { "!" }, l.var);
            let label = match g {
                Guard::Products { cover, .. } => cover
                    .iter()
                    .map(|c| {
                        if c.is_empty() {
                            "t".to_string()
                        } else {
                            c.iter().map(|&l| hoa_literal(l)).collect::<Vec<_>>().join("&")
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(" | "),
                Guard::Factored(tree) => tree.text(&hoa_literal).replace("true", "t").replace("false", "f"),
            };
            let _ = writeln!(out, "  [{label}] {}", t.0);
        }
    }
    out.push_str("--END--\n");
    out
}

fn same_products(a: &[Cube], b: &[Cube]) -> bool {
    let mut a: Vec<&Cube> = a.iter().collect();
    let mut b: Vec<&Cube> = b.iter().collect();
    a.sort();
    b.sort();
    a == b
}

/// A named product as a cube of literals.
fn product(n: &NamedProduct) -> Cube {
    n.literals.iter().map(|&(i, positive)| Literal { var: i as u32, positive }).collect()
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::logic::{Expr, Predicate};

    #[test]
    fn hoa_names_each_proposition_once() {
        let mut spec =
            crate::compile_str("state x\nspec s = F (x in [0, 1])\n", &Default::default(), &Default::default())
                .expect("a valid spec")
                .remove(0);
        // Two more that print alike: a negated 1 and the constant -1.
        spec.predicates.push(Predicate::from_mu(Expr::Neg(Arc::new(Expr::constant(1.0))), "-(1)".into(), &spec.state));
        spec.predicates.push(Predicate::from_mu(Expr::constant(-1.0), "-1".into(), &spec.state));
        assert_eq!(ap_names(&spec), ["x - 0 >= 0", "1 - x >= 0", "-1 >= 0", "-1 >= 0 (p3)"]);
    }
}
