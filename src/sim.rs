//! The world (data) and its two-phase step (pipeline).
//!
//! Each [`Simulation::step`]: (1) every active agent observes one snapshot and its
//! planner decides; (2) its control is applied into a second state buffer (1 and 2 in one
//! parallel pass, each agent writing only its own entries), which becomes the world's
//! states once all have moved; (3) collisions, goals and the end of the episode are
//! checked. Nothing in phase 1 sees a result of phase 2, and events are reported in agent
//! order, so the outcome does not depend on thread count or order.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::{AgentId, AgentSpec};
use crate::dynamics::{Control, State};
use crate::geometry::Vec2;
use crate::map::Map;
use crate::planner::{EgoView, Observation, ObservedAgent, Plan, Planner, PlannerError};
use crate::spatial::SpatialGrid;

/// What happens when something collides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnCollision {
    /// End the episode (default).
    #[default]
    Stop,
    /// The agents involved stop where they are and stay as static occupants.
    Freeze,
    /// Record the event and go on.
    Continue,
}

/// What happens to an agent that reached its goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnGoal {
    /// It stays at its goal as a static occupant others must avoid (default).
    #[default]
    Stay,
    /// It leaves the scene.
    Remove,
    /// It keeps planning and moving, as the agents of RVO2's examples do: others go on
    /// avoiding it as a moving agent, and it may be pushed off its goal and come back. Its
    /// arrival is recorded the first time; the episode ends at the first step at which
    /// every active agent is at its goal (RVO2's `reachedGoal`).
    Continue,
}

/// What happens when a planner fails (error, panic, unusable control).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnPlannerError {
    /// The agent brakes this step and the episode goes on (default).
    #[default]
    Brake,
    /// The agent brakes and the episode ends after this step.
    Stop,
}

/// Episode-level settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Step length (s). Default 0.1.
    pub dt: f64,
    /// The episode ends after this many steps. Default 400.
    pub max_steps: u64,
    pub on_collision: OnCollision,
    pub on_goal: OnGoal,
    pub on_planner_error: OnPlannerError,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            dt: 0.1,
            max_steps: 400,
            on_collision: OnCollision::Stop,
            on_goal: OnGoal::Stay,
            on_planner_error: OnPlannerError::Brake,
        }
    }
}

/// Where an agent is in its episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentStatus {
    /// Planning and moving.
    Active,
    /// At its goal; a static occupant.
    Reached,
    /// Stopped by a collision under `on_collision: freeze`; a static occupant.
    Frozen,
    /// Gone from the scene (reached its goal under `on_goal: remove`).
    Removed,
}

impl AgentStatus {
    /// The name used in files (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            AgentStatus::Active => "active",
            AgentStatus::Reached => "reached",
            AgentStatus::Frozen => "frozen",
            AgentStatus::Removed => "removed",
        }
    }
    /// Still occupies space.
    pub fn is_present(self) -> bool {
        self != AgentStatus::Removed
    }
}

/// Kinds of recorded events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Two agents overlap (recorded when contact begins).
    AgentCollision,
    /// An agent overlaps an obstacle.
    ObstacleCollision,
    /// An agent crosses the boundary.
    BoundaryCollision,
    /// An agent reached its goal.
    GoalReached,
    /// A planner failed; the agent braked.
    PlannerError,
}

impl EventKind {
    pub fn is_collision(self) -> bool {
        matches!(
            self,
            EventKind::AgentCollision | EventKind::ObstacleCollision | EventKind::BoundaryCollision
        )
    }
}

/// Something that happened at a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// The step after which it was detected (states of row `step` show it).
    pub step: u64,
    pub kind: EventKind,
    pub agents: Vec<AgentId>,
    /// The obstacle involved (index in the scene's list).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<usize>,
    /// Where (m): contact midpoint or the agent's position.
    pub position: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// No agent is active any more (under `on_goal: continue`: every active agent is at
    /// its goal).
    AllDone,
    /// A collision under `on_collision: stop`.
    Collision,
    /// A planner failed under `on_planner_error: stop`.
    PlannerError,
    /// `max_steps` were taken.
    MaxSteps,
}

impl EndReason {
    /// The name used in files (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            EndReason::AllDone => "all_done",
            EndReason::Collision => "collision",
            EndReason::PlannerError => "planner_error",
            EndReason::MaxSteps => "max_steps",
        }
    }
}

