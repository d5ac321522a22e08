//! The hostile-input gallery (issue 23): inputs that once panicked, hung, ate the
//! memory or were accepted as garbage, each run through the binary under a memory cap
//! and a timeout, with its exit status and message kept as a snapshot. A regression to
//! a panic, a hang or a blow-up fails here rather than on a user's machine.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Address space per run: far above what any case needs once its limit answers, far
/// below what the blow-ups took before (8 to 16 GB).
const MEMORY_CAP_KIB: u64 = 6 << 20;
/// Per run; the slowest case answers in about 16 s on one core.
const TIMEOUT: Duration = Duration::from_secs(90);

/// A scratch folder per case, so that messages name files by their short relative
/// names and the snapshots do not depend on where the tests run.
fn scratch(case: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("specc-hostile-{}-{case}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary folder is writable");
    dir
}

fn write(dir: &Path, name: &str, text: impl AsRef<[u8]>) {
    std::fs::write(dir.join(name), text).expect("the scratch folder is writable");
}

/// Runs `specc args` in `dir` under the cap and the timeout; returns "exit N" and the
/// standard error, after asserting that the run ended by itself without a panic.
fn run(dir: &Path, args: &[&str]) -> String {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_CAP_KIB}; exec \"$@\""))
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_specc"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let mut stderr = child.stderr.take().expect("stderr is piped");
    // Read in a thread: a run that writes much to stderr would otherwise block on a
    // full pipe and look like a hang.
    let reader = std::thread::spawn(move || {
        let mut text = Vec::new();
        let _ = stderr.read_to_end(&mut text);
        text
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("the child can be waited for") {
            break status;
        }
        if started.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("specc {}: still running after {TIMEOUT:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = String::from_utf8_lossy(&reader.join().expect("the reader thread ends")).into_owned();
    let code = status.code().unwrap_or_else(|| panic!("specc {} was killed by a signal:\n{stderr}", args.join(" ")));
    assert!(!stderr.contains("panicked"), "specc {} panicked:\n{stderr}", args.join(" "));
    assert!(code != 101, "specc {} exited as a panic does:\n{stderr}", args.join(" "));
    format!("exit {code}\n{stderr}")
}

/// One gallery case: writes `files`, runs `args`, snapshots the outcome.
fn case(name: &str, files: &[(&str, String)], args: &[&str]) -> (PathBuf, String) {
    let dir = scratch(name);
    for (file, text) in files {
        write(&dir, file, text);
    }
    let outcome = run(&dir, args);
    insta::assert_snapshot!(name, outcome);
    (dir, outcome)
}

fn lines(count: usize, line: impl Fn(usize) -> String) -> String {
    (0..count).map(|i| line(i) + "\n").collect()
}

const SCENE: &str = "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec reach = F goal\n";

/// A scenario for `reach.spec` with `key = value` lines replaced or added per table.
fn scenario(edits: &[(&str, &str)]) -> String {
    let mut tables: Vec<(&str, Vec<String>)> = vec![
        ("spec", vec!["file = \"reach.spec\"".into()]),
        ("model", vec!["dynamics = \"single-integrator\"".into(), "dt = 0.1".into(), "x0 = [0.0, 0.0]".into()]),
        ("optimizer", vec!["iterations = 50".into()]),
        ("plan", vec!["horizon = 20".into()]),
    ];
    for (at, line) in edits {
        let (table, key) = at.split_once('.').expect("edits name table.key");
        let entry = format!("{key} = {line}");
        match tables.iter_mut().find(|(t, _)| t == &table) {
            Some((_, body)) => match body.iter_mut().find(|l| l.starts_with(&format!("{key} "))) {
                Some(l) => *l = entry,
                None => body.push(entry),
            },
            None => tables.push((table, vec![entry])),
        }
    }
    tables.iter().map(|(t, body)| format!("[{t}]\n{}\n", body.join("\n"))).collect::<Vec<_>>().join("\n")
}

fn with_scene(toml: String) -> Vec<(&'static str, String)> {
    vec![("reach.spec", SCENE.to_string()), ("scene.toml", toml)]
}

// Blow-ups of the checker: every name expands to its definition.

/// A pred used twice is one node, like a def: 30 lines are a DAG of 30 nodes (2^30 as a
/// tree), which checking, the normal form, the construction and the monitor walk once.
/// Before the sharing, this file aborted `check` at 15.7 GB; then E0403 refused it at
/// p22 after 2.3 s and 0.86 GB.
#[test]
fn a_doubling_pred_chain_is_shared_not_copied() {
    let text = "state x\npred p0 = x > 0\n".to_string()
        + &lines(29, |i| format!("pred p{} = p{i} & p{i}", i + 1))
        + "spec s = F p29\n";
    let (dir, _) = case(
        "pred_chain_30",
        &[("chain.spec", text), ("trace.csv", "x\n-1\n2\n".into())],
        &["monitor", "chain.spec", "--trace", "trace.csv"],
    );
    assert_eq!(run(&dir, &["compile", "chain.spec", "-o", "chain.json"]), "exit 0\n");
}

/// Specs that each name the one before twice, under `U` and a negation, so the chain
/// does not collapse: each needs its operand under both polarities. The normal form is
/// a DAG of two nodes a level; the construction's canonical forms of its obligations
/// would need covers of gigabytes (a diagram of a few hundred nodes can have millions
/// of products), so a cover past its literal budget leaves the obligation as written.
#[test]
fn a_doubling_spec_chain_under_until_compiles_and_monitors() {
    let text = "state x\nspec s0 = x > 0\n".to_string() + &lines(39, |i| format!("spec s{} = s{i} U !s{i}", i + 1));
    let (dir, _) = case(
        "until_chain_40",
        &[("chain.spec", text), ("trace.csv", "x\n1\n1\n-1\n".into())],
        &["monitor", "chain.spec", "--spec", "s39", "--trace", "trace.csv"],
    );
    assert_eq!(run(&dir, &["compile", "chain.spec", "-o", "chain.json"]), "exit 0\n");
}

/// A def used twice is one node: the chain is a DAG of one node per line, which
/// checking, monitoring and the compiled JSON (its `shared` list) all walk once. Before
/// the sharing, 64 lines never finished; then E0403 refused them at d23.
#[test]
fn a_doubling_def_chain_is_shared_not_copied() {
    let text = "state x\ndef d0 = x\n".to_string()
        + &lines(63, |i| format!("def d{} = d{i} + d{i}", i + 1))
        + "spec s = F d63 > 0\n";
    let (dir, _) = case(
        "def_chain_64",
        &[("chain.spec", text), ("trace.csv", "x\n1\n".into())],
        &["monitor", "chain.spec", "--trace", "trace.csv"],
    );
    let outcome = run(&dir, &["compile", "chain.spec", "-o", "chain.json"]);
    assert_eq!(outcome, "exit 0\n");
    let json = std::fs::read_to_string(dir.join("chain.json")).expect("compile wrote chain.json");
    assert!(json.contains("specc-compiled/2") && json.len() < 20_000, "{} bytes", json.len());
}

/// Sharing makes a long chain of defs cheap, and so deep: each def nests the one before.
/// The depth limit answers before any recursive pass (or the compiled JSON) goes there.
#[test]
fn a_long_linear_def_chain_meets_the_depth_limit() {
    let text = "state x\ndef d0 = x\n".to_string()
        + &lines(99_999, |i| format!("def d{} = d{i} + 0.001", i + 1))
        + "spec s = F d99999 > 0\n";
    case("def_chain_100000", &[("chain.spec", text)], &["compile", "chain.spec", "-o", "chain.json"]);
}

/// Shared, a chain of specs is linear in text, but each spec is numbered on its own,
/// so what lowering writes out grows with the square of the chain: E0403 counts that
/// as it goes (at s5789 here, in well under a second), not after building it.
#[test]
fn a_long_spec_chain_meets_the_expanded_size_limit_in_linear_time() {
    let text = "state x\nspec s0 = F x > 0\n".to_string() + &lines(9_999, |i| format!("spec s{} = F s{i}", i + 1));
    case("spec_chain_10000", &[("chain.spec", text)], &["check", "chain.spec"]);
}

/// Within that limit, each spec of the chain is compiled: nested `F`s are one window
/// to the construction, so 3 000 of them take about a second (they ran past 300 s).
#[test]
fn a_chain_of_nested_eventually_compiles_in_linear_time() {
    let text = "state x\nspec s0 = F x > 0\n".to_string() + &lines(2_999, |i| format!("spec s{} = F s{i}", i + 1));
    let dir = scratch("f_chain_3000");
    write(&dir, "chain.spec", text);
    assert_eq!(run(&dir, &["compile", "chain.spec", "-o", "chain.json"]), "exit 0\n");
}

/// A long bounded window is a counter of as many states, and minimising it splits one
/// state off per round: each round now costs the states it signs again, not the class
/// they sit in (F[0,99000] took 54 s, U[0,40000] 8.7 s; now about 1 s and 0.5 s).
#[test]
fn long_bounded_windows_compile_to_their_counters() {
    let dir = scratch("long_windows");
    write(&dir, "f.spec", "state x, y\nspec s = F[0,99000] x > 0\n");
    write(&dir, "u.spec", "state x, y\nspec s = x > 0 U[0,40000] y > 0\n");
    let text = |file: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_specc"))
            .args(["compile", file, "--emit", "text"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap().lines().next().unwrap().to_string()
    };
    assert!(text("f.spec").starts_with("spec s: 99002 states, "), "{}", text("f.spec"));
    assert!(text("u.spec").starts_with("spec s: 40002 states, "), "{}", text("u.spec"));
}

/// Every compile limit has its option: the node, prime and predicate limits too.
#[test]
fn each_compile_limit_is_named_with_the_option_that_raises_it() {
    let text = "state x, y\nspec s = F (x > 0 & y > 0) & G !(x > 1)\n".to_string();
    let (dir, _) = case("limit_options", &[("s.spec", text)], &["compile", "s.spec", "--max-predicates", "2"]);
    let nodes = run(&dir, &["compile", "s.spec", "--max-nodes", "3"]);
    assert!(nodes.starts_with("exit 1\n") && nodes.contains("(raise it with --max-nodes)"), "{nodes}");
    assert_eq!(run(&dir, &["compile", "s.spec", "--max-predicates", "3", "-o", "s.json"]), "exit 0\n");
}

/// Each pred lists the comparisons it makes, those of the preds it names included:
/// a chain adding one comparison a line lists n^2 / 2 of them.
#[test]
fn a_pred_chain_adding_a_comparison_a_line_meets_the_expanded_size_limit() {
    let text = "state x\npred p0 = x > 0\n".to_string()
        + &lines(8_999, |i| format!("pred p{} = p{i} & x > {}", i + 1, i + 1))
        + "spec s = F p8999\n";
    case("pred_list_9000", &[("chain.spec", text)], &["check", "chain.spec"]);
}

/// Each spec's predicate `x > 0` is made by every pred of the file; naming it by all
/// of them was 10^8 names here (and 80 s for the generated file of
/// benches/front_end.rs). A spec is named by the preds it names.
#[test]
fn many_specs_sharing_a_comparison_with_many_preds_check_in_linear_time() {
    let text = "state x\n".to_string()
        + &lines(
            20_000,
            |i| if i % 2 == 0 { format!("pred p{i} = x > 0") } else { format!("spec s{i} = F p{}", i - 1) },
        );
    case("shared_comparison_20000", &[("shared.spec", text)], &["compile", "shared.spec", "-o", "shared.json"]);
}

// Blow-ups of the construction: limits that answer in seconds.

#[test]
fn sixty_four_independent_eventualities_meet_a_limit_and_write_nothing() {
    let state = (0..64).map(|i| format!("v{i}")).collect::<Vec<_>>().join(", ");
    let spec = (0..64).map(|i| format!("F v{i} > 0")).collect::<Vec<_>>().join(" & ");
    let (dir, _) = case(
        "sixty_four_f",
        &[("many.spec", format!("state {state}\nspec s = {spec}\n"))],
        &["compile", "many.spec", "-o", "many.json"],
    );
    assert!(!dir.join("many.json").exists(), "a refused compile leaves no output behind");
}

#[test]
fn a_billion_step_window_at_the_largest_state_limit_meets_a_limit() {
    let text = "state x\nspec s = F[0,1073741824] x > 0\n".to_string();
    case(
        "billion_window",
        &[("wide.spec", text)],
        &["compile", "wide.spec", "--max-states", "18446744073709551615", "-o", "wide.json"],
    );
}

#[test]
fn an_output_past_its_limit_is_refused_and_not_written() {
    let state = (0..6).map(|i| format!("v{i}")).collect::<Vec<_>>().join(", ");
    let pairs = (0..3).map(|i| format!("(v{} > 0 & X v{} > 0)", 2 * i, 2 * i + 1)).collect::<Vec<_>>().join(" | ");
    let files = [("pairs.spec", format!("state {state}\nspec s = F[0,6]({pairs})\n"))];
    let (dir, _) =
        case("output_limit", &files, &["compile", "pairs.spec", "-o", "pairs.json", "--max-output-bytes", "2000"]);
    assert!(!dir.join("pairs.json").exists(), "a refused output is not written");
}

// Inputs that never end.

#[test]
fn dev_zero_as_a_spec_is_refused_after_the_size_limit() {
    let dir = scratch("dev_zero_spec");
    let outcome = run(&dir, &["check", "/dev/zero"]);
    insta::assert_snapshot!("dev_zero_spec", outcome);
}

#[test]
fn dev_zero_as_a_trace_is_refused_after_the_size_limit() {
    let dir = scratch("dev_zero_trace");
    write(&dir, "reach.spec", SCENE);
    let outcome = run(&dir, &["monitor", "reach.spec", "--trace", "/dev/zero"]);
    insta::assert_snapshot!("dev_zero_trace", outcome);
}

// Numbers that are not numbers.

#[test]
fn a_predicate_with_no_value_is_an_error_in_monitor() {
    let files = [("root.spec", "state x\nspec s = F sqrt(x) > 0.5\n".to_string()), ("trace.csv", "x\n-1\n4\n".into())];
    case("nan_predicate_monitor", &files, &["monitor", "root.spec", "--trace", "trace.csv"]);
}

#[test]
fn a_predicate_with_no_value_is_an_error_in_plan() {
    let spec = "state x, y\nspec s = F sqrt(x) > 0.5\n".to_string();
    let toml = scenario(&[("model.x0", "[-1.0, 0.0]")]);
    case("nan_predicate_plan", &[("reach.spec", spec), ("scene.toml", toml)], &["plan", "scene.toml"]);
}

#[test]
fn an_infinite_tau_is_refused() {
    let files = [("reach.spec", SCENE.to_string()), ("trace.csv", "x,y\n1,1\n".into())];
    case(
        "tau_inf",
        &files,
        &["monitor", "reach.spec", "--trace", "trace.csv", "--semiring", "soft-max-plus", "--tau", "inf"],
    );
}

#[test]
fn nan_bounds_are_refused_at_their_key() {
    case("nan_bounds", &with_scene(scenario(&[("model.u_min", "[nan, nan]")])), &["plan", "scene.toml"]);
}

#[test]
fn a_horizon_past_any_memory_is_refused_at_its_key() {
    case("huge_horizon", &with_scene(scenario(&[("plan.horizon", "18446744073709551615")])), &["plan", "scene.toml"]);
}

#[test]
fn a_ten_million_step_horizon_is_refused_before_allocating() {
    case("ten_million_horizon", &with_scene(scenario(&[("plan.horizon", "10000000")])), &["plan", "scene.toml"]);
}

#[test]
fn an_mpc_horizon_of_zero_is_refused_at_mpc_not_plan() {
    case(
        "mpc_horizon_zero",
        &with_scene(scenario(&[("mpc.horizon", "0"), ("mpc.steps", "10")])),
        &["mpc", "scene.toml"],
    );
}

#[test]
fn an_infinite_learning_rate_is_refused_at_its_key() {
    case("inf_learning_rate", &with_scene(scenario(&[("optimizer.learning_rate", "inf")])), &["plan", "scene.toml"]);
}

// Messages and files.

#[test]
fn control_bytes_in_a_spec_are_escaped_in_the_message() {
    let text = "state x\nspec s = F x > \u{1b}[31m\0\n".to_string();
    let (_, outcome) = case("control_bytes", &[("esc.spec", text)], &["check", "esc.spec"]);
    assert!(!outcome.contains('\u{1b}') && !outcome.contains('\0'), "raw control bytes reach the terminal");
}

#[test]
fn an_error_on_a_megabyte_line_prints_a_window_of_it() {
    let text = format!("state x\nspec s = F {}oops > 1\n", "x + ".repeat(250_000));
    let (_, outcome) = case("error_on_a_long_line", &[("long.spec", text)], &["check", "long.spec"]);
    assert!(outcome.len() < 1000, "the report prints the whole line: {} bytes", outcome.len());
}

#[test]
fn a_file_without_a_spec_says_so() {
    case("no_spec", &[("empty.spec", "state x\npred p = x > 0\n".into())], &["compile", "empty.spec"]);
}

#[test]
fn compile_refuses_to_write_over_its_input() {
    let (dir, _) =
        case("compile_over_input", &[("self.spec", SCENE.to_string())], &["compile", "self.spec", "-o", "self.spec"]);
    assert_eq!(std::fs::read_to_string(dir.join("self.spec")).expect("the input is still there"), SCENE);
}

#[test]
fn a_plan_whose_picture_cannot_be_written_leaves_no_trajectory_behind() {
    let dir = scratch("plan_out_blocked");
    for (file, text) in with_scene(scenario(&[])) {
        write(&dir, file, text);
    }
    // A folder where the picture should go: its write fails after the CSV's.
    std::fs::create_dir_all(dir.join("o/trajectory.svg")).expect("the scratch folder is writable");
    let outcome = run(&dir, &["plan", "scene.toml", "--out", "o"]);
    insta::assert_snapshot!("plan_out_blocked", outcome);
    assert!(!dir.join("o/trajectory.csv").exists(), "a failed plan output leaves no half of it");
}

#[test]
fn a_huge_time_step_overflows_into_an_error_not_a_plan() {
    // dt = 1e308 is finite, but one step of the integrator is not.
    let (_, outcome) = case("huge_dt_plan", &with_scene(scenario(&[("model.dt", "1e308")])), &["plan", "scene.toml"]);
    assert!(outcome.starts_with("exit 1"), "{outcome}");
}

// Second round (issue 36): counts that wrap, axes that overwrite, rows that vanish.

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples").join(name).display().to_string()
}

/// Four axes of 65 536 points multiply to 2^64, which wrapped to 0 in release builds,
/// passed the point limit and aborted at 4.5 GB. phi2's unicycle has five components.
#[test]
fn grid_axes_whose_product_wraps_are_refused() {
    let phi2 = example("phi2.toml");
    let mut args = vec!["sweep", phi2.as_str()];
    for axis in ["x=-1:1:65536", "y=-1:1:65536", "theta=-1:1:65536", "v=-1:1:65536"] {
        args.extend(["--x0-grid", axis]);
    }
    case("grid_product_wraps", &[], &args);
}

/// The second axis of one component overwrote the first at every point, so the first
/// was never planned.
#[test]
fn two_axes_of_one_component_are_refused() {
    let phi1 = example("phi1.toml");
    case("grid_axis_twice", &[], &["sweep", &phi1, "--x0-grid", "x=-1:1:3", "--x0-grid", "x=0:1:2"]);
}

/// A row of empty cells was dropped: every later step moved one earlier and the
/// verdict could flip. A blank line is still skipped.
#[test]
fn a_row_of_empty_cells_is_an_error_naming_its_line() {
    let trace = "x,y\n0,0\n,\n1,1\n".to_string();
    case(
        "trace_empty_cells",
        &[("reach.spec", SCENE.into()), ("t.csv", trace)],
        &["monitor", "reach.spec", "--trace", "t.csv"],
    );
    let blank = "x,y\n0,0\n\n1,1\n".to_string();
    let (_, outcome) = case(
        "trace_blank_line",
        &[("reach.spec", SCENE.into()), ("t.csv", blank)],
        &["monitor", "reach.spec", "--trace", "t.csv"],
    );
    assert!(outcome.starts_with("exit 0"), "{outcome}");
}

/// A header naming a state component twice read the first column without a word.
#[test]
fn a_state_column_named_twice_is_an_error() {
    let trace = "x,y,x\n0,0,5\n".to_string();
    case(
        "trace_column_twice",
        &[("reach.spec", SCENE.into()), ("t.csv", trace)],
        &["monitor", "reach.spec", "--trace", "t.csv"],
    );
}

/// Only `starts = 0` was refused: a billion starts allocated their list and aborted.
#[test]
fn a_billion_starts_are_refused_at_their_key() {
    case("a_billion_starts", &with_scene(scenario(&[("optimizer.starts", "1000000000")])), &["plan", "scene.toml"]);
}

/// Past `--max-transitions` while the candidate states were made, the message said to
/// raise `--max-states`, which changed nothing.
#[test]
fn the_transition_limit_names_its_own_option() {
    let spec = "state a, b, c, d, e, f, g, h\nspec s = F a > 0 & F b > 0 & F c > 0 & F d > 0 & F e > 0 & F f > 0 & F g > 0 & F h > 0\n";
    case("transition_limit_option", &[("m.spec", spec.into())], &["compile", "m.spec", "--max-transitions", "100"]);
}

#[test]
fn an_empty_workspace_is_refused_at_x_min() {
    let edits = [("model.x_min", "[-1.0, 2.0]"), ("model.x_max", "[1.0, 1.0]")];
    case("empty_workspace", &with_scene(scenario(&edits)), &["plan", "scene.toml"]);
}

#[test]
fn a_negative_after_margin_is_refused() {
    let edits = [("plan.after", "\"margin\""), ("plan.after_margin", "-0.1")];
    case("negative_after_margin", &with_scene(scenario(&edits)), &["plan", "scene.toml"]);
}

#[test]
fn mpc_iterations_past_any_memory_are_named() {
    let edits = [("mpc.steps", "1000000"), ("mpc.iterations", "1000000000")];
    case("huge_mpc_iterations", &with_scene(scenario(&edits)), &["mpc", "scene.toml"]);
}

#[test]
fn a_bench_filter_that_matches_nothing_is_an_error() {
    case("bench_filter_nothing", &[], &["bench", "--quick", "--filter", "phi3"]);
}

#[test]
fn a_model_key_the_model_does_not_read_is_refused() {
    case("wheelbase_for_integrator", &with_scene(scenario(&[("model.wheelbase", "0.3")])), &["plan", "scene.toml"]);
}
