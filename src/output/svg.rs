//! `trajectory.svg`: the map, obstacles and zones, then one colour per agent (tab10 by
//! agent index, then lighter tab20 shades, then spread hues): its path (simplified to
//! what a pixel shows), dots at fixed time intervals along it (where an agent slowed or
//! waited they crowd), a larger ring every fifth dot, arrowheads for its direction, its
//! start circle, goal cross and final position; collision marks; a legend.

use std::fmt::Write;

use crate::geometry::Shape;
use crate::output::replay::{FrameSource, for_each_path, path_steps};
use crate::output::{EpisodeReport, escape_markup};
use crate::scene::Scene;

/// Agents listed one by one in the legend (and named on the map) up to this many.
const LEGEND_AGENTS: usize = 12;
/// Most time dots in the whole picture: beyond, the interval grows (2 s, 5 s, 10 s, ...).
const MAX_DOTS: usize = 6000;
/// Path points within this distance of the simplified line are dropped (px).
const SIMPLIFY_PX: f64 = 0.35;
/// Candidate intervals between time dots (s).
const INTERVALS: [f64; 12] = [
    1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0, 600.0, 1800.0, 3600.0,
];
const RED: &str = "#d62728";

const TAB10: [[u8; 3]; 10] = [
    [0x1f, 0x77, 0xb4],
    [0xff, 0x7f, 0x0e],
    [0x2c, 0xa0, 0x2c],
    [0xd6, 0x27, 0x28],
    [0x94, 0x67, 0xbd],
    [0x8c, 0x56, 0x4b],
    [0xe3, 0x77, 0xc2],
    [0x7f, 0x7f, 0x7f],
    [0xbc, 0xbd, 0x22],
    [0x17, 0xbe, 0xcf],
];
const TAB20_LIGHT: [[u8; 3]; 10] = [
    [0xae, 0xc7, 0xe8],
    [0xff, 0xbb, 0x78],
    [0x98, 0xdf, 0x8a],
    [0xff, 0x98, 0x96],
    [0xc5, 0xb0, 0xd5],
    [0xc4, 0x9c, 0x94],
    [0xf7, 0xb6, 0xd2],
    [0xc7, 0xc7, 0xc7],
    [0xdb, 0xdb, 0x8d],
    [0x9e, 0xda, 0xe5],
];

/// Agent `i`'s colour: distinct for every agent (tab10, tab20's light shades, then hues
/// spread by the golden angle with varying lightness).
pub(super) fn agent_rgb(i: usize) -> [u8; 3] {
    match i {
        0..10 => TAB10[i],
        10..20 => TAB20_LIGHT[i - 10],
        _ => {
            let k = i - 20;
            let h = (k as f64 * 137.507_764) % 360.0;
            let l = [0.42, 0.55, 0.34][(k / 7) % 3];
            hsl(h, 0.7, l)
        }
    }
}

fn hsl(h: f64, s: f64, l: f64) -> [u8; 3] {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    [r, g, b].map(|v| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8)
}

pub(super) fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn darker(c: [u8; 3]) -> [u8; 3] {
    c.map(|v| (v as f64 * 0.6).round() as u8)
}

pub(super) struct Frame {
    pub(super) scale: f64,
    pub(super) x0: f64,
    pub(super) y1: f64,
    pub(super) margin: f64,
}

impl Frame {
    /// The frame of `scene`'s map: at most 1100 x 700 px, 4-120 px per metre, 30 px margin.
    pub(super) fn of_map(scene: &Scene) -> Frame {
        let b = scene.map.boundary;
        Frame {
            scale: (1100.0 / b.width())
                .min(700.0 / b.height())
                .clamp(4.0, 120.0),
            x0: b.min[0],
            y1: b.max[1],
            margin: 30.0,
        }
    }
    pub(super) fn x(&self, x: f64) -> f64 {
        self.margin + (x - self.x0) * self.scale
    }
    pub(super) fn y(&self, y: f64) -> f64 {
        self.margin + (self.y1 - y) * self.scale
    }
    pub(super) fn len(&self, d: f64) -> f64 {
        d * self.scale
    }
}

