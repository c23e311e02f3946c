//! The playground: [`Playground`] holds every view's persistent settings and the live
//! [`Model`]; the files here are what it does with them, one concern each.
//!
//! - `model` — [`Model`] (the system on screen, its analysis, pairs and running jobs),
//!   [`Preview`], [`DesignState`]: what the views read;
//! - `pending` — [`PendingEdit`]: an edit waiting for the typing pause, its GPU preview
//!   and the analysis asked ahead of it on the web's workers;
//! - `adopt` — where a pending edit is adopted: `rebuild` (the edit becomes the system,
//!   bumping the generation every result is tagged with), the pause, a new c̄;
//! - `poll` — the per-frame loop that advances the background work;
//! - `actions` — what the user asks for (pairs, design, files, undo) and what the views
//!   return, carried out;
//! - `layout` — the frame: panels, tabs, menus and shortcuts;
//! - `sweep` — the parameter plane of the system on screen, and a click that moves the
//!   nominal values;
//! - `truth` — what every panel shows, published through [`Platform::report`](crate::ui::Platform::report).
//!
//! The views ([`crate::ui::views`]) read the model and return actions; the playground
//! imports them, never the other way round.

mod actions;
mod adopt;
mod layout;
mod model;
mod pending;
mod poll;
mod sweep;
mod truth;

#[cfg(test)]
mod tests;

pub use model::{DesignState, Model, Preview, SweepMap};
pub use pending::{EDIT_PAUSE_SECS, PendingEdit};

use super::views::{conditions, decay, design, editor, heatmap, pairs, params, phase, timeplot};
use crate::core::model::scenario::Scenario;

/// The status line while the editor holds an error.
const EDIT_ERROR: &str = "the last edit has an error; the views show the last good system";

/// The status line when a shared link's scenario does not read or compile.
const LINK_ERROR: &str = "the shared link's scenario has an error; the views show Example 1";

/// The playground: editor, views and the background work behind them.
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct Playground {
    /// The system editor panel.
    pub editor: editor::SystemEditor,
    /// The μ heatmap.
    pub heatmap: heatmap::HeatmapView,
    /// The phase portrait.
    pub phase: phase::PhaseView,
    /// The decay plot.
    pub decay: decay::DecayView,
    /// The conditions panel.
    pub conditions: conditions::ConditionsView,
    /// The design assistant panel.
    pub design: design::DesignView,
    /// The trajectory pairs panel.
    pub pairs: pairs::PairsView,
    /// The time plots of the selected pair.
    pub time: timeplot::TimeView,
    /// The parameter plane.
    pub params: params::ParamsView,
    /// Where the scenario came from on disk (Ctrl+S writes it back there).
    pub scenario_path: Option<String>,
    /// Exported controllers use the regularised law with this ε (None: the switch).
    pub controller_eps: Option<f64>,
    /// Offset of y0 from the clicked x0.
    pub pair_offset: [f64; 2],
    /// Which central view is shown in the single-view layout.
    pub tab: Tab,
    /// Path typed in the Open field (native).
    pub open_path: String,
    /// The live state (rebuilt on load).
    #[serde(skip)]
    pub model: Model,
}

/// Central views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Tab {
    /// μ heatmap
    Heatmap,
    /// Phase portrait
    Phase,
    /// Decay plot
    Decay,
    /// Conditions
    Conditions,
    /// x(t), u(t), H(t) of the selected pair
    Time,
    /// The parameter plane
    Params,
}

impl Tab {
    /// The plot views, in tab order.
    pub const PLOTS: [Tab; 4] = [Tab::Heatmap, Tab::Phase, Tab::Decay, Tab::Time];

