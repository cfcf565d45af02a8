//! The world (data) and its two-phase step (pipeline).
//!
//! Each [`Simulation::step`]: (1) every active agent observes one snapshot and its
//! planner decides; (2) its control is applied into a second state buffer (1 and 2 in one
//! parallel pass, each agent writing only its own entries), which becomes the world's
//! states once all have moved; (3) collisions, goals and the end of the episode are
//! checked. Nothing in phase 1 sees a result of phase 2, and events are reported in agent
//! order, so the outcome does not depend on thread count or order.
//!
//! As in rapier, the data ([`World`], in `world`) is apart from the pipeline: `perception`
//! (the snapshot and who sees whom), `decide` (decide and move), `collisions`, `goals`
//! (arrivals and the end of the episode), with the buffers a step reuses in `scratch`;
//! `record` holds what an episode records and `settings` what it is told.

mod collisions;
mod decide;
mod goals;
mod perception;
mod record;
mod scratch;
mod settings;
#[cfg(test)]
mod tests;
mod world;

use std::sync::Arc;

use crate::agent::{AgentId, AgentSpec};
use crate::dynamics::{Control, State};
use crate::map::Map;
use crate::planner::{Deadline, ObservedAgent, Plan, Planner};

use collisions::Contact;
use scratch::StepScratch;

pub use collisions::CONTACT_TOLERANCE;
pub use record::{AgentMetrics, AgentStatus, EndReason, Event, EventKind, Outcome};
pub use settings::{OnCollision, OnGoal, OnPlannerError, SimSettings};
pub use world::World;

/// Errors from driving a simulation by hand.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// No agent has this id.
    #[error("no agent with id {0}")]
    NoSuchAgent(AgentId),
    /// The agent's planner is not `external`, so it takes no control from outside.
    #[error("agent {0} is not externally controlled (planner type is not `external`)")]
    NotExternal(AgentId),
    /// [`Simulation::new`] got different numbers of agents, states and planners.
    #[error("{agents} agents but {planners} planners")]
    Mismatch {
        /// How many agents.
        agents: usize,
        /// How many planners.
        planners: usize,
    },
    /// With `plan_timeout`, a planner's thread could not be started.
    #[error("{0}")]
    Threads(String),
}

/// A world plus its planners and the stepping pipeline.
pub struct Simulation {
    settings: SimSettings,
    world: World,
    planners: Vec<Box<dyn Planner>>,
    last_plans: Vec<Option<Plan>>,
    /// The buffers a step reuses: the second state buffer, the snapshot's grid and
    /// bodies, each agent's perception state.
    scratch: StepScratch,
    metrics: Vec<AgentMetrics>,
    events: Vec<Event>,
    /// The contacts of the last check, sorted: one that continues is not a new event.
    contacts: Vec<(usize, Contact)>,
    end: Option<EndReason>,
}

impl Simulation {
    /// Starts an episode. `planners[i]` drives `agents[i]`; ids must equal indices.
    pub fn new(
        settings: SimSettings,
        map: Arc<Map>,
        agents: Vec<AgentSpec>,
        states: Vec<State>,
        planners: Vec<Box<dyn Planner>>,
    ) -> Result<Self, SimError> {
        if agents.len() != planners.len() || agents.len() != states.len() {
            return Err(SimError::Mismatch {
                agents: agents.len(),
                planners: planners.len(),
            });
        }
        let n = agents.len();
        let planners = match settings.plan_timeout {
            Some(budget) => planners
                .into_iter()
                .map(|mut p| -> Result<Box<dyn Planner>, SimError> {
                    if p.as_external().is_some() {
                        return Ok(p); // driven from outside: nothing to wait for
                    }
                    let guarded = Deadline::new(p, budget, map.clone())
                        .map_err(|e| SimError::Threads(e.0))?;
                    Ok(Box::new(guarded))
                })
                .collect::<Result<Vec<_>, _>>()?,
            None => planners,
        };
        let status = agents
            .iter()
            .map(|a| match a.enter_step {
                0 => AgentStatus::Active,
                _ => AgentStatus::Waiting,
            })
            .collect();
        let mut sim = Self {
            settings,
            world: World {
                map,
                agents,
                states,
                status,
                step: 0,
            },
            planners,
            last_plans: vec![None; n],
            scratch: StepScratch::new(n),
            metrics: vec![AgentMetrics::new(); n],
            events: Vec::new(),
            contacts: Vec::new(),
            end: None,
        };
        sim.scratch.next_states.clone_from(&sim.world.states);
        sim.settle(false);
        Ok(sim)
    }

