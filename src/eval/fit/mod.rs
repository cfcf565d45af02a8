//! Fitting agents to a recording: the parameters of the recorded agents (body and
//! planner numbers, [`Parameter`], [`BODY_PARAMETERS`]) that make a closed-loop
//! simulation from the recorded first states, bound for the recorded last positions,
//! replay the recording best, by its displacement errors (ADE, FDE, optionally
//! time-aligned). The search is derivative-free (Nelder-Mead from several starts, each
//! reported as a [`StartReport`]), episodes in parallel, deterministic for a seed. Any
//! planner with numeric parameters can be fitted, so models can be compared by how well
//! each reconstructs the same recording.

mod options;
mod params;
mod search;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use options::{FitError, FitOptions, Objective};
pub use params::{BODY_PARAMETERS, BoundsFrom, Parameter};
pub use search::{Evaluation, StartReport, StartStatus};

use super::recorded::{replaying, set_going, simulate, simulate_replaying};
use crate::recording::Resampled;
use crate::recording::compare::{DisplacementErrors, aligned_displacement_errors};
use crate::scene::{LimitsPatch, PerceptionPatch, Profile, Scene, SceneError};

/// A fitted parameter: where it started, its range, where it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    /// The parameter.
    #[serde(flatten)]
    pub parameter: Parameter,
    /// The fitted value.
    pub fitted: f64,
}

/// What a fit did, as `fit.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The recording's source.
    pub recording: String,
    /// The scene's source.
    pub scene: String,
    /// What was minimised.
    pub objective: Objective,
    /// The time alignment allowed (s).
    pub align_s: f64,
    /// Whether one set of values served all fitted agents.
    pub shared: bool,
    /// The seed of the random starts.
    pub seed: u64,
    /// The planner seeds every candidate was simulated with (errors averaged over them;
    /// the outputs' trajectories and scene are the first's).
    pub seeds: Vec<u64>,
    /// Every fitted parameter of every fitted agent.
    pub parameters: Vec<FittedParameter>,
    /// The objective with the scene's values and with the fitted ones (m).
    pub cost_before: f64,
    /// See `cost_before`.
    pub cost_after: f64,
    /// The displacement errors with the scene's values.
    pub before: DisplacementErrors,
    /// The displacement errors with the fitted values.
    pub after: DisplacementErrors,
    /// Episodes simulated (distinct points, both stages).
    pub evaluations: usize,
    /// Stage 1, per fitted agent: its own variables against the others walking as
    /// recorded (empty when `shared`, with one agent, or with `decouple` off).
    pub decoupled: Vec<DecoupledFit>,
    /// The index of the closed-loop start whose best point was taken.
    pub best_start: usize,
    /// Stage 2, closed loop: each start's search (points as parameter values, in
    /// `variables` order; after stage 1 two starts: stage 1's values and the scene's).
    pub starts: Vec<StartReport>,
    /// The searched variables' names (`agent:parameter`, or `parameter` when shared): the
    /// order of every point's values.
    pub variables: Vec<String>,
    /// Every simulated point in the order first evaluated.
    pub history: Vec<Evaluation>,
}

/// Stage 1 of a fit for one agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecoupledFit {
    /// The recorded agent.
    pub agent: String,
    /// Its variables (the order of its points' values).
    pub variables: Vec<String>,
    /// Its own objective with the scene's values (others walking as recorded).
    pub cost_before: f64,
    /// The same with stage 1's best values.
    pub cost_after: f64,
    /// The start whose best point was taken.
    pub best_start: usize,
    /// Each start's search.
    pub starts: Vec<StartReport>,
}

/// The mean of displacement errors of one recording (per agent and overall).
fn mean_errors(all: &[DisplacementErrors]) -> DisplacementErrors {
    let n = all.len().max(1) as f64;
    let mut out = all[0].clone();
    out.ade = all.iter().map(|e| e.ade).sum::<f64>() / n;
    out.fde = all.iter().map(|e| e.fde).sum::<f64>() / n;
    for (i, a) in out.agents.iter_mut().enumerate() {
        a.ade = all.iter().map(|e| e.agents[i].ade).sum::<f64>() / n;
        a.fde = all.iter().map(|e| e.agents[i].fde).sum::<f64>() / n;
    }
    out
}

