//! UI tests through egui_kittest: the conditions panel, the norm switch, an inline parse
//! error that leaves the views alone, a click that launches a pair, and snapshots of each view
//! rendered by egui-wgpu (lavapipe in CI).

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};

use contraction_lab::ui::{Playground, Synchronous, Tab};

fn harness() -> Harness<'static, Playground> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(
            |ui, pg: &mut Playground| pg.ui(ui, &Synchronous),
            Playground::default(),
        );
    h.run_steps(4);
    h
}

#[test]
fn example1_conditions_panel_says_all_hold_with_mu1() {
    let h = harness();
    h.get_by_label("all three conditions hold");
    h.get_by_label_contains("rate c = min");
}

#[test]
fn switching_the_norm_to_infinity_breaks_condition_3() {
    let mut h = harness();
    h.get_by_label("norm").click();
    h.run_steps(2);
    h.get_by_label("μ∞").click();
    h.run_steps(4);
    assert_eq!(
        h.state().editor.norm,
        contraction_lab::core::measure::NormKind::Inf
    );
    h.get_by_label("a condition fails");
    let report = &h.state().model.analysis.as_ref().unwrap().conditions;
    assert!(!report.conditions[2].holds);
}

#[test]
fn a_broken_expression_shows_inline_and_keeps_the_heatmap() {
    let mut h = harness();
    let before = h.state().model.analysis.clone().unwrap();
    let field = h.get_by_label("f[x2]");
    field.focus();
    field.type_text(" + x3");
    // The edit is adopted after a pause in typing (EDIT_PAUSE_SECS; a kittest step is 0.25 s).
    h.run_steps(5);
    h.get_by_label_contains("unknown name `x3`");
    let pg = h.state();
    assert!(pg.editor.error.is_some());
    // The previous good system and its map stay on screen.
    assert_eq!(
        pg.model.system.as_ref().unwrap().scenario.f[1],
        "x2^2 - 6*x2"
    );
    assert_eq!(
        pg.model.analysis.as_ref().unwrap().mu_open.values,
        before.mu_open.values
    );
}

#[test]
fn clicking_the_phase_portrait_launches_a_pair() {
    let mut h = harness();
    h.get_by_label("Phase portrait").click();
    h.run_steps(3);
    let before = h.state().model.pair.as_ref().map(|p| p.x.initial.clone());
    let pos = egui::pos2(620.0, 520.0);
    h.hover_at(pos);
    h.run_steps(1);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.run_steps(1);
    }
    h.run_steps(2);
    let after = h.state().model.pair.as_ref().map(|p| p.x.initial.clone());
    assert!(after.is_some());
    assert_ne!(
        before, after,
        "a click launches a new pair from the clicked point"
    );
}

#[test]
fn half_typed_input_never_becomes_the_system_and_errors_leave_with_their_cause() {
    let mut h = harness();
    let field = h.get_by_label("f[x2]");
    field.focus();
    // Typing at 0.25 s per key: no pause, so nothing is adopted, not even "x2^2 - 6*x2 + ".
    for c in " + 0.5*x1".chars() {
        h.get_by_label("f[x2]").type_text(&c.to_string());
        h.run_steps(1);
        assert_eq!(
            h.state().model.system.as_ref().unwrap().scenario.f[1],
            "x2^2 - 6*x2"
        );
    }
    h.run_steps(4);
    let pg = h.state();
    assert_eq!(
        pg.model.system.as_ref().unwrap().scenario.f[1],
        "x2^2 - 6*x2 + 0.5*x1"
    );
    // The pair was re-run for the edited system.
    assert!(std::sync::Arc::ptr_eq(
        &pg.model.pair.as_ref().unwrap().system,
        pg.model.system.as_ref().unwrap()
    ));
    // An error, then its fix: the message goes with its cause.
    h.get_by_label("f[x2]").type_text(" + x9");
    h.run_steps(5);
    assert!(h.state().editor.error.is_some());
    assert!(h.state().model.status.contains("error"));
    for _ in 0..5 {
        h.key_press(egui::Key::Backspace);
        h.run_steps(1);
    }
    h.run_steps(5);
    let pg = h.state();
    assert!(pg.editor.error.is_none(), "{:?}", pg.editor.error);
    assert!(!pg.model.status.contains("error"), "{}", pg.model.status);
}