/// Running per-agent measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentMetrics {
    /// Distance travelled (m).
    pub path_length: f64,
    /// Smallest surface-to-surface distance to another agent seen (m); +inf if none near.
    pub min_agent_clearance: f64,
    /// Smallest distance from the body to an obstacle or the boundary (m).
    pub min_obstacle_clearance: f64,
    /// Step at which the goal was reached.
    pub reached_step: Option<u64>,
    /// First step with a collision.
    pub collided_step: Option<u64>,
    pub planner_errors: u64,
}

impl AgentMetrics {
    fn new() -> Self {
        Self {
            path_length: 0.0,
            min_agent_clearance: f64::INFINITY,
            min_obstacle_clearance: f64::INFINITY,
            reached_step: None,
            collided_step: None,
            planner_errors: 0,
        }
    }
    /// The smaller of the two clearances.
    pub fn min_clearance(&self) -> f64 {
        self.min_agent_clearance.min(self.min_obstacle_clearance)
    }
}

/// An agent's final classification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Reached its goal and never collided.
    Reached,
    /// Was in at least one collision.
    Collided,
    /// Did not reach its goal before the episode ended.
    Timeout,
}

impl Outcome {
    /// The name used in files (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Collided => "collided",
            Outcome::Timeout => "timeout",
        }
    }
}

/// Overlaps smaller than this (m) are touching, not colliding: bodies that a planner keeps
/// exactly in contact (ORCA does) differ from it only by rounding.
pub const CONTACT_TOLERANCE: f64 = 1e-9;
/// Surface-to-surface distance within which agent clearance is tracked (m).
const CLEARANCE_SEARCH: f64 = 5.0;

/// The data of a running episode: map, agents, their states and status.
#[derive(Debug, Clone)]
pub struct World {
    pub map: Arc<Map>,
    pub agents: Vec<AgentSpec>,
    pub states: Vec<State>,
    pub status: Vec<AgentStatus>,
    /// Steps taken so far.
    pub step: u64,
}

/// Errors from driving a simulation by hand.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("no agent with id {0}")]
    NoSuchAgent(AgentId),
    #[error("agent {0} is not externally controlled (planner type is not `external`)")]
    NotExternal(AgentId),
    #[error("{agents} agents but {planners} planners")]
    Mismatch { agents: usize, planners: usize },
}

