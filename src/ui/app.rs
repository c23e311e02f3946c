//! The eframe application: the playground plus persistence.

use super::{Platform, Playground};

/// The desktop/web app.
pub struct App {
    /// The playground (persisted).
    pub playground: Playground,
    platform: Box<dyn Platform>,
    /// What was on screen at the last save: the system generation and the tab.
    saved: Option<(u64, super::Tab)>,
}

/// Storage key of the persisted playground.
pub const STORAGE_KEY: &str = "contraction-lab";

impl App {
    /// Restores the last session if there is one; `link` (the TOML text a shared URL's
    /// `#scenario=` or `#preset=` names) takes precedence, even when it is broken (see
    /// [`Playground::from_link`]).
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        platform: Box<dyn Platform>,
        link: Option<String>,
    ) -> Self {
        let playground = match link {
            Some(text) => Playground::from_link(&text),
            None => match cc
                .storage
                .and_then(|s| eframe::get_value::<Playground>(s, STORAGE_KEY))
            {
                Some(p) => Playground::restored(p),
                None => Playground::default(),
            },
        };
        Self {
            playground,
            platform,
            saved: None,
        }
    }
}

impl App {
    fn on_screen(&self) -> (u64, super::Tab) {
        (self.playground.model.system_generation, self.playground.tab)
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.playground.ui(ui, self.platform.as_ref());
        // eframe saves only in a frame: one comes after the interval if the edit on screen
        // has not been saved yet (an idle page paints none).
        if self.saved != Some(self.on_screen()) {
            ui.ctx().request_repaint_after(
                self.platform.auto_save_interval() + std::time::Duration::from_millis(100),
            );
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, STORAGE_KEY, &self.playground);
        self.saved = Some(self.on_screen());
    }

    fn auto_save_interval(&self) -> std::time::Duration {
        self.platform.auto_save_interval()
    }
}
