//! Phases 5 and 6 of a step: arrivals at goals, and whether the episode ends.

use super::{
    AgentMetrics, AgentStatus, EndReason, Event, EventKind, OnCollision, OnGoal, OnPlannerError,
    SimSettings, World,
};

/// Records arrivals: an active agent within its goal's tolerance becomes `Reached` or
/// `Removed` (setting `removed_since_gather`), or under `on_goal: continue` keeps going;
/// each arrival is recorded once. Returns whether every active agent is at its goal now.
pub(super) fn check_goals(
    world: &mut World,
    on_goal: OnGoal,
    metrics: &mut [AgentMetrics],
    events: &mut Vec<Event>,
    removed_since_gather: &mut bool,
) -> bool {
    let step = world.step;
    let mut all_at_goal = true;
    let World {
        agents,
        states,
        status,
        ..
    } = world;
    for (((spec, s), status), m) in agents.iter().zip(states).zip(status).zip(metrics) {
        if *status != AgentStatus::Active {
            continue;
        }
        if !spec.goal.is_reached(s) {
            all_at_goal = false;
            continue;
        }
        if m.reached_step.is_some() {
            continue; // `on_goal: continue`: back at (or still at) its goal
        }
        match on_goal {
            OnGoal::Stay => {
                s.v = 0.0;
                *status = AgentStatus::Reached;
            }
            OnGoal::Remove => {
                s.v = 0.0;
                *status = AgentStatus::Removed;
                *removed_since_gather = true;
            }
            OnGoal::Continue => {}
        }
        m.reached_step = Some(step);
        events.push(Event {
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

/// Agents whose entry step has come enter: they are active from this step on (seen,
/// touched and planning), where they waited.
pub(super) fn enter_waiting(world: &mut World) {
    let step = world.step;
    for (spec, status) in world.agents.iter().zip(world.status.iter_mut()) {
        if *status == AgentStatus::Waiting && spec.enter_step <= step {
            *status = AgentStatus::Active;
        }
    }
}

/// Why the episode ends after this step, if it does, in this order: a contact began
/// under `on_collision: stop`, a planner failed under `on_planner_error: stop`, no agent
/// is active and none is still to enter (under `on_goal: continue`: every active agent
/// is at its goal and none is to enter), or `max_steps` were taken.
pub(super) fn end_of_episode(
    settings: &SimSettings,
    world: &World,
    collided: bool,
    planner_failed: bool,
    all_at_goal: bool,
) -> Option<EndReason> {
    if collided && settings.on_collision == OnCollision::Stop {
        Some(EndReason::Collision)
    } else if planner_failed && settings.on_planner_error == OnPlannerError::Stop {
        Some(EndReason::PlannerError)
    } else if !world.status.contains(&AgentStatus::Waiting)
        && (!world.status.contains(&AgentStatus::Active)
            || (settings.on_goal == OnGoal::Continue && all_at_goal))
    {
        Some(EndReason::AllDone)
    } else if world.step >= settings.max_steps {
        Some(EndReason::MaxSteps)
    } else {
        None
    }
}
