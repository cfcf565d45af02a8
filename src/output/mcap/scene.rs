//! What the export draws: the map, the agents (bodies fixed in their own frames, moved by
//! `/tf`), plans and predictions, event markers and log lines, all in Foxglove's types.

use super::foxglove::*;
use crate::output::replay::{PlanRecord, Replay, ReplayAgent, ReplayMeta, ReplayShape};
use crate::sim::{Event, EventKind};

/// The fixed frame every world-placed entity and every transform's parent uses.
pub(super) const WORLD: &str = "world";
/// Height of obstacle prisms and cylinders (m).
pub(super) const OBSTACLE_HEIGHT: f64 = 1.0;
/// Height of planned trajectories above the ground (m); predictions sit just below.
const PLAN_Z: f64 = 0.05;
const PREDICTION_Z: f64 = 0.04;
/// Label height in screen pixels.
const LABEL_PX: f32 = 14.0;
/// How long an event marker stays (s).
pub(super) const EVENT_MARKER_S: f64 = 1.0;

const BOUNDARY: Color = Color::hex(0xa0a0a0, 1.0);
const OBSTACLE: Color = Color::hex(0x8c8c8c, 0.9);
const OBSTACLE_EDGE: Color = Color::hex(0x5a5a5a, 1.0);
const ZONE: Color = Color::hex(0x17becf, 0.7);
const WHITE: Color = Color::hex(0xffffff, 1.0);
const BLACK: Color = Color::hex(0x000000, 1.0);

/// The colour of a planner type: ipg blue, orca orange, blind grey, external green, any
/// other (plugins) purple.
pub(super) fn planner_color(planner: &str) -> Color {
    let rgb = match planner {
        "ipg" => 0x1f77b4,
        "orca" => 0xff7f0e,
        "blind" => 0x7f7f7f,
        "external" => 0x2ca02c,
        _ => 0x9467bd,
    };
    Color::hex(rgb, 1.0)
}

/// The frame an agent's body is drawn in (`/tf` moves it).
pub(super) fn agent_frame(name: &str) -> String {
    format!("agent_{name}")
}

/// An agent's body height (m): as tall as it is wide in radius.
fn body_height(a: &ReplayAgent) -> f64 {
    a.radius
}

/// The status name of a [`Replay::status`] code.
pub(super) fn status_name(code: u8) -> &'static str {
    match code {
        0 => "active",
        1 => "reached",
        2 => "frozen",
        4 => "waiting",
        _ => "removed",
    }
}

/// The name of agent `id` (its index in the scene).
pub(super) fn agent_name(meta: &ReplayMeta, id: usize) -> &str {
    match meta.agents.get(id) {
        Some(a) if a.id == id => &a.name,
        _ => meta
            .agents
            .iter()
            .find(|a| a.id == id)
            .map_or("?", |a| a.name.as_str()),
    }
}

fn xy(p: [f64; 2]) -> String {
    format!("{:.3}, {:.3}", p[0], p[1])
}

