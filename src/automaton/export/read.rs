//! Reads the compiled JSON back (`from_json`): every field checked, each error with
//! its path in the document, expressions however deep `compile` wrote them.

use std::fmt;
use std::sync::Arc;

use serde::Deserialize;
use serde_json::Value;

use super::FORMAT;
use crate::automaton::{Alphabet, Automaton, CompiledSpec, Cube, Guard, Literal, StateId};
use crate::logic::{Expr, NamedProduct, Predicate};

/// Why a compiled JSON document was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    /// Where in the document, such as `specs[0].automaton.transitions[3].to`.
    pub path: String,
    /// What is wrong there.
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
                Some(other) => {
                    return Err(err("format", format!("unsupported format `{other}`; this specc reads `{FORMAT}`")))
                }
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
    let name =
        field(v, path, "name")?.as_str().ok_or_else(|| err(&join(path, "name"), "expected a string"))?.to_string();
    let state_path = join(path, "state");
    let state: Vec<String> = array(field(v, path, "state")?, &state_path)?
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.as_str().map(str::to_string).ok_or_else(|| err(&format!("{state_path}[{i}]"), "expected a string"))
        })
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
            let name = field(n, &np, "name")?
                .as_str()
                .ok_or_else(|| err(&join(&np, "name"), "expected a string"))?
                .to_string();
            let product = cubes_from_json(
                &Value::Array(vec![field(n, &np, "product")?.clone()]),
                &join(&np, "product"),
                predicates.len(),
            )?;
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
        edges.push((StateId::from_index(from), StateId::from_index(to), Guard { cover, primes }));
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

fn strings(v: &Value, path: &str) -> Result<Vec<String>, LoadError> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(i, s)| s.as_str().map(str::to_string).ok_or_else(|| err(&format!("{path}[{i}]"), "expected a string")))
        .collect()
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
            let i = args
                .first()
                .and_then(Value::as_u64)
                .ok_or_else(|| at.err("expected a state component index (a non-negative integer)"))?;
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
