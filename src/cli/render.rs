//! Diagnostics to text with codespan-reporting: the one place that knows how errors
//! look. The location line reads `FILE:LINE:COLUMN`, as cli.md asks.

use codespan_reporting::diagnostic::{Diagnostic as Report, Label as ReportLabel};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, termcolor};

use crate::syntax::Diagnostic;

/// Renders diagnostics of one file, colourless, as they appear on stderr.
pub fn render(file_name: &str, source: &str, diagnostics: &[Diagnostic]) -> String {
    let mut buffer = termcolor::Buffer::no_color();
    write(&mut buffer, file_name, source, diagnostics);
    String::from_utf8_lossy(buffer.as_slice()).into_owned()
}

/// Writes diagnostics to stderr, in colour when stderr is a terminal.
pub fn emit(file_name: &str, source: &str, diagnostics: &[Diagnostic]) {
    let choice =
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) { termcolor::ColorChoice::Auto } else { termcolor::ColorChoice::Never };
    // Into one buffer, then one write: stderr is unbuffered, and codespan writes a
    // character at a time, so a diagnostic on a 7 MB line took 15 s of system calls.
    let writer = termcolor::BufferWriter::stderr(choice);
    let mut buffer = writer.buffer();
    write(&mut buffer, file_name, source, diagnostics);
    // As in `write`: stderr gone is nothing to report.
    let _ = writer.print(&buffer);
}

fn write(out: &mut dyn termcolor::WriteColor, file_name: &str, source: &str, diagnostics: &[Diagnostic]) {
    let file = SimpleFile::new(file_name, source);
    let config = term::Config::default();
    for d in diagnostics {
        let clamp = |r: std::ops::Range<usize>| {
            let end = r.end.min(source.len());
            r.start.min(end)..end
        };
        let mut labels = vec![ReportLabel::primary((), clamp(d.primary.span.range())).with_message(&d.primary.message)];
        labels.extend(d.secondary.iter().map(|l| ReportLabel::secondary((), clamp(l.span.range())).with_message(&l.message)));
        let report = Report::error()
            .with_code(d.code)
            .with_message(&d.message)
            .with_labels(labels)
            .with_notes(d.help.iter().map(|h| format!("help: {h}")).collect());
        // Writing to stderr or a buffer fails only if the stream is gone; nothing
        // useful can be done about that here.
        let _ = term::emit(out, &config, &file, &report);
    }
}
