//! UI tests through egui_kittest: the conditions panel, the norm switch, an inline parse
//! error that leaves the views alone, a click that launches a pair, and snapshots of each view
//! rendered by egui-wgpu (lavapipe in CI).

use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::{Harness, SnapshotOptions};

use contraction_lab::ui::{Playground, Synchronous, Tab};

mod editor;
pub mod params;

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
        contraction_lab::core::model::measure::NormKind::Inf
    );
    h.get_by_label("a condition fails");
    let report = &h.state().model.conditions.as_ref().unwrap().report;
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
fn division_by_zero_is_an_error_that_keeps_the_last_good_system() {
    let mut h = harness();
    let field = h.get_by_label("f[x1]");
    field.focus();
    field.type_text(" + 1/0");
    h.run_steps(5);
    h.get_by_label_contains("+infinite for every x");
    let pg = h.state();
    let err = pg.editor.error.as_ref().expect("the edit is an error");
    assert_eq!(err.span, Some(8..11), "{err:?}");
    assert_eq!(pg.model.system.as_ref().unwrap().scenario.f[0], "-4*x1");
    assert!(pg.model.status.contains("error"), "{}", pg.model.status);
}

#[test]
fn clicking_the_phase_portrait_launches_a_pair() {
    let mut h = harness();
    h.get_by_label("Phase portrait").click();
    h.run_steps(3);
    let before = h.state().model.pair().map(|p| p.x.initial.clone());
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
    let after = h.state().model.pair().map(|p| p.x.initial.clone());
    assert!(after.is_some());
    assert_ne!(
        before, after,
        "a click launches a new pair from the clicked point"
    );
}

/// Clicks the phase portrait at `pos` (the Phase tab open).
fn click_at(h: &mut Harness<'static, Playground>, pos: egui::Pos2) {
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
}

#[test]
fn a_click_launches_forward_and_backward_by_default_and_the_setting_chooses_one_way() {
    use contraction_lab::jobs::pairs::Direction;
    let mut h = harness();
    h.get_by_label("Phase portrait").click();
    h.run_steps(3);
    assert_eq!(h.state().phase.launch, Direction::Both);
    click_at(&mut h, egui::pos2(620.0, 520.0));
    let p = h.state().model.pair().unwrap().clone();
    assert_eq!(p.direction(), Direction::Both);
    assert!(!p.backward);
    let [bx, by] = p.reverse.as_ref().expect("the backward halves");
    // One curve through each start: the forward half from t = 0 up, the backward half
    // from t = 0 down, both from the clicked point.
    assert!(p.x.t.last().unwrap() > &0.0, "{:?}", p.x.termination);
    assert!(bx.t.last().unwrap() < &0.0, "{:?}", bx.termination);
    assert!(bx.t.windows(2).all(|w| w[1] < w[0]));
    assert_eq!(p.x.states[0], bx.states[0]);
    assert_eq!(p.y.states[0], by.states[0]);
    assert_eq!(bx.states[0], p.starts[0]);
    // The click reads to the digits it can mean: a thousandth of the plot's span.
    for v in &p.starts[0] {
        assert_eq!(*v, (v * 100.0).round() / 100.0, "{:?}", p.starts[0]);
    }
    // The readout under the plot says both ways.
    h.get_by_label_contains("selected pair, forward and backward in time: x:");

    // Forward only, from the menu.
    h.get_by_label("click launches").click();
    h.run_steps(2);
    h.get_by_label("forward in time").click();
    h.run_steps(2);
    assert_eq!(h.state().phase.launch, Direction::Forward);
    click_at(&mut h, egui::pos2(640.0, 540.0));
    let p = h.state().model.pair().unwrap().clone();
    assert_eq!(p.direction(), Direction::Forward);
    assert!(p.reverse.is_none() && p.x.t.last().unwrap() > &0.0);

    // Backward only; the pairs panel's "backward in time" is for typed pairs and leaves a
    // click alone.
    h.state_mut().phase.launch = Direction::Backward;
    h.run_steps(1);
    click_at(&mut h, egui::pos2(600.0, 500.0));
    let p = h.state().model.pair().unwrap().clone();
    assert_eq!(p.direction(), Direction::Backward);
    assert!(p.x.t.last().unwrap() < &0.0, "{:?}", p.x.termination);
    assert!(!h.state().pairs.backward);
    // Re-run for a new final time, each pair keeps its way.
    let dirs = |h: &Harness<'static, Playground>| -> Vec<Direction> {
        h.state()
            .model
            .pairs
            .list
            .iter()
            .map(|p| p.result.direction())
            .collect()
    };
    let before = dirs(&h);
    h.state_mut().editor.t_end = 1.5;
    h.state_mut().pair_action(
        contraction_lab::ui::views::pairs::PairAction::Rerun,
        &Synchronous,
    );
    assert_eq!(dirs(&h), before);
    assert!(before.ends_with(&[Direction::Both, Direction::Forward, Direction::Backward]));
}

/// The pixel of the phase plot at the plotted point `v` (the last frame's plot).
fn phase_pixel(h: &Harness<'static, Playground>, v: [f64; 2]) -> egui::Pos2 {
    let plots = contraction_lab::ui::plotctl::drawn_ticks(&h.ctx);
    let p = plots
        .iter()
        .find(|p| p.plot == "phase")
        .expect("the phase plot");
    let at = |v: f64, axis: usize| {
        let [lo, hi] = p.range[axis];
        ((v - lo) / (hi - lo)) as f32
    };
    egui::pos2(
        p.frame.left() + at(v[0], 0) * p.frame.width(),
        p.frame.bottom() - at(v[1], 1) * p.frame.height(),
    )
}

/// x1' = x1, x2' = −x2 + x1²: a saddle at 0 with the stable manifold x1 = 0 and the
/// unstable one x2 = x1²/3.
const SADDLE: &str = "name = \"saddle\"\nstates = [\"x1\", \"x2\"]\nf = [\"x1\", \"-x2 + x1^2\"]\n\
    [region]\nx1 = [-2.0, 2.0]\nx2 = [-2.0, 2.0]\n";

fn phase_harness(toml: &str) -> Harness<'static, Playground> {
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(toml).unwrap();
    let mut pg = Playground::with_scenario(&sc);
    pg.tab = Tab::Phase;
    harness_of(pg)
}

#[test]
fn the_arrows_per_axis_setting_sets_how_many_arrows_the_portrait_draws() {
    let mut h = harness();
    h.state_mut().tab = Tab::Phase;
    h.run_steps(2);
    assert_eq!(h.state().phase.arrow_count(), 21 * 21);
    for k in [7, 0, 33] {
        h.state_mut().phase.arrows = k;
        h.run_steps(1);
        assert_eq!(h.state().phase.arrow_count(), k * k);
    }
}

#[test]
fn equilibria_show_their_type_and_the_hover_their_eigenvalues_and_eigenvectors() {
    use contraction_lab::core::analysis::linearization::EquilibriumKind;
    let mut h = phase_harness(SADDLE);
    let eqs = h.state().phase.classified_equilibria().to_vec();
    assert_eq!(eqs.len(), 1);
    assert_eq!(eqs[0].1.kind, EquilibriumKind::Saddle);
    let pos = phase_pixel(&h, [0.0, 0.0]);
    h.hover_at(pos + egui::vec2(2.0, 1.0));
    h.run_steps(2);
    // The plot's tooltip and the readout under it.
    let said = "saddle at (x1 = 0, x2 = 0): λ = 1, −1; eigenvectors (1, 0) for 1, (0, 1) for −1";
    assert_eq!(h.get_all_by_label_contains(said).count(), 2);
}

