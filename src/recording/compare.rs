//! How far simulated trajectories are from a recording: the average and final
//! displacement errors (ADE, FDE) of trajectory prediction, on the recording's grid.

use serde::{Deserialize, Serialize};

use super::Resampled;

/// One agent's errors (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentErrors {
    /// Its label in the recording.
    pub agent: String,
    /// Mean distance between simulated and recorded positions over its recorded steps.
    pub ade: f64,
    /// The distance at its last recorded step.
    pub fde: f64,
    /// The steps compared.
    pub steps: usize,
    /// The time shift (steps) of the simulation that these errors are for: the simulated
    /// position at step `k + shift_steps` is compared with the recorded one at `k`. Zero
    /// unless time-aligned ([`aligned_displacement_errors`]).
    #[serde(default)]
    pub shift_steps: i64,
}

/// Displacement errors of a whole recording (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DisplacementErrors {
    /// Mean over every compared (agent, step).
    pub ade: f64,
    /// Mean over agents of their final errors.
    pub fde: f64,
    /// Per agent, in the recording's order.
    pub agents: Vec<AgentErrors>,
}

/// The errors of `simulated` against `recorded`: `simulated[i][k]` is the position of the
/// recording's agent `i` at grid step `k` (step 0 at the recording's `t0`). A simulation
/// that ended before a track (its agents arrived) counts its last position for the steps
/// after; an agent with no simulated position at all is compared with NaN (and makes
/// the errors NaN), as is a track with no steps.
pub fn displacement_errors(
    recorded: &Resampled,
    simulated: &[Vec<[f64; 2]>],
) -> DisplacementErrors {
    aligned_displacement_errors(recorded, simulated, 0)
}

/// [`displacement_errors`] time-aligned: each agent's simulation is shifted by the whole
/// number of steps `s`, `|s| <= max_shift`, that gives it the smallest ADE (the simulated
/// position at step `k + s`, held at its first and last, against the recorded one at
/// `k`; ties go to the smaller `|s|`, then to the earlier). This scores a model that
/// walks the recorded path a little early or late by its path, not its timing.
pub fn aligned_displacement_errors(
    recorded: &Resampled,
    simulated: &[Vec<[f64; 2]>],
    max_shift: usize,
) -> DisplacementErrors {
    let mut agents = Vec::with_capacity(recorded.tracks.len());
    let (mut sum, mut count) = (0.0, 0usize);
    let shifts: Vec<i64> = (0..=max_shift as i64)
        .flat_map(|m| if m == 0 { vec![0] } else { vec![-m, m] })
        .collect();
    for (i, track) in recorded.tracks.iter().enumerate() {
        let sim = simulated.get(i).map(Vec::as_slice).unwrap_or(&[]);
        let at = |k: i64| -> [f64; 2] {
            let k = usize::try_from(k).unwrap_or(0);
            sim.get(k)
                .or(sim.last())
                .copied()
                .unwrap_or([f64::NAN, f64::NAN])
        };
        let errors = |shift: i64| -> (f64, f64) {
            let mut agent_sum = 0.0;
            let mut last = f64::NAN;
            for (j, s) in track.states.iter().enumerate() {
                let p = at((track.first_step + j) as i64 + shift);
                last = (p[0] - s.x).hypot(p[1] - s.y);
                agent_sum += last;
            }
            (agent_sum, last)
        };
        let mut best = (0, errors(0));
        for &shift in &shifts[1..] {
            let e = errors(shift);
            if e.0 < best.1.0 {
                best = (shift, e);
            }
        }
        let (shift, (agent_sum, last)) = best;
        let steps = track.states.len();
        sum += agent_sum;
        count += steps;
        agents.push(AgentErrors {
            agent: track.agent.clone(),
            ade: if steps > 0 {
                agent_sum / steps as f64
            } else {
                f64::NAN
            },
            fde: last,
            steps,
            shift_steps: shift,
        });
    }
    let fde = agents.iter().map(|a| a.fde).sum::<f64>() / agents.len().max(1) as f64;
    DisplacementErrors {
        ade: if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        },
        fde,
        agents,
    }
}
