//! `specc-compiled/1` as serde types, field for field as docs/compiled-format.md lists
//! them. Serde checks the shape (types, required fields, expression tags); `read.rs`
//! checks what the shape cannot say (indices in range, products without repeats) and
//! builds the `CompiledSpec`.

use std::fmt;
use std::sync::Arc;

use serde::de::{self, IgnoredAny, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::logic::Expr;

/// A compiled file: the format tag and one record per spec.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompiledFile {
    /// Always [`super::FORMAT`] for this version.
    pub format: String,
    /// The specs, in file order.
    pub specs: Vec<SpecRecord>,
}

/// One compiled spec.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpecRecord {
    /// The spec's name.
    pub name: String,
    /// The state components the predicates read: `["var", i]` is `state[i]`.
    pub state: Vec<String>,
    /// Predicate `p_i` at index i.
    pub predicates: Vec<PredicateRecord>,
    /// The preds the spec names that are products of its literals (absent in older files).
    #[serde(default)]
    pub names: Vec<NameRecord>,
    /// `"realisable"` or `"independent"`; absent in files from before it existed, which
    /// read as independent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alphabet: Option<String>,
    /// Products no state satisfies (absent in older files: none).
    #[serde(default)]
    pub exclusions: Vec<Vec<SignedLiteral>>,
    /// The automaton.
    pub automaton: AutomatonRecord,
}

/// An atomic predicate, which holds where `mu(x) >= 0`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PredicateRecord {
    /// Its index i (written for people; the reader goes by position).
    #[serde(default)]
    pub index: usize,
    /// The comparison as written.
    #[serde(default)]
    pub text: String,
    /// How a person reads `p_i`; a reader missing it (or `fails`) reads `mu >= 0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holds: Option<String>,
    /// How a person reads `!p_i`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fails: Option<String>,
    /// The preds whose body makes this comparison, among those the spec names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preds: Option<Vec<String>>,
    /// `mu` as text (written for people; the reader goes by `expr`).
    #[serde(default)]
    pub mu: String,
    /// `mu` as a tree.
    pub expr: ExprTree,
}

/// A pred that names a product of literals.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NameRecord {
    /// The pred's name.
    pub name: String,
    /// Its product, in the guard format.
    pub product: Vec<SignedLiteral>,
}

/// The deterministic automaton.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AutomatonRecord {
    /// One entry per state; `id` equals the index.
    pub states: Vec<StateRecord>,
    /// Always 0.
    pub initial: StateIndex,
    /// The accepting states.
    pub accepting: Vec<StateIndex>,
    /// The transitions that exist (the rejecting sink is not listed).
    pub transitions: Vec<TransitionRecord>,
}

/// A state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StateRecord {
    /// Its index.
    pub id: StateIndex,
    /// Whether it is listed in `accepting`.
    pub accepting: bool,
}

/// A transition and its guard.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TransitionRecord {
    /// The source state.
    pub from: StateIndex,
    /// The target state.
    pub to: StateIndex,
    /// An irredundant sum of prime implicants.
    pub guard: Vec<Vec<SignedLiteral>>,
    /// The Blake canonical form, written only where it differs from `guard`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub primes: Option<Vec<Vec<SignedLiteral>>>,
}

/// A state's index, checked against the automaton when read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct StateIndex(pub u64);

impl<'de> Deserialize<'de> for StateIndex {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<StateIndex, D::Error> {
        d.deserialize_u64(Natural("a state index (a non-negative integer)")).map(StateIndex)
    }
}

/// A literal in the guard format: `i` for `p_i`, `-(i + 1)` for `!p_i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct SignedLiteral(pub i64);

impl SignedLiteral {
    /// The predicate's index and whether the literal is positive.
    pub fn predicate(self) -> (u64, bool) {
        if self.0 >= 0 {
            (self.0 as u64, true)
        } else {
            ((-(self.0 + 1)) as u64, false)
        }
    }
}

impl<'de> Deserialize<'de> for SignedLiteral {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<SignedLiteral, D::Error> {
        struct Signed;
        impl Visitor<'_> for Signed {
            type Value = i64;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a signed literal (an integer)")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<i64, E> {
                Ok(v)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<i64, E> {
                i64::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
            }
        }
        d.deserialize_i64(Signed).map(SignedLiteral)
    }
}

/// A non-negative integer, under the name the error gives it.
struct Natural(&'static str);

impl Visitor<'_> for Natural {
    type Value = u64;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
        u64::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
    }
}

/// An expression tree as tagged arrays: `["const", c]`, `["var", i]`, `["add", a, b]`,
/// `["min", e1, ..., ek]`. Reading checks the tags and operand counts; `var` indices
/// are checked against the state by the reader.
#[derive(Clone, Debug)]
pub struct ExprTree(pub Expr);

