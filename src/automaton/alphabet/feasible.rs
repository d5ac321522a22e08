//! Whether a set of closed regions has a common state: the question the realisability
//! oracle asks of every product of literals. Affine literals are closed half-spaces;
//! the answer is exact for them (intervals when each reads one component, else a
//! feasibility LP solved by microlp). Balls inside are convex: the LP meets them by
//! cutting planes (Kelley), and the closest point of a box answers exactly when one
//! axis-aligned ball meets intervals. A ball's outside is not convex: the product is
//! empty when the rest lies inside the ball, shown by the box of the rest's ranges or
//! by a ball inside it. Every constraint is relaxed by a small tolerance first, so a
//! product realised only on a boundary is kept: "empty" is only ever said when proved.

use std::borrow::Cow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

use microlp::{ComparisonOp, OptimizationDirection, Problem, SolveOptions, TerminationReason};

use super::shape::Affine;

/// Relative slack added to every constraint, larger than the LP's own tolerances.
const SLACK: f64 = 1e-7;
/// Cutting-plane rounds before a convex question is left undecided (kept).
const MAX_CUTS: usize = 60;

fn slack(f: &Affine) -> f64 {
    SLACK * (1.0 + f.b.abs() + f.a.iter().map(|a| a.abs()).sum::<f64>())
}

/// A ball `|rows(x)| <= radius` (or `>=` for an outside).
#[derive(Clone, Debug)]
pub struct Ball<'a> {
    /// Borrowed from the predicate's shape: a question copies no rows.
    pub rows: Cow<'a, [Affine]>,
    pub radius: f64,
}

impl Ball<'_> {
    fn slack(&self) -> f64 {
        SLACK * (1.0 + self.radius.abs() + self.rows.iter().map(slack).sum::<f64>() / SLACK)
    }

    /// The distance between two balls' centres in their common metric, where both have
    /// the same linear rows (`|A x + b|` and `|A x + c|`: then |b - c|).
    fn centres_apart(&self, other: &Ball<'_>) -> Option<f64> {
        let same =
            self.rows.len() == other.rows.len() && self.rows.iter().zip(other.rows.iter()).all(|(u, v)| u.a == v.a);
        same.then(|| self.rows.iter().zip(other.rows.iter()).map(|(u, v)| (u.b - v.b).powi(2)).sum::<f64>().sqrt())
    }

    /// Component read by each row, where each row reads one and no two the same one.
    fn axis_aligned(&self) -> Option<Vec<usize>> {
        let axes: Vec<usize> = self.rows.iter().map(Affine::single_component).collect::<Option<_>>()?;
        let mut sorted = axes.clone();
        sorted.sort_unstable();
        sorted.dedup();
        (sorted.len() == axes.len()).then_some(axes)
    }
}

/// A product of literals as regions: `f >= 0` for each half-space, balls inside and
/// outside.
#[derive(Clone, Debug, Default)]
pub struct Regions<'a> {
    pub half_spaces: Vec<Affine>,
    pub inside: Vec<Ball<'a>>,
    pub outside: Vec<Ball<'a>>,
}