/// Indices of the points of `pts` a line through them keeps within `tol` (Douglas-Peucker,
/// first and last always kept).
pub(super) fn simplify(pts: &[(f64, f64)], tol: f64) -> Vec<usize> {
    let n = pts.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        let (p, q) = (pts[a], pts[b]);
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let len = dx.hypot(dy);
        let dist = |r: (f64, f64)| {
            if len < 1e-12 {
                (r.0 - p.0).hypot(r.1 - p.1)
            } else {
                ((r.0 - p.0) * dy - (r.1 - p.1) * dx).abs() / len
            }
        };
        let far = (a + 1..b)
            .map(|k| (dist(pts[k]), k))
            .max_by(|u, v| u.0.total_cmp(&v.0));
        if let Some((d, k)) = far
            && d > tol
        {
            keep[k] = true;
            stack.push((a, k));
            stack.push((k, b));
        }
    }
    (0..n).filter(|&k| keep[k]).collect()
}

/// The smallest interval (s) of [`INTERVALS`] that gives at most [`MAX_DOTS`] dots.
fn dot_interval(total_seconds: f64) -> f64 {
    INTERVALS
        .into_iter()
        .find(|i| total_seconds / i <= MAX_DOTS as f64)
        .unwrap_or(INTERVALS[INTERVALS.len() - 1])
}

fn seconds(s: f64) -> String {
    if s >= 60.0 && s % 60.0 == 0.0 {
        format!("{} min", s / 60.0)
    } else {
        format!("{s} s")
    }
}

/// Arrowheads at fractions `at` of the (simplified, pixel) path's length.
fn arrows(pts: &[(f64, f64)], at: &[f64], size: f64) -> String {
    let seg: Vec<f64> = pts
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .collect();
    let total: f64 = seg.iter().sum();
    let mut d = String::new();
    if total < 4.0 * size {
        return d;
    }
    for &frac in at {
        // The segment holding that length, and how far along it.
        let (mut k, mut left) = (0, frac * total);
        while k + 1 < seg.len() && (left > seg[k] || seg[k] < 1e-9) {
            left -= seg[k];
            k += 1;
        }
        if seg[k] < 1e-9 {
            continue;
        }
        let left = left.min(seg[k]);
        let (p, q) = (pts[k], pts[k + 1]);
        let (ux, uy) = ((q.0 - p.0) / seg[k], (q.1 - p.1) / seg[k]);
        let t = left / seg[k];
        let (cx, cy) = (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t);
        let tip = (cx + ux * size * 0.6, cy + uy * size * 0.6);
        let back = (cx - ux * size * 0.6, cy - uy * size * 0.6);
        let w = size * 0.5;
        let _ = write!(
            d,
            "M{:.1} {:.1}L{:.1} {:.1}L{:.1} {:.1}Z",
            tip.0,
            tip.1,
            back.0 - uy * w,
            back.1 + ux * w,
            back.0 + uy * w,
            back.1 - ux * w
        );
    }
    d
}

/// The boundary, the zones and the obstacles.
pub(super) fn draw_map(s: &mut String, scene: &Scene, f: &Frame) {
    let b = scene.map.boundary;
    let _ = writeln!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#fafafa" stroke="black" stroke-width="2"/>"##,
        f.x(b.min[0]),
        f.y(b.max[1]),
        f.len(b.width()),
        f.len(b.height())
    );
    for (name, z) in &scene.zones {
        let _ = writeln!(
            s,
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#4a90d9" fill-opacity="0.06" stroke="#4a90d9" stroke-dasharray="4 3" stroke-width="1"/><text x="{:.1}" y="{:.1}" fill="#4a90d9" font-size="10">{}</text>"##,
            f.x(z.min[0]),
            f.y(z.max[1]),
            f.len(z.width()),
            f.len(z.height()),
            f.x(z.min[0]) + 3.0,
            f.y(z.max[1]) + 11.0,
            escape_markup(name)
        );
    }
    for o in scene.map.obstacles() {
        match o.shape() {
            Shape::Circle { center, radius } => {
                let _ = writeln!(
                    s,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#8c8c8c" stroke="#555"/>"##,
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
                    .map(|p| format!("{:.1},{:.1}", f.x(p.x), f.y(p.y)))
                    .collect();
                let _ = writeln!(
                    s,
                    r##"<polygon points="{}" fill="#8c8c8c" stroke="#555"/>"##,
                    pts.join(" ")
                );
            }
        }
    }
}

