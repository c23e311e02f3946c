//! A scenario compiled into evaluable pieces: F± = f + g u±, their Jacobians, the switching
//! function H and its gradient.

use crate::core::expr::{Graph, NodeId, Program, Scope, Scratch};
use crate::core::model::measure::{Branch, Norm};
use crate::core::model::scenario::{Scenario, ScenarioError};

pub use crate::core::model::discontinuity::Discontinuity;
use crate::core::model::discontinuity::find_discontinuities;

/// Which vector field a Jacobian or measure refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Loop {
    /// The open loop f.
    Open,
    /// The closed loop with u⁺: F⁺ = f + g u⁺.
    Plus,
    /// The closed loop with u⁻: F⁻ = f + g u⁻.
    Minus,
}

impl std::str::FromStr for Loop {
    type Err = String;

    /// "open", "plus" or "minus".
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "open" => Ok(Self::Open),
            "plus" => Ok(Self::Plus),
            "minus" => Ok(Self::Minus),
            other => Err(format!("`{other}`: use open, plus or minus")),
        }
    }
}

/// How H is defined.
#[derive(Debug, Clone)]
enum Switching {
    /// H = μ(∂f/∂x) + c̄; ∇H along the active branch, from ∂²f.
    Auto,
    /// H typed by the user, with its symbolic gradient.
    Expr { h: NodeId, grad: Vec<NodeId> },
}

/// A compiled scenario.
#[derive(Debug, Clone)]
pub struct System {
    /// The source scenario.
    pub scenario: Scenario,
    /// Number of states.
    pub n: usize,
    /// Number of inputs.
    pub m: usize,
    /// The norm in use (may differ from the scenario's when overridden).
    pub norm: Norm,
    /// The uncertain parameters (name, nominal value, range): f and g take them as inputs
    /// after the states; u± and H use the nominal values.
    uncertain: Vec<(String, f64, [f64; 2])>,
    graph: Graph,
    scope: Scope,
    g: Vec<Vec<NodeId>>,
    jac: [Vec<NodeId>; 3],
    /// ∂f/∂x of the plant (over x and the uncertain parameters; `jac[0]` is the nominal f's).
    jac_plant: Vec<NodeId>,
    f: Vec<NodeId>,
    f_plus: Vec<NodeId>,
    f_minus: Vec<NodeId>,
    u_plus: Vec<NodeId>,
    u_minus: Vec<NodeId>,
    switching: Switching,
    prog: Programs,
    discontinuities: Vec<Discontinuity>,
}

/// The compiled programs of a system.
#[derive(Debug, Clone)]
struct Programs {
    /// ∂f/∂x, ∂F⁺/∂x, ∂F⁻/∂x.
    jac: [Program; 3],
    /// F⁺ then u⁺.
    plus: Program,
    /// F⁻ then u⁻.
    minus: Program,
    /// f + g û then û, with a continuous law.
    cont: Option<Program>,
    /// f then 0.
    open: Program,
    /// u⁺, u⁻ and û alone (the control effort needs only the input).
    inputs: [Program; 3],
    /// H's outputs (see `switching_outputs`).
    h: Program,
}

/// The scenario's expressions as nodes of one graph.
struct Expressions {
    f: Vec<NodeId>,
    /// f with the nominal parameter values (what the automatic H is built from).
    f_nominal: Vec<NodeId>,
    /// g, n × m (zeros when the scenario has none).
    g: Vec<Vec<NodeId>>,
    u_plus: Vec<NodeId>,
    u_minus: Vec<NodeId>,
    u_cont: Option<Vec<NodeId>>,
    switching: Switching,
    /// The constant 0 (an absent u± or g).
    zero: NodeId,
}

