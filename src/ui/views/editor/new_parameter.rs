//! An edit that names something nothing defines offers to define it (as Desmos does): the
//! field's error comes with "add `k` as a parameter", which adds `k = 1` with a slider and
//! adopts the edit at once.

use crate::core::expr::{Ast, FUNCTIONS, parse};

use super::{Param, SystemEditor, split_names};

/// The value a parameter added for an unknown name starts at.
pub const NEW_PARAMETER_VALUE: f64 = 1.0;

/// The name at `span` in the parsed `text`, if a name (not a call) sits exactly there.
fn name_at(ast: &Ast, span: &std::ops::Range<usize>) -> Option<String> {
    match ast {
        Ast::Name(n, s) => (s == span).then(|| n.clone()),
        Ast::Num(_) => None,
        Ast::Neg(a, _) => name_at(a, span),
        Ast::Binary(_, a, b, _) => name_at(a, span).or_else(|| name_at(b, span)),
        Ast::Call(_, args, _) => args.iter().find_map(|a| name_at(a, span)),
    }
}

impl SystemEditor {
    /// The text of an expression field by its error name (`f[2]`, `g[1][1]`, `u_plus[1]`,
    /// `u_minus[1]`, `switching`).
    fn field_text(&self, field: &str) -> Option<&str> {
        let index = |s: &str| s.parse::<usize>().ok()?.checked_sub(1);
        if field == "switching" {
            return Some(&self.switching);
        }
        let (head, rest) = field.split_once('[')?;
        let mut parts = rest.trim_end_matches(']').split("][");
        let i = index(parts.next()?)?;
        let list = match head {
            "f" => &self.f,
            "u_plus" => &self.u_plus,
            "u_minus" => &self.u_minus,
            "g" => self.g.get(i)?,
            _ => return None,
        };
        let k = if head == "g" {
            index(parts.next()?)?
        } else {
            i
        };
        list.get(k).map(String::as_str)
    }

    /// Whether `name` may become a parameter: not a state, a parameter, a constant or a
    /// function.
    pub fn can_be_parameter(&self, name: &str) -> bool {
        !split_names(&self.states).iter().any(|s| s == name)
            && !self.params.iter().any(|p| p.name == name)
            && !["pi", "e"].contains(&name)
            && !FUNCTIONS.iter().any(|(f, _)| *f == name)
    }

    /// The undefined name the current error points at in its field's parsed expression, if
    /// it could be a parameter.
    pub fn undefined_name(&self) -> Option<String> {
        self.undefined_name_in(self.field_text(&self.error.as_ref()?.field)?)
    }

    /// [`Self::undefined_name`] with the field's text given (the editor takes it out of
    /// `self` while the field is drawn).
    fn undefined_name_in(&self, text: &str) -> Option<String> {
        let span = self.error.as_ref()?.span.as_ref()?;
        let ast = parse(text).ok()?;
        name_at(&ast, span).filter(|n| self.can_be_parameter(n))
    }

    /// Adds `name` as a parameter with a slider; the edit is then adopted at once.
    pub fn add_parameter(&mut self, name: &str) {
        let v = NEW_PARAMETER_VALUE;
        self.params.push(Param {
            name: name.to_string(),
            value: v,
            range: [v.min(0.0) - v.abs(), v.max(0.0) + 2.0 * v.abs()],
            uncertainty: None,
        });
        self.adopt_now = true;
    }

    /// Under `field`'s error: the offer to add its undefined name as a parameter.
    pub(super) fn offer_ui(&mut self, ui: &mut egui::Ui, field: &str, text: &str) {
        if self.error.as_ref().is_none_or(|e| e.field != field) {
            return;
        }
        let Some(name) = self.undefined_name_in(text) else {
            return;
        };
        if ui
            .button(format!("add `{name}` as a parameter"))
            .on_hover_text(format!(
                "adds {name} = {NEW_PARAMETER_VALUE} to [params] with a slider, and adopts the edit"
            ))
            .clicked()
        {
            self.add_parameter(&name);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::FieldError;
    use super::*;

    fn with_error(f2: &str, span: std::ops::Range<usize>) -> SystemEditor {
        let mut ed = SystemEditor::default();
        ed.f[1] = f2.into();
        ed.error = Some(FieldError {
            field: "f[2]".into(),
            message: "unknown name".into(),
            span: Some(span),
        });
        ed
    }

    #[test]
    fn an_unknown_name_is_offered_but_states_functions_and_constants_are_not() {
        assert_eq!(
            with_error("x2^2 - k*x2", 7..8).undefined_name().as_deref(),
            Some("k")
        );
        // A state, a function name used as a value, a constant, a parameter.
        assert_eq!(with_error("x2 + x1", 5..7).undefined_name(), None);
        assert_eq!(with_error("sin + x2", 0..3).undefined_name(), None);
        assert_eq!(with_error("pi + x2", 0..2).undefined_name(), None);
        let mut ed = with_error("x2 + k", 5..6);
        ed.params.push(Param {
            name: "k".into(),
            value: 1.0,
            range: [0.0, 1.0],
            uncertainty: None,
        });
        assert_eq!(ed.undefined_name(), None);
        // A span on something else than a name; a text that does not parse.
        assert_eq!(with_error("x2 + 1/0", 5..8).undefined_name(), None);
        assert_eq!(with_error("foo(x2)", 0..3).undefined_name(), None);
    }

    #[test]
    fn fields_are_found_by_their_error_names() {
        let mut ed = SystemEditor::default();
        ed.g[1][0] = "q".into();
        ed.u_minus[0] = "r".into();
        ed.switching = "s".into();
        assert_eq!(ed.field_text("g[2][1]"), Some("q"));
        assert_eq!(ed.field_text("u_minus[1]"), Some("r"));
        assert_eq!(ed.field_text("switching"), Some("s"));
        assert_eq!(ed.field_text("f[9]"), None);
        assert_eq!(ed.field_text("f[0]"), None);
    }

    #[test]
    fn adding_the_parameter_gives_it_a_slider_range_and_asks_for_adoption() {
        let mut ed = with_error("x2^2 - k*x2", 7..8);
        ed.add_parameter("k");
        let p = ed.params.last().unwrap();
        assert_eq!((p.name.as_str(), p.value), ("k", NEW_PARAMETER_VALUE));
        assert!(p.range[0] < p.value && p.value < p.range[1]);
        assert!(ed.adopt_now);
        assert_eq!(
            ed.to_scenario().unwrap().params["k"].value,
            NEW_PARAMETER_VALUE
        );
    }
}