/// A world plus its planners and the stepping pipeline.
pub struct Simulation {
    settings: SimSettings,
    world: World,
    planners: Vec<Box<dyn Planner>>,
    last_plans: Vec<Option<Plan>>,
    /// Where each agent moves this step, swapped with `world.states` once all have moved.
    next_states: Vec<State>,
    /// Per agent, what its next observation starts from (see [`Perceived`]).
    perceived: Vec<Perceived>,
    /// The position of every agent present when the collision check built it, after each
    /// move: positions do not change again before the next step reads it (agents that
    /// left since are filtered by the queries).
    grid: SpatialGrid,
    /// Every agent as others observe it, as the world is now: refreshed once the step's
    /// collisions and goals have settled states and status (a buffer kept so that large
    /// crowds do not allocate it each step).
    bodies: Vec<ObservedAgent>,
    /// Whether an agent left the scene since the collision check gathered the next
    /// observations' candidates (they must then be filtered again).
    removed_since_gather: bool,
    metrics: Vec<AgentMetrics>,
    events: Vec<Event>,
    /// The contacts of the last check, sorted: one that continues is not a new event.
    contacts: Vec<(usize, Contact)>,
    end: Option<EndReason>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Contact {
    Agent(usize),
    Obstacle(usize),
    Boundary,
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
        let mut sim = Self {
            settings,
            world: World {
                map,
                agents,
                states,
                status: vec![AgentStatus::Active; n],
                step: 0,
            },
            planners,
            last_plans: vec![None; n],
            next_states: Vec::new(),
            perceived: vec![Perceived::default(); n],
            grid: SpatialGrid::build(std::iter::empty(), 1.0, 1.0),
            bodies: Vec::new(),
            removed_since_gather: false,
            metrics: vec![AgentMetrics::new(); n],
            events: Vec::new(),
            contacts: Vec::new(),
            end: None,
        };
        sim.next_states.clone_from(&sim.world.states);
        sim.check_collisions();
        let all_at_goal = sim.check_goals();
        sim.check_end(false, all_at_goal);
        fill_bodies(&sim.world, &mut sim.bodies);
        Ok(sim)
    }

    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }
    pub fn world(&self) -> &World {
        &self.world
    }
    pub fn events(&self) -> &[Event] {
        &self.events
    }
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
        let snap = Snapshot {
            grid: &self.grid,
            bodies: &self.bodies,
        };
        Ok(observe(&self.world, &snap, id.0))
    }

    /// A grid of every present agent's current position, in columns as wide as the longest
    /// perception range and rows an eighth of it: a full-range search touches 3 columns, a
    /// k-nearest search or a collision check in a crowd 2 or 3, and each column's rows
    /// near the query are short (of the shapes tried, the fewest instructions per step
    /// in RVO2's Circle while sparse, and within 2% of the fewest in its dense crossing).
    fn build_grid(&self) -> SpatialGrid {
        let w = &self.world;
        let range = w
            .agents
            .iter()
            .map(|a| a.perception.range)
            .fold(0.0f64, f64::max)
            .clamp(4.0, 200.0);
        SpatialGrid::build(
            w.states
                .iter()
                .enumerate()
                .filter(|&(i, _)| w.status[i].is_present())
                .map(|(i, s)| (i, s.position())),
            range / 8.0,
            range,
        )
    }

    /// Advances one step. Returns false (and does nothing) once the episode has ended.
    pub fn step(&mut self) -> bool {
        if self.end.is_some() {
            return false;
        }
        let dt = self.settings.dt;
        let step = self.world.step;
        let snap = Snapshot {
            grid: &self.grid,
            bodies: &self.bodies,
        };

        // Every active agent decides from the same snapshot, then moves, writing where to
        // into `next_states`: no one sees another's move before all have decided, and one
        // parallel pass does both (on two threads each pass costs a wake-up). Failures are
        // reported after, in agent order.
        let world = &self.world;
        let removed = self.removed_since_gather;
        let failures: Vec<(usize, PlannerError, State)> = self
            .planners
            .par_iter_mut()
            .zip(self.perceived.par_iter_mut())
            .zip(self.last_plans.par_iter_mut())
            .zip(self.metrics.par_iter_mut())
            .zip(self.next_states.par_iter_mut())
            .enumerate()
            // Perception buffers per rayon job, reused across its agents.
            .map_init(
                || (Vec::<(u64, usize)>::new(), Vec::new()),
                |(seen, others), (i, ((((planner, perceived), last_plan), m), next))| {
                    let before = world.states[i];
                    if world.status[i] != AgentStatus::Active {
                        *next = before;
                        return None;
                    }
                    perceived.limit = planner.max_observed().unwrap_or(usize::MAX);
                    observe_into(world, &snap, i, perceived, removed, seen, others);
                    let spec = &world.agents[i];
                    let obs = Observation {
                        step,
                        time: step as f64 * dt,
                        dt,
                        ego: EgoView {
                            id: spec.id,
                            state: before,
                            velocity: snap.bodies[i].velocity,
                            radius: spec.radius,
                            goal: spec.goal,
                            limits: spec.limits,
                            dynamics: spec.dynamics,
                        },
                        others,
                        map: &world.map,
                    };
                    let decision = catch_unwind(AssertUnwindSafe(|| planner.plan(&obs)))
                        .unwrap_or_else(|panic| Err(PlannerError(panic_message(&panic))));
                    let moved = decision.and_then(|plan| {
                        let after = spec
                            .dynamics
                            .step(&before, &plan.control, &spec.limits, dt)
                            .map_err(|e| PlannerError(format!("unusable control: {e}")))?;
                        if !after.is_finite() {
                            return Err(PlannerError("control drove the state non-finite".into()));
                        }
                        Ok((plan, after))
                    });
                    let (after, failure) = match moved {
                        Ok((plan, after)) => {
                            if let Some(old) = last_plan.replace(plan) {
                                planner.recycle(old);
                            }
                            (after, None)
                        }
                        Err(e) => {
                            *last_plan = None;
                            m.planner_errors += 1;
                            let brake = spec.dynamics.brake(&before, &spec.limits, dt);
                            let after = match spec.dynamics.step(&before, &brake, &spec.limits, dt)
                            {
                                Ok(s) if s.is_finite() => s,
                                // Cannot brake sensibly (absurd dt or limits): stand still.
                                _ => State { v: 0.0, ..before },
                            };
                            (after, Some((i, e, before)))
                        }
                    };
                    m.path_length += (after.position() - before.position()).norm();
                    *next = after;
                    failure
                },
            )
            .flatten()
            .collect();
        std::mem::swap(&mut self.world.states, &mut self.next_states);
        let planner_failed = !failures.is_empty();
        for (i, e, state) in failures {
            tracing::warn!(agent = i, step, "planner failed, braking: {e}");
            self.events.push(Event {
                step: step + 1,
                kind: EventKind::PlannerError,
                agents: vec![self.world.agents[i].id],
                obstacle: None,
                position: [state.x, state.y],
                message: Some(e.0),
            });
        }
        self.world.step += 1;

        // Collisions first: an agent that arrives by crashing still crashed, even when
        // arriving removes it.
        self.check_collisions();
        let all_at_goal = self.check_goals();
        self.check_end(planner_failed, all_at_goal);
        fill_bodies(&self.world, &mut self.bodies);
        true
    }

    /// Steps until the episode ends, calling `after_step` after each step.
    pub fn run(&mut self, mut after_step: impl FnMut(&Simulation)) -> EndReason {
        while self.step() {
            after_step(self);
        }
        self.end.unwrap_or(EndReason::MaxSteps)
    }

    /// Records arrivals; returns whether every active agent is at its goal now.
    fn check_goals(&mut self) -> bool {
        let step = self.world.step;
        let mut all_at_goal = true;
        for i in 0..self.world.agents.len() {
            if self.world.status[i] != AgentStatus::Active {
                continue;
            }
            let spec = &self.world.agents[i];
            let s = &mut self.world.states[i];
            if !spec.goal.is_reached(s) {
                all_at_goal = false;
                continue;
            }
            if self.metrics[i].reached_step.is_some() {
                continue; // `on_goal: continue`: back at (or still at) its goal
            }
            match self.settings.on_goal {
                OnGoal::Stay => {
                    s.v = 0.0;
                    self.world.status[i] = AgentStatus::Reached;
                }
                OnGoal::Remove => {
                    s.v = 0.0;
                    self.world.status[i] = AgentStatus::Removed;
                    self.removed_since_gather = true;
                }
                OnGoal::Continue => {}
            }
            self.metrics[i].reached_step = Some(step);
            self.events.push(Event {
                step,
                kind: EventKind::GoalReached,
                agents: vec![spec.id],
                obstacle: None,
                position: [s.x, s.y],
                message: None,
            });
        }
        all_at_goal
    }

    fn check_collisions(&mut self) {
        let w = &self.world;
        let step = w.step;
        let max_r = w.agents.iter().map(|a| a.radius).fold(0.0f64, f64::max);
        self.grid = self.build_grid();
        self.removed_since_gather = false;
        let grid = &self.grid;
        // Each agent updates only its own metrics, so agents are checked in parallel; the
        // events are sorted below, so the threads' order does not matter. The same scan
        // gathers the candidates of each active agent's next observation (positions do not
        // change before it): one grid search per agent and step instead of two.
        let mut new_events: Vec<(usize, Contact, Vec2)> = self
            .metrics
            .par_iter_mut()
            .zip(self.perceived.par_iter_mut())
            .enumerate()
            .fold(Vec::new, |mut new_events, (i, (m, perceived))| {
                perceived.gathered_radius = None;
                if !w.status[i].is_present() {
                    return new_events;
                }
                let (pi, ri) = (w.states[i].position(), w.agents[i].radius);
                let track = w.status[i] == AgentStatus::Active;
                // Agents (each contact once, from its lower index). Farther ones can
                // neither touch `i` nor lower its clearance (a running minimum; 1e-9 covers
                // rounding).
                let reach = if track {
                    CLEARANCE_SEARCH.min(m.min_agent_clearance + 1e-9)
                } else {
                    0.0
                };
                let contact_radius = ri + max_r + reach.max(0.0);
                // As `SpatialGrid::for_each_within` tests (square root only near the rim).
                let contact_reject = contact_radius * contact_radius * (1.0 + 1e-12);
                let viewer = Viewer::new(w, i);
                let range = w.agents[i].perception.range;
                let sight_radius = if track {
                    viewer.start_radius(perceived.limit, &perceived.nearest)
                } else {
                    0.0
                };
                let gathered = &mut perceived.gathered;
                gathered.clear();
                // Padded so that the contact test below sees every point it would on its own.
                let radius = (contact_radius * (1.0 + 1e-9)).max(sight_radius);
                // Everything within it is a candidate, up to the perception range (a
                // search from it finds the same nearest as one from `sight_radius`).
                let gather_radius = radius.min(range);
                let gather_sq = gather_radius * gather_radius;
                // The grid holds only agents present now.
                grid.gather_within_sq(pi, radius, i, gathered);
                let first = new_events.len();
                for &(d2, j) in gathered.iter() {
                    let d2 = f64::from_bits(d2);
                    if d2 <= contact_reject {
                        let d = d2.sqrt();
                        if d <= contact_radius {
                            let gap = d - ri - w.agents[j].radius;
                            if track {
                                m.min_agent_clearance = m.min_agent_clearance.min(gap);
                            }
                            if j > i && gap < -CONTACT_TOLERANCE {
                                let pj = w.states[j].position();
                                let mid = 0.5 * (pi + pj);
                                new_events.push((i, Contact::Agent(j), mid));
                            }
                        }
                    }
                }
                // In contact order (the grid's is not), so that the pieces arrive sorted.
                new_events[first..].sort_unstable_by_key(|e| e.1);
                // What is left are the candidates of the next observation.
                if !track {
                    gathered.clear();
                } else {
                    if gather_radius < radius || viewer.filters() {
                        gathered.retain(|&(d2, j)| {
                            let d2 = f64::from_bits(d2);
                            d2 <= gather_sq && viewer.sees(j, d2)
                        });
                    }
                    perceived.gathered_radius = Some(gather_radius);
                }
                // Obstacles and boundary.
                let (d_obs, which) = w.map.obstacle_distance(pi);
                let d_wall = w.map.boundary_clearance(pi);
                if track {
                    m.min_obstacle_clearance = m.min_obstacle_clearance.min(d_obs.min(d_wall) - ri);
                }
                // Several obstacles may be touched; record each.
                if d_obs < ri - CONTACT_TOLERANCE {
                    for (k, o) in w.map.obstacles.iter().enumerate() {
                        if Some(k) == which || o.signed_distance(pi) < ri - CONTACT_TOLERANCE {
                            new_events.push((i, Contact::Obstacle(k), pi));
                        }
                    }
                }
                if d_wall < ri - CONTACT_TOLERANCE {
                    new_events.push((i, Contact::Boundary, pi));
                }
                new_events
            })
            .reduce(Vec::new, |mut a, mut b| {
                a.append(&mut b);
                a
            });
        // In agent and contact order, whichever thread found them (each agent's are sorted,
        // and the pieces come in agent order, so this only checks that they are).
        new_events.sort_by_key(|e| (e.0, e.1));
        new_events.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
        // Both sorted: walked together to find the contacts that continue.
        let contacts: Vec<(usize, Contact)> = new_events.iter().map(|e| (e.0, e.1)).collect();
        let mut last = self.contacts.iter().peekable();
        let mut collided = false;
        for (i, c, pos) in new_events {
            while last.next_if(|&&old| old < (i, c)).is_some() {}
            if last.next_if_eq(&&(i, c)).is_some() {
                continue; // contact continues; recorded when it began
            }
            collided = true;
            let (kind, agents, obstacle) = match c {
                Contact::Agent(j) => (
                    EventKind::AgentCollision,
                    vec![AgentId(i), AgentId(j)],
                    None,
                ),
                Contact::Obstacle(k) => (EventKind::ObstacleCollision, vec![AgentId(i)], Some(k)),
                Contact::Boundary => (EventKind::BoundaryCollision, vec![AgentId(i)], None),
            };
            for a in &agents {
                let m = &mut self.metrics[a.0];
                m.collided_step.get_or_insert(step);
                if self.settings.on_collision == OnCollision::Freeze
                    && self.world.status[a.0] == AgentStatus::Active
                {
                    self.world.status[a.0] = AgentStatus::Frozen;
                    self.world.states[a.0].v = 0.0;
                }
            }
            self.events.push(Event {
                step,
                kind,
                agents,
                obstacle,
                position: [pos.x, pos.y],
                message: None,
            });
        }
        self.contacts = contacts;
        if collided && self.settings.on_collision == OnCollision::Stop {
            self.end = Some(EndReason::Collision);
        }
    }

    fn check_end(&mut self, planner_failed: bool, all_at_goal: bool) {
        if self.end.is_some() {
            return;
        }
        if planner_failed && self.settings.on_planner_error == OnPlannerError::Stop {
            self.end = Some(EndReason::PlannerError);
        } else if !self.world.status.contains(&AgentStatus::Active)
            || (self.settings.on_goal == OnGoal::Continue && all_at_goal)
        {
            self.end = Some(EndReason::AllDone);
        } else if self.world.step >= self.settings.max_steps {
            self.end = Some(EndReason::MaxSteps);
        }
    }
}

