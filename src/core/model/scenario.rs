//! Scenario files (TOML): one format for the GUI, the CLI and the tests.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::core::model::measure::{MeasureError, Norm, NormKind};
pub use crate::core::model::param::Param;

/// Errors loading or validating a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// TOML syntax or an unknown/mistyped field (the message names field and line).
    #[error("scenario file: {0}")]
    Toml(String),
    /// A structural problem (dimensions, names, ranges).
    #[error("{0}")]
    Invalid(String),
    /// An expression that does not parse or names something unknown.
    #[error("in {field}: {message}\n  {source_text}\n  {caret}")]
    Expr {
        /// Which field, e.g. `f[2]` or `g[1][0]`.
        field: String,
        /// The error message.
        message: String,
        /// The expression text.
        source_text: String,
        /// A caret line under the offending span.
        caret: String,
        /// The byte span.
        span: std::ops::Range<usize>,
    },
    /// A bad weight or metric.
    #[error("[measure]: {0}")]
    Measure(#[from] MeasureError),
}

/// `[measure]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSpec {
    /// "1", "2" or "inf".
    #[serde(default)]
    pub norm: NormKind,
    /// Diagonal weights W for weighted norms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<Vec<f64>>,
    /// P for the weighted 2-norm sqrt(xᵀPx).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metric: Option<Vec<Vec<f64>>>,
    /// The desired contraction rate c̄.
    #[serde(default = "default_c_bar")]
    pub c_bar: f64,
}

fn default_c_bar() -> f64 {
    1.0
}

impl Default for MeasureSpec {
    fn default() -> Self {
        Self {
            norm: NormKind::One,
            weights: None,
            metric: None,
            c_bar: default_c_bar(),
        }
    }
}

/// One `[[pairs]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    /// Initial state of x.
    pub x0: Vec<f64>,
    /// Initial state of y.
    pub y0: Vec<f64>,
    /// Final time in seconds.
    #[serde(default = "default_t_end")]
    pub t_end: f64,
}

fn default_t_end() -> f64 {
    5.0
}

/// A bounded disturbance |w| ≤ bound entering on one input channel: ẋ = f + g(u + w e_k).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// The input it enters on (a name from `inputs`).
    pub input: String,
    /// w̄: |w| ≤ w̄.
    pub bound: f64,
    /// The signal the disturbed pair is simulated with: "random" (a seeded smooth field
    /// w̄ sin(a·x + φ)), "plus" (w = +w̄) or "minus" (w = −w̄).
    #[serde(default = "default_signal")]
    pub signal: String,
    /// Seed of the random signal.
    #[serde(default)]
    pub seed: u64,
}

fn default_signal() -> String {
    "random".into()
}

/// `[view]`: which two states are plotted and where the others are fixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ViewSpec {
    /// Names of the horizontal and vertical states (default: the first two).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axes: Option<[String; 2]>,
    /// Values of the states that are not plotted.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub fixed: BTreeMap<String, f64>,
}

/// `[simulation]`: integrator settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Relative tolerance.
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Absolute tolerance.
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// Output sample spacing in seconds.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// The Runge–Kutta pair of the playground's pairs.
    #[serde(default, skip_serializing_if = "is_default")]
    pub integrator: IntegratorKind,
    /// The boundary layer |H| < eps of the regularised system the playground's pairs
    /// follow; absent: the Filippov solution (sliding on Σ).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps: Option<f64>,
}

/// `[simulation] integrator`: "dop853" (the default) or "dopri5".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Dormand–Prince 8(5,3).
    #[default]
    Dop853,
    /// Dormand–Prince 5(4).
    Dopri5,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

fn default_rtol() -> f64 {
    1e-9
}
fn default_atol() -> f64 {
    1e-12
}
fn default_dt() -> f64 {
    0.01
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            rtol: default_rtol(),
            atol: default_atol(),
            dt: default_dt(),
            integrator: IntegratorKind::default(),
            eps: None,
        }
    }
}

