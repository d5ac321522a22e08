//! Guided starts (issue 19): initial controls that already follow an accepting path
//! of the automaton. Each path's transitions become waypoints, interior points of the
//! regions their guards ask for (from the predicates' geometry, as the realisable
//! alphabet reads it). Where the straight way between two waypoints is blocked, a
//! route around what blocks it is found (`route`); the points, spread over the
//! horizon in proportion to the distance between them, become a reference that a
//! short gradient climb on the tracking error turns into controls for any model,
//! user-defined ones included.

use microlp::{ComparisonOp, OptimizationDirection, Problem};
use petgraph::algo::astar;
use petgraph::graph::NodeIndex;
use petgraph::visit::{EdgeFiltered, EdgeRef};

use super::objective::ControlObjective;
use super::open_loop::{climb, After, Climb, Init, OpenLoopConfig};
use super::optimizer::Method;
use super::route::{Leg, Router};
use super::track::Tracker;
use crate::automaton::{Automaton, CompiledSpec, Cube, Factored, Guard, Shape, StateId};
use crate::dynamics::Dynamics;
use crate::dynamics::{rollout, Adjoint};

/// How far inside a region a waypoint is placed, at most.
const DEPTH: f64 = 0.5;
/// How far a waypoint may be from the previous one, per component (keeps unbounded
/// regions' points near the path).
const REACH: f64 = 20.0;
/// Share of the horizon the waypoints are spread over; the rest holds the last one.
const SPREAD: f64 = 0.8;
/// Updates of the tracking climb.
const TRACKING_UPDATES: usize = 300;

/// A path of the automaton: its transitions, as (from, to).
pub type Path = Vec<(StateId, StateId)>;

/// Each predicate's region, as the waypoint LP reads it.
pub fn shapes(spec: &CompiledSpec) -> Vec<Shape> {
    spec.predicates.iter().map(|p| Shape::of(&p.mu, spec.state.len())).collect()
}

/// Up to `count` distinct accepting paths from the initial state, shortest first, over
/// the transitions `usable` keeps: the shortest path to the nearest accepting state
/// through each successor of the initial state (petgraph's A* with unit costs), then
/// to each accepting state.
pub fn accepting_paths(automaton: &Automaton, count: usize, usable: &dyn Fn(StateId, StateId) -> bool) -> Vec<Path> {
    let id = |n: NodeIndex| StateId::from_index(n.index());
    let g = EdgeFiltered::from_fn(automaton.graph(), |e| usable(id(e.source()), id(e.target())));
    let accepting = |n: NodeIndex| automaton.is_accepting(id(n));
    let start = NodeIndex::new(automaton.initial().index());
    let shortest = |from: NodeIndex, to: Option<NodeIndex>| {
        astar(&g, from, |n| to.map_or(accepting(n), |t| n == t), |_| 1usize, |_| 0).map(|(_, nodes)| nodes)
    };
    let mut paths: Vec<Vec<NodeIndex>> = Vec::new();
    let mut push = |p: Vec<NodeIndex>| {
        if !paths.contains(&p) {
            paths.push(p);
        }
    };
    if let Some(p) = shortest(start, None) {
        push(p);
    }
    for e in automaton.graph().edges(start) {
        if e.target() != start && usable(id(start), id(e.target())) {
            if let Some(rest) = shortest(e.target(), None) {
                push(std::iter::once(start).chain(rest).collect());
            }
        }
    }
    for a in automaton.accepting() {
        if let Some(p) = shortest(start, Some(NodeIndex::new(a.index()))) {
            push(p);
        }
    }
    paths.sort_by_key(Vec::len);
    paths.truncate(count);
    paths.into_iter().map(|p| p.windows(2).map(|w| (id(w[0]), id(w[1]))).collect()).collect()
}

/// A point of the state space, and which of its components a region fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    /// The point.
    pub x: Vec<f64>,
    /// Per component: whether the region fixed it (the others are free).
    pub fixed: Vec<bool>,
}

