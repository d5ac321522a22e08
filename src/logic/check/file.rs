//! A file's items in, its program out: `FileChecker` takes the items piece by piece
//! (a large file's first piece is checked while the rest still parses), decides at the
//! end what needs the whole file, and numbers each spec's atoms.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use super::{Atom, CheckError, CheckOptions, Checker, Use};
use crate::logic::{Expr, Formula, Memo, NamedPred, NamedProduct, Predicate, Program, Spec};
use crate::syntax::ast::{self, Item};
use crate::syntax::{closest, Diagnostic, Span};

/// `check` for a file that arrives piece by piece, items in source order: a large
/// file's first piece is checked while the rest still parses (`crate::check_str`).
/// What needs the whole file waits for `finish`: whether an unknown name is defined
/// further down, and whether every `--param` names a param.
pub struct FileChecker<'a> {
    c: Checker<'a>,
    options: &'a CheckOptions,
    overrides: HashMap<&'a str, f64>,
    param_names: Vec<String>,
    /// Every name with its first defining item, so that a use before the definition
    /// can say where the definition is.
    first_definitions: HashMap<String, (usize, Span)>,
}

impl<'a> FileChecker<'a> {
    /// A checker for `source` under `options`, before any item.
    pub fn new(source: &'a str, options: &'a CheckOptions) -> FileChecker<'a> {
        let overrides = options.params.iter().map(|(name, value)| (name.as_str(), *value)).collect();
        let c = Checker {
            source,
            diags: Vec::new(),
            symbols: HashMap::default(),
            state: Vec::new(),
            state_span: None,
            params: Vec::new(),
            defs: Vec::new(),
            interner: Default::default(),
            preds: Vec::new(),
            pred_names: Vec::new(),
            specs: Vec::new(),
            uses: Vec::new(),
            pred_uses: Vec::new(),
            spec_uses: Vec::new(),
            pred_nodes: Vec::new(),
            current_item: 0,
            undefined: Vec::new(),
            expanded_total: 0,
            max_expanded: options.max_expanded,
            max_depth: options.max_depth,
            expansion_refused: false,
        };
        FileChecker { c, options, overrides, param_names: Vec::new(), first_definitions: HashMap::default() }
    }

    /// Checks the next items of the file.
    pub fn items(&mut self, items: &[Item]) {
        for item in items {
            for n in item_names(item) {
                if !self.first_definitions.contains_key(&n.text) {
                    self.first_definitions.insert(n.text.clone(), (self.c.current_item, n.span));
                }
            }
            if let Item::Param { name, .. } = item {
                self.param_names.push(name.text.clone());
            }
            self.c.item(item, &self.overrides);
            self.c.current_item += 1;
        }
    }

    /// The lowered program, or every error of the file in source order.
    pub fn finish(self) -> Result<Program, CheckError> {
        let FileChecker { mut c, options, param_names, first_definitions, .. } = self;
        for (name, _) in &options.params {
            if !param_names.contains(name) {
                let suggestion = closest(name, param_names.iter().map(String::as_str)).map(str::to_string);
                return Err(CheckError::unknown_param(name.clone(), suggestion));
            }
        }
        c.defined_later(&first_definitions);
        c.lower()
    }
}

