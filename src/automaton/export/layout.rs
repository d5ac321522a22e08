//! The layout `specc compile` writes JSON in: pretty at the top, every array or object
//! that fits in `JSON_LINE` columns on one line. It works on a `Layout` tree whose
//! leaves are already JSON text, so that a spec's transitions (a million of them, at
//! most) are held as one short string each rather than as `serde_json::Value` maps,
//! which cost about thirty times as much.

use serde_json::Value;

/// The widest line the layout joins onto one.
const JSON_LINE: usize = 100;
/// The deepest indentation it writes (in spaces); below it a value is on one line.
const JSON_DEEPEST: usize = 24;

/// A JSON document to lay out.
pub(super) enum Layout {
    /// A value as compact JSON text (a scalar, or a container kept whole while it
    /// fits), and the width the layout counts for it (a string's without escapes).
    Text(String, usize),
    /// An array.
    Array(Vec<Layout>),
    /// An object, keys in the order written (serde_json's: sorted).
    Object(Vec<(String, Layout)>),
}

impl Layout {
    /// The layout of `v`, every non-empty container open down to the depth where the
    /// layout writes everything on one line; below it a subtree is its text, so that a
    /// deep expression is neither copied into a deep layout nor walked recursively.
    pub(super) fn of(v: Value) -> Layout {
        Layout::of_at(v, 0)
    }

    fn of_at(v: Value, depth: usize) -> Layout {
        if 2 * depth >= JSON_DEEPEST {
            let width = width(&v);
            return Layout::Text(v.to_string(), width);
        }
        match v {
            Value::Array(a) if !a.is_empty() => {
                Layout::Array(a.into_iter().map(|v| Layout::of_at(v, depth + 1)).collect())
            }
            Value::Object(o) if !o.is_empty() => {
                Layout::Object(o.into_iter().map(|(k, v)| (k, Layout::of_at(v, depth + 1))).collect())
            }
            other => {
                let width = width(&other);
                Layout::Text(other.to_string(), width)
            }
        }
    }

    /// A value kept as its compact JSON text, opened only if it does not fit where it
    /// is written. It must hold no strings (its width is its length).
    pub(super) fn whole(text: String) -> Layout {
        let width = text.len();
        Layout::Text(text, width)
    }

    /// Writes a container kept whole (`whole`) that does not fit at `indent`: its
    /// items or entries one a line, each written as a `whole` text in turn. Only
    /// `whole` texts are opened (every other container text sits where nothing is
    /// opened), so a key holds no escape and an item's width is its length. The text
    /// is split where it stands and written from its slices: reading it back as a
    /// `Value` cost a quarter of the compile of a spec whose guards have hundreds of
    /// primes (clutter_6015), and a `String` per item still a tenth.
    fn write_opened(text: &str, indent: usize, out: &mut String) {
        let inner = &text[1..text.len() - 1];
        let (open, close) = if text.starts_with('{') { ('{', '}') } else { ('[', ']') };
        out.push(open);
        for (i, item) in top_level_items(inner).enumerate() {
            out.push_str(if i == 0 { "\n" } else { ",\n" });
            out.extend(std::iter::repeat_n(' ', indent + 2));
            let value = if open == '{' {
                let colon = item.find("\":").expect("an entry of JSON specc wrote has a key") + 1;
                out.push_str(&item[..colon]);
                out.push_str(": ");
                &item[colon + 1..]
            } else {
                item
            };
            Layout::write_text(value, value.len(), indent + 2, out);
        }
        out.push('\n');
        out.extend(std::iter::repeat_n(' ', indent));
        out.push(close);
    }

    /// Writes a `Text` of `width` at `indent`: a container kept whole that does not
    /// fit is opened after all.
    fn write_text(text: &str, width: usize, indent: usize, out: &mut String) {
        let container = text.starts_with('[') || text.starts_with('{');
        let room = JSON_LINE.saturating_sub(indent);
        if container && indent < JSON_DEEPEST && width > room && text.len() > 2 {
            Layout::write_opened(text, indent, out);
        } else {
            out.push_str(text);
        }
    }

