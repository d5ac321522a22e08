//! Draws docs/horizon-cost.svg, the cost of one planner iteration against the horizon,
//! from the figures `cargo bench --bench baselines` left in target/criterion:
//!
//! ```sh
//! cargo bench --bench baselines && cargo run --release --example horizon_plot
//! ```
//!
//! Log-log axes; one line per objective (automaton max-plus, STL gradient exact and
//! log-sum-exp), points at H = 50, 200, 1000, 5000.

use std::fmt::Write as _;
use std::path::Path;

const SERIES: [(&str, &str); 3] =
    [("phi1_max-plus", "#1f77b4"), ("phi1_stl-gradient", "#d62728"), ("phi1_stl-gradient-lse", "#ff7f0e")];
const HORIZONS: [u32; 4] = [50, 200, 1000, 5000];

/// Criterion's mean estimate, in nanoseconds.
fn mean_ns(root: &Path, series: &str, h: u32) -> Result<f64, String> {
    let path = root.join("iteration").join(series).join(h.to_string()).join("new").join("estimates.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("{}: {e} (run `cargo bench --bench baselines` first)", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    v["mean"]["point_estimate"].as_f64().ok_or_else(|| format!("{}: no mean", path.display()))
}

fn main() -> Result<(), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/criterion");
    let mut data = Vec::new();
    for (name, colour) in SERIES {
        let points: Vec<(u32, f64)> =
            HORIZONS.iter().map(|&h| mean_ns(&root, name, h).map(|ns| (h, ns / 1e3))).collect::<Result<_, _>>()?;
        data.push((name.trim_start_matches("phi1_"), colour, points));
    }
    let (w, h, left, right, top, bottom) = (640.0, 420.0, 70.0, 170.0, 30.0, 50.0);
    let all: Vec<f64> = data.iter().flat_map(|(_, _, p)| p.iter().map(|&(_, us)| us)).collect();
    let (lo, hi) = (
        all.iter().cloned().fold(f64::INFINITY, f64::min).log10().floor(),
        all.iter().cloned().fold(0.0, f64::max).log10().ceil(),
    );
    let x =
        |hz: u32| left + ((hz as f64).log10() - 50f64.log10()) / (5000f64.log10() - 50f64.log10()) * (w - left - right);
    let y = |us: f64| top + (hi - us.log10()) / (hi - lo) * (h - top - bottom);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r#"<text x="{}" y="18" text-anchor="middle">phi1: one iteration (objective + control gradient), microseconds</text>"#,
        (w - right + left) / 2.0
    );
    for e in lo as i32..=hi as i32 {
        let yy = y(10f64.powi(e));
        let _ = writeln!(svg, r##"<line x1="{left}" y1="{yy}" x2="{}" y2="{yy}" stroke="#ddd"/>"##, w - right);
        let _ = writeln!(svg, r#"<text x="{}" y="{}" text-anchor="end">1e{e}</text>"#, left - 6.0, yy + 4.0);
    }
    for hz in HORIZONS {
        let xx = x(hz);
        let _ = writeln!(svg, r##"<line x1="{xx}" y1="{top}" x2="{xx}" y2="{}" stroke="#ddd"/>"##, h - bottom);
        let _ = writeln!(svg, r#"<text x="{xx}" y="{}" text-anchor="middle">{hz}</text>"#, h - bottom + 16.0);
    }
    let _ = writeln!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="middle">horizon H (steps)</text>"#,
        (w - right + left) / 2.0,
        h - 12.0
    );
    for (i, (name, colour, points)) in data.iter().enumerate() {
        let path: Vec<String> = points.iter().map(|&(hz, us)| format!("{:.1},{:.1}", x(hz), y(us))).collect();
        let _ =
            writeln!(svg, r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"#, path.join(" "));
        for &(hz, us) in points {
            let _ = writeln!(
                svg,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{colour}"><title>{name} H={hz}: {us:.1} us</title></circle>"#,
                x(hz),
                y(us)
            );
        }
        let ly = top + 20.0 + 18.0 * i as f64;
        let _ = writeln!(
            svg,
            r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"/>"#,
            w - right + 10.0,
            w - right + 30.0
        );
        let _ = writeln!(svg, r#"<text x="{}" y="{}">{name}</text>"#, w - right + 35.0, ly + 4.0);
    }
    svg.push_str("</svg>\n");
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/horizon-cost.svg");
    std::fs::write(&out, svg).map_err(|e| format!("{}: {e}", out.display()))?;
    for (name, _, points) in &data {
        let cells: Vec<String> = points.iter().map(|(hz, us)| format!("H={hz}: {us:.1} us")).collect();
        println!("{name}: {}", cells.join(", "));
    }
    println!("wrote {}", out.display());
    Ok(())
}
