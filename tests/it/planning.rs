//! Planning through the binary and the library: the paper's open-loop scenes are
//! solved and their plans pass the independent robustness check, closed loops report
//! what cli.md promises, and bad scenarios are bad input naming the key and line.

use std::path::Path;
use std::process::{Command, Output};

pub(crate) fn specc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_specc")).args(args).output().expect("the specc binary runs")
}

pub(crate) fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples").join(name).display().to_string()
}

pub(crate) fn json(o: &Output) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

#[test]
fn phi1_and_phi2_open_loop_plans_are_accepted_with_nonnegative_robustness() {
    for (scene, horizon) in [("phi1.toml", 50), ("phi2.toml", 80)] {
        let j = json(&specc(&["plan", &example(scene), "--json"]));
        assert_eq!(j["satisfied"], true, "{scene}");
        assert!(j["robustness"].as_f64().unwrap() >= 0.0, "{scene}: the monitor agrees: {}", j["robustness"]);
        assert_eq!(j["weight"], 0.0, "{scene}: max-plus weight of an accepted plan");
        assert_eq!(j["t_star"], j["iterations"], "{scene}: planning stops at t*");
        assert_eq!(j["controls"].as_array().unwrap().len(), horizon * 2);
        assert!(j["wall_ms"].as_f64().unwrap() > 0.0);
        let t = &j["trajectory"];
        assert_eq!(t["states"].as_array().unwrap().len(), horizon + 1, "{scene}: x_0 .. x_H as rows");
        assert_eq!(t["controls"].as_array().unwrap().len(), horizon);
        assert_eq!(
            t["state"].as_array().unwrap().len(),
            t["states"][0].as_array().unwrap().len(),
            "{scene}: a name per column"
        );
        assert_eq!(t["controls"][0][1], j["controls"][1], "{scene}: the rows are the flat controls");
    }
}