#[test]
fn separatrices_are_drawn_when_asked_and_follow_the_manifolds() {
    let mut h = phase_harness(SADDLE);
    assert!(h.state().phase.separatrix_branches().is_empty());
    h.get_by_label("separatrices").click();
    // A frame's budget at a time: at least one stretch of one branch a frame.
    let mut frames = 0;
    while frames < 200
        && !(h.state().phase.separatrix_branches().len() == 4
            && h.state()
                .phase
                .separatrix_branches()
                .iter()
                .all(|b| b.finished()))
    {
        h.run_steps(1);
        frames += 1;
    }
    let branches = h.state().phase.separatrix_branches().to_vec();
    assert_eq!(branches.len(), 4);
    for b in &branches {
        assert!(b.points.len() > 10);
        for p in &b.points {
            if b.stable {
                assert!(p[0].abs() < 1e-6, "{p:?}");
            } else {
                assert!(
                    (p[1] - p[0] * p[0] / 3.0).abs() < 1e-6 * (1.0 + p[1].abs()),
                    "{p:?}"
                );
            }
        }
    }
    // The figure (Export, `render`) draws them too, computed whole.
    let mut pg = h.into_state();
    let fig = pg.figure(Tab::Phase, egui::vec2(900.0, 640.0), 1.0);
    assert!(!fig.shapes.is_empty());
    assert_eq!(pg.phase.separatrix_branches().len(), 4);
}

#[test]
fn nullclines_are_not_drawn_along_sigma_where_a_component_only_jumps() {
    // Sliding mode: x2' = −x1 ∓ 1.5 jumps across Σ = {x1 + x2 = 0} and changes sign there
    // for |x1| < 1.5 (all of Σ in the window) without passing through 0.
    let sc = contraction_lab::core::model::shipped::shipped("sliding_mode");
    let mut pg = Playground::with_scenario(&sc);
    pg.tab = Tab::Phase;
    let h = harness_of(pg);
    let traced = h
        .state()
        .model
        .analysis
        .as_ref()
        .unwrap()
        .nullclines
        .clone();
    let on_sigma = |p: &[f64; 2]| (p[0] + p[1]).abs() < 0.03 && p[0].abs() < 0.9;
    // The analysis itself keeps no vertex of the jump (the core's tracer drops them), so
    // neither the drawn lines nor a worker's answer have Σ.
    assert!(!traced[1].iter().flatten().any(on_sigma), "{:?}", traced[1]);
    let drawn = h.state().phase.drawn_nullclines().clone();
    assert!(!drawn[1].iter().flatten().any(on_sigma), "{:?}", drawn[1]);
    // x1' = x2 is continuous: its nullcline x2 = 0 is drawn whole.
    assert_eq!(drawn[0], traced[0]);
    assert!(drawn[0].iter().flatten().all(|p| p[1].abs() < 1e-9));
}

/// The colours of the line segments the last frame painted (the cross-hair's rulers are
/// segments).
fn segment_colours(h: &Harness<'static, Playground>) -> Vec<egui::Color32> {
    h.output()
        .shapes
        .iter()
        .filter_map(|c| match &c.shape {
            egui::Shape::LineSegment { stroke, .. } => Some(stroke.color),
            _ => None,
        })
        .collect()
}

#[test]
fn the_hover_cross_hair_is_drawn_in_its_own_colour_not_sigmas() {
    use contraction_lab::ui::views::phase::{CROSSHAIR, CROSSING, REPULSIVE, SLIDING};
    let mut h = harness();
    h.get_by_label("Phase portrait").click();
    h.run_steps(3);
    let pos = phase_pixel(&h, [-5.0, -5.0]);
    h.hover_at(pos);
    h.run_steps(2);
    let segments = segment_colours(&h);
    assert!(
        segments.iter().filter(|c| **c == CROSSHAIR).count() >= 2,
        "the cross-hair's two rulers: {segments:?}"
    );
    // Far from Σ's classes and from every pair's colours (RGB distance).
    let far = |c: egui::Color32| {
        let d = |a: u8, b: u8| (a as f32 - b as f32).powi(2);
        (d(c.r(), CROSSHAIR.r()) + d(c.g(), CROSSHAIR.g()) + d(c.b(), CROSSHAIR.b())).sqrt() > 60.0
    };
    for sigma in [CROSSING, SLIDING, REPULSIVE] {
        assert!(far(sigma), "{sigma:?}");
    }
    for k in 0..contraction_lab::jobs::pairs::Pairs::MAX {
        let (cx, cy) = contraction_lab::ui::colormap::colours(k);
        assert!(far(cx) && far(cy), "pair {k}: {cx:?} {cy:?}");
    }
}

#[test]
fn the_phase_settings_restore_from_a_session_saved_before_they_existed() {
    use contraction_lab::jobs::pairs::Direction;
    use contraction_lab::ui::views::phase::PhaseView;
    use contraction_lab::ui::views::phase::field::ArrowLength;
    // A phase view as a session saved it before the click direction, arrows, streamlines
    // and separatrices were settings.
    let mut storage = MemoryStorage::default();
    eframe::Storage::set_string(
        &mut storage,
        "phase",
        "(closed_loop:false,nullclines:true)".into(),
    );
    let v: PhaseView = eframe::get_value(&storage, "phase").expect("it reads");
    assert!(!v.closed_loop && v.nullclines);
    assert_eq!(v.launch, Direction::Both);
    assert_eq!((v.arrows, v.arrow_length), (21, ArrowLength::Uniform));
    assert!(!v.streamlines && !v.separatrices);
    // A whole session without them comes back too.
    let mut app = app_from(None, None);
    app.playground.phase.closed_loop = false;
    let mut storage = MemoryStorage::default();
    eframe::App::save(&mut app, &mut storage);
    let key = contraction_lab::ui::app::STORAGE_KEY;
    let text = eframe::Storage::get_string(&storage, key).unwrap();
    let new_fields =
        ",launch:Both,arrows:21,arrow_length:Uniform,streamlines:false,separatrices:false";
    assert!(text.contains(new_fields), "{text}");
    eframe::Storage::set_string(&mut storage, key, text.replace(new_fields, ""));
    let back = app_from(Some(&storage), None).playground;
    assert!(!back.phase.closed_loop);
    assert_eq!(back.phase.launch, Direction::Both);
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
        &pg.model.pair().unwrap().system,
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
            .pair()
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
    use contraction_lab::core::model::shipped::shipped;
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
            if let Some(p) = pg.model.pair() {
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
        contraction_lab::core::verify::certify::Verdict::Certified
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
        contraction_lab::core::verify::certify::Verdict::Counterexample
    );
    // Mapped exhaustively in the playground: the failing band 4.5 < x2 ≤ 7 is red.
    assert!(cert.counterexample_boxes > 1);
    h.get_by_label_contains("COUNTEREXAMPLE");
}

#[test]
fn stale_status_line_an_edit_drops_the_previous_systems_certificate() {
    let mut h = harness();
    h.get_by_label("Certify").click();
    let mut steps = 0;
    while steps < 400 && h.state().model.design.certificate.is_none() {
        h.run_steps(1);
        steps += 1;
    }
    assert!(
        h.state().model.status.starts_with("certificate: certified"),
        "{}",
        h.state().model.status
    );
    let field = h.get_by_label("u⁺");
    field.focus();
    field.type_text(" - x1");
    h.run_steps(5);
    let pg = h.state();
    assert_eq!(
        pg.model
            .system
            .as_ref()
            .unwrap()
            .scenario
            .u_plus
            .as_ref()
            .unwrap()[0],
        "-10*x2 - x1"
    );
    assert!(
        !pg.model.status.contains("certif"),
        "the status line still describes the previous system: {}",
        pg.model.status
    );
    assert!(pg.model.design.certificate.is_none());
}

