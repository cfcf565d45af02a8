//! One frame of a [`Replay`] as an RGBA picture, drawn as the browser viewer draws it:
//! white map, boundary, grey obstacles, dashed zones, goal crosses, fading trails,
//! collision marks, recorded plans and predictions, agents as oriented discs coloured by
//! planner type, names and the time in a small built-in bitmap font (`font`). The GIF and
//! PNG writers (`gif.rs`) call it; tiny-skia is used only in this folder.

use tiny_skia::{
    Color, FillRule, IntSize, LineCap, LineJoin, Mask, Paint, Path, PathBuilder, Pixmap, Rect,
    Stroke, StrokeDash, Transform,
};

use crate::output::replay::{Replay, ReplayShape};

mod font;
use font::{draw_text, text_width};

/// Colour of agents with planner `ipg`, `orca`, `blind`, `external` (matplotlib's tab10).
pub const PLANNER_COLOURS: [(&str, [u8; 3]); 4] = [
    ("ipg", [0x1f, 0x77, 0xb4]),
    ("orca", [0xff, 0x7f, 0x0e]),
    ("blind", [0x7f, 0x7f, 0x7f]),
    ("external", [0x2c, 0xa0, 0x2c]),
];
/// Colour of agents with any other planner type (plugins).
pub const OTHER_COLOUR: [u8; 3] = [0x94, 0x67, 0xbd];

/// The colour agents of planner type `planner` are drawn in.
pub fn planner_colour(planner: &str) -> [u8; 3] {
    PLANNER_COLOURS
        .iter()
        .find(|(p, _)| *p == planner)
        .map_or(OTHER_COLOUR, |(_, c)| *c)
}

const RED: [u8; 3] = [0xd6, 0x28, 0x28];
const INK: [u8; 3] = [0x1f, 0x24, 0x30];
const WHITE: [u8; 3] = [0xff, 0xff, 0xff];
const ZONE: [u8; 3] = [0x4a, 0x90, 0xd9];
const OBSTACLE: [u8; 3] = [0xa5, 0xab, 0xb4];
const OBSTACLE_EDGE: [u8; 3] = [0x7d, 0x83, 0x8c];
const BOUNDARY: [u8; 3] = [0x3b, 0x40, 0x48];
/// Agent outlines are their colour darkened by this much.
const OUTLINE_SHADE: f32 = 0.35;

/// Opacity of the zones' fill.
const ZONE_FILL: f32 = 0.06;

/// At most 255 colours a palette of these frames should hold: white, every colour they
/// are drawn with in 15 steps from white (anti-aliased edges and translucent marks on
/// the white map), and the zones' tint. Pixels of other colours (blends of two) are
/// shown as the nearest.
pub fn palette_colours() -> Vec<[u8; 3]> {
    const STEPS: usize = 15;
    let mut keys = vec![INK, ZONE, RED, OBSTACLE, OBSTACLE_EDGE, BOUNDARY];
    for c in PLANNER_COLOURS.iter().map(|p| p.1).chain([OTHER_COLOUR]) {
        keys.push(c);
        keys.push(shade(c, OUTLINE_SHADE));
    }
    let mut v = vec![WHITE, lighten(ZONE, 1.0 - ZONE_FILL)];
    for c in keys {
        for k in 1..=STEPS {
            let mix = lighten(c, 1.0 - k as f32 / STEPS as f32);
            if !v.contains(&mix) && v.len() < 255 {
                v.push(mix);
            }
        }
    }
    v
}

/// Empty space around the boundary (px).
const MARGIN: f64 = 10.0;
/// Largest picture side (px).
pub const MAX_SIDE: u32 = 8192;
/// Smallest picture width (px).
pub const MIN_WIDTH: u32 = 32;
/// Trails are drawn in this many pieces of increasing opacity.
const TRAIL_BUCKETS: usize = 6;