/// The map, once: boundary, obstacles, zones and every agent's goal.
pub(super) fn map_update(meta: &ReplayMeta, t: Time) -> SceneUpdate {
    let mut out = SceneUpdate::default();
    let b = meta.boundary;
    let mut e = Entity::new(t, WORLD, "boundary".into());
    e.lines.push(Line::pixels(
        LINE_LOOP,
        2.0,
        vec![
            v3(b.min[0], b.min[1], 0.0),
            v3(b.max[0], b.min[1], 0.0),
            v3(b.max[0], b.max[1], 0.0),
            v3(b.min[0], b.max[1], 0.0),
        ],
        BOUNDARY,
    ));
    e.metadata.push(KeyValue {
        key: "min",
        value: xy(b.min),
    });
    e.metadata.push(KeyValue {
        key: "max",
        value: xy(b.max),
    });
    out.entities.push(e);
    for (i, o) in meta.obstacles.iter().enumerate() {
        let mut e = Entity::new(t, WORLD, format!("obstacle/{i}"));
        if let Some(name) = &o.name {
            e.metadata.push(KeyValue {
                key: "name",
                value: name.clone(),
            });
        }
        let h = OBSTACLE_HEIGHT;
        match &o.shape {
            ReplayShape::Circle { center, radius } => {
                e.cylinders.push(Cylinder {
                    pose: at(v3(center[0], center[1], 0.5 * h)),
                    size: v3(2.0 * radius, 2.0 * radius, h),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: OBSTACLE,
                });
            }
            ReplayShape::Polygon { vertices } => {
                e.triangles.push(prism(vertices, h));
                let top = vertices.iter().map(|p| v3(p[0], p[1], h)).collect();
                e.lines
                    .push(Line::pixels(LINE_LOOP, 1.5, top, OBSTACLE_EDGE));
            }
        }
        out.entities.push(e);
    }
    for z in &meta.zones {
        let mut e = Entity::new(t, WORLD, format!("zone/{}", z.name));
        let (lo, hi) = (z.min, z.max);
        let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        e.cubes.push(Cube {
            pose: at(v3(c[0], c[1], 0.001)),
            size: v3(hi[0] - lo[0], hi[1] - lo[1], 0.002),
            color: ZONE.alpha(0.08),
        });
        e.lines.push(Line::pixels(
            LINE_LOOP,
            1.5,
            vec![
                v3(lo[0], lo[1], 0.003),
                v3(hi[0], lo[1], 0.003),
                v3(hi[0], hi[1], 0.003),
                v3(lo[0], hi[1], 0.003),
            ],
            ZONE,
        ));
        e.texts.push(Text::label(
            v3(c[0], c[1], 0.1),
            LABEL_PX,
            ZONE,
            z.name.clone(),
        ));
        e.metadata.push(KeyValue {
            key: "zone",
            value: z.name.clone(),
        });
        out.entities.push(e);
    }
    for a in &meta.agents {
        let mut e = Entity::new(t, WORLD, format!("goal/{}", a.name));
        let d = (2.0 * a.goal_tolerance).max(0.5 * a.radius);
        e.cylinders.push(Cylinder {
            pose: at(v3(a.goal[0], a.goal[1], 0.005)),
            size: v3(d, d, 0.01),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: planner_color(&a.planner).alpha(0.3),
        });
        e.metadata.push(KeyValue {
            key: "agent",
            value: a.name.clone(),
        });
        e.metadata.push(KeyValue {
            key: "goal",
            value: xy(a.goal),
        });
        e.metadata.push(KeyValue {
            key: "tolerance",
            value: format!("{}", a.goal_tolerance),
        });
        out.entities.push(e);
    }
    out
}

