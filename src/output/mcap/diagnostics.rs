//! `/diagnostics`: one JSON message per agent and planning step (what its planner reported
//! by name, its status word, the agent's state), with a schema written for this replay so
//! that Foxglove's Plot panel offers each diagnostic by name.

use serde::Serialize;
use serde::ser::SerializeMap;
use serde_json::{Map, Value, json};

use super::foxglove::Time;
use super::scene;
use crate::output::replay::{PlanRecord, Replay};

/// The schema's name.
pub(super) const SCHEMA_NAME: &str = "ipgsim.PlanDiagnostics";

/// An agent's state `(x, y, theta, v)` at the step it planned from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct State {
    pub x: f32,
    pub y: f32,
    pub theta: f32,
    pub v: f32,
}

/// Diagnostic values by name; non-finite ones are left out (JSON has no infinity).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Values<'a>(pub Vec<(&'a str, f32)>);

impl Serialize for Values<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let finite = self.0.iter().filter(|(_, v)| v.is_finite());
        let mut m = s.serialize_map(Some(finite.clone().count()))?;
        for (k, v) in finite {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// One `/diagnostics` message.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Diagnostics<'a> {
    pub timestamp: Time,
    pub step: u32,
    pub agent: &'a str,
    pub agent_id: u32,
    pub planner: &'a str,
    pub agent_status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<&'a str>,
    pub state: State,
    pub values: Values<'a>,
}

/// The JSON Schema of [`Diagnostics`], listing `names` under `values`.
pub(super) fn schema(names: &[String]) -> String {
    let number = |d: &str| json!({"type": "number", "description": d});
    let mut values = Map::new();
    for n in names {
        values.insert(n.clone(), number("as the planner reported it"));
    }
    let s = json!({
        "title": SCHEMA_NAME,
        "description": "What one agent's planner reported at one step (written by ipgsim export)",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "title": "time",
                "properties": {
                    "sec": {"type": "integer", "minimum": 0},
                    "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
                },
                "description": "Time of the step the agent planned from"
            },
            "step": {"type": "integer", "minimum": 0, "description": "The step (frame) it planned from"},
            "agent": {"type": "string", "description": "The agent's name"},
            "agent_id": {"type": "integer", "minimum": 0, "description": "The agent's index in the scene"},
            "planner": {"type": "string", "description": "Its planner type"},
            "agent_status": {"type": "string", "description": "active, reached, frozen, removed or waiting (to enter)"},
            "status": {"type": "string", "description": "The planner's status word (absent when it gave none)"},
            "state": {
                "type": "object",
                "description": "The agent's state at that step",
                "properties": {
                    "x": number("position x (m)"),
                    "y": number("position y (m)"),
                    "theta": number("heading (rad)"),
                    "v": number("speed (m/s)")
                },
                "required": ["x", "y", "theta", "v"]
            },
            "values": {
                "type": "object",
                "description": "Diagnostics by name (a non-finite value is left out)",
                "properties": Value::Object(values),
                "additionalProperties": {"type": "number"}
            }
        },
        "required": ["timestamp", "step", "agent", "agent_id", "planner", "agent_status", "state", "values"]
    });
    serde_json::to_string_pretty(&s).expect("a JSON value serialises")
}

/// The `/diagnostics` message of plan record `r`, planned at frame `f`.
pub(super) fn message<'a>(
    replay: &'a Replay,
    r: &'a PlanRecord,
    f: usize,
    t: Time,
) -> Diagnostics<'a> {
    let meta = &replay.meta;
    let id = r.agent as usize;
    let s = replay.frame(f)[id];
    let names = &replay.plans.diagnostics;
    Diagnostics {
        timestamp: t,
        step: r.step,
        agent: scene::agent_name(meta, id),
        agent_id: r.agent,
        planner: meta.agents.get(id).map_or("", |a| a.planner.as_str()),
        agent_status: scene::status_name(replay.frame_status(f)[id]),
        status: r
            .status
            .and_then(|k| replay.plans.statuses.get(k as usize))
            .map(String::as_str),
        state: State {
            x: s[0],
            y: s[1],
            theta: s[2],
            v: s[3],
        },
        values: Values(
            r.diagnostics
                .iter()
                .filter_map(|(k, v)| names.get(*k as usize).map(|n| (n.as_str(), *v)))
                .collect(),
        ),
    }
}
