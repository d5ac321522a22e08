//! `specc-compiled/1` to `/4` as serde types, field for field as
//! docs/compiled-format.md lists them. Serde checks the shape (types, required fields, expression tags); `read.rs`
//! checks what the shape cannot say (indices in range, products without repeats) and
//! builds the `CompiledSpec`.

use std::fmt;

use serde::de::{self, IgnoredAny, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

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
    /// Expressions the predicates' trees use more than once, each written once and
    /// named by `["ref", k]` in the trees and in later entries (specc-compiled/2;
    /// absent when nothing is shared).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shared: Vec<ExprTree>,
    /// Predicate `p_i` at index i.
    pub predicates: Vec<PredicateRecord>,
    /// Blake forms that transitions name by index in their `primes`, each written once
    /// (specc-compiled/4; absent when none is shared).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shared_primes: Vec<Vec<Vec<SignedLiteral>>>,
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

/// A transition and its guard. The fields are in the order of their keys, so that a
/// transition serialised on its own reads as it does inside a `serde_json::Value`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TransitionRecord {
    /// The source state.
    pub from: StateIndex,
    /// An irredundant sum of prime implicants, or a factored guard's tree
    /// (specc-compiled/3).
    pub guard: GuardRecord,
    /// The Blake canonical form, written only where it differs from `guard`: listed,
    /// or the index of an entry of the spec's `shared_primes` (specc-compiled/4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub primes: Option<PrimesRecord>,
    /// The target state.
    pub to: StateIndex,
}

/// A transition's Blake form as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PrimesRecord {
    /// The products, in the guard format.
    Listed(Vec<Vec<SignedLiteral>>),
    /// An index into the spec's `shared_primes`.
    Shared(u64),
}

impl Serialize for PrimesRecord {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PrimesRecord::Listed(p) => p.serialize(s),
            PrimesRecord::Shared(k) => s.serialize_u64(*k),
        }
    }
}

impl<'de> Deserialize<'de> for PrimesRecord {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<PrimesRecord, D::Error> {
        struct Either;
        impl<'de> Visitor<'de> for Either {
            type Value = PrimesRecord;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("primes: an array of products, or the index of an entry of `shared_primes`")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PrimesRecord, E> {
                Ok(PrimesRecord::Shared(v))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PrimesRecord, A::Error> {
                let mut products = Vec::new();
                while let Some(p) = seq.next_element()? {
                    products.push(p);
                }
                Ok(PrimesRecord::Listed(products))
            }
        }
        d.deserialize_any(Either)
    }
}

/// A guard: an array of products, or an object `{"and": [...]}` / `{"or": [...]}`
/// whose operands are signed literals or such objects (a factored guard).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GuardRecord {
    /// A sum of products in the guard format.
    Products(Vec<Vec<SignedLiteral>>),
    /// An and/or tree.
    Factored(FactoredRecord),
}

/// A factored guard's tree as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FactoredRecord {
    /// A signed literal.
    Literal(SignedLiteral),
    /// `{"and": [...]}`.
    And(Vec<FactoredRecord>),
    /// `{"or": [...]}`.
    Or(Vec<FactoredRecord>),
}

impl Serialize for GuardRecord {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            GuardRecord::Products(p) => p.serialize(s),
            GuardRecord::Factored(t) => t.serialize(s),
        }
    }
}

