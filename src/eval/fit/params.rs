//! The parameters a fit may choose: body parameters of an agent (`radius`, the limits
//! `v_min`, `v_max`, `a_max`, `w_max`) and any number in its planner's configuration,
//! named by its path (`safety_distance`, `deadlock.raise`, `goal_weights.0`). Each is read
//! from the resolved scene agent and written into a concrete scene file, so what a fit
//! simulates is a scene anyone can write down.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::FitError;
use crate::planner::PlannerConfig;
use crate::scene::{Scene, SceneAgent, SceneFile};

/// The body parameters, as scene files name them.
pub const BODY_PARAMETERS: [&str; 5] = ["radius", "v_min", "v_max", "a_max", "w_max"];

/// Where a parameter's search range came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundsFrom {
    /// Given by the caller (`--bounds NAME=LOW:HIGH`).
    Given,
    /// The planner's own `randomize` range of that parameter.
    PlannerRandomize,
    /// The profile's `randomize` range of that body parameter.
    ProfileRandomize,
    /// Half to twice the agent's value (the caller gave none, nor does the profile).
    Default,
}

/// One parameter of one agent, resolved: where it lives, its value in the scene and the
/// range searched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// The recorded agent's label (the track it is fitted to).
    pub agent: String,
    /// The parameter's name (`v_max`, `safety_distance`, `deadlock.raise`, ...).
    pub name: String,
    /// Its value in the scene before fitting.
    pub initial: f64,
    /// The range searched `[low, high]`.
    pub bounds: [f64; 2],
    /// Where `bounds` came from.
    pub bounds_from: BoundsFrom,
    /// Whether the planner stores it as a whole number (fitted values are rounded).
    pub integer: bool,
}

/// A planner configuration as JSON (`{"type": NAME, ...}`), the form a parameter path
/// addresses.
fn planner_json(agent: &SceneAgent) -> Result<Value, FitError> {
    serde_json::to_value(&*agent.planner).map_err(|e| FitError::Parameter {
        agent: agent.spec.name.clone(),
        message: format!("its planner's configuration cannot be written out: {e}"),
    })
}

/// The number at `path` (dot-separated keys and array indices) in `json`.
fn lookup<'a>(json: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(json, |v, key| match v {
        Value::Object(m) => m.get(key),
        Value::Array(a) => key.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => None,
    })
}

fn lookup_mut<'a>(json: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    path.split('.').try_fold(json, |v, key| match v {
        Value::Object(m) => m.get_mut(key),
        Value::Array(a) => key.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
        _ => None,
    })
}

/// Every numeric leaf's path in `json` (the `type` and `randomize` entries left out).
fn numeric_paths(json: &Value, prefix: &str, out: &mut Vec<String>) {
    let join = |key: &str| {
        if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        }
    };
    match json {
        Value::Number(_) => out.push(prefix.to_string()),
        Value::Object(m) => {
            for (k, v) in m {
                if prefix.is_empty() && (k == "type" || k == "randomize") {
                    continue;
                }
                numeric_paths(v, &join(k), out);
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                numeric_paths(v, &join(&i.to_string()), out);
            }
        }
        _ => {}
    }
}

