//! Syntax errors in words: pest's failure, parsed again with attempt tracking,
//! becomes one diagnostic that says what was expected (grouped into words such as
//! "an operator") and what was found, with hints for the usual slips.

use pest::Parser as _;

use super::grammar::{Rule, SpecParser};
use super::{Diagnostic, Span};

/// Turns pest's failure into words a user knows. The file is parsed once more with
/// pest's attempt tracking, which also records expected literal tokens (`=`, `)`),
/// so the error points at the farthest position any alternative reached.
pub(super) fn pest_error(error: pest::error::Error<Rule>, source: &str) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let mut offset = match error.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<String> = match &error.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            positives.iter().filter_map(|r| describe(*r)).map(str::to_string).collect()
        }
        ErrorVariant::CustomError { .. } => vec![],
    };
    pest::set_error_detail(true);
    let detailed = SpecParser::parse(Rule::file, source).err().and_then(|e| e.parse_attempts());
    pest::set_error_detail(false);
    if let Some(attempts) = detailed {
        if attempts.max_position >= offset {
            if attempts.max_position > offset {
                expected.clear();
            }
            offset = attempts.max_position;
            // Tokens print as their text; ranges (`0..9`) and built-ins are rules'
            // insides, which the rule descriptions cover.
            for t in attempts.expected_tokens() {
                let token = t.to_string();
                let noise = token.trim().is_empty()
                    || token.contains("..")
                    || token == "BUILTIN_RULE"
                    || token == "//"
                    || token == "/*"
                    || token == "\u{feff}";
                if !noise {
                    if let Some(category) = token_category(&token) {
                        expected.push(category);
                    }
                }
            }
            for stack in attempts.call_stacks() {
                if let Some(d) = stack.parent.and_then(describe) {
                    expected.push(d.to_string());
                }
            }
        }
    }
    // Specific tokens first, then kinds of thing, then the end of the file.
    expected.sort_by_key(|e| (!e.starts_with('`'), e.contains("end of the file"), e.clone()));
    expected.dedup();
    // After a complete operand an operator, another item or the end are always
    // possible; naming items there only adds noise when something else is expected.
    if expected.len() > 2 && expected.iter().any(|e| e == "an operator") {
        expected.retain(|e| !e.starts_with("an item"));
    }
    let found = found_at(source, offset);
    let end = (offset + found.len().max(1)).min(source.len().max(offset));
    let what = match expected.len() {
        0 => "unexpected input".to_string(),
        1 => format!("expected {}", expected[0]),
        _ => {
            let (last, rest) = expected.split_last().expect("length checked");
            format!("expected {} or {}", rest.join(", "), last)
        }
    };
    let found_text = if found.is_empty() { "the end of the file".to_string() } else { format!("`{found}`") };
    let before = source[..offset].trim_end();
    let previous_word: &str = {
        // The character before the word may be several bytes long (found by fuzzing).
        let start = before
            .char_indices()
            .rev()
            .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_'))
            .map(|(i, c)| i + c.len_utf8())
            .unwrap_or(0);
        &before[start..]
    };
    if found == "(" && !previous_word.is_empty() && before.len() == offset - (source[..offset].len() - before.len()) {
        let names = ["abs", "min", "max", "sqrt", "exp", "sin", "cos", "norm", "dist"];
        let mut d = Diagnostic::new(
            "E0106",
            format!("`{previous_word}` is not a function"),
            Span::new(before.len() - previous_word.len(), before.len()),
            "called here",
        );
        d = match crate::syntax::closest(previous_word, names) {
            Some(s) => d.with_help(format!("did you mean `{s}`?")),
            None => d.with_help(format!("the functions are {}", names.join(", "))),
        };
        return d;
    }
    let mut d =
        Diagnostic::new("E0001", format!("syntax error: {what}, found {found_text}"), Span::new(offset, end), what);
    if found == "=" || found == "==" {
        d = d.with_help("comparisons are `>=`, `>`, `<=`, `<`; equality is not a predicate");
    } else if found.starts_with(':') {
        d = d.with_help("write bounds as `[a,b]`");
    } else if found.is_empty() && source.matches('(').count() > source.matches(')').count() {
        d = d.with_help("a `(` is never closed");
    } else if matches!(found, "state" | "param" | "def" | "pred" | "spec")
        && source[..offset].matches('(').count() > source[..offset].matches(')').count()
    {
        d = d.with_help("a `(` before this item is never closed");
    } else if ["state", "param", "def", "pred", "spec"]
        .iter()
        .any(|k| found != *k && crate::syntax::closest(found, [*k]).is_some())
    {
        let k = ["state", "param", "def", "pred", "spec"]
            .into_iter()
            .find(|k| crate::syntax::closest(found, [*k]).is_some())
            .expect("checked");
        d = d.with_help(format!("did you mean the item keyword `{k}`?"));
    }
    d
}

/// What a literal token the parser expected stands for, in the words of the error.
fn token_category(token: &str) -> Option<String> {
    Some(match token {
        "=" | ")" | "]" | "," | "[" => format!("`{token}`"),
        ";" | "-" => return None,
        "state" | "param" | "def" | "pred" | "spec" => "an item (`state`, `param`, `def`, `pred`, `spec`)".into(),
        "&" | "|" | "->" | "<->" | "and" | "or" | "implies" | "iff" | "U" | "R" | "W" | "M" | "until" | "release"
        | "weak_until" | "strong_release" | "+" | "*" | "/" | ">=" | "<=" | ">" | "<" | "==" | "!=" | "in" => {
            "an operator".into()
        }
        _ => "an expression".into(),
    })
}

fn found_at(source: &str, offset: usize) -> &str {
    let rest = source.get(offset..).unwrap_or("");
    let first = rest.chars().next();
    let len = match first {
        None => 0,
        Some(c) if c.is_ascii_alphanumeric() || c == '_' => {
            rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len())
        }
        Some(c) if "<>=!-&|".contains(c) => rest.find(|c: char| !"<>=!-&|".contains(c)).unwrap_or(rest.len()).min(3),
        Some(c) => c.len_utf8(),
    };
    &rest[..len.min(40)]
}

fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::EOI => "the end of the file",
        Rule::kw_state | Rule::kw_param | Rule::kw_def | Rule::kw_pred | Rule::kw_spec => {
            "an item (`state`, `param`, `def`, `pred`, `spec`)"
        }
        Rule::item_name | Rule::name | Rule::ident => "a name",
        Rule::param_value => "a number",
        Rule::number => "a number",
        Rule::formula => "a formula",
        Rule::operand => "an expression",
        Rule::prefix
        | Rule::op_not
        | Rule::op_next
        | Rule::op_weak_next
        | Rule::op_eventually
        | Rule::op_always
        | Rule::strong_always => "an expression",
        Rule::call | Rule::function => "an expression",
        Rule::group => "`(`",
        Rule::range | Rule::bounds | Rule::step_count => "`[`",
        Rule::bound => "a bound (an integer, a param or `inf`)",
        Rule::bound_sep => "`,`",
        Rule::logic_op | Rule::binary_temporal | Rule::temporal_op | Rule::arith_op | Rule::kw_in | Rule::in_range => {
            "an operator"
        }
        Rule::minus => "`-`",
        Rule::kw_true | Rule::kw_false => "an expression",
        _ => return None,
    })
}
