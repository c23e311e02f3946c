//! A register bytecode compiled from the DAG, evaluated over batches of points.
//!
//! Every instruction runs over a whole batch (structure of arrays), so the interpreter's
//! dispatch cost is paid once per batch and the arithmetic loops vectorise; sin, cos, exp,
//! ln and tanh over a batch are `vmath`'s vector kernels (within the ulps it states of
//! libm). [`Program::eval_point`] stays on libm, bit for bit (the simulator and the exported
//! controller code rely on it). Registers are reused after their last use to keep the
//! working set in L1.

use std::collections::HashMap;

use super::graph::{Bin, Graph, Node, NodeId, Un, eval_bin, eval_un};
use super::vmath;

/// Points per batch.
pub const BATCH: usize = 64;

#[derive(Debug, Clone, Copy)]
enum Op {
    Un(Un),
    Bin(Bin),
    PowI(i32),
    /// sin(a) into `dst` and cos(a) into `b` (one fused call where both are needed).
    SinCos,
}

#[derive(Debug, Clone, Copy)]
struct Instr {
    op: Op,
    dst: u32,
    a: u32,
    b: u32,
}

/// A compiled set of expressions over `n_vars` inputs.
#[derive(Debug, Clone)]
pub struct Program {
    /// Unique per compiled program (clones share it): which program a scratch's split and
    /// constants belong to.
    id: u64,
    n_vars: usize,
    n_params: usize,
    n_regs: usize,
    consts: Vec<(u32, f64)>,
    instrs: Vec<Instr>,
    outputs: Vec<u32>,
}

/// The nodes the outputs depend on.
pub(super) fn reachable(graph: &Graph, outputs: &[NodeId]) -> Vec<bool> {
    let mut reachable = vec![false; graph.len()];
    let mut stack: Vec<NodeId> = outputs.to_vec();
    while let Some(id) = stack.pop() {
        if reachable[id as usize] {
            continue;
        }
        reachable[id as usize] = true;
        match graph.node(id) {
            Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
            Node::Bin(_, a, b) => {
                stack.push(a);
                stack.push(b);
            }
            _ => {}
        }
    }
    reachable
}

/// Register allocation in id order (children always have smaller ids than parents):
/// registers 0..n_vars are the inputs, constants and outputs are pinned, and any other
/// register is reused after the last use of its node.
struct Compiler<'g> {
    graph: &'g Graph,
    /// The last node that uses each node.
    last_use: Vec<usize>,
    is_output: Vec<bool>,
    /// The cos node of each argument whose cos is needed (sin and cos of the same argument
    /// are computed by one fused instruction).
    cos_of: HashMap<NodeId, usize>,
    reg_of: Vec<u32>,
    n_regs: usize,
    free: Vec<u32>,
    consts: Vec<(u32, f64)>,
    instrs: Vec<Instr>,
}

impl<'g> Compiler<'g> {
    fn new(graph: &'g Graph, reachable: &[bool], outputs: &[NodeId], n_vars: usize) -> Self {
        let n = graph.len();
        let mut last_use = vec![0usize; n];
        let mut cos_of = HashMap::new();
        for id in (0..n).filter(|&id| reachable[id]) {
            match graph.node(id as NodeId) {
                Node::Un(_, a) | Node::PowI(a, _) => last_use[a as usize] = id,
                Node::Bin(_, a, b) => {
                    last_use[a as usize] = id;
                    last_use[b as usize] = id;
                }
                _ => {}
            }
            if let Node::Un(Un::Cos, a) = graph.node(id as NodeId) {
                cos_of.insert(a, id);
            }
        }
        let mut is_output = vec![false; n];
        for &o in outputs {
            is_output[o as usize] = true;
        }
        Self {
            graph,
            last_use,
            is_output,
            cos_of,
            reg_of: vec![u32::MAX; n],
            n_regs: n_vars,
            free: Vec::new(),
            consts: Vec::new(),
            instrs: Vec::new(),
        }
    }