impl Checker<'_> {
    /// The program, once every item is checked: the specs' atoms numbered.
    fn lower(mut self) -> Result<Program, CheckError> {
        if self.state_span.is_none() {
            self.diags.push(
                Diagnostic::new("E0401", "the file has no `state` item", Span::new(0, 0), "expected `state` here")
                    .with_help("name the state components first, for example `state x, y`"),
            );
        }
        if !self.diags.is_empty() {
            self.diags.sort_by_key(|d| d.primary.span.start);
            return Err(CheckError::in_source(self.diags));
        }
        let (pred_names, pred_spans): (Vec<String>, Vec<Span>) =
            std::mem::take(&mut self.pred_names).into_iter().unzip();
        let preds: Vec<(String, Arc<Formula<Atom>>)> = pred_names
            .into_iter()
            .zip(std::mem::take(&mut self.preds))
            .map(|(name, f)| (name, f.expect("no diagnostics, so every pred lowered")))
            .collect();
        let occurrences = Occurrences::new(&preds);
        let mut reach = Reach::new(std::mem::take(&mut self.pred_uses), std::mem::take(&mut self.spec_uses));
        let specs = std::mem::take(&mut self.specs)
            .into_iter()
            .enumerate()
            .map(|(k, (name, span, f))| {
                let f = f.expect("no diagnostics, so every spec lowered");
                let mut predicates: Vec<Predicate> = Vec::new();
                // Hashed, not searched: a spec may have a million distinct atoms. The
                // expressions are hash-consed, so equal `mu` are one node and the key is
                // its address.
                let mut index: HashMap<usize, usize> = HashMap::default();
                let formula = f.map_atoms(&mut |a: &Atom| {
                    if let Some(&i) = index.get(&identity(&a.mu)) {
                        return i;
                    }
                    index.insert(identity(&a.mu), predicates.len());
                    let text = one_line(self.source.get(a.span.range()).unwrap_or(""));
                    let mu = Expr::clone(&a.mu);
                    let (holds, fails) = (a.holds.clone(), a.fails.clone());
                    predicates.push(Predicate { mu, text, holds, fails, preds: Vec::new() });
                    predicates.len() - 1
                });
                let used = reach.preds_of_spec(k);
                let names = name_predicates(&preds, &occurrences, &used, &index, &mut predicates);
                Spec { name, span, predicates, names, formula }
            })
            .collect();
        let preds = preds
            .into_iter()
            .zip(pred_spans)
            .map(|((name, f), span)| {
                let atoms = f.atoms().into_iter().map(|a| Expr::clone(&a.mu)).collect();
                NamedPred { name, span, atoms }
            })
            .collect();
        Ok(Program { state: self.state, params: self.params, specs, preds })
    }
}

/// The preds a spec names, directly or through the preds and specs it names: the ones
/// that name its predicates. Walked per spec, so the work is bounded by the specs'
/// expanded size (E0403's limit), where naming by every pred of the file that makes
/// the comparison was quadratic: a spec per line sharing `x > 0` with a pred per line
/// made n^2 names, and the generated 10 000-line file of benches/front_end.rs took 80
/// s to check.
struct Reach {
    pred_uses: Vec<Vec<Use>>,
    spec_uses: Vec<Vec<Use>>,
    seen_pred: Vec<bool>,
    seen_spec: Vec<bool>,
}

impl Reach {
    fn new(pred_uses: Vec<Vec<Use>>, spec_uses: Vec<Vec<Use>>) -> Reach {
        let (seen_pred, seen_spec) = (vec![false; pred_uses.len()], vec![false; spec_uses.len()]);
        Reach { pred_uses, spec_uses, seen_pred, seen_spec }
    }

    /// The preds spec `k` reaches, in file order.
    fn preds_of_spec(&mut self, k: usize) -> Vec<usize> {
        let (mut preds, mut specs) = (Vec::new(), vec![k]);
        self.seen_spec[k] = true;
        let mut stack = vec![Use::Spec(k)];
        while let Some(u) = stack.pop() {
            let named = match u {
                Use::Pred(p) => &self.pred_uses[p],
                Use::Spec(s) => &self.spec_uses[s],
            };
            for &v in named {
                let seen = match v {
                    Use::Pred(p) => &mut self.seen_pred[p],
                    Use::Spec(s) => &mut self.seen_spec[s],
                };
                if !*seen {
                    *seen = true;
                    match v {
                        Use::Pred(p) => preds.push(p),
                        Use::Spec(s) => specs.push(s),
                    }
                    stack.push(v);
                }
            }
        }
        for &p in &preds {
            self.seen_pred[p] = false;
        }
        for &s in &specs {
            self.seen_spec[s] = false;
        }
        preds.sort_unstable();
        preds
    }
}

/// Each `pred`'s distinct comparisons, numbered once per file, and its literals when
/// it is a product of them, so that naming is integer lookups.
struct Occurrences {
    id_of: HashMap<usize, u32>,
    atoms: Vec<Vec<u32>>,
    products: Vec<Option<Vec<(u32, bool)>>>,
}