impl Expressions {
    /// Parses f, g, u±, û and H (with its gradient), in that order: the plant (f, g) in
    /// `plant` (uncertain parameters are inputs), the controller in `scope` (nominal values).
    fn parse(
        sc: &Scenario,
        plant: &Scope,
        scope: &Scope,
        graph: &mut Graph,
    ) -> Result<Self, ScenarioError> {
        let (n, m) = (sc.n(), sc.m());
        let parse_f = |graph: &mut Graph, scope: &Scope| {
            sc.f.iter()
                .enumerate()
                .map(|(i, s)| parse_field(graph, scope, format!("f[{}]", i + 1), s))
                .collect::<Result<Vec<NodeId>, _>>()
        };
        let f = parse_f(graph, plant)?;
        let f_nominal = parse_f(graph, scope)?;
        let zero = graph.constant(0.0);
        let g: Vec<Vec<NodeId>> = match &sc.g {
            Some(rows) => rows
                .iter()
                .enumerate()
                .map(|(i, row)| {
                    row.iter()
                        .enumerate()
                        .map(|(j, s)| {
                            parse_field(graph, plant, format!("g[{}][{}]", i + 1, j + 1), s)
                        })
                        .collect::<Result<Vec<_>, _>>()
                })
                .collect::<Result<_, _>>()?,
            None => vec![vec![zero; m]; n],
        };
        let mut inputs = |field: &str, v: &Option<Vec<String>>| match v {
            Some(v) => v
                .iter()
                .enumerate()
                .map(|(k, s)| parse_field(graph, scope, format!("{field}[{}]", k + 1), s))
                .collect::<Result<Vec<_>, _>>(),
            None => Ok(vec![zero; m]),
        };
        let u_plus = inputs("u_plus", &sc.u_plus)?;
        let u_minus = inputs("u_minus", &sc.u_minus)?;
        let u_cont = match &sc.u_continuous {
            Some(_) => Some(inputs("u_continuous", &sc.u_continuous)?),
            None => None,
        };
        let switching = if sc.switching.trim() == "auto" {
            Switching::Auto
        } else {
            let h = parse_field(graph, scope, "switching".into(), &sc.switching)?;
            let grad = (0..n).map(|k| graph.diff(h, k as u32)).collect();
            Switching::Expr { h, grad }
        };
        Ok(Self {
            f,
            f_nominal,
            g,
            u_plus,
            u_minus,
            u_cont,
            switching,
            zero,
        })
    }

    /// The scenario's fields by name (f, g, u±, a typed H), for the discontinuity check.
    fn named_fields(&self) -> Vec<(String, NodeId)> {
        let mut fields: Vec<(String, NodeId)> = Vec::new();
        for (i, &e) in self.f.iter().enumerate() {
            fields.push((format!("f[{}]", i + 1), e));
            for (k, &gk) in self.g[i].iter().enumerate() {
                fields.push((format!("g[{}][{}]", i + 1, k + 1), gk));
            }
        }
        for (k, (&up, &um)) in self.u_plus.iter().zip(&self.u_minus).enumerate() {
            fields.push((format!("u_plus[{}]", k + 1), up));
            fields.push((format!("u_minus[{}]", k + 1), um));
        }
        if let Switching::Expr { h, .. } = &self.switching {
            fields.push(("switching".into(), *h));
        }
        fields
    }
}

/// Parses one field's expression; an error points a caret at the span.
fn parse_field(
    graph: &mut Graph,
    scope: &Scope,
    field: String,
    src: &str,
) -> Result<NodeId, ScenarioError> {
    graph.parse(src, scope).map_err(|e| {
        let start = e.span.start.min(src.len());
        let prefix = src[..start].chars().count();
        let width = src[start..e.span.end.clamp(start, src.len())]
            .chars()
            .count()
            .max(1);
        ScenarioError::Expr {
            field,
            message: e.message.clone(),
            source_text: src.to_string(),
            caret: format!("{}{}", " ".repeat(prefix), "^".repeat(width)),
            span: e.span,
        }
    })
}

