//! Compiled specs to and from text: the versioned JSON a planner loads
//! (`specc-compiled/1`, documented in docs/compiled-format.md), Graphviz DOT, HOA v1
//! and a readable listing for people and snapshot tests. Loading validates everything
//! and reports the first problem as a typed error.

use std::fmt::{self, Write as _};
use std::sync::Arc;

use serde::Deserialize;
use serde_json::{json, Value};

use super::{Alphabet, Automaton, CompiledSpec, Cube, Guard, Literal, StateId};
use crate::logic::{Expr, NamedProduct, Predicate};

/// The format tag of compiled JSON; readers refuse any other.
pub const FORMAT: &str = "specc-compiled/1";

fn signed(l: &Literal) -> i64 {
    if l.positive {
        l.var as i64
    } else {
        -(l.var as i64 + 1)
    }
}

fn cubes_json(cubes: &[Cube]) -> Value {
    Value::Array(cubes.iter().map(|c| Value::Array(c.iter().map(|l| json!(signed(l))).collect())).collect())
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
                c.iter().map(|l| format!("{}p{}", if l.positive { "" } else { "!" }, l.var)).collect::<Vec<_>>().join(" & ")
            }
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

/// The expression tree of a predicate's `mu`, as nested arrays.
pub fn expr_json(e: &Expr) -> Value {
    // `Value::Array` built by hand: `json!` would copy each operand's tree through
    // `to_value`, which costs the square of the depth for a chain of defs.
    let tagged = |tag: &str, args: Vec<Value>| {
        let mut v = Vec::with_capacity(args.len() + 1);
        v.push(Value::String(tag.to_string()));
        v.extend(args);
        Value::Array(v)
    };
    let list = |tag: &str, args: &[Expr]| tagged(tag, args.iter().map(expr_json).collect());
    match e {
        Expr::Const(c) => json!(["const", c.get()]),
        Expr::Var(i) => json!(["var", i]),
        Expr::Neg(a) => tagged("neg", vec![expr_json(a)]),
        Expr::Add(a, b) => tagged("add", vec![expr_json(a), expr_json(b)]),
        Expr::Sub(a, b) => tagged("sub", vec![expr_json(a), expr_json(b)]),
        Expr::Mul(a, b) => tagged("mul", vec![expr_json(a), expr_json(b)]),
        Expr::Div(a, b) => tagged("div", vec![expr_json(a), expr_json(b)]),
        Expr::Abs(a) => tagged("abs", vec![expr_json(a)]),
        Expr::Sqrt(a) => tagged("sqrt", vec![expr_json(a)]),
        Expr::Exp(a) => tagged("exp", vec![expr_json(a)]),
        Expr::Sin(a) => tagged("sin", vec![expr_json(a)]),
        Expr::Cos(a) => tagged("cos", vec![expr_json(a)]),
        Expr::Min(v) => list("min", v),
        Expr::Max(v) => list("max", v),
        Expr::Norm(v) => list("norm", v),
    }
}

/// One compiled spec as a JSON object.
pub fn spec_json(spec: &CompiledSpec) -> Value {
    let a = &spec.automaton;
    let predicates: Vec<Value> = spec
        .predicates
        .iter()
        .enumerate()
        .map(|(i, p)| {
            json!({
                "index": i, "text": p.text, "holds": p.holds, "fails": p.fails, "preds": p.preds,
                "mu": p.mu.display(&spec.state).to_string(), "expr": expr_json(&p.mu),
            })
        })
        .collect();
    let names: Vec<Value> = spec.names.iter().map(|n| json!({"name": n.name, "product": cubes_json(&[product(n)])[0]})).collect();
    let states: Vec<Value> = (0..a.num_states()).map(|s| json!({"id": s, "accepting": a.is_accepting(StateId(s as u32))})).collect();
    let transitions: Vec<Value> = a
        .transitions()
        .into_iter()
        .map(|(f, t, g)| {
            let mut edge = json!({"from": f.0, "to": t.0, "guard": cubes_json(&g.cover)});
            // A reader missing `primes` uses `guard`: written only where they differ.
            if !same_products(&g.primes, &g.cover) {
                edge["primes"] = cubes_json(&g.primes);
            }
            edge
        })
        .collect();
    json!({
        "name": spec.name,
        "state": spec.state,
        "predicates": predicates,
        "names": names,
        "alphabet": a.alphabet().name(),
        "exclusions": cubes_json(a.exclusions()),
        "automaton": {
            "states": states,
            "initial": a.initial().0,
            "accepting": a.accepting().map(|s| s.0).collect::<Vec<_>>(),
            "transitions": transitions,
        }
    })
}

