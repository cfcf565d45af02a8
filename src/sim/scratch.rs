//! The buffers a step reuses from the last: derived from the world or only speeding the
//! next step up, never a source of results.

use crate::dynamics::State;
use crate::planner::ObservedAgent;
use crate::spatial::SpatialGrid;

use super::World;
use super::perception::{Perceived, Snapshot, fill_bodies};

/// The per-step buffers of a [`Simulation`](super::Simulation), kept so that large crowds
/// do not allocate them each step.
pub(super) struct StepScratch {
    /// Where each agent moves this step, swapped with `world.states` once all have moved.
    pub(super) next_states: Vec<State>,
    /// Per agent, what its next observation starts from (see [`Perceived`]).
    pub(super) perceived: Vec<Perceived>,
    /// The position of every agent present when the collision check built it, after each
    /// move: positions do not change again before the next step reads it (agents that
    /// left since are filtered by the queries).
    pub(super) grid: SpatialGrid,
    /// Every agent as others observe it, as the world is now: refreshed once the step's
    /// collisions and goals have settled states and status.
    pub(super) bodies: Vec<ObservedAgent>,
    /// Whether an agent left the scene since the collision check gathered the next
    /// observations' candidates (they must then be filtered again).
    pub(super) removed_since_gather: bool,
}

impl StepScratch {
    /// Buffers for `n` agents, with an empty grid and no bodies yet.
    pub(super) fn new(n: usize) -> Self {
        Self {
            next_states: Vec::new(),
            perceived: vec![Perceived::default(); n],
            grid: SpatialGrid::build(std::iter::empty(), 1.0, 1.0),
            bodies: Vec::new(),
            removed_since_gather: false,
        }
    }

    /// The snapshot the next step's agents observe.
    pub(super) fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            grid: &self.grid,
            bodies: &self.bodies,
        }
    }

    /// Refreshes the observed bodies from the world as it is now.
    pub(super) fn refresh_bodies(&mut self, world: &World) {
        fill_bodies(world, &mut self.bodies);
    }
}