/// An interior point of the product `cube`, as near `previous` as the depth allows:
/// an LP over the half-spaces of its affine literals and the inscribed octagons of its
/// disks (outside-of-ball and opaque literals are left to the planner). None when
/// the LP finds no point.
/// `shapes` are the spec's predicates' (`shapes`), classified once per spec.
pub fn interior_point(shapes: &[Shape], cube: &Cube, previous: &[f64]) -> Option<Waypoint> {
    let n = previous.len();
    // Rows `a . x + b >= depth * scale`.
    let mut rows: Vec<(Vec<f64>, f64, f64)> = Vec::new();
    for l in cube {
        match (&shapes[l.var as usize], l.positive) {
            (Shape::HalfSpace(f), positive) => {
                let sign = if positive { 1.0 } else { -1.0 };
                let a: Vec<f64> = f.a.iter().map(|v| sign * v).collect();
                let scale = a.iter().map(|v| v * v).sum::<f64>().sqrt();
                rows.push((a, sign * f.b, scale));
            }
            (Shape::Ball { rows: balls, radius, inside }, positive) if *inside == positive => {
                // A slab (one row) or an axis-aligned disk: an inscribed polygon.
                if let [row] = &balls[..] {
                    let scale = row.a.iter().map(|v| v * v).sum::<f64>().sqrt();
                    rows.push((row.a.iter().map(|v| -v).collect(), radius - row.b, scale));
                    rows.push((row.a.to_vec(), radius + row.b, scale));
                } else if let [u, v] = &balls[..] {
                    for k in 0..8 {
                        let angle = k as f64 * std::f64::consts::FRAC_PI_4;
                        let (c, s) = (angle.cos(), angle.sin());
                        // c * u(x) + s * v(x) <= r cos(pi / 8)
                        let a: Vec<f64> = u.a.iter().zip(&v.a).map(|(p, q)| -(c * p + s * q)).collect();
                        let b = radius * (std::f64::consts::PI / 8.0).cos() - (c * u.b + s * v.b);
                        let scale = a.iter().map(|x| x * x).sum::<f64>().sqrt();
                        rows.push((a, b, scale));
                    }
                }
            }
            _ => {}
        }
    }
    let fixed: Vec<bool> = (0..n).map(|i| rows.iter().any(|(a, _, _)| a[i] != 0.0)).collect();
    let mut p = Problem::new(OptimizationDirection::Maximize);
    // Depth counts ten times the L1 distance: the centre of a small box wins, and an
    // unbounded region's point sits DEPTH inside, nearest the previous point.
    let depth = p.add_var(10.0, (0.0, DEPTH));
    let xs: Vec<microlp::Variable> = (0..n)
        .map(|i| {
            if fixed[i] {
                p.add_var(0.0, (previous[i] - REACH, previous[i] + REACH))
            } else {
                p.add_var(0.0, (0.0, 0.0))
            }
        })
        .collect();
    for i in (0..n).filter(|&i| fixed[i]) {
        let d = p.add_var(-1.0, (0.0, f64::INFINITY));
        p.add_constraint([(d, 1.0), (xs[i], -1.0)], ComparisonOp::Ge, -previous[i]);
        p.add_constraint([(d, 1.0), (xs[i], 1.0)], ComparisonOp::Ge, previous[i]);
    }
    for (a, b, scale) in &rows {
        let mut terms: Vec<(microlp::Variable, f64)> =
            a.iter().zip(&xs).filter(|(v, _)| **v != 0.0).map(|(v, x)| (*x, *v)).collect();
        if terms.is_empty() {
            if *b < 0.0 {
                return None;
            }
            continue;
        }
        terms.push((depth, -scale));
        p.add_constraint(terms, ComparisonOp::Ge, -b);
    }
    let solved = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| p.solve())).ok()?.ok()?;
    let solution = solved.solution()?;
    let x = (0..n).map(|i| if fixed[i] { solution.var_value(xs[i]) } else { previous[i] }).collect();
    Some(Waypoint { x, fixed })
}

