//! The eframe application: the playground plus persistence.

use super::{Platform, Playground};

/// The desktop/web app.
pub struct App {
    /// The playground (persisted).
    pub playground: Playground,
    platform: Box<dyn Platform>,
}

/// Storage key of the persisted playground.
pub const STORAGE_KEY: &str = "contraction-lab";

impl App {
    /// Restores the last session if there is one; `initial` (e.g. a scenario from a shared
    /// URL) takes precedence.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        platform: Box<dyn Platform>,
        initial: Option<crate::core::model::scenario::Scenario>,
    ) -> Self {
        let restored = match &initial {
            Some(_) => None,
            None => cc
                .storage
                .and_then(|s| eframe::get_value::<Playground>(s, STORAGE_KEY)),
        };
        let playground = match (restored, &initial) {
            (_, Some(sc)) => Playground::with_scenario(sc),
            (Some(p), None) => Playground::restored(p),
            (None, None) => Playground::default(),
        };
        Self {
            playground,
            platform,
        }
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.playground.ui(ui, self.platform.as_ref());
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, STORAGE_KEY, &self.playground);
    }
}