    /// Gives node `id` its register, emitting its instruction.
    fn node(&mut self, id: usize) {
        match self.graph.node(id as NodeId) {
            Node::Var(i) => self.reg_of[id] = i,
            Node::Const(v) => {
                self.reg_of[id] = self.n_regs as u32;
                self.n_regs += 1;
                self.consts.push((self.reg_of[id], v));
            }
            // Already produced by a fused sin/cos: only release its operand if due.
            Node::Un(_, c) if self.reg_of[id] != u32::MAX => self.release(c, id),
            Node::Un(Un::Sin, a) if self.cos_of.get(&a).is_some_and(|&cid| cid > id) => {
                self.sin_cos(id, a, self.cos_of[&a]);
            }
            node => self.emit(id, node),
        }
    }

    /// sin(a) at node `id` and cos(a) at the later node `cid`, in one instruction. The
    /// argument stays live until the cos node.
    fn sin_cos(&mut self, id: usize, a: NodeId, cid: usize) {
        let dst = self.alloc();
        let dst2 = self.alloc();
        self.reg_of[id] = dst;
        self.reg_of[cid] = dst2;
        self.instrs.push(Instr {
            op: Op::SinCos,
            dst,
            a: self.reg_of[a as usize],
            b: dst2,
        });
    }

    /// An operation node's instruction; then its operands whose last use this is are freed.
    fn emit(&mut self, id: usize, node: Node) {
        let reg = |x: NodeId| self.reg_of[x as usize];
        let (op, a, b, children) = match node {
            Node::Un(u, a) => (Op::Un(u), reg(a), 0, [Some(a), None]),
            Node::PowI(a, k) => (Op::PowI(k), reg(a), 0, [Some(a), None]),
            Node::Bin(bop, a, b) => (
                Op::Bin(bop),
                reg(a),
                reg(b),
                [Some(a), if a != b { Some(b) } else { None }],
            ),
            Node::Var(_) | Node::Const(_) => unreachable!("registered in `node`"),
        };
        // dst must differ from operands for the batch loops: operands are still live
        // here, so they are not in `free` yet.
        let dst = self.alloc();
        self.reg_of[id] = dst;
        self.instrs.push(Instr { op, dst, a, b });
        for c in children.into_iter().flatten() {
            self.release(c, id);
        }
    }

    /// A free register, or a new one.
    fn alloc(&mut self) -> u32 {
        self.free.pop().unwrap_or_else(|| {
            self.n_regs += 1;
            (self.n_regs - 1) as u32
        })
    }

    /// Frees operand c's register when node `id` is its last use (never inputs, constants,
    /// outputs).
    fn release(&mut self, c: NodeId, id: usize) {
        let cu = c as usize;
        if self.last_use[cu] == id
            && !self.is_output[cu]
            && !matches!(self.graph.node(c), Node::Var(_) | Node::Const(_))
        {
            self.free.push(self.reg_of[cu]);
        }
    }
}

/// Per-thread working memory for `Program::run_batch` and [`Program::eval_point`].
#[derive(Debug, Clone)]
pub struct Scratch {
    regs: Vec<f64>,
    point: Vec<f64>,
    /// The program split for one varying input (see [`Program::run_invariant`]), and
    /// whether its outputs are the ones [`Program::output`] reads.
    plan: Option<Plan>,
    plan_active: bool,
    /// The program whose constants the batch registers hold (a scratch may be shared by
    /// the programs of one system's loops).
    consts_of: Option<u64>,
}

/// A program split for one varying input: the instructions that do not depend on it (run
/// once per [`Program::run_invariant`]) and those that do (run per batch). Each invariant
/// instruction writes a register of its own, past the program's, so no per-batch
/// instruction can overwrite an invariant value before its last reader.
#[derive(Debug, Clone)]
struct Plan {
    program: u64,
    var: usize,
    n_regs: usize,
    invariant: Vec<Instr>,
    varying: Vec<Instr>,
    outputs: Vec<u32>,
}

impl Program {
    /// Compiles the given output nodes. Inputs are variables `0..n_vars`.
    pub fn compile(graph: &Graph, outputs: &[NodeId], n_vars: usize) -> Self {
        Self::compile_with_params(graph, outputs, n_vars, &[])
    }