/// One step's perception index, built once from the snapshot all agents decide from.
struct Snapshot<'a> {
    grid: &'a SpatialGrid,
    /// Every agent as others observe it (one sine and cosine each per step for its
    /// velocity), side by side so that an observation copies from one array.
    bodies: &'a [ObservedAgent],
}

/// Refills `bodies` with every agent as others observe it now.
fn fill_bodies(w: &World, bodies: &mut Vec<ObservedAgent>) {
    bodies.clear();
    bodies.extend(
        w.agents
            .iter()
            .zip(&w.states)
            .zip(&w.status)
            .map(|((spec, state), status)| ObservedAgent {
                id: spec.id,
                state: *state,
                velocity: state.velocity(),
                radius: spec.radius,
                goal_estimate: spec.goal,
                is_static: *status != AgentStatus::Active,
            }),
    );
}

/// The agents `i` sees, nearest first: within range, not behind an obstacle,
/// and not behind it beyond `behind_radius`.
fn observe(w: &World, snap: &Snapshot, i: usize) -> Vec<ObservedAgent> {
    let mut out = Vec::new();
    observe_into(
        w,
        snap,
        i,
        &mut Perceived::default(),
        false,
        &mut Vec::new(),
        &mut out,
    );
    out
}

/// Per agent, what its next observation starts from. Only speed depends on it, never a
/// result.
#[derive(Debug, Clone)]
struct Perceived {
    /// How many of the nearest its planner reads (`usize::MAX`: all).
    limit: usize,
    /// The agents the last search kept (when `limit` was finite).
    nearest: Vec<usize>,
    /// The candidates the collision check gathered for the next observation: every agent
    /// present then, seen, within `gathered_radius` (`None`: nothing gathered), as
    /// (squared distance bits, index).
    gathered: Vec<(u64, usize)>,
    gathered_radius: Option<f64>,
}

