//! The editor and the chrome as Desmos and pplane users expect them: an undefined name
//! offered as a parameter, the solver settings, the shortcut sheet, tooltips, symbols rather
//! than ASCII spellings, the C_d error beside its fields, and old sessions that still load.

use egui_kittest::kittest::{NodeT, Queryable};

use contraction_lab::ui::shortcuts::SHORTCUTS;
use contraction_lab::ui::{Playground, Tab};

use super::{MemoryStorage, app_from, harness, harness_of, type_into};

/// The app in a window tall enough for the whole editor, the solver settings included.
fn tall_harness() -> egui_kittest::Harness<'static, Playground> {
    let mut h = egui_kittest::Harness::builder()
        .with_size(egui::vec2(1400.0, 1400.0))
        .build_ui_state(
            |ui, pg: &mut Playground| pg.ui(ui, &contraction_lab::ui::Synchronous),
            Playground::default(),
        );
    h.run_steps(4);
    h
}

#[test]
fn an_unknown_name_in_f_is_offered_as_a_parameter_with_a_slider() {
    let mut h = harness();
    let field = h.get_by_label("f[x2]");
    field.focus();
    field.type_text(" + k*x1");
    h.run_steps(5);
    h.get_by_label_contains("unknown name `k`");
    h.get_by_label("add `k` as a parameter").click();
    h.run_steps(3);
    let pg = h.state();
    assert!(pg.editor.error.is_none(), "{:?}", pg.editor.error);
    let sys = pg.model.system.as_ref().unwrap();
    assert_eq!(sys.scenario.f[1], "x2^2 - 6*x2 + k*x1");
    assert_eq!(sys.scenario.params["k"].value, 1.0);
    assert!(
        h.query_all_by_role(egui::accesskit::Role::Slider).any(|n| n
            .accesskit_node()
            .label()
            .as_deref()
            == Some("k")),
        "a slider for k"
    );
    // A state name is never offered: x3 is not one, but a typo of a function is no name.
    let field = h.get_by_label("f[x1]");
    field.focus();
    field.type_text(" + sin");
    h.run_steps(5);
    assert!(h.state().editor.error.is_some());
    assert_eq!(h.query_all_by_label_contains("as a parameter").count(), 0);
}

#[test]
fn t_end_typed_in_the_solver_settings_runs_the_pairs_and_is_saved() {
    let mut h = tall_harness();
    assert_eq!(h.state().editor.t_end, 3.0);
    type_into(&mut h, "t_end", "7");
    h.run_steps(4);
    let pg = h.state();
    let last = |p: &Playground| *p.model.pair().unwrap().x.t.last().unwrap();
    assert!((last(pg) - 7.0).abs() < 1e-9, "{}", last(pg));
    let toml = pg.editor.to_scenario().unwrap().to_toml();
    assert!(toml.contains("t_end = 7.0"), "{toml}");
    // A new pair runs to the new t_end too.
    h.get_by_label("Add pair").click();
    h.run_steps(2);
    assert_eq!(h.state().model.pairs.list.len(), 2);
    assert!((last(h.state()) - 7.0).abs() < 1e-9);
    // The integrator and the sliding mode are edits too, written to [simulation].
    h.get_by_label("integrator").click();
    h.run_steps(2);
    h.get_by_label("DOPRI5").click();
    h.run_steps(5);
    let sc = &h.state().model.system.as_ref().unwrap().scenario;
    assert!(
        sc.to_toml().contains("integrator = \"dopri5\""),
        "{}",
        sc.to_toml()
    );
    // Undone: back to DOP853, then to t_end = 3.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    assert_eq!(h.state().editor.t_end, 3.0);
    assert!((last(h.state()) - 3.0).abs() < 1e-9);
}

#[test]
fn question_mark_opens_a_sheet_of_every_shortcut() {
    let mut h = harness();
    assert!(h.query_by_label("Keyboard shortcuts").is_none());
    h.key_press(egui::Key::Questionmark);
    h.run_steps(2);
    h.get_by_label("Keyboard shortcuts");
    for s in SHORTCUTS {
        let keys = h.ctx.format_shortcut(&s.keys);
        assert!(
            h.query_by_label(&keys).is_some(),
            "{keys} is not on the sheet"
        );
        assert!(
            h.query_by_label(s.what).is_some(),
            "{} is not on the sheet",
            s.what
        );
    }
    h.key_press(egui::Key::Questionmark);
    h.run_steps(2);
    assert!(h.query_by_label("Keyboard shortcuts").is_none());
    // A `?` typed in a field is text, not the sheet.
    let field = h.get_by_label("name");
    field.focus();
    field.type_text("?");
    h.key_press(egui::Key::Questionmark);
    h.run_steps(2);
    assert!(h.query_by_label("Keyboard shortcuts").is_none());
}

