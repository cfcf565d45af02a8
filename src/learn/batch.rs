//! Many environments stepped in one call, in parallel, into caller-owned buffers, with
//! automatic resets: what makes training fast (no process or Python object per
//! environment). Environments are independent and seeded, so results do not depend on
//! the thread count.

use rayon::prelude::*;

use super::config::EnvConfig;
use super::env::{EnvError, EpisodeSummary, LearnerStep, NavigationEnv};

/// What happens to an environment whose episode ended (Gymnasium's autoreset modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Autoreset {
    /// The step after the last one resets it: that step's action is ignored, its
    /// observation is the new episode's first, its reward 0 (Gymnasium's default).
    #[default]
    NextStep,
    /// It is reset in the same step: the observation is the new episode's first and the
    /// last one is written into `final_obs` (Stable-Baselines3's convention).
    SameStep,
    /// Never: stepping an ended environment is an error until it is reset.
    Disabled,
}

/// Reward terms written per learner by [`BatchEnv::step`], in this order.
pub const TERMS: [&str; 6] = [
    "goal",
    "energy",
    "shaped",
    "terminal",
    "collision",
    "distance",
];

/// The buffers one batched step writes (`n` environments, `l` learners each, rows of
/// `dim`).
pub struct BatchBuffers<'a> {
    /// Observations, `n x l x dim`.
    pub obs: &'a mut [f32],
    /// Rewards, `n x l`.
    pub reward: &'a mut [f64],
    /// Learner reached its goal or collided, `n x l`.
    pub terminated: &'a mut [bool],
    /// Episode stopped otherwise (step limit, others' collision), `n x l`.
    pub truncated: &'a mut [bool],
    /// The reward terms of [`TERMS`], `n x l x 6`.
    pub terms: &'a mut [f64],
    /// With [`Autoreset::SameStep`]: the last observation of each environment that ended
    /// in this step, `n x l x dim` (other rows untouched).
    pub final_obs: &'a mut [f32],
    /// Whether each environment ended in this step (its summary is then in
    /// [`BatchEnv::take_summaries`]), `n`.
    pub ended: &'a mut [bool],
}

/// `n` environments of one configuration.
pub struct BatchEnv {
    envs: Vec<NavigationEnv>,
    autoreset: Autoreset,
    pending_reset: Vec<bool>,
    summaries: Vec<Option<EpisodeSummary>>,
    pool: Option<rayon::ThreadPool>,
    scratch: Vec<Vec<LearnerStep>>,
}

