//! A scene's agents set going as a recording starts them, and scored against it: the
//! scene of a recorded interaction ([`recorded_scene`]: recorded first states, goals at
//! the recorded last positions, the recording's length) and the displacement errors of
//! its simulation ([`score`]), for any planner the scene's agents use.

use super::Track;
use crate::recording::compare::{DisplacementErrors, displacement_errors};
use crate::recording::{Resampled, ResampledTrack};
use crate::scene::{Scene, SceneError};

/// Which scene agent each track of `rec` is: the agent of that name, else the agent of
/// that index; every agent is matched exactly once.
fn match_agents(scene: &Scene, rec: &Resampled, source: &str) -> Result<Vec<usize>, SceneError> {
    let names: Vec<&str> = scene.agents.iter().map(|a| a.spec.name.as_str()).collect();
    let refuse = |message: String| SceneError::unlocated(source, "agents", message);
    if rec.tracks.len() != names.len() {
        return Err(refuse(format!(
            "the recording has {} agents ({}), the scene {} ({})",
            rec.tracks.len(),
            labels(&rec.tracks),
            names.len(),
            names.join(", ")
        )));
    }
    let mut taken = vec![false; names.len()];
    let mut out = Vec::with_capacity(names.len());
    for track in &rec.tracks {
        let k = names.iter().position(|n| *n == track.agent).or_else(|| {
            track
                .agent
                .parse::<usize>()
                .ok()
                .filter(|&k| k < names.len())
        });
        let Some(k) = k else {
            return Err(refuse(format!(
                "recorded agent `{}` is no agent of the scene (by name or index): its agents are {}",
                track.agent,
                names.join(", ")
            )));
        };
        if std::mem::replace(&mut taken[k], true) {
            return Err(refuse(format!(
                "recorded agent `{}` names scene agent `{}`, which another track already is",
                track.agent, names[k]
            )));
        }
        out.push(k);
    }
    Ok(out)
}

fn labels(tracks: &[ResampledTrack]) -> String {
    let all: Vec<&str> = tracks.iter().map(|t| t.agent.as_str()).collect();
    all.join(", ")
}

/// `scene` with its agents starting where, heading where and as fast as `rec` starts
/// them, bound for their recorded last positions, running for the recording's steps (on
/// `rec`'s grid, which must be the scene's `dt`). Every agent must be recorded from the
/// first step. The result's agents are in the scene's order.
pub fn recorded_scene(scene: &Scene, rec: &Resampled, source: &str) -> Result<Scene, SceneError> {
    Ok(set_going(scene, rec, source)?.0)
}

/// [`recorded_scene`], and the scene agent of each track.
fn set_going(
    scene: &Scene,
    rec: &Resampled,
    source: &str,
) -> Result<(Scene, Vec<usize>), SceneError> {
    if (rec.dt - scene.settings.dt).abs() > 1e-12 * scene.settings.dt {
        return Err(SceneError::unlocated(
            source,
            "dt",
            format!(
                "the recording is on a grid of {} s, the scene steps {} s: resample it to the scene's dt",
                rec.dt, scene.settings.dt
            ),
        ));
    }
    if let Some(late) = rec.tracks.iter().find(|t| t.first_step > 0) {
        return Err(SceneError::unlocated(
            source,
            "agents",
            format!(
                "recorded agent `{}` enters {:.2} s after the recording starts; agents that enter later are not supported yet (cut the recording to a time all are present)",
                late.agent,
                late.first_step as f64 * rec.dt
            ),
        ));
    }
    let matched = match_agents(scene, rec, source)?;
    let mut file = scene.file.clone();
    for (track, &k) in rec.tracks.iter().zip(&matched) {
        let (first, last) = (track.states[0], track.states[track.states.len() - 1]);
        let entry = &mut file.agents[k];
        entry.start.position = [first.x, first.y];
        entry.start.heading = Some(first.theta);
        entry.start.speed = Some(first.v);
        entry.start.velocity = None;
        entry.goal.position = [last.x, last.y];
    }
    file.max_steps = (rec.steps().saturating_sub(1)) as u64;
    let concrete = scene.variant(&file, &format!("{}#recording", scene.source))?;
    Ok((concrete, matched))
}

/// The displacement errors of `scene`'s agents set going as `rec` starts them (see
/// [`recorded_scene`]), in the recording's agent order.
pub fn score(
    scene: &Scene,
    rec: &Resampled,
    source: &str,
) -> Result<DisplacementErrors, SceneError> {
    let (concrete, matched) = set_going(scene, rec, source)?;
    let mut sim = concrete.simulation()?;
    let mut track = Track::default();
    track.record(&sim);
    sim.run(|s| track.record(s));
    let paths: Vec<Vec<[f64; 2]>> = matched.iter().map(|&k| track.positions(k)).collect();
    Ok(displacement_errors(rec, &paths))
}
