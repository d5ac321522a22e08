//! The library's own diagnostic type: a stable code, a message, labelled spans and
//! help lines. Rendering (codespan-reporting) happens at the edge, in `cli::render`,
//! so every layer can report without knowing how it is shown.

use super::Span;

/// One labelled place in the source.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    /// The bytes it points at.
    pub span: Span,
    /// What is said there.
    pub message: String,
}

/// Whether a diagnostic stops the run (an error) or only tells (a warning: the exit
/// status stays what it was).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum Severity {
    /// The run fails.
    #[default]
    Error,
    /// Said; the run goes on.
    Warning,
}

/// An error (or a warning) in a spec file, with where it is and what would fix it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// Stable code such as `E0101` or `W0801`; `docs/language.md` lists them.
    pub code: &'static str,
    /// Error or warning.
    pub severity: Severity,
    /// What is wrong, in one line.
    pub message: String,
    /// Where it is.
    pub primary: Label,
    /// Other places that explain it (where a name was first defined, ...).
    pub secondary: Vec<Label>,
    /// What would fix it.
    pub help: Vec<String>,
}

impl Diagnostic {
    /// An error with code, message, and the label at its place.
    pub fn new(code: &'static str, message: impl Into<String>, span: Span, label: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            primary: Label { span, message: label.into() },
            secondary: Vec::new(),
            help: Vec::new(),
        }
    }

    /// A warning: said, and the run goes on.
    pub fn warning(code: &'static str, message: impl Into<String>, span: Span, label: impl Into<String>) -> Self {
        Diagnostic { severity: Severity::Warning, ..Diagnostic::new(code, message, span, label) }
    }

    /// Adds a labelled place that explains the error.
    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Self {
        self.secondary.push(Label { span, message: message.into() });
        self
    }

    /// Adds a help line.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help.push(help.into());
        self
    }
}

/// Diagnostics of one run, in source order; a non-empty list means the input is bad.
pub type Diagnostics = Vec<Diagnostic>;

/// The one-line report of a list of diagnostics, for `Display`: how many errors, then
/// each diagnostic's code, message and byte offset (without the source, which the
/// rendered report shows).
pub(crate) fn write_diagnostics(f: &mut std::fmt::Formatter<'_>, diagnostics: &[Diagnostic]) -> std::fmt::Result {
    let errors = diagnostics.iter().filter(|d| d.severity == Severity::Error).count();
    write!(f, "{errors} error(s) in the spec source")?;
    for (i, d) in diagnostics.iter().enumerate() {
        let sep = if i == 0 { ": " } else { "; " };
        write!(f, "{sep}[{}] {} (at byte {})", d.code, d.message, d.primary.span.start)?;
    }
    Ok(())
}

/// The closest candidate to `name` by edit distance, for "did you mean" hints.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = name.chars().count() / 3;
    candidates
        .into_iter()
        .map(|c| (edit_distance(&name.to_lowercase(), &c.to_lowercase()), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb { prev } else { 1 + prev.min(cur).min(row[j]) };
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_finds_case_and_typo_neighbours() {
        assert_eq!(closest("gren", ["red", "green", "blue"]), Some("green"));
        assert_eq!(closest("GREEN", ["red", "green"]), Some("green"));
        assert_eq!(closest("zzz", ["red", "green"]), None);
    }
}