impl Default for Perceived {
    fn default() -> Self {
        Self {
            limit: usize::MAX,
            nearest: Vec::new(),
            gathered: Vec::new(),
            gathered_radius: None,
        }
    }
}

/// Agent `i`'s point of view: which others it sees, and from how far its search starts.
struct Viewer<'w> {
    w: &'w World,
    i: usize,
    p: Vec2,
    per: &'w crate::agent::Perception,
    /// Only the rear check needs the heading (sin/cos are not free).
    heading: Vec2,
    check_sight: bool,
    behind_sq: f64,
}

impl<'w> Viewer<'w> {
    fn new(w: &'w World, i: usize) -> Self {
        let s = w.states[i];
        let per = &w.agents[i].perception;
        Viewer {
            w,
            i,
            p: s.position(),
            per,
            heading: if per.rear_occlusion {
                Vec2::new(s.theta.cos(), s.theta.sin())
            } else {
                Vec2::zeros()
            },
            check_sight: per.line_of_sight && !w.map.obstacles.is_empty(),
            behind_sq: per.behind_radius * per.behind_radius,
        }
    }

    /// Whether [`Self::sees`] can be false (for someone in range).
    fn filters(&self) -> bool {
        self.per.rear_occlusion || self.check_sight
    }

    /// Whether the viewer sees agent `j`, present and at squared distance `d2` (the range
    /// is the caller's).
    #[inline]
    fn sees(&self, j: usize, d2: f64) -> bool {
        let q = self.w.states[j].position();
        if self.per.rear_occlusion && d2 > self.behind_sq && (q - self.p).dot(&self.heading) < 0.0 {
            return false;
        }
        !(self.check_sight && !self.w.map.line_of_sight(self.p, q))
    }