/// A field whose derivatives (up to the second for f, which the automatic H
/// differentiates once more), or whose product g·u±, fold to a constant that is not a
/// finite number (1e308·x² has the derivative 2e308·x = ∞·x) is an error on that field,
/// located at the whole expression.
fn check_finite_derivatives(
    graph: &mut Graph,
    sc: &Scenario,
    e: &Expressions,
) -> Result<(), ScenarioError> {
    let n = sc.n();
    let error = |field: String, src: &str, what: String, v: f64| ScenarioError::Expr {
        field,
        message: format!(
            "{what} folds to a constant that is {}: its numbers are too large for f64",
            crate::core::expr::describe_non_finite(v)
        ),
        source_text: src.to_string(),
        caret: "^".repeat(src.chars().count().max(1)),
        span: 0..src.len(),
    };
    let sources = field_sources(sc);
    for (name, id) in e.named_fields() {
        let src = sources
            .iter()
            .find(|(f, _)| *f == name)
            .map(|(_, s)| s.as_str())
            .unwrap_or("");
        for k in 0..n {
            let d = graph.diff(id, k as u32);
            if let Some(v) = graph.non_finite_constant(&[d]) {
                let what = format!("its derivative in {}", sc.states[k]);
                return Err(error(name, src, what, v));
            }
            if name.starts_with("f[") {
                let second: Vec<NodeId> = (0..n).map(|j| graph.diff(d, j as u32)).collect();
                if let Some(v) = graph.non_finite_constant(&second) {
                    let what = format!("a second derivative (in {})", sc.states[k]);
                    return Err(error(name, src, what, v));
                }
            }
        }
    }
    for (field, u) in [("u_plus", &e.u_plus), ("u_minus", &e.u_minus)] {
        for (k, &uk) in u.iter().enumerate() {
            for i in 0..n {
                let t = graph.mul(e.g[i][k], uk);
                let mut roots = vec![t];
                roots.extend((0..n).map(|j| graph.diff(t, j as u32)));
                if let Some(v) = graph.non_finite_constant(&roots) {
                    let name = format!("{field}[{}]", k + 1);
                    let src = sources
                        .iter()
                        .find(|(f, _)| *f == name)
                        .map(|(_, s)| s.as_str())
                        .unwrap_or("");
                    let what = format!("g[{}][{}]·{name} or its derivative", i + 1, k + 1);
                    return Err(error(name, src, what, v));
                }
            }
        }
    }
    Ok(())
}

/// Each field's name (as [`Expressions::named_fields`] writes it) and its text.
fn field_sources(sc: &Scenario) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (i, s) in sc.f.iter().enumerate() {
        out.push((format!("f[{}]", i + 1), s.clone()));
    }
    if let Some(rows) = &sc.g {
        for (i, row) in rows.iter().enumerate() {
            for (j, s) in row.iter().enumerate() {
                out.push((format!("g[{}][{}]", i + 1, j + 1), s.clone()));
            }
        }
    }
    for (name, v) in [("u_plus", &sc.u_plus), ("u_minus", &sc.u_minus)] {
        for (k, s) in v.iter().flatten().enumerate() {
            out.push((format!("{name}[{}]", k + 1), s.clone()));
        }
    }
    out.push(("switching".into(), sc.switching.clone()));
    out
}

/// F = f + g u, row by row.
fn closed_loop(graph: &mut Graph, f: &[NodeId], g: &[Vec<NodeId>], u: &[NodeId]) -> Vec<NodeId> {
    (0..f.len())
        .map(|i| {
            let mut acc = f[i];
            for (k, &uk) in u.iter().enumerate() {
                let t = graph.mul(g[i][k], uk);
                acc = graph.add(acc, t);
            }
            acc
        })
        .collect()
}

/// ∂field/∂x, row-major.
fn jacobian(graph: &mut Graph, field: &[NodeId]) -> Vec<NodeId> {
    let n = field.len();
    let mut j = Vec::with_capacity(n * n);
    for &fi in field {
        for k in 0..n {
            j.push(graph.diff(fi, k as u32));
        }
    }
    j
}

/// What H's program computes: for the automatic H, J (n²) then ∂J/∂x_k for k = 0..n (n³),
/// for ∇H along the active branch; for a typed H, H then ∇H.
fn switching_outputs(
    graph: &mut Graph,
    switching: &Switching,
    jac_open: &[NodeId],
    n: usize,
) -> Vec<NodeId> {
    match switching {
        Switching::Auto => {
            let mut out = jac_open.to_vec();
            for k in 0..n {
                for &e in jac_open {
                    out.push(graph.diff(e, k as u32));
                }
            }
            out
        }
        Switching::Expr { h, grad } => {
            let mut out = vec![*h];
            out.extend(grad);
            out
        }
    }
}

/// A field's outputs followed by its input's.
fn concat(field: &[NodeId], u: &[NodeId]) -> Vec<NodeId> {
    field.iter().chain(u).copied().collect()
}

fn loop_index(l: Loop) -> usize {
    match l {
        Loop::Open => 0,
        Loop::Plus => 1,
        Loop::Minus => 2,
    }
}

