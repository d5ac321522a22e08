//! A diagnostic's source lines cut to a window around its labels when a line is too
//! long to print: a 16 MiB one-line file with an error at its end would otherwise
//! print all 16 MiB. Line numbers, columns and label positions stay those of the
//! original file; codespan-reporting reads them through the `Files` trait.

use std::ops::Range;

use codespan_reporting::files::{Error, Files};

/// Lines longer than this many bytes are cut.
pub const LONG_LINE: usize = 240;
/// Bytes kept on each side of the labels on a cut line.
const CONTEXT: usize = 60;
/// The most bytes of one line an excerpt keeps, however long its labels.
const WIDEST: usize = 2 * LONG_LINE;
/// Marks the bytes left out at either end of a cut line.
const ELIDED: &str = "…";

/// The lines a diagnostic shows, each cut to its window.
pub struct Excerpt<'a> {
    name: &'a str,
    text: String,
    lines: Vec<Line>,
}

struct Line {
    /// The line's index in the original source.
    original: usize,
    /// Where its kept bytes (with the marks) are in `text`.
    range: Range<usize>,
    /// The original byte at which the kept bytes start, and the characters before it.
    from: usize,
    chars_before: usize,
    /// Bytes of the leading mark in `text` (0 when the line is kept from its start).
    mark: usize,
    /// The original byte at which the kept bytes end.
    to: usize,
}

/// The byte ranges of the lines of `source` (without their line breaks).
pub fn line_ranges(source: &str) -> Vec<Range<usize>> {
    let mut start = 0;
    let mut lines = Vec::new();
    for (i, b) in source.bytes().enumerate() {
        if b == b'\n' {
            lines.push(start..i);
            start = i + 1;
        }
    }
    lines.push(start..source.len());
    lines
}

fn floor_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn ceil_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i += 1;
    }
    i
}

impl<'a> Excerpt<'a> {
    /// The excerpt of `source` showing `labels` (byte ranges), or `None` when every line
    /// they touch is short enough to print whole.
    pub fn new(name: &'a str, source: &str, lines: &[Range<usize>], labels: &[Range<usize>]) -> Option<Excerpt<'a>> {
        let line_of = |byte: usize| lines.partition_point(|l| l.end < byte).min(lines.len() - 1);
        let mut touched: Vec<(usize, Range<usize>)> = Vec::new();
        for label in labels {
            let line = line_of(label.start);
            // A label running past its line is shown on its first line only.
            let end = label.end.min(lines[line].end).max(label.start);
            match touched.iter_mut().find(|(l, _)| *l == line) {
                Some((_, r)) => *r = r.start.min(label.start)..r.end.max(end),
                None => touched.push((line, label.start..end)),
            }
        }
        if touched.iter().all(|(l, _)| lines[*l].len() <= LONG_LINE) {
            return None;
        }
        // codespan prints the one line between two shown lines: it is kept too.
        touched.sort_by_key(|(l, _)| *l);
        let between: Vec<usize> = touched.windows(2).filter(|w| w[1].0 == w[0].0 + 2).map(|w| w[0].0 + 1).collect();
        touched.extend(between.into_iter().map(|l| (l, lines[l].start..lines[l].start)));
        touched.sort_by_key(|(l, _)| *l);
        let mut excerpt = Excerpt { name, text: String::new(), lines: Vec::new() };
        for (original, labelled) in touched {
            let whole = lines[original].clone();
            let from = floor_boundary(source, labelled.start.saturating_sub(CONTEXT).max(whole.start));
            let to = ceil_boundary(source, (labelled.end + CONTEXT).min(whole.end).min(from + WIDEST).max(from));
            let start = excerpt.text.len();
            let mark = if from > whole.start { ELIDED.len() } else { 0 };
            if mark > 0 {
                excerpt.text.push_str(ELIDED);
            }
            excerpt.text.push_str(&source[from..to]);
            if to < whole.end {
                excerpt.text.push_str(ELIDED);
            }
            excerpt.text.push('\n');
            let chars_before = source[whole.start..from].chars().count();
            excerpt.lines.push(Line { original, range: start..excerpt.text.len(), from, chars_before, mark, to });
        }
        Some(excerpt)
    }

    /// Where the original bytes `range` are shown: inside the window of the line the
    /// range starts on (bytes cut away are shown at the nearer end of the window).
    pub fn span(&self, lines: &[Range<usize>], range: Range<usize>) -> Range<usize> {
        let original = lines.partition_point(|l| l.end < range.start).min(lines.len() - 1);
        match self.lines.iter().find(|l| l.original == original) {
            Some(l) => {
                let shown = |byte: usize| l.range.start + l.mark + (byte.clamp(l.from, l.to) - l.from);
                shown(range.start)..shown(range.end.max(range.start))
            }
            None => 0..0,
        }
    }

    fn shown(&self, line_index: usize) -> Result<&Line, Error> {
        self.lines
            .iter()
            .find(|l| l.original == line_index)
            .ok_or(Error::LineTooLarge { given: line_index, max: self.lines.last().map_or(0, |l| l.original) })
    }
}

impl<'e> Files<'e> for Excerpt<'_> {
    type FileId = ();
    type Name = &'e str;
    type Source = &'e str;

    fn name(&'e self, (): ()) -> Result<&'e str, Error> {
        Ok(self.name)
    }

    fn source(&'e self, (): ()) -> Result<&'e str, Error> {
        Ok(&self.text)
    }

    fn line_index(&'e self, (): (), byte_index: usize) -> Result<usize, Error> {
        let k = self.lines.partition_point(|l| l.range.start <= byte_index).saturating_sub(1);
        Ok(self.lines.get(k).map_or(0, |l| l.original))
    }

    fn line_range(&'e self, (): (), line_index: usize) -> Result<Range<usize>, Error> {
        Ok(self.shown(line_index)?.range.clone())
    }

    fn column_number(&'e self, (): (), line_index: usize, byte_index: usize) -> Result<usize, Error> {
        let l = self.shown(line_index)?;
        let kept = l.range.start + l.mark;
        let within = self.text.get(kept..byte_index.max(kept)).map_or(0, |s| s.chars().count());
        Ok(l.chars_before + within + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_line_is_cut_around_its_label_and_keeps_its_numbers() {
        let long = format!("state x\nspec s = F {} > 1\n", "x + ".repeat(200) + "oops");
        let at = long.find("oops").unwrap();
        let lines = line_ranges(&long);
        let label = at..at + 4;
        let excerpt = Excerpt::new("f.spec", &long, &lines, std::slice::from_ref(&label)).expect("line 2 is long");
        assert!(excerpt.text.len() < 2 * CONTEXT + 20, "{}", excerpt.text);
        assert!(excerpt.text.starts_with(ELIDED) && excerpt.text.contains("oops > 1"), "{}", excerpt.text);
        let shown = excerpt.span(&lines, at..at + 4);
        assert_eq!(&excerpt.text[shown.clone()], "oops");
        let shown = shown.start;
        assert_eq!(excerpt.line_index((), shown).unwrap(), 1);
        let column = long[lines[1].start..at].chars().count() + 1;
        assert_eq!(excerpt.column_number((), 1, shown).unwrap(), column);
        let short = "state x\nspec s = F y > 1\n";
        let (label, lines) = (18..19, line_ranges(short));
        assert!(
            Excerpt::new("f.spec", short, &lines, std::slice::from_ref(&label)).is_none(),
            "short lines print whole"
        );
    }
}
