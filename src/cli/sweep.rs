//! `specc sweep`: one scenario from many initial states, in parallel: how a user checks
//! a spec or a controller against many situations. A grid over some state components
//! (`--x0-grid x=-2:2:20`, the others from the scenario's `x0`), each point planned by
//! `specc plan`'s portfolio on one thread, the points spread over the cores by rayon;
//! a summary (satisfied fraction, t* and rho quantiles) as text or JSON, progress on
//! stderr while it runs, and with `--out` every start's result (CSV and JSON) and a map
//! of the grid coloured by outcome (SVG).

use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;
use serde_json::json;

use super::picture::{planar_marked, Mark};
use super::plan::setup;
use super::{print_stdout, Reported};
use crate::automaton::Alphabet;
use crate::scenario::{open_from, rho, Setup};

/// One axis of the grid: `NAME=LO:HI:COUNT`.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    pub count: usize,
}

/// Points per sweep at most: each is a whole plan.
const MAX_POINTS: usize = 100_000;

pub(crate) fn parse_axis(s: &str) -> Result<Axis, String> {
    let bad = || format!("`{s}` is not NAME=LO:HI:COUNT (for example x=-2:2:20)");
    let (name, range) = s.split_once('=').ok_or_else(bad)?;
    let parts: Vec<&str> = range.split(':').collect();
    let [lo, hi, count] = parts[..] else { return Err(bad()) };
    let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
    let count: usize = count.trim().parse().map_err(|_| bad())?;
    if !(lo.is_finite() && hi.is_finite()) || lo > hi || count == 0 || count > MAX_POINTS {
        return Err(format!("`{s}`: LO and HI must be finite with LO <= HI, and 1 <= COUNT <= {MAX_POINTS}"));
    }
    Ok(Axis { name: name.trim().to_string(), lo, hi, count })
}

/// The grid's initial states, the first axis varying slowest.
fn grid(setup: &Setup, axes: &[(usize, &Axis)]) -> Vec<Vec<f64>> {
    let mut points = vec![setup.scenario.model.x0.clone()];
    for &(component, axis) in axes {
        let values: Vec<f64> = (0..axis.count)
            .map(|k| {
                if axis.count == 1 {
                    axis.lo
                } else {
                    axis.lo + (axis.hi - axis.lo) * k as f64 / (axis.count - 1) as f64
                }
            })
            .collect();
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |&v| {
                    let mut q = p.clone();
                    q[component] = v;
                    q
                })
            })
            .collect();
    }
    points
}

struct Point {
    x0: Vec<f64>,
    satisfied: bool,
    t_star: Option<usize>,
    robustness: f64,
    start: String,
}

fn plan_one(setup: &Setup, x0: &[f64]) -> Result<Point, String> {
    let (outcome, pf) = open_from(setup, x0, 1).map_err(|e| e.to_string())?;
    let n = setup.dynamics.state_dim();
    let robustness = rho(&setup.checked, &setup.spec, &outcome.plan.states, n);
    Ok(Point {
        x0: x0.to_vec(),
        satisfied: outcome.plan.satisfied,
        t_star: outcome.plan.t_star,
        robustness,
        start: pf.winner.label(),
    })
}

/// The q-quantile (nearest rank) of sorted values.
fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    Some(sorted[i])
}

fn quantiles(mut v: Vec<f64>) -> serde_json::Value {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let q = |p| quantile(&v, p).map_or(serde_json::Value::Null, |x| json!(x));
    json!({"min": q(0.0), "p10": q(0.1), "median": q(0.5), "p90": q(0.9), "max": q(1.0), "count": v.len()})
}

/// What `--json` prints and `--out` writes as sweep.json: the summary and every start.
fn summary(setup: &Setup, results: &[Point], wall_ms: f64) -> serde_json::Value {
    let satisfied = results.iter().filter(|p| p.satisfied).count();
    let rows: Vec<serde_json::Value> = results
        .iter()
        .map(|p| {
            let r = if p.robustness.is_finite() { json!(p.robustness) } else { serde_json::Value::Null };
            json!({"x0": p.x0, "satisfied": p.satisfied, "t_star": p.t_star, "robustness": r, "start": p.start})
        })
        .collect();
    json!({
        "spec": setup.spec.name,
        "points": results.len(),
        "satisfied": satisfied,
        "satisfied_fraction": satisfied as f64 / results.len().max(1) as f64,
        "t_star": quantiles(results.iter().filter_map(|p| p.t_star.map(|t| t as f64)).collect()),
        "robustness": quantiles(results.iter().map(|p| p.robustness).collect()),
        "wall_ms": wall_ms,
        "results": rows,
    })
}

/// Every start as a CSV row: the state components of x0, then satisfied, t_star
/// (empty when never accepted), robustness (empty when infinite) and the winning start.
fn results_csv(setup: &Setup, results: &[Point]) -> String {
    let mut out = setup.spec.state.join(",") + ",satisfied,t_star,robustness,start\n";
    for p in results {
        let cells: Vec<String> = p.x0.iter().map(|v| v.to_string()).collect();
        let t = p.t_star.map(|t| t.to_string()).unwrap_or_default();
        let r = if p.robustness.is_finite() { p.robustness.to_string() } else { String::new() };
        out += &format!("{},{},{t},{r},{}\n", cells.join(","), p.satisfied, p.start);
    }
    out
}

/// Progress on stderr: a bar on a terminal; elsewhere (a log, CI) a line at each tenth
/// of the starts, so that a long sweep is never silent.
struct Progress {
    total: usize,
    done: AtomicUsize,
    bar: Option<indicatif::ProgressBar>,
    lines: Mutex<usize>,
}

