//! The symbolic evaluator: runs the lowered model code with f64 values as DAG nodes.
//!
//! Evaluation follows Rust's semantics statement by statement: `let` bindings with
//! shadowing and block scoping (resolved to frame slots by lowering), mutation, arrays as
//! values, `for` loops unrolled iteration by iteration, `if` on compile-time constant
//! conditions taking one branch, calls inlined with their arguments copied into a fresh
//! frame. Because every integer and bool is a compile-time constant and every f64 is a DAG
//! node, the result of a kernel is its output as scalar expressions of the inputs.
//!
//! Errors are reported with [`Diagnostics::once`] (an unrolled loop or a helper called many
//! times meets the same error repeatedly) and turn the value into [`Value::Poison`], which
//! propagates silently, so evaluation continues and reports independent errors too.
//! Exceeding a [`Limits`] bound aborts the current kernel.

use crate::front::ast::*;
use crate::front::diag::Diagnostics;
use crate::ir::{Graph, Input, NodeId, UnaryOp};

use super::limits::Limits;
use super::value::{mismatch, Ty, Value};

/// A non-local exit from an expression.
pub enum Interrupt<'a> {
    /// `break`
    Break,
    /// `continue`
    Continue,
    /// `return value`, with the returned expression for error messages.
    Return(Value, At<'a>),
    /// A limit was exceeded (already reported): stop evaluating the current kernel.
    Abort,
}

/// The result of evaluating something.
pub type Flow<'a, T> = Result<T, Interrupt<'a>>;

/// The local variables of one function invocation.
struct Frame {
    slots: Vec<Option<Value>>,
}

impl Frame {
    fn new(slots: u32) -> Self {
        Frame {
            slots: vec![None; slots as usize],
        }
    }

    fn get(&self, s: Slot) -> &Value {
        // Lowering guarantees that a slot is bound before it is read; an unbound slot can
        // only follow an error, so it reads as poison.
        self.slots[s.0 as usize].as_ref().unwrap_or(&Value::Poison)
    }

    fn set(&mut self, s: Slot, v: Value) {
        self.slots[s.0 as usize] = Some(v);
    }
}

enum ConstState {
    Pending,
    Evaluating,
    Done(Value),
}

/// Why an index path could not be followed.
enum Nav {
    /// The index at this depth is out of range for an array of this type.
    OutOfRange(usize, u64, Ty),
    /// The value at this depth is not an array.
    NotArray(usize, Ty),
    /// The value at this depth is poison (already reported).
    Poison,
}

fn navigate<'v>(mut v: &'v Value, path: &[u64]) -> Result<&'v Value, Nav> {
    for (depth, &i) in path.iter().enumerate() {
        match v {
            Value::Array(items) => match usize::try_from(i).ok().and_then(|i| items.get(i)) {
                Some(item) => v = item,
                None => return Err(Nav::OutOfRange(depth, i, v.ty())),
            },
            Value::Poison => return Err(Nav::Poison),
            other => return Err(Nav::NotArray(depth, other.ty())),
        }
    }
    Ok(v)
}

fn navigate_mut<'v>(mut v: &'v mut Value, path: &[u64]) -> Option<&'v mut Value> {
    for &i in path {
        match v {
            Value::Array(items) => v = items.get_mut(usize::try_from(i).ok()?)?,
            _ => return None,
        }
    }
    Some(v)
}

/// What a compile-time usize is used for, in error messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Index,
    LoopBound,
    LoopStep,
    Length,
}

impl Role {
    fn noun(self) -> &'static str {
        match self {
            Role::Index => "array index",
            Role::LoopBound => "loop bound",
            Role::LoopStep => "loop step",
            Role::Length => "array length",
        }
    }

    fn plural(self) -> &'static str {
        match self {
            Role::Index => "array indices",
            Role::LoopBound => "loop bounds",
            Role::LoopStep => "loop steps",
            Role::Length => "array lengths",
        }
    }

    fn with_article(self) -> &'static str {
        match self {
            Role::Index => "an array index",
            Role::LoopBound => "a loop bound",
            Role::LoopStep => "a loop step",
            Role::Length => "an array length",
        }
    }
}

fn scalar_count(v: &Value) -> u64 {
    match v {
        Value::Array(items) | Value::Tuple(items) => {
            items.iter().map(scalar_count).sum::<u64>().max(1)
        }
        _ => 1,
    }
}

/// The evaluator of one model: owns the DAG that all kernels are built in.
pub struct Evaluator<'d, 'a> {
    def: &'d ModelDef<'a>,
    /// The expression DAG of the model.
    pub graph: Graph,
    diag: &'d mut Diagnostics,
    limits: Limits,
    consts: Vec<ConstState>,
    steps: u64,
    call_depth: usize,
    /// Current recursion depth of [`Evaluator::expr`].
    depth: usize,
    alias_depth: usize,
    /// The `for` loops being unrolled, outermost first (the step limit names the
    /// outermost).
    loops: Vec<At<'a>>,
    /// Set once the node limit was reported: every later kernel aborts at once.
    nodes_exceeded: bool,
}

impl<'d, 'a> Evaluator<'d, 'a> {
    /// An evaluator of `def` reporting into `diag`.
    pub fn new(def: &'d ModelDef<'a>, diag: &'d mut Diagnostics, limits: Limits) -> Self {
        let consts = def.consts.iter().map(|_| ConstState::Pending).collect();
        Evaluator {
            def,
            graph: Graph::new(),
            diag,
            limits,
            consts,
            steps: 0,
            call_depth: 0,
            depth: 0,
            alias_depth: 0,
            loops: Vec::new(),
            nodes_exceeded: false,
        }
    }

    /// The diagnostics, for callers that check what they evaluate.
    pub fn diag(&mut self) -> &mut Diagnostics {
        self.diag
    }

