//! The validated model definition: the module's items and function bodies after name
//! resolution, as a small tree that the symbolic evaluator walks.
//!
//! Lowering from `syn` (see [`super::lower`]) has already rejected every construct outside
//! the model language, resolved every name (local variables to frame slots, constants and
//! functions to their indices, method names to [`Builtin`]s) and checked mutability. What
//! is left for evaluation is everything that depends on values: types and array lengths,
//! constness of conditions and indices, index ranges, and limits.
//!
//! Every node keeps a reference to the `syn` node it came from (`at`), so that an error
//! found later is spanned exactly at the offending source code.

use quote::ToTokens;

use crate::ir::{BinaryOp, UnaryOp};

/// The source of a node, for error spans: a reference into the parsed module.
pub type At<'a> = &'a dyn ToTokens;

/// Index of a local variable's slot in its function's frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Slot(pub u32);

/// Index of a module constant in [`ModelDef::consts`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ConstId(pub usize);

/// Index of a module function in [`ModelDef::fns`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FnId(pub usize);

/// Index of a type alias in [`ModelDef::aliases`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AliasId(pub usize);

/// The whole module.
pub struct ModelDef<'a> {
    /// The module's name.
    pub name: &'a syn::Ident,
    /// `const` items, in source order.
    pub consts: Vec<ConstDef<'a>>,
    /// `type` aliases, in source order.
    pub aliases: Vec<AliasDef<'a>>,
    /// All functions (helpers and kernels), in source order.
    pub fns: Vec<FnDef<'a>>,
    /// The functions marked with a kernel attribute, in source order.
    pub kernels: Vec<KernelDef<'a>>,
}

/// An expression evaluated without access to local variables (a constant's initialiser,
/// an array length, `rk4_steps`), with the frame size it needs for its own `let`s.
pub struct ConstExpr<'a> {
    /// The expression.
    pub expr: Expr<'a>,
    /// Number of slots of its frame.
    pub slots: u32,
}

/// `const NAME: ty = init;`
pub struct ConstDef<'a> {
    /// The name.
    pub name: &'a syn::Ident,
    /// The declared type.
    pub ty: TyExpr<'a>,
    /// The initialiser.
    pub init: ConstExpr<'a>,
}

/// `type NAME = ty;`
pub struct AliasDef<'a> {
    /// The name.
    pub name: &'a syn::Ident,
    /// The aliased type.
    pub ty: TyExpr<'a>,
}

/// A function of the module.
pub struct FnDef<'a> {
    /// The name.
    pub name: &'a syn::Ident,
    /// The whole signature, for errors about it.
    pub sig: &'a syn::Signature,
    /// Parameters in order.
    pub params: Vec<Param<'a>>,
    /// The declared return type (`None` for `-> ()`).
    pub ret: Option<TyExpr<'a>>,
    /// The body.
    pub body: Block<'a>,
    /// Number of slots of its frame (parameters and every `let` binding).
    pub slots: u32,
    /// Every call to another function of the module, with the call expression.
    pub calls: Vec<(FnId, At<'a>)>,
    /// Whether the function lies on a call cycle (reported once; calls to it evaluate to
    /// an error value without further messages).
    pub recursive: bool,
}

/// One parameter: a pattern and a type.
pub struct Param<'a> {
    /// What the argument is bound to.
    pub pat: Pat<'a>,
    /// The declared type (a borrow `&T` is recorded as `T`).
    pub ty: TyExpr<'a>,
    /// The whole `pat: ty`.
    pub at: At<'a>,
}

/// A binding pattern.
pub enum Pat<'a> {
    /// `name` or `mut name`.
    Bind(Slot),
    /// `_`
    Wild,
    /// `[a, b, c]`: destructures an array of exactly that length.
    Array(Vec<Pat<'a>>, At<'a>),
    /// `(a, b)`: destructures a tuple.
    Tuple(Vec<Pat<'a>>, At<'a>),
}

/// A type as written; array lengths are evaluated when the type is used.
pub struct TyExpr<'a> {
    /// The kind of type.
    pub kind: TyExprKind<'a>,
    /// The source.
    pub at: At<'a>,
}

