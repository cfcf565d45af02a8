//! Frames for `render_mode="rgb_array"`: the map, goals and agents drawn with tiny-skia.

use ipgsim::geometry::Shape;
use ipgsim::sim::{AgentStatus, World};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Agent colours by planner type; learners are drawn in orange.
fn colour(planner: &str, learner: bool) -> Color {
    let (r, g, b) = if learner {
        (230, 120, 20)
    } else {
        match planner {
            "ipg" => (40, 90, 200),
            "orca" => (30, 150, 70),
            "blind" => (200, 40, 40),
            "external" => (230, 120, 20),
            _ => (130, 60, 160),
        }
    };
    Color::from_rgba8(r, g, b, 255)
}

fn paint(c: Color) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(c);
    p.anti_alias = true;
    p
}

/// The scene's world drawn into `width x height` RGB bytes (row-major, top row first).
pub fn frame(
    scene: &ipgsim::Scene,
    world: &World,
    learners: &[usize],
    width: u32,
    height: u32,
) -> Result<Vec<u8>, String> {
    let mut pm = Pixmap::new(width, height)
        .ok_or_else(|| format!("cannot draw a {width} x {height} frame"))?;
    pm.fill(Color::from_rgba8(235, 235, 235, 255));
    let b = &world.map.boundary;
    let (bw, bh) = (b.max[0] - b.min[0], b.max[1] - b.min[1]);
    let margin = 8.0;
    let scale = ((width as f64 - 2.0 * margin) / bw).min((height as f64 - 2.0 * margin) / bh);
    let ox = (width as f64 - scale * bw) / 2.0;
    let oy = (height as f64 - scale * bh) / 2.0;
    // World (m, y up) to pixels (y down).
    let px = |x: f64, y: f64| -> (f32, f32) {
        (
            (ox + (x - b.min[0]) * scale) as f32,
            (height as f64 - oy - (y - b.min[1]) * scale) as f32,
        )
    };
    let id = Transform::identity();
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
        let mut pb = PathBuilder::new();
        let (a, c) = (px(x0, y0), px(x1, y1));
        pb.move_to(a.0, a.1);
        pb.line_to(c.0, a.1);
        pb.line_to(c.0, c.1);
        pb.line_to(a.0, c.1);
        pb.close();
        pb.finish()
    };
    if let Some(p) = rect(b.min[0], b.min[1], b.max[0], b.max[1]) {
        pm.fill_path(&p, &paint(Color::WHITE), FillRule::Winding, id, None);
    }
    for z in scene.zones.values() {
        if let Some(p) = rect(z.min[0], z.min[1], z.max[0], z.max[1]) {
            pm.fill_path(
                &p,
                &paint(Color::from_rgba8(250, 230, 150, 90)),
                FillRule::Winding,
                id,
                None,
            );
        }
    }
    let obstacle = paint(Color::from_rgba8(90, 90, 90, 255));
    for o in world.map.obstacles() {
        let path = match (o.shape(), o.shape().polygon_vertices()) {
            (Shape::Circle { center, radius }, _) => {
                let c = px(center[0], center[1]);
                PathBuilder::from_circle(c.0, c.1, (radius * scale) as f32)
            }
            // Rectangles (any rotation) and polygons by their corners.
            (_, Some(vertices)) => {
                let mut pb = PathBuilder::new();
                for (k, v) in vertices.iter().enumerate() {
                    let p = px(v.x, v.y);
                    if k == 0 {
                        pb.move_to(p.0, p.1);
                    } else {
                        pb.line_to(p.0, p.1);
                    }
                }
                pb.close();
                pb.finish()
            }
            (_, None) => None,
        };
        if let Some(p) = path {
            pm.fill_path(&p, &obstacle, FillRule::Winding, id, None);
        }
    }
    let stroke = Stroke {
        width: 2.0,
        ..Stroke::default()
    };
    for (i, a) in world.agents.iter().enumerate() {
        if world.status[i] == AgentStatus::Removed {
            continue;
        }
        let learner = learners.contains(&i);
        let c = colour(scene.agents[i].planner_type(), learner);
        let g = px(a.goal.position[0], a.goal.position[1]);
        if let Some(p) =
            PathBuilder::from_circle(g.0, g.1, ((a.goal.tolerance.max(0.1)) * scale) as f32)
        {
            pm.stroke_path(&p, &paint(c), &stroke, id, None);
        }
        let s = &world.states[i];
        let p = px(s.x, s.y);
        if let Some(body) = PathBuilder::from_circle(p.0, p.1, (a.radius * scale) as f32) {
            pm.fill_path(&body, &paint(c), FillRule::Winding, id, None);
        }
        let tip = px(
            s.x + a.radius * s.theta.cos(),
            s.y + a.radius * s.theta.sin(),
        );
        let mut pb = PathBuilder::new();
        pb.move_to(p.0, p.1);
        pb.line_to(tip.0, tip.1);
        if let Some(l) = pb.finish() {
            pm.stroke_path(&l, &paint(Color::WHITE), &stroke, id, None);
        }
    }
    // RGBA (premultiplied, opaque background) to RGB.
    Ok(pm
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect())
}