    /// The settings it was started with.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }
    /// The world as it is now.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// Every event so far, in the order they happened (within a step: planner errors,
    /// collisions, arrivals, each in agent order).
    pub fn events(&self) -> &[Event] {
        &self.events
    }
    /// Each agent's measurements so far, by index.
    pub fn metrics(&self) -> &[AgentMetrics] {
        &self.metrics
    }
    /// The plan each agent made in the last step (None before the first or when it failed).
    pub fn last_plan(&self, id: AgentId) -> Option<&Plan> {
        self.last_plans.get(id.0).and_then(|p| p.as_ref())
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.world.step as f64 * self.settings.dt
    }
    /// Why the episode ended, once it has.
    pub fn end_reason(&self) -> Option<EndReason> {
        self.end
    }
    /// Whether the episode has ended (further steps do nothing).
    pub fn is_done(&self) -> bool {
        self.end.is_some()
    }

    /// Each agent's outcome so far.
    pub fn outcome(&self, id: AgentId) -> Outcome {
        let m = &self.metrics[id.0];
        if m.collided_step.is_some() {
            Outcome::Collided
        } else if m.reached_step.is_some() {
            Outcome::Reached
        } else {
            Outcome::Timeout
        }
    }

    /// Sets the control an `external` agent applies in the next step.
    pub fn set_control(&mut self, id: AgentId, control: Control) -> Result<(), SimError> {
        let p = self
            .planners
            .get_mut(id.0)
            .ok_or(SimError::NoSuchAgent(id))?;
        p.as_external()
            .ok_or(SimError::NotExternal(id))?
            .set(control);
        Ok(())
    }

    /// What agent `id` currently sees of the others (as its planner would), nearest first.
    pub fn observed_agents(&self, id: AgentId) -> Result<Vec<ObservedAgent>, SimError> {
        if id.0 >= self.world.agents.len() {
            return Err(SimError::NoSuchAgent(id));
        }
        Ok(perception::observe(
            &self.world,
            &self.scratch.snapshot(),
            id.0,
        ))
    }

    /// Advances one step. Returns false (and does nothing) once the episode has ended.
    pub fn step(&mut self) -> bool {
        if self.end.is_some() {
            return false;
        }
        let step = self.world.step;
        // Phases 1-3 (snapshot, decide, move): see `decide`.
        let failures = decide::decide_and_move(
            &self.world,
            self.settings.dt,
            &mut self.scratch,
            &mut self.planners,
            &mut self.last_plans,
            &mut self.metrics,
        );
        std::mem::swap(&mut self.world.states, &mut self.scratch.next_states);
        let planner_failed = !failures.is_empty();
        decide::record_planner_errors(failures, step, &self.world, &mut self.events);
        self.world.step += 1;
        self.settle(planner_failed);
        true
    }

    /// Steps until the episode ends, calling `after_step` after each step.
    pub fn run(&mut self, mut after_step: impl FnMut(&Simulation)) -> EndReason {
        while self.step() {
            after_step(self);
        }
        self.end.unwrap_or(EndReason::MaxSteps)
    }

    /// Phases 4-6 on the world as moved (or as given, at the start), then the bodies the
    /// next step observes.
    fn settle(&mut self, planner_failed: bool) {
        goals::enter_waiting(&mut self.world);
        // Collisions first: an agent that arrives by crashing still crashed, even when
        // arriving removes it.
        let collided = collisions::check_collisions(
            &mut self.world,
            self.settings.on_collision,
            &mut self.scratch,
            &mut self.metrics,
            &mut self.contacts,
            &mut self.events,
        );
        let all_at_goal = goals::check_goals(
            &mut self.world,
            self.settings.on_goal,
            &mut self.metrics,
            &mut self.events,
            &mut self.scratch.removed_since_gather,
        );
        // `step` does nothing once the episode has ended, so it has not yet.
        self.end = goals::end_of_episode(
            &self.settings,
            &self.world,
            collided,
            planner_failed,
            all_at_goal,
        );
        self.scratch.refresh_bodies(&self.world);
    }
}