/// The kinds of [`TyExpr`].
pub enum TyExprKind<'a> {
    /// `f64`
    F64,
    /// `usize`
    Usize,
    /// `bool`
    Bool,
    /// `[elem; len]`
    Array(Box<TyExpr<'a>>, Box<ConstExpr<'a>>),
    /// `(A, B, ...)`; `()` is the unit type.
    Tuple(Vec<TyExpr<'a>>),
    /// A `type` alias of the module.
    Alias(AliasId),
    /// A type that was already reported as unsupported.
    Error,
}

/// The role of a kernel function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum KernelRole {
    /// `#[dynamics(...)]`
    Dynamics,
    /// `#[stage_cost]`
    StageCost,
    /// `#[terminal_cost]`
    TerminalCost,
    /// `#[path_constraint]`
    PathConstraint,
    /// `#[terminal_constraint]`
    TerminalConstraint,
}

impl KernelRole {
    /// All roles, in the order a model lists them.
    pub const ALL: [KernelRole; 5] = [
        KernelRole::Dynamics,
        KernelRole::StageCost,
        KernelRole::TerminalCost,
        KernelRole::PathConstraint,
        KernelRole::TerminalConstraint,
    ];

    /// The attribute's name.
    pub fn attribute(self) -> &'static str {
        match self {
            KernelRole::Dynamics => "dynamics",
            KernelRole::StageCost => "stage_cost",
            KernelRole::TerminalCost => "terminal_cost",
            KernelRole::PathConstraint => "path_constraint",
            KernelRole::TerminalConstraint => "terminal_constraint",
        }
    }

    /// The role whose attribute is called `name`.
    pub fn from_attribute(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.attribute() == name)
    }

    /// Whether the kernel is evaluated at the end of the horizon: it takes `(x, p)`
    /// instead of `(x, u, p)`.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            KernelRole::TerminalCost | KernelRole::TerminalConstraint
        )
    }
}

/// The arguments of `#[dynamics(...)]`.
pub enum DynamicsKind {
    /// `#[dynamics(discrete)]`
    Discrete,
    /// `#[dynamics(continuous, rk4_steps = K)]`
    Continuous {
        /// `K`.
        rk4_steps: Rk4Steps,
    },
}

/// The value of `rk4_steps`: a literal or a usize constant of the module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rk4Steps {
    /// `rk4_steps = 4`
    Literal(u64),
    /// `rk4_steps = STEPS`
    Const(ConstId),
}

/// A function marked with a kernel attribute.
pub struct KernelDef<'a> {
    /// Which kernel.
    pub role: KernelRole,
    /// The function.
    pub func: FnId,
    /// The attribute, for errors about it.
    pub attr: &'a syn::Attribute,
    /// For `#[dynamics]`: discrete or continuous.
    pub dynamics: Option<DynamicsKind>,
}

/// A `{ ... }` block.
pub struct Block<'a> {
    /// Statements in order.
    pub stmts: Vec<Stmt<'a>>,
    /// The trailing expression (the block's value), if any.
    pub tail: Option<Box<Expr<'a>>>,
    /// The source.
    pub at: At<'a>,
}

/// A statement.
pub enum Stmt<'a> {
    /// `let pat: ty = init;`
    Let {
        /// What is bound.
        pat: Pat<'a>,
        /// The annotated type, if any.
        ty: Option<TyExpr<'a>>,
        /// The value.
        init: Expr<'a>,
    },
    /// An expression (its value, if any, is dropped).
    Expr(Expr<'a>),
}

/// An expression.
pub struct Expr<'a> {
    /// The kind of expression.
    pub kind: ExprKind<'a>,
    /// The source.
    pub at: At<'a>,
}

/// Unary operators of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    /// `-a` (f64)
    Neg,
    /// `!a` (bool)
    Not,
}

/// Binary operators of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `%` (usize only)
    Rem,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `&&`
    And,
    /// `||`
    Or,
}