    /// Compiles the given output nodes over inputs `0..n_vars` and *parameters*, the
    /// variables `n_vars..n_vars + params.len()`: those are preset to `params` in every
    /// [`Scratch`] (so points and batches take `n_vars` inputs, as with [`Self::compile`]),
    /// and [`Self::set_params`] changes them in one scratch.
    pub fn compile_with_params(
        graph: &Graph,
        outputs: &[NodeId],
        n_vars: usize,
        params: &[f64],
    ) -> Self {
        let reachable = reachable(graph, outputs);
        let mut c = Compiler::new(graph, &reachable, outputs, n_vars + params.len());
        for id in (0..graph.len()).filter(|&id| reachable[id]) {
            c.node(id);
        }
        let outputs = outputs.iter().map(|&o| c.reg_of[o as usize]).collect();
        let mut consts = c.consts;
        for (j, &v) in params.iter().enumerate() {
            consts.push(((n_vars + j) as u32, v));
        }
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Self {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            n_vars,
            n_params: params.len(),
            n_regs: c.n_regs,
            consts,
            instrs: c.instrs,
            outputs,
        }
    }

    /// Sets the parameters (see [`Self::compile_with_params`]) in one scratch, for points
    /// and batches; extra values are ignored, missing ones keep their value.
    pub fn set_params(&self, scratch: &mut Scratch, params: &[f64]) {
        for (j, &v) in params.iter().take(self.n_params).enumerate() {
            let r = self.n_vars + j;
            scratch.point[r] = v;
            if !scratch.regs.is_empty() {
                scratch.regs[r * BATCH..(r + 1) * BATCH].fill(v);
            }
        }
    }

    /// Number of inputs.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Number of instructions (for diagnostics).
    pub fn len(&self) -> usize {
        self.instrs.len()
    }

    /// Whether the program has no instructions.
    pub fn is_empty(&self) -> bool {
        self.instrs.is_empty()
    }

    /// Fresh working memory with constants loaded. The batch registers are allocated on
    /// first batch use, so that single-point evaluators stay cheap to create.
    pub fn scratch(&self) -> Scratch {
        let mut point = vec![0.0; self.n_regs];
        for &(r, v) in &self.consts {
            point[r as usize] = v;
        }
        Scratch {
            regs: Vec::new(),
            point,
            plan: None,
            plan_active: false,
            consts_of: None,
        }
    }

    /// Batch registers for at least `n_regs` registers (the constants loaded once).
    fn ensure_batch_regs(&self, scratch: &mut Scratch, n_regs: usize) {
        if scratch.regs.len() < n_regs * BATCH {
            scratch.regs.resize(n_regs * BATCH, 0.0);
        }
        if scratch.consts_of != Some(self.id) {
            for &(r, v) in &self.consts {
                scratch.regs[r as usize * BATCH..(r as usize + 1) * BATCH].fill(v);
            }
            // The parameters as the point registers hold them (set_params may have run
            // before the batch registers existed); their registers follow the inputs in
            // every program of a system.
            for r in self.n_vars..(self.n_vars + self.n_params).min(scratch.point.len()) {
                let v = scratch.point[r];
                scratch.regs[r * BATCH..(r + 1) * BATCH].fill(v);
            }
            scratch.consts_of = Some(self.id);
        }
    }

    fn ensure_batch(&self, scratch: &mut Scratch) {
        self.ensure_batch_regs(scratch, self.n_regs);
    }

    /// The split of the program for varying input `var`.
    fn plan(&self, var: usize) -> Plan {
        // Which instructions depend on `var`, register by register in program order.
        let mut depends = vec![false; self.n_regs];
        depends[var] = true;
        let mut rename: Vec<u32> = (0..self.n_regs as u32).collect();
        let mut n_regs = self.n_regs;
        let (mut invariant, mut varying) = (Vec::new(), Vec::new());
        for ins in &self.instrs {
            let reads_b = !matches!(ins.op, Op::Un(_) | Op::PowI(_) | Op::SinCos);
            let dep = depends[ins.a as usize] || (reads_b && depends[ins.b as usize]);
            let mut out = Instr {
                a: rename[ins.a as usize],
                b: if reads_b {
                    rename[ins.b as usize]
                } else {
                    ins.b
                },
                ..*ins
            };
            let dsts: &[u32] = if let Op::SinCos = ins.op {
                &[ins.dst, ins.b]
            } else {
                &[ins.dst]
            };
            for &d in dsts {
                depends[d as usize] = dep;
                rename[d as usize] = if dep {
                    d
                } else {
                    n_regs += 1;
                    (n_regs - 1) as u32
                };
            }
            out.dst = rename[ins.dst as usize];
            if let Op::SinCos = ins.op {
                out.b = rename[ins.b as usize];
            }
            if dep {
                varying.push(out);
            } else {
                invariant.push(out);
            }
        }
        Plan {
            program: self.id,
            var,
            n_regs,
            invariant,
            varying,
            outputs: self.outputs.iter().map(|&o| rename[o as usize]).collect(),
        }
    }