/// Compiled specs as the JSON document planners load.
pub fn to_json(specs: &[CompiledSpec]) -> Value {
    json!({"format": FORMAT, "specs": specs.iter().map(spec_json).collect::<Vec<_>>()})
}

/// The JSON document as `specc compile` writes it: pretty at the top, and every array
/// or object that fits on one line (a transition, a predicate's tree) kept on one, so
/// that a product of twelve literals is one line and not fourteen. Deep trees stay
/// linear in size: below `JSON_DEEPEST` levels a value is written on one line.
pub fn to_json_text(specs: &[CompiledSpec]) -> String {
    let mut out = String::new();
    write_json(&to_json(specs), 0, &mut out);
    out.push('\n');
    out
}

/// The widest line `to_json_text` joins onto one.
const JSON_LINE: usize = 100;
/// The deepest indentation `to_json_text` writes (in spaces).
const JSON_DEEPEST: usize = 24;

fn write_json(v: &Value, indent: usize, out: &mut String) {
    let (open, close, items): (char, char, Vec<(Option<&String>, &Value)>) = match v {
        Value::Array(a) if !a.is_empty() => ('[', ']', a.iter().map(|x| (None, x)).collect()),
        Value::Object(o) if !o.is_empty() => ('{', '}', o.iter().map(|(k, x)| (Some(k), x)).collect()),
        _ => {
            out.push_str(&v.to_string());
            return;
        }
    };
    if indent >= JSON_DEEPEST || fits(v, JSON_LINE.saturating_sub(indent)) {
        out.push_str(&v.to_string());
        return;
    }
    out.push(open);
    for (i, (key, x)) in items.iter().enumerate() {
        out.push_str(if i == 0 { "\n" } else { ",\n" });
        out.extend(std::iter::repeat_n(' ', indent + 2));
        if let Some(k) = key {
            out.push_str(&Value::String((*k).clone()).to_string());
            out.push_str(": ");
        }
        write_json(x, indent + 2, out);
    }
    out.push('\n');
    out.extend(std::iter::repeat_n(' ', indent));
    out.push(close);
}

/// Whether `v` written compactly takes at most `room` bytes; stops counting as soon as
/// it does not, so asking costs at most `room`, however large `v` is.
fn fits(v: &Value, room: usize) -> bool {
    // Escapes are not counted: this only chooses a layout.
    fn size(v: &Value, room: &mut isize) -> bool {
        *room -= match v {
            Value::Array(a) => 1 + a.len().max(1),
            Value::Object(o) => 1 + o.iter().map(|(k, _)| k.len() + 4).sum::<usize>().max(1),
            Value::String(s) => s.len() + 2,
            other => other.to_string().len(),
        } as isize;
        *room >= 0
            && match v {
                Value::Array(a) => a.iter().all(|x| size(x, room)),
                Value::Object(o) => o.values().all(|x| size(x, room)),
                _ => true,
            }
    }
    let mut left = room as isize;
    size(v, &mut left)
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
        let literals: Vec<String> = n.literals.iter().map(|&(i, positive)| format!("{}p{i}", if positive { "" } else { "!" })).collect();
        let _ = writeln!(out, "  {} = {}", n.name, literals.join(" & "));
    }
    for e in a.exclusions() {
        let _ = writeln!(out, "  never: {}", reader.product(e));
    }
    let transitions = a.transitions();
    for s in 0..a.num_states() {
        let id = StateId(s as u32);
        let mut tags = Vec::new();
        if id == a.initial() {
            tags.push("initial");
        }
        if a.is_accepting(id) {
            tags.push("accepting");
        }
        let _ = writeln!(out, "state {s}{}", if tags.is_empty() { String::new() } else { format!(" [{}]", tags.join(", ")) });
        for (_, t, g) in transitions.iter().filter(|(f, _, _)| *f == id) {
            let _ = writeln!(out, "  -> {}  {}    (size {}, {} primes)", t.0, reader.guard(&g.cover), g.size(), g.primes.len());
        }
    }
    out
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
        .flat_map(|(_, _, g)| reader.products(&g.cover))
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
        let shape = if a.is_accepting(StateId(s as u32)) { "doublecircle" } else { "circle" };
        let _ = writeln!(out, "  q{s} [label=\"{s}\", shape={shape}];");
    }
    let _ = writeln!(out, "  start -> q{};", a.initial().0);
    for (f, t, g) in &transitions {
        // `\l` ends a left-justified line in a Graphviz label.
        let lines: String = reader.products(&g.cover).iter().map(|p| format!("{}\\l", escape(p))).collect();
        let label = if lines.is_empty() { "false".to_string() } else { lines };
        let _ = writeln!(out, "  q{} -> q{} [label=\"{label}\"];", f.0, t.0);
    }
    let mut legend = String::new();
    for n in &spec.names {
        let parts: Vec<String> = n.literals.iter().map(|&(i, positive)| reader.literal(Literal { var: i as u32, positive })).collect();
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
        let id = StateId(s as u32);
        let _ = writeln!(out, "State: {s}{}", if a.is_accepting(id) { " {0}" } else { "" });
        for (_, t, g) in transitions.iter().filter(|(f, _, _)| *f == id) {
            let label = g
                .cover
                .iter()
                .map(|c| {
                    if c.is_empty() {
                        "t".to_string()
                    } else {
                        c.iter().map(|l| format!("{}{}", if l.positive { "" } else { "!" }, l.var)).collect::<Vec<_>>().join("&")
                    }
                })
                .collect::<Vec<_>>()
                .join(" | ");
            let _ = writeln!(out, "  [{label}] {}", t.0);
        }
    }
    out.push_str("--END--\n");
    out
}