/// A convex polygon extruded from z = 0 to `h`: top fan and side walls.
fn prism(vertices: &[[f64; 2]], h: f64) -> Triangles {
    let mut points = Vec::new();
    let n = vertices.len();
    for i in 1..n.saturating_sub(1) {
        for p in [vertices[0], vertices[i], vertices[i + 1]] {
            points.push(v3(p[0], p[1], h));
        }
    }
    for i in 0..n {
        let (a, b) = (vertices[i], vertices[(i + 1) % n]);
        let (a0, b0, a1, b1) = (
            v3(a[0], a[1], 0.0),
            v3(b[0], b[1], 0.0),
            v3(a[0], a[1], h),
            v3(b[0], b[1], h),
        );
        points.extend([a0, b0, b1, a0, b1, a1]);
    }
    Triangles {
        pose: at(v3(0.0, 0.0, 0.0)),
        points,
        color: OBSTACLE,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// Every present agent's body (cylinder + heading arrow) and label, locked to its frame,
/// styled by status; removed agents deleted. Each message holds the whole state, so the
/// last one before any time is enough to draw that time (what Foxglove reads on a seek).
pub(super) fn agents_update(
    meta: &ReplayMeta,
    status: &[u8],
    frames: &[String],
    t: Time,
) -> (SceneUpdate, SceneUpdate) {
    let mut bodies = SceneUpdate::default();
    let mut labels = SceneUpdate::default();
    for (i, a) in meta.agents.iter().enumerate() {
        let code = status[i];
        // Removed, or not entered yet: not in the scene.
        if code >= 3 {
            for u in [&mut bodies, &mut labels] {
                u.deletions.push(Deletion {
                    timestamp: t,
                    kind: DELETE_MATCHING_ID,
                    id: a.name.clone(),
                });
            }
            continue;
        }
        let base = planner_color(&a.planner);
        let (body, suffix) = match code {
            1 => (base.alpha(0.35), " (reached)"),
            2 => (base.mix(BLACK, 0.5), " (frozen)"),
            _ => (base, ""),
        };
        let (r, h) = (a.radius, body_height(a));
        let mut e = Entity::new(t, &frames[i], a.name.clone());
        e.frame_locked = true;
        e.cylinders.push(Cylinder {
            pose: at(v3(0.0, 0.0, 0.5 * h)),
            size: v3(2.0 * r, 2.0 * r, h),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: body,
        });
        e.arrows.push(Arrow {
            pose: at(v3(0.0, 0.0, 1.02 * h)),
            shaft_length: r as f32,
            shaft_diameter: (0.25 * r) as f32,
            head_length: (0.5 * r) as f32,
            head_diameter: (0.5 * r) as f32,
            color: base.mix(WHITE, 0.6).alpha(body.a),
        });
        e.metadata = agent_metadata(a, code);
        bodies.entities.push(e);
        let mut l = Entity::new(t, &frames[i], a.name.clone());
        l.frame_locked = true;
        l.texts.push(Text::label(
            v3(0.0, 0.0, h + 0.6 * r),
            LABEL_PX,
            base.mix(WHITE, 0.3),
            format!("{}{suffix}", a.name),
        ));
        labels.entities.push(l);
    }
    (bodies, labels)
}

fn agent_metadata(a: &ReplayAgent, code: u8) -> Vec<KeyValue> {
    vec![
        KeyValue {
            key: "agent",
            value: a.name.clone(),
        },
        KeyValue {
            key: "id",
            value: a.id.to_string(),
        },
        KeyValue {
            key: "planner",
            value: a.planner.clone(),
        },
        KeyValue {
            key: "profile",
            value: a.profile.clone().unwrap_or_default(),
        },
        KeyValue {
            key: "radius",
            value: a.radius.to_string(),
        },
        KeyValue {
            key: "goal",
            value: xy(a.goal),
        },
        KeyValue {
            key: "status",
            value: status_name(code).into(),
        },
        KeyValue {
            key: "outcome",
            value: a.outcome.clone(),
        },
    ]
}

/// The plans of one step: each agent's own planned trajectory, and (second update) the
/// trajectories it predicted for the others, in its colour, lighter. Both vanish after
/// `lifetime` (the time to the next exported step), so agents that stop planning leave.
pub(super) fn plan_updates(
    replay: &Replay,
    records: &[PlanRecord],
    t: Time,
    lifetime: Time,
) -> (SceneUpdate, SceneUpdate) {
    let meta = &replay.meta;
    let mut plans = SceneUpdate::default();
    let mut predictions = SceneUpdate::default();
    for p in records {
        let id = p.agent as usize;
        let name = agent_name(meta, id);
        let color = meta
            .agents
            .get(id)
            .map_or(planner_color(""), |a| planner_color(&a.planner));
        let line = |states: &[[f32; 4]], z: f64| -> Vec<Vec3> {
            states
                .iter()
                .map(|s| v3(f64::from(s[0]), f64::from(s[1]), z))
                .collect()
        };
        if p.trajectory.len() >= 2 {
            let mut e = Entity::new(t, WORLD, name.to_string());
            e.lifetime = lifetime;
            e.lines.push(Line::pixels(
                LINE_STRIP,
                3.0,
                line(&p.trajectory, PLAN_Z),
                color.alpha(0.9),
            ));
            e.metadata.push(KeyValue {
                key: "agent",
                value: name.to_string(),
            });
            e.metadata.push(KeyValue {
                key: "step",
                value: p.step.to_string(),
            });
            if let Some(s) = p.status.and_then(|s| replay.plans.statuses.get(s as usize)) {
                e.metadata.push(KeyValue {
                    key: "status",
                    value: s.clone(),
                });
            }
            plans.entities.push(e);
        }
        if !p.predictions.is_empty() {
            let mut e = Entity::new(t, WORLD, name.to_string());
            e.lifetime = lifetime;
            let mut others = Vec::new();
            for (other, states) in &p.predictions {
                others.push(agent_name(meta, *other as usize));
                e.lines.push(Line::pixels(
                    LINE_STRIP,
                    1.5,
                    line(states, PREDICTION_Z),
                    color.mix(WHITE, 0.4).alpha(0.6),
                ));
            }
            e.metadata.push(KeyValue {
                key: "agent",
                value: name.to_string(),
            });
            e.metadata.push(KeyValue {
                key: "predicts",
                value: others.join(", "),
            });
            predictions.entities.push(e);
        }
    }
    (plans, predictions)
}

/// The name of an event kind as in files.
pub(super) fn kind_name(kind: EventKind) -> &'static str {
    match kind {
        EventKind::AgentCollision => "agent_collision",
        EventKind::ObstacleCollision => "obstacle_collision",
        EventKind::BoundaryCollision => "boundary_collision",
        EventKind::GoalReached => "goal_reached",
        EventKind::PlannerError => "planner_error",
    }
}

/// One log line per event: collisions and planner errors are errors, goals information.
pub(super) fn event_log(meta: &ReplayMeta, e: &Event, t: Time) -> Log<'static> {
    let names: Vec<&str> = e.agents.iter().map(|a| agent_name(meta, a.0)).collect();
    let at = xy(e.position);
    let (level, message) = match e.kind {
        EventKind::AgentCollision => (
            LOG_ERROR,
            format!("agent collision: {} at ({at}) m", names.join(" and ")),
        ),
        EventKind::ObstacleCollision => {
            let which = match e.obstacle {
                Some(k) => match meta.obstacles.get(k).and_then(|o| o.name.as_deref()) {
                    Some(n) => format!("obstacle {k} ({n})"),
                    None => format!("obstacle {k}"),
                },
                None => "an obstacle".into(),
            };
            (
                LOG_ERROR,
                format!(
                    "obstacle collision: {} with {which} at ({at}) m",
                    names.join(", ")
                ),
            )
        }
        EventKind::BoundaryCollision => (
            LOG_ERROR,
            format!("boundary collision: {} at ({at}) m", names.join(", ")),
        ),
        EventKind::GoalReached => (
            LOG_INFO,
            format!("goal reached: {} at ({at}) m", names.join(", ")),
        ),
        EventKind::PlannerError => (
            LOG_ERROR,
            format!(
                "planner error: {} braked: {}",
                names.join(", "),
                e.message.as_deref().unwrap_or("(no message)")
            ),
        ),
    };
    Log {
        timestamp: t,
        level,
        message,
        name: kind_name(e.kind),
        file: "",
        line: 0,
    }
}

