//! Phase 4 of a step: the grid rebuilt from the new positions (the next snapshot's), then
//! agent-agent, agent-obstacle and agent-boundary overlaps and the clearance metrics,
//! checked in parallel per agent; the same grid search gathers each active agent's next
//! observation's candidates. A contact becomes an event when it begins.

use rayon::prelude::*;

use crate::agent::AgentId;
use crate::geometry::Vec2;
use crate::spatial::SpatialGrid;

use super::perception::{Perceived, Viewer, position_grid};
use super::scratch::StepScratch;
use super::{AgentMetrics, AgentStatus, Event, EventKind, OnCollision, World};

/// Overlaps smaller than this (m) are touching, not colliding: bodies that a planner keeps
/// exactly in contact (ORCA does) differ from it only by rounding.
pub const CONTACT_TOLERANCE: f64 = 1e-9;
/// Surface-to-surface distance within which agent clearance is tracked (m).
const CLEARANCE_SEARCH: f64 = 5.0;

/// What an agent touches (the agent of a pair being the one of lower index), in the order
/// its events are reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Contact {
    /// The agent of this (higher) index.
    Agent(usize),
    /// The obstacle of this index in the map's list.
    Obstacle(usize),
    /// The map's boundary.
    Boundary,
}

/// A contact found by this step's check.
struct FoundContact {
    /// The agent (of lower index, for a pair).
    agent: usize,
    contact: Contact,
    /// Where (m): the midpoint of two agents, or the agent's position.
    position: Vec2,
}

/// Rebuilds the grid from the positions of the agents present, checks every agent for
/// overlaps (updating its clearance metrics and its next observation's candidates), and
/// records the contacts that began as events, freezing the agents involved under
/// `on_collision: freeze`. Returns whether a contact began.
pub(super) fn check_collisions(
    world: &mut World,
    on_collision: OnCollision,
    scratch: &mut StepScratch,
    metrics: &mut [AgentMetrics],
    contacts: &mut Vec<(usize, Contact)>,
    events: &mut Vec<Event>,
) -> bool {
    scratch.grid = position_grid(world);
    scratch.removed_since_gather = false;
    let found = find_contacts(world, &scratch.grid, metrics, &mut scratch.perceived);
    record_contacts(found, world, on_collision, metrics, contacts, events)
}

/// Every contact now, in agent and contact order. Each agent updates only its own metrics
/// and candidates, so agents are checked in parallel; the contacts are sorted, so the
/// threads' order does not matter. The same scan gathers the candidates of each active
/// agent's next observation (positions do not change before it): one grid search per agent
/// and step instead of two.
fn find_contacts(
    w: &World,
    grid: &SpatialGrid,
    metrics: &mut [AgentMetrics],
    perceived: &mut [Perceived],
) -> Vec<FoundContact> {
    let max_r = w.agents.iter().map(|a| a.radius).fold(0.0f64, f64::max);
    let check = ContactCheck { w, grid, max_r };
    let mut found: Vec<FoundContact> = metrics
        .par_iter_mut()
        .zip(perceived.par_iter_mut())
        .enumerate()
        .fold(Vec::new, |mut found, (i, (m, perceived))| {
            perceived.gathered_radius = None;
            if !w.status[i].is_present() {
                return found;
            }
            let body = CheckedBody {
                i,
                p: w.states[i].position(),
                r: w.agents[i].radius,
                track: w.status[i] == AgentStatus::Active,
            };
            check.near_agents(body, m, perceived, &mut found);
            check.obstacles_and_boundary(body, m, &mut found);
            found
        })
        .reduce(Vec::new, |mut a, mut b| {
            a.append(&mut b);
            a
        });
    // In agent and contact order, whichever thread found them (each agent's are sorted,
    // and the pieces come in agent order, so this only checks that they are).
    found.sort_by_key(|e| (e.agent, e.contact));
    found.dedup_by(|a, b| a.agent == b.agent && a.contact == b.contact);
    found
}

/// What every agent's check reads.
struct ContactCheck<'a> {
    w: &'a World,
    /// The positions of the agents present now.
    grid: &'a SpatialGrid,
    /// The largest agent radius (m).
    max_r: f64,
}