impl System {
    /// Compiles a scenario. Expression errors name the field and the span.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        scenario.validate_shape()?;
        let (n, m) = (scenario.n(), scenario.m());
        let scope = Scope {
            states: scenario.states.clone(),
            params: scenario
                .params
                .iter()
                .map(|(k, p)| (k.clone(), p.value))
                .collect(),
            uncertain: Vec::new(),
        };
        let uncertain = scenario.uncertain_params();
        let plant = Scope {
            uncertain: uncertain.iter().map(|(k, _, _)| k.clone()).collect(),
            ..scope.clone()
        };
        let nominal: Vec<f64> = uncertain.iter().map(|(_, v, _)| *v).collect();
        let mut graph = Graph::new();
        let e = Expressions::parse(scenario, &plant, &scope, &mut graph)?;
        check_finite_derivatives(&mut graph, scenario, &e)?;
        let f_plus = closed_loop(&mut graph, &e.f, &e.g, &e.u_plus);
        let f_minus = closed_loop(&mut graph, &e.f, &e.g, &e.u_minus);
        let f_cont = e
            .u_cont
            .as_ref()
            .map(|u| closed_loop(&mut graph, &e.f, &e.g, u));
        let jac = [
            jacobian(&mut graph, &e.f_nominal),
            jacobian(&mut graph, &f_plus),
            jacobian(&mut graph, &f_minus),
        ];
        let jac_plant = jacobian(&mut graph, &e.f);
        let h_outputs = switching_outputs(&mut graph, &e.switching, &jac[0], n);
        let compile =
            |outputs: &[NodeId]| Program::compile_with_params(&graph, outputs, n, &nominal);
        let prog = Programs {
            jac: [compile(&jac[0]), compile(&jac[1]), compile(&jac[2])],
            plus: compile(&concat(&f_plus, &e.u_plus)),
            minus: compile(&concat(&f_minus, &e.u_minus)),
            cont: match (&f_cont, &e.u_cont) {
                (Some(fc), Some(uc)) => Some(compile(&concat(fc, uc))),
                _ => None,
            },
            open: compile(&concat(&e.f, &vec![e.zero; m])),
            inputs: [
                compile(&e.u_plus),
                compile(&e.u_minus),
                compile(e.u_cont.as_deref().unwrap_or(&e.u_plus)),
            ],
            h: compile(&h_outputs),
        };
        let mut names = scenario.states.clone();
        names.extend(uncertain.iter().map(|(k, _, _)| k.clone()));
        let mut region = scenario.region_box();
        region.extend(uncertain.iter().map(|(_, _, r)| *r));
        let discontinuities = find_discontinuities(&graph, &e.named_fields(), &region, &names);
        Ok(Self {
            norm: scenario.norm()?,
            uncertain,
            scenario: scenario.clone(),
            n,
            m,
            graph,
            scope,
            g: e.g,
            jac,
            jac_plant,
            f: e.f,
            f_plus,
            f_minus,
            u_plus: e.u_plus,
            u_minus: e.u_minus,
            switching: e.switching,
            prog,
            discontinuities,
        })
    }

    /// The uncertain parameters (name, nominal value, range), in the order of their inputs
    /// (after the states) in f, g and every program and graph of the system.
    pub fn uncertain_params(&self) -> &[(String, f64, [f64; 2])] {
        &self.uncertain
    }

    /// The number of uncertain parameters q: the graph's variables are x (n) then p (q).
    pub fn n_params(&self) -> usize {
        self.uncertain.len()
    }

    /// The nominal values of the uncertain parameters.
    pub fn nominal_params(&self) -> Vec<f64> {
        self.uncertain.iter().map(|(_, v, _)| *v).collect()
    }

    /// The box the conditions are proved on: C_d (one `[lo, hi]` per state) then P (one
    /// per uncertain parameter).
    pub fn certify_box(&self) -> Vec<[f64; 2]> {
        let mut b = self.scenario.region_box();
        b.extend(self.uncertain.iter().map(|(_, _, r)| *r));
        b
    }

    /// The names of the graph's variables: the states, then the uncertain parameters.
    pub fn variable_names(&self) -> Vec<String> {
        let mut names = self.scenario.states.clone();
        names.extend(self.uncertain.iter().map(|(k, _, _)| k.clone()));
        names
    }

    /// Where f, g, u± or a typed H may jump in C_d (empty when they are continuous there).
    pub fn discontinuities(&self) -> &[Discontinuity] {
        &self.discontinuities
    }

    /// The compiled Jacobian program of a loop (n² outputs, row-major).
    pub fn jacobian_program(&self, l: Loop) -> &Program {
        &self.prog.jac[loop_index(l)]
    }

    /// The desired rate c̄: the scenario's, the one stored value.
    pub fn c_bar(&self) -> f64 {
        self.scenario.measure.c_bar
    }

    /// Whether H is the paper's automatic choice μ(∂f/∂x) + c̄.
    pub fn auto_switching(&self) -> bool {
        matches!(self.switching, Switching::Auto)
    }

    /// Whether a continuous comparison law û is given.
    pub fn has_continuous_law(&self) -> bool {
        self.prog.cont.is_some()
    }

    /// The DAG all of the system's expressions live in.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The nodes of a loop's Jacobian (n², row-major) in [`System::graph`].
    pub(crate) fn jacobian_nodes(&self, l: Loop) -> &[NodeId] {
        &self.jac[loop_index(l)]
    }

    /// A typed H's node in [`System::graph`] (None for the automatic H).
    pub fn typed_h(&self) -> Option<NodeId> {
        match &self.switching {
            Switching::Auto => None,
            Switching::Expr { h, .. } => Some(*h),
        }
    }

    /// The symbolic Jacobian of a loop, printed, row by row.
    pub fn jacobian_text(&self, l: Loop) -> Vec<Vec<String>> {
        let names = &self.variable_names();
        self.jac[loop_index(l)]
            .chunks(self.n)
            .map(|row| row.iter().map(|&e| self.graph.display(e, names)).collect())
            .collect()
    }

    /// f (open loop) or F± printed.
    pub fn field_text(&self, l: Loop) -> Vec<String> {
        let v = match l {
            Loop::Open => &self.f,
            Loop::Plus => &self.f_plus,
            Loop::Minus => &self.f_minus,
        };
        self.display_all(v)
    }

    /// u± printed (the open loop has no input: empty).
    pub fn input_text(&self, l: Loop) -> Vec<String> {
        match l {
            Loop::Open => Vec::new(),
            Loop::Plus => self.display_all(&self.u_plus),
            Loop::Minus => self.display_all(&self.u_minus),
        }
    }

    fn display_all(&self, v: &[NodeId]) -> Vec<String> {
        let names = &self.variable_names();
        v.iter().map(|&e| self.graph.display(e, names)).collect()
    }

    /// The symbolic pieces, for code that builds new expressions from them (certificates,
    /// synthesis): clone [`Symbolic::graph`] and add nodes to the clone.
    pub fn symbolic(&self) -> Symbolic<'_> {
        Symbolic {
            graph: &self.graph,
            scope: &self.scope,
            g: &self.g,
            u_plus: &self.u_plus,
            u_minus: &self.u_minus,
            field_plus: &self.f_plus,
            field_minus: &self.f_minus,
            jac_open: &self.jac[0],
            jac_plant_open: &self.jac_plant,
            jac_plus: &self.jac[1],
            jac_minus: &self.jac[2],
            switching: match &self.switching {
                Switching::Auto => None,
                Switching::Expr { h, grad } => Some((*h, grad.as_slice())),
            },
        }
    }

    /// A scratch-holding evaluator for repeated single-point calls.
    pub fn evaluator(&self) -> Evaluator<'_> {
        Evaluator {
            sys: self,
            s_jac: [
                self.prog.jac[0].scratch(),
                self.prog.jac[1].scratch(),
                self.prog.jac[2].scratch(),
            ],
            s_plus: self.prog.plus.scratch(),
            s_minus: self.prog.minus.scratch(),
            s_cont: self.prog.cont.as_ref().map(Program::scratch),
            s_open: self.prog.open.scratch(),
            s_inputs: [
                self.prog.inputs[0].scratch(),
                self.prog.inputs[1].scratch(),
                self.prog.inputs[2].scratch(),
            ],
            s_h: self.prog.h.scratch(),
            buf: vec![0.0; self.n + self.m],
            hbuf: vec![0.0; self.prog.h.n_outputs()],
        }
    }
}