#[test]
fn grow_box_and_weight_search_report_in_the_design_panel() {
    let mut h = harness();
    h.state_mut().design.around = "0, 0".into();
    // The design panel is below the conditions, out of view: press it through accesskit.
    h.get_by_label("Grow box").click_accesskit();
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
    h.get_by_label("Search weights").click_accesskit();
    h.run_steps(2);
    assert!(matches!(h.state().model.design.weights, Some(Ok(_))));
    h.get_by_label_contains("area gained");
}

#[test]
fn the_axis_picker_changes_what_both_plots_show() {
    use contraction_lab::core::model::shipped::shipped;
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

/// A platform that runs jobs at once and records what the playground asks it to save.
#[derive(Default)]
struct Recorder {
    saved: std::cell::RefCell<Vec<contraction_lab::ui::SaveRequest>>,
}

impl contraction_lab::ui::Platform for Recorder {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        job();
        true
    }
    fn save_file(&self, file: contraction_lab::ui::SaveRequest) -> Result<String, String> {
        let name = file.name.clone();
        self.saved.borrow_mut().push(file);
        Ok(format!("saved {name}"))
    }
    fn read_scenario(&self, _path: &str) -> Result<String, String> {
        Ok(contraction_lab::core::model::shipped::SHIPPED
            .iter()
            .find(|(s, _)| *s == "van_der_pol")
            .unwrap()
            .1
            .to_string())
    }
}

fn recording_harness() -> (Harness<'static, Playground>, std::rc::Rc<Recorder>) {
    let rec = std::rc::Rc::new(Recorder::default());
    let platform = std::rc::Rc::clone(&rec);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(
            move |ui, pg: &mut Playground| pg.ui(ui, &*platform),
            Playground::default(),
        );
    h.run_steps(4);
    (h, rec)
}

fn type_into(h: &mut Harness<'static, Playground>, label: &str, text: &str) {
    let field = h.get_by_label(label);
    field.focus();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_by_label(label).type_text(text);
    h.run_steps(1);
}

#[test]
fn typed_pairs_are_kept_listed_hidden_and_deleted_with_time_plots_and_csv() {
    let (mut h, rec) = recording_harness();
    assert_eq!(
        h.state().model.pairs.list.len(),
        1,
        "the scenario's own pair"
    );
    // x₀ = (1, 4), y₀ = (2, 5), typed: fields are labelled by their state's name, x₀ first.
    let fields: Vec<String> = ["x₀[x1]", "x₀[x2]", "y₀[x1]", "y₀[x2]"]
        .map(String::from)
        .to_vec();
    for (label, v) in fields.iter().zip(["1", "4", "2", "5"]) {
        let node = h.get_by_label(label);
        node.focus();
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.get_by_label(label).type_text(v);
        h.run_steps(1);
    }
    h.get_by_label("Add pair").click();
    h.run_steps(2);
    let pg = h.state();
    assert_eq!(
        pg.model.pairs.list.len(),
        2,
        "a second pair beside the first"
    );
    let sel = pg.model.pair().expect("the new pair is selected");
    assert_eq!(sel.starts, [vec![1.0, 4.0], vec![2.0, 5.0]]);
    assert!(
        sel.x
            .events
            .iter()
            .any(|e| e.kind == contraction_lab::core::sim::EventKind::Crossing),
        "x crosses Σ (x2 = 2) on its way down"
    );
    // H along x changes sign at the crossing.
    assert!(sel.h[0].first().unwrap() > &0.0 && sel.h[0].last().unwrap() < &0.0);
    // The time plots show the selected pair.
    h.get_by_label("x(t), u(t), H(t)").click();
    h.run_steps(2);
    h.get_by_label_contains("x₀ = (1, 4), y₀ = (2, 5)");
    // CSV of the selected pair: a header with x, u and H of both trajectories.
    let id = h.state().model.pairs.selected.unwrap();
    let k = h.state().model.pairs.index_of(id).unwrap();
    h.get_all_by_label("CSV").nth(k).unwrap().click();
    h.run_steps(1);
    {
        let saved = rec.saved.borrow();
        let csv = saved.last().expect("a CSV was saved");
        assert!(
            csv.name.ends_with(".csv") && csv.name.starts_with("example_1"),
            "{}",
            csv.name
        );
        let text = String::from_utf8(csv.bytes.clone()).unwrap();
        let header = text.lines().next().unwrap();
        assert_eq!(
            header,
            "t,x_mode,x_x1,x_x2,x_u1,x_H,y_mode,y_x1,y_x2,y_u1,y_H"
        );
        assert!(text.lines().count() > 100);
    }
    // Hide the first pair, then delete it.
    let first = h.state().model.pairs.list[0].id;
    h.state_mut().pair_action(
        contraction_lab::ui::views::pairs::PairAction::Toggle(first),
        &*rec,
    );
    assert!(!h.state().model.pairs.list[0].visible);
    h.get_all_by_label("delete").next().unwrap().click();
    h.run_steps(1);
    let pg = h.state();
    assert_eq!(pg.model.pairs.list.len(), 1);
    assert_eq!(pg.model.pair().unwrap().starts[0], vec![1.0, 4.0]);
}

#[test]
fn a_backward_pair_runs_to_negative_times() {
    let (mut h, rec) = recording_harness();
    h.state_mut().pair_action(
        contraction_lab::ui::views::pairs::PairAction::Add {
            x0: vec![0.5, 1.0],
            y0: vec![1.0, 1.5],
            backward: true,
        },
        &*rec,
    );
    h.run_steps(1);
    let p = h.state().model.pair().unwrap().clone();
    assert!(p.backward);
    assert!(p.x.t.last().unwrap() < &0.0, "{:?}", p.x.termination);
    assert!(p.x.t.windows(2).all(|w| w[1] < w[0]));
}

#[test]
fn export_writes_figures_without_chrome_named_after_the_scenario() {
    let (mut h, rec) = recording_harness();
    h.get_by_label("Decay |x−y|").click();
    h.run_steps(2);
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::E,
    );
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::E);
    h.run_steps(1);
    let saved = rec.saved.borrow();
    assert_eq!(
        saved.len(),
        2,
        "{:?}",
        saved.iter().map(|s| &s.name).collect::<Vec<_>>()
    );
    let svg = &saved[0];
    assert_eq!(svg.name, "example_1_di_bernardo_fiore-decay.svg");
    assert_eq!(svg.mime, "image/svg+xml");
    let text = String::from_utf8(svg.bytes.clone()).unwrap();
    assert!(text.starts_with("<svg"));
    assert!(
        text.contains(">switched control</text>"),
        "the legend is text"
    );
    assert!(
        text.contains("Example 1"),
        "the figure is titled with the scenario"
    );
    for chrome in [
        "hide open loop",
        "Phase portrait",
        "Save scenario",
        "hover the map",
    ] {
        assert!(
            !text.contains(chrome),
            "no UI chrome in the figure: {chrome}"
        );
    }
    let png = &saved[1];
    assert_eq!(png.name, "example_1_di_bernardo_fiore-decay.png");
    assert_eq!(&png.bytes[1..4], b"PNG");
}

