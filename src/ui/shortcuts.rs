//! The keyboard shortcuts: one table, [`SHORTCUTS`], that the key handling reads
//! ([`pressed`]), the buttons' tooltips name ([`keys`]) and the sheet lists ([`sheet_ui`],
//! opened with `?`), so that none of them can name a shortcut the others do not.

use egui::{Key, KeyboardShortcut, Modifiers};

/// What a shortcut asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Undo the last adopted edit.
    Undo,
    /// Redo what was undone.
    Redo,
    /// Save the scenario.
    Save,
    /// Export the view as SVG.
    ExportSvg,
    /// Export the view as PNG.
    ExportPng,
    /// The μ heatmap tab.
    Heatmap,
    /// The phase portrait tab.
    Phase,
    /// The decay tab.
    Decay,
    /// The time plots tab.
    Time,
    /// Synthesise u⁺.
    Synthesize,
    /// Run the certificate.
    Certify,
    /// The heatmap's worst over the hidden states, on or off.
    WorstHidden,
    /// This sheet.
    Sheet,
}

/// One shortcut: its keys, its command and what it does, in words.
#[derive(Debug, Clone, Copy)]
pub struct Shortcut {
    /// The keys.
    pub keys: KeyboardShortcut,
    /// The command.
    pub command: Command,
    /// What it does.
    pub what: &'static str,
}

const fn shortcut(
    modifiers: Modifiers,
    key: Key,
    command: Command,
    what: &'static str,
) -> Shortcut {
    Shortcut {
        keys: KeyboardShortcut::new(modifiers, key),
        command,
        what,
    }
}

const COMMAND_SHIFT: Modifiers = Modifiers {
    shift: true,
    ..Modifiers::COMMAND
};

/// Every shortcut of the app. Matched in this order, and egui ignores an extra Shift or Alt,
/// so a shortcut with Shift comes before the same one without.
pub const SHORTCUTS: &[Shortcut] = &[
    shortcut(
        COMMAND_SHIFT,
        Key::Z,
        Command::Redo,
        "redo the edit undone last",
    ),
    shortcut(
        Modifiers::COMMAND,
        Key::Z,
        Command::Undo,
        "undo the last edit",
    ),
    shortcut(
        COMMAND_SHIFT,
        Key::E,
        Command::ExportSvg,
        "export the current view as SVG",
    ),
    shortcut(
        Modifiers::COMMAND,
        Key::E,
        Command::ExportPng,
        "export the current view as PNG",
    ),
    shortcut(
        Modifiers::COMMAND,
        Key::S,
        Command::Save,
        "save the scenario (back to its file where it has one)",
    ),
    shortcut(
        Modifiers::ALT,
        Key::Num1,
        Command::Heatmap,
        "show the μ heatmap",
    ),
    shortcut(
        Modifiers::ALT,
        Key::Num2,
        Command::Phase,
        "show the phase portrait",
    ),
    shortcut(
        Modifiers::ALT,
        Key::Num3,
        Command::Decay,
        "show the decay |x − y|",
    ),
    shortcut(
        Modifiers::ALT,
        Key::Num4,
        Command::Time,
        "show x(t), u(t), H(t)",
    ),
    shortcut(Modifiers::ALT, Key::S, Command::Synthesize, "synthesise u⁺"),
    shortcut(
        Modifiers::ALT,
        Key::C,
        Command::Certify,
        "certify the conditions on C_d",
    ),
    shortcut(
        Modifiers::ALT,
        Key::W,
        Command::WorstHidden,
        "the heatmap's worst over the hidden states, on or off",
    ),
    shortcut(
        Modifiers::NONE,
        Key::Questionmark,
        Command::Sheet,
        "this list of shortcuts",
    ),
];

/// The keys of a command as the platform writes them ("Ctrl+Shift+Z", "⇧⌘Z"); empty if it
/// has none.
pub fn keys(ctx: &egui::Context, command: Command) -> String {
    SHORTCUTS
        .iter()
        .find(|s| s.command == command)
        .map_or(String::new(), |s| ctx.format_shortcut(&s.keys))
}

/// A tooltip: what a control does and its shortcut.
pub fn hint(ctx: &egui::Context, what: &str, command: Command) -> String {
    format!("{what} ({})", keys(ctx, command))
}

/// The commands whose keys were pressed this frame (their key events consumed). One
/// without Ctrl or Alt (`?`) is left to a text field that has the keyboard.
pub fn pressed(ctx: &egui::Context) -> Vec<Command> {
    let typing = ctx.text_edit_focused();
    ctx.input_mut(|i| {
        SHORTCUTS
            .iter()
            .filter(|s| !(typing && !s.keys.modifiers.command && !s.keys.modifiers.alt))
            .filter(|s| i.consume_shortcut(&s.keys))
            .map(|s| s.command)
            .collect()
    })
}

/// Where the sheet's open state is kept (egui's memory: it is not part of a session).
fn sheet_id() -> egui::Id {
    egui::Id::unique("contraction-lab-shortcut-sheet")
}

/// Opens or closes the sheet.
pub fn toggle_sheet(ctx: &egui::Context) {
    ctx.data_mut(|d| {
        let open = d.get_temp_mut_or_default::<bool>(sheet_id());
        *open = !*open;
    });
}

/// The sheet: every shortcut and what it does, while open.
pub fn sheet_ui(ctx: &egui::Context) {
    let mut open = ctx.data(|d| d.get_temp::<bool>(sheet_id()).unwrap_or(false));
    if !open {
        return;
    }
    egui::Window::new("Keyboard shortcuts")
        .open(&mut open)
        .collapsible(false)
        .resizable(false)
        .show(ctx, |ui| {
            egui::Grid::new("shortcut sheet")
                .striped(true)
                .spacing([16.0, 4.0])
                .show(ui, |ui| {
                    for s in SHORTCUTS {
                        ui.monospace(ctx.format_shortcut(&s.keys));
                        ui.label(s.what);
                        ui.end_row();
                    }
                });
        });
    ctx.data_mut(|d| d.insert_temp(sheet_id(), open));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_has_one_shortcut_and_shift_comes_first() {
        for s in SHORTCUTS {
            assert_eq!(
                SHORTCUTS.iter().filter(|t| t.command == s.command).count(),
                1,
                "{:?}",
                s.command
            );
        }
        // A shortcut that another one matches as well (an extra Shift is ignored) must
        // come after it.
        for (k, s) in SHORTCUTS.iter().enumerate() {
            for later in &SHORTCUTS[k + 1..] {
                assert!(
                    !(later.keys.logical_key == s.keys.logical_key
                        && later.keys.modifiers.shift
                        && !s.keys.modifiers.shift
                        && later.keys.modifiers.command == s.keys.modifiers.command),
                    "{:?} must come before {:?}",
                    later.command,
                    s.command
                );
            }
        }
    }
}
