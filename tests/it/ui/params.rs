//! The Parameters view (#30): the parameter plane of a ranged scenario decided cell by cell
//! with the CLI's cells, a click that moves the nominal values as an undoable edit, the
//! explanation where the scenario has no range, the sliders' uncertainty bands, and the
//! frames while the plane is decided on a thread.

use std::sync::Arc;

use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::verify::certify::Verdict;
use contraction_lab::core::verify::sweep::{Sweep, SweepSpec};
use contraction_lab::ui::views::params::NO_RANGES;
use contraction_lab::ui::{Playground, Synchronous, Tab};
use egui_kittest::kittest::Queryable;

use super::harness_of;

/// Linear, μ∞: the rate is min(a − |b|, 2), so the plane (a, b) has certified and refuted
/// cells on either side of |b| = a − 1.
pub const RANGED: &str = r#"
name = "Ranged linear"
states = ["x1", "x2"]
f = ["-a*x1 + b*x2", "-2*x2"]
g = [["0"], ["1"]]
[params]
a = { value = 3.0, range = [0.5, 4.0] }
b = { value = 0.0, range = [-2.0, 2.0] }
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
[[pairs]]
x0 = [0.5, 0.5]
y0 = [-0.5, 0.2]
t_end = 3.0
"#;

fn ranged() -> Playground {
    let mut pg = Playground::with_scenario(&Scenario::from_toml(RANGED).unwrap());
    pg.params.cells = 8;
    pg
}

fn truth(pg: &Playground, key: &str) -> String {
    pg.panel_truth()
        .into_iter()
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
        .unwrap_or_default()
}

#[test]
fn the_parameter_plane_has_the_clis_cells_and_says_so_in_the_panel_truth() {
    let mut pg = ranged();
    for _ in 0..3 {
        pg.poll(&Synchronous);
    }
    let map = pg
        .model
        .sweep
        .as_ref()
        .expect("a plane for a ranged scenario");
    assert!(map.done());
    let sc = Scenario::from_toml(RANGED).unwrap();
    let mut cli = Sweep::new(&sc, SweepSpec::new("a", "b", 8)).unwrap();
    let want = cli.advance(f64::INFINITY);
    for c in &want {
        assert_eq!(
            map.cells[c.j * 8 + c.i].as_ref(),
            Some(c),
            "cell ({}, {})",
            c.i,
            c.j
        );
    }
    let count = |v| want.iter().filter(|c| c.verdict == v).count();
    assert!(count(Verdict::Certified) > 0 && count(Verdict::Counterexample) > 0);
    assert_eq!(truth(&pg, "params-axes"), "a × b");
    assert_eq!(truth(&pg, "params-cells"), "8");
    assert_eq!(truth(&pg, "params-decided"), "64");
    assert_eq!(
        truth(&pg, "params-certified"),
        count(Verdict::Certified).to_string()
    );
    assert_eq!(
        truth(&pg, "params-refuted"),
        count(Verdict::Counterexample).to_string()
    );
    assert_eq!(truth(&pg, "params-done"), "true");
    // Another cell count is another plane.
    pg.params.cells = 4;
    pg.poll(&Synchronous);
    assert_eq!(truth(&pg, "params-decided"), "16");
}

#[test]
fn one_ranged_parameter_is_mapped_against_c_bar() {
    let text = RANGED.replace("b = { value = 0.0, range = [-2.0, 2.0] }", "b = 0.0");
    let mut pg = Playground::with_scenario(&Scenario::from_toml(&text).unwrap());
    pg.params.cells = 4;
    pg.poll(&Synchronous);
    assert_eq!(truth(&pg, "params-axes"), "a × c_bar");
    assert_eq!(truth(&pg, "params-done"), "true");
}

#[test]
fn a_click_on_the_map_moves_the_nominal_values_as_an_undoable_edit() {
    let mut pg = ranged();
    pg.tab = Tab::Params;
    let mut h = harness_of(pg);
    h.run_steps(2);
    let before = Arc::clone(h.state().model.system.as_ref().unwrap());
    // A click at the map's centre (a ≈ 2.25, b ≈ 0: away from the nominal a = 3).
    h.get_by_label("parameter map").click();
    h.run_steps(3);
    let pg = h.state();
    let sys = pg.model.system.as_ref().unwrap();
    assert!(
        !Arc::ptr_eq(sys, &before),
        "the click is adopted as an edit"
    );
    let (a, b) = (sys.scenario.params["a"], sys.scenario.params["b"]);
    assert_ne!((a.value, b.value), (3.0, 0.0), "the nominal values moved");
    assert_eq!(a.range, Some([0.5, 4.0]), "the edit keeps the range");
    assert!((0.5..=4.0).contains(&a.value) && (-2.0..=2.0).contains(&b.value));
    // The map follows the new system.
    let map = pg.model.sweep.as_ref().unwrap();
    assert!(Arc::ptr_eq(&map.system, sys));
    h.state_mut().undo();
    h.run_steps(2);
    let sys = h.state().model.system.clone().unwrap();
    assert_eq!(sys.scenario.params["a"].value, 3.0);
    assert_eq!(sys.scenario.params["b"].value, 0.0);
}

#[test]
fn a_scenario_without_ranges_explains_how_to_add_one() {
    let h = harness_of(Playground {
        tab: Tab::Params,
        ..Playground::default()
    });
    h.get_by_label_contains("has no uncertain parameter");
    assert!(NO_RANGES.contains("range = [4.5, 6.0]"));
    assert_eq!(truth(h.state(), "params-done"), "none");
}

#[test]
fn sliders_show_the_uncertainty_range_and_an_edit_keeps_it() {
    let mut h = harness_of(ranged());
    h.get_by_label_contains("a ∈ [0.5, 4]");
    h.get_by_label_contains("b ∈ [");
    // A slider edit moves the nominal value and keeps the range.
    h.state_mut().editor.params[0].value = 2.5;
    h.state_mut().rebuild();
    h.run_steps(2);
    let sys = h.state().model.system.clone().unwrap();
    assert_eq!(sys.scenario.params["a"].value, 2.5);
    assert_eq!(sys.scenario.params["a"].range, Some([0.5, 4.0]));
}

/// A platform with threads (the desktop's shape).
struct Threads;

impl contraction_lab::ui::Platform for Threads {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        std::thread::spawn(job);
        true
    }
}

#[test]
fn no_poll_takes_50_ms_while_the_plane_is_decided_on_a_thread() {
    let mut pg = ranged();
    pg.params.cells = 24;
    let deadline = web_time::Instant::now() + std::time::Duration::from_secs(120);
    let mut worst = 0.0_f64;
    let mut saw_partial = false;
    loop {
        let t = web_time::Instant::now();
        pg.poll(&Threads);
        worst = worst.max(t.elapsed().as_secs_f64());
        if let Some(map) = &pg.model.sweep {
            saw_partial |= map.decided() > 0 && !map.done();
            if map.done() && !pg.busy() {
                break;
            }
        }
        assert!(
            web_time::Instant::now() < deadline,
            "the plane never finished"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(worst < 0.050, "a poll took {:.0} ms", worst * 1e3);
    assert!(saw_partial, "the map is drawn as its cells are decided");
}
