//! The expression engine: parser with located errors, a hash-consed DAG with symbolic
//! differentiation, and a batched bytecode evaluator for the hot loops.

mod compile;
mod graph;
mod parse;

pub use compile::{BATCH, Program, Scratch};
pub use graph::{Bin, Graph, Node, NodeId, Scope, Un, eval_bin, eval_un, sign, step};
pub use parse::{Ast, BinaryOp, FUNCTIONS, ParseError, parse};
