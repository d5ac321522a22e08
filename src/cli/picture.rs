//! Pictures of plans as SVG, written directly: a planar scene (the workspace, every
//! region recognised from the spec's own preds, start and path), or time series for
//! other models (the ACC scene: v_ego, d_lead against d_follow, and u). SVG of boxes,
//! circles and polylines needs no plotting library.

use std::fmt::Write as _;

use crate::logic::{Expr, NamedPred, Program};

/// A region recognised from a pred.
enum Shape {
    /// x in [x0, x1] and y in [y0, y1].
    Box {
        name: String,
        x0: f64,
        x1: f64,
        y0: f64,
        y1: f64,
    },
    Disk {
        name: String,
        cx: f64,
        cy: f64,
        r: f64,
    },
}

/// `x_i >= c` (true) or `x_i <= c` (false) from `x_i - c` / `c - x_i`.
fn half_plane(e: &Expr) -> Option<(usize, bool, f64)> {
    match e {
        Expr::Sub(a, b) => match (&**a, &**b) {
            (Expr::Var(i), Expr::Const(c)) => Some((*i, true, c.get())),
            (Expr::Const(c), Expr::Var(i)) => Some((*i, false, c.get())),
            _ => None,
        },
        _ => None,
    }
}

fn disk(e: &Expr) -> Option<(f64, f64, f64)> {
    let Expr::Sub(r, n) = e else { return None };
    let (Expr::Const(r), Expr::Norm(parts)) = (&**r, &**n) else { return None };
    if parts.len() != 2 {
        return None;
    }
    let mut centre = [0.0; 2];
    for (k, p) in parts.iter().enumerate() {
        match half_plane(p) {
            Some((i, true, c)) if i == k => centre[k] = c,
            _ => return None,
        }
    }
    Some((centre[0], centre[1], r.get()))
}

fn shape(p: &NamedPred) -> Option<Shape> {
    if p.atoms.len() == 1 {
        let (cx, cy, r) = disk(&p.atoms[0])?;
        return Some(Shape::Disk { name: p.name.clone(), cx, cy, r });
    }
    if p.atoms.len() != 4 {
        return None;
    }
    let mut b = [f64::NAN; 4]; // x lo, x hi, y lo, y hi
    for a in &p.atoms {
        let (i, lower, c) = half_plane(a)?;
        if i > 1 {
            return None;
        }
        b[2 * i + usize::from(!lower)] = c;
    }
    if b.iter().any(|v| v.is_nan()) {
        return None;
    }
    Some(Shape::Box { name: p.name.clone(), x0: b[0], x1: b[1], y0: b[2], y1: b[3] })
}

fn colour(name: &str, k: usize) -> &'static str {
    let lower = name.to_lowercase();
    for c in ["red", "green", "blue", "orange", "purple", "yellow", "gray"] {
        if lower.contains(c) {
            return c;
        }
    }
    ["#8e44ad", "#16a085", "#d35400", "#2c3e50", "#c0392b"][k % 5]
}