/// The start with the lowest cost (the first of equals).
fn best_of(starts: &[StartReport]) -> usize {
    (0..starts.len())
        .min_by(|&a, &b| starts[a].cost.total_cmp(&starts[b].cost))
        .unwrap_or(0)
}

/// A finished fit: its report, the fitted concrete scene and the trajectories before and
/// after (positions per step, in the recording's agent order).
#[derive(Debug, Clone)]
pub struct Fit {
    /// What was done and found.
    pub report: FitReport,
    /// The recorded scene with the fitted values written into its agents.
    pub scene: Scene,
    /// The scene agent of each recorded track.
    pub agents: Vec<usize>,
    /// Simulated positions with the scene's values.
    pub before: Vec<Vec<[f64; 2]>>,
    /// Simulated positions with the fitted values.
    pub after: Vec<Vec<[f64; 2]>>,
}

/// Positions per step of each recorded agent.
type Paths = Vec<Vec<[f64; 2]>>;

/// One searched variable: the (scene agent, parameter) pairs it sets (one, or every
/// fitted agent's when shared).
struct Variable {
    name: String,
    targets: Vec<(usize, Parameter)>,
}

impl Variable {
    fn bounds(&self) -> [f64; 2] {
        self.targets[0].1.bounds
    }
    fn value(&self, u: f64) -> f64 {
        let [lo, hi] = self.bounds();
        lo + (hi - lo) * u.clamp(0.0, 1.0)
    }
    fn unit(&self, x: f64) -> f64 {
        let [lo, hi] = self.bounds();
        if hi > lo {
            ((x - lo) / (hi - lo)).clamp(0.0, 1.0)
        } else {
            0.5
        }
    }
}