    /// Where a search for the `limit` nearest starts: the distance of the farthest of the
    /// last search's `nearest`, when they were `limit` (the disc through it holds at least
    /// `limit` agents, so the `limit` nearest are inside), else the full range. Never
    /// below 1/16 of the range, so that widening ends in a few doublings; padded so that
    /// the farthest stays inside despite rounding.
    fn start_radius(&self, limit: usize, nearest: &[usize]) -> f64 {
        if limit == usize::MAX || nearest.len() < limit {
            return self.per.range;
        }
        let far = nearest
            .iter()
            .filter(|&&j| self.w.status[j].is_present())
            .map(|&j| (self.w.states[j].position() - self.p).norm_squared())
            .fold(0.0f64, f64::max);
        (far.sqrt() * (1.0 + 1e-9))
            .max(self.per.range / 16.0)
            .min(self.per.range)
    }

    /// Every present agent it sees within `radius`, as (squared distance bits, index).
    fn scan(&self, grid: &SpatialGrid, radius: f64, seen: &mut Vec<(u64, usize)>) {
        seen.clear();
        grid.gather_within_sq(self.p, radius, self.i, seen);
        seen.retain(|&(d2, j)| self.w.status[j].is_present() && self.sees(j, f64::from_bits(d2)));
    }
}

