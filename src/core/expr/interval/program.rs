//! [`IntervalProgram`]: a set of output nodes of the graph evaluated over boxes, in
//! topological order, with a decoration per node ([`Registers`] is its working memory).

use super::{Decoration, Interval, binary_decoration, unary_decoration};
use crate::core::expr::{Graph, Node, NodeId};

/// Working memory of [`IntervalProgram::eval`]: one value and decoration per node.
#[derive(Debug, Clone, Default)]
pub struct Registers {
    values: Vec<Interval>,
    decorations: Vec<Decoration>,
}

/// A set of output nodes evaluated over boxes: the reachable nodes in topological order.
#[derive(Debug, Clone)]
pub struct IntervalProgram {
    order: Vec<NodeId>,
    nodes: Vec<Node>,
    /// Per node: the enclosure of a constant's exact value (unused for other nodes).
    constants: Vec<Interval>,
    slot: Vec<u32>,
    outputs: Vec<u32>,
}

impl IntervalProgram {
    /// Collects what the outputs need. Node ids are topological (children are interned
    /// before their parents), so sorting the reachable ids orders the evaluation.
    pub fn new(graph: &Graph, outputs: &[NodeId]) -> Self {
        let mut reachable = vec![false; graph.len()];
        let mut stack: Vec<NodeId> = outputs.to_vec();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut reachable[id as usize], true) {
                continue;
            }
            match graph.node(id) {
                Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
                Node::Bin(_, a, b) => {
                    stack.push(a);
                    stack.push(b);
                }
                Node::Const(_) | Node::Var(_) => {}
            }
        }
        let order: Vec<NodeId> = (0..graph.len() as NodeId)
            .filter(|&i| reachable[i as usize])
            .collect();
        let mut slot = vec![u32::MAX; graph.len()];
        for (k, &id) in order.iter().enumerate() {
            slot[id as usize] = k as u32;
        }
        let remap = |id: NodeId| slot[id as usize];
        let nodes = order
            .iter()
            .map(|&id| match graph.node(id) {
                Node::Un(op, a) => Node::Un(op, remap(a)),
                Node::PowI(a, k) => Node::PowI(remap(a), k),
                Node::Bin(op, a, b) => Node::Bin(op, remap(a), remap(b)),
                n => n,
            })
            .collect();
        let outputs = outputs.iter().map(|&o| remap(o)).collect();
        // Constants as enclosures of the exact values folding rounded (1/10, 1e17 + 9, π).
        let constants = order
            .iter()
            .map(|&id| graph.const_enclosure(id).unwrap_or(Interval::ENTIRE))
            .collect();
        Self {
            order,
            nodes,
            constants,
            slot,
            outputs,
        }
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Number of nodes evaluated per call.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether there is nothing to evaluate.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Evaluates every output over the box `x` (one interval per variable); `regs` is
    /// working memory reused between calls. Outputs that may be undefined somewhere on the
    /// box are the whole line.
    pub fn eval(&self, x: &[Interval], regs: &mut Registers, out: &mut [Interval]) {
        self.run(x, regs);
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = regs.values[s as usize];
        }
    }

    /// [`Self::eval`] with each output's decoration.
    pub fn eval_decorated(
        &self,
        x: &[Interval],
        regs: &mut Registers,
        out: &mut [Interval],
        decorations: &mut [Decoration],
    ) {
        self.eval(x, regs, out);
        for (d, &s) in decorations.iter_mut().zip(&self.outputs) {
            *d = regs.decorations[s as usize];
        }
    }

    fn run(&self, x: &[Interval], regs: &mut Registers) {
        let Registers {
            values,
            decorations,
        } = regs;
        values.clear();
        decorations.clear();
        for (k, &node) in self.nodes.iter().enumerate() {
            let (v, d) = match node {
                Node::Const(c) if c.is_finite() => (self.constants[k], Decoration::Continuous),
                Node::Const(_) => (Interval::ENTIRE, Decoration::Undefined),
                Node::Var(i) => match x.get(i as usize) {
                    Some(&v) => (v, Decoration::Continuous),
                    None => (Interval::ENTIRE, Decoration::Undefined),
                },
                Node::Un(op, a) => {
                    let av = values[a as usize];
                    let v = av.unary(op);
                    (v, decorations[a as usize].min(unary_decoration(op, av, v)))
                }
                Node::PowI(a, k) => {
                    let av = values[a as usize];
                    let own = if k >= 0 || av.excludes_zero() {
                        Decoration::Continuous
                    } else {
                        Decoration::Undefined
                    };
                    (av.powi(k), decorations[a as usize].min(own))
                }
                Node::Bin(op, a, b) => {
                    let (av, bv) = (values[a as usize], values[b as usize]);
                    let d = decorations[a as usize]
                        .min(decorations[b as usize])
                        .min(binary_decoration(op, av, bv));
                    (av.binary(op, bv), d)
                }
            };
            // Nothing is laundered: once undefined, the whole line from there up.
            let v = if d == Decoration::Undefined {
                Interval::ENTIRE
            } else {
                v
            };
            values.push(v);
            decorations.push(d);
        }
    }

    /// Whether a graph node is among the ones this program evaluates.
    pub fn uses(&self, id: NodeId) -> bool {
        self.slot.get(id as usize).is_some_and(|&s| s != u32::MAX)
    }
}