#[test]
fn the_colour_range_spans_c_d_by_default_and_stays_when_locked() {
    let mut h = harness();
    let over_cd = h.state().heatmap.scale();
    // Pan: the map is recomputed for the new window, the colours stay.
    let before = h.state().model.analysis.as_ref().unwrap().slice.clone();
    let from = egui::pos2(600.0, 400.0);
    h.hover_at(from);
    h.run_steps(1);
    h.drag_at(from);
    h.run_steps(1);
    for k in 1..=5 {
        h.hover_at(from + egui::vec2(30.0 * k as f32, 20.0 * k as f32));
        h.run_steps(1);
    }
    h.drop_at(from + egui::vec2(150.0, 100.0));
    h.run_steps(6);
    let after = h.state().model.analysis.as_ref().unwrap().slice.clone();
    assert_ne!(
        (before.x, before.y),
        (after.x, after.y),
        "the window changed"
    );
    assert_eq!(
        h.state().heatmap.scale(),
        over_cd,
        "colours mean the same after a zoom"
    );
    // Locked: a new c̄ keeps the range.
    h.get_by_label("lock colours").click();
    h.run_steps(1);
    h.state_mut().set_c_bar(3.0);
    h.run_steps(3);
    assert_eq!(h.state().heatmap.scale(), over_cd);
}

#[test]
fn two_colour_mode_paints_only_s_plus_and_s_minus() {
    let mut pg = Playground::default();
    pg.poll(&Synchronous);
    pg.heatmap.two_colour = true;
    let fig = pg.figure(Tab::Heatmap, egui::vec2(700.0, 500.0), 1.0);
    let textures = fig.textures();
    let map = textures
        .values()
        .find(|t| t.size == [512, 512])
        .expect("the μ map texture");
    let colours: std::collections::BTreeSet<[u8; 4]> =
        map.pixels.iter().map(|c| c.to_array()).collect();
    assert_eq!(colours.len(), 2, "{colours:?}");
}

#[test]
fn undo_and_redo_step_through_adopted_edits() {
    let mut h = harness();
    let original = h.state().model.system.as_ref().unwrap().scenario.f[1].clone();
    h.get_by_label("f[x2]").focus();
    h.get_by_label("f[x2]").type_text(" + 0.5*x1");
    h.run_steps(5);
    let edited = h.state().model.system.as_ref().unwrap().scenario.f[1].clone();
    assert_ne!(edited, original);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    let pg = h.state();
    assert_eq!(pg.editor.f[1], original);
    assert_eq!(pg.model.system.as_ref().unwrap().scenario.f[1], original);
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.run_steps(3);
    assert_eq!(
        h.state().model.system.as_ref().unwrap().scenario.f[1],
        edited
    );
    // A preset is a step too.
    use contraction_lab::core::model::shipped::shipped;
    h.state_mut().load(&shipped("van_der_pol"));
    h.run_steps(2);
    h.state_mut().undo();
    h.run_steps(2);
    assert_eq!(
        h.state().model.system.as_ref().unwrap().scenario.f[1],
        edited
    );
}

#[test]
fn save_asks_where_unless_the_scenario_came_from_a_file() {
    let (mut h, rec) = recording_harness();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(1);
    assert_eq!(
        rec.saved.borrow().last().unwrap().path,
        None,
        "no silent write: a dialog"
    );
    h.state_mut().open_path = "/tmp/somewhere/vdp.toml".into();
    h.run_steps(1);
    h.get_by_label("Open").click();
    h.run_steps(2);
    assert_eq!(
        h.state().scenario_path.as_deref(),
        Some("/tmp/somewhere/vdp.toml")
    );
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(1);
    let saved = rec.saved.borrow();
    let last = saved.last().unwrap();
    assert_eq!(last.path.as_deref(), Some("/tmp/somewhere/vdp.toml"));
    assert!(
        String::from_utf8(last.bytes.clone())
            .unwrap()
            .contains("Van der Pol")
    );
}

#[test]
fn jacobian_coefficients_print_as_short_decimals() {
    let mut h = harness();
    type_into(&mut h, "f[x2]", "0.1*x2^3");
    h.run_steps(5);
    assert!(h.get_all_by_label("0.3*x2^2").count() >= 1);
    assert_eq!(
        h.query_all_by_label_contains("0.30000000000000004").count(),
        0
    );
}

#[test]
fn editing_while_the_analysis_runs_marks_every_older_panel_updating() {
    // The browser's path (no threads): each edit starts an analysis that takes several
    // frames; meanwhile the heatmap and the conditions panel say "updating…", and what is
    // published never names an older system's verdict as the current one's.
    use contraction_lab::ui::NoPlatform;
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(
            |ui, pg: &mut Playground| pg.ui(ui, &NoPlatform),
            Playground::default(),
        );
    h.run_steps(40);
    for edit in ["x2^2 - 6*x2 + 0.1*x1", "x2^2 - 5*x2", "x2^2 - 6*x2"] {
        h.state_mut().editor.f[1] = edit.into();
        h.state_mut().rebuild();
        h.run_steps(1);
        assert!(
            h.query_all_by_label_contains("updating…").count() >= 2,
            "{edit}: the heatmap and the conditions panel are marked while the job runs"
        );
        let mut settled = false;
        for _ in 0..400 {
            h.run_steps(1);
            let pg = h.state();
            let truth: std::collections::BTreeMap<_, _> = pg.panel_truth().into_iter().collect();
            let sys = pg.model.system.as_ref().unwrap();
            assert_eq!(sys.scenario.f[1], edit);
            // The analysis and the conditions arrive one after the other; until each is
            // the edited system's, its panel says "updating".
            let analysis_current = pg
                .model
                .analysis
                .as_ref()
                .is_some_and(|a| std::sync::Arc::ptr_eq(&a.system, sys));
            let conditions_current = pg
                .model
                .conditions
                .as_ref()
                .is_some_and(|c| std::sync::Arc::ptr_eq(&c.system, sys));
            assert_eq!(truth["analysis"] == "updating", !analysis_current, "{edit}");
            assert_eq!(
                truth["conditions"] == "updating",
                !conditions_current,
                "{edit}"
            );
            if analysis_current && conditions_current {
                settled = true;
                break;
            }
            if let Some(p) = pg.model.pair() {
                assert!(
                    std::sync::Arc::ptr_eq(&p.system, sys),
                    "pairs re-run at once"
                );
            }
        }
        assert!(settled, "{edit}: the analysis of the edited system arrived");
        assert_eq!(h.query_all_by_label_contains("updating…").count(), 0);
    }
}

