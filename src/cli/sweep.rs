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

use super::picture::{planar_marked, Mark};
use super::plan::setup;
use super::{print_stdout, Reported};
use crate::automaton::Alphabet;
use crate::scenario::sweep::{self, SweepPoint};
use crate::scenario::Setup;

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

/// Every start as a CSV row: the state components of x0, then satisfied, t_star
/// (empty when never accepted), robustness (empty when infinite), the winning start,
/// the start's wall time and why it could not be planned (empty when it was).
fn results_csv(setup: &Setup, results: &[SweepPoint]) -> Result<Vec<u8>, csv::Error> {
    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<&str> = setup.spec.state.iter().map(String::as_str).collect();
    header.extend(["satisfied", "t_star", "robustness", "start", "wall_ms", "error"]);
    out.write_record(&header)?;
    for p in results {
        let mut row: Vec<String> = p.x0.iter().map(|v| v.to_string()).collect();
        let wall = format!("{:.3}", p.wall_ms);
        match &p.outcome {
            Ok(o) => {
                let t = o.t_star.map(|t| t.to_string()).unwrap_or_default();
                let r = if o.robustness.is_finite() { o.robustness.to_string() } else { String::new() };
                row.extend([o.satisfied.to_string(), t, r, o.start.clone(), wall, String::new()]);
            }
            Err(e) => row.extend(["false".into(), String::new(), String::new(), String::new(), wall, e.clone()]),
        }
        out.write_record(&row)?;
    }
    out.into_inner().map_err(|e| e.into_error().into())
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
    let progress = Progress::new(points.len());
    let results = sweep::plan_points(&setup, &points, threads, &|| progress.one_done(started));
    progress.finish();
    let results = results.map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        Reported
    })?;
    let wall_ms = started.elapsed().as_secs_f64() * 1e3;
    let summary = sweep::summary(&setup.spec.name, &results, wall_ms);
    let satisfied = results.iter().filter(|p| p.satisfied()).count();
    if let Some(dir) = out {
        let marks: Vec<Mark<'_>> = results
            .iter()
            .map(|p| Mark {
                x: p.x0[0],
                y: p.x0.get(1).copied().unwrap_or(0.0),
                colour: if p.satisfied() { "#1a9850" } else { "#d73027" },
            })
            .collect();
        let title = format!(
            "{}: {satisfied} of {} starts satisfied (green), {} not (red)",
            setup.spec.name,
            results.len(),
            results.len() - satisfied
        );
        let svg = planar_marked(&setup.program, &[], setup.dynamics.state_dim(), &title, &marks, (0, 1));
        let csv = results_csv(&setup, &results).map_err(|e| {
            eprintln!("error: sweep.csv: {e}");
            Reported
        })?;
        let files = [
            (dir.join("sweep.svg"), svg.into_bytes()),
            (dir.join("sweep.csv"), csv),
            (dir.join("sweep.json"), format!("{summary}\n").into_bytes()),
        ];
        super::output::write_all(&files, &[path]).map_err(|e| {
            eprintln!("error: {e}");
            Reported
        })?;
    }
    let printed = if json_out {
        print_stdout(&format!("{summary}\n"))
    } else {
        let show = |v: &serde_json::Value, key: &str| v[key].as_f64().map_or("-".to_string(), |x| format!("{x:.3}"));
        let (t_stars, rhos) = (&summary["t_star"], &summary["robustness"]);
        print_stdout(&format!(
            "{} sweep: {} of {} starts satisfied ({:.1}%), {:.1} s\n  t*: min {}, median {}, p90 {}, max {}\n  robustness: min {}, p10 {}, median {}, max {}\n",
            setup.spec.name,
            satisfied,
            results.len(),
            100.0 * satisfied as f64 / results.len().max(1) as f64,
            wall_ms / 1e3,
            show(t_stars, "min"),
            show(t_stars, "median"),
            show(t_stars, "p90"),
            show(t_stars, "max"),
            show(rhos, "min"),
            show(rhos, "p10"),
            show(rhos, "median"),
            show(rhos, "max"),
        ))
    };
    // Every start that could be planned is reported above; one that could not is an
    // error, said after them so that a long sweep loses nothing to it.
    let failed: Vec<(usize, &String)> =
        results.iter().enumerate().filter_map(|(i, p)| p.outcome.as_ref().err().map(|e| (i, e))).collect();
    if let Some((first, why)) = failed.first() {
        eprintln!(
            "error: {}: {} of {} starts could not be planned; start {first} ({:?}): {why}",
            path.display(),
            failed.len(),
            results.len(),
            results[*first].x0
        );
        return Err(Reported);
    }
    printed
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
}