/// Borrowed symbolic view of a [`System`]: its graph and the node ids of each piece.
#[derive(Debug, Clone, Copy)]
pub struct Symbolic<'a> {
    /// The expression graph every id below points into.
    pub graph: &'a Graph,
    /// States and parameters, to parse more expressions in the same scope.
    pub scope: &'a Scope,
    /// g, n rows of m.
    pub g: &'a [Vec<NodeId>],
    /// u⁺ (m).
    pub u_plus: &'a [NodeId],
    /// u⁻ (m).
    pub u_minus: &'a [NodeId],
    /// F⁺ = f + g u⁺ (n).
    pub field_plus: &'a [NodeId],
    /// F⁻ = f + g u⁻ (n).
    pub field_minus: &'a [NodeId],
    /// ∂f/∂x at the nominal parameter values (what the automatic H is), row-major n².
    pub jac_open: &'a [NodeId],
    /// ∂f/∂x of the plant, over x and the uncertain parameters (variables n..), row-major
    /// n² (the same nodes as `jac_open` without uncertain parameters).
    pub jac_plant_open: &'a [NodeId],
    /// ∂F⁺/∂x, row-major n².
    pub jac_plus: &'a [NodeId],
    /// ∂F⁻/∂x, row-major n².
    pub jac_minus: &'a [NodeId],
    /// A typed H and its gradient; None for the automatic H = μ(∂f/∂x) + c̄.
    pub switching: Option<(NodeId, &'a [NodeId])>,
}

