//! The world: the plain data of a running episode, which anyone may read and only
//! [`Simulation::step`](super::Simulation::step) changes.

use std::sync::Arc;

use crate::agent::AgentSpec;
use crate::dynamics::State;
use crate::map::Map;

use super::AgentStatus;

/// The data of a running episode: map, agents, their states and status.
#[derive(Debug, Clone)]
pub struct World {
    /// Boundary and obstacles (shared with whoever built the scene).
    pub map: Arc<Map>,
    /// Everything fixed about each agent; `agents[i].id` is `AgentId(i)`.
    pub agents: Vec<AgentSpec>,
    /// Each agent's state now, by index.
    pub states: Vec<State>,
    /// Each agent's status now, by index.
    pub status: Vec<AgentStatus>,
    /// Steps taken so far.
    pub step: u64,
}
