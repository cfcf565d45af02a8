//! `trajectory.svg`: the map, obstacles, zones, each agent's path coloured by
//! time, start and goal marks, final positions and collision marks.

use std::fmt::Write;

use crate::geometry::Shape;
use crate::output::EpisodeReport;
use crate::scene::Scene;

/// Most path pieces drawn per agent (each piece is one colour).
const MAX_PIECES: usize = 96;

struct Frame {
    scale: f64,
    x0: f64,
    y1: f64,
    margin: f64,
}

impl Frame {
    fn x(&self, x: f64) -> f64 {
        self.margin + (x - self.x0) * self.scale
    }
    fn y(&self, y: f64) -> f64 {
        self.margin + (self.y1 - y) * self.scale
    }
    fn len(&self, d: f64) -> f64 {
        d * self.scale
    }
}

/// Colour of time fraction `t` in [0, 1] (viridis, piecewise linear).
fn time_colour(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Renders the picture of one episode. `paths[i]` are agent i's recorded (step, x, y).
pub fn render_svg(scene: &Scene, report: &EpisodeReport, paths: &[Vec<(u64, f64, f64)>]) -> String {
    let b = scene.map.boundary;
    let scale = (1100.0 / b.width())
        .min(700.0 / b.height())
        .clamp(4.0, 120.0);
    let margin = 30.0;
    let f = Frame {
        scale,
        x0: b.min[0],
        y1: b.max[1],
        margin,
    };
    let width = 2.0 * margin + f.len(b.width());
    let legend_h = 60.0;
    let height = 2.0 * margin + f.len(b.height()) + legend_h;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.1} {height:.1}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="#fafafa" stroke="black" stroke-width="2"/>"##,
        f.x(b.min[0]),
        f.y(b.max[1]),
        f.len(b.width()),
        f.len(b.height())
    );
    for (name, z) in &scene.zones {
        let _ = writeln!(
            s,
            r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="#4a90d9" fill-opacity="0.06" stroke="#4a90d9" stroke-dasharray="4 3" stroke-width="1"/><text x="{:.2}" y="{:.2}" fill="#4a90d9" font-size="10">{}</text>"##,
            f.x(z.min[0]),
            f.y(z.max[1]),
            f.len(z.width()),
            f.len(z.height()),
            f.x(z.min[0]) + 3.0,
            f.y(z.max[1]) + 11.0,
            esc(name)
        );
    }
    for o in &scene.map.obstacles {
        match o.shape() {
            Shape::Circle { center, radius } => {
                let _ = writeln!(
                    s,
                    r##"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="#8c8c8c" stroke="#555"/>"##,
                    f.x(center[0]),
                    f.y(center[1]),
                    f.len(*radius)
                );
            }
            shape => {
                let pts: Vec<String> = shape
                    .polygon_vertices()
                    .unwrap_or_default()
                    .iter()
                    .map(|p| format!("{:.2},{:.2}", f.x(p.x), f.y(p.y)))
                    .collect();
                let _ = writeln!(
                    s,
                    r##"<polygon points="{}" fill="#8c8c8c" stroke="#555"/>"##,
                    pts.join(" ")
                );
            }
        }
    }
    let total = report.steps.max(1) as f64;
    for (i, path) in paths.iter().enumerate() {
        if path.len() < 2 {
            continue;
        }
        let piece = path.len().div_ceil(MAX_PIECES).max(1);
        let mut k = 0;
        while k + 1 < path.len() {
            let end = (k + piece).min(path.len() - 1);
            let pts: Vec<String> = path[k..=end]
                .iter()
                .map(|&(_, x, y)| format!("{:.2},{:.2}", f.x(x), f.y(y)))
                .collect();
            let mid = path[(k + end) / 2].0 as f64 / total;
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{:.2}" stroke-linecap="round" stroke-linejoin="round" data-agent="{i}"/>"#,
                pts.join(" "),
                time_colour(mid),
                (f.len(0.06)).max(1.5)
            );
            k = end;
        }
    }
    for a in &scene.agents {
        let r = f.len(a.spec.radius);
        let (sx, sy) = (f.x(a.start.x), f.y(a.start.y));
        let g = a.spec.goal.position;
        let (gx, gy) = (f.x(g[0]), f.y(g[1]));
        let arm = r.max(4.0) * 0.7;
        let _ = writeln!(
            s,
            r##"<circle cx="{sx:.2}" cy="{sy:.2}" r="{r:.2}" fill="none" stroke="#222" stroke-width="1.5"/><text x="{:.2}" y="{:.2}" fill="#222">{}</text>"##,
            sx + r + 2.0,
            sy - r - 2.0,
            esc(&a.spec.name)
        );
        let _ = writeln!(
            s,
            r##"<path d="M{:.2},{:.2}L{:.2},{:.2}M{:.2},{:.2}L{:.2},{:.2}" stroke="#222" stroke-width="2"/><text x="{:.2}" y="{:.2}" fill="#555" font-size="10">goal {}</text>"##,
            gx - arm,
            gy - arm,
            gx + arm,
            gy + arm,
            gx - arm,
            gy + arm,
            gx + arm,
            gy - arm,
            gx + arm + 2.0,
            gy + arm + 10.0,
            esc(&a.spec.name)
        );
        if let Some(&(_, x, y)) = paths.get(a.spec.id.0).and_then(|p| p.last()) {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" fill="#222" fill-opacity="0.25" stroke="#222" stroke-width="1"/>"##,
                f.x(x),
                f.y(y)
            );
        }
    }
    for e in report.events.iter().filter(|e| e.kind.is_collision()) {
        let (x, y) = (f.x(e.position[0]), f.y(e.position[1]));
        let _ = writeln!(
            s,
            r##"<g class="collision"><circle cx="{x:.2}" cy="{y:.2}" r="8" fill="none" stroke="#d62728" stroke-width="2.5"/><path d="M{:.2},{:.2}L{:.2},{:.2}M{:.2},{:.2}L{:.2},{:.2}" stroke="#d62728" stroke-width="2.5"/></g>"##,
            x - 5.0,
            y - 5.0,
            x + 5.0,
            y + 5.0,
            x - 5.0,
            y + 5.0,
            x + 5.0,
            y - 5.0
        );
    }
    // Legend: time colour bar and the episode line.
    let ly = height - legend_h + 10.0;
    let bar_w = 200.0;
    for k in 0..40 {
        let _ = writeln!(
            s,
            r#"<rect x="{:.2}" y="{ly:.2}" width="{:.2}" height="10" fill="{}"/>"#,
            margin + bar_w * k as f64 / 40.0,
            bar_w / 40.0 + 0.5,
            time_colour(k as f64 / 39.0)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{margin:.2}" y="{:.2}">0 s</text><text x="{:.2}" y="{:.2}" text-anchor="end">{:.1} s</text>"#,
        ly + 24.0,
        margin + bar_w,
        ly + 24.0,
        report.time
    );
    let collisions = report
        .events
        .iter()
        .filter(|e| e.kind.is_collision())
        .count();
    let _ = writeln!(
        s,
        r#"<text x="{:.2}" y="{:.2}">{} - {} steps, end: {}, collisions: {collisions}</text>"#,
        margin + bar_w + 20.0,
        ly + 9.0,
        esc(&report.scene),
        report.steps,
        report.end_reason.name()
    );
    s.push_str("</svg>\n");
    s
}
