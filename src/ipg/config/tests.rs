//! Tests of the `ipg` configuration: the `Default` impls are what serde fills in.

use super::*;

/// `T::default()` and `T` deserialized from an empty map are the same configuration.
fn default_is_empty_map<T>()
where
    T: Default + PartialEq + std::fmt::Debug + Serialize + serde::de::DeserializeOwned,
{
    let from_empty: T = serde_json::from_value(serde_json::json!({})).expect("{} deserializes");
    let default = T::default();
    assert_eq!(
        serde_json::to_value(&from_empty).unwrap(),
        serde_json::to_value(&default).unwrap()
    );
    assert_eq!(from_empty, default);
}

#[test]
fn ipg_config_default_is_the_empty_map() {
    default_is_empty_map::<IpgConfig>();
}

#[test]
fn sub_config_defaults_are_the_empty_map() {
    default_is_empty_map::<MultipleSolutions>();
    default_is_empty_map::<AdaptiveSafety>();
    default_is_empty_map::<Conservative>();
    default_is_empty_map::<HardConstraints>();
    default_is_empty_map::<DeadlockConfig>();
    default_is_empty_map::<Randomize>();
}

#[test]
fn sub_configs_of_the_empty_map_are_their_defaults() {
    let c: IpgConfig = serde_json::from_value(serde_json::json!({})).unwrap();
    assert_eq!(c.multiple_solutions, MultipleSolutions::default());
    assert_eq!(c.adaptive_safety, AdaptiveSafety::default());
    assert_eq!(c.conservative, Conservative::default());
    assert_eq!(c.hard_constraints, HardConstraints::default());
    assert_eq!(c.deadlock, DeadlockConfig::default());
    assert_eq!(c.randomize, Randomize::default());
}

#[test]
fn defaults_are_the_paper_table() {
    let c = IpgConfig::default();
    assert_eq!(c.horizon, 20);
    assert_eq!(c.neighbours, 3);
    assert_eq!(c.goal_weights, [0.01, 0.01, 0.0, 0.0]);
    assert_eq!(c.input_weights, [1.0, 1.0]);
    assert_eq!(c.safety_weight, 40.0);
    assert_eq!(c.reverse_weight, 10.0);
    assert_eq!(c.safety_distance, 1.5);
    assert_eq!(c.solver.max_iterations, 30);
    assert_eq!(c.solver.gradient_tolerance, 1e-3);
    assert!(c.validate().is_ok());
}

#[test]
fn unknown_fields_are_rejected_at_every_level() {
    for bad in [
        serde_json::json!({"horizn": 3}),
        serde_json::json!({"deadlock": {"windw": 3}}),
        serde_json::json!({"randomize": {"safety": [0.0, 1.0]}}),
    ] {
        let e = serde_json::from_value::<IpgConfig>(bad).unwrap_err();
        assert!(e.to_string().contains("unknown field"), "{e}");
    }
}

#[test]
fn aliases_still_name_the_weights() {
    let c: IpgConfig =
        serde_json::from_value(serde_json::json!({"Q": [1.0, 2.0, 0.0, 0.0], "D": 7.0})).unwrap();
    assert_eq!(c.goal_weights, [1.0, 2.0, 0.0, 0.0]);
    assert_eq!(c.safety_weight, 7.0);
}

#[test]
fn validate_names_the_bad_field() {
    let mut c = IpgConfig::default();
    c.deadlock.window = 0;
    assert_eq!(c.validate().unwrap_err().field, "deadlock.window");
    let mut c = IpgConfig::default();
    c.conservative.factor = 1.5;
    assert_eq!(c.validate().unwrap_err().field, "conservative.factor");
}