    /// Computes, for the inputs loaded now, every instruction that does not depend on input
    /// `var`; then [`Program::run_varying`] runs only the rest per batch, and
    /// [`Program::output`] reads this split's outputs until the next [`Program::run_batch`].
    /// A map's row fills every input but its x axis once: what depends on those alone
    /// (here, sin of the row's y) is computed once per row, not per point.
    pub(crate) fn run_invariant(&self, scratch: &mut Scratch, var: usize) {
        self.ensure_batch(scratch);
        if scratch
            .plan
            .as_ref()
            .is_none_or(|p| p.var != var || p.program != self.id)
        {
            scratch.plan = Some(self.plan(var));
        }
        let plan = scratch.plan.take().expect("set above");
        self.ensure_batch_regs(scratch, plan.n_regs);
        run_instrs(&plan.invariant, &mut scratch.regs, BATCH);
        scratch.plan = Some(plan);
        scratch.plan_active = true;
    }

    /// Runs the instructions that depend on the varying input of the last
    /// [`Program::run_invariant`] over the first `len ≤ BATCH` points.
    pub(crate) fn run_varying(&self, scratch: &mut Scratch, len: usize) {
        let plan = scratch
            .plan
            .take()
            .filter(|p| p.program == self.id && scratch.plan_active)
            .expect("run_invariant of this program before run_varying");
        run_instrs(&plan.varying, &mut scratch.regs, len.min(BATCH));
        scratch.plan = Some(plan);
    }

    /// Evaluates at one point: `out[k]` = output k.
    pub fn eval_point(&self, scratch: &mut Scratch, x: &[f64], out: &mut [f64]) {
        let r = &mut scratch.point;
        r[..self.n_vars].copy_from_slice(&x[..self.n_vars]);
        for ins in &self.instrs {
            let a = r[ins.a as usize];
            r[ins.dst as usize] = match ins.op {
                Op::Un(u) => eval_un(u, a),
                Op::PowI(k) => powi(a, k),
                Op::Bin(b) => eval_bin(b, a, r[ins.b as usize]),
                Op::SinCos => {
                    let (sn, cs) = a.sin_cos();
                    r[ins.b as usize] = cs;
                    sn
                }
            };
        }
        for (o, &reg) in out.iter_mut().zip(&self.outputs) {
            *o = r[reg as usize];
        }
    }

    /// Loads input `var` for a batch of `len ≤ BATCH` points.
    pub(crate) fn set_input(&self, scratch: &mut Scratch, var: usize, values: &[f64]) {
        self.ensure_batch(scratch);
        let len = values.len().min(BATCH);
        scratch.regs[var * BATCH..var * BATCH + len].copy_from_slice(&values[..len]);
    }

    /// Sets input `var` to one value for the whole batch.
    pub(crate) fn fill_input(&self, scratch: &mut Scratch, var: usize, value: f64) {
        self.ensure_batch(scratch);
        scratch.regs[var * BATCH..(var + 1) * BATCH].fill(value);
    }

    /// Runs the program over the first `len ≤ BATCH` points of the loaded inputs.
    // The maps run the split program (`run_invariant`, `run_varying`); the whole program
    // in one go stays for the tests and for batches with no row-constant inputs.
    #[allow(dead_code)]
    pub(crate) fn run_batch(&self, scratch: &mut Scratch, len: usize) {
        self.ensure_batch(scratch);
        scratch.plan_active = false;
        run_instrs(&self.instrs, &mut scratch.regs, len.min(BATCH));
    }

