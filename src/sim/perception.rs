//! Perception: the snapshot every agent observes in a step (a grid of positions and every
//! agent as others observe it), who sees whom, and the search for the nearest seen.

use crate::geometry::Vec2;
use crate::planner::ObservedAgent;
use crate::spatial::SpatialGrid;

use super::{AgentStatus, World};

/// One step's perception index, built once from the snapshot all agents decide from.
pub(super) struct Snapshot<'a> {
    pub(super) grid: &'a SpatialGrid,
    /// Every agent as others observe it (one sine and cosine each per step for its
    /// velocity), side by side so that an observation copies from one array.
    pub(super) bodies: &'a [ObservedAgent],
}

/// A grid of every present agent's current position, in columns as wide as the longest
/// perception range and rows an eighth of it: a full-range search touches 3 columns, a
/// k-nearest search or a collision check in a crowd 2 or 3, and each column's rows
/// near the query are short (of the shapes tried, the fewest instructions per step
/// in RVO2's Circle while sparse, and within 2% of the fewest in its dense crossing).
pub(super) fn position_grid(w: &World) -> SpatialGrid {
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

/// Refills `bodies` with every agent as others observe it now.
pub(super) fn fill_bodies(w: &World, bodies: &mut Vec<ObservedAgent>) {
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
                reactive: spec.reactive,
            }),
    );
}

/// The agents `i` sees, nearest first: within range, not behind an obstacle,
/// and not behind it beyond `behind_radius`.
pub(super) fn observe(w: &World, snap: &Snapshot, i: usize) -> Vec<ObservedAgent> {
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
pub(super) struct Perceived {
    /// How many of the nearest its planner reads (`usize::MAX`: all).
    pub(super) limit: usize,
    /// The agents the last search kept (when `limit` was finite).
    pub(super) nearest: Vec<usize>,
    /// The candidates the collision check gathered for the next observation: every agent
    /// present then, seen, within `gathered_radius` (`None`: nothing gathered), as
    /// (squared distance bits, index).
    pub(super) gathered: Vec<(u64, usize)>,
    /// How far out `gathered` holds every candidate (m).
    pub(super) gathered_radius: Option<f64>,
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
pub(super) struct Viewer<'w> {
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
    /// Agent `i`'s view of the world as it is now.
    pub(super) fn new(w: &'w World, i: usize) -> Self {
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
            check_sight: per.line_of_sight && !w.map.obstacles().is_empty(),
            behind_sq: per.behind_radius * per.behind_radius,
        }
    }

    /// Whether [`Self::sees`] can be false (for someone in range).
    pub(super) fn filters(&self) -> bool {
        self.per.rear_occlusion || self.check_sight
    }

    /// Whether the viewer sees agent `j`, present and at squared distance `d2` (the range
    /// is the caller's).
    #[inline]
    pub(super) fn sees(&self, j: usize, d2: f64) -> bool {
        let q = self.w.states[j].position();
        if self.per.rear_occlusion && d2 > self.behind_sq && (q - self.p).dot(&self.heading) < 0.0 {
            return false;
        }
        !self.check_sight || self.w.map.line_of_sight(self.p, q)
    }

    /// Where a search for the `limit` nearest starts: the distance of the farthest of the
    /// last search's `nearest`, when they were `limit` (the disc through it holds at least
    /// `limit` agents, so the `limit` nearest are inside), else the full range. Never
    /// below 1/16 of the range, so that widening ends in a few doublings; padded so that
    /// the farthest stays inside despite rounding.
    pub(super) fn start_radius(&self, limit: usize, nearest: &[usize]) -> f64 {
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
pub(super) fn observe_into(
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
