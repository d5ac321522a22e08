//! The syntax layer: the pest grammar (`grammar/spec.pest`), the AST with byte spans,
//! the parser that turns text into it, the pretty-printer that turns it back into
//! text, and the library's diagnostic type. It knows nothing of meaning; `logic`
//! checks what a parsed file says.

pub mod ast;
mod diagnostic;
mod grammar;
mod parser;
mod print;
mod render;
mod syntax_error;

pub(crate) use diagnostic::write_diagnostics;
pub use diagnostic::{closest, Diagnostic, Diagnostics, Label, Severity};
pub use parser::{parse, Limits};
pub use print::{number, print_expr, print_file};
pub use render::{emit, render};

/// A byte range `start..end` in the source text.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Span {
    /// The first byte.
    pub start: u32,
    /// One past the last byte.
    pub end: u32,
}

impl Span {
    /// `start..end`, clamped to `u32`.
    pub fn new(start: usize, end: usize) -> Span {
        // Inputs are bounded by `Limits::max_bytes`, far below u32::MAX.
        Span { start: start.min(u32::MAX as usize) as u32, end: end.min(u32::MAX as usize) as u32 }
    }

    /// As a `Range` for slicing the source.
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }

    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span { start: self.start.min(other.start), end: self.end.max(other.end) }
    }
}
