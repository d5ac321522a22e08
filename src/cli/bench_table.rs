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

/// A row of a block: its label and how an entry shows in it.
type Measure<'a> = (&'a str, &'a dyn Fn(&Entry) -> String);

/// The widest a line of the text gets.
const WIDTH: usize = 100;
/// A method's column.
const CELL: usize = 11;

/// A method's name as its column heads it: the long ones shortened (the legend under
/// the table spells them out).
fn short(method: &str) -> &str {
    match method {
        "soft-max-plus" => "soft-max+",
        "stl-gradient" => "stl-grad",
        "stl-gradient-lse" => "stl-lse",
        other => other,
    }
}

/// The text of one row: a label, then a value per method. A value too wide for its
/// column becomes a reference to a note.
fn row(label: &str, methods: &[&str], value: &dyn Fn(&str) -> String, notes: &mut Vec<String>) -> String {
    let mut line = format!("  {label:<14}");
    for m in methods {
        let mut v = value(m);
        if v.chars().count() >= CELL {
            notes.push(v);
            v = format!("[{}]", notes.len());
        }
        line.push_str(&format!("{v:>CELL$}"));
    }
    line.push('\n');
    line
}

/// `text` broken at spaces into lines of at most `WIDTH`, each after `indent`.
fn wrapped(text: &str, indent: &str) -> String {
    let mut out = String::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && indent.len() + line.len() + 1 + word.len() > WIDTH {
            out.push_str(&format!("{indent}{line}\n"));
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        out.push_str(&format!("{indent}{line}\n"));
    }
    out
}

pub(crate) fn render(tables: &[Table], machine: &str, wall_s: f64, quick: bool) -> String {
    let mut out = String::new();
    // Notes are numbered across tables, and a note both tables share is printed once.
    let mut notes: Vec<String> = Vec::new();
    for table in tables {
        out.push_str(&wrapped(&format!("Table I {}", table.title), ""));
        let mut heads = format!("  {:<14}", "");
        for m in &table.methods {
            heads.push_str(&format!("{:>CELL$}", short(m)));
        }
        out.push_str(&heads);
        out.push('\n');
        let mut blocks: Vec<(&str, bool)> = Vec::new();
        for e in &table.entries {
            if !blocks.contains(&(e.scene, e.closed)) {
                blocks.push((e.scene, e.closed));
            }
        }
        for (scene, closed) in blocks {
            let find = |m: &str| table.entries.iter().find(|e| e.scene == scene && e.closed == closed && e.method == m);
            let missing = |e: &Entry| {
                if e.note.as_deref().is_some_and(|n| n.starts_with("failed")) { "failed" } else { "n/a" }.to_string()
            };
            let head = format!("{scene} {}", if closed { "closed loop" } else { "open loop" });
            let hkg = table
                .settings
                .iter()
                .find(|s| s.0 == scene && s.1 == closed)
                .map_or(String::new(), |&(_, _, h, k, gamma)| format!(" (H {h}, k {k}, gamma {gamma})"));
            out.push_str(&format!(" {head}{hkg}\n"));
            let mut cell_notes = Vec::new();
            if closed {
                let rows: [Measure<'_>; 3] = [
                    ("rho", &|e| e.robustness.map_or_else(|| missing(e), number)),
                    ("satisfied", &|e| e.satisfied.map_or_else(|| missing(e), |s| if s { "yes" } else { "no" }.into())),
                    ("ms per step", &|e| e.ms_each.map_or_else(|| missing(e), number)),
                ];
                for (label, value) in rows {
                    out.push_str(&row(label, &table.methods, &|m| find(m).map_or("-".into(), value), &mut cell_notes));
                }
            } else {
                let rows: [Measure<'_>; 3] = [
                    ("t*", &|e| match e {
                        e if e.once => {
                            e.satisfied.map_or_else(|| missing(e), |s| if s { "1 solve" } else { "not met" }.into())
                        }
                        e => e.t_star.map_or_else(|| missing(e), |t| t.map_or("never".into(), |t| t.to_string())),
                    }),
                    ("ms per iter.", &|e| e.ms_each.map_or_else(|| missing(e), number)),
                    ("rho of plan", &|e| e.robustness.map_or_else(|| missing(e), number)),
                ];
                for (label, value) in rows {
                    out.push_str(&row(label, &table.methods, &|m| find(m).map_or("-".into(), value), &mut cell_notes));
                }
            }
            let mut own: Vec<String> = cell_notes.into_iter().map(|n| format!("[{head}] {n}")).collect();
            for e in table.entries.iter().filter(|e| e.scene == scene && e.closed == closed) {
                if let Some(n) = &e.note {
                    own.push(format!("[{head}, {}] {n}", e.method));
                }
            }
            let mut refs = Vec::new();
            for n in own {
                let k = notes.iter().position(|m| *m == n).unwrap_or_else(|| {
                    notes.push(n);
                    notes.len() - 1
                });
                refs.push(format!("[{}]", k + 1));
            }
            if !refs.is_empty() {
                out.push_str(&format!("  notes {}\n", refs.join(" ")));
            }
        }
        out.push('\n');
    }
    let mut legend: Vec<String> = Vec::new();
    for m in tables.iter().flat_map(|t| &t.methods).filter(|m| short(m) != **m) {
        let entry = format!("{} = {m}", short(m));
        if !legend.contains(&entry) {
            legend.push(entry);
        }
    }
    if !legend.is_empty() {
        out.push_str(&wrapped(&format!("Columns: {}.", legend.join(", ")), ""));
    }
    if !notes.is_empty() {
        out.push_str("Notes:\n");
        for (k, n) in notes.iter().enumerate() {
            let text = wrapped(n, "      ");
            out.push_str(&format!("  [{}]{}", k + 1, &text[format!("  [{}]", k + 1).len().min(text.len())..]));
        }
    }
    out.push_str(&wrapped(
        &format!(
            "Measured in one run on {machine}, {wall_s:.1} s in all{}. t* is the first iteration whose rollout the automaton accepts; rho is the STL robustness of the trajectory (the true predicates, disks included).",
            if quick { " (--quick: shortened closed loops and solver budgets)" } else { "" }
        ),
        "",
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
        assert!(text.lines().all(|l| l.chars().count() <= WIDTH), "{text}");
        let block = |head: &str| text.split(head).nth(1).unwrap_or_else(|| panic!("no `{head}` in\n{text}"));
        let line = |block: &str, start: &str| -> Vec<String> {
            let l = block
                .lines()
                .find(|l| l.trim_start().starts_with(start))
                .unwrap_or_else(|| panic!("no `{start}` in\n{text}"));
            l.split_whitespace().map(str::to_string).collect()
        };
        assert_eq!(
            line(block(" phi1 open loop (H 50, k 1400, gamma 0.05)"), "t*")[1..],
            ["45", "never", "n/a"],
            "{text}"
        );
        assert_eq!(
            line(block(" acc closed loop (H 250, k 30, gamma 0.05)"), "rho")[1..],
            ["0.125", "cut", "short", "n/a"],
            "{text}"
        );
        assert!(
            text.contains("[phi1 open loop, c] the unicycle model is nonlinear") && text.contains("--quick"),
            "{text}"
        );
        assert_eq!(
            text.matches("the unicycle model is nonlinear").count(),
            2,
            "one note per block, each printed once: {text}"
        );
    }
}