impl Occurrences {
    fn new(preds: &[(String, Arc<Formula<Atom>>)]) -> Occurrences {
        let mut o = Occurrences { id_of: HashMap::default(), atoms: Vec::new(), products: Vec::new() };
        for (_, f) in preds {
            let mut ids: Vec<u32> = f.atoms().iter().map(|a| o.id(identity(&a.mu))).collect();
            ids.sort_unstable();
            ids.dedup();
            o.atoms.push(ids);
            let mut literals = Vec::new();
            let is_product = product(f, true, &mut |a: &Atom, positive| {
                literals.push((identity(&a.mu), positive));
                true
            });
            let product = is_product.then(|| literals.iter().map(|&(mu, positive)| (o.id(mu), positive)).collect());
            o.products.push(product);
        }
        o
    }

    fn id(&mut self, mu: usize) -> u32 {
        let next = self.id_of.len() as u32;
        *self.id_of.entry(mu).or_insert(next)
    }
}

/// A comparison's identity: its `mu`'s address, which the interner makes one per
/// distinct expression.
fn identity(mu: &Arc<Expr>) -> usize {
    Arc::as_ptr(mu) as usize
}

/// Tells each of a spec's predicates which of the `used` preds (in file order) make
/// its comparison, and returns those that are products of the spec's predicates: what
/// a guard can be read by.
fn name_predicates(
    preds: &[(String, Arc<Formula<Atom>>)],
    occurrences: &Occurrences,
    used: &[usize],
    index: &HashMap<usize, usize>,
    predicates: &mut [Predicate],
) -> Vec<NamedProduct> {
    // The spec's predicates by the file's numbering of comparisons.
    let local: HashMap<u32, usize> =
        index.iter().filter_map(|(mu, &i)| occurrences.id_of.get(mu).map(|&g| (g, i))).collect();
    let mut names = Vec::new();
    for &p in used {
        let name = &preds[p].0;
        for g in &occurrences.atoms[p] {
            if let Some(&i) = local.get(g) {
                // Each pred is visited once, and its comparisons are distinct.
                predicates[i].preds.push(name.clone());
            }
        }
        let Some(product) = &occurrences.products[p] else { continue };
        let literals: Option<Vec<(usize, bool)>> =
            product.iter().map(|(g, positive)| local.get(g).map(|&i| (i, *positive))).collect();
        if let Some(mut literals) = literals {
            literals.sort_unstable();
            literals.dedup();
            // `a & !a` names nothing a guard can hold.
            if literals.windows(2).all(|w| w[0].0 != w[1].0) {
                names.push(NamedProduct { name: name.clone(), literals });
            }
        }
    }
    names
}

/// Whether `f` (under `positive`) is a product of literals, each passed to `literal`
/// (which says whether the atom is one of the spec's). A shared node is looked at once
/// under each polarity: its literals are passed the first time.
fn product(f: &Formula<Atom>, positive: bool, literal: &mut dyn FnMut(&Atom, bool) -> bool) -> bool {
    product_in(f, positive, literal, &mut Memo::new())
}

fn product_in(
    f: &Formula<Atom>,
    positive: bool,
    literal: &mut dyn FnMut(&Atom, bool) -> bool,
    seen: &mut Memo<bool>,
) -> bool {
    let mut all = |v: &[Arc<Formula<Atom>>], positive: bool| {
        !v.is_empty()
            && v.iter().all(|g| seen.once_under(g, positive, |seen, g| product_in(g, positive, literal, seen)))
    };
    match f {
        Formula::Atom(a) => literal(a, positive),
        Formula::Not(g) => all(std::slice::from_ref(g), !positive),
        Formula::And(v) if positive => all(v, true),
        Formula::Or(v) if !positive => all(v, false),
        _ => false,
    }
}

/// `text` with each run of white space as one space, and none at either end.
pub(super) fn one_line(text: &str) -> String {
    let mut line = String::with_capacity(text.len());
    for word in text.split_whitespace() {
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    line
}

fn item_names(item: &Item) -> Vec<&ast::Ident> {
    match item {
        Item::State { names, .. } => names.iter().collect(),
        Item::Param { name, .. } | Item::Def { name, .. } | Item::Pred { name, .. } | Item::Spec { name, .. } => {
            vec![name]
        }
    }
}
