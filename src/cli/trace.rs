//! Reading trajectories from CSV: a header naming state components, one row per
//! step. Errors name the file, line and column.

use std::path::Path;

use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};

use super::{Reported, MAX_TRACE_BYTES};

/// A trace as rows of the spec's state vector, in the spec's component order.
#[cfg(test)]
pub(crate) struct Trace {
    /// n x dim, row after row.
    pub values: Vec<f64>,
    pub steps: usize,
}

fn fail(path: &Path, line: usize, column: usize, message: String) -> Reported {
    eprintln!("error[E0501]: {}:{line}:{column}: {message}", path.display());
    Reported
}

/// The longest line of a trace: a row is a few numbers, so a longer line (`/dev/zero`
/// has no line ends at all) is refused before it is held in memory.
const MAX_LINE_BYTES: usize = 1 << 20;

/// Which of the reader's limits was passed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Passed {
    File,
    Line,
}

/// Reads at most `limit` bytes and lines of at most `MAX_LINE_BYTES`, failing with an
/// I/O error past either (and saying which in `passed`).
struct Bounded<R> {
    inner: R,
    read: u64,
    limit: u64,
    line: usize,
    passed: std::rc::Rc<std::cell::Cell<Option<Passed>>>,
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        for &b in &buf[..n] {
            self.line = if b == b'\n' { 0 } else { self.line + 1 };
            if self.line > MAX_LINE_BYTES {
                self.passed.set(Some(Passed::Line));
            }
        }
        if self.read > self.limit {
            self.passed.set(Some(Passed::File));
        }
        match self.passed.get() {
            Some(_) => Err(std::io::Error::other("past a limit")),
            None => Ok(n),
        }
    }
}

/// A reader that writes a copy of every byte it reads (a pipe spooled to a file, so
/// that the backward pass can read it again).
struct Tee<R> {
    inner: R,
    copy: Option<std::fs::File>,
}

impl<R: Read> Read for Tee<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if let Some(copy) = &mut self.copy {
            std::io::Write::write_all(copy, &buf[..n])?;
        }
        Ok(n)
    }
}

/// A temporary file that holds a piped trace while it is monitored, removed when
/// dropped.
pub(crate) struct Spool {
    path: std::path::PathBuf,
}

impl Spool {
    /// A new, empty spool file in the system's temporary folder.
    pub(crate) fn new() -> Result<(Spool, std::fs::File), Reported> {
        static MADE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let k = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = format!("specc-trace-{}-{k}.csv", std::process::id());
        let path = std::env::temp_dir().join(name);
        let file = std::fs::OpenOptions::new().write(true).create_new(true).open(&path).map_err(|e| {
            eprintln!("error: cannot make a temporary file for a piped trace at {}: {e}", path.display());
            Reported
        })?;
        Ok((Spool { path }, file))
    }

