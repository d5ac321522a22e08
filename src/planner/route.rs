//! Routes for guided starts (issue 34): between two waypoints, a way that stays where
//! the automaton lets the robot wait, found on a lattice over the position components
//! by A* (the `pathfinding` crate: an implicit graph, expanded only where the search
//! goes) and shortened by pulling the string taut.
//!
//! While a guided start travels to its next waypoint the automaton sits in the path's
//! source state. A place is passable when its letter takes that state to a live state
//! (one from which acceptance is still reachable): for `F (r1 & F r2) & G !obs`,
//! outside every obstacle. The test reads the predicates themselves, so opaque ones
//! count too, sampled at the lattice's points. A route keeps a clearance from what is
//! not passable, checked on rings of points around each lattice point and along each
//! segment of the shortened route.

use std::cell::{Cell as Counter, RefCell};
use std::collections::HashMap;

use pathfinding::directed::astar::astar;
use petgraph::graph::NodeIndex;
use petgraph::visit::{Bfs, EdgeRef, Reversed, Walker};

use crate::automaton::{CompiledSpec, StateId};
use crate::logic::Tape;

/// Lattice steps across the scene's extent: in the plane, in space.
const STEPS_2D: f64 = 64.0;
const STEPS_3D: f64 = 40.0;
/// Clearances tried, in lattice steps, widest first: a route through the wider gap
/// is worth more than a shorter one that grazes a wall (a tracked start cuts its
/// corners by about a step).
const CLEARANCES: [f64; 3] = [4.0, 2.0, 1.0];
/// Lattice points the search may expand before it gives up: bounds its time (about
/// 20 ms in the plane, in release builds) whatever the scene.
const MAX_EXPANSIONS: usize = 40_000;

/// What a leg between two waypoints became.
#[derive(Clone, Debug, PartialEq)]
pub enum Leg {
    /// The straight segment keeps the clearance: no route needed.
    Straight,
    /// The points to pass through between the two ends (the ends excluded).
    Route(Vec<Vec<f64>>),
    /// No route exists on the lattice: the far end is walled in.
    Blocked,
    /// The search ran out of its budget before it could tell.
    Unknown,
}

/// Routes over the first `axes` components of the state for one spec.
pub struct Router<'a> {
    spec: &'a CompiledSpec,
    tape: Tape,
    live: Vec<bool>,
    slots: Vec<f64>,
    values: Vec<f64>,
    state: Vec<f64>,
}