/// The value of H at a point with what it was computed from.
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchingValue {
    /// H(x).
    pub h: f64,
    /// The active branch of the measure (auto H only).
    pub branch: Option<Branch>,
}

/// Single-point evaluation with cached scratch memory (not thread-safe; make one per thread).
pub struct Evaluator<'a> {
    sys: &'a System,
    s_jac: [Scratch; 3],
    s_plus: Scratch,
    s_minus: Scratch,
    s_cont: Option<Scratch>,
    s_open: Scratch,
    s_inputs: [Scratch; 3],
    s_h: Scratch,
    buf: Vec<f64>,
    hbuf: Vec<f64>,
}

/// Which vector field to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// F⁺ (u = u⁺).
    Plus,
    /// F⁻ (u = u⁻).
    Minus,
    /// f + g û with the continuous comparison law (u⁺ everywhere when absent).
    Continuous,
    /// The open loop f (u = 0).
    Open,
}

impl Evaluator<'_> {
    /// The system.
    pub fn system(&self) -> &System {
        self.sys
    }

    /// Evaluates the plant at the uncertain parameters `p` (one per
    /// [`System::uncertain_params`], in order) from now on; the evaluator starts at the
    /// nominal values. The controller (u±, H) does not depend on them.
    pub fn set_params(&mut self, p: &[f64]) {
        let prog = &self.sys.prog;
        for (pr, s) in prog.jac.iter().zip(&mut self.s_jac) {
            pr.set_params(s, p);
        }
        prog.plus.set_params(&mut self.s_plus, p);
        prog.minus.set_params(&mut self.s_minus, p);
        if let (Some(pr), Some(s)) = (&prog.cont, &mut self.s_cont) {
            pr.set_params(s, p);
        }
        prog.open.set_params(&mut self.s_open, p);
        prog.h.set_params(&mut self.s_h, p);
    }

    /// Evaluates a vector field: writes ẋ into `dx` and u into `u`.
    pub fn field(&mut self, which: Field, x: &[f64], dx: &mut [f64], u: &mut [f64]) {
        let n = self.sys.n;
        let m = self.sys.m;
        let (p, s) = match which {
            Field::Plus => (&self.sys.prog.plus, &mut self.s_plus),
            Field::Minus => (&self.sys.prog.minus, &mut self.s_minus),
            // Without a û in the scenario, the comparison law is u⁺ applied everywhere (the
            // paper's Discussion).
            Field::Continuous => match (&self.sys.prog.cont, &mut self.s_cont) {
                (Some(p), Some(s)) => (p, s),
                _ => (&self.sys.prog.plus, &mut self.s_plus),
            },
            Field::Open => (&self.sys.prog.open, &mut self.s_open),
        };
        p.eval_point(s, x, &mut self.buf);
        dx[..n].copy_from_slice(&self.buf[..n]);
        u[..m].copy_from_slice(&self.buf[n..n + m]);
    }

    /// The input u of a vector field at x, without the field (cheaper than [`Self::field`]).
    pub fn input(&mut self, which: Field, x: &[f64], u: &mut [f64]) {
        let k = match which {
            Field::Plus => 0,
            Field::Minus => 1,
            Field::Continuous => 2,
            Field::Open => {
                u.fill(0.0);
                return;
            }
        };
        self.sys.prog.inputs[k].eval_point(&mut self.s_inputs[k], x, u);
    }

    /// The Jacobian of a loop at x (row-major n×n).
    pub fn jacobian(&mut self, l: Loop, x: &[f64], out: &mut [f64]) {
        let i = loop_index(l);
        self.sys.prog.jac[i].eval_point(&mut self.s_jac[i], x, out);
    }

    /// μ of the Jacobian of a loop at x.
    pub fn mu(&mut self, l: Loop, x: &[f64]) -> f64 {
        let n = self.sys.n;
        let mut j = vec![0.0; n * n];
        self.jacobian(l, x, &mut j);
        self.sys.norm.mu(&j, n)
    }

    /// H(x).
    pub fn h(&mut self, x: &[f64]) -> SwitchingValue {
        let n = self.sys.n;
        match &self.sys.switching {
            Switching::Auto => {
                let mut j = vec![0.0; n * n];
                self.jacobian(Loop::Open, x, &mut j);
                let (mu, br) = self.sys.norm.mu_branch(&j, n);
                SwitchingValue {
                    h: mu + self.sys.c_bar(),
                    branch: Some(br),
                }
            }
            Switching::Expr { .. } => {
                self.sys.prog.h.eval_point(&mut self.s_h, x, &mut self.hbuf);
                SwitchingValue {
                    h: self.hbuf[0],
                    branch: None,
                }
            }
        }
    }

    /// H(x) only, the fast path used by event location.
    pub fn h_value(&mut self, x: &[f64]) -> f64 {
        let n = self.sys.n;
        match &self.sys.switching {
            Switching::Auto => {
                let mut j = [0.0f64; 64];
                if n * n <= 64 {
                    self.sys.prog.jac[0].eval_point(&mut self.s_jac[0], x, &mut j[..n * n]);
                    self.sys.norm.mu(&j[..n * n], n) + self.sys.c_bar()
                } else {
                    self.h(x).h
                }
            }
            Switching::Expr { .. } => {
                self.sys.prog.h.eval_point(&mut self.s_h, x, &mut self.hbuf);
                self.hbuf[0]
            }
        }
    }

    /// ∇H(x), along the active branch for the automatic H; also says whether the branch is
    /// ambiguous there (H not differentiable, gradient one-sided).
    pub fn grad_h(&mut self, x: &[f64], grad: &mut [f64]) -> bool {
        let n = self.sys.n;
        self.sys.prog.h.eval_point(&mut self.s_h, x, &mut self.hbuf);
        match &self.sys.switching {
            Switching::Auto => {
                let (j, dj) = self.hbuf.split_at(n * n);
                self.sys
                    .norm
                    .mu_gradient(j, dj, n, &mut grad[..n])
                    .ambiguous
            }
            Switching::Expr { .. } => {
                grad[..n].copy_from_slice(&self.hbuf[1..=n]);
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::param::Param;
    use approx::assert_relative_eq;

    fn ex1() -> Scenario {
        Scenario::from_toml(
            r#"
states = ["x1", "x2"]
f = ["-4*x1", "x2^2 - 6*x2"]
g = [["1"], ["2"]]
u_plus = ["-10*x2"]
[measure]
c_bar = 2.0
"#,
        )
        .unwrap()
    }

    #[test]
    fn division_by_zero_is_a_located_error() {
        let cases = [
            ("-4*x1 + 1/0", 8..11),
            ("-4*x1 + 1e308^2", 8..15),
            ("-4*x1 + ln(0)", 8..13),
            ("-4*x1 + 0/0", 8..11),
            ("-4*x1 + 1e400", 8..13),
            // The expression is finite, its derivative 2e308·x1 is not.
            ("1e308*x1^2 - 4*x1", 0..17),
        ];
        for (text, span) in cases {
            let mut sc = ex1();
            sc.f[0] = text.into();
            match System::new(&sc) {
                Err(ScenarioError::Expr {
                    field, span: got, ..
                }) => {
                    assert_eq!(field, "f[1]", "{text}");
                    assert_eq!(got, span, "{text}");
                }
                Err(e) => panic!("{text}: {e}"),
                Ok(_) => panic!("{text} was adopted"),
            }
        }
        // A law whose product with g overflows is an error on the law.
        let mut sc = ex1();
        sc.g = Some(vec![vec!["1e200".into()], vec!["2".into()]]);
        sc.u_plus = Some(vec!["1e200*x2".into()]);
        assert!(matches!(
            System::new(&sc),
            Err(ScenarioError::Expr { ref field, .. }) if field == "u_plus[1]"
        ));
        // Division by a state stays a point-wise matter (undefined points, not an error).
        let mut sc = ex1();
        sc.f[0] = "-4*x1 + 1/(x2 - 2)".into();
        assert!(System::new(&sc).is_ok());
    }

    #[test]
    fn closed_loop_jacobian_follows_the_papers_formula() {
        let sys = System::new(&ex1()).unwrap();
        assert_eq!(
            sys.jacobian_text(Loop::Plus),
            vec![vec!["-4", "-10"], vec!["0", "2*x2 - 26"]]
        );
        assert_eq!(
            sys.jacobian_text(Loop::Open),
            vec![vec!["-4", "0"], vec!["0", "2*x2 - 6"]]
        );
    }

    #[test]
    fn auto_switching_gradient_on_sigma() {
        let sys = System::new(&ex1()).unwrap();
        let mut ev = sys.evaluator();
        let x = [0.3, 2.0];
        assert_relative_eq!(ev.h_value(&x), 0.0, epsilon = 1e-14);
        let mut g = [0.0; 2];
        let amb = ev.grad_h(&x, &mut g);
        assert!(!amb);
        assert_relative_eq!(g[0], 0.0);
        assert_relative_eq!(g[1], 2.0);
    }

    #[test]
    fn uncertain_parameters_are_plant_inputs_and_the_controller_is_nominal() {
        let mut s = ex1();
        s.f[0] = "-a*x1".into();
        s.u_plus = Some(vec!["-a*x2".into()]);
        s.params
            .insert("a".into(), Param::uncertain(4.0, [3.0, 5.0]));
        let sys = System::new(&s).unwrap();
        assert_eq!(sys.n_params(), 1);
        assert_eq!(sys.certify_box().len(), 3);
        // f's a is the input after the states; u⁺'s a is the nominal constant.
        assert_eq!(sys.field_text(Loop::Open)[0], "-(a*x1)");
        assert_eq!(sys.input_text(Loop::Plus), vec!["-4*x2"]);
        let mut ev = sys.evaluator();
        let (mut dx, mut u) = ([0.0; 2], [0.0; 1]);
        ev.field(Field::Plus, &[1.0, 1.0], &mut dx, &mut u);
        assert_relative_eq!(dx[0], -4.0 - 4.0);
        ev.set_params(&[3.0]);
        ev.field(Field::Plus, &[1.0, 1.0], &mut dx, &mut u);
        assert_relative_eq!(dx[0], -3.0 - 4.0);
        assert_relative_eq!(u[0], -4.0);
        // The automatic H is the nominal μ(∂f/∂x) + c̄.
        assert_relative_eq!(ev.h_value(&[0.0, 0.0]), -4.0_f64.max(-6.0) + 2.0);
        let back = Scenario::from_toml(&s.to_toml()).unwrap();
        assert_eq!(back.params["a"], Param::uncertain(4.0, [3.0, 5.0]));
    }

    #[test]
    fn open_field_removes_nonzero_u_minus() {
        let mut s = ex1();
        s.u_minus = Some(vec!["x1 + 1".into()]);
        let sys = System::new(&s).unwrap();
        let mut ev = sys.evaluator();
        let (mut dx, mut u) = ([0.0; 2], [0.0; 1]);
        ev.field(Field::Open, &[1.0, 3.0], &mut dx, &mut u);
        assert_relative_eq!(dx[0], -4.0, epsilon = 1e-14);
        assert_relative_eq!(dx[1], 9.0 - 18.0, epsilon = 1e-14);
    }
}
