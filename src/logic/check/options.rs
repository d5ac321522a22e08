//! What checking takes besides the file, and why a file did not check.

use crate::syntax::Diagnostic;

/// What `check` takes besides the file.
#[derive(Clone, Debug)]
pub struct CheckOptions {
    /// `--param NAME=VALUE` overrides, applied to the file's `param` items.
    pub params: Vec<(String, f64)>,
    /// Nodes checking may build (`--max-expanded`): the text's, each name one node
    /// wherever it is used (every item is one shared node: expressions and formulas
    /// are DAGs, so `pred p1 = p0 & p0` doubling for 30 lines is 30 nodes, not 2^30),
    /// and what it writes out per item, which sharing does not make linear: each spec
    /// its own numbered copy of what it reaches, each pred its list of comparisons.
    /// A chain of specs that each name the one before is refused here, as it grows,
    /// rather than costing n^2 later.
    pub max_expanded: u64,
    /// Levels an item may nest with every name replaced by its definition
    /// (`--max-depth`): the passes after this one recurse that deep, and the compiled
    /// JSON nests that deep, so a chain of 500 000 defs each using the one before is
    /// refused here rather than overflowing a stack or writing a file `from_json`
    /// refuses.
    pub max_depth: u64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions { params: Vec::new(), max_expanded: DEFAULT_MAX_EXPANDED, max_depth: DEFAULT_MAX_DEPTH }
    }
}

/// `CheckOptions::max_expanded`'s default: above the 12 million nodes the text of a
/// 16 MiB file holds at most (`x>0&` four million times).
pub const DEFAULT_MAX_EXPANDED: u64 = 1 << 24;

/// `CheckOptions::max_depth`'s default: a tenth of what the compiled-JSON reader
/// accepts, and shallow enough for the recursive passes on an 8 MiB stack (a Python
/// thread's; the tests round-trip 20 000 levels on one).
pub const DEFAULT_MAX_DEPTH: u64 = 10_000;

/// Why a file did not check: its errors in source order, or a `--param` that names no
/// `param` of the file.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckError {
    kind: CheckErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
enum CheckErrorKind {
    Source(Vec<Diagnostic>),
    UnknownParam { name: String, suggestion: Option<String> },
}

impl CheckError {
    pub(crate) fn in_source(diagnostics: Vec<Diagnostic>) -> CheckError {
        CheckError { kind: CheckErrorKind::Source(diagnostics) }
    }

    pub(crate) fn unknown_param(name: String, suggestion: Option<String>) -> CheckError {
        CheckError { kind: CheckErrorKind::UnknownParam { name, suggestion } }
    }

    /// The file's errors (and warnings), in source order; empty for an unknown
    /// `--param`.
    pub fn diagnostics(&self) -> &[Diagnostic] {
        match &self.kind {
            CheckErrorKind::Source(d) => d,
            CheckErrorKind::UnknownParam { .. } => &[],
        }
    }

    /// The `--param` name the file has no `param` for, if that is the error.
    pub fn unknown_param_name(&self) -> Option<&str> {
        match &self.kind {
            CheckErrorKind::UnknownParam { name, .. } => Some(name),
            CheckErrorKind::Source(_) => None,
        }
    }

    /// The file's `param` an unknown `--param` most likely meant.
    pub fn suggestion(&self) -> Option<&str> {
        match &self.kind {
            CheckErrorKind::UnknownParam { suggestion, .. } => suggestion.as_deref(),
            CheckErrorKind::Source(_) => None,
        }
    }
}

impl std::fmt::Display for CheckError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            CheckErrorKind::Source(d) => crate::syntax::write_diagnostics(f, d),
            CheckErrorKind::UnknownParam { name, suggestion } => {
                write!(f, "--param {name}: the file has no param `{name}`")?;
                if let Some(s) = suggestion {
                    write!(f, " (did you mean `{s}`?)")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for CheckError {}

#[cfg(test)]
mod tests {
    use crate::logic::CheckOptions;

    fn check(source: &str, options: &CheckOptions) -> super::CheckError {
        let file = crate::syntax::parse(source, crate::syntax::Limits::default()).expect("the test source parses");
        crate::logic::check(&file, source, options).expect_err("the test source does not check")
    }

    #[test]
    fn the_message_says_every_error_and_the_accessors_say_which_kind() {
        let e = check("state x\nspec s = F y > 0 & G z < 1\n", &CheckOptions::default());
        let message = e.to_string();
        assert!(message.starts_with("2 error(s)") && message.matches("[E0105]").count() == 2, "{message}");
        assert_eq!((e.diagnostics().len(), e.unknown_param_name()), (2, None));
        let options = CheckOptions { params: vec![("radiu".into(), 1.0)], ..CheckOptions::default() };
        let e = check("state x\nparam radius = 1\nspec s = F x > radius\n", &options);
        assert!(e.diagnostics().is_empty());
        assert_eq!((e.unknown_param_name(), e.suggestion()), (Some("radiu"), Some("radius")));
        assert_eq!(e.to_string(), "--param radiu: the file has no param `radiu` (did you mean `radius`?)");
    }
}