/// A scenario as written in TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Display name.
    #[serde(default = "default_name")]
    pub name: String,
    /// What the scenario teaches.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// State names.
    pub states: Vec<String>,
    /// Input names (default: one input "u").
    #[serde(default = "default_inputs")]
    pub inputs: Vec<String>,
    /// Drift f(x), one expression per state.
    pub f: Vec<String>,
    /// Input matrix g(x), n rows × m columns (default zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<Vec<Vec<String>>>,
    /// u⁺(x), m entries (default zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_plus: Option<Vec<String>>,
    /// u⁻(x), m entries (default zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_minus: Option<Vec<String>>,
    /// A continuous law û(x) to compare control effort against (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_continuous: Option<Vec<String>>,
    /// "auto" (H = μ(∂f/∂x) + c̄) or an expression for H.
    #[serde(default = "default_switching")]
    pub switching: String,
    /// Named parameters: a value, or a value and the plant's uncertainty range.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, Param>,
    /// Norm and rate.
    #[serde(default)]
    pub measure: MeasureSpec,
    /// The desired set C_d (a box) and default view window, per state.
    #[serde(default)]
    pub region: BTreeMap<String, [f64; 2]>,
    /// Which states are plotted.
    #[serde(default)]
    pub view: ViewSpec,
    /// Integrator settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// Trajectory pairs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pairs: Vec<PairSpec>,
    /// A bounded disturbance for the robustness margins.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<DisturbanceSpec>,
}

fn default_name() -> String {
    "untitled".into()
}
fn default_inputs() -> Vec<String> {
    vec!["u".into()]
}
fn default_switching() -> String {
    "auto".into()
}

/// Names that cannot be used for states or parameters.
const RESERVED: &[&str] = &["pi", "e"];

/// The error for an invalid scenario, as a result.
fn invalid(message: String) -> Result<(), ScenarioError> {
    Err(ScenarioError::Invalid(message))
}

