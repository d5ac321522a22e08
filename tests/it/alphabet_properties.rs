//! Property tests of the realisable alphabet (semantics.md section 1) on random scenes
//! of boxes, half-planes, disks and slabs over two or three state components: the
//! realisable and the independent automata give the same verdict on random real
//! traces (grazing region boundaries too); every letter a state gives is in S; no
//! state satisfies an exclusion (dense sampling, and Fourier-Motzkin elimination where
//! every literal is affine); and for max-plus and max-min at m = 0, w = 0 exactly on
//! accepted traces.

use crate::common;

use common::formulas::{formula, render, F};
use proptest::prelude::*;
use specc::automaton::{Alphabet, CompileOptions, CompiledSpec, Cube};
use specc::logic::CheckOptions;
use specc::operator::MatrixOperator;
use specc::semiring::{MaxMin, MaxPlus, Semiring};

const NAMES: [&str; 3] = ["a", "b", "c"];
const COMPONENTS: [&str; 3] = ["x", "y", "z"];

/// A region of a random scene, with what a grazing sample needs to know of it.
#[derive(Clone, Debug)]
enum Region {
    Box { x: (f64, f64), y: (f64, f64) },
    HalfPlane { a: f64, b: f64, c: f64 },
    Disk { centre: Vec<f64>, r: f64 },
    Slab { axis: usize, centre: f64, w: f64 },
}

impl Region {
    fn text(&self, dims: usize) -> String {
        match self {
            Region::Box { x, y } => format!("x in [{}, {}] & y in [{}, {}]", x.0, x.1, y.0, y.1),
            Region::HalfPlane { a, b, c } => format!("{a} * x + {b} * y > {c}"),
            Region::Disk { centre, r } => {
                let n = centre.len().min(dims);
                format!(
                    "dist(({}), ({})) <= {r}",
                    COMPONENTS[..n].join(", "),
                    centre[..n].iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")
                )
            }
            Region::Slab { axis, centre, w } => format!("abs({} - {centre}) < {w}", COMPONENTS[*axis]),
        }
    }

    /// A point on the region's boundary, near `x`.
    fn graze(&self, x: &mut [f64], pick: usize) {
        match self {
            Region::Box { x: bx, y: by } => match pick % 4 {
                0 => x[0] = bx.0,
                1 => x[0] = bx.1,
                2 => x[1] = by.0,
                _ => x[1] = by.1,
            },
            Region::HalfPlane { a, b, c } if *b != 0.0 => x[1] = (c - a * x[0]) / b,
            Region::HalfPlane { a, c, .. } => x[0] = c / a,
            Region::Disk { centre, r } => {
                let n = centre.len().min(x.len());
                let d: f64 = (0..n).map(|i| (x[i] - centre[i]).powi(2)).sum::<f64>().sqrt().max(1e-9);
                for i in 0..n {
                    x[i] = centre[i] + (x[i] - centre[i]) * r / d;
                }
            }
            Region::Slab { axis, centre, w } => x[*axis] = if pick % 2 == 0 { centre - w } else { centre + w },
        }
    }
}

/// Coordinates on a grid of quarters, so that regions share edges and corners.
fn coord() -> impl Strategy<Value = f64> {
    (-8i32..=8).prop_map(|k| k as f64 / 4.0)
}

fn region(dims: usize) -> impl Strategy<Value = Region> {
    let boxed = (coord(), 1i32..8, coord(), 1i32..8)
        .prop_map(|(x0, w, y0, h)| Region::Box { x: (x0, x0 + w as f64 / 4.0), y: (y0, y0 + h as f64 / 4.0) });
    let half = (-2i32..=2, -2i32..=2, coord())
        .prop_filter("a line", |(a, b, _)| *a != 0 || *b != 0)
        .prop_map(|(a, b, c)| Region::HalfPlane { a: a as f64, b: b as f64, c });
    let disk = (prop::collection::vec(coord(), dims), 1i32..8)
        .prop_map(|(centre, r)| Region::Disk { centre, r: r as f64 / 4.0 });
    let slab =
        (0..dims, coord(), 1i32..4).prop_map(|(axis, centre, w)| Region::Slab { axis, centre, w: w as f64 / 4.0 });
    prop_oneof![3 => boxed, 2 => half, 3 => disk, 1 => slab]
}

#[derive(Clone, Debug)]
struct Scene {
    dims: usize,
    regions: Vec<Region>,
    formula: F,
}

