//! The engine's intermediate representation: a hash-consed scalar expression DAG
//! ([`Graph`]), its operator table ([`op`]), a reference interpreter ([`eval`]) and the
//! model it describes ([`ModelIr`]).

pub mod eval;
pub mod graph;
pub mod model;
pub mod op;

pub use eval::{evaluate, Inputs};
pub use graph::{Constant, Graph, Input, Node, NodeId};
pub use model::{Dims, ModelIr, TimeDomain};
pub use op::{BinaryOp, Syntax, UnaryOp};