impl<'a> Router<'a> {
    /// A router for `spec`; which states are live is found once, by a search back
    /// from the accepting states (petgraph's BFS on the reversed graph).
    pub fn new(spec: &'a CompiledSpec) -> Router<'a> {
        let graph = spec.automaton.graph();
        let mut live = vec![false; graph.node_count()];
        for a in spec.automaton.accepting() {
            let start = NodeIndex::new(a.index());
            for n in Bfs::new(Reversed(graph), start).iter(Reversed(graph)) {
                live[n.index()] = true;
            }
        }
        let tape = spec.tape();
        let (slots, values) = (vec![0.0; tape.slots()], vec![0.0; tape.outputs()]);
        Router { spec, tape, live, slots, values, state: vec![0.0; spec.state.len()] }
    }

    /// Whether the letter at `x` (a whole state) takes `from` to a live state.
    pub fn passable(&mut self, from: StateId, x: &[f64]) -> bool {
        self.tape.eval(x, &mut self.slots, &mut self.values);
        let values = &self.values;
        let letter = |i: usize| values[i] >= 0.0;
        let live = &self.live;
        let graph = self.spec.automaton.graph();
        graph.edges(NodeIndex::new(from.index())).any(|e| live[e.target().index()] && e.weight().holds(&letter))
    }

    /// The leg from `a` to `b` (whole states) in state `from`, over the components
    /// `axes`; `scale` is the scene's extent on them, which sets the lattice step.
    pub fn leg(&mut self, from: StateId, a: &[f64], b: &[f64], axes: &[usize], scale: f64) -> Leg {
        let mut last = Leg::Unknown;
        for clearance in CLEARANCES {
            last = self.leg_with(from, a, b, axes, scale, clearance);
            if matches!(last, Leg::Straight | Leg::Route(_)) {
                break;
            }
        }
        last
    }

    /// `leg` keeping `clearance` lattice steps from what is not passable.
    fn leg_with(&mut self, from: StateId, a: &[f64], b: &[f64], axes: &[usize], scale: f64, clearance: f64) -> Leg {
        let dims = axes.len();
        let step = scale.max(1e-9) / if dims >= 3 { STEPS_3D } else { STEPS_2D };
        let rings = ring_offsets(dims, clearance * step);
        let field = Field { router: self, from, axes, base: a.to_vec(), rings, memo: HashMap::new() };
        let field = RefCell::new(field);
        let (pa, pb): (Vec<f64>, Vec<f64>) =
            (axes.iter().map(|&i| a[i]).collect(), axes.iter().map(|&i| b[i]).collect());
        if field.borrow_mut().segment_clear(&pa, &pb, step, true) {
            return Leg::Straight;
        }
        // As far again as the scene is wide: a maze's gap may lie at its far side.
        let pad = scale;
        let lo: Vec<f64> = (0..dims).map(|k| pa[k].min(pb[k]) - pad).collect();
        let hi: Vec<f64> = (0..dims).map(|k| pa[k].max(pb[k]) + pad).collect();
        let point = |c: &Cell| -> Vec<f64> { (0..dims).map(|k| pa[k] + step * c.0[k] as f64).collect() };
        let distance = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
        let moves = moves(dims);
        let expanded = Counter::new(0usize);
        let start = Cell([0; 3]);
        let found = astar(
            &start,
            |c: &Cell| {
                expanded.set(expanded.get() + 1);
                if expanded.get() > MAX_EXPANSIONS {
                    return Vec::new();
                }
                let mut out = Vec::with_capacity(moves.len());
                for (d, cost) in &moves {
                    let next = Cell([c.0[0] + d[0], c.0[1] + d[1], c.0[2] + d[2]]);
                    let p = point(&next);
                    if p.iter().enumerate().all(|(k, v)| (lo[k]..=hi[k]).contains(v))
                        && field.borrow_mut().cell_clear(&next, &p)
                    {
                        out.push((next, *cost));
                    }
                }
                out
            },
            |c: &Cell| (1000.0 * distance(&point(c), &pb) / step) as u64,
            |c: &Cell| {
                let p = point(c);
                distance(&p, &pb) <= 1.5 * step && field.borrow_mut().segment_clear(&p, &pb, step, false)
            },
        );
        let Some((cells, _)) = found else {
            return if expanded.get() > MAX_EXPANSIONS { Leg::Unknown } else { Leg::Blocked };
        };
        let mut points: Vec<Vec<f64>> = cells.iter().map(point).collect();
        points.push(pb.clone());
        let taut = field.borrow_mut().pull_taut(&points, step);
        let whole = |p: &Vec<f64>| {
            let mut x = a.to_vec();
            for (k, &i) in axes.iter().enumerate() {
                x[i] = p[k];
            }
            x
        };
        Leg::Route(taut[1..taut.len() - 1].iter().map(whole).collect())
    }
}

/// A lattice point, as whole steps from the leg's start on each routed axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Cell([i32; 3]);

/// The lattice's moves (to the 8 or 26 neighbours) with their lengths in
/// thousandths of a step (A* needs integer costs).
fn moves(dims: usize) -> Vec<([i32; 3], u64)> {
    let range = |k: usize| if k < dims { -1..=1 } else { 0..=0 };
    let mut out = Vec::new();
    for i in range(0) {
        for j in range(1) {
            for k in range(2) {
                if (i, j, k) != (0, 0, 0) {
                    let length = ((i * i + j * j + k * k) as f64).sqrt();
                    out.push(([i, j, k], (1000.0 * length).round() as u64));
                }
            }
        }
    }
    out
}

/// The passable set of one leg, with its clearance, on the routed axes.
struct Field<'r, 'a> {
    router: &'r mut Router<'a>,
    from: StateId,
    axes: &'r [usize],
    /// The whole state the routed components are written into.
    base: Vec<f64>,
    /// Offsets from a point to the points of its clearance rings (`ring_offsets`).
    rings: Vec<Vec<f64>>,
    memo: HashMap<Cell, bool>,
}

/// The two rings a point's clearance is checked on, as offsets: the axis directions
/// and the full diagonals at the clearance, the axis directions at half of it (so that
/// a wall thinner than the clearance is not stepped over). The 3-D edge diagonals add
/// little.
fn ring_offsets(dims: usize, clearance: f64) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for (dir, _) in moves(dims) {
        let ones = dir.iter().filter(|v| **v != 0).count();
        if ones != 1 && ones != dims {
            continue;
        }
        let norm = (ones as f64).sqrt();
        let radii: &[f64] = if ones == 1 { &[1.0, 0.5] } else { &[1.0] };
        for r in radii {
            out.push((0..dims).map(|k| r * clearance * dir[k] as f64 / norm).collect());
        }
    }
    out
}

