//! The text form of `specc bench`: Table I in the paper's layout (a block of rows per
//! scene and loop, a column per method), with timing rows added and notes below.

/// One cell, as the renderer sees it; `None` fields mean the method did not run.
pub(crate) struct Entry {
    pub scene: &'static str,
    pub closed: bool,
    pub method: &'static str,
    pub t_star: Option<Option<usize>>,
    pub satisfied: Option<bool>,
    pub robustness: Option<f64>,
    pub ms_each: Option<f64>,
    /// A one-shot solve (the MILP open loop): no iterations, so no t*.
    pub once: bool,
    pub note: Option<String>,
}

/// One block of a table's settings: scene, closed loop, H, k, gamma.
pub(crate) type Block = (&'static str, bool, usize, usize, f64);

pub(crate) struct Table {
    pub title: String,
    pub methods: Vec<&'static str>,
    pub entries: Vec<Entry>,
    /// The settings columns of each block, this table's own.
    pub settings: Vec<Block>,
}

fn number(v: f64) -> String {
    if v.is_nan() {
        "cut short".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

/// The text of one row: a label, then a value per method.
fn row(label: &str, methods: &[&str], value: &dyn Fn(&str) -> String) -> String {
    let mut line = format!("  {label:<26}");
    for m in methods {
        line.push_str(&format!(" {:>17}", value(m)));
    }
    line.push('\n');
    line
}

/// A row with the H, k, gamma columns appended.
fn with_settings(mut line: String, settings: String) -> String {
    line.pop();
    line.push_str("   ");
    line.push_str(&settings);
    line.push('\n');
    line
}

pub(crate) fn render(tables: &[Table], machine: &str, wall_s: f64, quick: bool) -> String {
    let mut out = String::new();
    for table in tables {
        out.push_str(&format!("Table I {}\n", table.title));
        out.push_str(&with_settings(row("", &table.methods, &|m| m.to_string()), "H      k  gamma".into()));
        let mut blocks: Vec<(&str, bool)> = Vec::new();
        for e in &table.entries {
            if !blocks.contains(&(e.scene, e.closed)) {
                blocks.push((e.scene, e.closed));
            }
        }
        let mut notes = Vec::new();
        for (scene, closed) in blocks {
            let find = |m: &str| table.entries.iter().find(|e| e.scene == scene && e.closed == closed && e.method == m);
            let missing = |e: &Entry| if e.note.as_deref().is_some_and(|n| n.starts_with("failed")) { "failed" } else { "n/a" }.to_string();
            let head = format!("{scene} {}", if closed { "closed loop" } else { "open loop" });
            let hkg = table
                .settings
                .iter()
                .find(|s| s.0 == scene && s.1 == closed)
                .map_or(String::new(), |&(_, _, h, k, gamma)| format!("{h:<5} {k:>5}  {gamma}"));
            if closed {
                out.push_str(&with_settings(
                    row(&format!("{head}: rho"), &table.methods, &|m| match find(m) {
                        Some(e) => e.robustness.map_or_else(|| missing(e), number),
                        None => "-".into(),
                    }),
                    hkg,
                ));
                out.push_str(&row("  satisfied", &table.methods, &|m| match find(m) {
                    Some(e) => e.satisfied.map_or_else(|| missing(e), |s| if s { "yes" } else { "no" }.into()),
                    None => "-".into(),
                }));
                out.push_str(&row("  ms per control step", &table.methods, &|m| match find(m) {
                    Some(e) => e.ms_each.map_or_else(|| missing(e), number),
                    None => "-".into(),
                }));
            } else {
                out.push_str(&with_settings(
                    row(&format!("{head}: t*"), &table.methods, &|m| match find(m) {
                        Some(e) if e.once => e.satisfied.map_or_else(|| missing(e), |s| if s { "1 solve" } else { "not met" }.into()),
                        Some(e) => e.t_star.map_or_else(|| missing(e), |t| t.map_or("never".into(), |t| t.to_string())),
                        None => "-".into(),
                    }),
                    hkg,
                ));
                out.push_str(&row("  ms per iteration (solve)", &table.methods, &|m| match find(m) {
                    Some(e) => e.ms_each.map_or_else(|| missing(e), number),
                    None => "-".into(),
                }));
                out.push_str(&row("  rho of the plan", &table.methods, &|m| match find(m) {
                    Some(e) => e.robustness.map_or_else(|| missing(e), number),
                    None => "-".into(),
                }));
            }
            for e in table.entries.iter().filter(|e| e.scene == scene && e.closed == closed) {
                if let Some(n) = &e.note {
                    notes.push(format!("  [{head}, {}] {n}", e.method));
                }
            }
        }
        if !notes.is_empty() {
            out.push_str("Notes:\n");
            for n in notes {
                out.push_str(&n);
                out.push('\n');
            }
        }
        out.push('\n');
    }
    out.push_str(&format!(
        "Measured in one run on {machine}, {wall_s:.1} s in all{}. t* is the first iteration whose rollout the automaton accepts; rho is the STL robustness of the trajectory (the true predicates, disks included).\n",
        if quick { " (--quick: shortened closed loops and solver budgets)" } else { "" }
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(scene: &'static str, closed: bool, method: &'static str, ran: bool) -> Entry {
        Entry {
            scene,
            closed,
            method,
            t_star: ran.then_some(if method == "b" { None } else { Some(45) }),
            satisfied: ran.then_some(true),
            robustness: ran.then_some(if closed && method == "b" { f64::NAN } else { 0.125 }),
            ms_each: ran.then_some(0.5),
            once: false,
            note: (!ran).then(|| "the unicycle model is nonlinear: no MILP encoding".to_string()),
        }
    }

    #[test]
    fn the_table_has_a_block_per_scene_a_column_per_method_and_the_notes() {
        let table = Table {
            title: "at test settings".into(),
            methods: vec!["a", "b", "c"],
            entries: vec![
                entry("phi1", false, "a", true),
                entry("phi1", false, "b", true),
                entry("phi1", false, "c", false),
                entry("acc", true, "a", true),
                entry("acc", true, "b", true),
                entry("acc", true, "c", false),
            ],
            settings: vec![("phi1", false, 50, 1400, 0.05), ("acc", true, 250, 30, 0.05)],
        };
        let text = render(&[table], "test machine", 1.0, true);
        let line =
            |start: &str| text.lines().find(|l| l.trim_start().starts_with(start)).unwrap_or_else(|| panic!("no `{start}` in\n{text}"));
        let t_star: Vec<&str> = line("phi1 open loop: t*").split_whitespace().collect();
        assert_eq!(&t_star[4..], ["45", "never", "n/a", "50", "1400", "0.05"], "{text}");
        let rho: Vec<&str> = line("acc closed loop: rho").split_whitespace().collect();
        assert_eq!(&rho[4..], ["0.125", "cut", "short", "n/a", "250", "30", "0.05"], "{text}");
        assert!(text.contains("[phi1 open loop, c] the unicycle model is nonlinear") && text.contains("--quick"), "{text}");
    }
}