/// The agent being checked.
#[derive(Clone, Copy)]
struct CheckedBody {
    i: usize,
    /// Its position (m).
    p: Vec2,
    /// Its radius (m).
    r: f64,
    /// Active: its clearances are tracked and its next observation's candidates gathered.
    track: bool,
}

impl ContactCheck<'_> {
    /// Its contacts with agents of higher index, its agent clearance, and (when active)
    /// the candidates of its next observation.
    fn near_agents(
        &self,
        body: CheckedBody,
        m: &mut AgentMetrics,
        perceived: &mut Perceived,
        found: &mut Vec<FoundContact>,
    ) {
        let w = self.w;
        let CheckedBody {
            i,
            p: pi,
            r: ri,
            track,
        } = body;
        // Agents (each contact once, from its lower index). Farther ones can
        // neither touch `i` nor lower its clearance (a running minimum; 1e-9 covers
        // rounding).
        let reach = if track {
            CLEARANCE_SEARCH.min(m.min_agent_clearance + 1e-9)
        } else {
            0.0
        };
        let contact_radius = ri + self.max_r + reach.max(0.0);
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
        self.grid.gather_within_sq(pi, radius, i, gathered);
        let first = found.len();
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
                        found.push(FoundContact {
                            agent: i,
                            contact: Contact::Agent(j),
                            position: mid,
                        });
                    }
                }
            }
        }
        // In contact order (the grid's is not), so that the pieces arrive sorted.
        found[first..].sort_unstable_by_key(|e| e.contact);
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
    }

    /// Its contacts with obstacles (each one touched) and the boundary, and its obstacle
    /// clearance.
    fn obstacles_and_boundary(
        &self,
        body: CheckedBody,
        m: &mut AgentMetrics,
        found: &mut Vec<FoundContact>,
    ) {
        let w = self.w;
        let CheckedBody {
            i,
            p: pi,
            r: ri,
            track,
        } = body;
        let (d_obs, which) = w.map.obstacle_distance(pi);
        let d_wall = w.map.boundary_clearance(pi);
        if track {
            m.min_obstacle_clearance = m.min_obstacle_clearance.min(d_obs.min(d_wall) - ri);
        }
        // Several obstacles may be touched; record each.
        if d_obs < ri - CONTACT_TOLERANCE {
            let obstacles = w.map.obstacles();
            w.map.obstacles_near(pi, ri, |k| {
                if Some(k) == which || obstacles[k].signed_distance(pi) < ri - CONTACT_TOLERANCE {
                    found.push(FoundContact {
                        agent: i,
                        contact: Contact::Obstacle(k),
                        position: pi,
                    });
                }
            });
        }
        if d_wall < ri - CONTACT_TOLERANCE {
            found.push(FoundContact {
                agent: i,
                contact: Contact::Boundary,
                position: pi,
            });
        }
    }
}

/// Records the contacts in `found` (sorted) that were not in the last check's `contacts`
/// as events at the world's step, marks the agents involved as collided (and freezes
/// them under `on_collision: freeze`), and keeps `found`'s contacts for the next check.
/// Returns whether a contact began.
fn record_contacts(
    found: Vec<FoundContact>,
    world: &mut World,
    on_collision: OnCollision,
    metrics: &mut [AgentMetrics],
    contacts: &mut Vec<(usize, Contact)>,
    events: &mut Vec<Event>,
) -> bool {
    let step = world.step;
    // Both sorted: walked together to find the contacts that continue.
    let current: Vec<(usize, Contact)> = found.iter().map(|e| (e.agent, e.contact)).collect();
    let mut last = contacts.iter().peekable();
    let mut collided = false;
    for FoundContact {
        agent: i,
        contact: c,
        position: pos,
    } in found
    {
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
            let m = &mut metrics[a.0];
            m.collided_step.get_or_insert(step);
            if on_collision == OnCollision::Freeze && world.status[a.0] == AgentStatus::Active {
                world.status[a.0] = AgentStatus::Frozen;
                world.states[a.0].v = 0.0;
            }
        }
        events.push(Event {
            step,
            kind,
            agents,
            obstacle,
            position: [pos.x, pos.y],
            message: None,
        });
    }
    *contacts = current;
    collided
}
