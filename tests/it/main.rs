//! The integration tests, one binary: each module checks one behaviour of ipgsim as a
//! user meets it (through the library, the `ipgsim` binary or a plugin).

mod common;

mod agents_entering_later;
mod cli;
mod determinism;
mod documentation;
mod evaluation;
mod fitting;
mod giving_way;
mod hard_constraints;
mod hostile_input;
mod ipg_behaviour;
mod ipg_parameters;
mod layers;
mod non_reactive_agents;
mod orca;
mod orca_nonholonomic;
mod outputs;
mod paper_tables;
mod perception;
mod plugins;
mod recordings;
mod reference_game;
mod replay_export;
mod replay_outputs;
mod replay_render;
mod routes;
mod rvo2_replay;
mod sampled_goals_leave_a_way;
mod scene_round_trip;
mod scenes;
mod shipped_evaluations;
mod stepping;
mod streamed_outputs;
mod validation;