/// Renders the picture of one episode from its frames (every agent's path: where it was
/// present, and where it was removed).
pub fn render_svg(
    scene: &Scene,
    report: &EpisodeReport,
    frames: &dyn FrameSource,
) -> std::io::Result<String> {
    let b = scene.map.boundary;
    let f = Frame::of_map(scene);
    let margin = f.margin;
    let n = scene.agents.len();
    let dt = report.dt.max(1e-9);
    let width = 2.0 * margin + f.len(b.width());
    let map_bottom = margin + f.len(b.height());
    // Legend layout: two text lines, then the agents (name swatches flowing in rows).
    let listed = n <= LEGEND_AGENTS;
    let mut entries: Vec<(f64, f64, usize)> = Vec::new();
    let (mut lx, mut ly) = (margin, map_bottom + 58.0);
    if listed {
        for (i, a) in scene.agents.iter().enumerate() {
            let w = 34.0 + 7.0 * (a.spec.name.chars().count() + a.planner_type().len() + 3) as f64;
            if lx + w > width - margin && lx > margin {
                (lx, ly) = (margin, ly + 18.0);
            }
            entries.push((lx, ly, i));
            lx += w + 12.0;
        }
    }
    let height = if listed { ly + 16.0 } else { map_bottom + 56.0 };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.1} {height:.1}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    draw_map(&mut s, scene, &f);
    let line_w = f.len(0.06).clamp(1.5, 4.0);
    let total_s = path_steps(frames)? as f64 * dt;
    let interval = dot_interval(total_s);
    let every = ((interval / dt).round() as u64).max(1);
    let label_rings = n <= 6;
    let arrow_at: &[f64] = if listed { &[0.2, 0.5, 0.8] } else { &[0.5] };
    let arrow_size = (line_w * 3.5).max(7.0);
    // Paths first (all under every mark), then each agent's marks.
    for_each_path(frames, |i, path| {
        if path.len() < 2 {
            return;
        }
        let px: Vec<(f64, f64)> = path.iter().map(|&(_, x, y)| (f.x(x), f.y(y))).collect();
        let kept: Vec<(f64, f64)> = simplify(&px, SIMPLIFY_PX)
            .into_iter()
            .map(|k| px[k])
            .collect();
        let pts: Vec<String> = kept
            .iter()
            .map(|p| format!("{:.1},{:.1}", p.0, p.1))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{line_w:.2}" stroke-linecap="round" stroke-linejoin="round" stroke-opacity="0.85" data-agent="{i}"/>"#,
            pts.join(" "),
            hex(agent_rgb(i)),
        );
        let d = arrows(&kept, arrow_at, arrow_size);
        if !d.is_empty() {
            let _ = writeln!(
                s,
                r#"<path class="arrow" d="{d}" fill="{}" data-agent="{i}"/>"#,
                hex(agent_rgb(i))
            );
        }
    })?;
    let mut last: Vec<Option<(f64, f64)>> = vec![None; n];
    for_each_path(frames, |i, path| {
        if let (Some(l), Some(&(_, x, y))) = (last.get_mut(i), path.last()) {
            *l = Some((x, y));
        }
        let c = agent_rgb(i);
        let marks: Vec<(u64, f64, f64)> = path
            .iter()
            .filter(|p| p.0 > 0 && p.0 % every == 0)
            .map(|&(k, x, y)| (k, f.x(x), f.y(y)))
            .collect();
        let (mut dots, mut rings) = (String::new(), String::new());
        for (k, x, y) in &marks {
            let to = if k % (5 * every) == 0 {
                &mut rings
            } else {
                &mut dots
            };
            let _ = write!(to, "M{x:.1} {y:.1}h0");
        }
        let dark = hex(darker(c));
        // Dots: round caps of empty segments; rings: a wide dark dot under a white one.
        for (class, d, colour, w) in [
            ("time", &dots, dark.as_str(), line_w * 1.9),
            ("time5", &rings, dark.as_str(), line_w * 3.4),
            ("time5-in", &rings, "white", line_w * 1.8),
        ] {
            if !d.is_empty() {
                let _ = write!(
                    s,
                    r#"<path class="{class}" d="{d}" stroke="{colour}" stroke-width="{w:.1}" stroke-linecap="round" data-agent="{i}"/>"#
                );
            }
        }
        if label_rings {
            for (k, x, y) in marks.iter().filter(|m| m.0 % (5 * every) == 0) {
                let _ = write!(
                    s,
                    r##"<text x="{:.1}" y="{:.1}" font-size="9" fill="#444">{}</text>"##,
                    x + line_w * 1.7 + 2.0,
                    y - line_w * 1.7 - 1.0,
                    seconds((*k as f64 * dt * 10.0).round() / 10.0)
                );
            }
        }
        if !marks.is_empty() {
            s.push('\n');
        }
    })?;
    for a in &scene.agents {
        let i = a.spec.id.0;
        let c = hex(agent_rgb(i));
        let r = f.len(a.spec.radius).max(2.0);
        let (sx, sy) = (f.x(a.start.x), f.y(a.start.y));
        let g = a.spec.goal.position;
        let (gx, gy) = (f.x(g[0]), f.y(g[1]));
        let arm = r.clamp(3.0, 8.0) * 0.8;
        let _ = write!(
            s,
            r#"<g data-agent="{i}"><title>{}</title><circle class="start" cx="{sx:.1}" cy="{sy:.1}" r="{r:.1}" fill="white" fill-opacity="0.6" stroke="{c}" stroke-width="1.5"/><path class="goal" d="M{:.1},{:.1}l{:.1},{:.1}m0,{:.1}l{:.1},{:.1}" stroke="{c}" stroke-width="2"/>"#,
            escape_markup(&a.spec.name),
            gx - arm,
            gy - arm,
            2.0 * arm,
            2.0 * arm,
            -2.0 * arm,
            -2.0 * arm,
            2.0 * arm
        );
        if let Some((x, y)) = last.get(i).copied().flatten() {
            let _ = write!(
                s,
                r#"<circle class="end" cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="{c}" fill-opacity="0.35" stroke="{c}" stroke-width="1"/>"#,
                f.x(x),
                f.y(y)
            );
        }
        if listed {
            let _ = write!(
                s,
                r##"<text x="{:.1}" y="{:.1}" fill="{c}">{}</text>"##,
                sx + r + 2.0,
                sy - r - 2.0,
                escape_markup(&a.spec.name)
            );
        }
        s.push_str("</g>\n");
    }
    collision_marks(&mut s, &f, report);
    // Legend.
    let collisions = report
        .events
        .iter()
        .filter(|e| e.kind.is_collision())
        .count();
    let ty = map_bottom + 20.0;
    let _ = writeln!(
        s,
        r#"<text x="{margin:.1}" y="{ty:.1}">{} - {} steps ({:.1} s), end: {}, collisions: {collisions}</text>"#,
        escape_markup(&report.scene),
        report.steps,
        report.time,
        report.end_reason.name()
    );
    let who = if listed {
        String::new()
    } else {
        format!("; {n} agents, one colour each (hover a mark for its name)")
    };
    let _ = writeln!(
        s,
        r##"<text x="{margin:.1}" y="{:.1}" fill="#444" font-size="11">dots every {} (dense dots: slowed or waiting), rings every {}; arrows: direction; circle: start, cross: goal, filled: end{who}</text>"##,
        ty + 17.0,
        seconds(interval),
        seconds(5.0 * interval),
    );
    for (x, y, i) in entries {
        let a = &scene.agents[i];
        let c = hex(agent_rgb(i));
        let _ = writeln!(
            s,
            r#"<g class="legend" data-agent="{i}"><path d="M{x:.1},{:.1}h24" stroke="{c}" stroke-width="3"/><circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{}"/><text x="{:.1}" y="{:.1}">{} ({})</text></g>"#,
            y - 4.0,
            x + 12.0,
            y - 4.0,
            hex(darker(agent_rgb(i))),
            x + 30.0,
            y,
            escape_markup(&a.spec.name),
            escape_markup(a.planner_type())
        );
    }
    s.push_str("</svg>\n");
    Ok(s)
}