impl Scenario {
    /// Parses TOML. Unknown fields are errors that name the field and the line.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Toml(e.to_string()))?;
        s.validate_shape()?;
        Ok(s)
    }

    /// Serialises to TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# could not serialise: {e}\n"))
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.inputs.len()
    }

    /// Checks dimensions, names and ranges (expressions are checked by compiling). The
    /// first problem found is the error, in the order of the steps below.
    pub fn validate_shape(&self) -> Result<(), ScenarioError> {
        self.check_sizes()?;
        self.check_disturbance()?;
        self.check_names()?;
        self.check_dimensions()?;
        self.check_params_and_region()?;
        self.check_rate_and_norm()?;
        self.check_view()?;
        self.check_measure_entries()?;
        self.check_pairs()?;
        self.check_simulation()?;
        self.norm()?;
        Ok(())
    }

    /// At least one state and one input.
    fn check_sizes(&self) -> Result<(), ScenarioError> {
        let n = self.n();
        let m = self.m();
        if n == 0 {
            return invalid("`states` is empty: name at least one state".into());
        }
        if m == 0 {
            return invalid(
                "`inputs` is empty: name at least one input (default is [\"u\"])".into(),
            );
        }
        Ok(())
    }

    /// `[disturbance]` names an input and has a valid bound and signal.
    fn check_disturbance(&self) -> Result<(), ScenarioError> {
        if let Some(d) = &self.disturbance {
            if !self.inputs.contains(&d.input) {
                return invalid(format!(
                    "[disturbance] input `{}` is not one of the inputs ({})",
                    d.input,
                    self.inputs.join(", ")
                ));
            }
            if !(d.bound.is_finite() && d.bound >= 0.0) {
                return invalid(format!(
                    "[disturbance] bound must be a finite number ≥ 0, not {}",
                    d.bound
                ));
            }
            if !["random", "plus", "minus"].contains(&d.signal.as_str()) {
                return invalid(format!(
                    "[disturbance] signal `{}` is not one of random, plus, minus",
                    d.signal
                ));
            }
        }
        Ok(())
    }

    /// States and parameters: identifiers, not reserved, each declared once.
    fn check_names(&self) -> Result<(), ScenarioError> {
        let mut seen = std::collections::BTreeSet::new();
        for name in self.states.iter().chain(self.params.keys()) {
            if !is_identifier(name) {
                return invalid(format!(
                    "`{name}` is not a valid name (letters, digits, _; not starting with a digit)"
                ));
            }
            if RESERVED.contains(&name.as_str())
                || crate::core::expr::FUNCTIONS.iter().any(|(f, _)| f == name)
            {
                return invalid(format!(
                    "`{name}` is reserved (a constant or function name)"
                ));
            }
            if !seen.insert(name.clone()) {
                return invalid(format!(
                    "`{name}` is declared twice (states and parameters share one namespace)"
                ));
            }
        }
        Ok(())
    }

    /// f has n entries, g is n×m, u± and û have m.
    fn check_dimensions(&self) -> Result<(), ScenarioError> {
        let n = self.n();
        let m = self.m();
        if self.f.len() != n {
            return invalid(format!(
                "`f` has {} entries but there are {n} states",
                self.f.len()
            ));
        }
        if let Some(g) = &self.g {
            if g.len() != n {
                return invalid(format!(
                    "`g` has {} rows but must be n×m = {n}×{m}",
                    g.len()
                ));
            }
            for (i, row) in g.iter().enumerate() {
                if row.len() != m {
                    return invalid(format!(
                        "`g` row {} has {} columns but must be n×m = {n}×{m}",
                        i + 1,
                        row.len()
                    ));
                }
            }
        }
        for (field, v) in [
            ("u_plus", &self.u_plus),
            ("u_minus", &self.u_minus),
            ("u_continuous", &self.u_continuous),
        ] {
            if let Some(v) = v
                && v.len() != m
            {
                return invalid(format!(
                    "`{field}` has {} entries but there are {m} inputs",
                    v.len()
                ));
            }
        }
        Ok(())
    }

    /// Parameters are finite; `[region]` names states with finite, non-empty ranges.
    fn check_params_and_region(&self) -> Result<(), ScenarioError> {
        for (k, p) in &self.params {
            if let Some(problem) = p.problem(k) {
                return invalid(problem);
            }
        }
        for (k, r) in &self.region {
            if !self.states.contains(k) {
                return invalid(format!(
                    "[region] names `{k}`, which is not a state; the states are {}",
                    self.states.join(", ")
                ));
            }
            if r[0].is_finite() && r[1].is_finite() && !(r[1] - r[0]).is_finite() {
                return invalid(format!(
                    "[region] {k} = [{:?}, {:?}]: its width overflows a double; use a smaller range",
                    r[0], r[1]
                ));
            }
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return invalid(format!(
                    "[region] {k} = [{}, {}] is empty: need lo < hi",
                    r[0], r[1]
                ));
            }
        }
        Ok(())
    }

    /// c̄ is finite (the norm is one of 1, 2, ∞ by its type).
    fn check_rate_and_norm(&self) -> Result<(), ScenarioError> {
        if !self.measure.c_bar.is_finite() {
            return invalid("[measure] c_bar must be finite".into());
        }
        Ok(())
    }

    /// `[view]` names two different states and finite fixed values.
    fn check_view(&self) -> Result<(), ScenarioError> {
        if let Some(axes) = &self.view.axes {
            for a in axes {
                if !self.states.contains(a) {
                    return invalid(format!("[view] axes names `{a}`, which is not a state"));
                }
            }
            if axes[0] == axes[1] {
                return invalid("[view] axes must be two different states".into());
            }
        }
        for (k, v) in &self.view.fixed {
            if !self.states.contains(k) {
                return invalid(format!("[view] fixed names `{k}`, which is not a state"));
            }
            if !v.is_finite() {
                return invalid(format!("[view] fixed {k} = {v} is not finite"));
            }
        }
        Ok(())
    }

    /// The weights and the metric have finite entries.
    fn check_measure_entries(&self) -> Result<(), ScenarioError> {
        for (what, w) in [("weights", &self.measure.weights)] {
            if let Some(w) = w
                && let Some(v) = w.iter().find(|v| !v.is_finite())
            {
                return invalid(format!("[measure] {what} has a non-finite entry {v}"));
            }
        }
        if let Some(p) = &self.measure.metric
            && let Some(v) = p.iter().flatten().find(|v| !v.is_finite())
        {
            return invalid(format!("[measure] metric has a non-finite entry {v}"));
        }
        Ok(())
    }

    /// Every pair has n finite entries per state and a positive t_end.
    fn check_pairs(&self) -> Result<(), ScenarioError> {
        let n = self.n();
        for (i, p) in self.pairs.iter().enumerate() {
            if p.x0.len() != n || p.y0.len() != n {
                return invalid(format!("[[pairs]] #{}: x0 and y0 need {n} entries", i + 1));
            }
            if let Some(v) = p.x0.iter().chain(&p.y0).find(|v| !v.is_finite()) {
                return invalid(format!(
                    "[[pairs]] #{}: x0 and y0 must be finite, got {v}",
                    i + 1
                ));
            }
            if !(p.t_end.is_finite() && p.t_end > 0.0) {
                return invalid(format!("[[pairs]] #{}: t_end must be positive", i + 1));
            }
        }
        Ok(())
    }

    /// `[simulation]`: rtol, atol, dt and eps positive and finite.
    fn check_simulation(&self) -> Result<(), ScenarioError> {
        let sim = &self.simulation;
        let positive = |v: f64| v > 0.0 && v.is_finite();
        if !(positive(sim.rtol) && positive(sim.atol) && positive(sim.dt)) {
            return invalid("[simulation] rtol, atol and dt must be positive and finite".into());
        }
        if sim.eps.is_some_and(|e| !positive(e)) {
            return invalid("[simulation] eps must be positive and finite".into());
        }
        Ok(())
    }

    /// The norm described by `[measure]`.
    pub fn norm(&self) -> Result<Norm, ScenarioError> {
        self.norm_of_kind(self.measure.norm)
    }

    /// The scenario's weights/metric applied to another p (for `--norm` overrides).
    pub fn norm_of_kind(&self, kind: NormKind) -> Result<Norm, ScenarioError> {
        let n = self.n();
        match (&self.measure.weights, &self.measure.metric) {
            (Some(_), Some(_)) => Err(MeasureError::Conflict(
                "give either `weights` or `metric`, not both".into(),
            )
            .into()),
            (Some(w), None) => {
                if w.len() != n {
                    return Err(MeasureError::Shape {
                        what: "weights",
                        expected: format!("{n} entries"),
                        got: format!("{}", w.len()),
                    }
                    .into());
                }
                Ok(Norm::diagonal(kind, w)?)
            }
            (None, Some(p)) => {
                if p.len() != n {
                    return Err(MeasureError::Shape {
                        what: "metric P",
                        expected: format!("{n}×{n}"),
                        got: format!("{} rows", p.len()),
                    }
                    .into());
                }
                if kind != NormKind::Two {
                    return Err(MeasureError::Conflict(format!(
                        "a metric P defines a weighted 2-norm; norm = \"{}\" cannot use it",
                        kind.as_str()
                    ))
                    .into());
                }
                Ok(Norm::metric(p)?)
            }
            (None, None) => Ok(Norm::plain(kind, n)),
        }
    }

    /// The uncertain parameters, in name order: (name, nominal value, range). They are the
    /// inputs after the states of the compiled f and g.
    pub fn uncertain_params(&self) -> Vec<(String, f64, [f64; 2])> {
        self.params
            .iter()
            .filter_map(|(k, p)| p.range.map(|r| (k.clone(), p.value, r)))
            .collect()
    }

    /// The two plotted state indices.
    pub fn view_axes(&self) -> (usize, usize) {
        match &self.view.axes {
            Some([a, b]) => (
                self.states.iter().position(|s| s == a).unwrap_or(0),
                self.states
                    .iter()
                    .position(|s| s == b)
                    .unwrap_or(1.min(self.n() - 1)),
            ),
            None => (0, 1.min(self.n().saturating_sub(1))),
        }
    }

    /// The range of state `i` in the region box (default [-5, 5]).
    pub fn range(&self, i: usize) -> [f64; 2] {
        self.region
            .get(&self.states[i])
            .copied()
            .unwrap_or([-5.0, 5.0])
    }

    /// The box C_d as one `[lo, hi]` per state: the region ranges and the plotted axes are
    /// sampled, the other states sit at their fixed value (a degenerate `[v, v]`), the same
    /// choice the grid check of the conditions makes.
    pub fn region_box(&self) -> Vec<[f64; 2]> {
        let (ax, ay) = self.view_axes();
        (0..self.n())
            .map(|i| {
                if self.has_range(i) || i == ax || i == ay {
                    self.range(i)
                } else {
                    let v = self.fixed_value(i);
                    [v, v]
                }
            })
            .collect()
    }

    /// Whether state `i` is bounded in C_d.
    pub(crate) fn has_range(&self, i: usize) -> bool {
        self.region.contains_key(&self.states[i])
    }

    /// The value a non-plotted state is fixed at (default: midpoint of its range, or 0).
    pub fn fixed_value(&self, i: usize) -> f64 {
        let name = &self.states[i];
        if let Some(v) = self.view.fixed.get(name) {
            return *v;
        }
        match self.region.get(name) {
            Some(r) => 0.5 * (r[0] + r[1]),
            None => 0.0,
        }
    }
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

