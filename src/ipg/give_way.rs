//! Giving way (strategy `give_way`, not in the paper): when agents that block each other's
//! routes are stuck, the one that can clear the others' way soonest (the shortest drive
//! to a spot off all their routes) drives there and waits until they have passed; the
//! others imagine it doing so. Every agent applies the same rule to what it sees, so they
//! agree on who gives way without talking, and the spot may lie far behind, beyond the
//! game's view (a U-turn's bay several metres back).

use std::collections::BTreeMap;

use super::config::GiveWayConfig;
use crate::agent::AgentId;
use crate::geometry::{Shape, Vec2, polyline_point_distance};
use crate::map::{Map, Obstacle};
use crate::planner::{Observation, ObservedAgent};
use crate::route::CostToGo;

/// One agent making way: where it waits, for whom, since which step.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Yielding {
    /// Where it waits (m).
    pub(super) spot: Vec2,
    /// The agents it makes way for (for the ego's own yielding), each as last seen (an
    /// agent out of sight has not passed).
    pub(super) for_agents: Vec<Body>,
    /// The step it started.
    pub(super) since: u64,
}

/// The give-way state of one agent: its own yielding and the others' it imagines.
#[derive(Debug, Default)]
pub(super) struct GiveWay {
    /// The ego's own: its goal is the spot while this holds.
    pub(super) own: Option<Yielding>,
    /// Others making way, as the ego decided by the same rule: their goals are their spots.
    pub(super) others: BTreeMap<AgentId, Yielding>,
}

/// An agent as the rule sees it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Body {
    id: AgentId,
    p: Vec2,
    r: f64,
    goal: Vec2,
    reactive: bool,
}

impl Body {
    /// The ego as the rule sees it.
    fn ego(obs: &Observation<'_>) -> Self {
        Body {
            id: obs.ego.id,
            p: obs.ego.state.position(),
            r: obs.ego.radius,
            goal: obs.ego.goal.position(),
            reactive: true,
        }
    }

    /// An observed agent, heading for its estimated goal.
    fn seen(o: &ObservedAgent) -> Self {
        Body {
            id: o.id,
            p: o.state.position(),
            r: o.radius,
            goal: o.goal_estimate.position(),
            reactive: o.reactive,
        }
    }
}

impl GiveWay {
    /// True while the ego or an agent it imagines is making way.
    pub(super) fn active(&self) -> bool {
        self.own.is_some() || !self.others.is_empty()
    }

    /// On a deadlock of the ego with `neighbours` (indices into `obs.others`): decides
    /// who makes way and where; true when someone does.
    pub(super) fn decide(
        &mut self,
        cfg: &GiveWayConfig,
        obs: &Observation<'_>,
        neighbours: &[usize],
    ) -> bool {
        let ego = Body::ego(obs);
        let mut bodies = vec![ego];
        bodies.extend(neighbours.iter().map(|&k| Body::seen(&obs.others[k])));
        let routes: Vec<Vec<Vec2>> = bodies.iter().map(|b| route(obs.map, b)).collect();
        // The ego and those whose route it blocks or who block its route.
        let blocks = |a: usize, b: usize| {
            polyline_point_distance(&routes[b], bodies[a].p)
                < bodies[a].r + bodies[b].r + cfg.margin
        };
        let part: Vec<usize> = (0..bodies.len())
            .filter(|&b| b == 0 || blocks(0, b) || blocks(b, 0))
            .collect();
        if part.len() < 2 {
            return false;
        }
        let mut best: Option<(f64, AgentId, usize, Vec2)> = None;
        for &a in &part {
            let me = &bodies[a];
            if !me.reactive {
                continue; // it will not make way
            }
            // Every other agent's body (the ego's and the static ones too) is in the way.
            let blocked = |p: Vec2| {
                (a != 0 && (p - bodies[0].p).norm() < me.r + bodies[0].r)
                    || obs
                        .others
                        .iter()
                        .any(|o| o.id != me.id && (p - o.state.position()).norm() < me.r + o.radius)
            };
            // A spot from which it can still reach its goal once the others stand on
            // theirs (as they do in scenes where arrived agents stay).
            let mut parked = obs.map.clone();
            let ends = obs
                .others
                .iter()
                .filter(|o| o.id != me.id)
                .map(|o| {
                    let at = if o.is_static {
                        o.state.position()
                    } else {
                        o.goal_estimate.position()
                    };
                    (at, o.radius)
                })
                .chain((a != 0).then_some((bodies[0].goal, bodies[0].r)));
            for (at, radius) in ends {
                let disc = Shape::Circle {
                    center: [at.x, at.y],
                    radius,
                };
                if let Ok(o) = Obstacle::new(None, disc) {
                    parked.add_obstacle(o);
                }
            }
            let way_out = CostToGo::build(&parked, me.goal, me.r, me.p);
            // Off every other's route by `clearance` where there is room (the others'
            // games keep about a safety distance), else by the bodies and the margin.
            let search = |clearance: f64| {
                let accept = |p: Vec2| {
                    part.iter().filter(|&&b| b != a).all(|&b| {
                        polyline_point_distance(&routes[b], p)
                            >= clearance.max(me.r + bodies[b].r + cfg.margin)
                    }) && way_out.distance(p).is_finite()
                };
                crate::route::nearest_spot(
                    obs.map,
                    me.p,
                    me.r + 0.5 * cfg.margin,
                    cfg.max_distance,
                    &blocked,
                    &accept,
                )
            };
            let Some((spot, d)) = search(cfg.clearance).or_else(|| search(0.0)) else {
                continue;
            };
            let better = best
                .as_ref()
                .is_none_or(|(bd, bid, _, _)| d < *bd || (d == *bd && me.id < *bid));
            if better {
                best = Some((d, me.id, a, spot));
            }
        }
        let Some((_, id, a, spot)) = best else {
            return false;
        };
        let y = Yielding {
            spot,
            for_agents: part
                .iter()
                .filter(|&&b| b != a)
                .map(|&b| bodies[b].clone())
                .collect(),
            since: obs.step,
        };
        if a == 0 {
            self.own = Some(y);
        } else {
            self.others.insert(id, y);
        }
        true
    }