/// The waypoints of a path: for each transition that leaves its state, the interior
/// point of its guard's product nearest the previous waypoint (the first from `x0`).
/// Transitions whose guard is `true` keep the previous point.
pub fn waypoints(spec: &CompiledSpec, path: &[(StateId, StateId)], x0: &[f64]) -> Vec<Waypoint> {
    let transitions = spec.automaton.transitions();
    let shapes = shapes(spec);
    let mut previous = Waypoint { x: x0.to_vec(), fixed: vec![false; x0.len()] };
    let mut out = Vec::with_capacity(path.len());
    for &(from, to) in path {
        let Some((_, _, guard)) = transitions.iter().find(|(f, t, _)| *f == from && *t == to) else { continue };
        let distance = |w: &Waypoint| w.x.iter().zip(&previous.x).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        let best = candidate_products(spec, guard, &shapes, &previous.x)
            .iter()
            .filter_map(|c| interior_point(&shapes, c, &previous.x))
            .min_by(|a, b| distance(a).total_cmp(&distance(b)));
        let next = best.unwrap_or_else(|| previous.clone());
        out.push(next.clone());
        previous = next;
    }
    out
}

/// Products of the guard to look for a waypoint in: the whole cover, or for a factored
/// guard the product that holds at the interior point of its plain conjuncts (the
/// target region, where its other operands are "outside each obstacle") when the
/// tree holds there, then a sample of its expansion.
fn candidate_products(spec: &CompiledSpec, guard: &Guard, shapes: &[Shape], near: &[f64]) -> Vec<Cube> {
    const SAMPLE: usize = 64;
    let tree = match guard {
        Guard::Products { cover, .. } => return cover.to_vec(),
        Guard::Factored(tree) => tree,
    };
    let plain: Cube = match tree {
        Factored::Literal(l) => vec![*l],
        Factored::And(parts) => {
            parts.iter().filter_map(|p| if let Factored::Literal(l) = p { Some(*l) } else { None }).collect()
        }
        Factored::Or(_) => Vec::new(),
    };
    let mut out = Vec::with_capacity(SAMPLE + 1);
    if let Some(point) = interior_point(shapes, &plain, near) {
        let mu: Vec<f64> = spec.predicates.iter().map(|p| p.mu.eval(&point.x)).collect();
        if let Some(product) = tree.product_holding(&|i| mu[i] >= 0.0) {
            out.push(product);
        }
    }
    out.extend(tree.some_products(SAMPLE));
    out
}

/// The reference x_1..x_H the tracking climb follows: straight segments between the
/// waypoints, each reached at a time proportional to the path length so far (at least
/// one step after the one before), then the last waypoint held. Rows of n.
pub fn reference(x0: &[f64], waypoints: &[Waypoint], horizon: usize) -> Vec<f64> {
    let n = x0.len();
    let mut points = vec![x0.to_vec()];
    points.extend(waypoints.iter().map(|w| w.x.clone()));
    let lengths: Vec<f64> =
        points.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt()).collect();
    let total: f64 = lengths.iter().sum();
    let span = (horizon as f64 * SPREAD).max(waypoints.len() as f64);
    let mut times = vec![0.0];
    let mut along = 0.0;
    for (k, l) in lengths.iter().enumerate() {
        along += l;
        let share = if total > 0.0 { along / total } else { (k + 1) as f64 / lengths.len() as f64 };
        // Whole steps, so that a sample lands on each waypoint.
        let t = (share * span).round().max(times[k] + 1.0);
        times.push(t);
    }
    let mut out = Vec::with_capacity(horizon * n);
    for t in 1..=horizon {
        let t = t as f64;
        let k = times.iter().rposition(|&s| s <= t).unwrap_or(0);
        if k + 1 >= points.len() {
            out.extend_from_slice(&points[points.len() - 1]);
        } else {
            let f = (t - times[k]) / (times[k + 1] - times[k]);
            out.extend(points[k].iter().zip(&points[k + 1]).map(|(a, b)| a + f * (b - a)));
        }
    }
    out
}

/// Minus the mean squared distance of x_1..x_H to the reference, on the components
/// some waypoint fixed.
struct Tracking<'a> {
    dynamics: &'a dyn Dynamics,
    reference: Vec<f64>,
    tracked: Vec<bool>,
    xs: Vec<f64>,
    gx: Vec<f64>,
    adjoint: Adjoint,
}

impl Tracking<'_> {
    fn score(&mut self, x0: &[f64], controls: &[f64]) -> f64 {
        rollout(self.dynamics, x0, controls, &mut self.xs);
        let n = x0.len();
        let h = self.reference.len() / n.max(1);
        self.gx.resize(self.xs.len(), 0.0);
        self.gx.fill(0.0);
        let mut total = 0.0;
        for t in 1..=h {
            for i in (0..n).filter(|&i| self.tracked[i]) {
                let e = self.xs[t * n + i] - self.reference[(t - 1) * n + i];
                total += e * e;
                self.gx[t * n + i] = -2.0 * e / h as f64;
            }
        }
        -total / h as f64
    }
}

