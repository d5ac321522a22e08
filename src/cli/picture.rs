//! Pictures of plans as SVG, written directly: a planar scene (the workspace, every
//! region recognised from the spec's own preds, start and path), or time series for
//! other models (the ACC scene: v_ego, d_lead against d_follow, and u), on axes with
//! ticks at nice steps and legends of colour swatches. Boxes, circles, polylines and
//! text need no plotting library; plotters would also need a font implementation to
//! lay out its labels (font-kit with C libraries, or a font file to embed).

use std::fmt::Write as _;

use crate::logic::region::{self, Region};
use crate::logic::{Expr, NamedPred, Program};

/// A pred's region, with its name.
struct Shape {
    name: String,
    region: Region,
}

fn shape(p: &NamedPred) -> Option<Shape> {
    let atoms: Vec<(&Expr, bool)> = p.atoms.iter().map(|e| (e, true)).collect();
    Some(Shape { name: p.name.clone(), region: region::recognise(&atoms)? })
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

/// Tick positions at a "nice" step (1, 2 or 5 times a power of ten) covering
/// [lo, hi] with at most `most` ticks.
fn ticks(lo: f64, hi: f64, most: usize) -> Vec<f64> {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) || !lo.is_finite() || !hi.is_finite() {
        return vec![lo];
    }
    let raw = (hi - lo) / most.max(1) as f64;
    let power = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * power)
        .find(|&st| (hi - lo) / st <= most as f64)
        .unwrap_or(10.0 * power);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label: no trailing zeros, no "-0".
fn label(v: f64) -> String {
    let t = format!("{:.3}", v);
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

/// Light grid lines and tick labels for a plot area: `sx`/`sy` map data to pixels.
#[allow(clippy::too_many_arguments)]
fn axes(
    out: &mut String,
    area: (f64, f64, f64, f64),
    x: (f64, f64),
    y: (f64, f64),
    sx: &dyn Fn(f64) -> f64,
    sy: &dyn Fn(f64) -> f64,
    names: (&str, &str),
) {
    let (left, top, right, bottom) = area;
    for t in ticks(x.0, x.1, 8) {
        let px = sx(t);
        let _ = writeln!(out, "<line x1=\"{px:.1}\" y1=\"{top:.1}\" x2=\"{px:.1}\" y2=\"{bottom:.1}\" stroke=\"#eee\"/><text x=\"{px:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"middle\">{}</text>", bottom + 13.0, label(t));
    }
    for t in ticks(y.0, y.1, 6) {
        let py = sy(t);
        let _ = writeln!(out, "<line x1=\"{left:.1}\" y1=\"{py:.1}\" x2=\"{right:.1}\" y2=\"{py:.1}\" stroke=\"#eee\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"end\">{}</text>", left - 4.0, py + 4.0, label(t));
    }
    let _ = writeln!(
        out,
        "<rect x=\"{left:.1}\" y=\"{top:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"#999\"/>",
        right - left,
        bottom - top
    );
    let _ = writeln!(
        out,
        "<text x=\"{right:.1}\" y=\"{:.1}\" font-size=\"12\" text-anchor=\"end\">{}</text>",
        bottom + 26.0,
        escape(names.0)
    );
    if !names.1.is_empty() {
        let _ = writeln!(
            out,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\">{}</text>",
            left + 4.0,
            top + 13.0,
            escape(names.1)
        );
    }
}

/// The picture of a path x_0..x_n (rows of `n` in `states`) whose first `positions`
/// components are a position: the plane of the first two with the regions; a 3-D
/// position gets a second panel beside it, the (x, z) projection; a 1-D one (or a
/// state of one component) its components against the step.
pub(crate) fn scene(program: &Program, states: &[f64], n: usize, title: &str, positions: usize, dt: f64) -> String {
    if positions < 2 || n < 2 {
        let rows = states.len() / n.max(1);
        let columns: Vec<(&str, Vec<f64>)> = (0..n)
            .map(|i| {
                let name = program.state.get(i).map_or("x", String::as_str);
                (name, (0..rows).map(|t| states[t * n + i]).collect())
            })
            .collect();
        let panels: Vec<Panel<'_>> = columns.into_iter().map(|(name, v)| (name, vec![(name, v)])).collect();
        return series(&panels, dt, title);
    }
    if positions == 2 {
        return planar_marked(program, states, n, title, &[], (0, 1));
    }
    let left = planar_marked(program, states, n, &format!("{title} (x, y)"), &[], (0, 1));
    let right = planar_marked(program, states, n, "the same path seen in (x, z)", &[], (0, 2));
    let width = |svg: &str| -> f64 {
        svg.split("width=\"").nth(1).and_then(|w| w.split('"').next()).and_then(|w| w.parse().ok()).unwrap_or(655.0)
    };
    let (w, h) = (width(&left), 670.0);
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{h}\" viewBox=\"0 0 {} {h}\">\n{left}{}</svg>\n",
        2.0 * w,
        2.0 * w,
        right.replacen("<svg ", &format!("<svg x=\"{w}\" "), 1)
    )
}