impl Scene {
    fn source(&self) -> String {
        let mut s = format!("state {}\n", COMPONENTS[..self.dims].join(", "));
        for (name, r) in NAMES.iter().zip(&self.regions) {
            s.push_str(&format!("pred {name} = {}\n", r.text(self.dims)));
        }
        s.push_str(&format!("spec s = {}\n", render(&self.formula, &NAMES)));
        s
    }

    fn compile(&self, alphabet: Alphabet) -> CompiledSpec {
        let options = CompileOptions { alphabet, ..CompileOptions::default() };
        let src = self.source();
        specc::compile_str(&src, &CheckOptions::default(), &options).unwrap_or_else(|e| panic!("{src}: {e}")).remove(0)
    }
}

fn scene() -> impl Strategy<Value = Scene> {
    (2usize..=3).prop_flat_map(|dims| {
        (prop::collection::vec(region(dims), 3), formula(3, 3)).prop_map(move |(regions, formula)| Scene {
            dims,
            regions,
            formula,
        })
    })
}

/// A random point, and which region (and face) to move it onto the boundary of.
type Sample = (Vec<f64>, Option<(usize, usize)>);

/// A trace of states: random points, some moved onto a region's boundary.
fn states(dims: usize) -> impl Strategy<Value = Vec<Sample>> {
    let point = (prop::collection::vec(-2.5f64..2.5, dims), prop::option::weighted(0.4, (0usize..3, 0usize..4)));
    prop::collection::vec(point, 1..8)
}

fn grazed(scene: &Scene, trace: &[Sample]) -> Vec<Vec<f64>> {
    trace
        .iter()
        .map(|(x, graze)| {
            let mut x = x.clone();
            if let Some((region, pick)) = graze {
                scene.regions[*region].graze(&mut x, *pick);
            }
            x
        })
        .collect()
}

fn letter(spec: &CompiledSpec, x: &[f64]) -> Vec<bool> {
    spec.predicates.iter().map(|p| p.mu.eval(x) >= 0.0).collect()
}

fn satisfies(cube: &Cube, letter: &[bool]) -> bool {
    cube.iter().all(|l| letter[l.var as usize] == l.positive)
}

/// Whether closed half-spaces `a . x + b >= 0` have a common point, by
/// Fourier-Motzkin elimination (small systems only).
fn fourier_motzkin(mut rows: Vec<(Vec<f64>, f64)>, dims: usize) -> bool {
    for var in 0..dims {
        let (mut pos, mut neg, mut rest) = (Vec::new(), Vec::new(), Vec::new());
        for r in rows {
            if r.0[var] > 1e-12 {
                pos.push(r);
            } else if r.0[var] < -1e-12 {
                neg.push(r);
            } else {
                rest.push(r);
            }
        }
        for p in &pos {
            for n in &neg {
                let (sp, sn) = (-n.0[var], p.0[var]);
                let a: Vec<f64> = (0..dims).map(|i| sp * p.0[i] + sn * n.0[i]).collect();
                rest.push((a, sp * p.1 + sn * n.1));
            }
        }
        rows = rest;
    }
    rows.iter().all(|(_, b)| *b >= -1e-9)
}

/// The affine form of a half-space region's predicate mu, read back by sampling: the
/// values at 0 and the unit vectors give a and b, and mu counts as affine when six
/// probes spread beyond every region agree with them.
fn affine_of(spec: &CompiledSpec, i: usize, dims: usize) -> Option<(Vec<f64>, f64)> {
    let mu = |x: &[f64]| spec.predicates[i].mu.eval(x);
    let zero = vec![0.0; dims];
    let b = mu(&zero);
    let a: Vec<f64> = (0..dims)
        .map(|k| {
            let mut e = zero.clone();
            e[k] = 1.0;
            mu(&e) - b
        })
        .collect();
    // Kinks (a slab's |x - c|) lie within [-2.25, 2.25] on every axis: probes on both
    // sides of all of them, so a piecewise-affine mu cannot pass for affine.
    let probe =
        [[0.3, -1.7, 2.2], [-2.9, 0.4, 1.1], [1.9, 2.6, -0.8], [3.1, -3.3, 3.6], [-3.4, 3.2, -3.7], [3.5, 3.3, -3.2]];
    let exact = probe.iter().all(|p| {
        let v: f64 = (0..dims).map(|k| a[k] * p[k]).sum::<f64>() + b;
        (v - mu(&p[..dims])).abs() < 1e-9
    });
    exact.then_some((a, b))
}