impl ControlObjective for Tracking<'_> {
    fn dynamics(&self) -> &dyn Dynamics {
        self.dynamics
    }
    fn value_gradient(&mut self, x0: &[f64], controls: &[f64], grad: &mut [f64]) -> f64 {
        let v = self.score(x0, controls);
        let xs = std::mem::take(&mut self.xs);
        self.adjoint.pull_back(self.dynamics, &xs, controls, &self.gx, grad);
        self.xs = xs;
        v
    }
    fn value(&mut self, x0: &[f64], controls: &[f64]) -> f64 {
        self.score(x0, controls)
    }
    fn last_rollout(&self) -> &[f64] {
        &self.xs
    }
}

/// Controls that follow the waypoints: iLQR on the tracking error from zero controls
/// (`track`), kept within the bounds. None when no waypoint fixes any component.
pub fn tracking_controls(
    dynamics: &dyn Dynamics,
    x0: &[f64],
    waypoints: &[Waypoint],
    config: &OpenLoopConfig,
) -> Option<Vec<f64>> {
    let n = x0.len();
    let tracked: Vec<bool> = (0..n).map(|i| waypoints.iter().any(|w| w.fixed[i])).collect();
    if !tracked.iter().any(|&t| t) {
        return None;
    }
    let reference = reference(x0, waypoints, config.horizon);
    let tracker =
        Tracker { dynamics, reference: &reference, tracked: &tracked, u_min: &config.u_min, u_max: &config.u_max };
    if let Some(controls) = tracker.solve(x0) {
        return Some(controls);
    }
    // Where iLQR fails (a Q_uu that is not positive definite: a user model whose
    // controls do not reach the tracked components), the first-order climb.
    let mut objective =
        Tracking { dynamics, reference, tracked, xs: Vec::new(), gx: Vec::new(), adjoint: Adjoint::new(dynamics) };
    let tracking = OpenLoopConfig {
        iterations: TRACKING_UPDATES,
        method: Method::Adam,
        learning_rate: 0.1,
        init: Init::Zero,
        after: After::RunAll,
        plateau_tau: None,
        ..config.clone()
    };
    let never = |_: &[f64]| false;
    let plan = climb(Climb { objective: &mut objective, post: None, escape: None, accepts: &never }, x0, &tracking);
    plan.controls.iter().all(|u| u.is_finite()).then_some(plan.controls)
}

/// The accepting paths guided starts follow (`count` at most), through transitions
/// some product of whose guard has an interior point (over independent
/// propositions, `a & b` of two disjoint boxes has none).
pub fn guide_paths(spec: &CompiledSpec, x0: &[f64], count: usize) -> Vec<Path> {
    let shapes = shapes(spec);
    // One LP search per distinct guard: a long task's counter repeats the same few
    // guards over thousands of transitions (long_6013: 27 131 transitions, 25 s of
    // LPs when each was asked on its own).
    let mut verdicts: std::collections::HashMap<&Guard, bool> = std::collections::HashMap::new();
    let mut usable: std::collections::HashSet<(StateId, StateId)> = std::collections::HashSet::new();
    for (f, t, g) in spec.automaton.transitions() {
        let ok = *verdicts.entry(g).or_insert_with(|| {
            candidate_products(spec, g, &shapes, x0).iter().any(|c| interior_point(&shapes, c, x0).is_some())
        });
        if ok {
            usable.insert((f, t));
        }
    }
    accepting_paths(&spec.automaton, count, &|f, t| usable.contains(&(f, t)))
}

/// The initial controls of the guided start along `path`, or None when it cannot be
/// built (no waypoint fixes a component, a waypoint is walled in, or the tracking
/// diverged).
pub fn guided_start(
    spec: &CompiledSpec,
    dynamics: &dyn Dynamics,
    x0: &[f64],
    path: &[(StateId, StateId)],
    config: &OpenLoopConfig,
) -> Option<Vec<f64>> {
    let points = waypoints(spec, path, x0);
    let routed = routed(spec, path, x0, &points, dynamics.position_dim())?;
    tracking_controls(dynamics, x0, &routed, config)
}