/// Fits `options.params` of the agents of `scene` to the recording `rec` (on the
/// scene's `dt`; `source` names it in messages): see the module documentation.
pub fn fit(
    scene: &Scene,
    rec: &Resampled,
    source: &str,
    options: &FitOptions,
) -> Result<Fit, FitError> {
    options.validate()?;
    let (base, matched) = set_going(scene, rec, source)?;
    let labels: Vec<&str> = rec.tracks.iter().map(|t| t.agent.as_str()).collect();
    for a in &options.agents {
        if !labels.contains(&a.as_str()) {
            return Err(FitError::Option {
                option: "agents",
                message: format!(
                    "`{a}` is no recorded agent; the recording has {}",
                    labels.join(", ")
                ),
            });
        }
    }
    let fitted: Vec<(usize, &str)> = matched
        .iter()
        .zip(&labels)
        .filter(|(_, l)| options.agents.is_empty() || options.agents.iter().any(|a| a == *l))
        .map(|(&k, &l)| (k, l))
        .collect();
    let mut variables: Vec<Variable> = Vec::new();
    for name in &options.params {
        let given = options.bounds.get(name).copied();
        let mut targets = Vec::new();
        for &(k, label) in &fitted {
            let p = params::resolve(&base, &base.agents[k], label, name, given)?;
            targets.push((k, p));
        }
        if options.shared {
            variables.push(Variable {
                name: name.clone(),
                targets,
            });
        } else {
            for t in targets {
                variables.push(Variable {
                    name: format!("{}:{name}", t.1.agent),
                    targets: vec![t],
                });
            }
        }
    }
    let max_shift = (options.align / base.settings.dt).round() as usize;
    // Every (scene agent, parameter) target and the variable setting it.
    let targets: Vec<(usize, &Parameter)> = variables
        .iter()
        .flat_map(|v| v.targets.iter().map(|(k, p)| (*k, p)))
        .collect();
    let seeds: Vec<u64> = if options.seeds.is_empty() {
        vec![base.seed]
    } else {
        options.seeds.clone()
    };
    // One episode: `values` per variable; the tracks `replayed` walked as recorded; the
    // planners seeded by `seed`.
    let run_seed =
        |values: &[f64], replayed: &[usize], seed: u64| -> Result<(Scene, Paths), FitError> {
            let replayed_agents: Vec<usize> = replayed.iter().map(|&i| matched[i]).collect();
            let mut file = replaying(&base.file, &replayed_agents);
            file.seed = seed;
            let expanded: Vec<f64> = variables
                .iter()
                .zip(values)
                .flat_map(|(v, &x)| std::iter::repeat_n(x, v.targets.len()))
                .collect();
            params::apply(&base, &mut file, &targets, &expanded)?;
            let concrete = base.variant(&file, &format!("{}#fit", base.source))?;
            let paths = if replayed.is_empty() {
                simulate(&concrete, &matched)?
            } else {
                simulate_replaying(&concrete, &matched, rec, replayed)?
            };
            Ok((concrete, paths))
        };
    let score = |paths: &[Vec<[f64; 2]>]| aligned_displacement_errors(rec, paths, max_shift);
    // The first seed's episode (what the outputs show) and the errors averaged over all
    // seeds (what is minimised).
    let run = |values: &[f64],
               replayed: &[usize]|
     -> Result<(Scene, Paths, DisplacementErrors), FitError> {
        let runs: Vec<Result<(Scene, Paths), FitError>> = seeds
            .par_iter()
            .map(|&seed| run_seed(values, replayed, seed))
            .collect();
        let mut first = None;
        let mut errors = Vec::with_capacity(runs.len());
        for r in runs {
            let (scene, paths) = r?;
            errors.push(score(&paths));
            if first.is_none() {
                first = Some((scene, paths));
            }
        }
        let (scene, paths) = first.expect("at least one seed");
        Ok((scene, paths, mean_errors(&errors)))
    };
    let to_values =
        |u: &[f64]| -> Vec<f64> { variables.iter().zip(u).map(|(v, &x)| v.value(x)).collect() };
    let initial: Vec<f64> = variables.iter().map(|v| v.targets[0].1.initial).collect();
    let initial_unit: Vec<f64> = variables
        .iter()
        .zip(&initial)
        .map(|(v, &x)| v.unit(x))
        .collect();
    let before_runs: Vec<Result<(Paths, DisplacementErrors), SceneError>> = seeds
        .par_iter()
        .map(|&seed| {
            let mut file = base.file.clone();
            file.seed = seed;
            let scene = base.variant(&file, &format!("{}#before", base.source))?;
            let paths = simulate(&scene, &matched)?;
            let errors = score(&paths);
            Ok((paths, errors))
        })
        .collect();
    let mut before = None;
    let mut errors = Vec::new();
    for r in before_runs {
        let (paths, e) = r?;
        errors.push(e);
        before.get_or_insert(paths);
    }
    let before = before.expect("at least one seed");
    let before_errors = mean_errors(&errors);

    // Stage 1 (decoupled): each fitted agent alone against the others walking as
    // recorded, over its own variables.
    let decouple = options.decouple && !options.shared && rec.tracks.len() > 1;
    let mut decoupled = Vec::new();
    let mut evaluations = 0;
    let mut first = initial_unit.clone();
    // The agents in parallel (their searches are independent).
    let alone = |&(k, label): &(usize, &str)| -> (DecoupledFit, Vec<(usize, f64)>, usize) {
        let i = matched.iter().position(|&m| m == k).unwrap_or(0);
        let own: Vec<usize> = (0..variables.len())
            .filter(|&v| variables[v].targets[0].0 == k)
            .collect();
        let others: Vec<usize> = (0..rec.tracks.len()).filter(|&j| j != i).collect();
        let at = |u: &[f64]| {
            let mut full = initial_unit.clone();
            for (&v, &x) in own.iter().zip(u) {
                full[v] = x;
            }
            full
        };
        let objective = |u: &[f64]| -> f64 {
            match run(&to_values(&at(u)), &others) {
                Ok((_, _, errors)) => options.objective.of_agent(&errors, i),
                Err(_) => search::FAILED_COST,
            }
        };
        let own_first: Vec<f64> = own.iter().map(|&v| initial_unit[v]).collect();
        let (mut starts, cache) = search::run(&search::Search {
            objective: &objective,
            firsts: vec![own_first.clone()],
            random: options.starts - 1,
            iterations: options.iterations,
            tolerance: options.tolerance,
            seed: options.seed ^ (k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15),
        });
        let best = best_of(&starts);
        let found: Vec<(usize, f64)> = own
            .iter()
            .copied()
            .zip(starts[best].best.iter().copied())
            .collect();
        let own_values = |u: &[f64]| -> Vec<f64> {
            own.iter()
                .zip(u)
                .map(|(&v, &x)| variables[v].value(x))
                .collect()
        };
        let cost_before = objective(&own_first);
        for s in &mut starts {
            s.initial = own_values(&s.initial);
            s.best = own_values(&s.best);
        }
        let report = DecoupledFit {
            agent: label.to_string(),
            variables: own.iter().map(|&v| variables[v].name.clone()).collect(),
            cost_before,
            cost_after: starts[best].cost,
            best_start: best,
            starts,
        };
        (report, found, cache.len())
    };
    if decouple {
        let results: Vec<_> = fitted.par_iter().map(alone).collect();
        for (report, found, n) in results {
            for (v, x) in found {
                first[v] = x;
            }
            evaluations += n;
            decoupled.push(report);
        }
    }

    // Stage 2 (closed loop): everybody simulated, every variable.
    let objective = |u: &[f64]| -> f64 {
        match run(&to_values(u), &[]) {
            Ok((_, _, errors)) => options.objective.of(&errors),
            Err(_) => search::FAILED_COST,
        }
    };
    let (firsts, random) = if decouple {
        (vec![first, initial_unit.clone()], 0)
    } else {
        (vec![initial_unit.clone()], options.starts - 1)
    };
    let (mut starts, points) = search::run(&search::Search {
        objective: &objective,
        firsts,
        random,
        iterations: options.iterations,
        tolerance: options.tolerance,
        seed: options.seed,
    });
    let best_start = best_of(&starts);
    let best_values = to_values(&starts[best_start].best);
    let (scene_after, after, after_errors) = run(&best_values, &[])?;
    for s in &mut starts {
        s.initial = to_values(&s.initial);
        s.best = to_values(&s.best);
    }
    let history: Vec<Evaluation> = points
        .into_iter()
        .map(|(u, cost)| Evaluation {
            values: to_values(&u),
            cost,
        })
        .collect();
    evaluations += history.len();
    let parameters = variables
        .iter()
        .zip(&best_values)
        .flat_map(|(v, &x)| {
            v.targets.iter().map(move |(_, p)| FittedParameter {
                parameter: p.clone(),
                fitted: if p.integer { x.round() } else { x },
            })
        })
        .collect();
    let report = FitReport {
        recording: source.to_string(),
        scene: scene.source.clone(),
        objective: options.objective,
        align_s: max_shift as f64 * base.settings.dt,
        shared: options.shared,
        seed: options.seed,
        seeds: seeds.clone(),
        parameters,
        cost_before: options.objective.of(&before_errors),
        cost_after: options.objective.of(&after_errors),
        before: before_errors,
        after: after_errors,
        evaluations,
        decoupled,
        best_start,
        starts,
        variables: variables.iter().map(|v| v.name.clone()).collect(),
        history,
    };
    Ok(Fit {
        report,
        scene: scene_after,
        agents: matched,
        before,
        after,
    })
}

/// Scene agent `k` of `scene` as an agent profile: its body, limits, senses and
/// planner, as a fit leaves them (write it with [`Profile::to_yaml`]).
pub fn agent_profile(scene: &Scene, k: usize, description: String) -> Profile {
    let a = &scene.agents[k];
    let l = &a.spec.limits;
    let p = &a.spec.perception;
    Profile {
        description: Some(description),
        radius: a.spec.radius,
        dynamics: a.spec.dynamics,
        limits: LimitsPatch {
            v_min: Some(l.v_min),
            v_max: Some(l.v_max),
            a_max: Some(l.a_max),
            w_max: Some(l.w_max),
        },
        goal_tolerance: a.spec.goal.tolerance,
        perception: Some(PerceptionPatch {
            range: Some(p.range),
            line_of_sight: Some(p.line_of_sight),
            rear_occlusion: Some(p.rear_occlusion),
            behind_radius: Some(p.behind_radius),
        }),
        planner: a.planner.clone(),
        randomize: Default::default(),
    }
}