    /// The entry `key` of an object, if it is one and has it.
    pub(super) fn entry(&mut self, key: &str) -> Option<&mut Layout> {
        match self {
            Layout::Object(entries) => entries.iter_mut().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// Writes the layout at `indent` spaces.
    pub(super) fn write(&self, indent: usize, out: &mut String) {
        let room = JSON_LINE.saturating_sub(indent);
        let (open, close) = match self {
            Layout::Text(text, width) => return Layout::write_text(text, *width, indent, out),
            Layout::Array(_) => ('[', ']'),
            Layout::Object(_) => ('{', '}'),
        };
        if indent >= JSON_DEEPEST || self.fits(&mut (room as isize)) {
            self.compact(out);
            return;
        }
        out.push(open);
        let item = |i: usize, key: Option<&str>, v: &Layout, out: &mut String| {
            out.push_str(if i == 0 { "\n" } else { ",\n" });
            out.extend(std::iter::repeat_n(' ', indent + 2));
            if let Some(k) = key {
                out.push_str(&Value::String(k.to_string()).to_string());
                out.push_str(": ");
            }
            v.write(indent + 2, out);
        };
        match self {
            Layout::Array(items) => items.iter().enumerate().for_each(|(i, v)| item(i, None, v, out)),
            Layout::Object(entries) => entries.iter().enumerate().for_each(|(i, (k, v))| item(i, Some(k), v, out)),
            Layout::Text(..) => unreachable!("text is written above"),
        }
        out.push('\n');
        out.extend(std::iter::repeat_n(' ', indent));
        out.push(close);
    }

    /// Whether the layout written compactly takes at most `room` bytes; stops counting
    /// as soon as it does not, so asking costs at most `room`, however large it is.
    /// Keys' escapes are not counted: this only chooses a layout.
    fn fits(&self, room: &mut isize) -> bool {
        *room -= match self {
            Layout::Text(_, width) => *width,
            Layout::Array(items) => 1 + items.len().max(1),
            Layout::Object(entries) => 1 + entries.iter().map(|(k, _)| k.len() + 4).sum::<usize>().max(1),
        } as isize;
        *room >= 0
            && match self {
                Layout::Text(..) => true,
                Layout::Array(items) => items.iter().all(|v| v.fits(room)),
                Layout::Object(entries) => entries.iter().all(|(_, v)| v.fits(room)),
            }
    }

    fn compact(&self, out: &mut String) {
        match self {
            Layout::Text(text, _) => out.push_str(text),
            Layout::Array(items) => {
                out.push('[');
                for (i, v) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    v.compact(out);
                }
                out.push(']');
            }
            Layout::Object(entries) => {
                out.push('{');
                for (i, (k, v)) in entries.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&Value::String(k.clone()).to_string());
                    out.push(':');
                    v.compact(out);
                }
                out.push('}');
            }
        }
    }
}

/// The bytes of JSON text outside its strings (quotes and contents skipped), with
/// their offsets: where brackets and commas are structure.
pub(super) fn outside_strings(text: &str) -> impl Iterator<Item = (usize, u8)> + '_ {
    let (mut in_string, mut escaped) = (false, false);
    text.bytes().enumerate().filter(move |&(_, b)| {
        if in_string {
            match b {
                _ if escaped => escaped = false,
                b'\\' => escaped = true,
                b'"' => in_string = false,
                _ => {}
            }
            return false;
        }
        in_string = b == b'"';
        !in_string
    })
}

/// The items of a compact JSON array's or object's inside, split at its top-level
/// commas (those outside every bracket and string).
fn top_level_items(inner: &str) -> impl Iterator<Item = &str> {
    let mut starts = vec![0];
    let mut depth = 0usize;
    for (i, b) in outside_strings(inner) {
        match b {
            b'[' | b'{' => depth += 1,
            b']' | b'}' => depth -= 1,
            b',' if depth == 0 => starts.push(i + 1),
            _ => {}
        }
    }
    starts.push(inner.len() + 1);
    (0..starts.len() - 1).map(move |k| &inner[starts[k]..starts[k + 1] - 1])
}

/// The width the layout counts for `v` (strings without their escapes), counted only up
/// to one more than a line holds: past that, all it decides is that `v` does not fit.
fn width(v: &Value) -> usize {
    fn count(v: &Value, left: &mut isize) -> bool {
        *left -= match v {
            Value::Array(a) => 1 + a.len().max(1),
            Value::Object(o) => 1 + o.iter().map(|(k, _)| k.len() + 4).sum::<usize>().max(1),
            Value::String(s) => s.len() + 2,
            other => other.to_string().len(),
        } as isize;
        *left >= 0
            && match v {
                Value::Array(a) => a.iter().all(|x| count(x, left)),
                Value::Object(o) => o.values().all(|x| count(x, left)),
                _ => true,
            }
    }
    let cap = JSON_LINE as isize + 1;
    let mut left = cap;
    count(v, &mut left);
    (cap - left.max(0)) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(layout: &Layout, indent: usize) -> String {
        let mut out = String::new();
        layout.write(indent, &mut out);
        out
    }

    /// A text kept whole and opened where it stands is laid out as the value it is.
    #[test]
    fn a_whole_text_opens_as_its_value_would() {
        let cubes: Vec<String> = (0..40).map(|i| format!("[-{},{},{}]", i + 1, i + 2, -(i + 30))).collect();
        let tree = r#"{"and":[{"or":[1,-2,3,-4,5,-6,7,-8,9,-10,11,-12,13]},{"or":[14,15,-16,17,18,19,20,21,22,23,24,25,26,27,28,29]},-30]}"#;
        let texts = [
            format!(r#"{{"from":0,"guard":[{}],"primes":[{}],"to":1}}"#, cubes[..3].join(","), cubes.join(",")),
            format!(r#"{{"from":2,"guard":{tree},"to":3}}"#),
            r#"{"from":1,"guard":[[]],"primes":[],"to":1}"#.to_string(),
            format!("[{}]", (0..30).map(|_| tree).collect::<Vec<_>>().join(",")),
        ];
        for text in &texts {
            let value: Value = serde_json::from_str(text).unwrap();
            for indent in [0, 8, 20, 24] {
                assert_eq!(written(&Layout::whole(text.clone()), indent), written(&Layout::of(value.clone()), indent));
            }
        }
        assert!(written(&Layout::whole(texts[0].clone()), 8).lines().count() > 40, "the primes go one a line");
    }
}
