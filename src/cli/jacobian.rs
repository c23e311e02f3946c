//! `jacobian`: the symbolic Jacobians of f and F±.

use clap::Args;

use crate::core::model::system::{Loop, System};

use super::args::{Overrides, ScenarioArgs};
use super::output::{nominal_note, outln};
use super::{CliError, Exit};

/// Arguments of `jacobian`.
#[derive(Debug, Args)]
pub struct JacobianArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
}

impl JacobianArgs {
    /// Prints ∂f/∂x, F⁺ with ∂F⁺/∂x and F⁻ with ∂F⁻/∂x.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sys = self.scenario.system(&Overrides::default())?;
        match nominal_note(&sys) {
            Some(n) => {
                print_matrix(&sys, &format!("∂f/∂x {n}:"), Loop::Open)?;
            }
            None => print_matrix(&sys, "∂f/∂x:", Loop::Open)?,
        }
        print_field(&sys, Loop::Plus)?;
        print_matrix(&sys, "∂F⁺/∂x:", Loop::Plus)?;
        print_field(&sys, Loop::Minus)?;
        print_matrix(&sys, "∂F⁻/∂x:", Loop::Minus)?;
        if sys.n_params() > 0 {
            outln!(
                "F± and ∂F±/∂x are written in the uncertain parameters ({}): they hold for every value in the ranges; u± and H use the nominal values",
                sys.uncertain_params()
                    .iter()
                    .map(|(k, _, r)| format!("{k} ∈ [{}, {}]", r[0], r[1]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )?;
        }
        Ok(Exit::Success)
    }
}

fn print_matrix(sys: &System, title: &str, l: Loop) -> Result<(), CliError> {
    outln!("{title}")?;
    for (i, row) in sys.jacobian_text(l).iter().enumerate() {
        outln!(
            "  d/d({}) of row {}: [{}]",
            sys.scenario.states.join(", "),
            i + 1,
            row.join(", ")
        )?;
    }
    Ok(())
}

fn print_field(sys: &System, side: Loop) -> Result<(), CliError> {
    let sign = if side == Loop::Plus { "⁺" } else { "⁻" };
    outln!(
        "F{sign} = f + g·u{sign} = [{}]  with u{sign} = [{}]",
        sys.field_text(side).join(", "),
        sys.input_text(side).join(", ")
    )?;
    Ok(())
}