    /// Where the spooled copy is.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Spool {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Rows between two marks: what a backward pass holds at once (a block of rows).
const BLOCK_ROWS: usize = 1 << 16;

/// Where every `BLOCK_ROWS`-th row of a trace starts, and how its rows were read, so
/// that `for_each_row_backward` can read them again last block first.
pub(crate) struct Marks {
    /// The byte offset in the file of the row at each step k * BLOCK_ROWS.
    starts: Vec<u64>,
    /// The column of each state component.
    columns: Vec<usize>,
    steps: usize,
}

/// Reads a CSV trace with at least the columns `state`, one row at a time, handing
/// each to `row` with its step (from 0) in the spec's component order: the trace is
/// never held whole. RFC 4180 through the csv crate (quoted fields, CRLF), a UTF-8
/// byte-order mark ignored as in spec files, blank lines skipped. Returns the steps,
/// and where blocks of rows start for a second pass.
/// With `copy`, every byte read is written there too (a pipe, spooled for the second
/// pass; the marks are offsets into both).
pub(crate) fn for_each_row(
    path: &Path,
    state: &[String],
    copy: Option<std::fs::File>,
    mut row: impl FnMut(usize, &[f64]) -> Result<(), Reported>,
) -> Result<(usize, Marks), Reported> {
    let cannot = |e: std::io::Error| {
        eprintln!("error: cannot read {}: {e}", path.display());
        Reported
    };
    let mut file = BufReader::new(Tee { inner: std::fs::File::open(path).map_err(cannot)?, copy });
    let mut skipped = 0u64;
    if file.fill_buf().map_err(cannot)?.starts_with("\u{feff}".as_bytes()) {
        file.consume(3);
        skipped = 3;
    }
    let passed = std::rc::Rc::new(std::cell::Cell::new(None));
    let bounded = Bounded { inner: file, read: 0, limit: MAX_TRACE_BYTES, line: 0, passed: passed.clone() };
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(bounded);
    let mut records = reader.records().filter(|r| !blank(r));
    let line_of = |r: &csv::StringRecord| r.position().map_or(1, |p| p.line() as usize);
    let bad = |e: csv::Error| {
        let line = e.position().map_or(1, |p| p.line() as usize);
        match passed.get() {
            Some(Passed::File) => {
                eprintln!(
                    "error[E0003]: {}: the file is longer than {MAX_TRACE_BYTES} bytes, the most specc reads from a trace",
                    path.display()
                );
                Reported
            }
            Some(Passed::Line) => {
                fail(path, line, 1, format!("a line longer than {MAX_LINE_BYTES} bytes: not a trace row"))
            }
            None => fail(path, line, 1, format!("not CSV: {e}")),
        }
    };
    let header = match records.next() {
        None => {
            return Err(fail(
                path,
                1,
                1,
                "the trace is empty: expected a header row naming the state components".into(),
            ))
        }
        Some(r) => r.map_err(bad)?,
    };
    let header_line = line_of(&header);
    let names: Vec<String> = header.iter().map(str::to_string).collect();
    let mut columns = Vec::with_capacity(state.len());
    for s in state {
        let at: Vec<usize> = names.iter().enumerate().filter(|(_, n)| *n == s).map(|(c, _)| c).collect();
        if let [first, again, ..] = at[..] {
            return Err(fail(
                path,
                header_line,
                1,
                format!(
                    "the header names `{s}` twice (columns {} and {}); which one is the state?",
                    first + 1,
                    again + 1
                ),
            ));
        }
        match at.first() {
            Some(&c) => columns.push(c),
            None => {
                return Err(fail(
                    path,
                    header_line,
                    1,
                    format!(
                        "the header has no column `{s}`; the spec's state is {} and the header names {}",
                        state.join(", "),
                        names.join(", ")
                    ),
                ))
            }
        }
    }
    let mut values = vec![0.0; columns.len()];
    let mut steps = 0;
    let mut starts = Vec::new();
    for record in records {
        let record = record.map_err(bad)?;
        let line = line_of(&record);
        if steps % BLOCK_ROWS == 0 {
            starts.push(skipped + record.position().map_or(0, csv::Position::byte));
        }
        if record.len() != names.len() {
            return Err(fail(
                path,
                line,
                1,
                format!("this row has {} cells, the header {}", record.len(), names.len()),
            ));
        }
        for (slot, &c) in values.iter_mut().zip(&columns) {
            let cell = &record[c];
            // The column as written when nothing is quoted: the cells before, and commas.
            // Counted only for an error: eagerly it cost every cell before the state's
            // on every row (a wide trace with the state last took 26 s for 10 MB).
            let col = || (0..c).map(|k| record[k].len() + 1).sum::<usize>() + 1;
            let v: f64 = cell.parse().map_err(|_| {
                let what = if cell.is_empty() {
                    format!("the cell in column `{}` is empty: every step needs a number", names[c])
                } else {
                    format!("`{}` in column `{}` is not a number", shown(cell), names[c])
                };
                fail(path, line, col(), what)
            })?;
            if !v.is_finite() {
                return Err(fail(
                    path,
                    line,
                    col(),
                    format!("`{}` in column `{}` is not a finite number", shown(cell), names[c]),
                ));
            }
            *slot = v;
        }
        row(steps, &values)?;
        steps += 1;
    }
    if steps == 0 {
        return Err(fail(
            path,
            header_line + 1,
            1,
            "the trace has a header but no rows; a trace has at least one step".into(),
        ));
    }
    Ok((steps, Marks { starts, columns, steps }))
}

/// A blank line (nothing but spaces), which a trace may have anywhere: skipped. A row
/// of empty cells (`,`) is not blank: it is a step without numbers, an error, where
/// skipping it shifted every later step by one.
fn blank(r: &Result<csv::StringRecord, csv::Error>) -> bool {
    matches!(r, Ok(rec) if rec.len() <= 1 && rec.iter().all(str::is_empty))
}

/// Reads the rows of a trace that `for_each_row` read (and checked) again, last first,
/// one block of `BLOCK_ROWS` at a time: what a backward pass needs, in memory bounded
/// whatever the trace's length. The trace must be a regular file (a pipe cannot be
/// read twice). A row that no longer reads means the file changed between the passes.
pub(crate) fn for_each_row_backward(
    path: &Path,
    marks: &Marks,
    mut row: impl FnMut(&[f64]) -> Result<(), Reported>,
) -> Result<(), Reported> {
    let changed = || {
        eprintln!("error: {} changed while it was read; monitor it again", path.display());
        Reported
    };
    let dim = marks.columns.len();
    let mut block: Vec<f64> = Vec::with_capacity(BLOCK_ROWS.min(marks.steps) * dim);
    for (k, &start) in marks.starts.iter().enumerate().rev() {
        let mut file = std::fs::File::open(path).map_err(|_| changed())?;
        file.seek(SeekFrom::Start(start)).map_err(|_| changed())?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(BufReader::new(file));
        let rows = BLOCK_ROWS.min(marks.steps - k * BLOCK_ROWS);
        block.clear();
        let records = reader.records().filter(|r| !blank(r));
        for record in records.take(rows) {
            let record = record.map_err(|_| changed())?;
            for &c in &marks.columns {
                let v = record.get(c).and_then(|cell| cell.parse::<f64>().ok()).filter(|v| v.is_finite());
                block.push(v.ok_or_else(changed)?);
            }
        }
        if block.len() != rows * dim {
            return Err(changed());
        }
        for t in (0..rows).rev() {
            row(&block[t * dim..(t + 1) * dim])?;
        }
    }
    Ok(())
}

/// A cell as a message quotes it: control characters escaped, at most 40 characters.
fn shown(cell: &str) -> String {
    let mut text: String = cell.chars().take(40).map(|c| if c.is_control() { '?' } else { c }).collect();
    if cell.chars().nth(40).is_some() {
        text.push_str("...");
    }
    text
}

/// The whole trace in memory (`for_each_row`).
#[cfg(test)]
fn read_trace(path: &Path, state: &[String]) -> Result<Trace, Reported> {
    let mut values = Vec::new();
    let (steps, _) = for_each_row(path, state, None, |_, row| {
        values.extend_from_slice(row);
        Ok(())
    })?;
    Ok(Trace { values, steps })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(name: &str, body: &str) -> Result<Trace, Reported> {
        let p = std::env::temp_dir().join(format!("specc-trace-{}-{name}", std::process::id()));
        std::fs::write(&p, body).expect("the temporary trace is written");
        read_trace(&p, &["x".to_string(), "y".to_string()])
    }

    #[test]
    fn a_bom_quotes_and_crlf_read_as_csv_means_them() {
        let t = read("bom.csv", "\u{feff}x,y\r\n1,2\r\n").expect("a BOM before the header is no part of `x`");
        assert_eq!(t.values, [1.0, 2.0]);
        let t = read("quoted.csv", "note,x,y\n\"a, b\",3,4\n\n").expect("a quoted comma is inside its cell");
        assert_eq!((t.steps, t.values), (1, vec![3.0, 4.0]));
        assert!(read("ragged.csv", "x,y\n1\n").is_err());
    }

    #[test]
    fn a_line_too_long_to_be_a_row_is_refused_before_it_is_held() {
        let long = format!("x,y\n1,{}\n", "2".repeat(MAX_LINE_BYTES + 1));
        assert!(read("long.csv", &long).is_err());
        let fine = format!("note,x,y\n{},1,2\n", "a".repeat(1000));
        assert_eq!(read("fine.csv", &fine).expect("a long but sane row").steps, 1);
    }
}