/// The tag of each expression and how many operands it takes (`None`: one or more).
fn arity(tag: &str) -> Option<Option<usize>> {
    Some(match tag {
        "const" | "var" | "neg" | "abs" | "sqrt" | "exp" | "sin" | "cos" => Some(1),
        "add" | "sub" | "mul" | "div" => Some(2),
        "min" | "max" | "norm" => None,
        _ => return None,
    })
}

impl Serialize for ExprTree {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        write_expr(&self.0, s)
    }
}

/// Serialises `e` by reference: the operands are borrowed, never copied.
struct Operand<'a>(&'a Expr);

impl Serialize for Operand<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        write_expr(self.0, s)
    }
}

fn write_expr<S: Serializer>(e: &Expr, s: S) -> Result<S::Ok, S::Error> {
    let (tag, operands): (&str, Vec<&Expr>) = match e {
        Expr::Const(c) => {
            let mut seq = s.serialize_seq(Some(2))?;
            seq.serialize_element("const")?;
            seq.serialize_element(&c.get())?;
            return seq.end();
        }
        Expr::Var(i) => {
            let mut seq = s.serialize_seq(Some(2))?;
            seq.serialize_element("var")?;
            seq.serialize_element(i)?;
            return seq.end();
        }
        Expr::Neg(a) => ("neg", vec![a]),
        Expr::Add(a, b) => ("add", vec![a, b]),
        Expr::Sub(a, b) => ("sub", vec![a, b]),
        Expr::Mul(a, b) => ("mul", vec![a, b]),
        Expr::Div(a, b) => ("div", vec![a, b]),
        Expr::Abs(a) => ("abs", vec![a]),
        Expr::Sqrt(a) => ("sqrt", vec![a]),
        Expr::Exp(a) => ("exp", vec![a]),
        Expr::Sin(a) => ("sin", vec![a]),
        Expr::Cos(a) => ("cos", vec![a]),
        Expr::Min(v) => ("min", v.iter().collect()),
        Expr::Max(v) => ("max", v.iter().collect()),
        Expr::Norm(v) => ("norm", v.iter().collect()),
    };
    let mut seq = s.serialize_seq(Some(operands.len() + 1))?;
    seq.serialize_element(tag)?;
    for operand in operands {
        seq.serialize_element(&Operand(operand))?;
    }
    seq.end()
}

impl<'de> Deserialize<'de> for ExprTree {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ExprTree, D::Error> {
        d.deserialize_seq(TreeVisitor).map(ExprTree)
    }
}

struct TreeVisitor;

impl<'de> Visitor<'de> for TreeVisitor {
    type Value = Expr;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an expression [\"tag\", ...]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Expr, A::Error> {
        let tag: String = seq.next_element()?.ok_or_else(|| de::Error::custom("expected [\"tag\", ...]"))?;
        let Some(arity) = arity(&tag) else {
            return Err(de::Error::custom(format!("unknown expression tag `{tag}`")));
        };
        let needs = |i: usize| de::Error::custom(format!("`{tag}` needs {} operand(s)", i + 1));
        let expr = match tag.as_str() {
            "const" => {
                Expr::constant(seq.next_element::<f64>()?.ok_or_else(|| de::Error::custom("`const` needs a number"))?)
            }
            "var" => {
                let natural = seq.next_element::<Component>()?;
                Expr::Var(natural.ok_or_else(|| needs(0))?.0 as usize)
            }
            _ => {
                let mut operands: Vec<Expr> = Vec::new();
                while operands.len() < arity.unwrap_or(usize::MAX) {
                    match seq.next_element::<ExprTree>()? {
                        Some(ExprTree(e)) => operands.push(e),
                        None => break,
                    }
                }
                if operands.len() < arity.unwrap_or(1) {
                    return Err(needs(operands.len()));
                }
                let mut one = || Arc::new(operands.remove(0));
                match tag.as_str() {
                    "neg" => Expr::Neg(one()),
                    "abs" => Expr::Abs(one()),
                    "sqrt" => Expr::Sqrt(one()),
                    "exp" => Expr::Exp(one()),
                    "sin" => Expr::Sin(one()),
                    "cos" => Expr::Cos(one()),
                    "add" => Expr::Add(one(), one()),
                    "sub" => Expr::Sub(one(), one()),
                    "mul" => Expr::Mul(one(), one()),
                    "div" => Expr::Div(one(), one()),
                    "min" => Expr::Min(operands),
                    "max" => Expr::Max(operands),
                    _ => Expr::Norm(operands),
                }
            }
        };
        // Extra items after the operands are ignored, as before the records existed.
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(expr)
    }
}

/// A `var`'s state component.
struct Component(u64);

impl<'de> Deserialize<'de> for Component {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Component, D::Error> {
        d.deserialize_u64(Natural("a state component index (a non-negative integer)")).map(Component)
    }
}