impl Regions<'_> {
    /// Whether some state may lie in every region: false only when proved empty.
    pub fn may_meet(mut self, dims: usize) -> bool {
        // A one-row ball is a slab |f| <= r, two half-spaces; its outside is two
        // half-spaces too, one or the other: both branches are asked.
        for ball in std::mem::take(&mut self.inside) {
            if let [row] = &ball.rows[..] {
                let r = ball.radius;
                self.half_spaces.push(Affine { a: row.a.iter().map(|a| -a).collect(), b: r - row.b });
                self.half_spaces.push(Affine { a: row.a.clone(), b: r + row.b });
            } else {
                self.inside.push(ball);
            }
        }
        if let Some(i) = self.outside.iter().position(|b| b.rows.len() == 1) {
            let ball = self.outside.swap_remove(i);
            let row = &ball.rows[0];
            let mut above = self.clone();
            above.half_spaces.push(Affine { a: row.a.clone(), b: row.b - ball.radius });
            let mut below = self;
            below.half_spaces.push(Affine { a: row.a.iter().map(|a| -a).collect(), b: -row.b - ball.radius });
            return above.may_meet(dims) || below.may_meet(dims);
        }
        self.relax();
        self.may_meet_relaxed(dims)
    }

    /// Widens each region by its slack.
    fn relax(&mut self) {
        for f in &mut self.half_spaces {
            f.b += slack(f);
        }
        for b in &mut self.inside {
            b.radius += b.slack();
        }
        for b in &mut self.outside {
            b.radius -= b.slack();
        }
    }

    fn may_meet_relaxed(&self, dims: usize) -> bool {
        // Constant half-spaces decide themselves.
        if self.half_spaces.iter().any(|f| f.a.iter().all(|&a| a == 0.0) && f.b < 0.0) {
            return false;
        }
        if self.disjoint_balls() {
            return false;
        }
        let intervals = self.intervals(dims);
        if let Some(box_) = &intervals {
            if box_.iter().any(|(lo, hi)| lo > hi) {
                return false;
            }
        }
        let convex = match (&intervals, &self.inside[..]) {
            (Some(box_), []) => Convex::Box(box_.clone()),
            (Some(box_), [ball]) if ball.axis_aligned().is_some() => {
                if closest_in_box(ball, box_) > ball.radius {
                    return false;
                }
                Convex::Box(box_.clone())
            }
            _ => match Lp::new(self, dims).solve() {
                Verdict::Empty => return false,
                Verdict::Met(lp) | Verdict::Unknown(lp) => Convex::Lp(lp),
            },
        };
        !self.outside.iter().any(|o| self.inside_ball(o, &convex))
    }

    /// Whether two balls inside have the same linear rows and centres farther apart
    /// than their radii allow: |A x + b| <= r and |A x + c| <= s give |b - c| <= r + s
    /// by the triangle inequality, so the product is empty whatever A is. Two disks
    /// were nearly every LP of a cluttered room (clutter_6010: 385 questions, Kelley's
    /// cuts taking 26 us each where this takes a few nanoseconds).
    fn disjoint_balls(&self) -> bool {
        self.inside.iter().enumerate().any(|(i, p)| {
            self.inside[i + 1..].iter().any(|q| p.centres_apart(q).is_some_and(|apart| apart > p.radius + q.radius))
        })
    }

    /// The bounds each single-component half-space puts on its component, when every
    /// half-space is one of those.
    fn intervals(&self, dims: usize) -> Option<Vec<(f64, f64)>> {
        let mut box_ = vec![(f64::NEG_INFINITY, f64::INFINITY); dims];
        for f in &self.half_spaces {
            let Some(i) = f.single_component() else {
                if f.a.iter().all(|&a| a == 0.0) {
                    continue;
                }
                return None;
            };
            let bound = -f.b / f.a[i];
            if f.a[i] > 0.0 {
                box_[i].0 = box_[i].0.max(bound);
            } else {
                box_[i].1 = box_[i].1.min(bound);
            }
        }
        Some(box_)
    }

    /// Whether the convex part lies strictly inside the ball `outside`, so that its
    /// complement leaves nothing.
    fn inside_ball(&self, outside: &Ball<'_>, convex: &Convex<'_>) -> bool {
        // A ball inside with the same linear rows, nearer than the radii allow.
        let nested =
            self.inside.iter().any(|b| b.centres_apart(outside).is_some_and(|shift| b.radius + shift < outside.radius));
        if nested {
            return true;
        }
        // The box of the rows' ranges, inside the ball.
        let mut far = 0.0;
        for row in outside.rows.iter() {
            let Some((lo, hi)) = convex.range(row) else { return false };
            far += lo.abs().max(hi.abs()).powi(2);
        }
        far.sqrt() < outside.radius
    }
}

/// The largest distance from 0 to |row| for `x` in the box's closest point, per ball.
fn closest_in_box(ball: &Ball<'_>, box_: &[(f64, f64)]) -> f64 {
    ball.rows
        .iter()
        .map(|row| {
            let (lo, hi) = range_on_box(row, box_);
            if lo <= 0.0 && 0.0 <= hi {
                0.0
            } else {
                lo.abs().min(hi.abs()).powi(2)
            }
        })
        .sum::<f64>()
        .sqrt()
}

/// The range of an affine function over a box.
fn range_on_box(f: &Affine, box_: &[(f64, f64)]) -> (f64, f64) {
    let (mut lo, mut hi) = (f.b, f.b);
    for (a, &(l, h)) in f.a.iter().zip(box_) {
        if *a == 0.0 {
            continue;
        }
        let (x, y) = (a * l, a * h);
        lo += x.min(y);
        hi += x.max(y);
    }
    (lo, hi)
}

/// What the convex part is known as: a box, or the last LP's constraints.
enum Convex<'a> {
    Box(Vec<(f64, f64)>),
    Lp(Lp<'a>),
}