impl BinOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Rem => "%",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::And => "&&",
            BinOp::Or => "||",
        }
    }

    /// Whether the operator is arithmetic (`+ - * / %`).
    pub fn is_arithmetic(self) -> bool {
        matches!(
            self,
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Rem
        )
    }
}

/// The target of an `as` cast.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CastTy {
    /// `as f64`
    F64,
    /// `as usize`
    Usize,
    /// `as i32`: only meaningful in the exponent of `powi`.
    I32,
}

/// A function of the language that is not a module function: an `f64` method or
/// `nmpc::sinc`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    /// `a.sin()`, ..., `nmpc::sinc(a)`: one f64 argument.
    Unary(UnaryOp),
    /// `a.atan2(b)`, `a.min(b)`, ...: two f64 arguments (`min` and `max` also take two
    /// usize arguments).
    Binary(BinaryOp),
    /// `a.powi(n)` with a constant integer `n`.
    Powi,
    /// `a.len()` of an array: a usize constant.
    Len,
}

/// `for var in range { body }`
pub struct For<'a> {
    /// The loop variable (a usize constant in each unrolled iteration).
    pub var: Pat<'a>,
    /// What is iterated over.
    pub range: Range<'a>,
    /// The body.
    pub body: Box<Block<'a>>,
}

/// `a..b`, `a..=b`, optionally followed by `.rev()` and `.step_by(k)` in any order.
pub struct Range<'a> {
    /// `a`
    pub start: Box<Expr<'a>>,
    /// `b`
    pub end: Box<Expr<'a>>,
    /// `..=`
    pub inclusive: bool,
    /// The iterator adapters applied to the range, in order.
    pub adapters: Vec<Adapter<'a>>,
    /// The whole iterable expression.
    pub at: At<'a>,
}

/// An iterator adapter of a loop range.
pub enum Adapter<'a> {
    /// `.rev()`
    Rev,
    /// `.step_by(k)`
    StepBy(Box<Expr<'a>>),
}

/// The target of an assignment: a local variable, possibly indexed (`a[i][j]`).
pub struct Place<'a> {
    /// The variable.
    pub root: Slot,
    /// The indices, outermost first.
    pub indices: Vec<Expr<'a>>,
}

/// The kinds of [`Expr`].
pub enum ExprKind<'a> {
    /// An expression that was already reported as erroneous; evaluates to an error value.
    Error,
    /// An f64 literal (or an f64 constant such as `std::f64::consts::PI`).
    Float(f64),
    /// An integer literal (a usize).
    Int(u64),
    /// `true` / `false`
    Bool(bool),
    /// A local variable or parameter.
    Local(Slot),
    /// A module constant.
    Const(ConstId),
    /// `op a`
    Unary(UnOp, Box<Expr<'a>>),
    /// `a op b`
    Binary(BinOp, Box<Expr<'a>>, Box<Expr<'a>>),
    /// `a as ty`
    Cast(Box<Expr<'a>>, CastTy),
    /// `a[i]`
    Index(Box<Expr<'a>>, Box<Expr<'a>>),
    /// `[a, b, c]`
    Array(Vec<Expr<'a>>),
    /// `[a; n]`
    Repeat(Box<Expr<'a>>, Box<ConstExpr<'a>>),
    /// `(a, b, ...)`; `()` is the unit value.
    Tuple(Vec<Expr<'a>>),
    /// `t.0`
    Field(Box<Expr<'a>>, usize),
    /// A call of a module function (inlined).
    Call(FnId, Vec<Expr<'a>>),
    /// A call of a builtin; for methods the receiver is the first argument.
    Builtin(Builtin, Vec<Expr<'a>>),
    /// `if cond { then } else otherwise`
    If(Box<Expr<'a>>, Box<Block<'a>>, Option<Box<Expr<'a>>>),
    /// `{ ... }`
    Block(Box<Block<'a>>),
    /// `for`
    For(For<'a>),
    /// `place = value` (`op` is `None`) or `place op= value`.
    Assign(Place<'a>, Option<BinOp>, Box<Expr<'a>>),
    /// `return` / `return e`
    Return(Option<Box<Expr<'a>>>),
    /// `break`
    Break,
    /// `continue`
    Continue,
}