impl Progress {
    fn new(total: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| super::plan::progress_bar(total, "starts"));
        Progress { total, done: AtomicUsize::new(0), bar, lines: Mutex::new(0) }
    }

    fn one_done(&self, started: Instant) {
        let done = self.done.fetch_add(1, Ordering::AcqRel) + 1;
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
            return;
        }
        let tenth = done * 10 / self.total.max(1);
        let mut printed = self.lines.lock().unwrap_or_else(|e| e.into_inner());
        if tenth > *printed {
            *printed = tenth;
            eprintln!("sweep: {done} of {} starts planned, {:.1} s", self.total, started.elapsed().as_secs_f64());
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

pub(crate) fn run(
    path: &Path,
    axes: &[Axis],
    json_out: bool,
    out: Option<&Path>,
    alphabet: Option<Alphabet>,
) -> Result<(), Reported> {
    let setup = setup(path, alphabet)?;
    let mut resolved: Vec<(usize, &Axis)> = Vec::new();
    for axis in axes {
        let Some(component) = setup.spec.state.iter().position(|s| *s == axis.name) else {
            eprintln!(
                "error: --x0-grid {}: the spec's state has no component `{}`; it has {}",
                axis.name,
                axis.name,
                setup.spec.state.join(", ")
            );
            return Err(Reported);
        };
        if let Some((_, first)) = resolved.iter().find(|(c, _)| *c == component) {
            // The second axis would overwrite the first at every point: the first
            // would never be planned.
            eprintln!(
                "error: --x0-grid {}: component `{}` already has an axis ({}:{}:{}); give each component one",
                axis.name, axis.name, first.lo, first.hi, first.count
            );
            return Err(Reported);
        }
        resolved.push((component, axis));
    }
    // Checked: four axes of 65 536 points multiply to 2^64, which wraps to 0.
    let total = axes.iter().try_fold(1usize, |n, a| n.checked_mul(a.count)).filter(|&n| n <= MAX_POINTS);
    let Some(_) = total else {
        let counts: Vec<String> = axes.iter().map(|a| a.count.to_string()).collect();
        eprintln!("error: --x0-grid: {} points, more than the {MAX_POINTS} a sweep plans", counts.join(" x "));
        return Err(Reported);
    };
    let points = grid(&setup, &resolved);
    let threads = setup.scenario.optimizer.threads;
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| {
        eprintln!("error: cannot start {threads} threads: {e}");
        Reported
    })?;
    let progress = Progress::new(points.len());
    let results: Result<Vec<Point>, String> = pool.install(|| {
        points
            .par_iter()
            .map(|x0| {
                let point = plan_one(&setup, x0);
                progress.one_done(started);
                point
            })
            .collect()
    });
    progress.finish();
    let results = results.map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        Reported
    })?;
    let wall_ms = started.elapsed().as_secs_f64() * 1e3;
    let satisfied = results.iter().filter(|p| p.satisfied).count();
    let t_stars = quantiles(results.iter().filter_map(|p| p.t_star.map(|t| t as f64)).collect());
    let rhos = quantiles(results.iter().map(|p| p.robustness).collect());
    if let Some(dir) = out {
        let marks: Vec<Mark<'_>> = results
            .iter()
            .map(|p| Mark {
                x: p.x0[0],
                y: p.x0.get(1).copied().unwrap_or(0.0),
                colour: if p.satisfied { "#1a9850" } else { "#d73027" },
            })
            .collect();
        let title = format!(
            "{}: {satisfied} of {} starts satisfied (green), {} not (red)",
            setup.spec.name,
            results.len(),
            results.len() - satisfied
        );
        let svg = planar_marked(&setup.program, &[], setup.dynamics.state_dim(), &title, &marks, (0, 1));
        let files = [
            (dir.join("sweep.svg"), svg.into_bytes()),
            (dir.join("sweep.csv"), results_csv(&setup, &results).into_bytes()),
            (dir.join("sweep.json"), format!("{}\n", summary(&setup, &results, wall_ms)).into_bytes()),
        ];
        super::output::write_all(&files, &[path]).map_err(|e| {
            eprintln!("error: {e}");
            Reported
        })?;
    }
    if json_out {
        let j = summary(&setup, &results, wall_ms);
        print_stdout(&format!("{j}\n"))
    } else {
        let show = |v: &serde_json::Value, key: &str| v[key].as_f64().map_or("-".to_string(), |x| format!("{x:.3}"));
        print_stdout(&format!(
            "{} sweep: {} of {} starts satisfied ({:.1}%), {:.1} s\n  t*: min {}, median {}, p90 {}, max {}\n  robustness: min {}, p10 {}, median {}, max {}\n",
            setup.spec.name,
            satisfied,
            results.len(),
            100.0 * satisfied as f64 / results.len().max(1) as f64,
            wall_ms / 1e3,
            show(&t_stars, "min"),
            show(&t_stars, "median"),
            show(&t_stars, "p90"),
            show(&t_stars, "max"),
            show(&rhos, "min"),
            show(&rhos, "p10"),
            show(&rhos, "median"),
            show(&rhos, "max"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_refuse_what_they_cannot_mean() {
        assert_eq!(parse_axis("x=-2:2:5"), Ok(Axis { name: "x".into(), lo: -2.0, hi: 2.0, count: 5 }));
        for bad in ["x", "x=1:2", "x=a:2:3", "x=2:1:3", "x=0:1:0", "x=nan:1:3", "x=0:1:1000000"] {
            assert!(parse_axis(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn quantiles_by_nearest_rank() {
        let v: Vec<f64> = (0..=10).map(f64::from).collect();
        assert_eq!((quantile(&v, 0.0), quantile(&v, 0.5), quantile(&v, 0.9)), (Some(0.0), Some(5.0), Some(9.0)));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