impl Convex<'_> {
    /// Bounds on `f` over the convex part (an outer bound), or None if unbounded.
    fn range(&self, f: &Affine) -> Option<(f64, f64)> {
        let (lo, hi) = match self {
            Convex::Box(b) => range_on_box(f, b),
            Convex::Lp(lp) => {
                (lp.extreme(f, OptimizationDirection::Minimize)?, lp.extreme(f, OptimizationDirection::Maximize)?)
            }
        };
        (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
    }
}

enum Verdict<'a> {
    Empty,
    Met(Lp<'a>),
    Unknown(Lp<'a>),
}

/// Half-spaces plus cutting planes of the balls inside: every cut is a valid
/// inequality (the norm lies above its tangent planes), so the LP's feasible set
/// always contains the convex part.
struct Lp<'a> {
    dims: usize,
    /// `a . x + b >= 0`.
    rows: Vec<Affine>,
    balls: Vec<Ball<'a>>,
    /// Per ball, tangent cuts `a . x + b <= t` as affines.
    cuts: Vec<Affine>,
    cut_ball: Vec<usize>,
}

impl<'a> Lp<'a> {
    fn new(regions: &Regions<'a>, dims: usize) -> Lp<'a> {
        Lp {
            dims,
            rows: regions.half_spaces.clone(),
            balls: regions.inside.clone(),
            cuts: Vec::new(),
            cut_ball: Vec::new(),
        }
    }

    /// Kelley's method on min_x max_j (|rows_j(x)| - r_j) over the half-spaces.
    fn solve(mut self) -> Verdict<'a> {
        for _ in 0..MAX_CUTS {
            let Some((x, t)) = self.minimise_violation() else {
                return Verdict::Empty;
            };
            if self.balls.is_empty() {
                return Verdict::Met(self);
            }
            // The LP's t is a lower bound on the smallest violation.
            if t > 0.0 {
                return Verdict::Empty;
            }
            let mut met = true;
            for j in 0..self.balls.len() {
                let ball = &self.balls[j];
                let v: Vec<f64> = ball.rows.iter().map(|r| r.eval(&x)).collect();
                let norm = v.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm <= ball.radius || !norm.is_finite() {
                    continue;
                }
                met = false;
                // |rows(y)| >= norm + g . (y - x) with g = sum_k v_k a_k / norm.
                let mut g = vec![0.0; self.dims];
                for (vk, row) in v.iter().zip(ball.rows.iter()) {
                    for (gi, ai) in g.iter_mut().zip(&row.a) {
                        *gi += vk / norm * ai;
                    }
                }
                let b = norm - ball.radius - g.iter().zip(&x).map(|(g, x)| g * x).sum::<f64>();
                self.cuts.push(Affine { a: g.into(), b });
                self.cut_ball.push(j);
            }
            if met {
                return Verdict::Met(self);
            }
        }
        Verdict::Unknown(self)
    }

    /// Builds the LP with objective `objective` over x (and t when there are balls).
    fn problem(
        &self,
        direction: OptimizationDirection,
        objective: Option<&Affine>,
    ) -> (Problem, Vec<microlp::Variable>, Option<microlp::Variable>) {
        let mut p = Problem::new(direction);
        let used: Vec<bool> = (0..self.dims)
            .map(|i| {
                self.rows.iter().chain(&self.cuts).any(|f| f.a[i] != 0.0) || objective.is_some_and(|f| f.a[i] != 0.0)
            })
            .collect();
        let vars: Vec<microlp::Variable> = (0..self.dims)
            .map(|i| {
                let c = objective.map_or(0.0, |f| f.a[i]);
                // Unused components are pinned, so the LP has no free direction in them.
                if used[i] {
                    p.add_var(c, (f64::NEG_INFINITY, f64::INFINITY))
                } else {
                    p.add_var(0.0, (0.0, 0.0))
                }
            })
            .collect();
        let t = (!self.balls.is_empty())
            .then(|| p.add_var(if objective.is_none() { 1.0 } else { 0.0 }, (-1.0, f64::INFINITY)));
        for f in &self.rows {
            let terms: Vec<(microlp::Variable, f64)> = terms(f, &vars);
            if !terms.is_empty() {
                p.add_constraint(terms, ComparisonOp::Ge, -f.b);
            }
        }
        for f in &self.cuts {
            let mut terms = terms(f, &vars);
            if let Some(t) = t {
                terms.push((t, -1.0));
            }
            p.add_constraint(terms, ComparisonOp::Le, -f.b);
        }
        (p, vars, t)
    }