    /// The tab's label.
    pub fn label(self) -> &'static str {
        match self {
            Tab::Heatmap => "μ heatmap",
            Tab::Phase => "Phase portrait",
            Tab::Decay => "Decay |x−y|",
            Tab::Conditions => "Conditions",
            Tab::Time => "x(t), u(t), H(t)",
            Tab::Params => "Parameters",
        }
    }

    /// The file-name stem of the view.
    pub fn stem(self) -> &'static str {
        match self {
            Tab::Heatmap => "heatmap",
            Tab::Phase => "phase",
            Tab::Decay => "decay",
            Tab::Conditions => "conditions",
            Tab::Time => "time",
            Tab::Params => "params",
        }
    }

    /// What the view shows, as a figure's title.
    pub fn title(self) -> &'static str {
        match self {
            Tab::Heatmap => "matrix measure of the Jacobian with S⁺, S⁻, Σ and C_d",
            Tab::Phase => "phase portrait with the trajectory pairs",
            Tab::Decay => "incremental stability: |x(t) − y(t)| against K e^(−ct)|x₀ − y₀|",
            Tab::Conditions => "the conditions of Theorem 3 on C_d",
            Tab::Time => "x(t), u(t) and H(t) of the selected pair",
            Tab::Params => {
                "the parameter plane: conditions 1–3 proved (green, shaded by rate), refuted (red) or undecided (grey) per cell"
            }
        }
    }
}

/// A figure's file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    /// Raster.
    Png,
    /// Vector.
    Svg,
}

impl Default for Playground {
    fn default() -> Self {
        let sc = crate::core::model::shipped::shipped("example1");
        Self::with_scenario(&sc)
    }
}

impl Playground {
    /// A playground showing a scenario.
    pub fn with_scenario(sc: &Scenario) -> Self {
        let mut p = Self {
            editor: editor::SystemEditor::from_scenario(sc),
            heatmap: heatmap::HeatmapView::default(),
            phase: phase::PhaseView::default(),
            decay: decay::DecayView::default(),
            conditions: conditions::ConditionsView::default(),
            design: design::DesignView::default(),
            pairs: pairs::PairsView::default(),
            time: timeplot::TimeView::default(),
            params: params::ParamsView::default(),
            scenario_path: None,
            controller_eps: None,
            pair_offset: [1.0, 1.0],
            tab: Tab::Heatmap,
            open_path: String::new(),
            model: Model::default(),
        };
        // Compiles the system, requests its analysis and simulates its first pair.
        p.rebuild();
        p
    }

    /// A playground opened from a shared link's scenario text. A link that does not compile
    /// still opens a usable page: Example 1 is the system on screen (there is no earlier
    /// good one to keep), the link's scenario is in the editor with its error where its TOML
    /// reads, and the status line says what was wrong.
    pub fn from_link(text: &str) -> Self {
        if let Some(why) = crate::core::model::link::damaged(text) {
            let mut p = Self::default();
            p.model.status = format!("{LINK_ERROR}: {why}");
            return p;
        }
        let sc = match Scenario::from_toml(text) {
            Ok(sc) => sc,
            Err(e) => {
                let mut p = Self::default();
                p.model.status = format!("{LINK_ERROR}: {e}");
                return p;
            }
        };
        let p = Self::with_scenario(&sc);
        if p.model.system.is_some() {
            return p;
        }
        // Example 1's system and views, the link's editor.
        let mut p = Self {
            editor: editor::SystemEditor::from_scenario(&sc),
            ..Self::default()
        };
        // Refused: the error goes on its field and Example 1 stays the system.
        p.rebuild();
        let why = p
            .editor
            .error
            .as_ref()
            .map_or(String::new(), |e| format!(": {}", e.message));
        p.model.status = format!("{LINK_ERROR}{why}");
        p
    }

    /// A playground deserialised from a saved session: its live state is whatever the
    /// deserialiser filled in (the default scenario's), so it is dropped and the restored
    /// editor is compiled, analysed and simulated afresh; a session that no longer compiles
    /// falls back to the default scenario.
    pub fn restored(mut self) -> Self {
        self.model = Model::default();
        self.rebuild();
        if self.model.system.is_none() {
            return Self::default();
        }
        self
    }

    /// Drops the views' cached textures, for a new egui context.
    pub fn forget_textures(&mut self) {
        self.heatmap.forget_textures();
    }
}