/// The planar picture: regions, the path x_0..x_n (columns 0 and 1 of `states`).
pub(crate) fn planar(program: &Program, states: &[f64], n: usize, title: &str) -> String {
    let shapes: Vec<Shape> = program.preds.iter().filter_map(shape).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut extend = |x: f64, y: f64| {
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    };
    for s in &shapes {
        match s {
            Shape::Box { x0, x1, y0, y1, .. } => {
                extend(*x0, *y0);
                extend(*x1, *y1);
            }
            Shape::Disk { cx, cy, r, .. } => {
                extend(cx - r, cy - r);
                extend(cx + r, cy + r);
            }
        }
    }
    for p in states.chunks(n) {
        extend(p[0], p[1]);
    }
    let pad = 0.1 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let (x0, y0) = (lo[0] - pad, lo[1] - pad);
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]) + 2.0 * pad;
    let size = 600.0;
    let sx = |x: f64| (x - x0) / span * size;
    let sy = |y: f64| size - (y - y0) / span * size;
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{size}\" height=\"{}\" viewBox=\"0 0 {size} {}\" font-family=\"sans-serif\">\n",
        size + 30.0,
        size + 30.0
    );
    let _ = writeln!(out, "<rect x=\"0\" y=\"0\" width=\"{size}\" height=\"{size}\" fill=\"white\" stroke=\"#999\"/>");
    for (k, s) in shapes.iter().enumerate() {
        match s {
            Shape::Box { name, x0, x1, y0, y1 } => {
                let c = colour(name, k);
                let _ = writeln!(
                    out,
                    "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.35\" stroke=\"{c}\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">{name}</text>",
                    sx(*x0),
                    sy(*y1),
                    sx(*x1) - sx(*x0),
                    sy(*y0) - sy(*y1),
                    sx(*x0) + 3.0,
                    sy(*y1) + 14.0
                );
            }
            Shape::Disk { name, cx, cy, r } => {
                let c = colour(name, k);
                let _ = writeln!(
                    out,
                    "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.35\" stroke=\"{c}\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">{name}</text>",
                    sx(*cx),
                    sy(*cy),
                    r / span * size,
                    sx(*cx) - 12.0,
                    sy(*cy) + 4.0
                );
            }
        }
    }
    let points: Vec<String> = states.chunks(n).map(|p| format!("{:.2},{:.2}", sx(p[0]), sy(p[1]))).collect();
    let _ = writeln!(out, "<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>", points.join(" "));
    for p in states.chunks(n) {
        let _ = writeln!(out, "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"2\" fill=\"black\"/>", sx(p[0]), sy(p[1]));
    }
    if let Some(p) = states.chunks(n).next() {
        let _ = writeln!(out, "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"6\" fill=\"none\" stroke=\"black\" stroke-width=\"2\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">start</text>", sx(p[0]), sy(p[1]), sx(p[0]) + 8.0, sy(p[1]) - 8.0);
    }
    let _ = writeln!(out, "<text x=\"5\" y=\"{}\" font-size=\"14\">{}</text>", size + 20.0, escape(title));
    out.push_str("</svg>\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Stacked time series: each panel draws named series over time.
pub(crate) fn series(panels: &[(&str, Vec<(&str, Vec<f64>)>)], dt: f64, title: &str) -> String {
    let (w, h, top) = (800.0, 200.0, 10.0);
    let total = top + panels.len() as f64 * (h + 30.0) + 30.0;
    let mut out = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{total}\" font-family=\"sans-serif\">\n<rect width=\"{w}\" height=\"{total}\" fill=\"white\"/>\n");
    let colours = ["black", "#c0392b", "#2980b9", "#27ae60"];
    for (k, (label, lines)) in panels.iter().enumerate() {
        let y_off = top + k as f64 * (h + 30.0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut len = 0;
        for (_, v) in lines {
            for &x in v.iter().filter(|x| x.is_finite()) {
                lo = lo.min(x);
                hi = hi.max(x);
            }
            len = len.max(v.len());
        }
        if !lo.is_finite() {
            continue;
        }
        let pad = 0.05 * (hi - lo).max(1e-9);
        let (lo, hi) = (lo - pad, hi + pad);
        let (left, right) = (60.0, w - 10.0);
        let sx = |i: usize| left + (right - left) * i as f64 / (len.max(2) - 1) as f64;
        let sy = |v: f64| y_off + h - (v - lo) / (hi - lo) * h;
        let _ = writeln!(out, "<rect x=\"{left}\" y=\"{y_off}\" width=\"{}\" height=\"{h}\" fill=\"none\" stroke=\"#999\"/>", right - left);
        let _ = writeln!(
            out,
            "<text x=\"5\" y=\"{:.1}\" font-size=\"12\">{:.3}</text><text x=\"5\" y=\"{:.1}\" font-size=\"12\">{:.3}</text>",
            y_off + 12.0,
            hi,
            y_off + h,
            lo
        );
        let mut legend = String::from(*label);
        for (j, (name, v)) in lines.iter().enumerate() {
            let c = colours[j % colours.len()];
            let pts: Vec<String> =
                v.iter().enumerate().filter(|(_, x)| x.is_finite()).map(|(i, &x)| format!("{:.1},{:.1}", sx(i), sy(x))).collect();
            let _ = writeln!(out, "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.2\"/>", pts.join(" "));
            legend.push_str(&format!("  [{c}] {name}"));
        }
        let _ = writeln!(out, "<text x=\"{left}\" y=\"{:.1}\" font-size=\"13\">{}</text>", y_off + h + 18.0, escape(&legend));
        let _ = writeln!(
            out,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\">t = {:.2} s</text>",
            right - 80.0,
            y_off + h + 18.0,
            (len.max(1) - 1) as f64 * dt
        );
    }
    let _ = writeln!(out, "<text x=\"5\" y=\"{:.1}\" font-size=\"14\">{}</text>", total - 8.0, escape(title));
    out.push_str("</svg>\n");
    out
}
