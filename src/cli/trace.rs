//! Reading trajectories from CSV: a header naming state components, one row per
//! step. Errors name the file, line and column.

use std::path::Path;

use super::{read_text_within, Reported, MAX_TRACE_BYTES};

/// A trace as rows of the spec's state vector, in the spec's component order.
pub(crate) struct Trace {
    /// n x dim, row after row.
    pub values: Vec<f64>,
    pub steps: usize,
}

fn fail(path: &Path, line: usize, column: usize, message: String) -> Reported {
    eprintln!("error[E0501]: {}:{line}:{column}: {message}", path.display());
    Reported
}

/// Reads a CSV trace with at least the columns `state`: RFC 4180 through the csv crate
/// (quoted fields, CRLF), a UTF-8 byte-order mark ignored as in spec files, blank lines
/// skipped.
pub(crate) fn read_trace(path: &Path, state: &[String]) -> Result<Trace, Reported> {
    let text = read_text_within(path, MAX_TRACE_BYTES)?;
    let body = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(body.as_bytes());
    let mut records = reader.records().filter(|r| !matches!(r, Ok(rec) if rec.iter().all(str::is_empty)));
    let line_of = |r: &csv::StringRecord| r.position().map_or(1, |p| p.line() as usize);
    let bad = |e: csv::Error| {
        let line = e.position().map_or(1, |p| p.line() as usize);
        fail(path, line, 1, format!("not CSV: {e}"))
    };
    let header = match records.next() {
        None => return Err(fail(path, 1, 1, "the trace is empty: expected a header row naming the state components".into())),
        Some(r) => r.map_err(bad)?,
    };
    let header_line = line_of(&header);
    let names: Vec<&str> = header.iter().collect();
    let mut columns = Vec::with_capacity(state.len());
    for s in state {
        match names.iter().position(|n| n == s) {
            Some(c) => columns.push(c),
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
    let mut values = Vec::new();
    let mut steps = 0;
    for record in records {
        let record = record.map_err(bad)?;
        let line = line_of(&record);
        if record.len() != names.len() {
            return Err(fail(path, line, 1, format!("this row has {} cells, the header {}", record.len(), names.len())));
        }
        for &c in &columns {
            let cell = &record[c];
            // The column as written when nothing is quoted: the cells before, and commas.
            let col = (0..c).map(|k| record[k].len() + 1).sum::<usize>() + 1;
            let v: f64 = cell.parse().map_err(|_| fail(path, line, col, format!("`{cell}` in column `{}` is not a number", names[c])))?;
            if !v.is_finite() {
                return Err(fail(path, line, col, format!("`{cell}` in column `{}` is not a finite number", names[c])));
            }
            values.push(v);
        }
        steps += 1;
    }
    if steps == 0 {
        return Err(fail(path, header_line + 1, 1, "the trace has a header but no rows; a trace has at least one step".into()));
    }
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
}
