//! The agents of a scene, each checked on its own and against the others: names once,
//! starts that overlap and goals without room, through a grid of nearby agents.

use std::collections::HashMap;

use super::super::{SceneAgent, SceneError, SceneFile};
use super::{Resolver, plain_name};
use crate::agent::AgentId;
use crate::map::Map;
use crate::sim::{CONTACT_TOLERANCE, OnCollision, OnGoal};
use crate::spatial::Buckets;

impl Resolver<'_> {
    /// Every agent, each checked on its own and against those before it (names, starts,
    /// goals); the unusable ones are left out and their errors added to `errors`.
    pub(super) fn agents(
        &mut self,
        file: &SceneFile,
        map: &Map,
        errors: &mut Vec<SceneError>,
    ) -> Vec<SceneAgent> {
        if file.agents.is_empty() {
            errors.push(self.err("agents", "a scene needs at least one agent"));
        }
        // Resolved first, so that the largest radius is known: the pair checks below then
        // look only at agents in neighbouring cells of a grid (a crowd of 100,000 would
        // take hours pair by pair), in the same order and with the same messages.
        let resolved: Vec<Result<SceneAgent, SceneError>> = file
            .agents
            .iter()
            .enumerate()
            .map(|(i, entry)| self.agent(i, entry, file, map))
            .collect();
        let r_max = resolved
            .iter()
            .flatten()
            .map(|a| a.spec.radius)
            .fold(0.0f64, f64::max);
        let mut starts: Buckets<usize> = Buckets::new(2.0 * r_max);
        let mut goals: Buckets<usize> = Buckets::new(2.0 * r_max);
        let mut names: HashMap<String, AgentId> = HashMap::new();
        let mut agents: Vec<SceneAgent> = Vec::new();
        for (i, a) in resolved.into_iter().enumerate() {
            let a = match a {
                Ok(a) => a,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
            if let Err(why) = plain_name(&a.spec.name) {
                errors.push(self.err(format!("agents[{i}].name"), why));
                continue;
            }
            if let Some(prev) = names.get(&a.spec.name) {
                errors.push(self.err(
                    format!("agents[{i}].name"),
                    format!("name `{}` is already used by agent {prev}", a.spec.name),
                ));
            } else {
                names.insert(a.spec.name.clone(), a.spec.id);
            }
            // Only these can overlap at the start or lack room at the goal.
            let reach = a.spec.radius + r_max;
            let mut near: Vec<usize> = Vec::new();
            starts.near(a.start.position(), reach, |_, k| near.push(k));
            goals.near(a.spec.goal.position(), reach, |_, k| near.push(k));
            near.sort_unstable();
            near.dedup();
            for prev in near.iter().map(|&k| &agents[k]) {
                let d = (prev.start.position() - a.start.position()).norm();
                // Touching is not overlapping, as in the simulation's contact test. Agents
                // entering at other times are never at their starts together.
                let overlap = prev.spec.enter_step == a.spec.enter_step
                    && prev.spec.radius + a.spec.radius - d > CONTACT_TOLERANCE;
                if overlap && file.on_collision == OnCollision::Continue {
                    // A recorded crowd state: contacts are let pass, so the run can start.
                    tracing::warn!(
                        "{}: agents[{i}] starts overlapping agent {} `{}` ({d:.3} m apart); \
                         allowed under on_collision: continue",
                        self.origin,
                        prev.spec.id,
                        prev.spec.name
                    );
                } else if overlap {
                    errors.push(self.err(
                        format!("agents[{i}].start.position"),
                        format!(
                            "start overlaps agent {} `{}` (centres {d:.3} m apart, radii sum {:.3} m); \
                             a recorded state with overlaps can start under `on_collision: continue`",
                            prev.spec.id,
                            prev.spec.name,
                            prev.spec.radius + a.spec.radius
                        ),
                    ));
                }
                // Agents that stay at their goals must fit there together (somewhere within
                // both tolerances the bodies are apart), unless contacts are let pass.
                let g = (prev.spec.goal.position() - a.spec.goal.position()).norm();
                let room = g + prev.spec.goal.tolerance + a.spec.goal.tolerance;
                if file.on_goal == OnGoal::Stay
                    && file.on_collision != OnCollision::Continue
                    && room < prev.spec.radius + a.spec.radius
                {
                    errors.push(self.err(
                        format!("agents[{i}].goal.position"),
                        format!(
                            "goal is {g:.3} m from the goal of agent {} `{}`; with both \
                             tolerances the bodies cannot be {:.3} m apart there: they would \
                             collide on arrival (move a goal, use `on_goal: remove` to take \
                             agents out at their goals, or `on_collision: continue`)",
                            prev.spec.id,
                            prev.spec.name,
                            prev.spec.radius + a.spec.radius
                        ),
                    ));
                    break;
                }
            }
            starts.insert(a.start.position(), agents.len());
            goals.insert(a.spec.goal.position(), agents.len());
            agents.push(a);
        }
        agents
    }
}