/// How frames are drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterOptions {
    /// Picture width (px, [`MIN_WIDTH`]..=[`MAX_SIDE`]); the height follows the boundary's
    /// aspect (at most [`MAX_SIDE`]). Default 960.
    pub width: u32,
    /// Seconds of past path drawn behind each agent, fading (0: none). Default 3.
    pub trail_seconds: f64,
    /// Draw each IPG agent's recorded plan and its predictions of others (when the replay
    /// holds plans). Default true.
    pub show_plans: bool,
    /// Draw agent names; `None` (the default): only when there are at most 20 agents.
    pub show_names: Option<bool>,
}

impl Default for RasterOptions {
    fn default() -> Self {
        Self {
            width: 960,
            trail_seconds: 3.0,
            show_plans: true,
            show_names: None,
        }
    }
}

/// An option out of range: which one and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct OptionsError {
    /// The option, e.g. `width`.
    pub field: &'static str,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl OptionsError {
    /// An error about `field`.
    pub fn new(field: &'static str, message: impl Into<String>) -> Self {
        Self {
            field,
            message: message.into(),
        }
    }
}

impl RasterOptions {
    /// Checks every option.
    pub fn validate(&self) -> Result<(), OptionsError> {
        if !(MIN_WIDTH..=MAX_SIDE).contains(&self.width) {
            return Err(OptionsError::new(
                "width",
                format!(
                    "{} px is out of range: {MIN_WIDTH} to {MAX_SIDE} px allowed",
                    self.width
                ),
            ));
        }
        if !(self.trail_seconds.is_finite() && (0.0..=3600.0).contains(&self.trail_seconds)) {
            return Err(OptionsError::new(
                "trail_seconds",
                format!(
                    "{} is out of range: 0 (no trails) to 3600 s allowed",
                    self.trail_seconds
                ),
            ));
        }
        Ok(())
    }

    /// Whether names are drawn for a replay of `agents` agents.
    pub fn names_for(&self, agents: usize) -> bool {
        self.show_names.unwrap_or(agents <= 20)
    }
}

/// A drawn frame: `width x height` pixels, row-major from the top row, 4 bytes (RGBA)
/// each. Every pixel is opaque (alpha 255), so the bytes are the same premultiplied or
/// not.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: Vec<u8>,
}

impl Image {
    /// The `[r, g, b, a]` of pixel `(x, y)` (from the top-left corner).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let k = 4 * (y as usize * self.width as usize + x as usize);
        self.rgba[k..k + 4].try_into().expect("4 bytes a pixel")
    }
}

/// Draws frame `frame` of `replay` (the last frame if `frame` is past it). Options are
/// expected valid ([`RasterOptions::validate`]); an out-of-range width is clamped.
pub fn draw_frame(replay: &Replay, frame: usize, opts: &RasterOptions) -> Image {
    FrameRenderer::new(replay, opts).draw(frame)
}

/// PNG bytes of a drawn frame.
pub fn encode_png(image: &Image) -> Result<Vec<u8>, String> {
    let size = IntSize::from_wh(image.width, image.height).ok_or("an empty picture")?;
    Pixmap::from_vec(image.rgba.clone(), size)
        .ok_or("picture bytes do not match its size")?
        .encode_png()
        .map_err(|e| e.to_string())
}

/// World metres (y up) to pixels (y down).
#[derive(Debug, Clone, Copy)]
struct View {
    scale: f64,
    ox: f64,
    oy: f64,
    x0: f64,
    y1: f64,
}

impl View {
    fn p(&self, x: f64, y: f64) -> (f32, f32) {
        (
            (self.ox + (x - self.x0) * self.scale) as f32,
            (self.oy + (self.y1 - y) * self.scale) as f32,
        )
    }
    fn pf(&self, s: &[f32; 4]) -> (f32, f32) {
        self.p(s[0] as f64, s[1] as f64)
    }
    fn len(&self, d: f64) -> f32 {
        (d * self.scale) as f32
    }
}