/// Collision marks: a ring and a cross each when few, else one path of small crosses (one
/// per pixel where several happened).
fn collision_marks(s: &mut String, f: &Frame, report: &EpisodeReport) {
    let mut at: Vec<(i64, i64)> = report
        .events
        .iter()
        .filter(|e| e.kind.is_collision())
        .map(|e| {
            (
                f.x(e.position[0]).round() as i64,
                f.y(e.position[1]).round() as i64,
            )
        })
        .collect();
    at.sort_unstable();
    at.dedup();
    if at.is_empty() {
        return;
    }
    let few = at.len() <= 50;
    let h = if few { 5 } else { 3 };
    let mut d = String::new();
    for (x, y) in &at {
        let _ = write!(
            d,
            "M{},{}l{},{}m0,{}l{},{}",
            x - h,
            y - h,
            2 * h,
            2 * h,
            -2 * h,
            -2 * h,
            2 * h
        );
    }
    let _ = write!(
        s,
        r#"<g class="collision"><path d="{d}" stroke="{RED}" stroke-width="{}" stroke-opacity="{}" fill="none"/>"#,
        if few { 2.5 } else { 1.5 },
        if few { 1.0 } else { 0.6 }
    );
    if few {
        for (x, y) in &at {
            let _ = write!(
                s,
                r#"<circle cx="{x}" cy="{y}" r="8" fill="none" stroke="{RED}" stroke-width="2.5"/>"#
            );
        }
    }
    s.push_str("</g>\n");
}