/// A point drawn as a filled square of its colour (the sweep's map of starts).
pub(crate) struct Mark<'a> {
    pub x: f64,
    pub y: f64,
    pub colour: &'a str,
}

/// The plane of components `(i, j)`: the regions that bound both (disks in the plane
/// of the first two), the path and the marks over them; the view fits all of them.
pub(crate) fn planar_marked(
    program: &Program,
    states: &[f64],
    n: usize,
    title: &str,
    marks: &[Mark<'_>],
    (i, j): (usize, usize),
) -> String {
    let shapes: Vec<Shape> = program
        .preds
        .iter()
        .filter_map(shape)
        .filter(|s| s.region.rectangle((i, j)).is_some() || s.region.circle((i, j)).is_some())
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut extend = |x: f64, y: f64| {
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    };
    for s in &shapes {
        if let Some((x0, x1, y0, y1)) = s.region.rectangle((i, j)) {
            extend(x0, y0);
            extend(x1, y1);
        }
        if let Some((cx, cy, r)) = s.region.circle((i, j)) {
            extend(cx - r, cy - r);
            extend(cx + r, cy + r);
        }
    }
    for p in states.chunks(n) {
        extend(p[i], p[j]);
    }
    for m in marks {
        extend(m.x, m.y);
    }
    let pad = 0.1 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let (x0, y0) = (lo[0] - pad, lo[1] - pad);
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]) + 2.0 * pad;
    let (size, left, top) = (600.0, 45.0, 10.0);
    let sx = |x: f64| left + (x - x0) / span * size;
    let sy = |y: f64| top + size - (y - y0) / span * size;
    let (width, height) = (left + size + 10.0, top + size + 60.0);
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\">\n<rect width=\"{width}\" height=\"{height}\" fill=\"white\"/>\n"
    );
    let name = |k: usize| program.state.get(k).map_or("", String::as_str);
    axes(
        &mut out,
        (left, top, left + size, top + size),
        (x0, x0 + span),
        (y0, y0 + span),
        &sx,
        &sy,
        (name(i), name(j)),
    );
    for (k, Shape { name, region }) in shapes.iter().enumerate() {
        let c = colour(name, k);
        if let Some((x0, x1, y0, y1)) = region.rectangle((i, j)) {
            let _ = writeln!(
                out,
                "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.35\" stroke=\"{c}\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">{name}</text>",
                sx(x0),
                sy(y1),
                sx(x1) - sx(x0),
                sy(y0) - sy(y1),
                sx(x0) + 3.0,
                sy(y1) + 14.0
            );
        }
        if let Some((cx, cy, r)) = region.circle((i, j)) {
            let _ = writeln!(
                out,
                "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.35\" stroke=\"{c}\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">{name}</text>",
                sx(cx),
                sy(cy),
                r / span * size,
                sx(cx) - 12.0,
                sy(cy) + 4.0
            );
        }
    }
    for m in marks {
        let _ = writeln!(
            out,
            "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"8\" height=\"8\" fill=\"{}\" fill-opacity=\"0.8\"/>",
            sx(m.x) - 4.0,
            sy(m.y) - 4.0,
            m.colour
        );
    }
    let points: Vec<String> = states.chunks(n).map(|p| format!("{:.2},{:.2}", sx(p[i]), sy(p[j]))).collect();
    if !points.is_empty() {
        let _ = writeln!(
            out,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>",
            points.join(" ")
        );
    }
    for p in states.chunks(n) {
        let _ = writeln!(out, "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"2\" fill=\"black\"/>", sx(p[i]), sy(p[j]));
    }
    let screen: Vec<(f64, f64)> = states.chunks(n).map(|p| (sx(p[i]), sy(p[j]))).collect();
    arrows(&mut out, &screen);
    if let (Some(&(ax, ay)), Some(&(bx, by))) = (screen.first(), screen.last()) {
        let _ = writeln!(out, "<circle cx=\"{ax:.2}\" cy=\"{ay:.2}\" r=\"6\" fill=\"none\" stroke=\"black\" stroke-width=\"2\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">start</text>", ax + 8.0, ay - 8.0);
        if screen.len() > 1 {
            let _ = writeln!(out, "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"10\" height=\"10\" fill=\"black\"/><text x=\"{:.2}\" y=\"{:.2}\" font-size=\"13\">end</text>", bx - 5.0, by - 5.0, bx + 8.0, by + 16.0);
        }
    }
    let _ = writeln!(out, "<text x=\"5\" y=\"{}\" font-size=\"14\">{}</text>", height - 8.0, escape(title));
    out.push_str("</svg>\n");
    out
}

