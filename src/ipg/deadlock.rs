//! Deadlock detection and resolution of the `ipg` planner: when ego and neighbours make
//! no progress over a window, the ego (with some probability) raises its safety distance
//! or assumes the others yield ([`DeadlockConfig`]).

use std::collections::BTreeMap;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::{DeadlockConfig, DeadlockStrategy};
use crate::agent::AgentId;
use crate::geometry::Vec2;
use crate::planner::Observation;

/// (step, ego position, neighbour positions): one entry of the deadlock window.
type Snapshot = (u64, Vec2, Vec<(AgentId, Vec2)>);

/// The deadlock state of one agent.
#[derive(Debug, Default)]
pub(super) struct Deadlock {
    /// (step, ego position, neighbour positions) over the deadlock window.
    history: Vec<Snapshot>,
    /// Step until which the raised safety distance holds.
    pub(super) raised_until: Option<u64>,
    /// Agents assumed to yield (aggressive planning): id -> step since.
    pub(super) yielding: BTreeMap<AgentId, u64>,
}

impl Deadlock {
    /// Watches progress and starts a resolution when ego and neighbours are stuck
    /// (`neighbours` index `obs.others`); true when one started. On a deadlock,
    /// `first` (giving way) is tried before the resolutions of `d`; `rng` is drawn from
    /// only when those are.
    pub(super) fn update(
        &mut self,
        d: DeadlockConfig,
        rng: &mut ChaCha8Rng,
        obs: &Observation<'_>,
        neighbours: &[usize],
        first: impl FnOnce() -> bool,
    ) -> bool {
        // Agents assumed to yield that move again get their real goals back.
        self.yielding.retain(|id, since| {
            let moving = obs
                .others
                .iter()
                .find(|o| o.id == *id)
                .is_some_and(|o| o.state.v.abs() > d.revert_speed);
            !(moving && obs.step > *since + 5) && obs.step < *since + d.hold as u64
        });
        if !d.enabled {
            return false;
        }
        let p = obs.ego.state.position();
        let near: Vec<(AgentId, Vec2)> = neighbours
            .iter()
            .map(|&k| (obs.others[k].id, obs.others[k].state.position()))
            .collect();
        self.history.push((obs.step, p, near));
        if self.history.len() > d.window {
            self.history.remove(0);
        }
        if self.history.len() < d.window || neighbours.is_empty() {
            return false;
        }
        let at_goal = (p - obs.ego.goal.position()).norm() <= 2.0 * obs.ego.goal.tolerance;
        let (_, p0, near0) = &self.history[0];
        let ego_stuck = (p - p0).norm() < d.displacement;
        let others_stuck = self.history.last().is_some_and(|(_, _, now)| {
            now.iter().all(|(id, q)| {
                near0
                    .iter()
                    .find(|(i, _)| i == id)
                    .is_none_or(|(_, q0)| (q - q0).norm() < d.displacement)
            })
        });
        if at_goal || !ego_stuck || !others_stuck {
            return false;
        }
        self.history.clear();
        if first() {
            return true;
        }
        if rng.random::<f64>() >= d.probability {
            return false;
        }
        let strategy = match d.strategy {
            DeadlockStrategy::Either => {
                if rng.random::<bool>() {
                    DeadlockStrategy::RaiseSafety
                } else {
                    DeadlockStrategy::Aggressive
                }
            }
            s => s,
        };
        match strategy {
            DeadlockStrategy::RaiseSafety => self.raised_until = Some(obs.step + d.hold as u64),
            _ => {
                for &k in neighbours {
                    self.yielding.insert(obs.others[k].id, obs.step);
                }
            }
        }
        true
    }

    /// True while a raised safety distance holds at `step`.
    pub(super) fn raised(&self, step: u64) -> bool {
        self.raised_until.is_some_and(|s| step < s)
    }

    /// Forgets the window and every resolution.
    pub(super) fn clear(&mut self) {
        self.history.clear();
        self.raised_until = None;
        self.yielding.clear();
    }
}
