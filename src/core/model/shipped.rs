//! The scenarios shipped in `assets/scenarios/` (compiled in): the playground's presets, the
//! web build's links and the tests' and benchmarks' scenarios.

use crate::core::model::scenario::Scenario;

/// The scenario files shipped in `assets/scenarios/`, by file stem.
pub const SHIPPED: &[(&str, &str)] = &[
    (
        "example1",
        include_str!("../../../assets/scenarios/example1.toml"),
    ),
    (
        "example1_disturbed",
        include_str!("../../../assets/scenarios/example1_disturbed.toml"),
    ),
    (
        "example2",
        include_str!("../../../assets/scenarios/example2.toml"),
    ),
    (
        "damped_pendulum",
        include_str!("../../../assets/scenarios/damped_pendulum.toml"),
    ),
    (
        "van_der_pol",
        include_str!("../../../assets/scenarios/van_der_pol.toml"),
    ),
    (
        "sliding_mode",
        include_str!("../../../assets/scenarios/sliding_mode.toml"),
    ),
    (
        "three_state",
        include_str!("../../../assets/scenarios/three_state.toml"),
    ),
    (
        "three_state_two_norm",
        include_str!("../../../assets/scenarios/three_state_two_norm.toml"),
    ),
    (
        "cstr_consecutive",
        include_str!("../../../assets/scenarios/cstr_consecutive.toml"),
    ),
    (
        "cstr_jacketed",
        include_str!("../../../assets/scenarios/cstr_jacketed.toml"),
    ),
    (
        "weighted_norm",
        include_str!("../../../assets/scenarios/weighted_norm.toml"),
    ),
    (
        "cstr_uncertain",
        include_str!("../../../assets/scenarios/cstr_uncertain.toml"),
    ),
];

/// A shipped scenario by stem (panics only on a typo in this crate's own table).
pub fn shipped(stem: &str) -> Scenario {
    let text = SHIPPED
        .iter()
        .find(|(s, _)| *s == stem)
        .map(|(_, t)| *t)
        .unwrap_or_else(|| panic!("no shipped scenario `{stem}`"));
    Scenario::from_toml(text)
        .unwrap_or_else(|e| panic!("shipped scenario `{stem}` is invalid: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_scenario_loads() {
        for (stem, _) in SHIPPED {
            let _ = shipped(stem);
        }
    }
}