/// Arrowheads at six places along a path (in screen coordinates), pointing the way it
/// goes; segments too short to have a direction are skipped.
fn arrows(out: &mut String, path: &[(f64, f64)]) {
    const PLACES: usize = 6;
    if path.len() < 3 {
        return;
    }
    for j in 1..=PLACES {
        let k = (path.len() - 1) * j / (PLACES + 1);
        let ((ax, ay), (bx, by)) = (path[k], path[k + 1]);
        let (dx, dy) = (bx - ax, by - ay);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1.0 {
            continue;
        }
        let (ux, uy) = (dx / len, dy / len);
        let (mx, my) = ((ax + bx) / 2.0, (ay + by) / 2.0);
        let (tip, back, half) = ((mx + 5.0 * ux, my + 5.0 * uy), (mx - 4.0 * ux, my - 4.0 * uy), 4.0);
        let _ = writeln!(
            out,
            "<polygon points=\"{:.2},{:.2} {:.2},{:.2} {:.2},{:.2}\" fill=\"black\"/>",
            tip.0,
            tip.1,
            back.0 - half * uy,
            back.1 + half * ux,
            back.0 + half * uy,
            back.1 - half * ux
        );
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// One panel of a time-series picture: its label and its named series.
pub(crate) type Panel<'a> = (&'a str, Vec<(&'a str, Vec<f64>)>);

/// Stacked time series: each panel draws named series over time, on a time axis in
/// seconds, with a legend of colour swatches.
pub(crate) fn series(panels: &[Panel<'_>], dt: f64, title: &str) -> String {
    let (w, h, top, gap) = (800.0, 200.0, 10.0, 48.0);
    let total = top + panels.len() as f64 * (h + gap) + 24.0;
    let mut out = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{total}\" font-family=\"sans-serif\">\n<rect width=\"{w}\" height=\"{total}\" fill=\"white\"/>\n");
    let colours = ["black", "#c0392b", "#2980b9", "#27ae60"];
    for (k, (label, lines)) in panels.iter().enumerate() {
        let y_off = top + k as f64 * (h + gap);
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
        let t_end = (len.max(2) - 1) as f64 * dt;
        let st = |t: f64| left + (right - left) * t / t_end;
        let sy = |v: f64| y_off + h - (v - lo) / (hi - lo) * h;
        axes(&mut out, (left, y_off, right, y_off + h), (0.0, t_end), (lo, hi), &st, &sy, ("t (s)", ""));
        let mut x = left;
        let legend_y = y_off + h + 26.0;
        let _ = writeln!(out, "<text x=\"{x:.1}\" y=\"{legend_y:.1}\" font-size=\"13\">{}</text>", escape(label));
        x += 8.0 * label.len() as f64 + 16.0;
        for (j, (name, v)) in lines.iter().enumerate() {
            let c = colours[j % colours.len()];
            let pts: Vec<String> = v
                .iter()
                .enumerate()
                .filter(|(_, x)| x.is_finite())
                .map(|(i, &x)| format!("{:.1},{:.1}", st(i as f64 * dt), sy(x)))
                .collect();
            let _ = writeln!(
                out,
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.2\"/>",
                pts.join(" ")
            );
            let _ = writeln!(
                out,
                "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{c}\" stroke-width=\"2.5\"/><text x=\"{:.1}\" y=\"{legend_y:.1}\" font-size=\"13\">{}</text>",
                legend_y - 4.0,
                x + 18.0,
                legend_y - 4.0,
                x + 22.0,
                escape(name)
            );
            x += 22.0 + 8.0 * name.len() as f64 + 14.0;
        }
    }
    let _ = writeln!(out, "<text x=\"5\" y=\"{:.1}\" font-size=\"14\">{}</text>", total - 8.0, escape(title));
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_use_nice_steps_inside_the_range() {
        assert_eq!(ticks(0.0, 30.0, 8), vec![0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]);
        assert_eq!(ticks(-1.2, 1.3, 6), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        let t = ticks(3.25, 41.75, 6);
        assert!(t.len() <= 6 && t.first() >= Some(&3.25) && t.last() <= Some(&41.75), "{t:?}");
        assert_eq!(ticks(2.0, 2.0, 6), vec![2.0]);
        assert_eq!(label(-0.0), "0");
        assert_eq!(label(2.50), "2.5");
    }
}
