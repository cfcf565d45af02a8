//! Phases 2 and 3 of a step: every active agent observes the snapshot, its planner decides
//! (inside `catch_unwind`), and its control moves it into the second state buffer, all in
//! one parallel pass; failures become events afterwards, in agent order.

use std::panic::{AssertUnwindSafe, catch_unwind};

use rayon::prelude::*;

use crate::dynamics::State;
use crate::planner::{EgoView, Observation, Plan, Planner, PlannerError};

use super::perception::{Snapshot, observe_into};
use super::scratch::StepScratch;
use super::{AgentMetrics, AgentStatus, Event, EventKind, World};

/// A planner that failed this step: its agent braked instead.
pub(super) struct PlannerFailure {
    /// The agent's index.
    agent: usize,
    error: PlannerError,
    /// The agent's state before it braked.
    state: State,
}

/// Every active agent decides from the same snapshot, then moves, writing where to into
/// `scratch.next_states` (the others copy their state there): no one sees another's move
/// before all have decided, and one parallel pass does both (on two threads each pass
/// costs a wake-up). Returns the failures, in agent order.
pub(super) fn decide_and_move(
    world: &World,
    dt: f64,
    scratch: &mut StepScratch,
    planners: &mut [Box<dyn Planner>],
    last_plans: &mut [Option<Plan>],
    metrics: &mut [AgentMetrics],
) -> Vec<PlannerFailure> {
    let step = world.step;
    let StepScratch {
        next_states,
        perceived,
        grid,
        bodies,
        removed_since_gather,
    } = scratch;
    let snap = Snapshot { grid, bodies };
    let removed = *removed_since_gather;
    planners
        .par_iter_mut()
        .zip(perceived.par_iter_mut())
        .zip(last_plans.par_iter_mut())
        .zip(metrics.par_iter_mut())
        .zip(next_states.par_iter_mut())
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
                    .unwrap_or_else(|panic| Err(PlannerError(crate::planner::panic_text(&panic))));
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
                    Err(error) => {
                        *last_plan = None;
                        m.planner_errors += 1;
                        let brake = spec.dynamics.brake(&before, &spec.limits, dt);
                        let after = match spec.dynamics.step(&before, &brake, &spec.limits, dt) {
                            Ok(s) if s.is_finite() => s,
                            // Cannot brake sensibly (absurd dt or limits): stand still.
                            _ => State { v: 0.0, ..before },
                        };
                        let failure = PlannerFailure {
                            agent: i,
                            error,
                            state: before,
                        };
                        (after, Some(failure))
                    }
                };
                m.path_length += (after.position() - before.position()).norm();
                *next = after;
                failure
            },
        )
        .flatten()
        .collect()
}

/// Records a `planner_error` event for each failure (in the order given), detected at
/// step `step + 1`, where the agent was before it braked.
pub(super) fn record_planner_errors(
    failures: Vec<PlannerFailure>,
    step: u64,
    world: &World,
    events: &mut Vec<Event>,
) {
    for PlannerFailure {
        agent: i,
        error: e,
        state,
    } in failures
    {
        tracing::warn!(agent = i, step, "planner failed, braking: {e}");
        events.push(Event {
            step: step + 1,
            kind: EventKind::PlannerError,
            agents: vec![world.agents[i].id],
            obstacle: None,
            position: [state.x, state.y],
            message: Some(e.0),
        });
    }
}
