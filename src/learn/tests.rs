use super::*;
use crate::agent::Goal;
use crate::dynamics::{Control, State};
use crate::geometry::Aabb;
use crate::map::Map;

fn config(scene: &str, others: &[&str]) -> EnvConfig {
    EnvConfig {
        scene: scene.into(),
        others: others.iter().map(|s| s.to_string()).collect(),
        max_steps: Some(60),
        ..EnvConfig::default()
    }
}

#[test]
fn layout_has_the_papers_parts() {
    let env = NavigationEnv::new(config("t_intersection", &["blind", "blind"])).unwrap();
    let l = env.layout();
    let obstacles = env.base_scene().map.obstacles().len();
    assert_eq!(l.agents, 2);
    assert_eq!(l.dim(), 7 + 2 * 13 + 2 + 4 + 4 * obstacles);
    let names: Vec<_> = l.parts().iter().map(|p| p.name).collect();
    assert_eq!(
        names,
        ["ego", "agents", "agents_mask", "boundary", "obstacles"]
    );
}

#[test]
fn features_of_a_known_configuration() {
    let state = State::new(1.0, 2.0, 0.0, 0.5);
    let goal = Goal {
        position: [4.0, 6.0],
        heading: None,
        tolerance: 0.2,
        heading_tolerance: f64::INFINITY,
    };
    let map = Map::new(
        Aabb {
            min: [-5.0, -5.0],
            max: [5.0, 10.0],
        },
        Vec::new(),
    );
    let layout = ObservationLayout {
        agents: 1,
        boundary: true,
        obstacles: 0,
    };
    let mut out = vec![0.0f32; layout.dim()];
    encode(
        &Observed {
            state: &state,
            goal: &goal,
            others: &[],
            map: &map,
        },
        &layout,
        Frame::World,
        &mut out,
    );
    let bearing = (4.0f64).atan2(3.0);
    let expect = [3.0, 4.0, bearing, bearing.cos(), bearing.sin(), 0.5, 5.0];
    for (k, e) in expect.iter().enumerate() {
        assert!(
            (out[k] as f64 - e).abs() < 1e-6,
            "ego[{k}] = {} != {e}",
            out[k]
        );
    }
    // An empty slot is zero with mask 0; the boundary as the paper's offsets.
    assert!(out[7..7 + 13 + 1].iter().all(|v| *v == 0.0));
    assert_eq!(&out[21..25], &[6.0, -4.0, 7.0, -8.0]);
    // In the ego frame a goal straight ahead is along +x.
    let ahead = State::new(1.0, 2.0, bearing, 0.5);
    encode(
        &Observed {
            state: &ahead,
            goal: &goal,
            others: &[],
            map: &map,
        },
        &layout,
        Frame::Ego,
        &mut out,
    );
    assert!((out[0] - 5.0).abs() < 1e-5 && out[1].abs() < 1e-5 && out[2].abs() < 1e-6);
}

#[test]
fn the_first_episode_of_a_seed_is_that_sample() {
    let mut env = NavigationEnv::new(config("hallway_standard", &["blind"])).unwrap();
    let mut obs = vec![0.0; env.layout().dim()];
    env.reset(Some(7), &mut obs).unwrap();
    let spec = crate::eval::SampleSpec {
        mix: vec!["external".into(), "blind".into()],
        agents: Some(2),
        ablate: Vec::new(),
    };
    let file = crate::eval::sample(env.base_scene(), &spec, 7).unwrap();
    let sim = env.simulation().unwrap();
    for (a, s) in file.agents.iter().zip(&sim.world().states) {
        assert_eq!([s.x, s.y], a.start.position);
    }
    // The same seed again: the same observation; another seed: another.
    let mut again = vec![0.0; obs.len()];
    env.reset(Some(7), &mut again).unwrap();
    assert_eq!(obs, again);
    env.reset(Some(8), &mut again).unwrap();
    assert_ne!(obs, again);
}

#[test]
fn a_nan_action_is_refused_before_anything_moves() {
    let mut env = NavigationEnv::new(config("hallway_wide", &["blind"])).unwrap();
    let dim = env.layout().dim();
    let mut obs = vec![0.0; dim];
    env.reset(Some(1), &mut obs).unwrap();
    let before = env.simulation().unwrap().world().states.clone();
    let mut out = [LearnerStep::default()];
    let e = env.step(&[f64::NAN, 0.0], &mut obs, &mut out).unwrap_err();
    assert!(matches!(e, EnvError::Action(_)), "{e}");
    assert_eq!(env.simulation().unwrap().world().states, before);
    assert_eq!(env.simulation().unwrap().world().step, 0);
    env.step(&[0.5, 0.0], &mut obs, &mut out).unwrap();
    assert_eq!(env.simulation().unwrap().world().step, 1);
}

