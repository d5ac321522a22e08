//! Regions that preds describe, recognised from their comparisons for pictures of
//! plans: an axis-aligned box (each component it bounds from one lower and one upper
//! half-plane, `x in [a, b]`) or a ball (`dist((x, y), (a, b)) <= r`, in any number of
//! components). A pred of any other shape has no region and is simply not drawn.

use std::collections::BTreeMap;

use super::Expr;

/// A region of the state space, in the spec's state components.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// An axis-aligned box.
    Box {
        /// `lo <= x_i <= hi` for each `(i, lo, hi)`, components in increasing order.
        bounds: Vec<(usize, f64, f64)>,
    },
    /// A closed ball.
    Ball {
        /// `(component, coordinate)` of the centre, components in increasing order.
        centre: Vec<(usize, f64)>,
        /// The ball holds the points within this distance of the centre.
        radius: f64,
    },
}

/// `x_i >= c` (true) or `x_i <= c` (false), from `x_i - c` or `c - x_i`.
fn half_plane(e: &Expr) -> Option<(usize, bool, f64)> {
    let Expr::Sub(a, b) = e else { return None };
    match (&**a, &**b) {
        (Expr::Var(i), Expr::Const(c)) => Some((*i, true, c.get())),
        (Expr::Const(c), Expr::Var(i)) => Some((*i, false, c.get())),
        _ => None,
    }
}

/// `r - norm(x_i - c_i, ...)`: the ball of radius r about c.
fn ball(e: &Expr) -> Option<Region> {
    let Expr::Sub(r, n) = e else { return None };
    let (Expr::Const(r), Expr::Norm(parts)) = (&**r, &**n) else { return None };
    let mut centre = Vec::with_capacity(parts.len());
    for p in parts.iter() {
        match half_plane(p) {
            Some((i, true, c)) if centre.last().is_none_or(|&(k, _)| k < i) => centre.push((i, c)),
            _ => return None,
        }
    }
    (!centre.is_empty() && r.get() > 0.0).then(|| Region::Ball { centre, radius: r.get() })
}

/// The region where every atom holds: `(mu, true)` holds where mu >= 0, `(mu, false)`
/// where mu < 0 (a literal's negation).
pub fn recognise(atoms: &[(&Expr, bool)]) -> Option<Region> {
    if let [(mu, true)] = atoms {
        if let Some(b) = ball(mu) {
            return Some(b);
        }
    }
    let mut sides: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    for &(mu, holds) in atoms {
        let (i, lower, c) = half_plane(mu)?;
        let side = sides.entry(i).or_insert((f64::NAN, f64::NAN));
        // mu < 0 turns x - c >= 0 (a lower bound) into x < c (an upper one).
        let slot = if lower == holds { &mut side.0 } else { &mut side.1 };
        if !slot.is_nan() {
            return None;
        }
        *slot = c;
    }
    if sides.is_empty() || sides.values().any(|(lo, hi)| lo.is_nan() || hi.is_nan() || lo > hi) {
        return None;
    }
    Some(Region::Box { bounds: sides.into_iter().map(|(i, (lo, hi))| (i, lo, hi)).collect() })
}

impl Region {
    /// The box's rectangle `(x0, x1, y0, y1)` in the plane of components (i, j), when
    /// it bounds both.
    pub fn rectangle(&self, (i, j): (usize, usize)) -> Option<(f64, f64, f64, f64)> {
        let Region::Box { bounds } = self else { return None };
        let side = |k: usize| bounds.iter().find(|b| b.0 == k).map(|b| (b.1, b.2));
        let ((x0, x1), (y0, y1)) = (side(i)?, side(j)?);
        Some((x0, x1, y0, y1))
    }

    /// The ball's circle `(cx, cy, r)` in the plane of components (i, j), when its
    /// centre has both: the disk the ball cuts in the plane through its centre.
    pub fn circle(&self, (i, j): (usize, usize)) -> Option<(f64, f64, f64)> {
        let Region::Ball { centre, radius } = self else { return None };
        let at = |k: usize| centre.iter().find(|c| c.0 == k).map(|c| c.1);
        Some((at(i)?, at(j)?, *radius))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn atoms_of(source: &str) -> Vec<Expr> {
        let program =
            crate::check_str(source, &crate::logic::CheckOptions::default()).expect("the test's source checks");
        program.preds[0].atoms.clone()
    }

    #[test]
    fn boxes_balls_and_what_is_neither() {
        let boxed = atoms_of("state x, y\npred r = x in [0, 1] & y in [-1, 2]\nspec s = F r\n");
        let atoms: Vec<(&Expr, bool)> = boxed.iter().map(|e| (e, true)).collect();
        assert_eq!(recognise(&atoms), Some(Region::Box { bounds: vec![(0, 0.0, 1.0), (1, -1.0, 2.0)] }));
        assert_eq!(recognise(&atoms).unwrap().rectangle((0, 1)), Some((0.0, 1.0, -1.0, 2.0)));
        let ball3 = atoms_of("state x, y, z\npred b = dist((x, y, z), (1, 2, 3)) <= 0.5\nspec s = F b\n");
        let region = recognise(&[(&ball3[0], true)]).unwrap();
        assert_eq!(region, Region::Ball { centre: vec![(0, 1.0), (1, 2.0), (2, 3.0)], radius: 0.5 });
        assert_eq!(region.circle((0, 2)), Some((1.0, 3.0, 0.5)));
        // x >= 0 and !(x >= 1): the box [0, 1] from a negated literal.
        let half = atoms_of("state x\npred p = x >= 0 & x >= 1\nspec s = F p\n");
        assert_eq!(
            recognise(&[(&half[0], true), (&half[1], false)]),
            Some(Region::Box { bounds: vec![(0, 0.0, 1.0)] })
        );
        for other in ["pred p = x * y >= 1", "pred p = x >= 0", "pred p = x in [0, 1] & x in [2, 3]"] {
            let atoms = atoms_of(&format!("state x, y\n{other}\nspec s = F p\n"));
            let atoms: Vec<(&Expr, bool)> = atoms.iter().map(|e| (e, true)).collect();
            assert_eq!(recognise(&atoms), None, "{other}");
        }
    }
}
