//! Games in the reference JSON format (`tests/data/ipg_game_T20.json`): agents with
//! `x0, goal, Q, R, Qf`, a `pair`, `reverse`, `rect`, `walls` and `bounds` block.

use serde::Deserialize;

use super::game::{Game, GameAgent, InputBounds, ObstacleShape, ObstacleTerm, Walls};
use crate::geometry::Vec2;

#[derive(Debug, Deserialize)]
struct File {
    dynamics: DynamicsBlock,
    agents: Vec<Agent>,
    pair: Pair,
    reverse: Reverse,
    #[serde(default)]
    rect: Option<Rect>,
    #[serde(default)]
    walls: Option<WallsBlock>,
    bounds: Bounds,
    horizon: usize,
    #[serde(default)]
    reference_result: Option<ReferenceResult>,
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "PascalCase")]
struct DynamicsBlock {
    ts: f64,
}

#[derive(Debug, Deserialize)]
struct Agent {
    x0: [f64; 4],
    goal: [f64; 4],
    #[serde(rename = "Q")]
    q: [f64; 4],
    #[serde(rename = "R")]
    r: [f64; 2],
    #[serde(rename = "Qf")]
    qf: [f64; 4],
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "PascalCase")]
struct Pair {
    d: f64,
    #[serde(rename = "d_safe")]
    d_safe: f64,
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "PascalCase")]
struct Reverse {
    b: f64,
}

#[derive(Debug, Deserialize)]
struct Rect {
    center: [f64; 2],
    size_wh: [f64; 2],
    #[serde(rename = "W")]
    w: f64,
    clearance: f64,
}

#[derive(Debug, Deserialize)]
struct WallsBlock {
    #[serde(default)]
    y_min: Option<f64>,
    #[serde(default)]
    y_max: Option<f64>,
    #[serde(default)]
    x_min: Option<f64>,
    #[serde(default)]
    x_max: Option<f64>,
    #[serde(rename = "W")]
    w: f64,
    clearance: f64,
}

#[derive(Debug, Deserialize)]
struct Bounds {
    a_max: f64,
    w_max: f64,
    v_max: f64,
    #[serde(rename = "W")]
    w: f64,
}

/// What the independent implementation reached on this game.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct ReferenceResult {
    /// The horizon it was solved with (steps).
    pub horizon: usize,
    /// The total cost it reached.
    pub cost: f64,
    /// The iterations it took.
    pub iterations: usize,
}

/// A game read from a reference file, with its default horizon.
#[derive(Debug, Clone)]
pub struct ReferenceGame {
    /// The game.
    pub game: Game,
    /// The file's horizon (steps).
    pub horizon: usize,
    /// The reference implementation's result, when the file has one.
    pub result: Option<ReferenceResult>,
}

/// Parses the reference JSON format.
pub fn parse(json: &str) -> Result<ReferenceGame, String> {
    let f: File = serde_json::from_str(json).map_err(|e| e.to_string())?;
    if f.agents.is_empty() {
        return Err("agents: at least one agent".into());
    }
    if !(f.dynamics.ts > 0.0) {
        return Err(format!("dynamics.Ts must be > 0 (got {})", f.dynamics.ts));
    }
    let bounds = InputBounds {
        a_max: f.bounds.a_max,
        w_max: f.bounds.w_max,
        v_max: f.bounds.v_max,
        v_min: None,
    };
    let agents = f
        .agents
        .iter()
        .map(|a| GameAgent {
            x0: a.x0,
            goal: a.goal,
            q: a.q,
            r: a.r,
            qf: a.qf,
            bounds,
            u_ref: Vec::new(),
        })
        .collect();
    let obstacles = f
        .rect
        .iter()
        .map(|r| ObstacleTerm {
            shape: ObstacleShape::Box {
                center: Vec2::new(r.center[0], r.center[1]),
                half: Vec2::new(0.5 * r.size_wh[0], 0.5 * r.size_wh[1]),
                cos: 1.0,
                sin: 0.0,
            },
            weight: r.w,
            clearance: r.clearance,
        })
        .collect();
    let walls = f.walls.map(|w| Walls {
        x_min: w.x_min,
        x_max: w.x_max,
        y_min: w.y_min,
        y_max: w.y_max,
        weight: w.w,
        clearance: w.clearance,
    });
    Ok(ReferenceGame {
        game: Game {
            dt: f.dynamics.ts,
            agents,
            pair_weight: f.pair.d,
            safety_distance: f.pair.d_safe,
            reverse_weight: f.reverse.b,
            obstacles,
            walls,
            bounds_weight: f.bounds.w,
        },
        horizon: f.horizon,
        result: f.reference_result,
    })
}
