//! The grammar (grammar/spec.pest) as pest's parser type and its `Rule`s: what
//! `parser` walks into the AST, and what `syntax_error` parses again to say what was
//! expected. Its own module so that neither of those needs the other's.

use pest_derive::Parser;

#[derive(Parser)]
#[grammar = "../grammar/spec.pest"]
pub(super) struct SpecParser;
