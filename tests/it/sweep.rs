//! `specc sweep` through the binary: a grid planned and mapped, and a start that cannot
//! be planned reported without losing the others.

use super::planning::{example, json, specc};

/// `specc sweep`: a 3 x 3 grid over phi1's workspace, one start inside BLUE (where
/// `G !blue` fails at x_0 whatever the plan) and eight that the planner satisfies.
#[test]
fn a_sweep_plans_every_start_of_the_grid_and_maps_it() {
    let dir = std::env::temp_dir().join(format!("specc-sweep-{}", std::process::id()));
    let o = specc(&[
        "sweep",
        &example("phi1.toml"),
        "--x0-grid",
        "x=-1.5:1.5:3",
        "--x0-grid",
        "y=-1.5:1.5:3",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let j = json(&o);
    assert_eq!((j["points"].as_u64(), j["satisfied"].as_u64()), (Some(9), Some(8)), "{j}");
    let centre =
        j["results"].as_array().unwrap().iter().find(|p| p["x0"] == serde_json::json!([0.0, 0.0])).expect("the centre");
    assert_eq!(centre["satisfied"], false);
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert_eq!(svg.matches("#d73027").count(), 1, "one red start");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(written, j, "sweep.json is what --json printed");
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "x,y,satisfied,t_star,robustness,start,wall_ms,error");
    assert_eq!(rows.len(), 10, "a row per start");
    assert_eq!(rows.iter().filter(|r| r.contains(",false,")).count(), 1, "{csv}");
    let progress = String::from_utf8_lossy(&o.stderr);
    assert!(progress.contains("sweep: 9 of 9 starts planned"), "progress on stderr: {progress}");
    assert_eq!(svg.matches("#1a9850").count(), 8, "eight green starts");
    let bad = specc(&["sweep", &example("phi1.toml"), "--x0-grid", "z=0:1:3"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no component `z`"));
}

/// A start the planner cannot plan (sqrt(x) has no value at x = -1) is reported in its
/// row and ends the command with exit 1 once the other starts are planned and printed.
#[test]
fn a_sweep_keeps_going_past_a_start_it_cannot_plan() {
    let dir = std::env::temp_dir().join(format!("specc-sweep-fails-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("root.spec"), "state x\npred big = sqrt(x) > 1\nspec s = F big\n").unwrap();
    let scenario = "[spec]\nfile = \"root.spec\"\n[model]\ndynamics = \"single-integrator\"\nx0 = [2.0]\n\
                    [plan]\nhorizon = 10\n[optimizer]\nstarts = 1\niterations = 50\n";
    std::fs::write(dir.join("root.toml"), scenario).unwrap();
    let toml = dir.join("root.toml").display().to_string();
    let o = specc(&["sweep", &toml, "--x0-grid", "x=-1:4:3", "--json", "--out", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("1 of 3 starts could not be planned; start 0 ([-1.0])"), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("the summary is printed before the error");
    assert_eq!((j["points"].as_u64(), j["satisfied"].as_u64(), j["failed"].as_u64()), (Some(3), Some(2), Some(1)));
    let failed = &j["results"][0];
    assert!(failed["error"].as_str().unwrap().contains("no value"), "{failed}");
    assert_eq!((failed["satisfied"].as_bool(), failed["start"].is_null()), (Some(false), true));
    assert!(j["results"][1].get("error").is_none() && j["results"][1]["satisfied"] == true);
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let first = csv.lines().nth(1).unwrap();
    assert!(first.starts_with("-1,false,,,,") && first.contains("no value"), "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}
