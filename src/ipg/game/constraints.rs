//! Hard versions of the game's safety terms ([`GameConstraints`]) for the
//! augmented-Lagrangian solver.

use nalgebra::DMatrix;

use super::Game;
use crate::geometry::Vec2;

/// Hard versions of the game's safety terms, for the augmented-Lagrangian solver:
/// every pair at least `pair_distance` apart, every agent at least `obstacle_distance`
/// from every obstacle (centre to surface).
#[derive(Debug, Clone, Copy)]
pub struct GameConstraints<'a> {
    /// The game whose players are constrained.
    pub game: &'a Game,
    /// Smallest centre distance of every pair (m).
    pub pair_distance: f64,
    /// Smallest distance of every agent's centre from every obstacle's surface (m).
    pub obstacle_distance: f64,
}

impl GameConstraints<'_> {
    fn pairs(&self) -> usize {
        let n = self.game.n();
        n * (n - 1) / 2
    }
}

impl crate::ilqr::Constraints for GameConstraints<'_> {
    fn count(&self) -> usize {
        self.pairs() + self.game.n() * self.game.obstacles.len()
    }
    fn values(&self, _t: usize, x: &[f64], _u: &[f64], c: &mut [f64]) {
        let n = self.game.n();
        let mut k = 0;
        for i in 0..n {
            for j in i + 1..n {
                c[k] =
                    self.pair_distance - (x[4 * i] - x[4 * j]).hypot(x[4 * i + 1] - x[4 * j + 1]);
                k += 1;
            }
        }
        for i in 0..n {
            let p = Vec2::new(x[4 * i], x[4 * i + 1]);
            for o in &self.game.obstacles {
                c[k] = self.obstacle_distance - o.shape.signed_distance(p).0;
                k += 1;
            }
        }
    }
    fn jacobians(
        &self,
        _t: usize,
        x: &[f64],
        _u: &[f64],
        cx: &mut DMatrix<f64>,
        _cu: &mut DMatrix<f64>,
    ) {
        let n = self.game.n();
        let mut k = 0;
        for i in 0..n {
            for j in i + 1..n {
                let (dx, dy) = (x[4 * i] - x[4 * j], x[4 * i + 1] - x[4 * j + 1]);
                let d = dx.hypot(dy).max(1e-9);
                cx[(k, 4 * i)] = -dx / d;
                cx[(k, 4 * i + 1)] = -dy / d;
                cx[(k, 4 * j)] = dx / d;
                cx[(k, 4 * j + 1)] = dy / d;
                k += 1;
            }
        }
        for i in 0..n {
            let p = Vec2::new(x[4 * i], x[4 * i + 1]);
            for o in &self.game.obstacles {
                let (_, g) = o.shape.signed_distance(p);
                cx[(k, 4 * i)] = -g.x;
                cx[(k, 4 * i + 1)] = -g.y;
                k += 1;
            }
        }
    }
}
