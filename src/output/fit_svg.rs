//! `fit.svg`, in the style of the paper's reconstructed interactions: the map, then per
//! recorded agent (one colour each, as in `trajectory.svg`) its recorded path dashed (on
//! top), the reconstruction with the fitted parameters solid and broader, and, faint and thin, the
//! simulation with the scene's values before fitting; start circles and recorded end
//! crosses; a legend with each agent's ADE before and after.

use std::fmt::Write;

use super::escape_markup;
use super::svg::{Frame, agent_rgb, draw_map, hex, simplify};
use crate::recording::Resampled;
use crate::recording::compare::DisplacementErrors;
use crate::scene::Scene;

/// What `fit.svg` draws.
pub struct FitPicture<'a> {
    /// The recorded scene (map and agents).
    pub scene: &'a Scene,
    /// The recording on the scene's grid.
    pub recorded: &'a Resampled,
    /// Simulated positions per step before fitting, in the recording's agent order.
    pub before: &'a [Vec<[f64; 2]>],
    /// The same after fitting.
    pub after: &'a [Vec<[f64; 2]>],
    /// Errors before fitting.
    pub errors_before: &'a DisplacementErrors,
    /// Errors after fitting.
    pub errors_after: &'a DisplacementErrors,
}

fn polyline(f: &Frame, path: &[[f64; 2]]) -> String {
    let px: Vec<(f64, f64)> = path.iter().map(|p| (f.x(p[0]), f.y(p[1]))).collect();
    simplify(&px, 0.35)
        .into_iter()
        .map(|k| format!("{:.1},{:.1}", px[k].0, px[k].1))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The picture as SVG text.
pub fn render_fit_svg(p: &FitPicture<'_>) -> String {
    let b = p.scene.map.boundary;
    let f = Frame::of_map(p.scene);
    let margin = f.margin;
    let width = 2.0 * margin + f.len(b.width());
    let map_bottom = margin + f.len(b.height());
    let tracks = &p.recorded.tracks;
    let height = map_bottom + 46.0 + 18.0 * tracks.len() as f64;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.1} {height:.1}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    draw_map(&mut s, p.scene, &f);
    let w = f.len(0.06).clamp(1.5, 4.0);
    for (i, track) in tracks.iter().enumerate() {
        let colour = hex(agent_rgb(i));
        let recorded: Vec<[f64; 2]> = track.states.iter().map(|s| [s.x, s.y]).collect();
        if let Some(before) = p.before.get(i).filter(|b| b.len() > 1) {
            let _ = writeln!(
                s,
                r#"<polyline class="before" points="{}" fill="none" stroke="{colour}" stroke-width="{:.2}" stroke-opacity="0.35" data-agent="{i}"/>"#,
                polyline(&f, before),
                w * 0.5
            );
        }
        if let Some(after) = p.after.get(i).filter(|a| a.len() > 1) {
            let _ = writeln!(
                s,
                r#"<polyline class="fitted" points="{}" fill="none" stroke="{colour}" stroke-width="{:.2}" stroke-opacity="0.55" stroke-linecap="round" stroke-linejoin="round" data-agent="{i}"/>"#,
                polyline(&f, after),
                w * 1.8
            );
        }
        if recorded.len() > 1 {
            let _ = writeln!(
                s,
                r#"<polyline class="recorded" points="{}" fill="none" stroke="{colour}" stroke-width="{w:.2}" stroke-dasharray="{:.1} {:.1}" data-agent="{i}"/>"#,
                polyline(&f, &recorded),
                w * 3.0,
                w * 2.0
            );
        }
        if let (Some(first), Some(last)) = (recorded.first(), recorded.last()) {
            let r = f.len(0.15).max(3.0);
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="white" stroke="{colour}" stroke-width="2"/>"#,
                f.x(first[0]),
                f.y(first[1])
            );
            let (x, y) = (f.x(last[0]), f.y(last[1]));
            let _ = writeln!(
                s,
                r#"<path d="M{:.1},{:.1}L{:.1},{:.1}M{:.1},{:.1}L{:.1},{:.1}" stroke="{colour}" stroke-width="2"/>"#,
                x - r,
                y - r,
                x + r,
                y + r,
                x - r,
                y + r,
                x + r,
                y - r
            );
        }
    }
    let ly = map_bottom + 20.0;
    let _ = writeln!(
        s,
        r#"<text x="{margin:.1}" y="{ly:.1}">recorded dashed, reconstructed (fitted) solid, before fitting faint · ADE {:.3} m → {:.3} m, FDE {:.3} m → {:.3} m</text>"#,
        p.errors_before.ade, p.errors_after.ade, p.errors_before.fde, p.errors_after.fde
    );
    for (i, track) in tracks.iter().enumerate() {
        let y = ly + 20.0 + 18.0 * i as f64;
        let before = p.errors_before.agents.get(i).map_or(f64::NAN, |a| a.ade);
        let after = p.errors_after.agents.get(i).map_or(f64::NAN, |a| a.ade);
        let _ = writeln!(
            s,
            r#"<line x1="{margin:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="3"/><text x="{:.1}" y="{y:.1}">{}: ADE {before:.3} m → {after:.3} m</text>"#,
            y - 4.0,
            margin + 24.0,
            y - 4.0,
            hex(agent_rgb(i)),
            margin + 30.0,
            escape_markup(&track.agent)
        );
    }
    s.push_str("</svg>\n");
    s
}
