//! What checking takes besides the file, and why a file did not check.

use crate::syntax::Diagnostic;

/// What `check` takes besides the file.
#[derive(Clone, Debug)]
pub struct CheckOptions {
    /// `--param NAME=VALUE` overrides, applied to the file's `param` items.
    pub params: Vec<(String, f64)>,
    /// Nodes the file's `def`s, `pred`s and `spec`s may have together with every name
    /// replaced by its definition (`--max-expanded`). A name used twice is two copies
    /// to every pass after this one, so `def d1 = d0 + d0` doubling for 64 lines is
    /// refused here, at once, rather than costing 2^64 steps later.
    pub max_expanded: u64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions { params: Vec::new(), max_expanded: DEFAULT_MAX_EXPANDED }
    }
}

/// `CheckOptions::max_expanded`'s default: above the 12 million nodes a 16 MiB
/// file without repeated names holds at most (`x>0&` four million times), so only
/// repetition meets it.
pub const DEFAULT_MAX_EXPANDED: u64 = 1 << 24;

/// Why a file did not check.
#[derive(Clone, Debug, PartialEq)]
pub enum CheckError {
    /// Errors in the file, in source order.
    Source(Vec<Diagnostic>),
    /// A `--param` names no `param` of the file.
    UnknownParam {
        /// The name given.
        name: String,
        /// The file's `param` it most likely meant.
        suggestion: Option<String>,
    },
}

impl std::fmt::Display for CheckError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckError::Source(d) => write!(f, "{} error(s) in the spec file", d.len()),
            CheckError::UnknownParam { name, suggestion } => {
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