/// Markers for the events of one step (a sphere where each happened), gone after
/// [`EVENT_MARKER_S`].
pub(super) fn event_markers(
    meta: &ReplayMeta,
    events: &[(usize, &Event)],
    t: Time,
    lifetime: Time,
) -> SceneUpdate {
    let mut out = SceneUpdate::default();
    for (k, e) in events {
        let first = e.agents.first().and_then(|a| meta.agents.get(a.0));
        let r = first.map_or(0.5, |a| a.radius);
        let rgb = match e.kind {
            EventKind::GoalReached => 0x2ca02c,
            EventKind::PlannerError => 0xe377c2,
            _ => 0xd62728,
        };
        let mut m = Entity::new(t, WORLD, format!("event/{k}"));
        m.lifetime = lifetime;
        let d = 2.4 * r;
        m.spheres.push(Sphere {
            pose: at(v3(e.position[0], e.position[1], 0.5 * r)),
            size: v3(d, d, d),
            color: Color::hex(rgb, 0.45),
        });
        m.metadata.push(KeyValue {
            key: "kind",
            value: kind_name(e.kind).into(),
        });
        let names: Vec<&str> = e.agents.iter().map(|a| agent_name(meta, a.0)).collect();
        m.metadata.push(KeyValue {
            key: "agents",
            value: names.join(", "),
        });
        if let Some(msg) = &e.message {
            m.metadata.push(KeyValue {
                key: "message",
                value: msg.clone(),
            });
        }
        out.entities.push(m);
    }
    out
}
