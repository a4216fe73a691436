//! Limits of symbolic evaluation: a model that would unroll or inline without bound gets a
//! clear compile error instead of hanging the compiler or exhausting its memory.

/// Bounds on the work of reading one model. Every limit produces a compile error naming
/// it when exceeded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Iterations of one `for` loop (checked before the loop is unrolled).
    pub max_loop_iterations: u64,
    /// Evaluation steps (one per expression evaluated, plus one per scalar copied) for one
    /// kernel or constant: bounds the total unrolled work, e.g. of nested loops.
    pub max_steps: u64,
    /// Nodes of the model's expression DAG.
    pub max_nodes: usize,
    /// Nesting of inlined calls.
    pub max_call_depth: usize,
    /// Scalars in one array value or array type.
    pub max_array_scalars: usize,
    /// Syntactic nesting of one expression.
    pub max_nesting: usize,
    /// Nesting of expression evaluation, across inlined calls: bounds the evaluator's
    /// recursion (and so its stack use) whatever the model.
    pub max_eval_depth: usize,
    /// `rk4_steps` of continuous dynamics (each step repeats the dynamics four times in
    /// the generated code).
    pub max_rk4_steps: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_loop_iterations: 100_000,
            max_steps: 10_000_000,
            max_nodes: 500_000,
            max_call_depth: 64,
            max_array_scalars: 100_000,
            max_nesting: 256,
            max_eval_depth: 500,
            max_rk4_steps: 1_000,
        }
    }
}