impl Field<'_, '_> {
    fn passable(&mut self, p: &[f64]) -> bool {
        let mut x = std::mem::take(&mut self.router.state);
        x.clear();
        x.extend_from_slice(&self.base);
        for (k, &i) in self.axes.iter().enumerate() {
            x[i] = p[k];
        }
        let ok = self.router.passable(self.from, &x);
        self.router.state = x;
        ok
    }

    /// `p` and the points of two rings around it (`ring_offsets`) are passable.
    fn clear(&mut self, p: &[f64]) -> bool {
        if !self.passable(p) {
            return false;
        }
        let mut q = p.to_vec();
        for k in 0..self.rings.len() {
            for (i, (qi, pi)) in q.iter_mut().zip(p).enumerate() {
                *qi = pi + self.rings[k][i];
            }
            if !self.passable(&q) {
                return false;
            }
        }
        true
    }

    fn cell_clear(&mut self, c: &Cell, p: &[f64]) -> bool {
        if let Some(&known) = self.memo.get(c) {
            return known;
        }
        let ok = self.clear(p);
        self.memo.insert(*c, ok);
        ok
    }

    /// Samples of the segment from `p` to `q`, half a step apart, are passable (with
    /// the clearance when `clearance`). The ends are not checked: the leg's start
    /// and end may sit close to what they leave or enter.
    fn segment_clear(&mut self, p: &[f64], q: &[f64], step: f64, clearance: bool) -> bool {
        let length = p.iter().zip(q).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let samples = (2.0 * length / step).ceil().max(1.0) as usize;
        let mut x = vec![0.0; p.len()];
        for s in 1..samples {
            let f = s as f64 / samples as f64;
            for k in 0..p.len() {
                x[k] = p[k] + f * (q[k] - p[k]);
            }
            let ok = if clearance { self.clear(&x) } else { self.passable(&x) };
            if !ok {
                return false;
            }
        }
        true
    }

