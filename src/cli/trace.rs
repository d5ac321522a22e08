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

/// Reads a CSV trace with at least the columns `state`.
pub(crate) fn read_trace(path: &Path, state: &[String]) -> Result<Trace, Reported> {
    let text = read_text_within(path, MAX_TRACE_BYTES)?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((header_line, header)) = lines.next() else {
        return Err(fail(path, 1, 1, "the trace is empty: expected a header row naming the state components".into()));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut columns = Vec::with_capacity(state.len());
    for s in state {
        match names.iter().position(|n| n == s) {
            Some(c) => columns.push(c),
            None => {
                return Err(fail(
                    path,
                    header_line + 1,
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
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != names.len() {
            return Err(fail(path, i + 1, 1, format!("this row has {} cells, the header {}", cells.len(), names.len())));
        }
        for &c in &columns {
            let cell = cells[c].trim();
            let col = cells[..c].iter().map(|s| s.len() + 1).sum::<usize>() + 1;
            let v: f64 = cell.parse().map_err(|_| fail(path, i + 1, col, format!("`{cell}` in column `{}` is not a number", names[c])))?;
            if !v.is_finite() {
                return Err(fail(path, i + 1, col, format!("`{cell}` in column `{}` is not a finite number", names[c])));
            }
            values.push(v);
        }
        steps += 1;
    }
    if steps == 0 {
        return Err(fail(path, header_line + 2, 1, "the trace has a header but no rows; a trace has at least one step".into()));
    }
    Ok(Trace { values, steps })
}