    /// The point and the violation bound t of the current relaxation, or None if the
    /// half-spaces and cuts have no common point.
    fn minimise_violation(&self) -> Option<(Vec<f64>, f64)> {
        let (p, vars, t) = self.problem(OptimizationDirection::Minimize, None);
        match solve(&p) {
            Solved::Infeasible => None,
            Solved::Failed => Some((vec![f64::NAN; self.dims], f64::NEG_INFINITY)),
            Solved::Point(values) => {
                Some((vars.iter().map(|v| values[v.idx()]).collect(), t.map_or(-1.0, |t| values[t.idx()])))
            }
        }
    }

    /// The least or greatest value of f over the relaxation with the cuts made so far
    /// taken at t = 0 (the balls' outer polygons).
    fn extreme(&self, f: &Affine, direction: OptimizationDirection) -> Option<f64> {
        let (mut p, vars, t) = self.problem(direction, Some(f));
        if let Some(t) = t {
            p.add_constraint([(t, 1.0)], ComparisonOp::Le, 0.0);
        }
        match solve(&p) {
            Solved::Point(values) => Some(vars.iter().zip(&f.a).map(|(v, a)| a * values[v.idx()]).sum::<f64>() + f.b),
            _ => None,
        }
    }
}

fn terms(f: &Affine, vars: &[microlp::Variable]) -> Vec<(microlp::Variable, f64)> {
    f.a.iter().zip(vars).filter(|(a, _)| **a != 0.0).map(|(a, v)| (*v, *a)).collect()
}

enum Solved {
    Infeasible,
    /// Unbounded, numerical trouble or a panic inside the solver: nothing proved.
    Failed,
    Point(Vec<f64>),
}

/// Time an LP may take. These LPs have a few dozen rows and solve in microseconds,
/// but microlp's simplex can cycle on a degenerate one and has no iteration limit: a
/// random scene of tests/it/alphabet_properties.rs spun in it for over five minutes. Past
/// the budget the LP proves nothing, which keeps the letter (sound, and only ever
/// where the solver would not have answered).
const LP_TIME_BUDGET: Duration = Duration::from_secs(1);