#[test]
fn a_restored_session_is_recomputed_for_its_own_system() {
    // Save a session whose u⁺ differs from Example 1's, restore it: every panel is the
    // restored system's, not Example 1's.
    let mut pg = Playground::default();
    pg.editor.u_plus = vec!["-5*x2".into()];
    let saved = serde_json::to_string(&pg).unwrap();
    let back: Playground = serde_json::from_str(&saved).unwrap();
    let pg = back.restored();
    let sys = pg.model.system.as_ref().unwrap();
    assert_eq!(sys.scenario.u_plus.as_ref().unwrap()[0], "-5*x2");
    assert!(
        pg.model
            .pair
            .as_ref()
            .is_some_and(|p| std::sync::Arc::ptr_eq(&p.system, sys))
    );
    let truth: std::collections::BTreeMap<_, _> = pg.panel_truth().into_iter().collect();
    assert_eq!(truth["scenario"], sys.scenario.name);
}

#[test]
fn switching_presets_between_two_and_three_states_never_mixes_systems() {
    // The browser's path: no threads, the analysis advances a few rows per frame, so for
    // several frames the new system is on screen while its analysis is still running. The
    // pointer rests on the heatmap all along (its hover readout evaluates the system).
    use contraction_lab::core::reference::shipped;
    use contraction_lab::ui::NoPlatform;
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(
            |ui, pg: &mut Playground| pg.ui(ui, &NoPlatform),
            Playground::default(),
        );
    h.run_steps(40);
    let centre = egui::pos2(600.0, 450.0);
    for stem in ["three_state", "example1", "three_state", "damped_pendulum"] {
        let sc = shipped(stem);
        h.state_mut().load(&sc);
        for _ in 0..60 {
            h.hover_at(centre);
            h.run_steps(1);
            let pg = h.state();
            if let Some(a) = &pg.model.analysis {
                assert_eq!(a.slice.base.len(), a.system.n, "{stem}");
            }
            if let Some(p) = &pg.model.pair {
                assert_eq!(p.system.n, p.starts[0].len());
                assert!(std::sync::Arc::ptr_eq(
                    &p.system,
                    pg.model.system.as_ref().unwrap()
                ));
            }
        }
        let pg = h.state();
        let a = pg
            .model
            .analysis
            .as_ref()
            .expect("the new analysis arrived");
        assert!(
            std::sync::Arc::ptr_eq(&a.system, pg.model.system.as_ref().unwrap()),
            "{stem}: after the job finished, the analysis is the system's"
        );
        assert_eq!(a.system.scenario.name, sc.name);
    }
}

fn view_snapshot(tab: Tab, name: &str) {
    let mut h = Harness::builder()
        .with_size(egui::vec2(820.0, 560.0))
        .wgpu()
        .build_ui_state(
            move |ui, pg: &mut Playground| {
                pg.poll(&Synchronous);
                egui::CentralPanel::default().show(ui, |ui| pg.view_ui(ui, tab));
            },
            Playground::default(),
        );
    h.run_steps(5);
    // lavapipe and GPUs differ slightly in rasterisation; allow a small tolerance.
    h.snapshot_options(
        name,
        &SnapshotOptions::new()
            .threshold(2.0)
            .max_failed_pixels(4000),
    );
}

#[test]
fn snapshot_heatmap() {
    view_snapshot(Tab::Heatmap, "heatmap");
}

#[test]
fn snapshot_phase() {
    view_snapshot(Tab::Phase, "phase");
}

#[test]
fn snapshot_decay() {
    view_snapshot(Tab::Decay, "decay");
}

#[test]
fn snapshot_conditions() {
    view_snapshot(Tab::Conditions, "conditions");
}

#[test]
fn opening_a_scenario_replaces_the_views_and_a_bad_file_keeps_them() {
    let mut h = harness();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenarios/van_der_pol.toml"
    ))
    .unwrap();
    h.state_mut().open_text("van_der_pol.toml", &text);
    h.run_steps(4);
    assert_eq!(
        h.state().model.system.as_ref().unwrap().scenario.name,
        "Van der Pol oscillator"
    );
    h.get_by_label_contains("opened van_der_pol.toml");
    h.state_mut()
        .open_text("broken.toml", "states = [\"x\"]\nf = [\"x +\"]\n");
    h.run_steps(2);
    assert_eq!(
        h.state().model.system.as_ref().unwrap().scenario.name,
        "Van der Pol oscillator"
    );
    h.get_by_label_contains("could not open broken.toml");
}