/// [`observe`] into reused buffers, keeping only the `perceived.limit` nearest: the same
/// agents in the same order as the first `limit` of the full list. The search starts
/// from what the collision check gathered after the last move, or at
/// [`Viewer::start_radius`], and doubles until `limit` agents are seen or the range is
/// reached: all agents closer than the search radius were seen, so those `limit` are the
/// nearest. `perceived.nearest` becomes this search's.
fn observe_into(
    w: &World,
    snap: &Snapshot,
    i: usize,
    perceived: &mut Perceived,
    removed_since_gather: bool,
    seen: &mut Vec<(u64, usize)>,
    out: &mut Vec<ObservedAgent>,
) {
    let (limit, range) = (perceived.limit, w.agents[i].perception.range);
    // The viewer (a sine and cosine for its heading) only when a search is needed.
    let mut viewer = None;
    let mut radius = match perceived.gathered_radius.take() {
        Some(radius) => {
            // Copied, not swapped: a swapped buffer would wander to other agents and
            // threads, and on two threads its cache lines with it (dense crossing 0.24 ->
            // 0.21 ms).
            seen.clear();
            seen.extend_from_slice(&perceived.gathered);
            if removed_since_gather {
                seen.retain(|&(_, j)| w.status[j].is_present());
            }
            radius
        }
        None => {
            let v = viewer.insert(Viewer::new(w, i));
            let radius = v.start_radius(limit, &perceived.nearest);
            v.scan(snap.grid, radius, seen);
            radius
        }
    };
    while seen.len() < limit && radius < range {
        radius = (2.0 * radius).min(range);
        viewer
            .get_or_insert_with(|| Viewer::new(w, i))
            .scan(snap.grid, radius, seen);
    }
    // Ids are unique, so this order is total and an unstable sort gives the stable result.
    if limit < seen.len() && seen.len() > 32 {
        // Select the `limit` nearest first, so that only they are sorted (a short list
        // is quicker sorted whole).
        seen.select_nth_unstable(limit);
        seen.truncate(limit);
    }
    seen.sort_unstable();
    seen.truncate(limit);
    out.clear();
    out.extend(seen.iter().map(|&(_, j)| snap.bodies[j]));
    if limit != usize::MAX {
        perceived.nearest.clear();
        perceived.nearest.extend(seen.iter().map(|&(_, j)| j));
    }
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    let text = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic payload".into());
    format!("planner panicked: {text}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn serialised<T: Serialize>(v: T) -> String {
        serde_json::to_value(v)
            .unwrap()
            .as_str()
            .unwrap()
            .to_string()
    }

    #[test]
    fn names_match_the_serialised_names() {
        for s in [
            AgentStatus::Active,
            AgentStatus::Reached,
            AgentStatus::Frozen,
            AgentStatus::Removed,
        ] {
            assert_eq!(s.name(), serialised(s));
        }
        for e in [
            EndReason::AllDone,
            EndReason::Collision,
            EndReason::PlannerError,
            EndReason::MaxSteps,
        ] {
            assert_eq!(e.name(), serialised(e));
        }
        for o in [Outcome::Reached, Outcome::Collided, Outcome::Timeout] {
            assert_eq!(o.name(), serialised(o));
        }
    }
}