impl Serialize for FactoredRecord {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            FactoredRecord::Literal(l) => l.serialize(s),
            FactoredRecord::And(parts) | FactoredRecord::Or(parts) => {
                let key = if matches!(self, FactoredRecord::And(_)) { "and" } else { "or" };
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry(key, parts)?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for GuardRecord {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<GuardRecord, D::Error> {
        struct Either;
        impl<'de> Visitor<'de> for Either {
            type Value = GuardRecord;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a guard: an array of products, or an object {\"and\": [...]} or {\"or\": [...]}")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<GuardRecord, A::Error> {
                let mut products = Vec::new();
                while let Some(p) = seq.next_element()? {
                    products.push(p);
                }
                Ok(GuardRecord::Products(products))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<GuardRecord, A::Error> {
                junction(map).map(GuardRecord::Factored)
            }
        }
        d.deserialize_any(Either)
    }
}

impl<'de> Deserialize<'de> for FactoredRecord {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<FactoredRecord, D::Error> {
        struct Node;
        impl<'de> Visitor<'de> for Node {
            type Value = FactoredRecord;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a signed literal (an integer) or an object {\"and\": [...]} or {\"or\": [...]}")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<FactoredRecord, E> {
                Ok(FactoredRecord::Literal(SignedLiteral(v)))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<FactoredRecord, E> {
                i64::try_from(v)
                    .map(|v| FactoredRecord::Literal(SignedLiteral(v)))
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<FactoredRecord, A::Error> {
                junction(map)
            }
        }
        d.deserialize_any(Node)
    }
}

/// `{"and": [...]}` or `{"or": [...]}`: exactly one key.
fn junction<'de, A: de::MapAccess<'de>>(mut map: A) -> Result<FactoredRecord, A::Error> {
    let Some(key) = map.next_key::<String>()? else {
        return Err(de::Error::custom("an empty object: expected {\"and\": [...]} or {\"or\": [...]}"));
    };
    let parts: Vec<FactoredRecord> = match key.as_str() {
        "and" | "or" => map.next_value()?,
        other => return Err(de::Error::unknown_field(other, &["and", "or"])),
    };
    if let Some(extra) = map.next_key::<String>()? {
        return Err(de::Error::custom(format!("a junction has one key, `{key}`; found `{extra}` too")));
    }
    Ok(if key == "and" { FactoredRecord::And(parts) } else { FactoredRecord::Or(parts) })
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
/// `["min", e1, ..., ek]`, and `["ref", k]` for entry k of the spec's `shared` list
/// (specc-compiled/2). Reading checks the tags and operand counts; `var` and `ref`
/// indices are checked by the reader, which has the state and the shared list.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprTree {
    /// `["const", c]`.
    Const(f64),
    /// `["var", i]`: `state[i]`.
    Var(u64),
    /// `["ref", k]`: entry k of `shared`, an expression written once for all its uses.
    Ref(u64),
    /// An operator and its operands.
    Op(Operator, Vec<ExprTree>),
}

/// The operators of an expression tree, by their tags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operator {
    /// `neg`.
    Neg,
    /// `add`.
    Add,
    /// `sub`.
    Sub,
    /// `mul`.
    Mul,
    /// `div`.
    Div,
    /// `abs`.
    Abs,
    /// `sqrt`.
    Sqrt,
    /// `exp`.
    Exp,
    /// `sin`.
    Sin,
    /// `cos`.
    Cos,
    /// `min`.
    Min,
    /// `max`.
    Max,
    /// `norm`.
    Norm,
}

impl Operator {
    const ALL: [Operator; 13] = [
        Operator::Neg,
        Operator::Add,
        Operator::Sub,
        Operator::Mul,
        Operator::Div,
        Operator::Abs,
        Operator::Sqrt,
        Operator::Exp,
        Operator::Sin,
        Operator::Cos,
        Operator::Min,
        Operator::Max,
        Operator::Norm,
    ];

    /// The tag written for it.
    pub fn tag(self) -> &'static str {
        match self {
            Operator::Neg => "neg",
            Operator::Add => "add",
            Operator::Sub => "sub",
            Operator::Mul => "mul",
            Operator::Div => "div",
            Operator::Abs => "abs",
            Operator::Sqrt => "sqrt",
            Operator::Exp => "exp",
            Operator::Sin => "sin",
            Operator::Cos => "cos",
            Operator::Min => "min",
            Operator::Max => "max",
            Operator::Norm => "norm",
        }
    }

    /// How many operands it takes; `None` is one or more.
    pub fn arity(self) -> Option<usize> {
        match self {
            Operator::Add | Operator::Sub | Operator::Mul | Operator::Div => Some(2),
            Operator::Min | Operator::Max | Operator::Norm => None,
            _ => Some(1),
        }
    }

    fn from_tag(tag: &str) -> Option<Operator> {
        Operator::ALL.into_iter().find(|o| o.tag() == tag)
    }
}

impl Serialize for ExprTree {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(match self {
            ExprTree::Op(_, operands) => operands.len() + 1,
            _ => 2,
        }))?;
        match self {
            ExprTree::Const(c) => {
                seq.serialize_element("const")?;
                seq.serialize_element(c)?;
            }
            ExprTree::Var(i) => {
                seq.serialize_element("var")?;
                seq.serialize_element(i)?;
            }
            ExprTree::Ref(k) => {
                seq.serialize_element("ref")?;
                seq.serialize_element(k)?;
            }
            ExprTree::Op(op, operands) => {
                seq.serialize_element(op.tag())?;
                for operand in operands {
                    seq.serialize_element(operand)?;
                }
            }
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for ExprTree {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ExprTree, D::Error> {
        d.deserialize_seq(TreeVisitor)
    }
}

struct TreeVisitor;

impl<'de> Visitor<'de> for TreeVisitor {
    type Value = ExprTree;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an expression [\"tag\", ...]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ExprTree, A::Error> {
        let tag: String = seq.next_element()?.ok_or_else(|| de::Error::custom("expected [\"tag\", ...]"))?;
        let tree = match tag.as_str() {
            "const" => {
                ExprTree::Const(seq.next_element::<f64>()?.ok_or_else(|| de::Error::custom("`const` needs a number"))?)
            }
            "var" => {
                let i =
                    seq.next_element::<Component>()?.ok_or_else(|| de::Error::custom("`var` needs 1 operand(s)"))?;
                ExprTree::Var(i.0)
            }
            "ref" => {
                let k = seq.next_element::<Entry>()?.ok_or_else(|| de::Error::custom("`ref` needs 1 operand(s)"))?;
                ExprTree::Ref(k.0)
            }
            _ => {
                let Some(op) = Operator::from_tag(&tag) else {
                    return Err(de::Error::custom(format!("unknown expression tag `{tag}`")));
                };
                let mut operands: Vec<ExprTree> = Vec::new();
                while operands.len() < op.arity().unwrap_or(usize::MAX) {
                    match seq.next_element::<ExprTree>()? {
                        Some(e) => operands.push(e),
                        None => break,
                    }
                }
                if operands.len() < op.arity().unwrap_or(1) {
                    let needs = op.arity().map_or("at least 1".to_string(), |a| a.to_string());
                    return Err(de::Error::custom(format!("`{tag}` needs {needs} operand(s), not {}", operands.len())));
                }
                ExprTree::Op(op, operands)
            }
        };
        // An item past the operands would be dropped unread: what the file says and
        // what it is read as would differ.
        if seq.next_element::<IgnoredAny>()?.is_some() {
            let takes = match &tree {
                ExprTree::Op(op, _) => op.arity().map_or("its".to_string(), |a| a.to_string()),
                _ => "1".to_string(),
            };
            return Err(de::Error::custom(format!("`{tag}` takes {takes} operand(s); the expression has more")));
        }
        Ok(tree)
    }
}

/// A `var`'s state component.
struct Component(u64);

impl<'de> Deserialize<'de> for Component {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Component, D::Error> {
        d.deserialize_u64(Natural("a state component index (a non-negative integer)")).map(Component)
    }
}

/// A `ref`'s entry of `shared`.
struct Entry(u64);

impl<'de> Deserialize<'de> for Entry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Entry, D::Error> {
        d.deserialize_u64(Natural("an index into `shared` (a non-negative integer)")).map(Entry)
    }
}
