//! The expression language and its evaluation: `parse` (recursive descent, byte spans in
//! every error), `graph` (the hash-consed DAG with constant folding and symbolic
//! differentiation), `compile` (the batched bytecode evaluator for points), [`vmath`] (the batch evaluator's
//! vector sin, cos, exp, ln and tanh, with their accuracy against libm), [`interval`]
//! (outward-rounded, decorated interval arithmetic over the same graph, for boxes) and
//! [`wgsl`] (the graph as f32 WGSL statements, for the GPU heatmap). The
//! graph keeps an interval enclosure of every folded constant, so `graph` and `interval`
//! are one pair of modules, not two layers. This folder imports nothing else of the crate.

mod compile;
mod graph;
pub mod interval;
mod parse;
pub mod vmath;
pub mod wgsl;

pub use compile::{BATCH, Program, Scratch};
pub use graph::{
    Bin, Graph, Node, NodeId, Scope, Un, describe_non_finite, eval_bin, eval_un, nan_max, nan_min,
    sign, step,
};
pub use parse::{Ast, BinaryOp, FUNCTIONS, ParseError, parse};