    /// Output `k` of the last batch run.
    pub fn output<'s>(&self, scratch: &'s Scratch, k: usize) -> &'s [f64] {
        let r = match &scratch.plan {
            Some(p) if scratch.plan_active && p.program == self.id => p.outputs[k],
            _ => self.outputs[k],
        } as usize;
        &scratch.regs[r * BATCH..(r + 1) * BATCH]
    }
}

/// Runs `instrs` over the first `len ≤ BATCH` lanes of the register windows in `regs`.
// Unsafe code: register windows of one buffer borrowed side by side
// (the hot loop of every map; see the SAFETY notes). `regs` holds a BATCH-long window
// for every register the instructions name.
#[allow(unsafe_code)]
fn run_instrs(instrs: &[Instr], regs: &mut [f64], len: usize) {
    debug_assert!(
        instrs
            .iter()
            .all(|i| (i.dst.max(i.a).max(i.b) as usize) < regs.len() / BATCH)
    );
    let base = regs.as_mut_ptr();
    for ins in instrs {
        if let Op::SinCos = ins.op {
            // SAFETY: dst, b (the cos destination) and a are three distinct registers,
            // each a disjoint BATCH-long window of `regs`.
            let (d, c, a) = unsafe {
                (
                    std::slice::from_raw_parts_mut(base.add(ins.dst as usize * BATCH), len),
                    std::slice::from_raw_parts_mut(base.add(ins.b as usize * BATCH), len),
                    std::slice::from_raw_parts(base.add(ins.a as usize * BATCH), len),
                )
            };
            vmath::sin_cos(a, d, c);
            continue;
        }
        // SAFETY: every register is a disjoint BATCH-long window of `regs`, all indices
        // are < the register count the caller ensured (`run_batch`: the program's, checked
        // at compile; `run_invariant`/`run_varying`: its plan's, whose fresh registers are
        // counted in `Plan::n_regs`), and `dst` is never an operand of its own instruction
        // (operands are live while the destination is allocated; a plan's renamed operands
        // are fresh registers no varying instruction writes).
        let (d, a, b) = unsafe {
            (
                std::slice::from_raw_parts_mut(base.add(ins.dst as usize * BATCH), len),
                std::slice::from_raw_parts(base.add(ins.a as usize * BATCH), len),
                std::slice::from_raw_parts(base.add(ins.b as usize * BATCH), len),
            )
        };
        match ins.op {
            Op::SinCos => {}
            Op::Bin(Bin::Add) => d
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(d, (a, b))| *d = a + b),
            Op::Bin(Bin::Sub) => d
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(d, (a, b))| *d = a - b),
            Op::Bin(Bin::Mul) => d
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(d, (a, b))| *d = a * b),
            Op::Bin(Bin::Div) => d
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(d, (a, b))| *d = a / b),
            Op::Bin(op) => d
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(d, (a, b))| *d = eval_bin(op, *a, *b)),
            Op::Un(Un::Neg) => d.iter_mut().zip(a).for_each(|(d, a)| *d = -a),
            Op::Un(Un::Sin) => vmath::sin(a, d),
            Op::Un(Un::Cos) => vmath::cos(a, d),
            Op::Un(Un::Abs) => d.iter_mut().zip(a).for_each(|(d, a)| *d = a.abs()),
            Op::Un(Un::Exp) => vmath::exp(a, d),
            Op::Un(Un::Ln) => vmath::ln(a, d),
            Op::Un(Un::Tanh) => vmath::tanh(a, d),
            Op::Un(u) => d.iter_mut().zip(a).for_each(|(d, a)| *d = eval_un(u, *a)),
            Op::PowI(2) => d.iter_mut().zip(a).for_each(|(d, a)| *d = a * a),
            Op::PowI(k) => d.iter_mut().zip(a).for_each(|(d, a)| *d = powi(*a, k)),
        }
    }
}

