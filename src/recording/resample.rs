//! A recording on the simulation's time grid: positions interpolated linearly at
//! `t0 + k dt` (t0 the recording's first time) over each agent's recorded span; headings
//! and speeds interpolated where the file has them for every sample, else estimated from
//! the positions ([`Filter`]).

use crate::dynamics::State;

use super::{Recording, RecordingError, Track};

/// The most steps a resampled recording may span (10 million: 11.6 days at 0.1 s).
pub const MAX_STEPS: usize = 10_000_000;

/// How headings and speeds are estimated when a recording has none.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// The velocity at a step is the displacement over this window centred on it (s),
    /// divided by its length; one-sided at a track's ends. Smooths the jitter of
    /// tracked positions. Default 0.4 s (at least one step each side).
    pub window: f64,
    /// Below this speed (m/s) the agent is taken as standing: speed 0, heading held
    /// from the nearest step that moved (a standing agent's heading is not measured).
    /// Default 0.05 m/s.
    pub still_speed: f64,
    /// A step also stands when its window's displacement is shorter than this (m), so
    /// that tracking noise of a few centimetres neither turns nor moves a standing
    /// agent (one-sided windows at a track's ends are half as long). Default 0.05 m.
    pub still_distance: f64,
}

impl Default for Filter {
    fn default() -> Self {
        Self {
            window: 0.4,
            still_speed: 0.05,
            still_distance: 0.05,
        }
    }
}

/// One agent's track on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ResampledTrack {
    /// Its label in the file.
    pub agent: String,
    /// The grid step of its first state (0 for agents recorded from the start).
    pub first_step: usize,
    /// Its states at steps `first_step, first_step + 1, ...` (unicycle `State`s: the
    /// speed is the forward speed, never negative when estimated).
    pub states: Vec<State>,
}

impl ResampledTrack {
    /// The step after its last state.
    pub fn end_step(&self) -> usize {
        self.first_step + self.states.len()
    }
}

/// A recording on a time grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    /// The grid's step (s).
    pub dt: f64,
    /// The time of step 0 (s): the recording's earliest sample.
    pub t0: f64,
    /// The tracks, in the recording's order.
    pub tracks: Vec<ResampledTrack>,
}

impl Resampled {
    /// Steps covered: the end of the longest track.
    pub fn steps(&self) -> usize {
        self.tracks.iter().map(|t| t.end_step()).max().unwrap_or(0)
    }
}

/// `rec` on a grid of step `dt` (s), estimating missing headings and speeds with `filter`.
pub fn resample(rec: &Recording, dt: f64, filter: &Filter) -> Result<Resampled, RecordingError> {
    let unusable = |message: String| RecordingError::Unusable {
        file: rec.source.clone(),
        message,
    };
    if !(dt > 0.0) || !dt.is_finite() {
        return Err(unusable(format!(
            "the time step must be positive, got {dt}"
        )));
    }
    let t0 = rec
        .tracks
        .iter()
        .filter_map(|t| t.samples.first())
        .map(|s| s.t)
        .fold(f64::INFINITY, f64::min);
    if !t0.is_finite() {
        return Err(unusable("no samples".into()));
    }
    // Grid times within a nanosecond of a sample count as on it.
    const EPS: f64 = 1e-9;
    let tracks = rec
        .tracks
        .iter()
        .map(|track| {
            let (first, last) = (track.samples[0].t, track.samples[track.samples.len() - 1].t);
            let (from, to) = ((first - t0) / dt - EPS, (last - t0) / dt + EPS);
            if !(to < MAX_STEPS as f64) {
                return Err(unusable(format!(
                    "agent `{}` is recorded until {:.6e} s after the recording starts: more than {MAX_STEPS} steps of {dt} s",
                    track.agent,
                    last - t0
                )));
            }
            let first_step = from.ceil().max(0.0) as usize;
            let last_step = to.floor() as usize;
            if last_step < first_step {
                return Err(unusable(format!(
                    "agent `{}` is recorded for {:.3} s, between two steps of {dt} s: nothing to put on the grid",
                    track.agent,
                    last - first
                )));
            }
            let times: Vec<f64> = (first_step..=last_step)
                .map(|k| t0 + k as f64 * dt)
                .collect();
            Ok(ResampledTrack {
                agent: track.agent.clone(),
                first_step,
                states: track_states(track, &times, dt, filter),
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(Resampled { dt, t0, tracks })
}

/// Linear interpolation of `track` at `times` (within its span).
fn track_states(track: &Track, times: &[f64], dt: f64, filter: &Filter) -> Vec<State> {
    let s = &track.samples;
    let recorded = s.iter().all(|p| p.theta.is_some() && p.v.is_some());
    let mut j = 0;
    let mut states: Vec<State> = times
        .iter()
        .map(|&t| {
            while j + 1 < s.len() && s[j + 1].t < t {
                j += 1;
            }
            let (a, b) = (&s[j], &s[(j + 1).min(s.len() - 1)]);
            let w = if b.t > a.t {
                ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let lerp = |p: f64, q: f64| p + w * (q - p);
            let (theta, v) = if recorded {
                let (ta, tb) = (a.theta.unwrap_or(0.0), b.theta.unwrap_or(0.0));
                let turn = (tb - ta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                (ta + w * turn, lerp(a.v.unwrap_or(0.0), b.v.unwrap_or(0.0)))
            } else {
                (0.0, 0.0)
            };
            State::new(lerp(a.x, b.x), lerp(a.y, b.y), theta, v)
        })
        .collect();
    if !recorded {
        estimate_motion(&mut states, dt, filter);
    }
    states
}

/// Headings and speeds from positions: windowed central differences; standing steps
/// (slow, or too short a displacement) get speed 0 and the heading held through them.
fn estimate_motion(states: &mut [State], dt: f64, filter: &Filter) {
    let n = states.len();
    let h = ((0.5 * filter.window / dt).round() as usize).max(1);
    let mut moving = vec![false; n];
    for k in 0..n {
        let (lo, hi) = (k.saturating_sub(h), (k + h).min(n - 1));
        if hi == lo {
            continue;
        }
        let span = (hi - lo) as f64 * dt;
        let (dx, dy) = (states[hi].x - states[lo].x, states[hi].y - states[lo].y);
        let distance = dx.hypot(dy);
        let speed = distance / span;
        if speed >= filter.still_speed && distance >= filter.still_distance {
            states[k].v = speed;
            states[k].theta = dy.atan2(dx);
            moving[k] = true;
        } else {
            states[k].v = 0.0;
        }
    }
    // Hold headings through standstill: forward from the last moving step, and before the
    // first one, back from it.
    let mut held = None;
    for k in 0..n {
        if moving[k] {
            held = Some(states[k].theta);
        } else if let Some(th) = held {
            states[k].theta = th;
        }
    }
    if let Some(first) = moving.iter().position(|m| *m) {
        let th = states[first].theta;
        for s in &mut states[..first] {
            s.theta = th;
        }
    }
}
