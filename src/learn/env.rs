//! One learning environment: a scene whose learners are `external` agents stepped with
//! actions from outside, among reactive agents, with the paper's observation and reward.

use std::sync::Arc;

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::agent::AgentId;
use crate::dynamics::{Control, Dynamics, Limits};
use crate::eval::{AgentResult, MetricSettings, SampleSpec, Track};
use crate::registry::Registry;
use crate::scene::{Scene, SceneError};
use crate::sim::{Outcome, Simulation};

use super::config::{EnvConfig, EnvConfigError};
use super::observe::{ObservationLayout, Observed, encode};
use super::reward::{RewardTerms, StepFacts, step_reward};

/// Why an environment could not be made or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// A parameter is out of range.
    #[error("{0}")]
    Config(#[from] EnvConfigError),
    /// The scene, a profile or a sampled configuration is wrong (file:line:column).
    #[error("{0}")]
    Scene(#[from] SceneError),
    /// An action has the wrong length or a NaN or infinite entry.
    #[error("bad action: {0}")]
    Action(String),
    /// Caller-owned buffers of the wrong size for the batch.
    #[error("{0}")]
    Buffers(String),
    /// `step` before `reset`, or after the episode ended.
    #[error("{0}")]
    NeedsReset(&'static str),
}

/// One learner's result of one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LearnerStep {
    /// Its reward, term by term (`terms.total` is the reward).
    pub terms: RewardTerms,
    /// It reached its goal or collided (the episode is over for it).
    pub terminated: bool,
    /// The episode stopped for another reason (step limit, others' collision).
    pub truncated: bool,
    /// Its distance to its goal after the step (m).
    pub distance: f64,
}

/// How an episode ended for a learner, as `ipgsim eval` counts outcomes.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeSummary {
    /// The sampling seed of the episode (`ipgsim sample SCENE --seed SEED` gives its scene).
    pub seed: u64,
    /// Steps taken.
    pub steps: u64,
    /// Each learner's outcome (`reached`, `collided`, `timeout`), by learner.
    pub learners: Vec<Outcome>,
    /// Each learner's return (sum of rewards), by learner.
    pub returns: Vec<f64>,
    /// Every agent's metrics as `ipgsim eval` measures them (learners first).
    pub agents: Vec<AgentResult>,
}

/// The running episode.
struct Episode {
    scene: Scene,
    sim: Simulation,
    track: Track,
    seed: u64,
    /// Agent index of each learner.
    learners: Vec<usize>,
    /// Whether each learner's episode is over.
    done: Vec<bool>,
    returns: Vec<f64>,
}

/// One environment (with one or several learners).
pub struct NavigationEnv {
    config: EnvConfig,
    base: Arc<Scene>,
    spec: SampleSpec,
    layout: ObservationLayout,
    action_dynamics: Dynamics,
    action_limits: Limits,
    learners: usize,
    /// Agents besides each learner's self, fixed by the first episode.
    others: usize,
    seeds: ChaCha8Rng,
    episode: Option<Episode>,
}

impl NavigationEnv {
    /// An environment for `config`, with the linked planner types and the plugins of
    /// `IPGSIM_PLUGIN_PATH` and `config.plugins`.
    pub fn new(config: EnvConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let mut registry = Registry::from_env()
            .map_err(|e| SceneError::unlocated("IPGSIM_PLUGIN_PATH", "", e.to_string()))?;
        for (k, p) in config.plugins.iter().enumerate() {
            registry
                .load_plugin(p)
                .map_err(|e| SceneError::unlocated(p, format!("plugins[{k}]"), e.to_string()))?;
        }
        let mut base = Scene::load_with(&config.scene, &registry)?;
        if let Some(n) = config.max_steps {
            base.set_max_steps(n)?;
        }
        Self::from_scene(config, Arc::new(base))
    }

    /// An environment on an already loaded scene (`config.scene` is not read again).
    pub fn from_scene(config: EnvConfig, base: Arc<Scene>) -> Result<Self, EnvError> {
        config.validate()?;
        let mut mix = vec![config.learner.clone(); config.learners];
        mix.extend(config.others.iter().cloned());
        let spec = SampleSpec {
            agents: Some(mix.len()),
            mix,
            ablate: config.ablate.clone(),
        };
        let mut env = Self {
            layout: ObservationLayout::new(&config.observation, 0, 0),
            config,
            base,
            spec,
            action_dynamics: Dynamics::Unicycle,
            action_limits: Limits::default(),
            learners: 0,
            others: 0,
            seeds: ChaCha8Rng::seed_from_u64(0),
            episode: None,
        };
        // A first episode fixes the shapes (agent count, obstacles, learner limits) and
        // checks the scene, the profiles and the learners' planners.
        let first = env.start(0)?;
        let i = first.learners[0];
        let spec = &first.scene.agents[i].spec;
        env.action_dynamics = spec.dynamics;
        env.action_limits = spec.limits;
        env.learners = first.learners.len();
        env.others = first.scene.agents.len() - 1;
        env.layout = ObservationLayout::new(
            &env.config.observation,
            first.scene.agents.len() - 1,
            first.scene.map.obstacles().len(),
        );
        Ok(env)
    }

