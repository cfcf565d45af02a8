//! Under `on_goal: stay` an arrived agent is an obstacle for good: sampled configurations
//! in which a goal walls off another agent's only way (the U-turn's one-body lanes) are
//! drawn again. Reachability is checked here by a flood fill of our own, not by the
//! route module the sampler uses.

use std::collections::VecDeque;

use crate::common;
use ipgsim::Scene;
use ipgsim::eval::{SampleSpec, sample};
use ipgsim::geometry::Vec2;
use ipgsim::scene::SceneFile;

/// Cell size of the flood fill (m).
const CELL: f64 = 0.04;

/// Whether a disc of radius `r` can move from `from` to `to` in `scene` with the discs
/// `parked` (centre, radius) standing: a 4-connected flood fill over cells whose centres
/// keep `r` from walls, obstacles and the parked discs.
fn reachable(scene: &Scene, from: Vec2, to: Vec2, r: f64, parked: &[(Vec2, f64)]) -> bool {
    let b = scene.map.boundary;
    let (nx, ny) = (
        ((b.max[0] - b.min[0]) / CELL) as usize,
        ((b.max[1] - b.min[1]) / CELL) as usize,
    );
    let centre = |i: usize, j: usize| {
        Vec2::new(
            b.min[0] + (i as f64 + 0.5) * CELL,
            b.min[1] + (j as f64 + 0.5) * CELL,
        )
    };
    let cell = |p: Vec2| {
        (
            (((p.x - b.min[0]) / CELL) as usize).min(nx - 1),
            (((p.y - b.min[1]) / CELL) as usize).min(ny - 1),
        )
    };
    let free = |p: Vec2| {
        scene.map.boundary_clearance(p) >= r
            && scene.map.obstacle_distance(p).0 >= r
            && parked.iter().all(|(q, rq)| (p - q).norm() >= r + rq)
    };
    let (start, goal) = (cell(from), cell(to));
    let mut seen = vec![false; nx * ny];
    let mut queue = VecDeque::from([start]);
    seen[start.1 * nx + start.0] = true;
    while let Some((i, j)) = queue.pop_front() {
        if (i, j) == goal {
            return true;
        }
        let steps = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)];
        for (di, dj) in steps {
            let (a, c) = (i as i64 + di, j as i64 + dj);
            if a < 0 || c < 0 || a >= nx as i64 || c >= ny as i64 {
                continue;
            }
            let (a, c) = (a as usize, c as usize);
            // Cells next to the goal connect to it even where it sits closer to a wall.
            if !seen[c * nx + a] && ((a, c) == goal || free(centre(a, c))) {
                seen[c * nx + a] = true;
                queue.push_back((a, c));
            }
        }
    }
    false
}

/// Agents of `file` (index) that cannot reach their goals with every other goal taken.
fn walled_off(scene: &Scene, file: &SceneFile) -> Vec<usize> {
    let r = 0.35; // the ipg profile's radius
    let at = |p: [f64; 2]| Vec2::new(p[0], p[1]);
    (0..file.agents.len())
        .filter(|&k| {
            let parked: Vec<(Vec2, f64)> = (0..file.agents.len())
                .filter(|&j| j != k)
                .map(|j| (at(file.agents[j].goal.position), r))
                .collect();
            let a = &file.agents[k];
            !reachable(scene, at(a.start.position), at(a.goal.position), r, &parked)
        })
        .collect()
}

fn three_ipg() -> SampleSpec {
    SampleSpec {
        mix: vec!["ipg".into()],
        agents: Some(3),
        ablate: vec![],
    }
}

#[test]
fn sampled_goals_never_wall_off_another_agent_when_arrived_agents_stay() {
    let scene = Scene::load("u_turn").unwrap();
    for seed in 0..30 {
        let f = sample(&scene, &three_ipg(), seed).unwrap();
        let bad = walled_off(&scene, &f);
        assert!(bad.is_empty(), "seed {seed}: agents {bad:?} are walled off");
    }
}

#[test]
fn configurations_that_wall_an_agent_off_are_drawn_when_arrived_agents_leave() {
    // The same scene with `on_goal: remove`: nobody stays, nothing is redrawn, and the
    // flood fill above does find walled-off agents (so it can fail the test above).
    let text = std::fs::read_to_string(common::root().join("scenarios/u_turn.yaml")).unwrap();
    let text = text.replace("on_collision: stop", "on_collision: stop\non_goal: remove");
    let scene = common::scene(&text).unwrap();
    let walled = (0..30)
        .filter(|&seed| {
            let f = sample(&scene, &three_ipg(), seed).unwrap();
            !walled_off(&scene, &f).is_empty()
        })
        .count();
    assert!(
        walled >= 3,
        "only {walled}/30 configurations wall an agent off"
    );
}