/// Draws many frames of one replay: the map, zones, obstacles and goals are drawn once.
pub struct FrameRenderer<'a> {
    replay: &'a Replay,
    opts: RasterOptions,
    view: View,
    background: Pixmap,
    /// Per agent: its colour.
    colours: Vec<[u8; 3]>,
    /// Collision events: (step, position px), by step.
    collisions: Vec<(u64, (f32, f32))>,
    /// The marks of the first `n` collisions, for some `n` (a frame adds only the rest).
    checkpoints: Vec<(usize, Mask)>,
    min_radius_px: f32,
}

/// Fewest collision marks between two checkpoints (a frame draws at most that many, or
/// more when the memory cap leaves fewer checkpoints).
const MARKS_PER_CHECKPOINT: usize = 128;
/// Memory the checkpoints may take (bytes).
const CHECKPOINT_BYTES: usize = 32 << 20;

fn paint(c: [u8; 3], alpha: f32) -> Paint<'static> {
    let mut p = Paint::default();
    let a = (alpha.clamp(0.0, 1.0) * 255.0).round() as u8;
    p.set_color(Color::from_rgba8(c[0], c[1], c[2], a));
    p
}

fn shade(c: [u8; 3], f: f32) -> [u8; 3] {
    c.map(|v| (v as f32 * (1.0 - f)).round() as u8)
}

fn lighten(c: [u8; 3], f: f32) -> [u8; 3] {
    c.map(|v| (v as f32 + (255.0 - v as f32) * f).round() as u8)
}

