//! The frame: the editor on the left, the views in the centre (tabs or a 2×2 grid), the
//! pairs below, the menu bar, keyboard shortcuts and the theme.

use super::actions::SaveTo;
use super::{FigureFormat, Playground, Tab};
use crate::core::model::scenario::Scenario;
use crate::ui::views::{design, editor, pairs};
use crate::ui::{Platform, figure, plain, shortcuts, working};

/// How often the busy marks move while only workers compute (s).
const BUSY_TICK_SECS: f64 = 0.25;

/// Theme switch (System follows the OS), with labels the default font can draw; it reads
/// "theme: System Light Dark" in a left-to-right layout and in a right-to-left one.
pub(super) fn theme_ui(ui: &mut egui::Ui) {
    let mut pref = ui.ctx().options(|o| o.theme_preference);
    let before = pref;
    let rtl = ui.layout().main_dir() == egui::Direction::RightToLeft;
    if !rtl {
        ui.label("theme:");
    }
    let mut choices = [
        (egui::ThemePreference::System, "System"),
        (egui::ThemePreference::Light, "Light"),
        (egui::ThemePreference::Dark, "Dark"),
    ];
    if rtl {
        choices.reverse();
    }
    for (value, text) in choices {
        ui.selectable_value(&mut pref, value, text)
            .on_hover_text(match value {
                egui::ThemePreference::System => "follow the system's light or dark theme",
                egui::ThemePreference::Light => "the light theme",
                egui::ThemePreference::Dark => "the dark theme",
            });
    }
    if rtl {
        ui.label("theme:");
    }
    if pref != before {
        ui.ctx().set_theme(pref);
    }
}