/// Why a compiled JSON document was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    /// Where in the document, such as `specs[0].automaton.transitions[3].to`.
    pub path: String,
    pub message: String,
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

fn err(path: &str, message: impl Into<String>) -> LoadError {
    LoadError { path: path.to_string(), message: message.into() }
}

fn field<'a>(v: &'a Value, path: &str, key: &str) -> Result<&'a Value, LoadError> {
    v.get(key).ok_or_else(|| err(path, format!("missing field `{key}`")))
}

fn array<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>, LoadError> {
    v.as_array().ok_or_else(|| err(path, "expected an array"))
}

fn index(v: &Value, path: &str, below: usize, what: &str) -> Result<usize, LoadError> {
    let i = v.as_u64().ok_or_else(|| err(path, format!("expected a {what} index (a non-negative integer)")))?;
    if i as usize >= below {
        return Err(err(path, format!("{what} {i} does not exist (there are {below})")));
    }
    Ok(i as usize)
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
        return Err(err("", format!("the JSON nests {depth} levels deep, more than the {MAX_JSON_DEPTH} specc reads")));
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
    let (mut depth, mut deepest, mut in_string, mut escaped) = (0usize, 0usize, false, false);
    for b in text.bytes() {
        if in_string {
            match b {
                _ if escaped => escaped = false,
                b'\\' => escaped = true,
                b'"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match b {
            b'"' => in_string = true,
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
    let doc = doc.map_err(|e| err("", format!("not valid JSON: {e}")))?;
    let specs = match doc.get("specs") {
        Some(list) => {
            match doc.get("format").and_then(Value::as_str) {
                Some(FORMAT) => {}
                Some(other) => return Err(err("format", format!("unsupported format `{other}`; this specc reads `{FORMAT}`"))),
                None => return Err(err("", format!("missing field `format` (expected `{FORMAT}`)"))),
            }
            array(list, "specs")?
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
    let name = field(v, path, "name")?.as_str().ok_or_else(|| err(&join(path, "name"), "expected a string"))?.to_string();
    let state_path = join(path, "state");
    let state: Vec<String> = array(field(v, path, "state")?, &state_path)?
        .iter()
        .enumerate()
        .map(|(i, s)| s.as_str().map(str::to_string).ok_or_else(|| err(&format!("{state_path}[{i}]"), "expected a string")))
        .collect::<Result<_, _>>()?;
    let preds_path = join(path, "predicates");
    let mut predicates = Vec::new();
    for (i, p) in array(field(v, path, "predicates")?, &preds_path)?.iter().enumerate() {
        let pp = format!("{preds_path}[{i}]");
        let text = p.get("text").and_then(Value::as_str).unwrap_or("").to_string();
        let mu = expr_from_json(field(p, &pp, "expr")?, &join(&pp, "expr"), state.len())?;
        let mut predicate = Predicate::from_mu(mu, text, &state);
        // Files from before the readings existed read each predicate by its `mu`.
        let words = |key: &str| p.get(key).and_then(Value::as_str).map(str::to_string);
        if let (Some(holds), Some(fails)) = (words("holds"), words("fails")) {
            (predicate.holds, predicate.fails) = (holds, fails);
        }
        if let Some(preds) = p.get("preds") {
            predicate.preds = strings(preds, &join(&pp, "preds"))?;
        }
        predicates.push(predicate);
    }
    let mut names = Vec::new();
    if let Some(list) = v.get("names") {
        let names_path = join(path, "names");
        for (i, n) in array(list, &names_path)?.iter().enumerate() {
            let np = format!("{names_path}[{i}]");
            let name = field(n, &np, "name")?.as_str().ok_or_else(|| err(&join(&np, "name"), "expected a string"))?.to_string();
            let product = cubes_from_json(&Value::Array(vec![field(n, &np, "product")?.clone()]), &join(&np, "product"), predicates.len())?;
            let literals = product[0].iter().map(|l| (l.var as usize, l.positive)).collect();
            names.push(NamedProduct { name, literals });
        }
    }
    let apath = join(path, "automaton");
    let a = field(v, path, "automaton")?;
    let states_path = join(&apath, "states");
    let states = array(field(a, &apath, "states")?, &states_path)?;
    let n = states.len();
    if n == 0 {
        return Err(err(&states_path, "an automaton has at least one state"));
    }
    if index(field(a, &apath, "initial")?, &join(&apath, "initial"), n, "state")? != 0 {
        return Err(err(&join(&apath, "initial"), "specc automata start in state 0"));
    }
    let mut accepting = vec![false; n];
    let acc_path = join(&apath, "accepting");
    for (i, s) in array(field(a, &apath, "accepting")?, &acc_path)?.iter().enumerate() {
        accepting[index(s, &format!("{acc_path}[{i}]"), n, "state")?] = true;
    }
    let tpath = join(&apath, "transitions");
    let mut edges = Vec::new();
    let k = predicates.len();
    for (i, t) in array(field(a, &apath, "transitions")?, &tpath)?.iter().enumerate() {
        let p = format!("{tpath}[{i}]");
        let from = index(field(t, &p, "from")?, &join(&p, "from"), n, "state")?;
        let to = index(field(t, &p, "to")?, &join(&p, "to"), n, "state")?;
        let cover = cubes_from_json(field(t, &p, "guard")?, &join(&p, "guard"), k)?;
        let primes = match t.get("primes") {
            Some(pr) => cubes_from_json(pr, &join(&p, "primes"), k)?,
            None => cover.clone(),
        };
        edges.push((StateId(from as u32), StateId(to as u32), Guard { cover, primes }));
    }
    // Files from before the alphabet existed were compiled over every letter.
    let alphabet = match v.get("alphabet") {
        None => Alphabet::Independent,
        Some(name) => name
            .as_str()
            .and_then(|n| n.parse().ok())
            .ok_or_else(|| err(&join(path, "alphabet"), "expected \"realisable\" or \"independent\""))?,
    };
    let exclusions = match v.get("exclusions") {
        None => Vec::new(),
        Some(e) => cubes_from_json(e, &join(path, "exclusions"), k)?,
    };
    let automaton = Automaton::from_parts(accepting, edges, k, alphabet, exclusions);
    Ok(CompiledSpec { name, state, predicates, names, automaton })
}

fn same_products(a: &[Cube], b: &[Cube]) -> bool {
    let mut a: Vec<&Cube> = a.iter().collect();
    let mut b: Vec<&Cube> = b.iter().collect();
    a.sort();
    b.sort();
    a == b
}

fn strings(v: &Value, path: &str) -> Result<Vec<String>, LoadError> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(i, s)| s.as_str().map(str::to_string).ok_or_else(|| err(&format!("{path}[{i}]"), "expected a string")))
        .collect()
}

/// A named product as a cube of literals.
fn product(n: &NamedProduct) -> Cube {
    n.literals.iter().map(|&(i, positive)| Literal { var: i as u32, positive }).collect()
}

fn cubes_from_json(v: &Value, path: &str, k: usize) -> Result<Vec<Cube>, LoadError> {
    let mut cubes = Vec::new();
    for (i, c) in array(v, path)?.iter().enumerate() {
        let cp = format!("{path}[{i}]");
        let mut cube: Cube = Vec::new();
        for (j, l) in array(c, &cp)?.iter().enumerate() {
            let lp = format!("{cp}[{j}]");
            let s = l.as_i64().ok_or_else(|| err(&lp, "expected a signed literal (an integer)"))?;
            let (var, positive) = if s >= 0 { (s, true) } else { (-s - 1, false) };
            if var as usize >= k {
                return Err(err(&lp, format!("literal {s} names predicate p{var}, but there are {k} predicates")));
            }
            if cube.iter().any(|x| x.var == var as u32) {
                return Err(err(&lp, format!("predicate p{var} appears twice in one product")));
            }
            cube.push(Literal { var: var as u32, positive });
        }
        cube.sort();
        cubes.push(cube);
    }
    Ok(cubes)
}

/// Where an expression sits: the predicate's `expr` path and the operand indices down
/// to it, turned into text only for an error (formatting the path at each level would
/// cost the square of the depth).
struct ExprPath<'a> {
    base: &'a str,
    trail: Vec<usize>,
}

impl ExprPath<'_> {
    fn err(&self, message: impl Into<String>) -> LoadError {
        let mut path = self.base.to_string();
        for i in &self.trail {
            path.push_str(&format!("[{i}]"));
        }
        err(&path, message)
    }
}

fn expr_from_json(v: &Value, path: &str, dim: usize) -> Result<Expr, LoadError> {
    expr_at(v, &mut ExprPath { base: path, trail: Vec::new() }, dim)
}

fn expr_at(v: &Value, at: &mut ExprPath<'_>, dim: usize) -> Result<Expr, LoadError> {
    let items = v.as_array().ok_or_else(|| at.err("expected an array"))?;
    let tag = items.first().and_then(Value::as_str).ok_or_else(|| at.err("expected [\"tag\", ...]"))?;
    let args = &items[1..];
    let operand = |at: &mut ExprPath<'_>, i: usize| -> Result<Expr, LoadError> {
        let a = args.get(i).ok_or_else(|| at.err(format!("`{tag}` needs {} operand(s)", i + 1)))?;
        at.trail.push(i + 1);
        let e = expr_at(a, at, dim)?;
        at.trail.pop();
        Ok(e)
    };
    let sub = |at: &mut ExprPath<'_>, i: usize| operand(at, i).map(Arc::new);
    let list = |at: &mut ExprPath<'_>| -> Result<Vec<Expr>, LoadError> {
        if args.is_empty() {
            return Err(at.err(format!("`{tag}` needs operands")));
        }
        (0..args.len()).map(|i| operand(at, i)).collect()
    };
    Ok(match tag {
        "const" => {
            let c = args.first().and_then(Value::as_f64).ok_or_else(|| at.err("`const` needs a number"))?;
            Expr::constant(c)
        }
        "var" => {
            let i =
                args.first().and_then(Value::as_u64).ok_or_else(|| at.err("expected a state component index (a non-negative integer)"))?;
            if i as usize >= dim {
                return Err(at.err(format!("state component {i} does not exist (there are {dim})")));
            }
            Expr::Var(i as usize)
        }
        "neg" => Expr::Neg(sub(at, 0)?),
        "add" => Expr::Add(sub(at, 0)?, sub(at, 1)?),
        "sub" => Expr::Sub(sub(at, 0)?, sub(at, 1)?),
        "mul" => Expr::Mul(sub(at, 0)?, sub(at, 1)?),
        "div" => Expr::Div(sub(at, 0)?, sub(at, 1)?),
        "abs" => Expr::Abs(sub(at, 0)?),
        "sqrt" => Expr::Sqrt(sub(at, 0)?),
        "exp" => Expr::Exp(sub(at, 0)?),
        "sin" => Expr::Sin(sub(at, 0)?),
        "cos" => Expr::Cos(sub(at, 0)?),
        "min" => Expr::Min(list(at)?),
        "max" => Expr::Max(list(at)?),
        "norm" => Expr::Norm(list(at)?),
        other => return Err(at.err(format!("unknown expression tag `{other}`"))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::Predicate;

    #[test]
    fn hoa_names_each_proposition_once() {
        let mut spec = crate::compile_str("state x\nspec s = F (x in [0, 1])\n", &Default::default(), &Default::default())
            .expect("a valid spec")
            .remove(0);
        // Two more that print alike: a negated 1 and the constant -1.
        spec.predicates.push(Predicate::from_mu(Expr::Neg(Arc::new(Expr::constant(1.0))), "-(1)".into(), &spec.state));
        spec.predicates.push(Predicate::from_mu(Expr::constant(-1.0), "-1".into(), &spec.state));
        assert_eq!(ap_names(&spec), ["x - 0 >= 0", "1 - x >= 0", "-1 >= 0", "-1 >= 0 (p3)"]);
    }
}