#[test]
fn synthesize_button_fills_u_plus_and_certifies_it() {
    let mut h = harness();
    h.state_mut().editor.u_plus = vec!["0".into()];
    h.state_mut().rebuild();
    h.run_steps(4);
    h.get_by_label("a condition fails");
    h.state_mut().design.basis = "x2".into();
    h.get_by_label("Synthesize").click();
    let mut steps = 0;
    while steps < 200 && (h.state().model.design.certificate.is_none() || h.state().busy()) {
        h.run_steps(1);
        steps += 1;
    }
    let pg = h.state();
    assert_eq!(pg.editor.u_plus, vec!["-10*x2".to_string()]);
    let cert = pg
        .model
        .design
        .certificate
        .as_ref()
        .expect("certified after synthesis");
    assert_eq!(
        cert.verdict,
        contraction_lab::core::certify::Verdict::Certified
    );
    h.get_by_label_contains("CERTIFIED at rate");
    h.get_by_label("all three conditions hold");
    h.get_by_label("certificate");
}

#[test]
fn certify_button_draws_a_counterexample_for_a_weak_gain() {
    let mut h = harness();
    h.state_mut().editor.u_plus = vec!["-5*x2".into()];
    h.state_mut().rebuild();
    h.run_steps(3);
    h.get_by_label("Certify").click();
    let mut steps = 0;
    while steps < 400 && h.state().model.design.certificate.is_none() {
        h.run_steps(1);
        steps += 1;
    }
    let cert = h.state().model.design.certificate.clone().unwrap();
    assert_eq!(
        cert.verdict,
        contraction_lab::core::certify::Verdict::Counterexample
    );
    // Mapped exhaustively in the playground: the failing band 4.5 < x2 ≤ 7 is red.
    assert!(cert.counterexample_boxes > 1);
    h.get_by_label_contains("COUNTEREXAMPLE");
}

#[test]
fn grow_box_and_weight_search_report_in_the_design_panel() {
    let mut h = harness();
    h.state_mut().design.around = "0, 0".into();
    h.get_by_label("Grow box").click();
    let mut steps = 0;
    while steps < 400 && h.state().model.design.largest.is_none() {
        h.run_steps(1);
        steps += 1;
    }
    let found = h.state().model.design.largest.clone().unwrap().unwrap();
    // Around the origin the certified box reaches x2 = 7 (the design's edge) on the scale
    // of C_d's half sides: 7 / 8.5.
    assert!(
        (found.region[1][1] - 7.0).abs() < 0.02,
        "{:?}",
        found.region
    );
    h.get_by_label_contains("certified on [");
    h.get_by_label_contains("not forward invariant");
    h.get_by_label("Search weights").click();
    h.run_steps(2);
    assert!(matches!(h.state().model.design.weights, Some(Ok(_))));
    h.get_by_label_contains("area gained");
}

#[test]
fn the_axis_picker_changes_what_both_plots_show() {
    use contraction_lab::core::reference::shipped;
    let mut h = harness();
    h.state_mut().load(&shipped("three_state"));
    h.run_steps(4);
    // Vertical = x3: x2 becomes the fixed slider, the plots show x1–x3.
    h.state_mut().editor.axes = [0, 2];
    h.state_mut().rebuild();
    h.run_steps(4);
    let pg = h.state();
    let a = pg.model.analysis.as_ref().unwrap();
    assert_eq!((a.slice.ax, a.slice.ay), (0, 2));
    assert_eq!(a.slice.y, a.system.scenario.range(2));
    assert!(std::sync::Arc::ptr_eq(
        &a.system,
        pg.model.system.as_ref().unwrap()
    ));
}

#[test]
fn the_scenario_name_and_description_follow_edits() {
    let mut h = harness();
    let field = h.get_by_label("name");
    field.focus();
    field.type_text(" (my variant)");
    h.run_steps(5);
    let pg = h.state();
    let name = &pg.model.system.as_ref().unwrap().scenario.name;
    assert!(name.ends_with("(my variant)"), "{name}");
    let truth: std::collections::BTreeMap<_, _> = pg.panel_truth().into_iter().collect();
    assert_eq!(&truth["scenario"], name);
    assert!(
        pg.editor
            .to_scenario()
            .unwrap()
            .name
            .ends_with("(my variant)")
    );
}