    /// The limits in force.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    fn error(&mut self, at: At<'a>, message: impl Into<String>) -> Value {
        self.diag.once(at, message);
        Value::Poison
    }

    /// Starts a new unit of work (a kernel or a constant) with a fresh step budget.
    fn begin(&mut self) {
        self.steps = 0;
        self.loops.clear();
        self.call_depth = 0;
        self.depth = 0;
    }

    fn charge(&mut self, n: u64, at: At<'a>) -> Flow<'a, ()> {
        self.steps = self.steps.saturating_add(n);
        if self.steps > self.limits.max_steps {
            let at = self.loops.first().copied().unwrap_or(at);
            self.diag.once(
                at,
                format!(
                    "symbolic evaluation exceeds the limit of {} steps here: the model unrolls \
                     to too much code (reduce the loop bounds, or the sizes of the arrays)",
                    self.limits.max_steps
                ),
            );
            return Err(Interrupt::Abort);
        }
        Ok(())
    }

    fn check_nodes(&mut self, at: At<'a>) -> Flow<'a, ()> {
        if self.graph.len() > self.limits.max_nodes {
            if !self.nodes_exceeded {
                self.nodes_exceeded = true;
                let at = self.loops.first().copied().unwrap_or(at);
                self.diag.once(
                    at,
                    format!(
                        "the model's expressions exceed the limit of {} DAG nodes here: the \
                         model unrolls to too much code",
                        self.limits.max_nodes
                    ),
                );
            }
            return Err(Interrupt::Abort);
        }
        Ok(())
    }

    fn real(&mut self, n: NodeId, at: At<'a>) -> Flow<'a, Value> {
        self.check_nodes(at)?;
        Ok(Value::Real(n))
    }

    // ----- constants and types -------------------------------------------------------

    /// Evaluates every constant of the module (so that errors in unused constants are
    /// reported too).
    pub fn check_consts(&mut self) {
        for (i, c) in self.def.consts.iter().enumerate() {
            self.begin();
            let _ = self.const_value(ConstId(i), c.name);
        }
    }

    /// The value of a module constant, evaluated on first use.
    pub fn const_value(&mut self, id: ConstId, at: At<'a>) -> Flow<'a, Value> {
        let def = self.def;
        let c = &def.consts[id.0];
        match &self.consts[id.0] {
            ConstState::Done(v) => return Ok(v.clone()),
            ConstState::Evaluating => {
                return Ok(self.error(
                    at,
                    format!("the constant `{}` is defined in terms of itself", c.name),
                ))
            }
            ConstState::Pending => {}
        }
        self.consts[id.0] = ConstState::Evaluating;
        let value = match self.eval_const_expr(&c.init) {
            Ok(v) => v,
            Err(i) => {
                self.consts[id.0] = ConstState::Done(Value::Poison);
                return Err(i);
            }
        };
        let ty = match self.resolve_ty(&c.ty) {
            Ok(t) => t,
            Err(i) => {
                self.consts[id.0] = ConstState::Done(Value::Poison);
                return Err(i);
            }
        };
        let value = if !value.ty().fits(&ty) {
            self.error(
                c.init.expr.at,
                mismatch(&format!("the type of `{}`", c.name), &ty, &value.ty()),
            )
        } else if !self.is_constant(&value) {
            self.error(
                c.init.expr.at,
                format!(
                    "the constant `{}` does not evaluate to a finite number (check divisions by \
                     zero and the domains of `ln`, `sqrt` and `powf`)",
                    c.name
                ),
            )
        } else {
            value
        };
        self.consts[id.0] = ConstState::Done(value.clone());
        Ok(value)
    }

    fn is_constant(&self, v: &Value) -> bool {
        match v {
            Value::Real(n) => self.graph.const_value(*n).is_some(),
            Value::Array(items) | Value::Tuple(items) => items.iter().all(|i| self.is_constant(i)),
            _ => true,
        }
    }

    fn eval_const_expr(&mut self, ce: &ConstExpr<'a>) -> Flow<'a, Value> {
        let mut frame = Frame::new(ce.slots);
        match self.expr(&mut frame, &ce.expr) {
            Ok(v) => Ok(v),
            Err(Interrupt::Abort) => Err(Interrupt::Abort),
            // Lowering rejects `return`, `break` and `continue` outside functions and loops.
            Err(_) => Ok(Value::Poison),
        }
    }

    /// A constant expression that must be a usize (an array length); `None` after an
    /// error.
    fn const_usize(&mut self, ce: &ConstExpr<'a>, role: Role) -> Flow<'a, Option<u64>> {
        let mut frame = Frame::new(ce.slots);
        match self.int(&mut frame, &ce.expr, role) {
            Ok(v) => Ok(v),
            Err(Interrupt::Abort) => Err(Interrupt::Abort),
            Err(_) => Ok(None),
        }
    }

    /// The type a type expression denotes; [`Ty::Unknown`] after an error.
    pub fn resolve_ty(&mut self, t: &TyExpr<'a>) -> Flow<'a, Ty> {
        Ok(match &t.kind {
            TyExprKind::F64 => Ty::F64,
            TyExprKind::Usize => Ty::Usize,
            TyExprKind::Bool => Ty::Bool,
            TyExprKind::Error => Ty::Unknown,
            TyExprKind::Tuple(items) if items.is_empty() => Ty::Unit,
            TyExprKind::Tuple(items) => {
                let mut tys = Vec::with_capacity(items.len());
                for t in items {
                    tys.push(self.resolve_ty(t)?);
                }
                Ty::Tuple(tys)
            }
            TyExprKind::Alias(id) => {
                if self.alias_depth > 32 {
                    self.error(
                        t.at,
                        "this type alias expands too deeply (is it recursive?)",
                    );
                    return Ok(Ty::Unknown);
                }
                let def = self.def;
                self.alias_depth += 1;
                let r = self.resolve_ty(&def.aliases[id.0].ty);
                self.alias_depth -= 1;
                r?
            }
            TyExprKind::Array(elem, len) => {
                let elem = self.resolve_ty(elem)?;
                let Some(n) = self.const_usize(len, Role::Length)? else {
                    return Ok(Ty::Unknown);
                };
                let ty = Ty::Array(Box::new(elem), n as usize);
                if ty.scalars() > self.limits.max_array_scalars {
                    self.error(
                        t.at,
                        format!(
                            "this array type has {} elements; the limit is {}",
                            ty.scalars(),
                            self.limits.max_array_scalars
                        ),
                    );
                    return Ok(Ty::Unknown);
                }
                ty
            }
        })
    }

    // ----- functions -----------------------------------------------------------------

    /// Evaluates a kernel: calls `f` with `args` (already of the declared types) as the
    /// root of a new unit of work. `None` if evaluation was aborted by a limit.
    pub fn kernel(&mut self, f: FnId, args: Vec<Value>) -> Option<Value> {
        self.begin();
        if self.nodes_exceeded {
            return None;
        }
        let def = self.def;
        let arg_at: Vec<At<'a>> = def.fns[f.0].params.iter().map(|p| p.at).collect();
        self.call(f, args, &arg_at, def.fns[f.0].name).ok()
    }

    /// Inlines a call of the module function `f`: binds the arguments (checking their
    /// types) in a fresh frame, evaluates the body, and checks the returned value against
    /// the declared return type.
    fn call(
        &mut self,
        f: FnId,
        args: Vec<Value>,
        arg_at: &[At<'a>],
        at: At<'a>,
    ) -> Flow<'a, Value> {
        let def = self.def;
        let func = &def.fns[f.0];
        if func.recursive {
            // Reported once by the call-graph check.
            return Ok(Value::Poison);
        }
        if self.call_depth >= self.limits.max_call_depth {
            self.diag.once(
                at,
                format!(
                    "calls nest deeper than {} levels here; the limit keeps inlining finite",
                    self.limits.max_call_depth
                ),
            );
            return Err(Interrupt::Abort);
        }
        let mut frame = Frame::new(func.slots);
        for (k, ((param, value), &a)) in func.params.iter().zip(args).zip(arg_at).enumerate() {
            let ty = self.resolve_ty(&param.ty)?;
            let value = if value.ty().fits(&ty) {
                value
            } else {
                self.error(
                    a,
                    mismatch(
                        &format!("argument {} of `{}`", k + 1, func.name),
                        &ty,
                        &value.ty(),
                    ),
                )
            };
            self.bind(&mut frame, &param.pat, value);
        }
        self.call_depth += 1;
        let result = self.block(&mut frame, &func.body);
        self.call_depth -= 1;
        let (value, value_at) = match result {
            Ok(v) => (v, func.body.tail.as_ref().map(|t| t.at)),
            Err(Interrupt::Return(v, at)) => (v, Some(at)),
            Err(Interrupt::Abort) => return Err(Interrupt::Abort),
            // Lowering rejects `break` and `continue` outside loops.
            Err(_) => (Value::Poison, None),
        };
        let expected = match &func.ret {
            Some(t) => self.resolve_ty(t)?,
            None => Ty::Unit,
        };
        let found = value.ty();
        if found.fits(&expected) {
            return Ok(value);
        }
        let what = format!("the return type of `{}`", func.name);
        Ok(match (value_at, &func.ret) {
            (Some(v_at), _) => self.error(v_at, mismatch(&what, &expected, &found)),
            (None, Some(ret)) => self.error(
                ret.at,
                format!(
                    "`{}` must return `{expected}`, but its body has no trailing expression \
                     (is there a `;` after the last expression?)",
                    func.name
                ),
            ),
            (None, None) => self.error(func.name, mismatch(&what, &expected, &found)),
        })
    }

    fn bind(&mut self, frame: &mut Frame, pat: &Pat<'a>, value: Value) {
        match pat {
            Pat::Bind(s) => frame.set(*s, value),
            Pat::Wild => {}
            Pat::Tuple(pats, at) => match value {
                Value::Tuple(items) if items.len() == pats.len() => {
                    for (p, v) in pats.iter().zip(items) {
                        self.bind(frame, p, v);
                    }
                }
                Value::Poison => {
                    for p in pats {
                        self.bind(frame, p, Value::Poison);
                    }
                }
                other => {
                    self.error(
                        *at,
                        format!(
                            "this pattern destructures a tuple of {} elements, but the value is \
                             `{}`",
                            pats.len(),
                            other.ty()
                        ),
                    );
                    for p in pats {
                        self.bind(frame, p, Value::Poison);
                    }
                }
            },
            Pat::Array(pats, at) => match value {
                Value::Array(items) if items.len() == pats.len() => {
                    for (p, v) in pats.iter().zip(items) {
                        self.bind(frame, p, v);
                    }
                }
                Value::Poison => {
                    for p in pats {
                        self.bind(frame, p, Value::Poison);
                    }
                }
                other => {
                    self.error(
                        *at,
                        format!(
                            "this pattern destructures an array of {} elements, but the value \
                             is `{}`",
                            pats.len(),
                            other.ty()
                        ),
                    );
                    for p in pats {
                        self.bind(frame, p, Value::Poison);
                    }
                }
            },
        }
    }

    // ----- statements ----------------------------------------------------------------

    fn block(&mut self, frame: &mut Frame, b: &Block<'a>) -> Flow<'a, Value> {
        for s in &b.stmts {
            match s {
                Stmt::Let { pat, ty, init } => {
                    let value = self.expr(frame, init)?;
                    let value = match ty {
                        Some(t) => {
                            let ty = self.resolve_ty(t)?;
                            if value.ty().fits(&ty) {
                                value
                            } else {
                                self.error(
                                    init.at,
                                    mismatch("the type annotation", &ty, &value.ty()),
                                )
                            }
                        }
                        None => value,
                    };
                    self.bind(frame, pat, value);
                }
                Stmt::Expr(e) => {
                    self.expr(frame, e)?;
                }
            }
        }
        match &b.tail {
            Some(t) => self.expr(frame, t),
            None => Ok(Value::Unit),
        }
    }

    fn assign(
        &mut self,
        frame: &mut Frame,
        place: &Place<'a>,
        op: Option<BinOp>,
        value: &Expr<'a>,
        at: At<'a>,
    ) -> Flow<'a, ()> {
        let new = self.expr(frame, value)?;
        let mut path = Vec::with_capacity(place.indices.len());
        for i in &place.indices {
            match self.int(frame, i, Role::Index)? {
                Some(n) => path.push(n),
                None => return Ok(()),
            }
        }
        let old = match navigate(frame.get(place.root), &path) {
            Ok(v) => v.clone(),
            Err(nav) => {
                let levels: Vec<At<'a>> = place.indices.iter().map(|i| i.at).collect();
                self.nav_error(nav, &levels, at);
                return Ok(());
            }
        };
        let new = match op {
            Some(op) => self.binary(op, old.clone(), new, at)?,
            None => new,
        };
        let new = if new.ty().fits(&old.ty()) {
            new
        } else {
            self.error(
                value.at,
                mismatch("the assigned place", &old.ty(), &new.ty()),
            )
        };
        let root = frame.slots[place.root.0 as usize].get_or_insert(Value::Poison);
        if let Some(slot) = navigate_mut(root, &path) {
            *slot = new;
        }
        Ok(())
    }

    /// Reports why an index path failed; `levels[k]` is the source of the k-th indexing.
    fn nav_error(&mut self, nav: Nav, levels: &[At<'a>], at: At<'a>) {
        match nav {
            Nav::Poison => {}
            Nav::OutOfRange(depth, i, ty) => {
                let valid = match &ty {
                    Ty::Array(_, 0) => "the array is empty".to_string(),
                    Ty::Array(_, n) => format!("valid indices are 0..{n}"),
                    _ => String::new(),
                };
                self.error(
                    levels.get(depth).copied().unwrap_or(at),
                    format!(
                        "index out of range: the index is {i} but the array is `{ty}` ({valid})"
                    ),
                );
            }
            Nav::NotArray(depth, ty) => {
                self.error(
                    levels.get(depth).copied().unwrap_or(at),
                    format!("cannot index into a value of type `{ty}`"),
                );
            }
        }
    }

    fn for_loop(&mut self, frame: &mut Frame, f: &For<'a>, at: At<'a>) -> Flow<'a, ()> {
        let start = self.int(frame, &f.range.start, Role::LoopBound)?;
        let end = self.int(frame, &f.range.end, Role::LoopBound)?;
        let mut steps = Vec::new();
        for a in &f.range.adapters {
            if let Adapter::StepBy(k) = a {
                match self.int(frame, k, Role::LoopStep)? {
                    Some(0) => {
                        self.error(
                            k.at,
                            "`step_by(0)` never advances: the step must be at least 1",
                        );
                        return Ok(());
                    }
                    Some(k) => steps.push(k),
                    None => return Ok(()),
                }
            }
        }
        let (Some(start), Some(end)) = (start, end) else {
            return Ok(());
        };
        let mut count = if f.range.inclusive {
            if end >= start {
                (end - start).saturating_add(1)
            } else {
                0
            }
        } else {
            end.saturating_sub(start)
        };
        for &k in &steps {
            count = count.div_ceil(k);
        }
        if count > self.limits.max_loop_iterations {
            self.error(
                f.range.at,
                format!(
                    "this loop unrolls to {count} iterations; the limit is {}",
                    self.limits.max_loop_iterations
                ),
            );
            return Ok(());
        }
        let mut seq: Vec<u64> = if f.range.inclusive {
            (start..=end).collect()
        } else {
            (start..end).collect()
        };
        let mut steps = steps.into_iter();
        for a in &f.range.adapters {
            match a {
                Adapter::Rev => seq.reverse(),
                Adapter::StepBy(_) => {
                    let k = steps.next().expect("one step per adapter") as usize;
                    seq = seq.into_iter().step_by(k).collect();
                }
            }
        }
        self.loops.push(at);
        let mut result = Ok(());
        for i in seq {
            if let Err(e) = self.charge(1, at) {
                result = Err(e);
                break;
            }
            self.bind(frame, &f.var, Value::Int(i));
            match self.block(frame, &f.body) {
                Ok(_) | Err(Interrupt::Continue) => {}
                Err(Interrupt::Break) => break,
                Err(other) => {
                    result = Err(other);
                    break;
                }
            }
        }
        self.loops.pop();
        result
    }

    // ----- expressions ---------------------------------------------------------------

    /// Evaluates an expression. This is the recursion of evaluation, so it only
    /// dispatches (larger cases live in their own functions) and keeps its stack frame
    /// small; the depth is bounded by [`Limits::max_eval_depth`].
    fn expr(&mut self, frame: &mut Frame, e: &Expr<'a>) -> Flow<'a, Value> {
        self.charge(1, e.at)?;
        if self.depth >= self.limits.max_eval_depth {
            self.diag.once(
                e.at,
                format!(
                    "evaluation nests deeper than {} levels here (deeply nested expressions or \
                     calls); split the expression with `let` bindings",
                    self.limits.max_eval_depth
                ),
            );
            return Err(Interrupt::Abort);
        }
        self.depth += 1;
        let r = self.expr_kind(frame, e);
        self.depth -= 1;
        r
    }

    fn expr_kind(&mut self, frame: &mut Frame, e: &Expr<'a>) -> Flow<'a, Value> {
        let at = e.at;
        match &e.kind {
            ExprKind::Error => Ok(Value::Poison),
            ExprKind::Float(v) => {
                let n = self.graph.constant(*v);
                self.real(n, at)
            }
            ExprKind::Int(n) => Ok(Value::Int(*n)),
            ExprKind::Bool(b) => Ok(Value::Bool(*b)),
            ExprKind::Local(s) => self.local(frame, *s, at),
            ExprKind::Const(id) => self.constant(*id, at),
            ExprKind::Unary(op, a) => {
                let v = self.expr(frame, a)?;
                self.unary(*op, v, at)
            }
            ExprKind::Binary(op @ (BinOp::And | BinOp::Or), a, b) => self.logic(frame, *op, a, b),
            ExprKind::Binary(op, a, b) => {
                let x = self.expr(frame, a)?;
                let y = self.expr(frame, b)?;
                self.binary(*op, x, y, at)
            }
            ExprKind::Cast(a, ty) => self.cast(frame, a, *ty, at),
            ExprKind::Index(..) => self.index(frame, e),
            ExprKind::Array(items) => self.array(frame, items),
            ExprKind::Repeat(elem, len) => self.repeat(frame, elem, len, at),
            ExprKind::Tuple(items) => self.tuple(frame, items),
            ExprKind::Field(base, k) => self.field(frame, base, *k, at),
            ExprKind::Call(f, args) => self.call_expr(frame, *f, args, at),
            ExprKind::Builtin(b, args) => self.builtin(frame, *b, args, at),
            ExprKind::If(cond, then, otherwise) => self.if_expr(frame, cond, then, otherwise),
            ExprKind::Block(b) => self.block(frame, b),
            ExprKind::For(f) => {
                self.for_loop(frame, f, at)?;
                Ok(Value::Unit)
            }
            ExprKind::Assign(place, op, value) => {
                self.assign(frame, place, *op, value, at)?;
                Ok(Value::Unit)
            }
            ExprKind::Return(v) => {
                let (value, v_at) = match v {
                    Some(x) => (self.expr(frame, x)?, x.at),
                    None => (Value::Unit, at),
                };
                Err(Interrupt::Return(value, v_at))
            }
            ExprKind::Break => Err(Interrupt::Break),
            ExprKind::Continue => Err(Interrupt::Continue),
        }
    }

    /// Reads a local variable (a copy: arrays are values).
    fn local(&mut self, frame: &Frame, s: Slot, at: At<'a>) -> Flow<'a, Value> {
        let v = frame.get(s);
        let n = scalar_count(v);
        let v = v.clone();
        self.charge(n, at)?;
        Ok(v)
    }

    fn constant(&mut self, id: ConstId, at: At<'a>) -> Flow<'a, Value> {
        let v = self.const_value(id, at)?;
        if let Value::Array(_) = v {
            self.charge(scalar_count(&v), at)?;
        }
        Ok(v)
    }

    /// `[a, b, c]`: all elements must have one type.
    fn array(&mut self, frame: &mut Frame, items: &[Expr<'a>]) -> Flow<'a, Value> {
        let mut values = Vec::with_capacity(items.len());
        let mut elem_ty: Option<Ty> = None;
        for item in items {
            let v = self.expr(frame, item)?;
            let ty = v.ty();
            let v = match &elem_ty {
                Some(t) if !ty.fits(t) => self.error(
                    item.at,
                    mismatch("an array element (all elements have one type)", t, &ty),
                ),
                Some(_) => v,
                None => {
                    if ty != Ty::Unknown {
                        elem_ty = Some(ty);
                    }
                    v
                }
            };
            values.push(v);
        }
        Ok(Value::Array(values))
    }

    /// `[e; n]`
    fn repeat(
        &mut self,
        frame: &mut Frame,
        elem: &Expr<'a>,
        len: &ConstExpr<'a>,
        at: At<'a>,
    ) -> Flow<'a, Value> {
        let v = self.expr(frame, elem)?;
        let Some(n) = self.const_usize(len, Role::Length)? else {
            return Ok(Value::Poison);
        };
        let total = scalar_count(&v).saturating_mul(n);
        if total > self.limits.max_array_scalars as u64 {
            return Ok(self.error(
                at,
                format!(
                    "this array has {total} elements; the limit is {}",
                    self.limits.max_array_scalars
                ),
            ));
        }
        self.charge(total, at)?;
        Ok(Value::Array(vec![v; n as usize]))
    }

    /// `(a, b)`; `()` is the unit value.
    fn tuple(&mut self, frame: &mut Frame, items: &[Expr<'a>]) -> Flow<'a, Value> {
        if items.is_empty() {
            return Ok(Value::Unit);
        }
        let mut values = Vec::with_capacity(items.len());
        for item in items {
            values.push(self.expr(frame, item)?);
        }
        Ok(Value::Tuple(values))
    }

    /// `t.k`
    fn field(
        &mut self,
        frame: &mut Frame,
        base: &Expr<'a>,
        k: usize,
        at: At<'a>,
    ) -> Flow<'a, Value> {
        Ok(match self.expr(frame, base)? {
            Value::Tuple(mut items) if k < items.len() => items.swap_remove(k),
            Value::Poison => Value::Poison,
            other => self.error(
                at,
                format!("no field `{k}` on a value of type `{}`", other.ty()),
            ),
        })
    }

    /// A call of a module function: the arguments are evaluated, then the call inlined.
    fn call_expr(
        &mut self,
        frame: &mut Frame,
        f: FnId,
        args: &[Expr<'a>],
        at: At<'a>,
    ) -> Flow<'a, Value> {
        let mut values = Vec::with_capacity(args.len());
        for a in args {
            values.push(self.expr(frame, a)?);
        }
        let arg_at: Vec<At<'a>> = args.iter().map(|a| a.at).collect();
        self.call(f, values, &arg_at, at)
    }

    /// `if` on a compile-time constant condition: only the taken branch is evaluated.
    fn if_expr(
        &mut self,
        frame: &mut Frame,
        cond: &Expr<'a>,
        then: &Block<'a>,
        otherwise: &Option<Box<Expr<'a>>>,
    ) -> Flow<'a, Value> {
        Ok(match self.expr(frame, cond)? {
            Value::Bool(true) => self.block(frame, then)?,
            Value::Bool(false) => match otherwise {
                Some(o) => self.expr(frame, o)?,
                None => Value::Unit,
            },
            Value::Poison => Value::Poison,
            other => self.error(
                cond.at,
                format!(
                    "`if` conditions must be compile-time constant bools, found `{}`",
                    other.ty()
                ),
            ),
        })
    }

    /// `a[i][j]...`: the indices are evaluated, then the element is read. When the indexed
    /// value is a local variable, the element is read in place (not by copying the whole
    /// array first), so indexing into large arrays in a loop stays linear.
    fn index(&mut self, frame: &mut Frame, e: &Expr<'a>) -> Flow<'a, Value> {
        // The chain of indexing expressions down to the indexed base: for `m[i][j]`, the
        // levels are `m[i]` (index `i`) and `m[i][j]` (index `j`).
        let mut levels: Vec<(&Expr<'a>, At<'a>)> = Vec::new();
        let mut base = e;
        while let ExprKind::Index(b, i) = &base.kind {
            levels.push((i, base.at));
            base = b;
        }
        levels.reverse();
        let (root, owned) = match &base.kind {
            ExprKind::Local(s) => (Some(*s), Value::Unit),
            _ => (None, self.expr(frame, base)?),
        };
        let mut path = Vec::with_capacity(levels.len());
        for (i, _) in &levels {
            match self.int(frame, i, Role::Index)? {
                Some(n) => path.push(n),
                None => return Ok(Value::Poison),
            }
        }
        let value = match root {
            Some(s) => navigate(frame.get(s), &path).cloned(),
            None => navigate(&owned, &path).cloned(),
        };
        match value {
            Ok(v) => {
                if let Value::Array(_) = v {
                    self.charge(scalar_count(&v), e.at)?;
                }
                Ok(v)
            }
            Err(nav) => {
                let at: Vec<At<'a>> = levels.iter().map(|(_, at)| *at).collect();
                self.nav_error(nav, &at, e.at);
                Ok(Value::Poison)
            }
        }
    }

    /// Evaluates an expression that must be a compile-time usize (an index, a loop bound,
    /// an array length); `None` after an error. A cast `v as usize` of an f64 that depends
    /// on the model's inputs is reported as a non-constant `role`.
    fn int(&mut self, frame: &mut Frame, e: &Expr<'a>, role: Role) -> Flow<'a, Option<u64>> {
        if let ExprKind::Cast(inner, CastTy::Usize) = &e.kind {
            let v = self.expr(frame, inner)?;
            if let Value::Real(n) = v {
                if self.graph.const_value(n).is_none() {
                    self.error(
                        e.at,
                        format!(
                            "non-constant {}: this value depends on the model's inputs \
                             (x, u, p), but {} must be compile-time constants (the model is \
                             unrolled when it is compiled)",
                            role.noun(),
                            role.plural()
                        ),
                    );
                    return Ok(None);
                }
            }
            let v = self.cast_value(v, CastTy::Usize, e.at)?;
            return Ok(self.as_int(v, e.at, role));
        }
        let v = self.expr(frame, e)?;
        Ok(self.as_int(v, e.at, role))
    }

    fn as_int(&mut self, v: Value, at: At<'a>, role: Role) -> Option<u64> {
        match v {
            Value::Int(n) => Some(n),
            Value::Poison => None,
            Value::Real(_) => {
                self.error(
                    at,
                    format!(
                        "{} must be a compile-time constant usize, found `f64` (indices, loop \
                         bounds and lengths are usize: literals, constants, loop variables and \
                         arithmetic on them)",
                        role.with_article()
                    ),
                );
                None
            }
            other => {
                self.error(
                    at,
                    format!(
                        "{} must be a usize, found `{}`",
                        role.with_article(),
                        other.ty()
                    ),
                );
                None
            }
        }
    }

    fn logic(
        &mut self,
        frame: &mut Frame,
        op: BinOp,
        a: &Expr<'a>,
        b: &Expr<'a>,
    ) -> Flow<'a, Value> {
        let x = self.expr(frame, a)?;
        let x = match x {
            Value::Bool(v) => v,
            Value::Poison => return Ok(Value::Poison),
            other => {
                return Ok(self.error(
                    a.at,
                    format!(
                        "`{}` expects bool operands, found `{}`",
                        op.symbol(),
                        other.ty()
                    ),
                ))
            }
        };
        // Short-circuit as Rust does: `i > 0 && a[i - 1] > 0.0` must not evaluate the
        // right side when `i == 0`.
        if (op == BinOp::And && !x) || (op == BinOp::Or && x) {
            return Ok(Value::Bool(x));
        }
        Ok(match self.expr(frame, b)? {
            Value::Bool(y) => Value::Bool(y),
            Value::Poison => Value::Poison,
            other => self.error(
                b.at,
                format!(
                    "`{}` expects bool operands, found `{}`",
                    op.symbol(),
                    other.ty()
                ),
            ),
        })
    }

    fn unary(&mut self, op: UnOp, v: Value, at: At<'a>) -> Flow<'a, Value> {
        Ok(match (op, v) {
            (_, Value::Poison) => Value::Poison,
            (UnOp::Neg, Value::Real(a)) => {
                let n = self.graph.neg(a);
                self.real(n, at)?
            }
            (UnOp::Not, Value::Bool(b)) => Value::Bool(!b),
            (UnOp::Neg, Value::Int(_)) => self.error(
                at,
                "cannot negate a usize (integers in the model language are usize constants); \
                 for an f64 write a float literal (`-2.0`) or convert first (`-(n as f64)`)",
            ),
            (UnOp::Neg, other) => {
                self.error(at, format!("`-` needs an f64, found `{}`", other.ty()))
            }
            (UnOp::Not, other) => {
                self.error(at, format!("`!` needs a bool, found `{}`", other.ty()))
            }
        })
    }

    fn binary(&mut self, op: BinOp, x: Value, y: Value, at: At<'a>) -> Flow<'a, Value> {
        use BinOp::*;
        Ok(match (x, y) {
            (Value::Poison, _) | (_, Value::Poison) => Value::Poison,
            (Value::Real(a), Value::Real(b)) => match op {
                Add | Sub | Mul | Div => {
                    let n = match op {
                        Add => self.graph.add(a, b),
                        Sub => self.graph.sub(a, b),
                        Mul => self.graph.mul(a, b),
                        _ => self.graph.div(a, b),
                    };
                    self.real(n, at)?
                }
                Rem => self.error(
                    at,
                    "`%` is supported on usize only (it is not differentiable on f64)",
                ),
                Lt | Le | Gt | Ge | Eq | Ne => {
                    match (self.graph.const_value(a), self.graph.const_value(b)) {
                        (Some(a), Some(b)) => Value::Bool(match op {
                            Lt => a < b,
                            Le => a <= b,
                            Gt => a > b,
                            Ge => a >= b,
                            Eq => a == b,
                            _ => a != b,
                        }),
                        _ => self.error(
                            at,
                            format!(
                                "`{}` compares values that depend on the model's inputs (x, u, \
                                 p), but conditions must be compile-time constants: the model \
                                 is unrolled, not branched; for a data-dependent choice use \
                                 `a.max(b)`, `a.min(b)` or `a.abs()`",
                                op.symbol()
                            ),
                        ),
                    }
                }
                And | Or => unreachable!("logical operators are evaluated by `logic`"),
            },
            (Value::Int(a), Value::Int(b)) => match op {
                Add => match a.checked_add(b) {
                    Some(n) => Value::Int(n),
                    None => self.error(at, format!("usize overflow: {a} + {b}")),
                },
                Sub => match a.checked_sub(b) {
                    Some(n) => Value::Int(n),
                    None => self.error(at, format!("usize underflow: {a} - {b} is negative")),
                },
                Mul => match a.checked_mul(b) {
                    Some(n) => Value::Int(n),
                    None => self.error(at, format!("usize overflow: {a} * {b}")),
                },
                Div | Rem if b == 0 => {
                    self.error(at, format!("division by zero: {a} {} 0", op.symbol()))
                }
                Div => Value::Int(a / b),
                Rem => Value::Int(a % b),
                Lt => Value::Bool(a < b),
                Le => Value::Bool(a <= b),
                Gt => Value::Bool(a > b),
                Ge => Value::Bool(a >= b),
                Eq => Value::Bool(a == b),
                Ne => Value::Bool(a != b),
                And | Or => unreachable!("logical operators are evaluated by `logic`"),
            },
            (Value::Bool(a), Value::Bool(b)) if matches!(op, Eq | Ne) => {
                Value::Bool((a == b) == (op == Eq))
            }
            (x, y) => {
                let (tx, ty) = (x.ty(), y.ty());
                let mut msg = format!(
                    "mismatched types: `{}` cannot combine `{tx}` and `{ty}`",
                    op.symbol()
                );
                if matches!((&tx, &ty), (Ty::F64, Ty::Usize) | (Ty::Usize, Ty::F64)) {
                    msg.push_str(
                        " (write f64 literals with a decimal point, `2.0`, or convert the usize \
                         with `as f64`)",
                    );
                } else if matches!(tx, Ty::Array(..)) || matches!(ty, Ty::Array(..)) {
                    msg.push_str(
                        " (arithmetic on whole arrays is not supported: loop over the elements)",
                    );
                }
                self.error(at, msg)
            }
        })
    }

    fn cast(&mut self, frame: &mut Frame, a: &Expr<'a>, ty: CastTy, at: At<'a>) -> Flow<'a, Value> {
        if ty == CastTy::I32 {
            self.expr(frame, a)?;
            return Ok(self.error(
                at,
                "`as i32` is only supported in the exponent of `powi` (`x.powi(n as i32)`); \
                 integers in the model language are usize",
            ));
        }
        let v = self.expr(frame, a)?;
        self.cast_value(v, ty, at)
    }

    fn cast_value(&mut self, v: Value, ty: CastTy, at: At<'a>) -> Flow<'a, Value> {
        Ok(match (ty, v) {
            (_, Value::Poison) => Value::Poison,
            (CastTy::F64, Value::Int(n)) => {
                let c = self.graph.constant(n as f64);
                self.real(c, at)?
            }
            (CastTy::F64, Value::Real(r)) => Value::Real(r),
            (CastTy::Usize, Value::Int(n)) => Value::Int(n),
            (CastTy::Usize, Value::Bool(b)) => Value::Int(u64::from(b)),
            (CastTy::Usize, Value::Real(r)) => match self.graph.const_value(r) {
                // Rust's saturating float-to-integer cast (NaN becomes 0).
                Some(c) => Value::Int(c as u64),
                None => self.error(
                    at,
                    "`as usize` needs a compile-time constant, but this value depends on the \
                     model's inputs (x, u, p)",
                ),
            },
            (ty, other) => self.error(
                at,
                format!(
                    "cannot cast `{}` {}",
                    other.ty(),
                    match ty {
                        CastTy::F64 => "as f64",
                        CastTy::Usize => "as usize",
                        CastTy::I32 => "as i32",
                    }
                ),
            ),
        })
    }

    /// The exponent of `powi`: a compile-time integer, possibly negative.
    fn exponent(&mut self, frame: &mut Frame, e: &Expr<'a>) -> Flow<'a, Option<i32>> {
        let too_large = |n: i64| i32::try_from(n).ok();
        match &e.kind {
            ExprKind::Unary(UnOp::Neg, inner) => {
                Ok(self.exponent(frame, inner)?.and_then(|n| n.checked_neg()))
            }
            ExprKind::Cast(inner, CastTy::I32) => {
                let v = self.expr(frame, inner)?;
                Ok(match v {
                    Value::Int(n) => match i64::try_from(n).ok().and_then(too_large) {
                        Some(n) => Some(n),
                        None => {
                            self.error(e.at, format!("the exponent {n} does not fit in an i32"));
                            None
                        }
                    },
                    Value::Poison => None,
                    other => {
                        self.error(
                            e.at,
                            format!(
                                "the exponent of `powi` must be a compile-time integer, found \
                                 `{}`",
                                other.ty()
                            ),
                        );
                        None
                    }
                })
            }
            _ => {
                let v = self.expr(frame, e)?;
                Ok(match v {
                    Value::Int(n) => match i64::try_from(n).ok().and_then(too_large) {
                        Some(n) => Some(n),
                        None => {
                            self.error(e.at, format!("the exponent {n} does not fit in an i32"));
                            None
                        }
                    },
                    Value::Poison => None,
                    other => {
                        self.error(
                            e.at,
                            format!(
                                "the exponent of `powi` must be a compile-time constant integer, \
                                 found `{}`; use `powf` for a real exponent",
                                other.ty()
                            ),
                        );
                        None
                    }
                })
            }
        }
    }

    fn builtin(
        &mut self,
        frame: &mut Frame,
        b: Builtin,
        args: &[Expr<'a>],
        at: At<'a>,
    ) -> Flow<'a, Value> {
        Ok(match b {
            Builtin::Unary(op) => match self.expr(frame, &args[0])? {
                Value::Real(a) => {
                    let n = self.graph.unary(op, a);
                    self.real(n, at)?
                }
                Value::Poison => Value::Poison,
                other => self.builtin_type_error(op.name(), &[other.ty()], at),
            },
            Builtin::Binary(op) => {
                let x = self.expr(frame, &args[0])?;
                let y = self.expr(frame, &args[1])?;
                match (x, y) {
                    (Value::Real(a), Value::Real(b)) => {
                        let n = self.graph.binary(op, a, b);
                        self.real(n, at)?
                    }
                    (Value::Poison, _) | (_, Value::Poison) => Value::Poison,
                    (Value::Int(a), Value::Int(b))
                        if matches!(op, crate::ir::BinaryOp::Min | crate::ir::BinaryOp::Max) =>
                    {
                        Value::Int(if op == crate::ir::BinaryOp::Min {
                            a.min(b)
                        } else {
                            a.max(b)
                        })
                    }
                    (x, y) => self.builtin_type_error(op.name(), &[x.ty(), y.ty()], at),
                }
            }
            Builtin::Powi => {
                let x = self.expr(frame, &args[0])?;
                let n = self.exponent(frame, &args[1])?;
                match (x, n) {
                    (Value::Real(a), Some(n)) => {
                        let r = self.graph.unary(UnaryOp::Powi(n), a);
                        self.real(r, at)?
                    }
                    (Value::Poison, _) | (_, None) => Value::Poison,
                    (other, _) => self.builtin_type_error("powi", &[other.ty()], at),
                }
            }
            Builtin::Len => match self.expr(frame, &args[0])? {
                Value::Array(items) => Value::Int(items.len() as u64),
                Value::Poison => Value::Poison,
                other => self.error(
                    at,
                    format!("`len` is a method of arrays, found `{}`", other.ty()),
                ),
            },
        })
    }

    fn builtin_type_error(&mut self, name: &str, found: &[Ty], at: At<'a>) -> Value {
        let found: Vec<String> = found.iter().map(|t| format!("`{t}`")).collect();
        let mut msg = format!(
            "`{name}` is an f64 function, but its argument{} {} {}",
            if found.len() == 1 { "" } else { "s" },
            if found.len() == 1 { "is" } else { "are" },
            found.join(" and ")
        );
        if found.iter().any(|t| t == "`usize`") {
            msg.push_str(" (convert a usize with `as f64`, or write a float literal, `2.0`)");
        } else if found.iter().any(|t| t.starts_with("`[")) {
            msg.push_str(" (apply it to the elements of an array in a loop)");
        }
        self.error(at, msg)
    }

    /// A symbolic value of type `ty` for evaluating a function whose signature is wrong
    /// (only to find the errors in its body): f64 parts are an arbitrary input leaf, other
    /// parts are poison.
    pub fn placeholder(&mut self, ty: &Ty) -> Value {
        match ty {
            Ty::F64 => Value::Real(self.graph.input(Input::Param(0))),
            Ty::Array(elem, n) => Value::Array((0..*n).map(|_| self.placeholder(elem)).collect()),
            Ty::Tuple(items) => Value::Tuple(items.iter().map(|t| self.placeholder(t)).collect()),
            _ => Value::Poison,
        }
    }

    /// Evaluates the function `f` with placeholder arguments of its declared parameter
    /// types, to report the errors in its body when its signature is wrong for its role.
    pub fn check_body(&mut self, f: FnId) {
        self.begin();
        let def = self.def;
        let mut args = Vec::new();
        for p in &def.fns[f.0].params {
            let ty = self.resolve_ty(&p.ty).unwrap_or(Ty::Unknown);
            args.push(self.placeholder(&ty));
        }
        let _ = self.kernel(f, args);
    }

    /// The input leaves of a kernel argument: `[x0, x1, ...]` for `kind`.
    pub fn input_array(&mut self, kind: fn(u32) -> Input, len: usize) -> Value {
        Value::Array(
            (0..len as u32)
                .map(|i| Value::Real(self.graph.input(kind(i))))
                .collect(),
        )
    }
}
