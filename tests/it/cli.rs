//! The binary, driven as cli.md says outside tests drive it: exit status, where
//! diagnostics point, and the JSON that other tools read.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn specc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_specc")).args(args).output().expect("the specc binary runs")
}

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples").join(name).display().to_string()
}

fn temp(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("specc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

fn stdout_json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("stdout is one JSON object ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

#[test]
fn check_accepts_the_examples_and_exits_zero() {
    for f in ["phi1.spec", "phi2.spec", "acc.spec"] {
        let o = specc(&["check", &example(f)]);
        assert_eq!(o.status.code(), Some(0), "{f}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn bad_input_exits_one_with_file_line_column() {
    let p = temp("bad.spec", "state x\nspec s = F[5,2] x > 0\n");
    let o = specc(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}:2:11", p.display())), "{err}");
    assert!(err.contains("E0304"), "{err}");
}

#[test]
fn a_compile_limit_is_bad_input_at_the_spec_it_stops() {
    // Both the planner's and the monitor's path compile too; all three must point at
    // the spec, as every other diagnostic does.
    let p = temp("limit.spec", "state x\nspec a = x > 0\nspec b = G (F[0,300] x > 1 & F[0,200] x < 0)\n");
    let o = specc(&["compile", p.to_str().unwrap(), "--max-states", "50"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}:3:1", p.display())), "{err}");
    assert!(err.contains("E0701") && err.contains("limit of 50 states"), "{err}");
}

#[test]
fn malformed_command_lines_exit_two() {
    assert_eq!(specc(&["check", "--no-such-flag", &example("phi1.spec")]).status.code(), Some(2));
    let t = temp("t.csv", "x,y\n0,0\n");
    let o = specc(&[
        "monitor",
        &example("phi1.spec"),
        "--spec",
        "phi1",
        "--trace",
        t.to_str().unwrap(),
        "--semiring",
        "max-times",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(specc(&["compile", &example("phi1.spec"), "--emit", "svg"]).status.code(), Some(2));
}

#[test]
fn unknown_spec_and_param_names_are_bad_input() {
    let o = specc(&["compile", &example("phi1.spec"), "--spec", "phi3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no spec `phi3`"));
    let o = specc(&["compile", &example("phi1.spec"), "--param", "radius=0.3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no param `radius`"));
}

#[test]
fn compile_json_has_the_documented_fields_and_loads_back() {
    let o = specc(&["compile", &example("phi2.spec"), "--emit", "json"]);
    assert_eq!(o.status.code(), Some(0));
    let doc = stdout_json(&o);
    assert_eq!(doc["format"], "specc-compiled/1");
    let spec = &doc["specs"][0];
    assert_eq!(spec["name"], "phi2");
    assert_eq!(spec["predicates"].as_array().unwrap().len(), 13);
    let a = &spec["automaton"];
    assert_eq!(a["states"].as_array().unwrap().len(), 4);
    assert_eq!(a["initial"], 0);
    assert_eq!(a["accepting"], serde_json::json!([3]));
    for t in a["transitions"].as_array().unwrap() {
        assert!(t["from"].is_u64() && t["to"].is_u64() && t["guard"].is_array());
    }
    let loaded = specc::automaton::export::from_json(&String::from_utf8_lossy(&o.stdout)).unwrap();
    assert_eq!(loaded[0].automaton.num_states(), 4);
    assert_eq!(loaded[0].automaton.num_transitions(), a["transitions"].as_array().unwrap().len());
}

#[test]
fn param_overrides_change_the_predicates() {
    let o = specc(&["compile", &example("phi2.spec"), "--param", "r=0.25", "--emit", "json"]);
    let doc = stdout_json(&o);
    let blue = doc["specs"][0]["predicates"][12]["mu"].as_str().unwrap().to_string();
    assert!(blue.starts_with("0.25 - norm"), "{blue}");
}

#[test]
fn emitters_write_dot_hoa_and_text() {
    let dot = String::from_utf8(specc(&["compile", &example("phi2.spec"), "--emit", "dot"]).stdout).unwrap();
    assert!(dot.starts_with("digraph") && dot.contains("doublecircle"));
    let hoa = String::from_utf8(specc(&["compile", &example("phi2.spec"), "--emit", "hoa"]).stdout).unwrap();
    assert!(hoa.starts_with("HOA: v1") && hoa.contains("Acceptance: 1 Inf(0)") && hoa.contains("finite words"));
    assert!(hoa.contains("States: 4") && hoa.contains("AP: 13"));
    // Each proposition named once, by what it means: `x in [0.0, 0.9]` is two of them.
    let aps = hoa.lines().find_map(|l| l.strip_prefix("AP: 13 ")).expect("an AP header");
    let names: Vec<&str> = aps.split("\" \"").map(|n| n.trim_matches('"')).collect();
    assert_eq!(names.len(), 13, "{aps}");
    assert_eq!(names.iter().collect::<std::collections::HashSet<_>>().len(), 13, "{aps}");
    assert!(names.contains(&"x - 0 >= 0") && names.contains(&"0.9 - x >= 0"), "{aps}");
    let out = std::env::temp_dir().join(format!("specc-cli-{}-out.json", std::process::id()));
    let o = specc(&["compile", &example("phi1.spec"), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let spec = &written["specs"][0];
    assert_eq!(spec["alphabet"], "realisable");
    assert_eq!(spec["exclusions"].as_array().unwrap().len(), 18, "{}", spec["exclusions"]);
    assert_eq!(
        spec["automaton"]["states"].as_array().unwrap().len(),
        48,
        "phi1 has 48 states over the realisable alphabet"
    );
    let o = specc(&["compile", &example("phi1.spec"), "--alphabet", "independent", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let spec = &written["specs"][0];
    assert_eq!(
        (spec["alphabet"].as_str(), spec["exclusions"].as_array().map(Vec::len)),
        (Some("independent"), Some(0))
    );
    assert_eq!(
        spec["automaton"]["states"].as_array().unwrap().len(),
        98,
        "phi1 has 98 states over independent propositions"
    );
    let bad = specc(&["compile", &example("phi1.spec"), "--alphabet", "geometric"]);
    assert_eq!(bad.status.code(), Some(2), "an unknown alphabet is a malformed command line");
    assert!(String::from_utf8_lossy(&bad.stderr)
        .contains("unknown alphabet `geometric` (expected `realisable` or `independent`)"));
    assert!(dot.contains("realisable alphabet") && hoa.contains("realisable alphabet"));
}

#[test]
fn monitor_reports_verdict_robustness_weight_and_steps() {
    // Straight into GOAL... but never RED or GREEN: rejected, robustness negative.
    let t = temp("phi1.csv", "y,x\n-1,-1\n0.0,0.5\n1.0,1.0\n");
    let o = specc(&["monitor", &example("phi1.spec"), "--spec", "phi1", "--trace", t.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let j = stdout_json(&o);
    assert_eq!(j["accepted"], false);
    assert_eq!(j["steps"], 3);
    assert!(j["robustness"].is_null(), "G![0,5] cannot fit in 3 steps: -inf prints as null");
    assert!(j["weight"].is_null());
    // A trace that satisfies G !blue & F goal-like spec.
    let spec = temp(
        "simple.spec",
        "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue\n",
    );
    let o = specc(&["monitor", spec.to_str().unwrap(), "--trace", t.to_str().unwrap(), "--json"]);
    let j = stdout_json(&o);
    assert_eq!(j["accepted"], true);
    assert_eq!(j["weight"], 0.0);
    // min(rho(F goal) = 0.2 at (1, 1), rho(G !blue) = |(0.5, 0)| - 0.4 = 0.1)
    assert!((j["robustness"].as_f64().unwrap() - 0.1).abs() < 1e-12, "{j}");
}

/// A trace file is read twice, the second time backward in blocks of rows for the
/// robustness; a pipe, which cannot be, keeps the predicates' values instead. Both give
/// the same report, over several blocks, a byte-order mark, CRLF, quoted cells and
/// blank lines.
#[test]
fn monitor_streams_a_file_backward_as_it_reads_a_pipe() {
    let mut trace = String::from("\u{feff}note,x,y\r\n");
    for t in 0..150_000u32 {
        if t % 777 == 0 {
            trace.push_str("\r\n");
        }
        let (x, y) = ((f64::from(t) * 0.01).sin() + (f64::from(t % 13) - 6.0) * 0.05, (f64::from(t) * 0.013).cos());
        trace.push_str(&format!("{},{x:.4},{y:.4}\r\n", if t % 5 == 0 { "\"a, b\"" } else { "n" }));
    }
    let file = temp("long.csv", &trace);
    for (k, formula) in
        ["G (x > 0.5 -> F[0,30] y < -0.2)", "x > -1.5 U[3,inf] y > 0.999", "F (x > 1.2 & X[2] x < -1.2)"]
            .into_iter()
            .enumerate()
    {
        let spec = temp(&format!("long{k}.spec"), &format!("state x, y\nspec s = {formula}\n"));
        let args = ["monitor", spec.to_str().unwrap(), "--trace"];
        let from_file = specc(&[&args[..], &[file.to_str().unwrap(), "--json"]].concat());
        let mut child = Command::new(env!("CARGO_BIN_EXE_specc"))
            .args([&args[..], &["/dev/stdin", "--json"]].concat())
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("the specc binary runs");
        let mut stdin = child.stdin.take().expect("stdin is piped");
        let text = trace.clone();
        let writer = std::thread::spawn(move || std::io::Write::write_all(&mut stdin, text.as_bytes()));
        let from_pipe = child.wait_with_output().expect("specc ends");
        writer.join().expect("the writer ends").expect("specc reads the whole pipe");
        let (a, b) = (stdout_json(&from_file), stdout_json(&from_pipe));
        assert_eq!(a["steps"], 150_000);
        assert_eq!(a, b, "{formula}");
    }
}

/// A spec no trace satisfies compiles, with a warning at its place and exit status 0;
/// the examples raise none.
#[test]
fn warnings_say_where_and_leave_the_exit_status() {
    let p = temp(
        "empty.spec",
        "state x\npred nowhere = x in [0, 1] & x in [2, 3]\nspec s = F nowhere\nspec t = G !nowhere\n",
    );
    let o = specc(&["compile", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warning[W0801]: no trace satisfies spec `s`") && err.contains("empty.spec:3:1"), "{err}");
    assert!(err.contains("warning[W0802]: every trace satisfies spec `t`"), "{err}");
    assert_eq!(err.matches("W0803").count(), 1, "one warning for the pred, though two specs use it: {err}");
    for f in ["phi1.spec", "phi2.spec", "acc.spec"] {
        let o = specc(&["compile", &example(f), "--emit", "hoa"]);
        assert!(o.stderr.is_empty(), "{f}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// `--explain` reads the run in the spec's words: where each sample is and the guard
/// that moved the automaton, never a bare `p_i`.
#[test]
fn explain_reads_the_run_by_name() {
    let phi1 = "x,y\n-1,-1\n0.5,-0.7\n0.5,-0.7\n0.5,-0.7\n0.5,-0.7\n0.5,-0.7\n0.5,-0.7\n0.5,1.0\n0.5,1.0\n0.5,1.0\n0.5,1.0\n0.5,1.0\n0.5,1.0\n1.0,1.0\n";
    let phi2 = "x,y,theta,v,omega\n-1,-1,0,0,0\n0.5,-0.7,0,0,0\n0.5,1.0,0,0,0\n0.1,1.0,0,0,0\n-0.8,0.1,0,0,0\n";
    let acc = "p_ego,v_ego,d_lead,v_rel\n0,20,60,0\n20,20,40,0\n40,15,40,0\n60,15,3,0\n";
    for (name, trace) in [("phi1", phi1), ("phi2", phi2), ("acc", acc)] {
        let t = temp(&format!("explain-{name}.csv"), trace);
        let o = specc(&["monitor", &example(&format!("{name}.spec")), "--trace", t.to_str().unwrap(), "--explain"]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(!mentions_an_index(&text), "{name}: {text}");
        insta::assert_snapshot!(format!("explain_{name}"), text);
    }
}

/// The README's "What it does" commands run as written, in order, from a scratch folder
/// that sees the repository's examples (so `out/` and `phi1.json` land there). The one
/// exception is `specc bench`, whose full Table I takes minutes: it runs with `--quick`.
#[test]
fn the_readme_commands_run_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let block = readme
        .split("## What it does")
        .nth(1)
        .and_then(|r| r.split("```sh\n").nth(1))
        .and_then(|r| r.split("```").next());
    let commands: Vec<&str> = block
        .expect("README has a sh block under What it does")
        .lines()
        .map(|l| l.split(" # ").next().unwrap().trim())
        .collect();
    assert!(commands.len() >= 10 && commands.iter().all(|c| c.starts_with("specc ")), "{commands:?}");
    let dir = std::env::temp_dir().join(format!("specc-readme-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let examples = dir.join("examples");
    if !examples.exists() {
        std::os::unix::fs::symlink(root.join("examples"), &examples).unwrap();
    }
    let bin = Path::new(env!("CARGO_BIN_EXE_specc")).parent().unwrap().display().to_string();
    let has_dot = Command::new("dot").arg("-V").output().is_ok();
    for command in commands {
        if command.contains("| dot") && !has_dot {
            eprintln!("skipped (Graphviz is not installed; CI installs it): {command}");
            continue;
        }
        let command = if command == "specc bench" { "specc bench --quick" } else { command };
        let path = format!("{bin}:{}", std::env::var("PATH").unwrap_or_default());
        let o = Command::new("sh").args(["-c", command]).current_dir(&dir).env("PATH", path).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{command}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// Every sample output in the docs (a fenced block whose first line is `$ specc ...`)
/// is what the command prints today, times aside (a number before `ms`, after `(max`,
/// or before `x real time` is the machine's, not the program's).
#[test]
fn the_docs_sample_outputs_are_what_the_commands_print() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("specc-docs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    if !dir.join("examples").exists() {
        std::os::unix::fs::symlink(root.join("examples"), dir.join("examples")).unwrap();
    }
    let mut checked = 0;
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs")).unwrap().map(|e| e.unwrap().path()).collect();
    docs.push(root.join("README.md"));
    for doc in docs.iter().filter(|p| p.extension().is_some_and(|e| e == "md")) {
        let text = std::fs::read_to_string(doc).unwrap();
        for block in text.split("```").skip(1).step_by(2) {
            let mut lines = block.lines().skip_while(|l| !l.starts_with('$'));
            let Some(command) = lines.next().and_then(|l| l.strip_prefix("$ specc ")) else { continue };
            let args: Vec<&str> = command.split_whitespace().collect();
            let o = Command::new(env!("CARGO_BIN_EXE_specc")).args(&args).current_dir(&dir).output().unwrap();
            let printed = String::from_utf8_lossy(&o.stdout);
            let want: Vec<String> = lines.map(untimed).collect();
            let got: Vec<String> = printed.lines().map(untimed).collect();
            assert_eq!(got, want, "{}: `specc {command}` prints otherwise; update the doc", doc.display());
            checked += 1;
        }
    }
    assert!(checked >= 2, "the docs show at least the open and the closed loop");
}

/// A line with its timings replaced by `#`.
fn untimed(line: &str) -> String {
    let words: Vec<&str> = line.split(' ').collect();
    let timed = |i: usize| {
        let next = words.get(i + 1).copied().unwrap_or("");
        next.starts_with("ms") || (i > 0 && words[i - 1] == "(max") || (words[i].ends_with('x') && next == "real")
    };
    words
        .iter()
        .enumerate()
        .map(|(i, w)| if timed(i) { "#".to_string() } else { w.to_string() })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Whether `text` names a predicate by its index (`p3`, `!p10`) rather than its words.
fn mentions_an_index(text: &str) -> bool {
    let b = text.as_bytes();
    (0..b.len().saturating_sub(1)).any(|i| {
        b[i] == b'p' && b[i + 1].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_')
    })
}

#[test]
fn bad_traces_are_bad_input_with_line_numbers() {
    let cases = [
        ("missing.csv", "x\n1\n", ":1:1:", "no column `y`"),
        ("nan.csv", "x,y\n0,0\n1,NaN\n", ":3:3:", "not a finite number"),
        ("word.csv", "x,y\n0,zero\n", ":2:3:", "not a number"),
        ("ragged.csv", "x,y\n0,0\n1\n", ":3:1:", "1 cells"),
        ("empty.csv", "", ":1:1:", "empty"),
        ("header.csv", "x,y\n", ":2:1:", "no rows"),
    ];
    for (name, body, at, says) in cases {
        let t = temp(name, body);
        let o = specc(&["monitor", &example("phi1.spec"), "--trace", t.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(at) && err.contains(says), "{name}: {err}");
    }
}

#[test]
fn binary_garbage_is_bad_input_not_a_panic() {
    let p = std::env::temp_dir().join(format!("specc-cli-{}-garbage.spec", std::process::id()));
    std::fs::write(&p, [0xff, 0xfe, 0x00, 0x41, 0x0a, 0x80]).unwrap();
    let o = specc(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not UTF-8"));
}

#[test]
fn the_embedded_example_json_is_what_compile_writes_today() {
    let o = specc(&["compile", &example("phi2.spec"), "--emit", "json"]);
    let committed = std::fs::read_to_string(example("phi2.compiled.json")).unwrap();
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        committed,
        "regenerate with: specc compile examples/phi2.spec -o examples/phi2.compiled.json"
    );
}

#[test]
fn compile_takes_json_like_every_command() {
    let o = specc(&["compile", &example("phi2.spec"), "--json"]);
    assert_eq!(stdout_json(&o)["format"], "specc-compiled/1");
}

#[test]
fn bench_quick_json_holds_every_cell_of_both_tables() {
    let o = specc(&["bench", "--quick", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = stdout_json(&o);
    let methods: Vec<&str> = j["methods"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    assert_eq!(methods, ["max-min", "max-plus", "soft-max-plus", "stl-gradient", "stl-gradient-lse", "milp"]);
    let cells = j["cells"].as_array().unwrap();
    let rows = [("phi1", "open"), ("phi1", "closed"), ("phi2", "open"), ("phi2", "closed"), ("acc", "closed")];
    for settings in ["paper", "specc"] {
        for (scene, lp) in rows {
            for m in &methods {
                let cell = cells
                    .iter()
                    .find(|c| c["settings"] == settings && c["scene"] == scene && c["loop"] == lp && c["method"] == *m)
                    .unwrap_or_else(|| panic!("no cell {settings} {scene} {lp} {m}"));
                // The MILP needs affine dynamics; the unicycle is not.
                let applies = !(scene == "phi2" && *m == "milp");
                assert_eq!(cell["applies"], applies, "{cell}");
                if applies {
                    assert_eq!(cell["ran"], true, "{cell}");
                    let time = if lp == "open" { &cell["ms_per_iteration"] } else { &cell["ms_per_step"] };
                    assert!(time.as_f64().is_some_and(|t| t > 0.0), "{cell}");
                    assert!(cell["robustness"].is_number() || cell["robustness"].is_null(), "{cell}");
                } else {
                    assert!(cell["note"].as_str().unwrap().contains("nonlinear"), "{cell}");
                }
            }
        }
    }
    // The automaton planners reach phi1 and phi2 open loop at the paper's settings.
    for scene in ["phi1", "phi2"] {
        let c = cells
            .iter()
            .find(|c| {
                c["settings"] == "paper" && c["scene"] == scene && c["loop"] == "open" && c["method"] == "max-plus"
            })
            .unwrap();
        assert!(c["t_star"].as_u64().is_some() && c["satisfied"] == true, "{c}");
    }
}

/// Issue 23's quick ones: an endless input is refused at the read limit, compile does
/// not write over its own input and writes a device in place, a file with no spec says so, an infinite `--tau` is bad
/// input rather than a NaN weight.
#[test]
fn hostile_files_and_flags_are_refused_plainly() {
    let o = specc(&["check", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("longer than 16777216 bytes"));
    let spec = temp("self.spec", "state x\nspec s = F x > 0\n");
    let before = std::fs::read_to_string(&spec).unwrap();
    let o = specc(&["compile", spec.to_str().unwrap(), "-o", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not write over its input"));
    assert_eq!(std::fs::read_to_string(&spec).unwrap(), before, "the spec is intact");
    // A device is written in place: renaming a staged file over /dev/stdout would
    // replace the link (as root, /dev/null itself) with a file.
    let o = specc(&["compile", spec.to_str().unwrap(), "--emit", "hoa", "-o", "/dev/stdout"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("HOA: v1"), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(std::fs::symlink_metadata("/dev/stdout").is_ok_and(|m| !m.is_file()), "/dev/stdout is not a file");
    let trace = temp("x.csv", "x\n1\n");
    let none = temp("none.spec", "state x\npred p = x > 0\n");
    let o = specc(&["monitor", none.to_str().unwrap(), "--trace", trace.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("has no spec to monitor"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = specc(&[
        "monitor",
        spec.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
        "--semiring",
        "soft-max-plus",
        "--tau",
        "inf",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tau a finite number"));
}

/// A trace from a pipe is spooled for the backward pass: the same verdict, weight and
/// robustness as from the file, and no copy left behind.
#[test]
fn a_piped_trace_gives_what_the_file_gives() {
    let dir = std::env::temp_dir().join(format!("specc-piped-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.csv");
    let mut rows = String::from("x,y\n");
    for t in 0..20_000 {
        let a = t as f64 * 0.001;
        rows += &format!("{},{}\n", (a * 3.0).sin() * 1.5, (a * 2.0).cos() * 1.5);
    }
    std::fs::write(&trace, rows).unwrap();
    let spec = example("phi1.spec");
    let before = spools();
    let from_file = specc(&["monitor", &spec, "--trace", trace.to_str().unwrap(), "--json"]);
    assert_eq!(from_file.status.code(), Some(0), "{}", String::from_utf8_lossy(&from_file.stderr));
    let piped = Command::new(env!("CARGO_BIN_EXE_specc"))
        .args(["monitor", &spec, "--trace", "/dev/stdin", "--json"])
        .stdin(std::fs::File::open(&trace).unwrap())
        .output()
        .unwrap();
    assert_eq!(piped.status.code(), Some(0), "{}", String::from_utf8_lossy(&piped.stderr));
    assert_eq!(piped.stdout, from_file.stdout);
    assert_eq!(spools(), before, "the spool is removed");
}

/// Spool files of piped traces in the temporary folder (`specc-trace-PID-K.csv`).
fn spools() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| {
            n.strip_prefix("specc-trace-").and_then(|r| r.strip_suffix(".csv")).is_some_and(|r| {
                r.split('-').count() == 2
                    && r.split('-').all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
            })
        })
        .collect();
    names.sort();
    names
}