/// A plan that fails says what it went through and what to try.
#[test]
fn a_failed_plan_says_why_and_what_to_try() {
    let text = std::fs::read_to_string(example("phi1.toml")).unwrap().replace("horizon = 50", "horizon = 12");
    let p = std::env::temp_dir().join(format!("specc-short-{}.toml", std::process::id()));
    std::fs::write(&p, text.replace("\"phi1.spec\"", &format!("{:?}", example("phi1.spec")))).unwrap();
    let o = specc(&["plan", p.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("not satisfied") && out.contains("plateau steps") && out.contains("try: "), "{out}");
    assert!(out.contains("more than 12 steps"), "twelve steps cannot visit three regions for six samples each: {out}");
}

#[test]
fn each_adam_variant_plans_phi1_and_the_output_names_it() {
    let dir = std::env::temp_dir().join(format!("specc-adam-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shipped = std::fs::read_to_string(example("phi1.toml")).unwrap();
    assert!(shipped.contains("method = \"adam-normalized\""), "the example's optimiser changed: update this test");
    for method in ["adam", "adam-normalized"] {
        let text = shipped
            .replace("method = \"adam-normalized\"", &format!("method = {method:?}"))
            .replace("\"phi1.spec\"", &format!("{:?}", example("phi1.spec")));
        let p = dir.join(format!("{method}.toml"));
        std::fs::write(&p, text).unwrap();
        let j = json(&specc(&["plan", p.to_str().unwrap(), "--json"]));
        assert_eq!(j["optimizer"], method);
        assert_eq!(j["satisfied"], true, "{method}");
        assert!(j["robustness"].as_f64().unwrap() >= 0.0, "{method}: {}", j["robustness"]);
    }
}

#[test]
fn plans_are_deterministic_for_a_seed() {
    let dir = std::env::temp_dir().join(format!("specc-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(example("phi2.toml"))
        .unwrap()
        .replace("init = \"zero\"", "init = \"noise\"\nseed = 3")
        .replace("\"phi2.spec\"", &format!("{:?}", example("phi2.spec")));
    let p = dir.join("noise.toml");
    std::fs::write(&p, text).unwrap();
    let a = json(&specc(&["plan", p.to_str().unwrap(), "--json"]));
    let b = json(&specc(&["plan", p.to_str().unwrap(), "--json"]));
    assert_eq!(a["controls"], b["controls"]);
    assert_eq!(a["t_star"], b["t_star"]);
}

#[test]
fn mpc_reports_the_closed_loop_and_writes_csv_and_svg() {
    let out = std::env::temp_dir().join(format!("specc-mpc-{}", std::process::id()));
    let j = json(&specc(&["mpc", &example("phi1-mpc.toml"), "--json", "--out", out.to_str().unwrap()]));
    for key in ["satisfied", "t_star", "iterations", "weight", "robustness", "wall_ms", "step_ms", "trajectory"] {
        assert!(j.get(key).is_some(), "missing {key}");
    }
    assert_eq!(j["trajectory"]["states"].as_array().unwrap().len(), 51);
    assert_eq!(j["step_ms"].as_array().unwrap().len(), 50);
    let held = j["held_steps"].as_u64().unwrap();
    assert_eq!(j["iterations"].as_u64().unwrap(), (50 - held) * 60, "steps solved x updates per step");
    assert_eq!(j["satisfied"], true);
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "x,y,ux,uy");
    assert_eq!(lines.len(), 1 + 51, "x_0 .. x_50");
    assert!(lines[51].ends_with(",,"), "no control on the last row: {}", lines[51]);
    let svg = std::fs::read_to_string(out.join("trajectory.svg")).unwrap();
    for region in ["red", "green", "goal", "blue"] {
        assert!(svg.contains(&format!(">{region}</text>")), "the picture draws {region}");
    }
    // The trajectory file is a trace `specc monitor` reads, and it agrees.
    let m = json(&specc(&[
        "monitor",
        &example("phi1.spec"),
        "--trace",
        out.join("trajectory.csv").to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(m["accepted"], j["satisfied"]);
    assert_eq!(m["robustness"], j["robustness"]);
}

/// Once the spec stays satisfied the robot comes to rest (the default), rather than
/// drifting on with its last control; `satisfied = "continue"` solves every step.
#[test]
fn a_satisfied_closed_loop_holds_at_rest() {
    for (scene, [x0, x1, y0, y1]) in
        [("phi1-mpc.toml", [0.8, 1.2, 0.8, 1.2]), ("phi2-mpc.toml", [-1.0, -0.7, -0.2, 0.5])]
    {
        let j = json(&specc(&["mpc", &example(scene), "--json"]));
        assert_eq!((j["satisfied"].as_bool(), j["satisfied_then"].as_str()), (Some(true), Some("hold")), "{scene}");
        assert!(j["held_steps"].as_u64().unwrap() > 0, "{scene}");
        let states = j["trajectory"]["states"].as_array().unwrap();
        let last = &states[states.len() - 1];
        let (x, y) = (last[0].as_f64().unwrap(), last[1].as_f64().unwrap());
        assert!(
            x0 <= x && x <= x1 && y0 <= y && y <= y1,
            "{scene}: ends in the last region it had to reach, at ({x}, {y})"
        );
    }
    let text =
        std::fs::read_to_string(example("phi1-mpc.toml")).unwrap().replace("[mpc]", "[mpc]\nsatisfied = \"continue\"");
    let p = std::env::temp_dir().join(format!("specc-continue-{}.toml", std::process::id()));
    std::fs::write(&p, text.replace("\"phi1.spec\"", &format!("{:?}", example("phi1.spec")))).unwrap();
    let j = json(&specc(&["mpc", p.to_str().unwrap(), "--json"]));
    assert_eq!((j["satisfied"].as_bool(), j["held_steps"].as_u64()), (Some(true), Some(0)));
}

/// A key that two tables share is found in its own table, and CRLF files count lines
/// as the editor does.
#[test]
fn scenario_errors_point_at_the_keys_own_line() {
    let spec = format!("{:?}", example("phi1.spec"));
    let cases = [
        ("mpc-horizon.toml", format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\nx0 = [-1.0, -1.0]\n[plan]\nhorizon = 50\n[mpc]\nhorizon = 0\n"), ":9:1:", "horizon"),
        ("mpc-after.toml", format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\nx0 = [-1.0, -1.0]\n[plan]\nafter = \"stop\"\n[mpc]\nafter = \"never\"\n"), ":9:1:", "after"),
        ("crlf.toml", format!("[spec]\r\nfile = {spec}\r\n[model]\r\ndynamics = \"single-integrator\"\r\nx0 = [-1.0, -1.0]\r\ndt = 0\r\n"), ":6:1:", "dt"),
    ];
    for (name, body, at, key) in cases {
        let p = std::env::temp_dir().join(format!("specc-{}-{name}", std::process::id()));
        std::fs::write(&p, body).unwrap();
        let o = specc(&["mpc", p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(at) && err.contains(&format!("`{key}`")), "{name}: {err}");
    }
}

#[test]
fn bad_scenarios_name_the_key_and_line() {
    let dir = std::env::temp_dir().join(format!("specc-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = format!("{:?}", example("phi1.spec"));
    let cases = [
        (
            "unknown.toml",
            format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\nx0 = [0, 0]\nspeed = 3\n"),
            ":6:1:",
            "unknown field `speed`",
        ),
        ("model.toml", format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"boat\"\nx0 = [0, 0]\n"), ":4:1:", "unknown model `boat`"),
        (
            "x0.toml",
            format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\nx0 = [0, 0, 1]\n"),
            ":5:1:",
            "has 3 components",
        ),
        (
            "semiring.toml",
            format!(
                "[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\nx0 = [0, 0]\n[objective]\nsemiring = \"tropical\"\n"
            ),
            ":7:1:",
            "unknown semiring",
        ),
        (
            "type.toml",
            format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\nx0 = \"origin\"\n"),
            ":5:",
            "expected a sequence",
        ),
        ("missing.toml", "[model]\ndynamics = \"single-integrator\"\nx0 = [0, 0]\n".to_string(), ":1:1:", "missing field `spec`"),
    ];
    for (name, body, at, says) in cases {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        let o = specc(&["plan", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(at) && err.contains(says), "{name}: {err}");
    }
}

#[test]
fn phi2_is_satisfied_from_seeded_noise_starts() {
    let dir = std::env::temp_dir().join(format!("specc-noise-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(example("phi2.toml"))
        .unwrap()
        .replace("\"phi2.spec\"", &format!("{:?}", example("phi2.spec")));
    let mut satisfied = 0;
    for seed in 0..10 {
        let p = dir.join(format!("seed{seed}.toml"));
        std::fs::write(&p, base.replace("init = \"zero\"", &format!("init = \"noise\"\nseed = {seed}"))).unwrap();
        let j = json(&specc(&["plan", p.to_str().unwrap(), "--json"]));
        if j["satisfied"] == true {
            assert!(j["robustness"].as_f64().unwrap() >= 0.0);
            satisfied += 1;
        }
    }
    assert!(satisfied >= 9, "{satisfied} of 10 noise starts satisfied");
}

/// Issue 18's patrol between two disjoint boxes, with nothing else in the scene: over
/// independent propositions max-plus parks between the boxes at weight -1.6 (the
/// transition `a & b` weighs the sum of both violations, flat along the segment);
/// over the realisable alphabet that transition does not exist and the plan succeeds.
/// One start, the paper's Alg. 1, so that the alphabet alone makes the difference.
#[test]
fn the_patrol_between_two_boxes_needs_the_realisable_alphabet() {
    let dir = std::env::temp_dir().join(format!("specc-patrol-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("patrol.spec"),
        "state x, y\npred a = x in [0.8, 1.2] & y in [0.8, 1.2]\npred b = x in [-1.2, -0.8] & y in [0.8, 1.2]\n\
         spec patrol = F (a & F (b & F (a & F b)))\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("patrol.toml"),
        "[spec]\nfile = \"patrol.spec\"\n[model]\ndynamics = \"single-integrator\"\nx0 = [0.0, 0.0]\n\
         [optimizer]\nmethod = \"adam\"\nlearning_rate = 0.05\niterations = 2000\ninit = \"zero\"\nstarts = 1\n\
         [plan]\nhorizon = 80\n",
    )
    .unwrap();
    let scenario = dir.join("patrol.toml").display().to_string();
    let real = json(&specc(&["plan", &scenario, "--json"]));
    assert_eq!((real["alphabet"].as_str(), real["satisfied"].as_bool()), (Some("realisable"), Some(true)), "{real}");
    assert!(real["robustness"].as_f64().unwrap() >= 0.0);
    let independent = json(&specc(&["plan", &scenario, "--json", "--alphabet", "independent"]));
    assert_eq!(independent["satisfied"], false, "{independent}");
    assert!(
        (independent["weight"].as_f64().unwrap() + 1.6).abs() < 1e-6,
        "parked at the gap: {}",
        independent["weight"]
    );
    // The portfolio's guided start follows a path of realisable transitions instead.
    let many = dir.join("portfolio.toml");
    std::fs::write(
        &many,
        std::fs::read_to_string(dir.join("patrol.toml")).unwrap().replace("starts = 1", "starts = 4"),
    )
    .unwrap();
    let guided = json(&specc(&["plan", many.to_str().unwrap(), "--json", "--alphabet", "independent"]));
    assert_eq!((guided["satisfied"].as_bool(), guided["start"].as_str()), (Some(true), Some("guided 0")), "{guided}");
}

/// The portfolio's first start is the scenario's own: when it is accepted, `specc
/// plan` returns exactly its plan, and `starts = 1` runs it alone (the paper's Alg. 1).
#[test]
fn the_first_start_is_the_configured_one_and_starts_1_runs_it_alone() {
    let dir = std::env::temp_dir().join(format!("specc-starts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shipped = std::fs::read_to_string(example("phi2.toml")).unwrap();
    let alone = dir.join("phi2.toml");
    let spec_file = example("phi2.spec").replace('\\', "/");
    let scenario = shipped.replace("file = \"phi2.spec\"", &format!("file = \"{spec_file}\""));
    assert_ne!(scenario, shipped, "the example names its spec file: update this test");
    std::fs::write(&alone, scenario.replace("[optimizer]", "[optimizer]\nstarts = 1")).unwrap();
    let portfolio = json(&specc(&["plan", &example("phi2.toml"), "--json"]));
    let single = json(&specc(&["plan", alone.to_str().unwrap(), "--json"]));
    assert_eq!((portfolio["start"].as_str(), single["start"].as_str()), (Some("configured"), Some("configured")));
    assert_eq!((single["starts"].as_u64(), single["starts_run"].as_u64()), (Some(1), Some(1)));
    for key in ["t_star", "weight", "controls", "satisfied"] {
        assert_eq!(portfolio[key], single[key], "{key}");
    }
}

/// Numbers that would panic or run away are refused where they enter, with the key
/// and its line (issue 23): NaN bounds (clamping to NaN panics), NaN or infinite
/// settings, and sizes whose memory no machine has (capacity overflow before).
#[test]
fn non_finite_and_huge_scenario_numbers_are_bad_input() {
    let dir = std::env::temp_dir().join(format!("specc-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = format!("{:?}", example("phi1.spec"));
    let head = format!("[spec]\nfile = {spec}\n[model]\ndynamics = \"single-integrator\"\n");
    let cases = [
        ("nan_bounds", "x0 = [0, 0]\nu_min = [nan, nan]\n", "u_min", ":6:1:"),
        ("inf_x0", "x0 = [inf, 0]\n", "x0", ":5:1:"),
        ("inf_rate", "x0 = [0, 0]\n[optimizer]\nlearning_rate = inf\n", "learning_rate", ":7:1:"),
        ("inf_tau", "x0 = [0, 0]\n[objective]\ntau = inf\n", "tau", ":7:1:"),
        ("huge_horizon", "x0 = [0, 0]\n[plan]\nhorizon = 18446744073709551615\n", "horizon", ":7:1:"),
        ("huge_iterations", "x0 = [0, 0]\n[optimizer]\niterations = 9223372036854775807\n", "iterations", ":7:1:"),
        ("ten_million", "x0 = [0, 0]\n[plan]\nhorizon = 10000000\n", "horizon", ":7:1:"),
    ];
    for (name, body, key, at) in cases {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, format!("{head}{body}")).unwrap();
        let o = specc(&["plan", p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(&format!("`{key}`")) && err.contains(at), "{name}: {err}");
    }
}

/// `[model] x_min / x_max` join `G (x_min <= x <= x_max)` to the task: phi1's closed
/// loop, which (solving on after satisfying the spec) drifts to x > 10, now ends
/// inside the box.
#[test]
fn workspace_bounds_keep_the_closed_loop_inside() {
    let dir = std::env::temp_dir().join(format!("specc-workspace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec_file = example("phi1.spec").replace('\\', "/");
    let shipped = std::fs::read_to_string(example("phi1-mpc.toml"))
        .unwrap()
        .replace("file = \"phi1.spec\"", &format!("file = \"{spec_file}\""))
        .replace("[mpc]", "[mpc]\nsatisfied = \"continue\"");
    let last_x = |scenario: &str, name: &str| -> f64 {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, scenario).unwrap();
        let out = dir.join(name);
        let o = specc(&["mpc", p.to_str().unwrap(), "--alphabet", "independent", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap()
    };
    assert!(last_x(&shipped, "free") > 2.0, "without bounds the robot drifts on");
    let bounded = shipped.replace("x0 = [-1.0, -1.0]", "x0 = [-1.0, -1.0]\nx_min = [-2.0, -2.0]\nx_max = [2.0, 2.0]");
    assert_ne!(bounded, shipped);
    let x = last_x(&bounded, "bounded");
    assert!((-2.0..=2.0).contains(&x), "ends at x = {x}");
}

/// A room of 30 box obstacles (examples/clutter30.spec): its guards are factored, and
/// the portfolio plans around every box.
#[test]
fn a_room_of_thirty_boxes_is_planned_around_them() {
    let j = json(&specc(&["plan", &example("clutter30.toml"), "--json"]));
    assert_eq!(j["satisfied"], true, "{j}");
    assert!(j["robustness"].as_f64().unwrap() >= 0.0, "the monitor agrees: {}", j["robustness"]);
    let text = specc(&["compile", &example("clutter30.spec"), "--emit", "text"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("factored"));
}

/// One step of each model of docs/scenarios.md ("Models"), written here from the
/// table, not from specc's code.
fn model_step(example: &str, x: &[f64], u: &[f64]) -> Vec<f64> {
    let dt = 0.1;
    match example {
        "drone" => {
            let (p, v) = x.split_at(3);
            let mut next: Vec<f64> = (0..3).map(|i| p[i] + dt * v[i] + dt * dt / 2.0 * u[i]).collect();
            next.extend((0..3).map(|i| v[i] + dt * u[i]));
            next
        }
        "car" => {
            let (th, v) = (x[2], x[3]);
            vec![x[0] + dt * v * th.cos(), x[1] + dt * v * th.sin(), th + dt * v * u[1].tan() / 0.3, v + dt * u[0]]
        }
        "boat" => {
            let k = 0.95;
            vec![
                x[0] + 0.1 * x[2] + 0.005 * u[0],
                x[1] + 0.1 * x[3] + 0.005 * u[1] - 0.0005,
                k * x[2] + 0.1 * u[0],
                k * x[3] + 0.1 * u[1] - 0.01,
            ]
        }
        other => unreachable!("no model for {other}"),
    }
}

/// The double integrator in 3-D, the bicycle and a linear model through `plan`, `mpc`
/// and `sweep`: each plan is satisfied, and its trajectory.csv follows the model's
/// step as the table writes it, within the control bounds.
#[test]
fn the_models_beyond_the_plane_plan_and_follow_their_dynamics() {
    let dir = std::env::temp_dir().join(format!("specc-models-{}", std::process::id()));
    for (name, n, m) in [("drone", 6, 3), ("car", 4, 2), ("boat", 4, 2)] {
        let out = dir.join(name);
        let j = json(&specc(&["plan", &example(&format!("{name}.toml")), "--json", "--out", out.to_str().unwrap()]));
        assert_eq!(j["satisfied"], true, "{name}: {j}");
        assert!(j["robustness"].as_f64().unwrap() >= 0.0, "{name}: the monitor agrees: {}", j["robustness"]);
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').filter(|c| !c.is_empty()).map(|c| c.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows[0].len(), n + m, "{name}: states then controls");
        if name == "drone" {
            assert!(rows.iter().all(|r| r[2] >= 0.0), "the drone stays above the floor: {csv}");
        }
        for w in rows.windows(2) {
            let (x, u) = w[0].split_at(n);
            let want = model_step(name, x, u);
            for (a, b) in want.iter().zip(&w[1][..n]) {
                assert!((a - b).abs() < 1e-9, "{name}: {want:?} vs {:?}", &w[1][..n]);
            }
        }
        let svg = std::fs::read_to_string(out.join("trajectory.svg")).unwrap();
        assert_eq!(
            svg.matches("<svg").count(),
            if name == "drone" { 3 } else { 1 },
            "{name}: a 3-D path has two panels"
        );
        let closed = json(&specc(&["mpc", &example(&format!("{name}.toml")), "--json"]));
        assert_eq!(closed["satisfied"], true, "{name} in closed loop: {closed}");
    }
    let swept = json(&specc(&[
        "sweep",
        &example("drone.toml"),
        "--x0-grid",
        "x=-0.2:0.2:2",
        "--x0-grid",
        "z=0.1:0.3:2",
        "--json",
    ]));
    assert_eq!(swept["points"], 4);
    assert_eq!(swept["satisfied"], 4, "{swept}");
}

/// A model's keys in the wrong shape are E0602 errors that name the key and its line.
#[test]
fn bad_model_keys_are_named() {
    let dir = std::env::temp_dir().join(format!("specc-bad-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let boat = std::fs::read_to_string(example("boat.toml"))
        .unwrap()
        .replace("file = \"boat.spec\"", &format!("file = \"{}\"", example("boat.spec").replace('\\', "/")));
    let drone = std::fs::read_to_string(example("drone.toml"))
        .unwrap()
        .replace("file = \"drone.spec\"", &format!("file = \"{}\"", example("drone.spec").replace('\\', "/")));
    let cases = [
        (boat.replace("[0.0, 0.0, 0.0, 0.95]]", "[0.0, 0.0, 0.95]]"), "`A`: row 4 has 3 entries"),
        (boat.replace("[0.0, 0.1]]", "[0.0, 0.1, 0.0]]"), "`B`: row 4 has 3 entries"),
        (boat.replace("c = [0.0, -0.0005, 0.0, -0.01]", "c = [0.0]"), "`c`: has 1 entries"),
        (boat.replace("[0.0, 0.0, 0.95, 0.0],", "[0.0, 0.0, nan, 0.0],"), "`A`: row 3 holds NaN"),
        (boat.replace("dynamics = \"linear\"", "dynamics = \"unicycle\""), "only the `linear` model reads `A`"),
        (
            drone.replace("x0 = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]", "x0 = [0.0, 0.0, 0.1, 0.0, 0.0]"),
            "`x0`: has 5 components",
        ),
        (drone.replace("u_min = [-3.0, -3.0, -3.0]", "u_min = [-3.0, -3.0]"), "`u_min`: has 2 entries"),
        (
            drone.replace("dynamics = \"double-integrator\"", "dynamics = \"bicycle\"\nwheelbase = 0"),
            "`wheelbase`: 0 is not",
        ),
    ];
    for (k, (text, want)) in cases.iter().enumerate() {
        assert_ne!(text, if k < 5 { &boat } else { &drone }, "case {k} changed nothing");
        let p = dir.join(format!("case{k}.toml"));
        std::fs::write(&p, text).unwrap();
        let o = specc(&["plan", p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "case {k}: {err}");
        assert!(err.contains("E0602") && err.contains(want), "case {k}: wanted {want:?} in {err}");
        assert!(err.contains(&format!("case{k}.toml:")), "case {k} names the file and line: {err}");
    }
}

/// A scenario with several mistakes reports each, at its key and line, in one run.
#[test]
fn every_mistake_of_a_scenario_is_reported_at_once() {
    let dir = std::env::temp_dir().join(format!("specc-many-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = example("phi1.spec").replace('\\', "/");
    let text = format!(
        "[spec]\nfile = \"{spec}\"\n[model]\ndynamics = \"single-integrator\"\ndt = -0.1\nx0 = [0.0, 0.0]\nu_min = [-1.0]\n[objective]\nsemiring = \"tropical\"\n[optimizer]\ninit = \"random\"\n[plan]\nhorizon = 0\n"
    );
    let p = dir.join("many.toml");
    std::fs::write(&p, text).unwrap();
    let o = specc(&["plan", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    for (place, key) in [
        (":5:1:", "`dt`"),
        (":7:1:", "`u_min`"),
        (":9:1:", "`semiring`"),
        (":11:1:", "`init`"),
        (":13:1:", "`horizon`"),
    ] {
        assert!(err.contains(&format!("many.toml{place} {key}")), "{key} at {place}: {err}");
    }
    assert_eq!(err.matches("error[E0602]").count(), 5, "{err}");
}

/// `plan --milp`: the MILP baseline on a scenario, judged by the same automaton; a
/// model with no affine form is refused, saying why.
#[test]
fn plan_milp_solves_a_small_scene_and_refuses_a_nonlinear_model() {
    let dir = std::env::temp_dir().join(format!("specc-milp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("reach.spec"),
        "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred wall = x in [0.3, 0.5] & y in [-1, 0.9]\nspec reach = F goal & G !wall\n",
    )
    .unwrap();
    let scenario = "[spec]\nfile = \"reach.spec\"\n[model]\ndynamics = \"single-integrator\"\nx0 = [0.0, 0.0]\nu_min = [-2.0, -2.0]\nu_max = [2.0, 2.0]\n[plan]\nhorizon = 15\n";
    std::fs::write(dir.join("reach.toml"), scenario).unwrap();
    let toml = dir.join("reach.toml");
    let j = json(&specc(&["plan", toml.to_str().unwrap(), "--milp", "60", "--json"]));
    assert_eq!(j["planner"], "milp", "{j}");
    assert_eq!(j["satisfied"], true, "{j}");
    assert!(j["robustness"].as_f64().unwrap() > 0.0, "the MILP maximises robustness: {j}");
    assert_eq!(j["trajectory"]["states"].as_array().unwrap().len(), 16);
    let uni =
        scenario.replace("single-integrator", "unicycle").replace("x0 = [0.0, 0.0]", "x0 = [0.0, 0.0, 0.0, 0.0, 0.0]");
    std::fs::write(
        dir.join("reach.spec"),
        "state x, y, theta, v, omega\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec reach = F goal\n",
    )
    .unwrap();
    std::fs::write(dir.join("uni.toml"), uni).unwrap();
    let o = specc(&["plan", dir.join("uni.toml").to_str().unwrap(), "--milp", "5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not affine"), "{}", String::from_utf8_lossy(&o.stderr));
}
