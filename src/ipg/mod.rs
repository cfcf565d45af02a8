//! Imagined potential games (paper, Section III and Appendices A-B).
//!
//! [`game`] is one ego agent's imagined game as an optimal-control problem;
//! [`reference`] reads games in the reference JSON format; [`planner`] is the
//! closed-loop `ipg` planner built on them and [`crate::ilqr`].

pub mod game;
pub mod planner;
pub mod reference;

pub use game::{
    CostTerms, Game, GameAgent, GameConstraints, InputBounds, ObstacleShape, ObstacleTerm, Walls,
};
pub use planner::{IpgConfig, IpgPlanner, STRATEGIES};
