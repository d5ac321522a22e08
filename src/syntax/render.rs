//! Diagnostics to text with codespan-reporting: the one place that knows how errors
//! look. The location line reads `FILE:LINE:COLUMN`, as cli.md asks.

use codespan_reporting::diagnostic::{Diagnostic as Report, Label as ReportLabel};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, termcolor};

use std::borrow::Cow;

use super::{Diagnostic, Severity};

mod excerpt;
use excerpt::{line_ranges, Excerpt};

/// Renders diagnostics of one file, colourless, as they appear on stderr.
pub fn render(file_name: &str, source: &str, diagnostics: &[Diagnostic]) -> String {
    let mut buffer = termcolor::Buffer::no_color();
    write(&mut buffer, file_name, source, diagnostics);
    String::from_utf8_lossy(buffer.as_slice()).into_owned()
}

/// Writes diagnostics to stderr, in colour when stderr is a terminal.
pub fn emit(file_name: &str, source: &str, diagnostics: &[Diagnostic]) {
    let choice = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        termcolor::ColorChoice::Auto
    } else {
        termcolor::ColorChoice::Never
    };
    // Into one buffer, then one write: stderr is unbuffered, and codespan writes a
    // character at a time, so a diagnostic on a 7 MB line took 15 s of system calls.
    let writer = termcolor::BufferWriter::stderr(choice);
    let mut buffer = writer.buffer();
    write(&mut buffer, file_name, source, diagnostics);
    // As in `write`: stderr gone is nothing to report.
    let _ = writer.print(&buffer);
}

/// `s` with control characters (ESC, NUL, a lone CR, C1 codes...) shown as `?`, one per
/// byte, so that input echoed into a diagnostic cannot drive the terminal and every
/// span still points at the same bytes. Newlines, tabs and CRLF stay.
fn visible(s: &str) -> Cow<'_, str> {
    let mut chars = s.char_indices().peekable();
    let harmless =
        |c: char, next: Option<char>| !c.is_control() || c == '\n' || c == '\t' || (c == '\r' && next == Some('\n'));
    if s.chars().all(|c| !c.is_control() || c == '\n' || c == '\t') {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len());
    while let Some((_, c)) = chars.next() {
        let next = chars.peek().map(|&(_, n)| n);
        if harmless(c, next) {
            out.push(c);
        } else {
            out.extend(std::iter::repeat_n('?', c.len_utf8()));
        }
    }
    Cow::Owned(out)
}

fn write(out: &mut dyn termcolor::WriteColor, file_name: &str, source: &str, diagnostics: &[Diagnostic]) {
    let (file_name, source) = (visible(file_name), visible(source));
    let source: &str = &source;
    let file = SimpleFile::new(file_name.as_ref(), source);
    let lines = line_ranges(source);
    let config = term::Config::default();
    for d in diagnostics {
        let clamp = |r: std::ops::Range<usize>| {
            let end = r.end.min(source.len());
            r.start.min(end)..end
        };
        let places: Vec<(std::ops::Range<usize>, &str, bool)> = std::iter::once((&d.primary, true))
            .chain(d.secondary.iter().map(|l| (l, false)))
            .map(|(l, primary)| (clamp(l.span.range()), l.message.as_str(), primary))
            .collect();
        let ranges: Vec<std::ops::Range<usize>> = places.iter().map(|(r, _, _)| r.clone()).collect();
        // A label on a line too long to print whole is shown in a window of it.
        let excerpt = Excerpt::new(file_name.as_ref(), source, &lines, &ranges);
        let labels = places
            .iter()
            .map(|(range, message, primary)| {
                let range = match &excerpt {
                    Some(e) => e.span(&lines, range.clone()),
                    None => range.clone(),
                };
                let label = if *primary { ReportLabel::primary((), range) } else { ReportLabel::secondary((), range) };
                label.with_message(visible(message))
            })
            .collect();
        let report = match d.severity {
            Severity::Error => Report::error(),
            Severity::Warning => Report::warning(),
        }
        .with_code(d.code)
        .with_message(visible(&d.message))
        .with_labels(labels)
        .with_notes(d.help.iter().map(|h| format!("help: {}", visible(h))).collect());
        // Writing to stderr or a buffer fails only if the stream is gone; nothing
        // useful can be done about that here.
        let _ = match &excerpt {
            Some(e) => term::emit(out, &config, e, &report),
            None => term::emit(out, &config, &file, &report),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::CheckOptions;

    /// An escape sequence in a name reaches the message and the source line: neither
    /// may reach the terminal raw (issue 23).
    #[test]
    fn control_characters_never_reach_the_terminal() {
        let source = "state x\nspec s = F x > 0 & \u{1b}[2J\u{0}oops\u{85} > 1\r\n";
        let Err(e) = crate::check_str(source, &CheckOptions::default()) else { panic!("the source has errors") };
        let text = render("evil\u{7}.spec", source, e.diagnostics());
        assert!(!text.chars().any(|c| c.is_control() && c != '\n'), "{text:?}");
        assert!(text.contains("evil?.spec:2:"), "{text}");
        assert_eq!(visible("a\r\nb\tc"), "a\r\nb\tc");
        assert_eq!(visible("\u{85}x\r"), "??x?");
    }
}