/// `points` (the waypoints of `path` from `x0`) with routes between them where the
/// straight way is blocked, over the first `positions` components that some
/// waypoint fixes (two or three; with fewer there is no way around to find). None
/// when a waypoint cannot be reached at all; a leg whose search runs out of budget
/// stays straight.
pub fn routed(
    spec: &CompiledSpec,
    path: &[(StateId, StateId)],
    x0: &[f64],
    points: &[Waypoint],
    positions: usize,
) -> Option<Vec<Waypoint>> {
    let axes: Vec<usize> = (0..positions.min(x0.len())).filter(|&i| points.iter().any(|w| w.fixed[i])).collect();
    if !(2..=3).contains(&axes.len()) || points.len() != path.len() {
        return Some(points.to_vec());
    }
    let (mut lo, mut hi) = (vec![f64::INFINITY; axes.len()], vec![f64::NEG_INFINITY; axes.len()]);
    for x in std::iter::once(x0).chain(points.iter().map(|w| w.x.as_slice())) {
        for (k, &i) in axes.iter().enumerate() {
            lo[k] = lo[k].min(x[i]);
            hi[k] = hi[k].max(x[i]);
        }
    }
    let scale = lo.iter().zip(&hi).map(|(a, b)| (b - a).powi(2)).sum::<f64>().sqrt();
    let mut router = Router::new(spec);
    let mut out = Vec::with_capacity(points.len());
    let mut previous = x0.to_vec();
    for (&(from, _), w) in path.iter().zip(points) {
        match router.leg(from, &previous, &w.x, &axes, scale) {
            Leg::Straight | Leg::Unknown => {}
            Leg::Blocked => return None,
            Leg::Route(via) => {
                let fixed: Vec<bool> = (0..x0.len()).map(|i| axes.contains(&i)).collect();
                out.extend(via.into_iter().map(|x| Waypoint { x, fixed: fixed.clone() }));
            }
        }
        out.push(w.clone());
        previous = w.x.clone();
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::builtin;
    use crate::logic::CheckOptions;

    fn spec(src: &str) -> CompiledSpec {
        crate::compile_str(src, &CheckOptions::default(), &CompileOptions::default())
            .expect("the test spec compiles")
            .remove(0)
    }

    const ORDERED: &str =
        "state x, y\npred a = x in [1, 1.4] & y in [0, 0.4]\npred b = x in [1, 1.4] & y in [1, 1.4]\n\
                           pred c = x in [-0.4, 0] & y in [1, 1.4]\nspec s = F (a & F (b & F c))\n";

    #[test]
    fn the_shortest_accepting_path_visits_the_regions_in_order() {
        let s = spec(ORDERED);
        let paths = accepting_paths(&s.automaton, 4, &|_, _| true);
        assert_eq!(paths[0].len(), 3, "{paths:?}");
        let w = waypoints(&s, &paths[0], &[0.0, 0.0]);
        let inside = |p: &[f64], x: (f64, f64), y: (f64, f64)| x.0 <= p[0] && p[0] <= x.1 && y.0 <= p[1] && p[1] <= y.1;
        assert!(inside(&w[0].x, (1.0, 1.4), (0.0, 0.4)), "{:?}", w[0]);
        assert!(inside(&w[1].x, (1.0, 1.4), (1.0, 1.4)), "{:?}", w[1]);
        assert!(inside(&w[2].x, (-0.4, 0.0), (1.0, 1.4)), "{:?}", w[2]);
    }

    #[test]
    fn a_guided_start_for_the_integrator_passes_through_the_regions_in_order() {
        let s = spec(ORDERED);
        let model = builtin("single-integrator", 0.1).expect("a built-in model");
        let config = OpenLoopConfig::paper(60, 0);
        let paths = guide_paths(&s, &[0.0, 0.0], 4);
        let start = guided_start(&s, model.as_ref(), &[0.0, 0.0], &paths[0], &config).expect("a start along the path");
        let mut xs = Vec::new();
        rollout(model.as_ref(), &[0.0, 0.0], &start, &mut xs);
        assert!(
            crate::planner::Acceptance::once(&s, Some(s.automaton.initial()), 2, &xs),
            "the start alone already satisfies the spec"
        );
    }
}