    /// Ends the yieldings that are over: held `cfg.hold` steps, or every agent made way
    /// for has passed (its remaining route no longer comes near the yielder's).
    pub(super) fn release(&mut self, cfg: &GiveWayConfig, obs: &Observation<'_>) {
        let map = obs.map;
        let ego = Body::ego(obs);
        // The ego's route, planned once and only if some yielding needs it.
        let ego_route = std::cell::OnceCell::new();
        let ego_route = || ego_route.get_or_init(|| route(map, &ego));
        let body = |id: AgentId| obs.others.iter().find(|o| o.id == id).map(Body::seen);
        let over = |y: &Yielding| obs.step >= y.since + cfg.hold as u64;
        // Whether `b` has passed the ego: their remaining routes keep the bodies apart.
        let apart = |d: f64, b: &Body| d >= ego.r + b.r + cfg.margin;
        if let Some(y) = &mut self.own {
            let mut gone = Vec::new();
            for b in &mut y.for_agents {
                match body(b.id) {
                    Some(seen) => *b = seen,
                    // Looking where it was and not seeing it: it has moved on.
                    None if in_view(obs, b.p) => gone.push(b.id),
                    None => {}
                }
            }
            let done = over(y)
                || y.for_agents.iter().all(|b| {
                    gone.contains(&b.id) || apart(polyline_distance(ego_route(), &route(map, b)), b)
                });
            if done {
                self.own = None;
            }
        }
        self.others.retain(|&id, y| {
            !over(y)
                && body(id)
                    .is_some_and(|b| !apart(polyline_distance(&route(map, &b), ego_route()), &b))
        });
    }

    /// While the ego makes way: its spot, and the heading that faces the agent it waits
    /// for (so that it sees when that one has passed).
    pub(super) fn own_spot(&self) -> Option<(Vec2, Option<f64>)> {
        let y = self.own.as_ref()?;
        let heading = y.for_agents.first().and_then(|b| {
            let d = b.p - y.spot;
            (d.norm() > 1e-6).then(|| d.y.atan2(d.x))
        });
        Some((y.spot, heading))
    }

    /// Forgets every yielding.
    pub(super) fn clear(&mut self) {
        self.own = None;
        self.others.clear();
    }
}

/// True when an agent at `p` would be in the ego's sight: ahead of it (or within a body
/// length behind) and not behind an obstacle.
fn in_view(obs: &Observation<'_>, p: Vec2) -> bool {
    let e = obs.ego.state.position();
    let heading = Vec2::new(obs.ego.state.theta.cos(), obs.ego.state.theta.sin());
    ((p - e).dot(&heading) > 0.0 || (p - e).norm() < 1.0) && obs.map.line_of_sight(e, p)
}

/// The route of `b` from where it is to its goal, its position first.
fn route(map: &Map, b: &Body) -> Vec<Vec2> {
    let mut r = vec![b.p];
    r.extend(crate::route::plan_route(map, b.p, b.goal, b.r + 0.1, b.r));
    r
}

/// Distance between two polylines (m), sampling `a` every 5 cm.
fn polyline_distance(a: &[Vec2], b: &[Vec2]) -> f64 {
    let mut d = polyline_point_distance(b, a[0]);
    for s in a.windows(2) {
        let n = ((s[1] - s[0]).norm() / 0.05).ceil().max(1.0) as usize;
        for k in 1..=n {
            let p = s[0] + (s[1] - s[0]) * (k as f64 / n as f64);
            d = d.min(polyline_point_distance(b, p));
        }
    }
    d
}