#[test]
fn key_controls_say_what_they_do_on_hover() {
    let mut h = tall_harness();
    for (control, tooltip) in [
        ("Save scenario", "save the scenario as TOML"),
        ("Share link", "opens this scenario"),
        ("f[x1]", "an expression in the states"),
        ("integrator", "Runge–Kutta pair"),
        ("states", "the state names"),
        ("t_end", "final time of every pair"),
        ("norm", "matrix measure"),
        ("μ heatmap", "Alt+1"),
    ] {
        h.get_by_label(control).hover();
        h.run_steps(8);
        assert!(
            h.query_by_label_contains(tooltip).is_some(),
            "hovering {control} shows no \"{tooltip}\""
        );
    }
}

/// The labels on screen that spell in ASCII what the report writes as a symbol.
fn ascii_spellings(h: &egui_kittest::Harness<'static, Playground>) -> Vec<String> {
    // c̄ stays `c_bar` on screen: egui draws a combining macron as nothing at all, which
    // would make c̄ read as c (the rate proved), so `plain` and the labels spell it out.
    const ASCII: [&str; 6] = ["S+", "S-", "grad H", "μinf", "Sigma", ")^T"];
    h.query_all_by(|n| {
        n.label()
            .is_some_and(|l| ASCII.iter().any(|a| l.contains(a)))
    })
    .filter_map(|n| n.accesskit_node().label())
    .collect()
}

#[test]
fn the_views_write_symbols_not_their_ascii_spellings() {
    let mut h = harness();
    let mut found = Vec::new();
    for norm in [
        contraction_lab::core::model::measure::NormKind::One,
        contraction_lab::core::model::measure::NormKind::Inf,
    ] {
        h.state_mut().editor.norm = norm;
        h.state_mut().rebuild();
        h.run_steps(3);
        for tab in Tab::PLOTS {
            h.state_mut().tab = tab;
            h.run_steps(2);
            h.hover_at(egui::pos2(650.0, 400.0));
            h.run_steps(2);
            found.extend(ascii_spellings(&h));
        }
    }
    assert!(found.is_empty(), "ASCII spellings on screen: {found:?}");
    // What the check looks for is on screen in its symbols.
    assert!(h.query_all_by_label_contains("S⁺").count() > 0);
    assert!(h.query_all_by_label_contains("μ∞").count() > 0);
}

#[test]
fn an_empty_c_d_box_is_reported_beside_its_fields() {
    let mut h = harness();
    h.state_mut().editor.region[1] = Some([7.0, 7.0]);
    h.state_mut().rebuild();
    h.run_steps(2);
    let error = h.get_by_label_contains("is empty: need lo < hi").rect();
    let heading = h.get_by_label("C_d box and view").rect();
    let x2 = h
        .get_by_role_and_label(egui::accesskit::Role::CheckBox, "x2")
        .rect();
    assert!(error.top() > heading.top(), "{error:?} above {heading:?}");
    assert!(
        error.top() - x2.bottom() < 30.0,
        "the error {error:?} is far from the C_d field {x2:?}"
    );
    // Said once, not also at the top of the editor.
    assert_eq!(h.query_all_by_label_contains("is empty").count(), 1);
}

#[test]
fn a_session_saved_before_the_solver_settings_still_loads() {
    let mut h = harness_of(app_from(None, None).playground);
    type_into(&mut h, "f[x1]", "-3*x1 + x2");
    h.run_steps(5);
    let mut storage = MemoryStorage::default();
    let mut app = app_from(None, None);
    app.playground = h.into_state();
    eframe::App::save(&mut app, &mut storage);
    let key = contraction_lab::ui::app::STORAGE_KEY;
    let ron = storage.0[key].clone();
    // The fields this change added, taken out: t_end and show_formulas of the editor.
    let at = ron.find("show_formulas:").expect("the editor's new field");
    let t_end = ron[..at]
        .rfind("t_end:")
        .expect("the editor's t_end before it");
    let after = at + ron[at..].find(',').unwrap() + 1;
    let old = format!("{}{}", &ron[..t_end], &ron[after..]);
    assert!(!old.contains("show_formulas"));
    storage.0.insert(key.to_string(), old);
    let back = app_from(Some(&storage), None).playground;
    let sys = back.model.system.as_ref().expect("restored");
    assert_eq!(sys.scenario.f[0], "-3*x1 + x2");
    assert!(back.editor.show_formulas);
    assert_eq!(back.editor.t_end, 3.0);
}