    /// Its configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }
    /// The scene episodes are drawn from.
    pub fn base_scene(&self) -> &Arc<Scene> {
        &self.base
    }
    /// The layout of one learner's observation row.
    pub fn layout(&self) -> ObservationLayout {
        self.layout
    }
    /// How many learners each episode has.
    pub fn learners(&self) -> usize {
        self.learners
    }
    /// The learners' motion model (`unicycle`: actions are `(a, w)`; `holonomic`:
    /// `(vx, vy)`).
    pub fn action_dynamics(&self) -> Dynamics {
        self.action_dynamics
    }
    /// Lowest and highest action, per component: the learner's limits, or `[-1, 1]` when
    /// actions are normalised.
    pub fn action_bounds(&self) -> ([f64; 2], [f64; 2]) {
        if self.config.normalize_actions {
            return ([-1.0; 2], [1.0; 2]);
        }
        let l = &self.action_limits;
        match self.action_dynamics {
            Dynamics::Unicycle => ([-l.a_max, -l.w_max], [l.a_max, l.w_max]),
            Dynamics::Holonomic => ([-l.v_max, -l.v_max], [l.v_max, l.v_max]),
        }
    }
    /// The running episode's simulation.
    pub fn simulation(&self) -> Option<&Simulation> {
        self.episode.as_ref().map(|e| &e.sim)
    }
    /// The running episode's concrete scene.
    pub fn scene(&self) -> Option<&Scene> {
        self.episode.as_ref().map(|e| &e.scene)
    }
    /// Agent index of each learner in the running episode.
    pub fn learner_agents(&self) -> &[usize] {
        self.episode.as_ref().map_or(&[], |e| &e.learners)
    }
    /// Whether each learner's episode is over.
    pub fn learners_done(&self) -> &[bool] {
        self.episode.as_ref().map_or(&[], |e| &e.done)
    }
    /// Whether the episode is over for every learner (or there is none).
    pub fn is_done(&self) -> bool {
        self.episode
            .as_ref()
            .is_none_or(|e| e.done.iter().all(|d| *d))
    }

    /// The scene of the episode with sampling seed `seed`, and its simulation.
    fn start(&self, seed: u64) -> Result<Episode, EnvError> {
        let scene = if self.config.sample {
            let file = crate::eval::sample(&self.base, &self.spec, seed)?;
            self.base
                .variant(&file, &format!("{}#seed{seed}", self.base.source))?
        } else {
            let mut s = (*self.base).clone();
            s.set_seed(seed);
            s
        };
        let learners: Vec<usize> = if self.config.sample {
            (0..self.config.learners).collect()
        } else {
            (0..scene.agents.len())
                .filter(|&i| scene.agents[i].planner_type() == "external")
                .collect()
        };
        if learners.is_empty() {
            return Err(SceneError::unlocated(
                &scene.source,
                "agents",
                "the scene has no `external` agent to learn (with `sample: false`, its external agents are the learners)".to_string(),
            )
            .into());
        }
        for &i in &learners {
            let a = &scene.agents[i];
            if a.planner_type() != "external" {
                return Err(SceneError::unlocated(
                    &scene.source,
                    "learner",
                    format!(
                        "the learners' profile `{}` has planner type `{}`; a learner needs planner type `external`",
                        self.config.learner,
                        a.planner_type()
                    ),
                )
                .into());
            }
        }
        let sim = scene.simulation()?;
        let mut track = Track::default();
        track.record(&sim);
        let n = learners.len();
        Ok(Episode {
            scene,
            sim,
            track,
            seed,
            learners,
            done: vec![false; n],
            returns: vec![0.0; n],
        })
    }

