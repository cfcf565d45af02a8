//! Recorders a run's observer calls between steps: they only read the simulation, so a
//! run records the same trajectory with or without them.

use std::collections::HashMap;

use super::{PlanLog, PlanRecord, STATE_SCALE, status_code};
use crate::agent::AgentId;
use crate::dynamics::State;
use crate::sim::{AgentStatus, Simulation};

/// Every agent's state and status at every frame, as `f32` on the grid of
/// [`STATE_SCALE`] (the trajectory CSV keeps full precision).
#[derive(Debug, Clone, Default)]
pub struct FrameRecorder {
    states: Vec<[f32; 4]>,
    status: Vec<u8>,
}

fn row(s: &State) -> [f32; 4] {
    [s.x as f32, s.y as f32, s.theta as f32, s.v as f32]
}

/// A frame's state on the replay's grid ([`STATE_SCALE`]: 1 mm, 0.1 mrad, 1 mm/s), so
/// that the page's integer deltas hold it exactly.
fn frame_row(s: &State) -> [f32; 4] {
    let v = [s.x, s.y, s.theta, s.v];
    std::array::from_fn(|c| dequantise(quantise(v[c], STATE_SCALE[c]), STATE_SCALE[c]))
}

/// `x` in units of `1 / scale`, rounded (saturating; non-finite as 0).
pub(super) fn quantise(x: f64, scale: f64) -> i32 {
    let q = (x * scale).round();
    if q.is_finite() {
        q.clamp(i32::MIN as f64, i32::MAX as f64) as i32
    } else {
        0
    }
}

/// The value of `q` units of `1 / scale`.
pub(super) fn dequantise(q: i32, scale: f64) -> f32 {
    (q as f64 / scale) as f32
}

impl FrameRecorder {
    /// A recorder holding the current frame.
    pub fn new(sim: &Simulation) -> Self {
        let mut r = Self::default();
        r.record(sim);
        r
    }

    /// Records the current frame.
    pub fn record(&mut self, sim: &Simulation) {
        let w = sim.world();
        self.states.extend(w.states.iter().map(frame_row));
        self.status.extend(w.status.iter().map(|s| status_code(*s)));
    }

    /// The recorded states and status codes, frame-major.
    pub fn finish(self) -> (Vec<[f32; 4]>, Vec<u8>) {
        (self.states, self.status)
    }
}

/// What every deciding agent's planner returned at every step.
#[derive(Debug, Clone, Default)]
pub struct PlanRecorder {
    log: PlanLog,
    diagnostic_index: HashMap<&'static str, u16>,
    status_index: HashMap<String, u32>,
    /// Who was active at the last recorded frame (they decide the next step), and its index.
    active: Vec<bool>,
    frame: u64,
}

impl PlanRecorder {
    /// A recorder started at the current frame (before any step).
    pub fn new(sim: &Simulation) -> Self {
        let mut r = Self::default();
        r.note_active(sim);
        r
    }

    fn note_active(&mut self, sim: &Simulation) {
        let w = sim.world();
        self.active.clear();
        self.active
            .extend(w.status.iter().map(|s| *s == AgentStatus::Active));
        self.frame = w.step;
    }

    /// Records the plans of the step just taken: those of the agents that were active
    /// before it (an agent whose planner failed has none).
    pub fn record(&mut self, sim: &Simulation) {
        let step = self.frame as u32;
        for (i, active) in self.active.iter().enumerate() {
            if !active {
                continue;
            }
            let Some(plan) = sim.last_plan(AgentId(i)) else {
                continue;
            };
            let status = plan.status.as_ref().map(|s| {
                let next = self.log.statuses.len() as u32;
                *self.status_index.entry(s.to_string()).or_insert_with(|| {
                    self.log.statuses.push(s.to_string());
                    next
                })
            });
            let diagnostics = plan
                .diagnostics
                .iter()
                .filter_map(|(name, v)| {
                    let next = self.log.diagnostics.len();
                    let k = match self.diagnostic_index.get(name) {
                        Some(k) => *k,
                        None if next < u16::MAX as usize => {
                            self.log.diagnostics.push(name.to_string());
                            self.diagnostic_index.insert(name, next as u16);
                            next as u16
                        }
                        // More distinct names than an index holds: the rest are dropped.
                        None => return None,
                    };
                    Some((k, *v as f32))
                })
                .collect();
            self.log.records.push(PlanRecord {
                step,
                agent: i as u32,
                status,
                diagnostics,
                trajectory: plan.trajectory.iter().map(row).collect(),
                predictions: plan
                    .predictions
                    .iter()
                    .map(|p| (p.agent.0 as u32, p.states.iter().map(row).collect()))
                    .collect(),
            });
        }
        self.note_active(sim);
    }

    /// The recorded plans.
    pub fn finish(self) -> PlanLog {
        self.log
    }
}
