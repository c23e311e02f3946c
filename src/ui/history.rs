//! Undo and redo of edits (Ctrl+Z, Ctrl+Shift+Z): the editor's states as they were adopted
//! as the system. Undo first drops an edit that is still waiting to be adopted, then steps
//! back through adopted states; loading a preset or opening a file is a step too.

use super::views::editor::SystemEditor;

/// The adopted editor states (as JSON, so that comparing and storing them is cheap).
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<String>,
    redo: Vec<String>,
    adopted: Option<String>,
}

fn encode(ed: &SystemEditor) -> String {
    serde_json::to_string(ed).unwrap_or_default()
}

fn decode(s: &str) -> Option<SystemEditor> {
    serde_json::from_str(s).ok()
}

impl History {
    /// At most this many steps back.
    pub const MAX: usize = 200;

    /// Records the editor as the adopted system; the previous one becomes a step back.
    pub fn adopt(&mut self, ed: &SystemEditor) {
        let now = encode(ed);
        if self.adopted.as_ref() == Some(&now) {
            return;
        }
        if let Some(prev) = self.adopted.replace(now) {
            self.undo.push(prev);
            if self.undo.len() > Self::MAX {
                self.undo.remove(0);
            }
            self.redo.clear();
        }
    }

    /// The state to go back to from `current`, if any.
    pub fn undo(&mut self, current: &SystemEditor) -> Option<SystemEditor> {
        let cur = encode(current);
        match &self.adopted {
            // An edit not adopted yet: back to the adopted system.
            Some(a) if *a != cur => {
                let back = decode(a)?;
                self.redo.push(cur);
                Some(back)
            }
            _ => {
                let prev = self.undo.pop()?;
                let back = decode(&prev)?;
                if let Some(a) = self.adopted.replace(prev) {
                    self.redo.push(a);
                }
                Some(back)
            }
        }
    }

    /// The state undone last, if any.
    pub fn redo(&mut self) -> Option<SystemEditor> {
        let next = self.redo.pop()?;
        let state = decode(&next)?;
        if let Some(a) = self.adopted.replace(next) {
            self.undo.push(a);
        }
        Some(state)
    }

    /// Whether there is anything to undo from `current`.
    pub fn can_undo(&self, current: &SystemEditor) -> bool {
        !self.undo.is_empty() || self.adopted.as_ref().is_some_and(|a| *a != encode(current))
    }

    /// Whether there is anything to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}
