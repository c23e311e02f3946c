//! Where a scenario's functions may jump: the [`Discontinuity`] list of a compiled system
//! (sign and atan2's cut inside f, g, u± or H, enclosed over C_d).

use crate::core::expr::{Graph, NodeId};

/// A place in C_d where one of the scenario's functions may jump: Theorem 3 needs F± ∈ C¹
/// and H smooth, so nothing is certified across it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Discontinuity {
    /// The field: `f[1]`, `g[2][1]`, `u_plus[1]`, `u_minus[1]` or `switching`.
    pub field: String,
    /// The sub-expression that jumps, printed.
    pub expression: String,
    /// Where it jumps.
    pub jumps_where: String,
}

impl std::fmt::Display for Discontinuity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: `{}` jumps where {} (not C¹: nothing is certified across it)",
            self.field, self.expression, self.jumps_where
        )
    }
}

/// The jumps (sign, atan2's cut) inside the expressions `fields` that may lie in `region`:
/// each jump's argument is enclosed over the box, and reported unless it provably stays
/// away from the jump.
pub(crate) fn find_discontinuities(
    graph: &Graph,
    fields: &[(String, NodeId)],
    region: &[[f64; 2]],
    names: &[String],
) -> Vec<Discontinuity> {
    use crate::core::expr::interval::{Interval, IntervalProgram, Registers};
    use crate::core::expr::{Bin, Node, Un};
    let bx: Vec<Interval> = region.iter().map(|r| Interval::new(r[0], r[1])).collect();
    let mut regs = Registers::default();
    let enclose = |regs: &mut Registers, e: NodeId| {
        let mut out = [Interval::ENTIRE];
        IntervalProgram::new(graph, &[e]).eval(&bx, regs, &mut out);
        out[0]
    };
    let mut found = Vec::new();
    for (field, root) in fields {
        let mut seen = std::collections::HashSet::new();
        let mut stack = vec![*root];
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            let jump = match graph.node(id) {
                Node::Un(Un::Sign | Un::Step, a) => {
                    stack.push(a);
                    (!enclose(&mut regs, a).excludes_zero())
                        .then(|| format!("{} = 0", graph.display(a, names)))
                }
                Node::Bin(Bin::Atan2, y, x) => {
                    stack.extend([y, x]);
                    let away =
                        enclose(&mut regs, x).lo > 0.0 || enclose(&mut regs, y).excludes_zero();
                    (!away).then(|| {
                        format!(
                            "{} = 0 with {} ≤ 0 (the branch cut)",
                            graph.display(y, names),
                            graph.display(x, names)
                        )
                    })
                }
                Node::Un(_, a) | Node::PowI(a, _) => {
                    stack.push(a);
                    None
                }
                Node::Bin(_, a, b) => {
                    stack.extend([a, b]);
                    None
                }
                Node::Const(_) | Node::Var(_) => None,
            };
            if let Some(jumps_where) = jump {
                found.push(Discontinuity {
                    field: field.clone(),
                    expression: graph.display(id, names),
                    jumps_where,
                });
            }
        }
    }
    found
}