#[test]
fn the_goal_term_telescopes_over_an_episode() {
    let mut cfg = config("hallway_wide", &[]);
    cfg.reward = RewardConfig {
        goal_weight: 1.0,
        energy_weight: 0.0,
        hierarchy_floor: None,
        survival_floor: None,
        goal_reward: 0.0,
        collision_penalty: 0.0,
    };
    let mut env = NavigationEnv::new(cfg).unwrap();
    let mut obs = vec![0.0; env.layout().dim()];
    env.reset(Some(3), &mut obs).unwrap();
    let d0 = obs[6] as f64;
    let mut total = 0.0;
    let mut out = [LearnerStep::default()];
    let mut last = d0;
    while !env.is_done() {
        // Accelerate toward the goal's side: any motion will do.
        env.step(&[0.3, 0.2], &mut obs, &mut out).unwrap();
        total += out[0].terms.total;
        last = out[0].distance;
    }
    assert!(
        (total - (d0 * d0 - last * last)).abs() < 1e-4,
        "{total} vs {}",
        d0 * d0 - last * last
    );
}

#[test]
fn floors_and_terminal_terms() {
    let cfg = RewardConfig::default();
    let facts = |prev_d2, d2, reached, collided| StepFacts {
        prev_d2,
        d2,
        control: Control::Unicycle { a: 1.0, w: 1.0 },
        reached,
        collided,
    };
    // Toward the goal but paying more energy than it gains: the hierarchy floor.
    let r = step_reward(&cfg, &facts(4.0, 3.9, false, false));
    assert_eq!(r.shaped, 0.01);
    // Away from the goal, alive: the survival floor.
    assert_eq!(
        step_reward(&cfg, &facts(3.9, 4.0, false, false)).shaped,
        0.01
    );
    // Without the survival floor it is negative.
    let off = RewardConfig {
        survival_floor: None,
        ..cfg.clone()
    };
    assert!((step_reward(&off, &facts(3.9, 4.0, false, false)).total - (-0.1 - 2.0)).abs() < 1e-12);
    let arrive = step_reward(&cfg, &facts(0.1, 0.0, true, false));
    assert_eq!(arrive.terminal, 10.0);
    let crash = step_reward(&cfg, &facts(4.0, 4.0, false, true));
    assert_eq!(crash.collision, -5.0);
    assert!((crash.total - (-2.0 - 5.0)).abs() < 1e-12);
}

#[test]
fn a_batch_steps_as_its_environments_do_alone() {
    let cfg = config("hallway_wide", &["blind"]);
    let n = 3;
    let mut batch = BatchEnv::new(cfg.clone(), n, Autoreset::NextStep, Some(2)).unwrap();
    let dim = batch.dim();
    let mut obs = vec![0.0; n * dim];
    batch.reset(Some(10), None, &mut obs).unwrap();
    let mut singles: Vec<NavigationEnv> = (0..n)
        .map(|_| NavigationEnv::new(cfg.clone()).unwrap())
        .collect();
    let mut single_obs = vec![vec![0.0; dim]; n];
    for (i, e) in singles.iter_mut().enumerate() {
        e.reset(Some(10 + i as u64), &mut single_obs[i]).unwrap();
        assert_eq!(single_obs[i], obs[i * dim..(i + 1) * dim]);
    }
    let (mut reward, mut te, mut tr) = (vec![0.0; n], vec![false; n], vec![false; n]);
    let (mut terms, mut fo, mut ended) = (
        vec![0.0; n * TERMS.len()],
        vec![0.0; n * dim],
        vec![false; n],
    );
    let mut restart = vec![false; n];
    let mut ends = 0;
    for k in 0..150 {
        let actions: Vec<f64> = (0..n)
            .flat_map(|i| {
                [
                    ((k + i) % 7) as f64 / 7.0 - 0.2,
                    ((k * 3 + i) % 5) as f64 / 5.0 - 0.4,
                ]
            })
            .collect();
        batch
            .step(
                &actions,
                BatchBuffers {
                    obs: &mut obs,
                    reward: &mut reward,
                    terminated: &mut te,
                    truncated: &mut tr,
                    terms: &mut terms,
                    final_obs: &mut fo,
                    ended: &mut ended,
                },
            )
            .unwrap();
        for (i, e) in singles.iter_mut().enumerate() {
            let mut out = [LearnerStep::default()];
            if restart[i] {
                e.reset(None, &mut single_obs[i]).unwrap();
                restart[i] = false;
                assert_eq!(reward[i], 0.0);
            } else {
                e.step(&actions[2 * i..2 * i + 2], &mut single_obs[i], &mut out)
                    .unwrap();
                assert_eq!(reward[i], out[0].terms.total);
                assert_eq!((te[i], tr[i]), (out[0].terminated, out[0].truncated));
                if e.is_done() {
                    restart[i] = true;
                    ends += 1;
                }
            }
            assert_eq!(
                single_obs[i],
                obs[i * dim..(i + 1) * dim],
                "env {i} step {k}"
            );
        }
    }
    assert!(ends >= n, "episodes should end and restart ({ends} ends)");
}