impl Playground {
    /// Draws the whole playground: editor on the left, views in the centre.
    pub fn ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        crate::ui::text::install_fonts(ui.ctx());
        // What the host delivered first, so that a scenario it opened is analysed from
        // this frame on.
        self.host_events(platform);
        self.poll(platform);
        self.shortcuts_ui(ui, platform);
        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui, platform));
        self.status_bar_ui(ui);
        self.pairs_panel_ui(ui, platform);
        self.editor_panel_ui(ui);
        let held = ui.input(|i| i.pointer.any_down());
        self.preview_edit(platform, held);
        self.side_panel_ui(ui, platform);
        self.central_ui(ui);
        self.publish(platform);
        if self.busy() {
            // While only workers compute and their replies wake the page, frames would
            // only animate the busy marks: a few a second do (with a software rasterizer
            // each painted frame is slow, and would delay the reply's frame).
            if self.waiting_on_workers_only() && platform.wakes_on_reply() {
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_secs_f64(BUSY_TICK_SECS));
            } else {
                ui.ctx().request_repaint();
            }
        }
    }

    /// What the host delivered since the last frame: a picked file, a save's outcome; and the window title of the system on screen.
    fn host_events(&mut self, platform: &dyn Platform) {
        if let Some((name, text)) = platform.take_picked() {
            self.open_text(&name, &text);
        }
        if let Some(outcome) = platform.take_saved() {
            self.model.status = match outcome {
                Ok(path) => format!("saved {path}"),
                Err(e) => e,
            };
        }
        if let Some(sys) = &self.model.system
            && self.model.title != sys.scenario.name
        {
            self.model.title = sys.scenario.name.clone();
            platform.show_title(&format!("{} — contraction-lab", self.model.title));
        }
    }

    /// Progress, the map's size and time, and the status line.
    fn status_bar_ui(&self, ui: &mut egui::Ui) {
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.horizontal(|ui| {
                if self.busy() {
                    working(ui);
                    match self.progress() {
                        Some(p) => ui.label(format!("computing… {:.0}%", 100.0 * p)),
                        None => ui.label("computing…"),
                    };
                }
                if let Some(a) = &self.model.analysis {
                    ui.label(format!(
                        "{}×{} map in {:.1} ms · S⁺ covers {:.1}% of the window",
                        a.mu_open.nx,
                        a.mu_open.ny,
                        a.map_secs * 1e3,
                        100.0 * a.fraction_s_plus
                    ));
                }
                ui.separator();
                ui.label(plain(&self.model.status));
            });
        });
    }

    /// The trajectory pairs (bottom panel).
    fn pairs_panel_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        egui::Panel::bottom("pairs")
            .resizable(true)
            .default_size(150.0)
            .show(ui, |ui| {
                let settings = pairs::PairSettings {
                    t_end: &mut self.editor.t_end,
                    offset: &mut self.pair_offset,
                };
                match self.pairs.ui(ui, &self.model, settings) {
                    // The final time is the editor's (the solver's t_end): an edit, adopted
                    // after the pause, which simulates the pairs again.
                    Some(pairs::PairAction::Rerun) => {
                        self.model.edit.retimed(ui.input(|i| i.time));
                    }
                    Some(action) => self.pair_action(action, platform),
                    None => {}
                }
            });
    }

    /// The system editor (left panel).
    fn editor_panel_ui(&mut self, ui: &mut egui::Ui) {
        // Never more than 45% of the window, whatever a field holds.
        let widest = (0.45 * ui.available_width()).max(200.0);
        egui::Panel::left("editor")
            .resizable(true)
            .default_size(340.0_f32.min(widest))
            .max_size(widest)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let change = self.editor.ui(ui, &self.model);
                    let now = ui.input(|i| i.time);
                    match change {
                        editor::Change::None => {}
                        editor::Change::CBar(c) => self.set_c_bar(c),
                        editor::Change::Now => {
                            self.model.edit.stop_waiting();
                            self.rebuild();
                        }
                        // Adopted after a pause in typing (or on Enter), so that half-typed
                        // input never becomes the system.
                        editor::Change::System => self.model.edit.edited(now),
                    }
                    self.adopt_edit_after_pause(ui, now);
                });
            });
    }

    /// The conditions and the design assistant (right panel).
    fn side_panel_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        egui::Panel::right("conditions")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    if let Some(jump) = self.conditions.ui(ui, &self.model) {
                        self.heatmap.jump_to(jump);
                        self.tab = Tab::Heatmap;
                    }
                    ui.separator();
                    if let Some(action) = self.design.ui(ui, &self.model) {
                        self.design_action(action, platform);
                        self.tab = Tab::Heatmap;
                    }
                });
            });
    }

    /// The tab bar and the selected view.
    fn central_ui(&mut self, ui: &mut egui::Ui) {
        egui::CentralPanel::default().show(ui, |ui| {
            ui.horizontal(|ui| {
                for (tab, command) in Tab::PLOTS.into_iter().zip([
                    shortcuts::Command::Heatmap,
                    shortcuts::Command::Phase,
                    shortcuts::Command::Decay,
                    shortcuts::Command::Time,
                ]) {
                    ui.selectable_value(&mut self.tab, tab, tab.label())
                        .on_hover_text(shortcuts::hint(ui.ctx(), tab.title(), command));
                }
                ui.selectable_value(&mut self.tab, Tab::Params, Tab::Params.label())
                    .on_hover_text(Tab::Params.title());
            });
            ui.separator();
            self.model.view_size = Some(ui.available_size());
            self.view_ui(ui, self.tab);
        });
    }

    /// Draws one view filling the available space (used by the tabs and the headless renderer).
    pub fn view_ui(&mut self, ui: &mut egui::Ui, tab: Tab) {
        crate::ui::text::install_fonts(ui.ctx());
        match tab {
            Tab::Heatmap => {
                let wants = self.heatmap.ui(ui, &self.model);
                self.heatmap_wants(wants);
            }
            Tab::Phase => {
                if let Some(click) = self.phase.ui(ui, &self.model) {
                    let y0: Vec<f64> = click
                        .iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let (ax, ay) = self
                                .model
                                .analysis
                                .as_ref()
                                .map_or((0, 1), |a| (a.slice.ax, a.slice.ay));
                            if i == ax {
                                v + self.pair_offset[0]
                            } else if i == ay {
                                v + self.pair_offset[1]
                            } else {
                                *v
                            }
                        })
                        .collect();
                    self.add_clicked_pair(&click, &y0);
                }
            }
            Tab::Decay => self.decay.ui(ui, &self.model),
            Tab::Conditions => {
                let _ = self.conditions.ui(ui, &self.model);
            }
            Tab::Time => self.time.ui(ui, &self.model),
            Tab::Params => {
                if let Some(to) = self.params.ui(ui, &self.model) {
                    self.move_nominal(to);
                }
            }
        }
    }

    /// Draws one view as a figure: its plot without controls or readouts, titled with the
    /// scenario and what the view shows (the export's and the headless renderer's content).
    pub fn figure_ui(&mut self, ui: &mut egui::Ui, tab: Tab, title: &str) {
        let name = self
            .model
            .system
            .as_ref()
            .map_or(String::new(), |s| s.scenario.name.clone());
        ui.heading(plain(&format!("{name} — {title}")));
        match tab {
            Tab::Heatmap => {
                let wants = self.heatmap.figure(ui, &self.model);
                self.heatmap_wants(wants);
            }
            Tab::Phase => self.phase.figure(ui, &self.model),
            Tab::Decay => self.decay.figure(ui, &self.model),
            Tab::Conditions => {
                let _ = self.conditions.ui(ui, &self.model);
            }
            Tab::Time => self.time.figure(ui, &self.model),
            Tab::Params => self.params.figure(ui, &self.model),
        }
    }

    /// A view drawn as a figure in a fresh context of `size_pts` points (the views' cached
    /// textures belong to one context, so they are dropped before and after).
    pub fn figure(
        &mut self,
        tab: Tab,
        size_pts: egui::Vec2,
        pixels_per_point: f32,
    ) -> figure::Figure {
        self.figure_titled(tab, tab.title(), size_pts, pixels_per_point)
    }

    /// [`Self::figure`] with a title of its own.
    pub fn figure_titled(
        &mut self,
        tab: Tab,
        title: &str,
        size_pts: egui::Vec2,
        pixels_per_point: f32,
    ) -> figure::Figure {
        self.forget_textures();
        let fig = figure::Figure::draw(size_pts, pixels_per_point, |ui| {
            egui::CentralPanel::default().show(ui, |ui| self.figure_ui(ui, tab, title));
        });
        self.forget_textures();
        fig
    }

    /// The menu bar. Its buttons wrap onto a second row in a narrow window, and the title
    /// and theme switch sit at the right end where the row has room for them (their width
    /// of the last frame), else on a row of their own, never drawn over the buttons.
    pub(super) fn menu_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        ui.horizontal_wrapped(|ui| {
            let ctx = ui.ctx().clone();
            ui.menu_button("Presets", |ui| self.presets_ui(ui))
                .response
                .on_hover_text("open one of the shipped scenarios");
            self.open_ui(ui, platform);
            if ui
                .button("Save scenario")
                .on_hover_text(shortcuts::hint(
                    &ctx,
                    "save the scenario as TOML, back to its file where it has one",
                    shortcuts::Command::Save,
                ))
                .clicked()
            {
                self.save(platform, SaveTo::TheFile);
            }
            if ui
                .button("Save as…")
                .on_hover_text("save the scenario as TOML under a name you choose")
                .clicked()
            {
                self.save(platform, SaveTo::Choose);
            }
            ui.menu_button("Export", |ui| self.export_menu_ui(ui, platform))
                .response
                .on_hover_text("figures, the design report and the controller's code");
            self.undo_redo_ui(ui);
            if ui
                .button("Share link")
                .on_hover_text("a link to this page that opens this scenario (the web build)")
                .clicked()
            {
                self.share(platform);
            }
            if ui
                .button("Shortcuts")
                .on_hover_text(shortcuts::hint(
                    &ctx,
                    "the keyboard shortcuts",
                    shortcuts::Command::Sheet,
                ))
                .clicked()
            {
                shortcuts::toggle_sheet(&ctx);
            }
            let id = ui.scope_id().with("title and theme width");
            let needed = ui.data(|d| d.get_temp::<f32>(id)).unwrap_or(0.0);
            let width = if ui.available_width() >= needed {
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    theme_ui(ui);
                    ui.label(egui::RichText::new("contraction-lab").strong());
                    ui.min_rect().width()
                })
                .inner
            } else {
                ui.end_row();
                ui.horizontal(|ui| {
                    ui.label(egui::RichText::new("contraction-lab").strong());
                    theme_ui(ui);
                    ui.min_rect().width()
                })
                .inner
            };
            ui.data_mut(|d| d.insert_temp(id, width));
        });
    }

    /// The shipped scenarios.
    fn presets_ui(&mut self, ui: &mut egui::Ui) {
        for (stem, text) in crate::core::model::shipped::SHIPPED {
            if let Ok(sc) = Scenario::from_toml(text)
                && ui
                    .button(format!("{} ({stem})", sc.name))
                    .on_hover_text(plain(&sc.description))
                    .clicked()
            {
                self.load(&sc);
                ui.close();
            }
        }
    }

    /// Open… (a dialog where there is one) and the typed path.
    fn open_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        if ui
            .button("Open…")
            .on_hover_text("open a scenario file (TOML)")
            .clicked()
            && !platform.pick_scenario()
        {
            self.model.status = "type a path in the field and press Open".into();
        }
        if ui
            .add(
                egui::TextEdit::singleline(&mut self.open_path)
                    .desired_width(140.0)
                    .hint_text("scenario.toml"),
            )
            .on_hover_text("the path of a scenario file; Enter opens it")
            .lost_focus()
            && ui.input(|i| i.key_pressed(egui::Key::Enter))
            || ui
                .small_button("Open")
                .on_hover_text("open the scenario file at this path")
                .clicked()
        {
            match platform.read_scenario(&self.open_path) {
                Ok(text) => {
                    let name = self.open_path.trim().to_string();
                    self.open_text(&name, &text);
                    if self.model.status.starts_with("opened") {
                        self.scenario_path = Some(name);
                    }
                }
                Err(e) => self.model.status = e,
            }
        }
        if ui
            .small_button("Save")
            .on_hover_text(
                "save the scenario at this path (a folder: into it, named after the scenario); \
                 saves and exports without a file dialog go to this folder too",
            )
            .clicked()
        {
            if self.open_path.trim().is_empty() {
                self.model.status = "type a file or folder path in the field to save there".into();
            } else {
                self.save(platform, SaveTo::TypedPath);
            }
        }
    }

    /// Figures, the design report and the controllers.
    fn export_menu_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        ui.label("the current view as a figure (no controls), named after the scenario");
        let ctx = ui.ctx().clone();
        let png = format!(
            "PNG ({})",
            shortcuts::keys(&ctx, shortcuts::Command::ExportPng)
        );
        let svg = format!(
            "SVG ({})",
            shortcuts::keys(&ctx, shortcuts::Command::ExportSvg)
        );
        if ui
            .button(png)
            .on_hover_text("the current view as a PNG image")
            .clicked()
        {
            self.export(platform, FigureFormat::Png);
            ui.close();
        }
        if ui
            .button(svg)
            .on_hover_text("the current view as an SVG drawing")
            .clicked()
        {
            self.export(platform, FigureFormat::Svg);
            ui.close();
        }
        ui.separator();
        if ui
            .button("design report (HTML)")
            .on_hover_text(
                "one self-contained file: system, conditions, certificate, figures, margins, code",
            )
            .clicked()
        {
            self.export_report(platform);
            ui.close();
        }
        ui.separator();
        ui.label("the switched law u(x) as a self-contained controller");
        let mut regularised = self.controller_eps.is_some();
        ui.horizontal(|ui| {
            ui.checkbox(&mut regularised, "regularised, ε =")
                .on_hover_text(
                    "the exported law blends u⁺ and u⁻ across |H| < ε instead of switching",
                );
            let mut eps = self.controller_eps.unwrap_or(0.1);
            ui.add_enabled(
                regularised,
                egui::DragValue::new(&mut eps).speed(0.01).range(1e-9..=1e9),
            )
            .on_hover_text("the half-width ε of the blend");
            self.controller_eps = regularised.then_some(eps);
        });
        for lang in crate::core::design::codegen::Lang::ALL {
            let label = match lang {
                crate::core::design::codegen::Lang::C => "controller in C99",
                crate::core::design::codegen::Lang::Python => "controller in Python",
                crate::core::design::codegen::Lang::Rust => "controller in Rust",
            };
            if ui
                .button(label)
                .on_hover_text("the switched law u(x) as source code with no dependencies")
                .clicked()
            {
                self.export_controller(platform, lang);
                ui.close();
            }
        }
    }

    /// Undo and Redo, enabled when there is something to undo or redo.
    fn undo_redo_ui(&mut self, ui: &mut egui::Ui) {
        let can_undo = self.model.history.can_undo(&self.editor);
        if ui
            .add_enabled(can_undo, egui::Button::new("Undo"))
            .on_hover_text(shortcuts::hint(
                ui.ctx(),
                "undo the last edit",
                shortcuts::Command::Undo,
            ))
            .clicked()
        {
            self.undo();
        }
        if ui
            .add_enabled(self.model.history.can_redo(), egui::Button::new("Redo"))
            .on_hover_text(shortcuts::hint(
                ui.ctx(),
                "redo the edit undone last",
                shortcuts::Command::Redo,
            ))
            .clicked()
        {
            self.redo();
        }
    }

    /// The keys of [`shortcuts::SHORTCUTS`] pressed this frame, carried out; and the sheet
    /// that lists them, while open.
    pub(super) fn shortcuts_ui(&mut self, ui: &egui::Ui, platform: &dyn Platform) {
        for command in shortcuts::pressed(ui.ctx()) {
            self.command(command, ui.ctx(), platform);
        }
        shortcuts::sheet_ui(ui.ctx());
    }

    /// Carries out a shortcut's command.
    fn command(
        &mut self,
        command: shortcuts::Command,
        ctx: &egui::Context,
        platform: &dyn Platform,
    ) {
        use shortcuts::Command as C;
        match command {
            C::Undo => self.undo(),
            C::Redo => self.redo(),
            C::Save => self.save(platform, SaveTo::TheFile),
            C::ExportPng => self.export(platform, FigureFormat::Png),
            C::ExportSvg => self.export(platform, FigureFormat::Svg),
            C::Heatmap => self.tab = Tab::Heatmap,
            C::Phase => self.tab = Tab::Phase,
            C::Decay => self.tab = Tab::Decay,
            C::Time => self.tab = Tab::Time,
            C::Synthesize => {
                if self.model.design.synthesis_job.is_none() {
                    self.design_action(design::DesignAction::Synthesize, platform);
                }
            }
            C::Certify => {
                if self.model.design.certifier.is_none() {
                    self.design_action(design::DesignAction::Certify, platform);
                }
            }
            C::WorstHidden => self.heatmap.worst_hidden = !self.heatmap.worst_hidden,
            C::Sheet => shortcuts::toggle_sheet(ctx),
        }
    }
}
