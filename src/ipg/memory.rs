//! Remembered agents: others that dropped out of sight are kept, standing where they
//! were last seen, for `memory` seconds (see [`IpgConfig::memory`](super::IpgConfig::memory)).

use std::collections::BTreeMap;

use crate::agent::AgentId;
use crate::planner::{Observation, ObservedAgent};

/// The others an agent has seen: id -> (step last seen, what was seen).
#[derive(Debug, Default)]
pub(super) struct Memory {
    seen: BTreeMap<AgentId, (u64, ObservedAgent)>,
}

impl Memory {
    /// The agents in view plus those seen within `memory` seconds, standing where they
    /// were last seen; nearest first, ties by id (as observations are).
    pub(super) fn remember(&mut self, memory: f64, obs: &Observation<'_>) -> Vec<ObservedAgent> {
        let keep = (memory / obs.dt).round() as u64;
        for o in obs.others {
            self.seen.insert(o.id, (obs.step, *o));
        }
        self.seen
            .retain(|_, (step, _)| obs.step.saturating_sub(*step) <= keep && keep > 0);
        let mut all: Vec<ObservedAgent> = obs.others.to_vec();
        for (step, o) in self.seen.values() {
            if *step != obs.step {
                let mut o = *o;
                o.state.v = 0.0;
                all.push(o);
            }
        }
        let p = obs.ego.state.position();
        all.sort_by(|a, b| {
            let da = (a.state.position() - p).norm();
            let db = (b.state.position() - p).norm();
            da.total_cmp(&db).then(a.id.cmp(&b.id))
        });
        all
    }

    /// Forgets everyone.
    pub(super) fn clear(&mut self) {
        self.seen.clear();
    }
}
