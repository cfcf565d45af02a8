//! The initialisations the `ipg` planner solves its game from: the warm start (the
//! previous plan shifted by one step) or zeros, and with multiple solutions also zeros,
//! biased Gaussian noise, the single-agent solutions and the goal-directed roll-out.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use rand_distr::{Distribution, Normal};

use super::game::Game;
use super::planner::IpgPlanner;
use crate::agent::AgentId;
use crate::dynamics::{Control, Dynamics as Model, Limits, State};
use crate::geometry::Vec2;
use crate::ilqr::{self, Workspace};

impl IpgPlanner {
    /// Initial control sequences (flattened, `T x 2N`) to solve from: the warm start
    /// alone unless `explore`.
    pub(super) fn initialisations(
        &mut self,
        game: &Game,
        ids: &[AgentId],
        limits: &Limits,
        quiet_gap: f64,
        explore: bool,
    ) -> Vec<(&'static str, Vec<f64>)> {
        let n = game.n();
        let t_len = self.cfg.horizon;
        let nu = 2 * n;
        // The previous plan shifted by one step, per agent (zeros for newcomers).
        let mut warm = vec![0.0; t_len * nu];
        let mut have_warm = false;
        for (i, id) in ids.iter().enumerate() {
            if let Some(prev) = self.previous.get(id) {
                have_warm = true;
                for t in 0..t_len {
                    let src = prev.get(t + 1).or(prev.last()).copied().unwrap_or([0.0; 2]);
                    warm[t * nu + 2 * i] = src[0];
                    warm[t * nu + 2 * i + 1] = src[1];
                }
            }
        }
        // Agents known not to react drive as predicted in every initialisation; the warm
        // start gets it first, as `quiet` below judges it.
        predicted(game, &mut warm);
        let mut inits = vec![(if have_warm { "warm" } else { "zero" }, warm)];
        let m = self.cfg.multiple_solutions;
        // Far from everyone along the warm-started plan, the game is not yet an
        // interaction: one solve from the previous plan is as good as many.
        if !m.enabled || (have_warm && (!explore || quiet(game, &inits[0].1, quiet_gap))) {
            return inits;
        }
        self.explorations(game, limits, t_len, have_warm, &mut inits);
        for (_, u) in &mut inits[1..] {
            predicted(game, u);
        }
        inits
    }

    /// The initialisations beyond the warm start, appended to `inits`.
    fn explorations(
        &mut self,
        game: &Game,
        limits: &Limits,
        t_len: usize,
        have_warm: bool,
        inits: &mut Vec<(&'static str, Vec<f64>)>,
    ) {
        let n = game.n();
        let nu = 2 * n;
        let m = self.cfg.multiple_solutions;
        if have_warm {
            inits.push(("zero", vec![0.0; t_len * nu]));
        }
        let biases = [
            ("accelerate", [m.bias[0], 0.0]),
            ("decelerate", [-m.bias[0], 0.0]),
            ("left", [0.0, m.bias[1]]),
            ("right", [0.0, -m.bias[1]]),
        ];
        let na = Normal::new(0.0, m.std[0].max(1e-12)).expect("finite std");
        let nw = Normal::new(0.0, m.std[1].max(1e-12)).expect("finite std");
        for s in 0..m.noise_samples {
            let (name, bias) = biases[s % biases.len()];
            let mut u = vec![0.0; t_len * nu];
            for t in 0..t_len {
                for i in 0..n {
                    // Everyone gets the same bias (in a head-on meeting "all turn left"
                    // is the passing manoeuvre), plus independent noise.
                    u[t * nu + 2 * i] = bias[0] + na.sample(&mut self.rng);
                    u[t * nu + 2 * i + 1] = bias[1] + nw.sample(&mut self.rng);
                }
            }
            inits.push((name, u));
        }
        if m.single_agent {
            inits.push(("single_agent", self.single_agent_solutions(game)));
        }
        // Only from (near) standstill, where iLQR cannot find a turn by itself; in motion
        // it would mostly add plans that count on others to clear the way.
        if m.goal_directed && game.agents[0].x0[3].abs() < 0.1 {
            inits.push(("goal_directed", goal_directed(game, limits, t_len)));
        }
    }

    /// Each agent's plan alone (goal, input, obstacles; nobody else), stacked.
    fn single_agent_solutions(&mut self, game: &Game) -> Vec<f64> {
        let t_len = self.cfg.horizon;
        let n = game.n();
        let ws = self
            .single
            .get_or_insert_with(|| Workspace::new(4, 2, t_len));
        let mut out = vec![0.0; t_len * 2 * n];
        for i in 0..n {
            if !game.agents[i].u_ref.is_empty() {
                continue; // driven as predicted (see `predicted`)
            }
            let solo = Game {
                agents: vec![game.agents[i].clone()],
                ..game.clone()
            };
            ws.us.fill(0.0);
            let x0 = solo.x0();
            let _ = ilqr::solve(&solo, &solo, &x0, &self.cfg.solver, ws);
            for t in 0..t_len {
                out[t * 2 * n + 2 * i] = ws.us[2 * t];
                out[t * 2 * n + 2 * i + 1] = ws.us[2 * t + 1];
            }
        }
        out
    }
}

/// Writes each predicted agent's reference inputs (`GameAgent::u_ref`) into its columns
/// of `u` (flattened, `T x 2N`): it is imagined driving as predicted from the start.
fn predicted(game: &Game, u: &mut [f64]) {
    let nu = 2 * game.n();
    for (i, a) in game.agents.iter().enumerate() {
        for (t, r) in a.u_ref.iter().enumerate().take(u.len() / nu) {
            u[t * nu + 2 * i] = r[0];
            u[t * nu + 2 * i + 1] = r[1];
        }
    }
}

/// Controls that turn the ego (agent 0) toward its goal and drive there, others idle.
fn goal_directed(game: &Game, limits: &Limits, t_len: usize) -> Vec<f64> {
    let n = game.n();
    let a0 = &game.agents[0];
    let mut s = State::new(a0.x0[0], a0.x0[1], a0.x0[2], a0.x0[3]);
    let goal = Vec2::new(a0.goal[0], a0.goal[1]);
    let mut u = vec![0.0; t_len * 2 * n];
    for t in 0..t_len {
        let d = goal - s.position();
        let heading = d.y.atan2(d.x);
        let err = crate::geometry::wrap_angle(heading - s.theta);
        let v = crate::steering::approach_speed(limits.v_max, d.norm(), err, limits.a_max);
        let (a, w) = crate::steering::track(&s, heading, v, 3.0, limits, game.dt);
        u[t * 2 * n] = a;
        u[t * 2 * n + 1] = w;
        s = Model::Unicycle
            .step(&s, &Control::Unicycle { a, w }, limits, game.dt)
            .unwrap_or(s);
    }
    u
}

/// True when rolling out controls `u` keeps every pair of players at least `gap` apart.
fn quiet(game: &Game, u: &[f64], gap: f64) -> bool {
    let n = game.n();
    let horizon = u.len() / (2 * n);
    let mut x = game.x0();
    let mut next = x.clone();
    for t in 0..=horizon {
        for i in 0..n {
            for j in i + 1..n {
                let d = (x[4 * i] - x[4 * j]).hypot(x[4 * i + 1] - x[4 * j + 1]);
                if d < gap {
                    return false;
                }
            }
        }
        if t < horizon {
            ilqr::Dynamics::step(game, &x, &u[t * 2 * n..(t + 1) * 2 * n], &mut next);
            std::mem::swap(&mut x, &mut next);
        }
    }
    true
}