/// Resolves parameter `name` of scene agent `agent` (fitted to the track `label`).
pub(super) fn resolve(
    scene: &Scene,
    agent: &SceneAgent,
    label: &str,
    name: &str,
    given: Option<[f64; 2]>,
) -> Result<Parameter, FitError> {
    let refuse = |message: String| FitError::Parameter {
        agent: label.to_string(),
        message,
    };
    let (initial, integer, randomized) = if BODY_PARAMETERS.contains(&name) {
        let l = &agent.spec.limits;
        let value = match name {
            "radius" => agent.spec.radius,
            "v_min" => l.v_min,
            "v_max" => l.v_max,
            "a_max" => l.a_max,
            _ => l.w_max,
        };
        let range = match &agent.profile {
            Some(p) => scene.profile(p).ok().and_then(|(profile, _, _)| {
                profile
                    .randomize
                    .fields()
                    .into_iter()
                    .find(|(f, _)| *f == name)
                    .and_then(|(_, r)| r)
            }),
            None => None,
        };
        (
            value,
            false,
            range.map(|r| (r, BoundsFrom::ProfileRandomize)),
        )
    } else {
        let json = planner_json(agent)?;
        let Some(Value::Number(n)) = lookup(&json, name) else {
            let mut known: Vec<String> = BODY_PARAMETERS.iter().map(|s| s.to_string()).collect();
            numeric_paths(&json, "", &mut known);
            return Err(refuse(format!(
                "`{name}` is no numeric parameter of its body or of its `{}` planner (as its profile or entry gives it); allowed: {}",
                agent.planner_type(),
                known.join(", ")
            )));
        };
        let range = lookup(&json, &format!("randomize.{name}"))
            .and_then(|r| serde_json::from_value::<[f64; 2]>(r.clone()).ok());
        (
            n.as_f64().unwrap_or(f64::NAN),
            n.is_u64() || n.is_i64(),
            range.map(|r| (r, BoundsFrom::PlannerRandomize)),
        )
    };
    let (bounds, bounds_from) = match (given, randomized) {
        (Some(b), _) => (b, BoundsFrom::Given),
        (None, Some(r)) => r,
        (None, None) if initial != 0.0 && initial.is_finite() => {
            let (a, b) = (initial * 0.5, initial * 2.0);
            ([a.min(b), a.max(b)], BoundsFrom::Default)
        }
        (None, None) => {
            return Err(refuse(format!(
                "`{name}` is {initial} and has no range to search: give one, `--bounds {name}=LOW:HIGH`"
            )));
        }
    };
    let [lo, hi] = bounds;
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(refuse(format!(
            "the range of `{name}` must be two finite numbers, low <= high (got {lo}:{hi})"
        )));
    }
    Ok(Parameter {
        agent: label.to_string(),
        name: name.to_string(),
        initial,
        bounds,
        bounds_from,
        integer,
    })
}

/// Writes `values` (one per parameter, in order) of the scene agents `targets[i]` into
/// `file`: body parameters into the agent's entry, planner parameters into an inline
/// planner built from the agent's resolved one (its `randomize` range of a fitted
/// parameter dropped, so the value is not drawn again).
pub(super) fn apply(
    scene: &Scene,
    file: &mut SceneFile,
    params: &[(usize, &Parameter)],
    values: &[f64],
) -> Result<(), FitError> {
    let mut planners: BTreeMap<usize, Value> = BTreeMap::new();
    for (&(k, p), &v) in params.iter().zip(values) {
        let v = if p.integer { v.round() } else { v };
        let entry = &mut file.agents[k];
        if BODY_PARAMETERS.contains(&p.name.as_str()) {
            if p.name == "radius" {
                entry.radius = Some(v);
                continue;
            }
            let limits = entry.limits.get_or_insert_with(Default::default);
            let slot = match p.name.as_str() {
                "v_min" => &mut limits.v_min,
                "v_max" => &mut limits.v_max,
                "a_max" => &mut limits.a_max,
                _ => &mut limits.w_max,
            };
            *slot = Some(v);
            continue;
        }
        let json = match planners.entry(k) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                e.insert(planner_json(&scene.agents[k])?)
            }
        };
        if let Some(Value::Object(r)) = lookup_mut(json, "randomize") {
            r.remove(&p.name);
        }
        let number = if p.integer {
            serde_json::Number::from(v as i64)
        } else {
            serde_json::Number::from_f64(v).unwrap_or_else(|| serde_json::Number::from(0))
        };
        if let Some(slot) = lookup_mut(json, &p.name) {
            *slot = Value::Number(number);
        }
    }
    for (k, json) in planners {
        let config: Arc<dyn PlannerConfig> = scene
            .registry
            .scope(|| crate::scene::planner_from_json(json))
            .map_err(|e| FitError::Parameter {
                agent: scene.agents[k].spec.name.clone(),
                message: format!("its planner does not take the fitted values: {e}"),
            })?;
        file.agents[k].planner = Some(config);
    }
    Ok(())
}