fn fill(pm: &mut Pixmap, path: Option<Path>, c: [u8; 3], alpha: f32) {
    if let Some(p) = path {
        pm.fill_path(
            &p,
            &paint(c, alpha),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

fn stroke(pm: &mut Pixmap, path: Option<Path>, c: [u8; 3], alpha: f32, width: f32, dash: &[f32]) {
    let Some(p) = path else { return };
    let st = Stroke {
        width,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        dash: (!dash.is_empty())
            .then(|| StrokeDash::new(dash.to_vec(), 0.0))
            .flatten(),
        ..Stroke::default()
    };
    pm.stroke_path(&p, &paint(c, alpha), &st, Transform::identity(), None);
}

/// Appends a polyline, dropping points closer than half a pixel to the last kept one.
fn polyline(pb: &mut PathBuilder, pts: impl IntoIterator<Item = (f32, f32)>) {
    let mut last: Option<(f32, f32)> = None;
    let mut n = 0;
    for p in pts {
        match last {
            None => pb.move_to(p.0, p.1),
            Some(q) if (p.0 - q.0).hypot(p.1 - q.1) < 0.5 => continue,
            Some(_) => pb.line_to(p.0, p.1),
        }
        last = Some(p);
        n += 1;
    }
    // A lone point still shows (round caps): a zero-length segment.
    if n == 1
        && let Some(q) = last
    {
        pb.line_to(q.0 + 0.01, q.1);
    }
}

fn cross(pb: &mut PathBuilder, (x, y): (f32, f32), h: f32) {
    pb.move_to(x - h, y - h);
    pb.line_to(x + h, y + h);
    pb.move_to(x - h, y + h);
    pb.line_to(x + h, y - h);
}

impl<'a> FrameRenderer<'a> {
    /// A renderer of `replay`'s frames (clamps an out-of-range width).
    pub fn new(replay: &'a Replay, opts: &RasterOptions) -> Self {
        let b = replay.meta.boundary;
        let (bw, bh) = (b.width().max(1e-6), b.height().max(1e-6));
        let width = opts.width.clamp(MIN_WIDTH, MAX_SIDE);
        let mut scale = (width as f64 - 2.0 * MARGIN) / bw;
        let max_h = MAX_SIDE as f64;
        if bh * scale + 2.0 * MARGIN > max_h {
            scale = (max_h - 2.0 * MARGIN) / bh;
        }
        let height = ((bh * scale + 2.0 * MARGIN).round() as u32).clamp(1, MAX_SIDE);
        let view = View {
            scale,
            ox: (width as f64 - bw * scale) / 2.0,
            oy: (height as f64 - bh * scale) / 2.0,
            x0: b.min[0],
            y1: b.max[1],
        };
        let agents = &replay.meta.agents;
        let colours = agents.iter().map(|a| planner_colour(&a.planner)).collect();
        let collisions = replay
            .meta
            .events
            .iter()
            .filter(|e| e.kind.is_collision())
            .map(|e| (e.step, view.p(e.position[0], e.position[1])))
            .collect();
        let min_radius_px = agents
            .iter()
            .map(|a| view.len(a.radius))
            .fold(f32::MAX, f32::min);
        let background = Pixmap::new(width, height).expect("a picture of at least 1 x 1 px");
        let mut r = Self {
            replay,
            opts: RasterOptions {
                width,
                ..opts.clone()
            },
            view,
            background,
            colours,
            collisions,
            checkpoints: Vec::new(),
            min_radius_px,
        };
        r.draw_background();
        r.checkpoints = r.mark_checkpoints();
        r
    }

    /// Style of the collision marks: (cross half-size, line width, opacity).
    fn mark_style(&self) -> (f32, f32, f32) {
        if self.collisions.len() > 400 {
            (2.5, 1.5, 0.45)
        } else {
            (4.5, 2.0, 0.8)
        }
    }

    /// Adds the crosses of collisions `range` to `mask`.
    fn add_marks(&self, mask: &mut Mask, range: std::ops::Range<usize>) {
        if range.is_empty() {
            return;
        }
        let (h, width, _) = self.mark_style();
        let mut pb = PathBuilder::new();
        for (_, p) in &self.collisions[range] {
            cross(&mut pb, *p, h);
        }
        let st = Stroke {
            width,
            line_cap: LineCap::Round,
            ..Stroke::default()
        };
        if let Some(outline) = pb.finish().and_then(|p| p.stroke(&st, 1.0)) {
            mask.fill_path(&outline, FillRule::Winding, true, Transform::identity());
        }
    }

    fn mark_checkpoints(&self) -> Vec<(usize, Mask)> {
        let n = self.collisions.len();
        let (w, h) = self.size();
        let most = (CHECKPOINT_BYTES / (w as usize * h as usize).max(1)).clamp(1, 32);
        let every = MARKS_PER_CHECKPOINT.max(n.div_ceil(most));
        let mut out = Vec::new();
        let Some(mut mask) = Mask::new(w, h) else {
            return out;
        };
        let mut done = 0;
        while done + every <= n {
            self.add_marks(&mut mask, done..done + every);
            done += every;
            out.push((done, mask.clone()));
        }
        out
    }

    /// The size of the pictures (px).
    pub fn size(&self) -> (u32, u32) {
        (self.background.width(), self.background.height())
    }

    fn colour(&self, agent: usize) -> [u8; 3] {
        self.colours[agent]
    }

    fn draw_background(&mut self) {
        let (v, meta) = (self.view, &self.replay.meta);
        let mut pm = std::mem::replace(&mut self.background, Pixmap::new(1, 1).expect("1 px"));
        pm.fill(Color::WHITE);
        let rect = |min: [f64; 2], max: [f64; 2]| {
            let (a, c) = (v.p(min[0], max[1]), v.p(max[0], min[1]));
            Rect::from_ltrb(a.0, a.1, c.0, c.1).map(PathBuilder::from_rect)
        };
        for z in &meta.zones {
            fill(&mut pm, rect(z.min, z.max), ZONE, ZONE_FILL);
            stroke(&mut pm, rect(z.min, z.max), ZONE, 0.55, 1.0, &[5.0, 4.0]);
        }
        for o in &meta.obstacles {
            let path = match &o.shape {
                ReplayShape::Circle { center, radius } => {
                    let c = v.p(center[0], center[1]);
                    PathBuilder::from_circle(c.0, c.1, v.len(*radius))
                }
                ReplayShape::Polygon { vertices } => {
                    let mut pb = PathBuilder::new();
                    polyline(&mut pb, vertices.iter().map(|p| v.p(p[0], p[1])));
                    pb.close();
                    pb.finish()
                }
            };
            fill(&mut pm, path.clone(), OBSTACLE, 1.0);
            stroke(&mut pm, path, OBSTACLE_EDGE, 1.0, 1.0, &[]);
        }
        let b = meta.boundary;
        stroke(&mut pm, rect(b.min, b.max), BOUNDARY, 1.0, 1.5, &[]);
        for (i, a) in meta.agents.iter().enumerate() {
            let g = v.p(a.goal[0], a.goal[1]);
            let mut pb = PathBuilder::new();
            cross(&mut pb, g, (v.len(a.radius) * 0.6).clamp(2.5, 8.0));
            stroke(&mut pm, pb.finish(), self.colour(i), 0.8, 1.5, &[]);
            let tol = v.len(a.goal_tolerance);
            if tol >= 2.0 {
                let c = PathBuilder::from_circle(g.0, g.1, tol);
                stroke(&mut pm, c, self.colour(i), 0.45, 1.0, &[]);
            }
        }
        self.background = pm;
    }

    /// Draws frame `frame` (the last one if `frame` is past it).
    pub fn draw(&self, frame: usize) -> Image {
        let mut pm = self.background.clone();
        let frames = self.replay.frames();
        if frames > 0 {
            let f = frame.min(frames - 1);
            self.draw_trails(&mut pm, f);
            self.draw_collisions(&mut pm, f);
            if self.opts.show_plans {
                self.draw_plans(&mut pm, f);
            }
            self.draw_agents(&mut pm, f);
            let t = f as f64 * self.replay.meta.dt;
            let scale = if pm.width() >= 640 { 2.0 } else { 1.0 };
            let (x, y) = (self.view.ox as f32 + 6.0, self.view.oy as f32 + 6.0);
            draw_text(&mut pm, x, y, &format!("t = {t:.1} s"), scale, INK);
        }
        let (width, height) = (pm.width(), pm.height());
        Image {
            width,
            height,
            rgba: pm.take(),
        }
    }

    fn draw_trails(&self, pm: &mut Pixmap, f: usize) {
        let dt = self.replay.meta.dt.max(1e-9);
        let len = (self.opts.trail_seconds / dt).round() as usize;
        let k0 = f.saturating_sub(len);
        if f <= k0 {
            return;
        }
        let (n, span) = (self.replay.agents(), f - k0);
        let status = self.replay.frame_status(f);
        let width = (self.min_radius_px * 0.45).clamp(1.0, 3.0);
        let buckets = TRAIL_BUCKETS.min(span);
        let mut groups = self.colours.clone();
        groups.sort_unstable();
        groups.dedup();
        for b in 0..buckets {
            let (ka, kb) = (k0 + span * b / buckets, k0 + span * (b + 1) / buckets);
            for &c in &groups {
                let mut pb = PathBuilder::new();
                for i in (0..n).filter(|&i| self.colours[i] == c && status[i] < 3) {
                    let pts = (ka..=kb).map(|k| self.view.pf(&self.replay.states[k * n + i]));
                    polyline(&mut pb, pts);
                }
                let alpha = 0.08 + 0.5 * (b + 1) as f32 / buckets as f32;
                stroke(pm, pb.finish(), c, alpha, width, &[]);
            }
        }
    }

    fn draw_collisions(&self, pm: &mut Pixmap, f: usize) {
        let seen = self.collisions.partition_point(|c| c.0 <= f as u64);
        if seen == 0 {
            return;
        }
        let k = self.checkpoints.partition_point(|c| c.0 <= seen);
        let (from, mask) = match k.checked_sub(1).map(|k| &self.checkpoints[k]) {
            Some((n, m)) => (*n, Some(m.clone())),
            None => (0, Mask::new(pm.width(), pm.height())),
        };
        let Some(mut mask) = mask else { return };
        self.add_marks(&mut mask, from..seen);
        let full = Rect::from_xywh(0.0, 0.0, pm.width() as f32, pm.height() as f32);
        if let Some(full) = full {
            let alpha = self.mark_style().2;
            pm.fill_rect(full, &paint(RED, alpha), Transform::identity(), Some(&mask));
        }
        // Rings around the newest for a second, one path per age.
        let hold = (1.0 / self.replay.meta.dt.max(1e-9)).round().max(1.0) as u64;
        let recent = self.collisions[..seen].partition_point(|c| c.0 + hold <= f as u64);
        for age in 0..hold {
            let k = age as f32 / hold as f32;
            let mut pb = PathBuilder::new();
            for (_, p) in self.collisions[recent..seen]
                .iter()
                .filter(|c| f as u64 - c.0 == age)
            {
                pb.push_circle(p.0, p.1, 9.0 + 10.0 * k);
            }
            stroke(pm, pb.finish(), RED, 1.0 - 0.8 * k, 2.5, &[]);
        }
    }

    fn draw_plans(&self, pm: &mut Pixmap, f: usize) {
        let meta = &self.replay.meta;
        let status = self.replay.frame_status(f);
        for rec in self.replay.plans_at(f) {
            let i = rec.agent as usize;
            if i >= meta.agents.len() || meta.agents[i].planner != "ipg" || status[i] >= 3 {
                continue;
            }
            let c = self.colour(i);
            let mut pb = PathBuilder::new();
            for (_, states) in &rec.predictions {
                polyline(&mut pb, states.iter().map(|s| self.view.pf(s)));
            }
            stroke(pm, pb.finish(), c, 0.75, 1.2, &[5.0, 4.0]);
            if rec.trajectory.len() > 1 {
                let mut pb = PathBuilder::new();
                polyline(&mut pb, rec.trajectory.iter().map(|s| self.view.pf(s)));
                let path = pb.finish();
                stroke(pm, path.clone(), WHITE, 0.8, 4.5, &[]);
                stroke(pm, path, c, 1.0, 2.2, &[]);
            }
        }
    }

    fn draw_agents(&self, pm: &mut Pixmap, f: usize) {
        let (v, meta) = (self.view, &self.replay.meta);
        let (states, status) = (self.replay.frame(f), self.replay.frame_status(f));
        let body = |i: usize| {
            let (x, y) = v.pf(&states[i]);
            (x, y, v.len(meta.agents[i].radius).max(1.6))
        };
        for (i, &st) in status.iter().enumerate() {
            if st >= 3 {
                continue;
            }
            let (x, y, r) = body(i);
            let c = self.colour(i);
            let (fa, sa) = if st == 1 { (0.35, 0.5) } else { (0.9, 1.0) };
            let disc = PathBuilder::from_circle(x, y, r);
            fill(pm, disc.clone(), c, fa);
            stroke(pm, disc, shade(c, OUTLINE_SHADE), sa, 1.0, &[]);
            // Heading wedge, when the body is big enough to show one.
            if st != 1 && r >= 3.5 {
                let (cs, sn) = (states[i][2].cos(), -states[i][2].sin());
                // `a` along the heading, `b` across it, in radii.
                let at = |a: f32, b: f32| (x + (cs * a - sn * b) * r, y + (sn * a + cs * b) * r);
                let mut pb = PathBuilder::new();
                polyline(
                    &mut pb,
                    [
                        at(0.88, 0.0),
                        at(-0.2, 0.45),
                        at(-0.05, 0.0),
                        at(-0.2, -0.45),
                    ],
                );
                pb.close();
                fill(pm, pb.finish(), WHITE, 0.92);
            }
            if st == 2 {
                let ring = PathBuilder::from_circle(x, y, r + 1.0);
                stroke(pm, ring, RED, 1.0, 2.0, &[]);
            }
        }
        if self.opts.names_for(meta.agents.len()) {
            for (i, a) in meta.agents.iter().enumerate() {
                if status[i] >= 3 {
                    continue;
                }
                let (x, y, r) = body(i);
                let w = text_width(&a.name, 1.0);
                let colour = if status[i] == 1 {
                    lighten(INK, 0.5)
                } else {
                    INK
                };
                draw_text(pm, x - w / 2.0, y - r - 10.0, &a.name, 1.0, colour);
            }
        }
    }
}