#[cfg(test)]
mod tests {
    use super::*;

    const EX1: &str = r#"
name = "Example 1"
states = ["x1", "x2"]
f = ["-4*x1", "x2^2 - 6*x2"]
g = [["1"], ["2"]]
u_plus = ["-10*x2"]
[measure]
norm = "1"
c_bar = 2.0
[region]
x1 = [-10.0, 10.0]
x2 = [-10.0, 7.0]
"#;

    #[test]
    fn loads_the_issue_example() {
        let s = Scenario::from_toml(EX1).unwrap();
        assert_eq!(s.inputs, vec!["u".to_string()]);
        assert_eq!(s.switching, "auto");
        assert_eq!(s.range(1), [-10.0, 7.0]);
    }

    #[test]
    fn unknown_field_is_named_with_line() {
        let text = EX1.replace("c_bar = 2.0", "c_bar = 2.0\nnorn = \"2\"");
        let e = Scenario::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains("norn"), "{e}");
        assert!(e.contains("line 10"), "{e}");
    }

    #[test]
    fn g_shape_mismatch() {
        let text = EX1.replace(r#"g = [["1"], ["2"]]"#, r#"g = [["1", "0"], ["2"]]"#);
        let e = Scenario::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains("n×m = 2×1"), "{e}");
    }

    #[test]
    fn empty_region_and_bad_metric() {
        let text = EX1.replace("x2 = [-10.0, 7.0]", "x2 = [7.0, 7.0]");
        assert!(
            Scenario::from_toml(&text)
                .unwrap_err()
                .to_string()
                .contains("empty")
        );
        let text = EX1
            .replace(
                "c_bar = 2.0",
                "c_bar = 2.0\nmetric = [[1.0, 2.0], [2.0, 1.0]]",
            )
            .replace("norm = \"1\"", "norm = \"2\"");
        assert!(
            Scenario::from_toml(&text)
                .unwrap_err()
                .to_string()
                .contains("positive definite")
        );
    }

    #[test]
    fn round_trips_through_toml() {
        let s = Scenario::from_toml(EX1).unwrap();
        let back = Scenario::from_toml(&s.to_toml()).unwrap();
        assert_eq!(s, back);
    }
}
