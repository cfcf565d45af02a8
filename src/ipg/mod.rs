//! Imagined potential games (paper, Section III and Appendices A-B).
//!
//! [`game`] is one ego agent's imagined game as an optimal-control problem;
//! [`mod@reference`] reads games in the reference JSON format; [`planner`] is the
//! closed-loop `ipg` planner built on them and [`crate::ilqr`], with its parameters in
//! [`config`].
//!
//! The planner's parts, by responsibility: `memory` (others remembered out of sight),
//! `deadlock` (detection and resolution), `give_way` (who makes way on a deadlock, and
//! where), `imagine` (the game of one step), `init` (the
//! initialisations), `solve` (all of them solved, the best picked), `safety_filter`
//! (the braking check on the first control).

pub mod config;
mod deadlock;
pub mod game;
mod give_way;
mod imagine;
mod init;
mod memory;
pub mod planner;
pub mod reference;
mod safety_filter;
mod solve;

pub use config::{
    AdaptiveSafety, Conservative, DeadlockConfig, DeadlockStrategy, GiveWayConfig, HardConstraints,
    IpgConfig, MultipleSolutions, Randomize,
};
pub use game::{
    CostTerms, Game, GameAgent, GameConstraints, InputBounds, ObstacleShape, ObstacleTerm, Walls,
};
pub use planner::{IpgPlanner, STRATEGIES};