impl BatchEnv {
    /// `n` environments of `config` (the scene is read once), stepped on `threads`
    /// threads (`None`: rayon's global pool).
    pub fn new(
        config: EnvConfig,
        n: usize,
        autoreset: Autoreset,
        threads: Option<usize>,
    ) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::Config(super::config::EnvConfigError {
                field: "num_envs".into(),
                message: "must be at least 1".into(),
            }));
        }
        let first = NavigationEnv::new(config.clone())?;
        let base = first.base_scene().clone();
        let mut envs = vec![first];
        for _ in 1..n {
            envs.push(NavigationEnv::from_scene(config.clone(), base.clone())?);
        }
        let pool = match threads {
            Some(t) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| {
                        EnvError::Config(super::config::EnvConfigError {
                            field: "threads".into(),
                            message: e.to_string(),
                        })
                    })?,
            ),
            None => None,
        };
        let l = envs[0].learners();
        Ok(Self {
            scratch: vec![vec![LearnerStep::default(); l]; n],
            pending_reset: vec![false; n],
            summaries: (0..n).map(|_| None).collect(),
            envs,
            autoreset,
            pool,
        })
    }

    /// The environments.
    pub fn envs(&self) -> &[NavigationEnv] {
        &self.envs
    }
    /// How many environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }
    /// Never true (a batch has at least one environment).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
    /// Learners per environment.
    pub fn learners(&self) -> usize {
        self.envs[0].learners()
    }
    /// Length of one observation row.
    pub fn dim(&self) -> usize {
        self.envs[0].layout().dim()
    }

    /// Resets the environments where `mask` is true (all when `None`), environment `i`
    /// with seed `seed + i` when a seed is given, and writes their observations into
    /// `obs` (`n x l x dim`; other rows untouched). Returns each reset environment's
    /// sampling seed.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
        mask: Option<&[bool]>,
        obs: &mut [f32],
    ) -> Result<Vec<Option<u64>>, EnvError> {
        let row = self.learners() * self.dim();
        let n = self.len();
        if obs.len() != n * row || mask.is_some_and(|m| m.len() != n) {
            return Err(EnvError::Buffers(format!(
                "buffers of the wrong size for {n} environments"
            )));
        }
        let envs = &mut self.envs;
        let pending = &mut self.pending_reset;
        let pool = self.pool.as_ref();
        let mut work = move || {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(row))
                .zip(pending.par_iter_mut())
                .enumerate()
                .map(|(i, ((env, o), p))| {
                    if mask.is_some_and(|m| !m[i]) {
                        return Ok(None);
                    }
                    *p = false;
                    env.reset(seed.map(|s| s.wrapping_add(i as u64)), o)
                        .map(Some)
                })
                .collect::<Result<Vec<_>, _>>()
        };
        match pool {
            Some(p) => p.install(work),
            None => work(),
        }
    }

    /// Steps every environment with its learners' actions (`n x l x 2`), resetting ended
    /// ones as the autoreset mode says.
    pub fn step(&mut self, actions: &[f64], out: BatchBuffers<'_>) -> Result<(), EnvError> {
        let (n, l, dim) = (self.len(), self.learners(), self.dim());
        let row = l * dim;
        if actions.len() != n * l * 2 {
            return Err(EnvError::Action(format!(
                "expected {} numbers ({n} environments x {l} learner(s) x 2), got {}",
                n * l * 2,
                actions.len()
            )));
        }
        if let Some(k) = actions.iter().position(|a| !a.is_finite()) {
            return Err(EnvError::Action(format!(
                "environment {}: entry {} is {} (actions must be finite)",
                k / (2 * l),
                k % (2 * l),
                actions[k]
            )));
        }
        if out.obs.len() != n * row
            || out.final_obs.len() != n * row
            || out.reward.len() != n * l
            || out.terminated.len() != n * l
            || out.truncated.len() != n * l
            || out.terms.len() != n * l * TERMS.len()
            || out.ended.len() != n
        {
            return Err(EnvError::Buffers(format!(
                "buffers of the wrong size for {n} environments"
            )));
        }
        if self.autoreset == Autoreset::Disabled
            && let Some(i) = self.envs.iter().position(|e| e.is_done())
        {
            // Refused before any environment moves, so that no step is half taken.
            return Err(EnvError::NeedsReset(if i == 0 {
                "environment 0's episode is over and autoreset is disabled: reset it first"
            } else {
                "an environment's episode is over and autoreset is disabled: reset it first"
            }));
        }
        let autoreset = self.autoreset;
        let BatchBuffers {
            obs,
            reward,
            terminated,
            truncated,
            terms,
            final_obs,
            ended,
        } = out;
        let envs = &mut self.envs;
        let pending = &mut self.pending_reset;
        let summaries = &mut self.summaries;
        let scratch = &mut self.scratch;
        let mut work = move || {
            (
                envs.par_iter_mut(),
                actions.par_chunks(2 * l),
                obs.par_chunks_mut(row),
                final_obs.par_chunks_mut(row),
                reward.par_chunks_mut(l),
                terminated.par_chunks_mut(l),
                truncated.par_chunks_mut(l),
                terms.par_chunks_mut(l * TERMS.len()),
                ended.par_iter_mut(),
                pending.par_iter_mut(),
                summaries.par_iter_mut(),
                scratch.par_iter_mut(),
            )
                .into_par_iter()
                .map(|(env, a, o, fo, r, te, tr, tm, end, p, summary, steps)| {
                    *end = false;
                    if *p {
                        // Next-step autoreset: this step only starts the new episode.
                        *p = false;
                        env.reset(None, o)?;
                        r.fill(0.0);
                        te.fill(false);
                        tr.fill(false);
                        tm.fill(0.0);
                        // The new episode's distances (the observation's ego feature 6).
                        for j in 0..l {
                            tm[j * TERMS.len() + 5] = f64::from(o[j * dim + 6]);
                        }
                        return Ok(());
                    }
                    env.step(a, o, steps)?;
                    for (j, s) in steps.iter().enumerate() {
                        r[j] = s.terms.total;
                        te[j] = s.terminated;
                        tr[j] = s.truncated;
                        let t = &mut tm[j * TERMS.len()..(j + 1) * TERMS.len()];
                        t.copy_from_slice(&[
                            s.terms.goal,
                            s.terms.energy,
                            s.terms.shaped,
                            s.terms.terminal,
                            s.terms.collision,
                            s.distance,
                        ]);
                    }
                    if env.is_done() {
                        *end = true;
                        *summary = env.summary();
                        match autoreset {
                            Autoreset::NextStep => *p = true,
                            Autoreset::SameStep => {
                                fo.copy_from_slice(o);
                                env.reset(None, o)?;
                            }
                            Autoreset::Disabled => {}
                        }
                    }
                    Ok(())
                })
                .collect::<Result<(), EnvError>>()
        };
        match self.pool.as_ref() {
            Some(p) => p.install(work),
            None => work(),
        }
    }

    /// The summaries of the episodes that ended since the last call, by environment.
    pub fn take_summaries(&mut self) -> Vec<Option<EpisodeSummary>> {
        self.summaries.iter_mut().map(Option::take).collect()
    }

    /// Environment `i`.
    pub fn env(&self, i: usize) -> Option<&NavigationEnv> {
        self.envs.get(i)
    }

    /// Runs `f` on the batch's threads.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }
}
