//! The syntax layer: the pest grammar (`grammar/spec.pest`), the AST with byte spans,
//! the parser that turns text into it, the pretty-printer that turns it back into
//! text, and the library's diagnostic type. It knows nothing of meaning; `logic`
//! checks what a parsed file says.

pub mod ast;
mod diagnostic;
mod parser;
mod pieces;
mod print;
mod render;
mod syntax_error;

pub use diagnostic::{closest, Diagnostic, Diagnostics, Label, Severity};
pub use parser::{parse, parse_into, Limits};
pub use print::{print_expr, print_file};
pub use render::{emit, render};

/// A byte range `start..end` in the source text.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Span {
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Span {
        // Inputs are bounded by `Limits::max_bytes`, far below u32::MAX.
        Span { start: start.min(u32::MAX as usize) as u32, end: end.min(u32::MAX as usize) as u32 }
    }

    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }

    pub fn join(self, other: Span) -> Span {
        Span { start: self.start.min(other.start), end: self.end.max(other.end) }
    }
}