#[test]
fn box_zoom_narrows_the_heatmap_window() {
    let mut h = harness();
    let before = h.state().model.analysis.as_ref().unwrap().slice.clone();
    let (from, to) = (egui::pos2(500.0, 300.0), egui::pos2(640.0, 420.0));
    h.hover_at(from);
    h.run_steps(1);
    h.event(egui::Event::PointerButton {
        pos: from,
        button: egui::PointerButton::Secondary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.run_steps(1);
    for k in 1..=4 {
        h.hover_at(from + (to - from) * (k as f32 / 4.0));
        h.run_steps(1);
    }
    h.event(egui::Event::PointerButton {
        pos: to,
        button: egui::PointerButton::Secondary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.run_steps(6);
    let after = h.state().model.analysis.as_ref().unwrap().slice.clone();
    let width = |s: &contraction_lab::core::analysis::Slice| s.x[1] - s.x[0];
    assert!(
        width(&after) < 0.5 * width(&before),
        "the window shrank to the box: {:?} -> {:?}",
        before.x,
        after.x
    );
}

#[test]
fn export_controller_saves_code_named_after_the_scenario() {
    let (mut h, rec) = recording_harness();
    h.state_mut()
        .export_controller(&*rec, contraction_lab::core::design::codegen::Lang::Python);
    h.run_steps(1);
    let saved = rec.saved.borrow();
    let file = saved.last().expect("the controller was saved");
    assert_eq!(file.name, "example_1_di_bernardo_fiore-controller.py");
    let code = String::from_utf8(file.bytes.clone()).unwrap();
    assert!(code.contains("def controller(x):"));
    assert!(
        code.contains("certificate: not run"),
        "no verdict is claimed without one"
    );
    drop(saved);
    // The regularised law, with the ε chosen in the menu.
    h.state_mut().controller_eps = Some(0.25);
    h.state_mut()
        .export_controller(&*rec, contraction_lab::core::design::codegen::Lang::C);
    let saved = rec.saved.borrow();
    let code = String::from_utf8(saved.last().unwrap().bytes.clone()).unwrap();
    assert!(code.contains("eps = 0.25 (regularised)"), "{code}");
}

#[test]
fn the_report_button_saves_one_html_file_with_the_figures() {
    let (mut h, rec) = recording_harness();
    h.state_mut().export_report(&*rec);
    h.run_steps(1);
    let saved = rec.saved.borrow();
    let file = saved.last().expect("the report was saved");
    assert_eq!(file.name, "example_1_di_bernardo_fiore-report.html");
    let html = String::from_utf8(file.bytes.clone()).unwrap();
    assert_eq!(html.matches("<img ").count(), 5);
    assert!(html.contains("CERTIFIED"));
}

#[test]
fn the_margin_button_proves_a_rate_under_measurement_error() {
    let mut h = harness();
    h.get_by_label("Margin").click_accesskit();
    h.run_steps(2);
    let m = h.state().model.design.margin.clone().unwrap().unwrap();
    // Example 1: c(η) = 2 − η; rate 1 = c̄/2 survives η up to 1.
    assert!(m.eta_max > 0.8 && m.eta_max <= 1.0, "{m:?}");
    h.get_by_label_contains("largest η keeping rate 1");
}

#[test]
fn the_heatmap_says_what_its_colours_and_legend_mean() {
    let mut pg = Playground::default();
    pg.poll(&Synchronous);
    let svg = pg
        .figure(Tab::Heatmap, egui::vec2(800.0, 560.0), 1.0)
        .to_svg();
    assert!(
        svg.contains("blue below −c_bar = -2"),
        "the title names the threshold −c̄"
    );
    assert!(svg.contains(">μ map</text>"), "the legend names the map");
    assert!(
        !svg.contains("μ + c_bar"),
        "no legend entry that means nothing"
    );
}

#[test]
fn a_constant_map_says_so_instead_of_a_blank_plot() {
    let mut h = harness();
    type_into(&mut h, "f[x2]", "-3*x2");
    h.run_steps(6);
    h.get_by_label_contains("the map is constant: μ = -3");
}

#[test]
fn the_certificate_overlay_lets_the_map_show_through_and_its_marker_reads_on_it() {
    use contraction_lab::core::model::shipped::shipped;
    use contraction_lab::ui::views::heatmap::{COUNTEREXAMPLE, boxes_image};
    let mut sc = shipped("example1");
    sc.u_plus = Some(vec!["-5*x2".into()]);
    let sys = contraction_lab::core::model::system::System::new(&sc).unwrap();
    let cert = contraction_lab::core::verify::certify::certify(&sys, &Default::default()).unwrap();
    let img = boxes_image(&cert, &sc.region_box(), 0, 1, 64);
    let covered = img.pixels.iter().filter(|p| p.a() > 0).count();
    assert!(
        covered < img.pixels.len() / 2,
        "outlines and hatch lines, no wash: {covered} of {} pixels painted",
        img.pixels.len()
    );
    // The counterexample marker against the purple of failing boxes: far apart in luminance.
    let lum = |c: egui::Color32| 0.299 * c.r() as f64 + 0.587 * c.g() as f64 + 0.114 * c.b() as f64;
    assert!(lum(COUNTEREXAMPLE) - lum(egui::Color32::from_rgb(110, 30, 190)) > 120.0);
}

#[test]
fn markers_read_on_both_themes() {
    let dark = egui::Visuals::dark();
    let light = egui::Visuals::light();
    let contrast = |a: egui::Color32, b: egui::Color32| (a.r() as i32 - b.r() as i32).abs();
    assert!(contrast(contraction_lab::ui::ink(&dark), dark.extreme_bg_color) > 150);
    assert!(contrast(contraction_lab::ui::ink(&light), light.extreme_bg_color) > 150);
}

#[test]
fn the_hover_readout_is_only_for_points_on_the_map() {
    let mut h = harness();
    h.hover_at(egui::pos2(600.0, 450.0));
    h.run_steps(2);
    h.get_by_label_contains("→ S");
    // Over the status bar, far below the plot: no readout of a point outside the window.
    h.hover_at(egui::pos2(700.0, 885.0));
    h.run_steps(2);
    assert_eq!(h.query_all_by_label_contains("→ S").count(), 0);
    h.get_by_label_contains("hover the map");
}

/// In a window as narrow as the browser test's speed page, the menu bar's buttons wrap and
/// its title and theme switch are not drawn over them; in a wide one all are on one row.
#[test]
fn the_menu_bar_never_draws_its_title_over_its_buttons() {
    for (width, one_row) in [(500.0, false), (700.0, false), (1400.0, true)] {
        let mut h = Harness::builder()
            .with_size(egui::vec2(width, 430.0))
            .build_ui_state(
                |ui, pg: &mut Playground| pg.ui(ui, &Synchronous),
                Playground::default(),
            );
        h.run_steps(4);
        let title = h.get_by_label("contraction-lab").rect();
        let theme = h.get_by_label("Dark").rect();
        assert!(
            title.max.x <= width && theme.max.x <= width,
            "{width}: off the window"
        );
        for button in [
            "Presets",
            "Open…",
            "Save scenario",
            "Save as…",
            "Export",
            "Share link",
        ] {
            let b = h.get_by_label(button).rect();
            for (what, r) in [("title", title), ("theme", theme)] {
                assert!(
                    !b.intersects(r),
                    "{width} px: the {what} {r:?} is drawn over {button} {b:?}"
                );
            }
        }
        if one_row {
            let presets = h.get_by_label("Presets").rect();
            assert!(
                title.min.y < presets.max.y && theme.min.y < presets.max.y,
                "{width} px: the title {title:?} and theme {theme:?} left the buttons' row"
            );
        }
    }
}

/// The plots' tick labels on screen at `size` on `tab`: the whole app, or at 820×560 the
/// view alone (as the snapshots draw it).
fn ticks_on_screen(tab: Tab, size: egui::Vec2) -> Vec<contraction_lab::ui::plotctl::PlotTicks> {
    let alone = size.x < 1000.0;
    let mut h = Harness::builder().with_size(size).build_ui_state(
        move |ui, pg: &mut Playground| {
            if alone {
                pg.poll(&Synchronous);
                egui::CentralPanel::default().show(ui, |ui| pg.view_ui(ui, tab));
            } else {
                pg.ui(ui, &Synchronous)
            }
        },
        Playground::default(),
    );
    h.state_mut().tab = tab;
    h.run_steps(6);
    contraction_lab::ui::plotctl::drawn_ticks(&h.ctx)
}

#[test]
fn axes_barely_labelled_every_plot_on_screen_labels_four_ticks_with_both_ends() {
    for size in [
        egui::vec2(1400.0, 900.0),
        egui::vec2(1400.0, 860.0),
        egui::vec2(1600.0, 1000.0),
        egui::vec2(820.0, 560.0),
    ] {
        for tab in Tab::PLOTS {
            let plots = ticks_on_screen(tab, size);
            assert!(
                !plots.is_empty(),
                "{tab:?} {size:?}: no plot drew its ticks"
            );
            for p in &plots {
                for (axis, labels) in p.labels.iter().enumerate() {
                    if axis == 0 && p.plot.starts_with("time-") && p.plot != "time-h" {
                        continue; // labelled under H(t)
                    }
                    assert!(labels.len() >= 4, "{tab:?} {size:?} {}: {labels:?}", p.plot);
                    for end in p.range[axis] {
                        assert!(
                            labels.iter().any(|l| l.value == end),
                            "{tab:?} {size:?} {}: {end} {labels:?}",
                            p.plot
                        );
                    }
                }
                let all: Vec<_> = p.labels.iter().flatten().collect();
                for (i, a) in all.iter().enumerate() {
                    for b in &all[i + 1..] {
                        assert!(!a.rect.intersects(b.rect), "{tab:?} {size:?}: {a:?} {b:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn time_plots_share_one_time_axis_t0_and_t_end_within_1px() {
    use contraction_lab::ui::plotctl::PlotTicks;
    let screen_x = |p: &PlotTicks, t: f64| {
        let [lo, hi] = p.range[0];
        p.frame.left() + ((t - lo) / (hi - lo)) as f32 * p.frame.width()
    };
    let check = |plots: &[PlotTicks], what: &str| {
        let time: Vec<&PlotTicks> = plots
            .iter()
            .filter(|p| p.plot.starts_with("time-"))
            .collect();
        assert_eq!(time.len(), 3, "{what}: {plots:?}");
        for t in [0.0, 3.0] {
            let xs: Vec<f32> = time.iter().map(|p| screen_x(p, t)).collect();
            for x in &xs {
                assert!((x - xs[0]).abs() <= 1.0, "{what}: t = {t} at {xs:?}");
            }
        }
    };
    for size in [egui::vec2(1400.0, 900.0), egui::vec2(820.0, 560.0)] {
        check(
            &ticks_on_screen(Tab::Time, size),
            &format!("screen {size:?}"),
        );
    }
    let mut pg = Playground::default();
    pg.poll(&Synchronous);
    let fig = pg.figure(Tab::Time, egui::vec2(640.0, 420.0), 1.0);
    check(
        &contraction_lab::ui::plotctl::drawn_ticks(&fig.ctx),
        "figure",
    );
}

#[test]
fn c_bar_1e300_prints_short_and_never_widens_the_editor() {
    let mut h = harness();
    let left = |h: &Harness<'static, Playground>| h.get_by_label("μ heatmap").rect().left();
    let before = left(&h);
    h.state_mut().set_c_bar(1e300);
    h.run_steps(4);
    h.get_by_value("1e300");
    assert!(
        h.query_all_by_label_contains("000000000").next().is_none()
            && h.query_all_by_value("1000000000").next().is_none(),
        "a number printed digit by digit"
    );
    let wide = left(&h);
    assert!(
        (wide - before).abs() <= 2.0,
        "the editor panel moved the views from {before} to {wide}"
    );
    h.state_mut().set_c_bar(2.0);
    h.run_steps(4);
    assert!((left(&h) - before).abs() <= 2.0);
}

#[test]
fn measurement_margin_agrees_between_playground_report_and_robust() {
    use contraction_lab::core::verify::robust::MARGIN_BOXES;
    let mut h = harness();
    h.get_by_label("Margin").click_accesskit();
    h.run_steps(2);
    let m = h
        .state()
        .model
        .design
        .margin
        .clone()
        .expect("the margin ran")
        .expect("a margin is proved");
    assert_eq!(m.max_boxes, MARGIN_BOXES);
    h.get_by_label(&format!("proved with {MARGIN_BOXES} boxes per η"));
    // The CLI's robust, at its default budget.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_contraction-lab"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["robust", "assets/scenarios/example1.toml"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cli: Vec<(f64, f64)> =
        serde_json::from_value(v["measurement_margin"]["table"].clone()).unwrap();
    assert_eq!(
        cli, m.table,
        "robust and the playground prove different rates"
    );
    assert_eq!(v["measurement_margin"]["eta_max"].as_f64(), Some(m.eta_max));
    assert_eq!(
        v["measurement_margin"]["max_boxes"].as_u64(),
        Some(MARGIN_BOXES as u64)
    );
    // The report, by the app's button and by default, prints the same table.
    let pg = h.state_mut();
    for budget in [
        contraction_lab::ui::report::ReportBudget::default(),
        contraction_lab::ui::report::ReportBudget {
            certify_secs: 1.0,
            margin_boxes: MARGIN_BOXES,
        },
    ] {
        let html = contraction_lab::ui::report::html(pg, budget).unwrap();
        assert!(html.contains(&format!("{MARGIN_BOXES} boxes per η")));
        for (eta, rate) in &m.table {
            let row = format!(
                "<tr><td>{}</td><td>{}</td></tr>",
                contraction_lab::ui::number_short(*eta),
                contraction_lab::ui::number_short(*rate)
            );
            assert!(html.contains(&row), "the report lacks {row}");
        }
    }
}

#[test]
fn the_phase_readout_fits_inside_the_phase_view_beside_the_pairs_panel() {
    for size in [egui::vec2(1400.0, 860.0), egui::vec2(1600.0, 1000.0)] {
        let mut h = Harness::builder().with_size(size).build_ui_state(
            |ui, pg: &mut Playground| pg.ui(ui, &Synchronous),
            Playground::default(),
        );
        h.state_mut().tab = Tab::Phase;
        h.run_steps(4);
        // Hover x(t)'s start, (1, 4), for the sample readout.
        let plots = contraction_lab::ui::plotctl::drawn_ticks(&h.ctx);
        let p = plots
            .iter()
            .find(|p| p.plot == "phase")
            .expect("the phase plot");
        let at = |v: f64, axis: usize| {
            let [lo, hi] = p.range[axis];
            ((v - lo) / (hi - lo)) as f32
        };
        let pos = egui::pos2(
            p.frame.left() + at(1.0, 0) * p.frame.width(),
            p.frame.bottom() - at(4.0, 1) * p.frame.height(),
        );
        h.hover_at(pos);
        h.run_steps(2);
        h.get_by_label_contains("selected pair: x:");
        h.get_by_label_contains("x(t) at t = 0");
        let (area, readout) = h.state().phase.layout.clone().expect("the phase view drew");
        assert_eq!(
            readout.len(),
            2,
            "{size:?}: the hover readout and the pair's line"
        );
        for r in readout {
            assert!(
                area.contains_rect(r),
                "{size:?}: the readout {r:?} is cut off at {area:?}"
            );
        }
    }
}

/// The characters of `shapes`' texts that `ctx`'s fonts cannot draw, with their text.
fn missing_glyphs(ctx: &egui::Context, shapes: &[egui::epaint::ClippedShape]) -> Vec<String> {
    let mut missing = Vec::new();
    for cs in shapes {
        let egui::Shape::Text(t) = &cs.shape else {
            continue;
        };
        let job = &t.galley.job;
        for section in &job.sections {
            let text = &job.text[section.byte_range.start.0..section.byte_range.end.0];
            for c in text.chars().filter(|c| !c.is_control()) {
                // egui lays a combining mark out as a glyph of its own: it never shows.
                if ('\u{0300}'..='\u{036f}').contains(&c) {
                    missing.push(format!("the combining {c:?} in {:?}", job.text));
                }
                let s = c.to_string();
                if !ctx.fonts_mut(|f| f.has_glyphs(&section.format.font_id, &s)) {
                    missing.push(format!("{c:?} in {:?}", job.text));
                }
            }
        }
    }
    missing
}

#[test]
fn missing_glyphs_every_string_the_ui_draws_has_its_glyphs() {
    use contraction_lab::core::model::shipped::{SHIPPED, shipped};
    for (stem, _) in SHIPPED {
        let sc = shipped(stem);
        let mut h = Harness::builder()
            .with_size(egui::vec2(1400.0, 900.0))
            .build_ui_state(
                |ui, pg: &mut Playground| pg.ui(ui, &Synchronous),
                Playground::with_scenario(&sc),
            );
        for tab in [
            Tab::Heatmap,
            Tab::Phase,
            Tab::Decay,
            Tab::Conditions,
            Tab::Time,
        ] {
            h.state_mut().tab = tab;
            // kittest panics on a glyph no font has; this says which strings they were.
            h.run_steps(3);
            let missing = missing_glyphs(&h.ctx, &h.output().shapes);
            assert!(missing.is_empty(), "{stem} {tab:?}: {missing:?}");
        }
        if *stem == "example1" {
            // The design panel's texts from the core (S̄⁺ in the peak effort).
            h.get_by_label("Synthesize").click();
            let mut steps = 0;
            while steps < 400 && h.state().model.design.synthesis.is_none() {
                h.run_steps(1);
                steps += 1;
            }
            h.run_steps(2);
            let missing = missing_glyphs(&h.ctx, &h.output().shapes);
            assert!(missing.is_empty(), "{stem} design: {missing:?}");
        }
        if *stem == "cstr_consecutive" {
            // The name as typed, arrows and all.
            assert!(sc.name.contains('→'));
            h.get_by_label_contains("A → B → C");
        }
        for tab in Tab::PLOTS {
            let fig = h.state_mut().figure(tab, egui::vec2(900.0, 640.0), 1.0);
            let missing = missing_glyphs(&fig.ctx, &fig.shapes);
            assert!(missing.is_empty(), "{stem} {tab:?} figure: {missing:?}");
        }
    }
}

/// eframe's storage, in memory: what `app.ron` (desktop) or localStorage (web) holds.
#[derive(Default)]
struct MemoryStorage(std::collections::HashMap<String, String>);

impl eframe::Storage for MemoryStorage {
    fn get_string(&self, key: &str) -> Option<String> {
        self.0.get(key).cloned()
    }
    fn set_string(&mut self, key: &str, value: String) {
        self.0.insert(key.to_owned(), value);
    }
    fn remove_string(&mut self, key: &str) {
        self.0.remove(key);
    }
    fn flush(&mut self) {}
}

/// An app as `main.rs` creates it: from eframe's storage and a scenario from the URL.
fn app_from(storage: Option<&MemoryStorage>, link: Option<&str>) -> contraction_lab::ui::app::App {
    let mut cc = eframe::CreationContext::_new_kittest(egui::Context::default());
    cc.storage = storage.map(|s| s as &dyn eframe::Storage);
    contraction_lab::ui::app::App::new(&cc, Box::new(Synchronous), link.map(str::to_owned))
}

fn harness_of(pg: Playground) -> Harness<'static, Playground> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(|ui, pg: &mut Playground| pg.ui(ui, &Synchronous), pg);
    h.run_steps(4);
    h
}

#[test]
fn the_last_session_comes_back_after_a_restart() {
    // Edit f and c̄ in an app, save it as eframe does on exit, and start a fresh app from
    // that storage: the edited system is on screen, not Example 1.
    let mut h = harness_of(app_from(None, None).playground);
    type_into(&mut h, "f[x1]", "-3*x1 + x2");
    h.state_mut().editor.c_bar = 0.75;
    h.state_mut().tab = Tab::Phase;
    h.run_steps(5);
    assert_eq!(
        h.state().model.system.as_ref().unwrap().scenario.f[0],
        "-3*x1 + x2"
    );
    let mut storage = MemoryStorage::default();
    let mut app = app_from(None, None);
    app.playground = h.into_state();
    eframe::App::save(&mut app, &mut storage);

    let back = app_from(Some(&storage), None).playground;
    assert_eq!(back.tab, Tab::Phase);
    let mut h = harness_of(back);
    h.state_mut().tab = Tab::Heatmap;
    h.run_steps(2);
    let pg = h.state();
    let sys = pg.model.system.as_ref().unwrap();
    assert_eq!(sys.scenario.f[0], "-3*x1 + x2");
    assert_eq!(sys.scenario.measure.c_bar, 0.75);
    assert!(h.query_all_by_value("-3*x1 + x2").next().is_some());
    assert!(h.query_all_by_value("0.75").next().is_some());

    // A link still wins over the stored session.
    let linked = app_from(
        Some(&storage),
        Some(contraction_lab::core::model::shipped::SHIPPED[0].1),
    )
    .playground;
    assert_ne!(
        linked.model.system.as_ref().unwrap().scenario.f[0],
        "-3*x1 + x2"
    );
}

#[test]
fn a_broken_shared_link_opens_example1_with_the_links_error() {
    // A link whose f does not compile: Example 1 is on screen and analysed (no spinner
    // waiting for a system that never comes), the link's f is in the editor with its error.
    let text = "states = [\"x1\"]\nf = [\"1/\"]";
    let pg = app_from(None, Some(text)).playground;
    let sys = pg.model.system.as_ref().expect("a system on screen");
    assert_eq!(sys.n, 2);
    assert_eq!(sys.scenario.f[1], "x2^2 - 6*x2");
    assert_eq!(pg.editor.f, vec!["1/".to_string()]);
    assert!(pg.editor.error.is_some());
    assert!(
        pg.model.status.contains("shared link"),
        "{}",
        pg.model.status
    );
    let mut h = harness_of(pg);
    h.run_steps(4);
    assert!(h.state().model.analysis.is_some());
    assert!(h.query_all_by_value("1/").next().is_some());
    h.get_by_label_contains("the views show Example 1");
    let truth: std::collections::BTreeMap<_, _> = h.state().panel_truth().into_iter().collect();
    assert_ne!(truth["analysis"], "none");

    // TOML that does not read at all: Example 1 in the editor too, and the error said.
    let pg = app_from(None, Some("states = [\"x1\"\nf = ")).playground;
    assert!(pg.model.analysis.is_some() || pg.model.system.is_some());
    assert_eq!(pg.editor.f[1], "x2^2 - 6*x2");
    assert!(
        pg.model.status.contains("shared link"),
        "{}",
        pg.model.status
    );
    let mut h = harness_of(pg);
    h.get_by_label_contains("the views show Example 1");
    h.run_steps(2);
}

#[test]
fn certificate_overlays_are_outlined_and_hatched_so_the_map_reads_between_the_lines() {
    use contraction_lab::ui::views::heatmap::{CERTIFIED, FAILS, UNDECIDED, hatched};
    // A 4 × 4 grid, its first row the bottom one: the left half certified, the top right
    // undecided, one failing cell, the bottom right nothing.
    #[rustfmt::skip]
    let rank = [
        1, 1, 0, 0,
        1, 1, 0, 3,
        1, 1, 2, 2,
        1, 1, 2, 2,
    ];
    let img = hatched(&rank, [4, 4], [64, 64], &[CERTIFIED, UNDECIDED, FAILS]);
    let px = |i: usize, row: usize| img.pixels[row * 64 + i];
    let opaque = |c: egui::Color32, h: egui::Color32| {
        let [r, g, b, a] = c.to_srgba_unmultiplied();
        a > 200 && r.abs_diff(h.r()) <= 2 && g.abs_diff(h.g()) <= 2 && b.abs_diff(h.b()) <= 2
    };
    // Row 0 of the grid is the image's bottom: the certified half's left border is outlined.
    for row in 0..64 {
        assert!(opaque(px(0, row), CERTIFIED.colour), "row {row}");
    }
    // Inside each region most pixels are untouched, so the μ map shows through.
    let region = |x: std::ops::Range<usize>, y: std::ops::Range<usize>| {
        let (mut clear, mut all) = (0, 0);
        for row in y {
            for i in x.clone() {
                all += 1;
                clear += usize::from(px(i, row).a() == 0);
            }
        }
        clear as f64 / all as f64
    };
    assert!(region(2..30, 2..62) > 0.7, "certified interior");
    assert!(region(34..62, 2..30) > 0.7, "undecided interior");
    // Hatch lines in each verdict's own colour.
    assert!(img.pixels.iter().any(|&c| opaque(c, UNDECIDED.colour)));
    assert!(img.pixels.iter().any(|&c| opaque(c, FAILS.colour)));
    // Nothing where no box lies.
    assert_eq!(region(32..64, 48..64), 1.0, "no verdict, no paint");
}

#[test]
fn legend_swatches_have_the_overlays_real_colours() {
    use contraction_lab::core::model::shipped::shipped;
    use contraction_lab::ui::views::heatmap::{CERTIFIED, FAILS, verdict_legend};
    let mut sc = shipped("example1");
    sc.u_plus = Some(vec!["-5*x2".into()]);
    let sys = contraction_lab::core::model::system::System::new(&sc).unwrap();
    let cert = contraction_lab::core::verify::certify::certify(&sys, &Default::default()).unwrap();
    let mut cert = cert;
    // A box that fails, as a refuted box is recorded.
    cert.boxes[0].verdict = contraction_lab::core::verify::certify::Verdict::Counterexample;
    let legend = verdict_legend(&cert);
    assert!(!legend.is_empty());
    for (name, hatch) in &legend {
        let c = hatch.colour;
        assert_eq!(c.a(), 255, "{name}: an opaque swatch");
        assert!(
            c.r().abs_diff(c.g()) > 40 || c.g().abs_diff(c.b()) > 40,
            "{name}: a colour, not grey ({c:?})"
        );
    }
    // The failing box's swatch is the failing boxes' purple.
    assert!(
        legend
            .iter()
            .any(|(n, h)| *h == FAILS && n.contains("fails"))
    );
    let sc = shipped("example1");
    let sys = contraction_lab::core::model::system::System::new(&sc).unwrap();
    let cert = contraction_lab::core::verify::certify::certify(&sys, &Default::default()).unwrap();
    assert_eq!(
        verdict_legend(&cert),
        vec![("certified boxes", CERTIFIED)],
        "only the verdicts present"
    );
}

#[test]
fn the_two_colour_label_says_what_red_and_blue_mean_in_each_map() {
    use contraction_lab::ui::views::heatmap::two_colour_label;
    let (open, open_tip) = two_colour_label(false);
    assert!(open.contains("S⁺") && open_tip.contains("S⁻"));
    let (closed, closed_tip) = two_colour_label(true);
    assert!(
        !closed.contains('S') && !closed.contains("two colours"),
        "the closed loop's colours are not the regions: {closed}"
    );
    assert!(closed_tip.contains("condition 1 or 2"));
    let mut h = harness();
    h.get_by_label("S⁺ / S⁻ only");
    h.state_mut().heatmap.closed_loop = true;
    h.run_steps(2);
    h.get_by_label("sign only");
}

#[test]
fn the_decay_plot_shows_the_selected_pair_and_others_only_when_asked() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(900.0, 600.0))
        .build_ui_state(
            move |ui, pg: &mut Playground| {
                pg.poll(&Synchronous);
                egui::CentralPanel::default().show(ui, |ui| pg.view_ui(ui, Tab::Decay));
            },
            Playground::default(),
        );
    h.run_steps(3);
    h.state_mut().launch_pair(&[1.0, 4.0], &[2.0, 5.0]);
    h.run_steps(4);
    assert_eq!(h.state().model.pairs.list.len(), 2);
    assert!(
        h.query_by_label_contains("other visible pair").is_none(),
        "by default only the selected pair, as the title says"
    );
    h.get_by_label("other pairs").click();
    h.run_steps(2);
    h.get_by_label_contains("thin: the switched distance of 1 other visible pair");
}

#[test]
fn a_certificate_with_undecided_boxes_never_reads_100_percent() {
    use contraction_lab::core::model::shipped::shipped;
    use contraction_lab::ui::text::certified_percent;
    let sc = shipped("example1");
    let sys = contraction_lab::core::model::system::System::new(&sc).unwrap();
    let mut cert =
        contraction_lab::core::verify::certify::certify(&sys, &Default::default()).unwrap();
    assert_eq!(certified_percent(&cert), "100%");
    // Two undecided boxes too small to move the volume's last digit.
    cert.undecided = 2;
    cert.certified_fraction = 1.0;
    assert_eq!(certified_percent(&cert), "99.9%");
    cert.certified_fraction = 0.99999;
    assert_eq!(certified_percent(&cert), "99.9%");
}

#[test]
fn the_heatmaps_hover_cross_hair_is_not_drawn_in_sigmas_ink() {
    use contraction_lab::ui::views::phase::CROSSHAIR;
    let mut h = harness();
    h.hover_at(egui::pos2(700.0, 350.0));
    h.run_steps(2);
    let segments = segment_colours(&h);
    assert!(
        segments.iter().filter(|c| **c == CROSSHAIR).count() >= 2,
        "the cross-hair's two rulers over the map: {segments:?}"
    );
    let ink = contraction_lab::ui::ink(&egui::Visuals::dark());
    assert_ne!(CROSSHAIR, ink, "Σ is drawn in the ink");
}

#[test]
fn the_phase_legend_names_the_selected_pair_and_one_entry_for_the_others() {
    let mut h = harness();
    h.get_by_label("Phase portrait").click();
    h.run_steps(3);
    for k in 0..6 {
        let x0 = [1.0 + k as f64, 4.0];
        h.state_mut().launch_pair(&x0, &[2.0 + k as f64, 5.0]);
    }
    h.run_steps(3);
    assert_eq!(h.state().model.pairs.list.len(), 7);
    let pair_entries = h
        .query_all_by_role(egui::accesskit::Role::CheckBox)
        .filter(|n| {
            let label = n.accesskit_node().label().unwrap_or_default();
            label.starts_with("x(t)") || label.starts_with("y(t)") || label == "other pairs"
        })
        .count();
    assert_eq!(
        pair_entries, 3,
        "x(t) and y(t) of the selected pair and one 'other pairs', not two a pair"
    );
}

#[test]
fn the_pairs_panels_controls_say_what_they_do_on_hover() {
    let mut h = harness();
    for (control, tooltip) in [
        ("Add pair", "simulate the pair"),
        ("delete", "remove this pair"),
        ("backward in time", "−t_end"),
        ("x₀[x1]", "of the pair's first start"),
    ] {
        h.get_by_label(control).hover();
        h.run_steps(8);
        assert!(
            h.query_by_label_contains(tooltip).is_some(),
            "hovering {control} shows no \"{tooltip}\""
        );
    }
}