    /// The lattice path with its corners cut: from each kept point, on to the last
    /// point the straight segment reaches with the clearance kept (the final one, the
    /// waypoint, without it).
    fn pull_taut(&mut self, points: &[Vec<f64>], step: f64) -> Vec<Vec<f64>> {
        let mut out = vec![points[0].clone()];
        let mut at = 0;
        while at + 1 < points.len() {
            let mut reach = at + 1;
            for j in at + 2..points.len() {
                let last = j + 1 == points.len();
                if self.segment_clear(&points[at], &points[j], step, !last) {
                    reach = j;
                } else {
                    break;
                }
            }
            out.push(points[reach].clone());
            at = reach;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::logic::CheckOptions;
    use crate::planner::optimizer::SplitMix64;

    enum Obstacle {
        Box([f64; 4]),
        Disk([f64; 3]),
    }

    impl Obstacle {
        fn pred(&self) -> String {
            match self {
                Obstacle::Box([x0, x1, y0, y1]) => format!("x in [{x0}, {x1}] & y in [{y0}, {y1}]"),
                Obstacle::Disk([cx, cy, r]) => format!("dist((x, y), ({cx}, {cy})) <= {r}"),
            }
        }
        /// Euclidean distance from p to the obstacle (0 inside).
        fn distance(&self, p: &[f64]) -> f64 {
            match self {
                Obstacle::Box([x0, x1, y0, y1]) => {
                    let dx = (x0 - p[0]).max(p[0] - x1).max(0.0);
                    let dy = (y0 - p[1]).max(p[1] - y1).max(0.0);
                    dx.hypot(dy)
                }
                Obstacle::Disk([cx, cy, r]) => ((p[0] - cx).hypot(p[1] - cy) - r).max(0.0),
            }
        }
    }

    fn spec_of(goal: [f64; 4], obstacles: &[Obstacle]) -> CompiledSpec {
        let mut src = String::from("state x, y\n");
        src += &format!("pred goal = x in [{}, {}] & y in [{}, {}]\n", goal[0], goal[1], goal[2], goal[3]);
        for (k, o) in obstacles.iter().enumerate() {
            src += &format!("pred o{k} = {}\n", o.pred());
        }
        let avoid: Vec<String> = (0..obstacles.len()).map(|k| format!("o{k}")).collect();
        src += &format!("spec s = F goal & G !({})\n", avoid.join(" | "));
        crate::compile_str(&src, &CheckOptions::default(), &CompileOptions::default())
            .expect("the test spec compiles")
            .remove(0)
    }

    /// Points every quarter step along the polyline a -> via.. -> b.
    fn samples(a: &[f64], via: &[Vec<f64>], b: &[f64], step: f64) -> Vec<Vec<f64>> {
        let mut all = vec![a.to_vec()];
        all.extend(via.iter().cloned());
        all.push(b.to_vec());
        let mut out = Vec::new();
        for w in all.windows(2) {
            let length = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let k = (4.0 * length / step).ceil().max(1.0) as usize;
            for s in 0..=k {
                let f = s as f64 / k as f64;
                out.push(vec![w[0][0] + f * (w[1][0] - w[0][0]), w[0][1] + f * (w[1][1] - w[0][1])]);
            }
        }
        out
    }

    /// Random scenes of boxes and disks across the way from (-1.5, -1.5) to a goal
    /// near (1.5, 1.5): every route point keeps at least half a step from every
    /// obstacle (the smallest clearance tried is one step, sampled on rings), and
    /// the route's segments touch none.
    #[test]
    fn routes_on_random_scenes_keep_clear_of_every_obstacle() {
        let mut rng = SplitMix64::new(7);
        let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let (a, b) = ([-1.5, -1.5], [1.5, 1.5]);
        let mut routed = 0;
        for _ in 0..12 {
            let mut obstacles = Vec::new();
            for k in 0..6 {
                let (cx, cy) = (uniform(-1.0, 1.0), uniform(-1.0, 1.0));
                obstacles.push(if k % 2 == 0 {
                    let (hx, hy) = (uniform(0.1, 0.4), uniform(0.1, 0.4));
                    Obstacle::Box([cx - hx, cx + hx, cy - hy, cy + hy])
                } else {
                    Obstacle::Disk([cx, cy, uniform(0.1, 0.35)])
                });
            }
            let spec = spec_of([1.3, 1.7, 1.3, 1.7], &obstacles);
            let mut router = Router::new(&spec);
            let scale = 3.0 * 2f64.sqrt();
            let step = scale / STEPS_2D;
            match router.leg(spec.automaton.initial(), &a, &b, &[0, 1], scale) {
                Leg::Straight => {
                    assert!(samples(&a, &[], &b, step).iter().all(|p| obstacles.iter().all(|o| o.distance(p) > 0.0)));
                }
                Leg::Route(via) => {
                    routed += 1;
                    for p in &via {
                        for o in &obstacles {
                            assert!(
                                o.distance(p) >= 0.5 * step,
                                "route point {p:?} is {} from an obstacle",
                                o.distance(p)
                            );
                        }
                    }
                    for p in samples(&a, &via, &b, step) {
                        assert!(
                            obstacles.iter().all(|o| o.distance(&p) > 0.0),
                            "the route crosses an obstacle at {p:?}"
                        );
                    }
                }
                other => panic!("an open scene has a route: {other:?}"),
            }
        }
        assert!(routed >= 3, "most scenes block the diagonal; {routed} of 12 needed a route");
    }

    /// A wall across the way with a gap at its far end: the straight segment is
    /// blocked, the route goes through the gap.
    #[test]
    fn a_blocked_segment_gets_a_route_through_the_gap() {
        let wall = [Obstacle::Box([-0.1, 0.1, -2.0, 1.0])];
        let spec = spec_of([1.3, 1.7, -0.2, 0.2], &wall);
        let mut router = Router::new(&spec);
        let (a, b) = ([-1.5, 0.0], [1.5, 0.0]);
        let Leg::Route(via) = router.leg(spec.automaton.initial(), &a, &b, &[0, 1], 3.0) else {
            panic!("the wall blocks the straight way");
        };
        assert!(via.iter().any(|p| p[1] > 1.0), "the route goes round the wall's end: {via:?}");
        assert!(samples(&a, &via, &b, 0.05).iter().all(|p| wall[0].distance(p) > 0.0));
    }

    /// A goal walled in on every side has no route, and the guided start along that
    /// path is skipped.
    #[test]
    fn a_walled_in_goal_has_no_route_and_no_guided_start() {
        let ring = [
            Obstacle::Box([0.8, 2.2, 0.8, 1.0]),
            Obstacle::Box([0.8, 2.2, 2.0, 2.2]),
            Obstacle::Box([0.8, 1.0, 0.8, 2.2]),
            Obstacle::Box([2.0, 2.2, 0.8, 2.2]),
        ];
        let spec = spec_of([1.3, 1.7, 1.3, 1.7], &ring);
        let mut router = Router::new(&spec);
        let (a, b) = ([-1.0, -1.0], [1.5, 1.5]);
        assert_eq!(router.leg(spec.automaton.initial(), &a, &b, &[0, 1], 3.5), Leg::Blocked);
        let model = crate::dynamics::SingleIntegrator::planar(0.1);
        let config = crate::planner::OpenLoopConfig::paper(60, 0);
        let paths = super::super::guided::guide_paths(&spec, &a, 4);
        assert!(!paths.is_empty(), "the automaton has an accepting path");
        for path in &paths {
            assert!(super::super::guided::guided_start(&spec, &model, &a, path, &config).is_none());
        }
    }
}