fn solve(p: &Problem) -> Solved {
    let mut options = SolveOptions::default();
    options.time_limit = Some(LP_TIME_BUDGET);
    match catch_unwind(AssertUnwindSafe(|| p.solve_with(options))) {
        Ok(Ok(outcome)) => match outcome.solution() {
            Some(s) if outcome.termination_reason() == TerminationReason::ProvenOptimal => {
                Solved::Point(s.iter().map(|(_, v)| v).collect())
            }
            _ => Solved::Failed,
        },
        Ok(Err(microlp::Error::Infeasible)) => Solved::Infeasible,
        _ => Solved::Failed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn half(a: &[f64], b: f64) -> Affine {
        Affine { a: a.into(), b }
    }

    fn disk(cx: f64, cy: f64, r: f64) -> Ball<'static> {
        Ball { rows: vec![half(&[1.0, 0.0], -cx), half(&[0.0, 1.0], -cy)].into(), radius: r }
    }

    /// `lo <= x <= hi`, `lo' <= y <= hi'`.
    fn boxed(x: (f64, f64), y: (f64, f64)) -> Vec<Affine> {
        vec![half(&[1.0, 0.0], -x.0), half(&[-1.0, 0.0], x.1), half(&[0.0, 1.0], -y.0), half(&[0.0, -1.0], y.1)]
    }

    fn meet(half_spaces: Vec<Affine>, inside: Vec<Ball<'_>>, outside: Vec<Ball<'_>>) -> bool {
        Regions { half_spaces, inside, outside }.may_meet(2)
    }

    #[test]
    fn boxes_meet_on_a_shared_edge_but_not_across_a_gap() {
        let mut touching = boxed((0.0, 1.0), (0.0, 1.0));
        touching.extend(boxed((1.0, 2.0), (0.0, 1.0)));
        assert!(meet(touching, vec![], vec![]));
        let mut apart = boxed((0.0, 1.0), (0.0, 1.0));
        apart.extend(boxed((1.01, 2.0), (0.0, 1.0)));
        assert!(!meet(apart, vec![], vec![]));
    }

    #[test]
    fn a_triangle_of_oblique_half_planes_is_decided_by_the_lp() {
        // x + y >= 1, x <= 0.4, y <= 0.4: empty; with y <= 0.6 it is not.
        let empty = vec![half(&[1.0, 1.0], -1.0), half(&[-1.0, 0.0], 0.4), half(&[0.0, -1.0], 0.4)];
        assert!(!meet(empty, vec![], vec![]));
        let met = vec![half(&[1.0, 1.0], -1.0), half(&[-1.0, 0.0], 0.4), half(&[0.0, -1.0], 0.6)];
        assert!(meet(met, vec![], vec![]));
    }

    #[test]
    fn disk_and_box_near_the_corner() {
        // The corner (1, 1) is 0.1 * sqrt(2) ~ 0.141 from (1.1, 1.1).
        let b = || boxed((0.0, 1.0), (0.0, 1.0));
        assert!(!meet(b(), vec![disk(1.1, 1.1, 0.14)], vec![]));
        assert!(meet(b(), vec![disk(1.1, 1.1, 0.15)], vec![]));
        // The same through the LP: an oblique half-plane that cuts nothing away.
        let mut oblique = b();
        oblique.push(half(&[1.0, 1.0], 10.0));
        assert!(!meet(oblique.clone(), vec![disk(1.1, 1.1, 0.14)], vec![]));
        assert!(meet(oblique, vec![disk(1.1, 1.1, 0.15)], vec![]));
    }

    #[test]
    fn a_box_inside_a_disk_leaves_nothing_of_its_outside() {
        let b = || boxed((-0.5, 0.5), (-0.5, 0.5));
        assert!(!meet(b(), vec![], vec![disk(0.0, 0.0, 0.75)]));
        assert!(meet(b(), vec![], vec![disk(0.0, 0.0, 0.7)]));
    }

    #[test]
    fn nested_and_disjoint_disks() {
        assert!(!meet(vec![], vec![disk(0.0, 0.0, 1.0), disk(2.5, 0.0, 1.0)], vec![]));
        assert!(meet(vec![], vec![disk(0.0, 0.0, 1.0), disk(1.9, 0.0, 1.0)], vec![]));
        assert!(!meet(vec![], vec![disk(0.2, 0.0, 0.5)], vec![disk(0.0, 0.0, 1.0)]));
        assert!(meet(vec![], vec![disk(0.6, 0.0, 0.5)], vec![disk(0.0, 0.0, 1.0)]));
    }

    #[test]
    fn disks_apart_are_proved_empty_without_the_lp_and_as_the_lp_proves() {
        // Touching disks share a point (the relaxation keeps it); ellipses with the
        // same rows are disks in their own metric.
        assert!(meet(vec![], vec![disk(0.0, 0.0, 1.0), disk(2.0, 0.0, 1.0)], vec![]));
        let ellipse =
            |cx: f64| Ball { rows: vec![half(&[2.0, 0.0], -2.0 * cx), half(&[0.0, 1.0], 0.0)].into(), radius: 1.0 };
        assert!(!meet(vec![], vec![ellipse(0.0), ellipse(1.1)], vec![]));
        assert!(meet(vec![], vec![ellipse(0.0), ellipse(0.9)], vec![]));
        // Against Kelley's cuts on random pairs away from tangency.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut empty = 0;
        for _ in 0..300 {
            let (p, q) =
                (disk(next() * 4.0 - 2.0, next() * 4.0 - 2.0, next()), disk(next() * 4.0 - 2.0, next(), next()));
            let apart = ((p.rows[0].b - q.rows[0].b).powi(2) + (p.rows[1].b - q.rows[1].b).powi(2)).sqrt();
            if (apart - p.radius - q.radius).abs() < 1e-3 {
                continue;
            }
            let regions = Regions { half_spaces: vec![], inside: vec![p, q], outside: vec![] };
            let by_lp = matches!(Lp::new(&regions, 2).solve(), Verdict::Empty);
            assert_eq!(regions.disjoint_balls(), by_lp, "{regions:?}");
            empty += usize::from(by_lp);
        }
        assert!(empty > 50, "the pairs must include disjoint ones: {empty}");
    }

    #[test]
    fn a_slab_outside_is_two_half_spaces() {
        // |x - 1| >= 0.5 with 0.6 <= x <= 1.4: empty; with x <= 1.6: not.
        let slab = Ball { rows: vec![half(&[1.0, 0.0], -1.0)].into(), radius: 0.5 };
        assert!(!meet(vec![half(&[1.0, 0.0], -0.6), half(&[-1.0, 0.0], 1.4)], vec![], vec![slab.clone()]));
        assert!(meet(vec![half(&[1.0, 0.0], -0.6), half(&[-1.0, 0.0], 1.6)], vec![], vec![slab]));
    }
}
