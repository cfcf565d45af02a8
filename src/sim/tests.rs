//! Unit tests of the `sim` module.

use serde::Serialize;

use super::*;

fn serialised<T: Serialize>(v: T) -> String {
    serde_json::to_value(v)
        .unwrap()
        .as_str()
        .unwrap()
        .to_string()
}

#[test]
fn names_match_the_serialised_names() {
    for s in [
        AgentStatus::Active,
        AgentStatus::Reached,
        AgentStatus::Frozen,
        AgentStatus::Removed,
    ] {
        assert_eq!(s.name(), serialised(s));
    }
    for e in [
        EndReason::AllDone,
        EndReason::Collision,
        EndReason::PlannerError,
        EndReason::MaxSteps,
    ] {
        assert_eq!(e.name(), serialised(e));
    }
    for o in [Outcome::Reached, Outcome::Collided, Outcome::Timeout] {
        assert_eq!(o.name(), serialised(o));
    }
}