#[inline]
fn powi(a: f64, k: i32) -> f64 {
    match k {
        2 => a * a,
        3 => a * a * a,
        _ => a.powi(k),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::expr::Scope;

    #[test]
    fn the_split_program_gives_the_whole_program_s_values() {
        let scope = Scope {
            states: vec!["x1".into(), "x2".into(), "x3".into()],
            params: vec![],
            uncertain: vec![],
        };
        let mut g = Graph::new();
        let srcs = [
            "sin(x2)*cos(x2) + tanh(x3)*x1 - exp(x2)",
            "sin(x1)*cos(x1) + sin(x2)",
            "x2^2 - ln(1 + x3^2)",
            "x1",
            "x3",
            "2",
        ];
        let ids: Vec<NodeId> = srcs.iter().map(|s| g.parse(s, &scope).unwrap()).collect();
        let p = Program::compile(&g, &ids, 3);
        let xs: Vec<f64> = (0..50).map(|i| -2.0 + 0.1 * i as f64).collect();
        for var in 0..3 {
            let (mut whole, mut split) = (p.scratch(), p.scratch());
            for row in 0..3 {
                for s in [&mut whole, &mut split] {
                    for k in 0..3 {
                        p.fill_input(s, k, 0.3 * row as f64 - 0.2 * k as f64);
                    }
                }
                p.run_invariant(&mut split, var);
                for s in [&mut whole, &mut split] {
                    p.set_input(s, var, &xs);
                }
                p.run_batch(&mut whole, 50);
                p.run_varying(&mut split, 50);
                for k in 0..ids.len() {
                    assert_eq!(p.output(&whole, k)[..50], p.output(&split, k)[..50]);
                }
            }
        }
    }

    #[test]
    fn parameters_set_before_the_first_batch_reach_the_batch_and_its_split() {
        let scope = Scope {
            states: vec!["x1".into(), "x2".into()],
            params: vec![],
            uncertain: vec!["b".into()],
        };
        let mut g = Graph::new();
        let ids = [g.parse("b*x1 + sin(b*x2)", &scope).unwrap()];
        let p = Program::compile_with_params(&g, &ids, 2, &[5.0]);
        let xs: Vec<f64> = (0..20).map(|i| -1.0 + 0.1 * i as f64).collect();
        let want: Vec<f64> = xs.iter().map(|&x| 3.0 * x + (3.0f64 * 0.5).sin()).collect();
        for split in [false, true] {
            let mut s = p.scratch();
            p.set_params(&mut s, &[3.0]);
            p.fill_input(&mut s, 1, 0.5);
            if split {
                p.run_invariant(&mut s, 0);
                p.set_input(&mut s, 0, &xs);
                p.run_varying(&mut s, xs.len());
            } else {
                p.set_input(&mut s, 0, &xs);
                p.run_batch(&mut s, xs.len());
            }
            for (got, want) in p.output(&s, 0)[..xs.len()].iter().zip(&want) {
                assert!(
                    (got - want).abs() < 1e-14,
                    "split {split}: {got} vs {want} (b = 3, not 5)"
                );
            }
        }
    }

    #[test]
    fn batch_matches_point_and_reference() {
        let scope = Scope {
            states: vec!["x1".into(), "x2".into()],
            params: vec![],
            uncertain: vec![],
        };
        let mut g = Graph::new();
        let srcs = [
            "x2^2 - 6*x2 + sin(x1)*x2",
            "sin(x2)*cos(x2) - cos(x1) + sin(x1)",
            "max(x1, x2) - abs(x1)",
            "x1",
            "3",
            "atan2(x2, x1)/(1+x1^2)",
        ];
        let ids: Vec<NodeId> = srcs.iter().map(|s| g.parse(s, &scope).unwrap()).collect();
        let p = Program::compile(&g, &ids, 2);
        let mut s = p.scratch();
        let xs: Vec<f64> = (0..50).map(|i| -2.0 + 0.1 * i as f64).collect();
        let ys: Vec<f64> = (0..50).map(|i| 1.0 - 0.07 * i as f64).collect();
        p.set_input(&mut s, 0, &xs);
        p.set_input(&mut s, 1, &ys);
        p.run_batch(&mut s, 50);
        let mut out = vec![0.0; ids.len()];
        let mut s2 = p.scratch();
        for i in 0..50 {
            let pt = [xs[i], ys[i]];
            p.eval_point(&mut s2, &pt, &mut out);
            for (k, &id) in ids.iter().enumerate() {
                let r = g.eval(id, &pt);
                assert!((p.output(&s, k)[i] - r).abs() < 1e-14 * r.abs().max(1.0));
                assert!((out[k] - r).abs() < 1e-14 * r.abs().max(1.0));
            }
        }
    }
}