    /// Starts an episode and writes each learner's observation into `obs` (`learners x
    /// dim`). With `Some(seed)` the episode is sample `seed` (the same seed, the same
    /// episode) and later resets without a seed continue a stream derived from it.
    /// Returns the episode's sampling seed.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<u64, EnvError> {
        let seed = match seed {
            Some(s) => {
                self.seeds = ChaCha8Rng::seed_from_u64(s ^ 0x1EA2_5EED_0000_0000);
                s
            }
            None => self.seeds.next_u64() >> 1,
        };
        let ep = self.start(seed)?;
        if ep.learners.len() != self.learners || ep.scene.agents.len() - 1 != self.others {
            // Only a profile or scene that changes between draws can do this.
            return Err(SceneError::unlocated(
                &ep.scene.source,
                "agents",
                "the number of agents changed between episodes".to_string(),
            )
            .into());
        }
        self.episode = Some(ep);
        self.observe(obs);
        Ok(seed)
    }

    /// Writes each learner's observation into `obs` (`learners x dim`).
    pub fn observe(&self, obs: &mut [f32]) {
        let Some(ep) = &self.episode else { return };
        let dim = self.layout.dim();
        for (row, &i) in obs.chunks_exact_mut(dim).zip(&ep.learners) {
            let w = ep.sim.world();
            let others = ep.sim.observed_agents(AgentId(i)).unwrap_or_default();
            encode(
                &Observed {
                    state: &w.states[i],
                    goal: &w.agents[i].goal,
                    others: &others,
                    map: &w.map,
                },
                &self.layout,
                self.config.observation.frame,
                row,
            );
        }
    }

    /// The control an action asks for, within the learner's limits.
    fn control(&self, i: usize, action: [f64; 2]) -> Control {
        let ep = self.episode.as_ref().expect("episode");
        let l = &ep.scene.agents[i].spec.limits;
        let (hi0, hi1) = match self.action_dynamics {
            Dynamics::Unicycle => (l.a_max, l.w_max),
            Dynamics::Holonomic => (l.v_max, l.v_max),
        };
        let [u0, u1] = if self.config.normalize_actions {
            [
                action[0].clamp(-1.0, 1.0) * hi0,
                action[1].clamp(-1.0, 1.0) * hi1,
            ]
        } else {
            [action[0].clamp(-hi0, hi0), action[1].clamp(-hi1, hi1)]
        };
        match self.action_dynamics {
            Dynamics::Unicycle => Control::Unicycle { a: u0, w: u1 },
            Dynamics::Holonomic => Control::Velocity { vx: u0, vy: u1 },
        }
    }

    /// Applies one action per learner (`learners x 2`), steps the world once and writes
    /// the observations into `obs` and each learner's result into `out`. Actions of
    /// learners whose episode is over are ignored. A NaN action is refused before
    /// anything moves.
    pub fn step(
        &mut self,
        actions: &[f64],
        obs: &mut [f32],
        out: &mut [LearnerStep],
    ) -> Result<(), EnvError> {
        if self.episode.is_none() {
            return Err(EnvError::NeedsReset("step before reset: call reset first"));
        }
        if self.is_done() {
            return Err(EnvError::NeedsReset(
                "the episode is over: call reset before stepping again",
            ));
        }
        if actions.len() != 2 * self.learners {
            return Err(EnvError::Action(format!(
                "expected {} numbers ({} learner(s) x 2), got {}",
                2 * self.learners,
                self.learners,
                actions.len()
            )));
        }
        if let Some(k) = actions.iter().position(|a| !a.is_finite()) {
            return Err(EnvError::Action(format!(
                "entry {k} is {} (actions must be finite)",
                actions[k]
            )));
        }
        let ep = self.episode.as_ref().expect("episode");
        let n = ep.learners.len();
        let controls: Vec<Control> = (0..n)
            .map(|j| self.control(ep.learners[j], [actions[2 * j], actions[2 * j + 1]]))
            .collect();
        let w = ep.sim.world();
        let prev_d2: Vec<f64> = ep
            .learners
            .iter()
            .map(|&i| (w.states[i].position() - w.agents[i].goal.position()).norm_squared())
            .collect();
        let ep = self.episode.as_mut().expect("episode");
        for (j, c) in controls.iter().enumerate() {
            if !ep.done[j] {
                ep.sim
                    .set_control(AgentId(ep.learners[j]), *c)
                    .expect("learners are external agents");
            }
        }
        ep.sim.step();
        ep.track.record(&ep.sim);
        let ended = ep.sim.is_done();
        for j in 0..n {
            if ep.done[j] {
                out[j] = LearnerStep {
                    terminated: true,
                    ..LearnerStep::default()
                };
                continue;
            }
            let i = ep.learners[j];
            let w = ep.sim.world();
            let d2 = (w.states[i].position() - w.agents[i].goal.position()).norm_squared();
            // A learner still in its episode had neither reached nor collided before.
            let now = ep.sim.outcome(AgentId(i));
            let reached = now == Outcome::Reached;
            let collided = now == Outcome::Collided;
            let terms = step_reward(
                &self.config.reward,
                &StepFacts {
                    prev_d2: prev_d2[j],
                    d2,
                    control: controls[j],
                    reached,
                    collided,
                },
            );
            let terminated = now != Outcome::Timeout;
            let truncated = !terminated && ended;
            ep.returns[j] += terms.total;
            ep.done[j] = terminated || truncated;
            out[j] = LearnerStep {
                terms,
                terminated,
                truncated,
                distance: d2.sqrt(),
            };
        }
        self.observe(obs);
        Ok(())
    }

    /// How the episode went so far: outcomes, returns and every agent's metrics.
    pub fn summary(&self) -> Option<EpisodeSummary> {
        let ep = self.episode.as_ref()?;
        let n = ep.scene.agents.len();
        let agents = crate::eval::metrics::agent_results(
            &ep.scene,
            &ep.sim,
            &ep.track,
            &vec![None; n],
            &MetricSettings::default(),
        );
        Some(EpisodeSummary {
            seed: ep.seed,
            steps: ep.sim.world().step,
            learners: ep
                .learners
                .iter()
                .map(|&i| ep.sim.outcome(AgentId(i)))
                .collect(),
            returns: ep.returns.clone(),
            agents,
        })
    }
}