fn weight<S: Semiring>(spec: &CompiledSpec, s: S, xs: &[Vec<f64>]) -> f64 {
    let op = MatrixOperator::new(spec, s, 0.0);
    let mut ws = op.workspace();
    let flat: Vec<f64> = xs.iter().flatten().copied().collect();
    op.weight(&op.initial_weights(), &flat, &mut ws)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn realisable_and_independent_automata_agree_on_real_traces(
        scene in scene(),
        traces in prop::collection::vec(states(3), 10),
    ) {
        let (real, independent) = (scene.compile(Alphabet::Realisable), scene.compile(Alphabet::Independent));
        prop_assert!(real.automaton.num_states() <= independent.automaton.num_states());
        for t in &traces {
            let xs: Vec<Vec<f64>> = grazed(&scene, t).into_iter().map(|mut x| { x.truncate(scene.dims); x }).collect();
            let letters: Vec<Vec<bool>> = xs.iter().map(|x| letter(&real, x)).collect();
            for l in &letters {
                prop_assert!(real.automaton.in_alphabet(&|i| l[i]), "{}: a state gives {:?}, outside S", scene.source(), l);
            }
            prop_assert_eq!(
                real.automaton.accepts(&letters),
                independent.automaton.accepts(&letters),
                "{} on {:?}", scene.source(), xs
            );
        }
    }

    #[test]
    fn no_state_satisfies_an_exclusion(scene in scene(), samples in prop::collection::vec(states(3), 40)) {
        let spec = scene.compile(Alphabet::Realisable);
        let dims = scene.dims;
        // Dense: a grid of eighths over [-3, 3]^dims, then random and grazing points.
        let mut points: Vec<Vec<f64>> = Vec::new();
        let axis: Vec<f64> = (-24..=24).map(|k| k as f64 / 8.0).collect();
        for &x in &axis {
            for &y in &axis {
                if dims == 2 {
                    points.push(vec![x, y]);
                } else {
                    for &z in axis.iter().step_by(4) {
                        points.push(vec![x, y, z]);
                    }
                }
            }
        }
        for t in &samples {
            points.extend(grazed(&scene, t).into_iter().map(|mut x| { x.truncate(dims); x }));
        }
        for e in spec.automaton.exclusions() {
            for x in &points {
                prop_assert!(!satisfies(e, &letter(&spec, x)), "{}: exclusion {:?} holds at {:?}", scene.source(), e, x);
            }
            // Every literal affine: closed half-spaces, so the system must be empty.
            let rows: Option<Vec<(Vec<f64>, f64)>> = e.iter().map(|l| {
                let (a, b) = affine_of(&spec, l.var as usize, dims)?;
                Some(if l.positive { (a, b) } else { (a.iter().map(|v| -v).collect(), -b) })
            }).collect();
            if let Some(rows) = rows {
                prop_assert!(!fourier_motzkin(rows, dims), "{}: affine exclusion {:?} has a state", scene.source(), e);
            }
        }
    }

    #[test]
    fn max_plus_and_max_min_weigh_zero_exactly_on_accepted_traces(scene in scene(), traces in prop::collection::vec(states(3), 10)) {
        let spec = scene.compile(Alphabet::Realisable);
        for t in &traces {
            // Off every boundary: there a literal and its negation both weigh 0.
            let xs: Vec<Vec<f64>> = t.iter().map(|(x, _)| x[..scene.dims].to_vec()).collect();
            if xs.iter().any(|x| spec.predicates.iter().any(|p| p.mu.eval(x) == 0.0)) {
                continue;
            }
            let letters: Vec<Vec<bool>> = xs.iter().map(|x| letter(&spec, x)).collect();
            let accepted = spec.automaton.accepts(&letters);
            for w in [weight(&spec, MaxPlus, &xs), weight(&spec, MaxMin, &xs)] {
                prop_assert_eq!(w == 0.0, accepted, "{}: w = {} on {:?}", scene.source(), w, xs);
                prop_assert!(w <= 0.0);
            }
        }
    }
}

/// A scene the oracle cannot simplify compiles to the independent automaton: here
/// every predicate reads its own component.
#[test]
fn separate_components_give_the_independent_automaton() {
    let src =
        "state x, y, z\npred a = x > 1\npred b = dist((y, z), (0, 0)) <= 1\nspec s = F (a & F b) & G !(a & b) | G a\n";
    let compile = |alphabet| {
        let options = CompileOptions { alphabet, ..CompileOptions::default() };
        specc::compile_str(src, &CheckOptions::default(), &options).unwrap().remove(0)
    };
    let (real, independent) = (compile(Alphabet::Realisable), compile(Alphabet::Independent));
    assert!(real.automaton.exclusions().is_empty());
    let text = |s: &CompiledSpec| specc::automaton::export::to_text(s).lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(text(&real), text(&independent));
}
