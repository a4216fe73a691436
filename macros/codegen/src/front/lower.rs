//! Lowering function bodies, types and constant expressions from `syn` to the
//! [`ast`](super::ast): rejects every construct outside the model language, resolves names
//! and checks mutability. Each problem is reported where it is and lowering goes on (the
//! offending node becomes [`ExprKind::Error`]), so one pass finds all of them.

use std::collections::HashMap;

use super::ast::*;
use super::diag::Diagnostics;
use super::names::{self, Imports};

/// The names defined at module level.
#[derive(Default)]
pub struct ModuleNames {
    /// Constants.
    pub consts: HashMap<String, ConstId>,
    /// Functions, with their number of parameters.
    pub fns: HashMap<String, (FnId, usize)>,
    /// Type aliases.
    pub aliases: HashMap<String, AliasId>,
    /// `use` items.
    pub imports: Imports,
}

/// How a local name was introduced (for the messages about assigning to it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BindKind {
    Param,
    Let,
    LoopVar,
}

#[derive(Clone, Copy, Debug)]
struct Binding {
    slot: Slot,
    mutable: bool,
    kind: BindKind,
    /// Bound to an expression that was already reported as erroneous (say, a closure):
    /// uses of the name must not produce follow-up errors.
    poisoned: bool,
}

type Scope = HashMap<String, Binding>;

/// The types of the language, for error messages.
const TYPES: &str = "the model language has the types f64, usize, bool, arrays `[T; N]`, \
tuples `(A, B)` and `type` aliases of them defined in the module";

/// Lowers the bodies of one module; see the [module documentation](self).
pub struct Lowerer<'m, 'a> {
    names: &'m ModuleNames,
    diag: &'m mut Diagnostics,
    max_depth: usize,
    scopes: Vec<Scope>,
    /// The scopes of the enclosing function while a constant expression (an array length)
    /// inside it is lowered: invisible there, but named in the error message.
    hidden: Vec<Scope>,
    slots: u32,
    loop_depth: u32,
    in_fn: bool,
    calls: Vec<(FnId, At<'a>)>,
    depth: usize,
}

fn path_segments(path: &syn::Path) -> Vec<String> {
    path.segments.iter().map(|s| s.ident.to_string()).collect()
}

fn strip_parens(mut e: &syn::Expr) -> &syn::Expr {
    loop {
        match e {
            syn::Expr::Paren(p) => e = &p.expr,
            syn::Expr::Group(g) => e = &g.expr,
            _ => return e,
        }
    }
}

impl<'m, 'a> Lowerer<'m, 'a> {
    /// A lowerer over the module-level `names`, reporting into `diag`; expressions may nest
    /// at most `max_depth` levels.
    pub fn new(names: &'m ModuleNames, diag: &'m mut Diagnostics, max_depth: usize) -> Self {
        Lowerer {
            names,
            diag,
            max_depth,
            scopes: Vec::new(),
            hidden: Vec::new(),
            slots: 0,
            loop_depth: 0,
            in_fn: false,
            calls: Vec::new(),
            depth: 0,
        }
    }

    fn error(&mut self, at: At<'a>, message: impl Into<String>) -> ExprKind<'a> {
        self.diag.error(at, message);
        ExprKind::Error
    }

    fn new_slot(&mut self) -> Slot {
        let s = Slot(self.slots);
        self.slots += 1;
        s
    }

    fn lookup(&self, name: &str) -> Option<Binding> {
        self.scopes.iter().rev().find_map(|s| s.get(name).copied())
    }

    /// Lowers a function of the module (signature and body).
    pub fn function(&mut self, f: &'a syn::ItemFn) -> FnDef<'a> {
        let sig = &f.sig;
        if let Some(a) = &sig.asyncness {
            self.diag
                .error(a, "`async` functions are not supported in an nmpc model");
        }
        if let Some(u) = &sig.unsafety {
            self.diag
                .error(u, "`unsafe` functions are not supported in an nmpc model");
        }
        if let Some(abi) = &sig.abi {
            self.diag
                .error(abi, "`extern` functions are not supported in an nmpc model");
        }
        if !sig.generics.params.is_empty() || sig.generics.where_clause.is_some() {
            self.diag.error(
                &sig.generics,
                "generic functions are not supported in an nmpc model: every type and array \
                 length must be concrete (use `const` items for sizes)",
            );
        }
        if let Some(v) = &sig.variadic {
            self.diag
                .error(v, "variadic functions are not supported in an nmpc model");
        }
        self.scopes = vec![Scope::new()];
        self.hidden.clear();
        self.slots = 0;
        self.loop_depth = 0;
        self.in_fn = true;
        self.calls.clear();
        let mut params = Vec::new();
        for arg in &sig.inputs {
            match arg {
                syn::FnArg::Receiver(r) => {
                    self.diag.error(
                        r,
                        "methods are not supported in an nmpc model: `self` has no meaning in a \
                         module of functions",
                    );
                }
                syn::FnArg::Typed(pt) => {
                    let ty = self.ty(&pt.ty);
                    let pat = self.pattern(&pt.pat, BindKind::Param, false);
                    params.push(Param { pat, ty, at: pt });
                }
            }
        }
        let ret = match &sig.output {
            syn::ReturnType::Default => None,
            syn::ReturnType::Type(_, t) => match &**t {
                syn::Type::Tuple(tt) if tt.elems.is_empty() => None,
                t => Some(self.ty(t)),
            },
        };
        let body = self.block(&f.block);
        self.in_fn = false;
        FnDef {
            name: &sig.ident,
            sig,
            params,
            ret,
            body,
            slots: self.slots,
            calls: std::mem::take(&mut self.calls),
            recursive: false,
        }
    }

    /// Lowers an expression that is evaluated without local variables: a constant's
    /// initialiser or an array length.
    pub fn const_expr(&mut self, e: &'a syn::Expr) -> ConstExpr<'a> {
        let saved_scopes = std::mem::take(&mut self.scopes);
        let saved_hidden = std::mem::replace(&mut self.hidden, saved_scopes);
        let saved_slots = std::mem::replace(&mut self.slots, 0);
        let saved_loop = std::mem::replace(&mut self.loop_depth, 0);
        let saved_in_fn = std::mem::replace(&mut self.in_fn, false);
        self.scopes.push(Scope::new());
        let expr = self.expr(e);
        let slots = self.slots;
        self.scopes = std::mem::replace(&mut self.hidden, saved_hidden);
        self.slots = saved_slots;
        self.loop_depth = saved_loop;
        self.in_fn = saved_in_fn;
        ConstExpr { expr, slots }
    }

    /// Lowers a type. Borrows `&T` are transparent (recorded as `T`).
    pub fn ty(&mut self, t: &'a syn::Type) -> TyExpr<'a> {
        let kind = match t {
            syn::Type::Path(p) if p.qself.is_none() => {
                let seg = p.path.segments.last();
                let simple = p.path.segments.len() == 1
                    && p.path.leading_colon.is_none()
                    && seg.is_some_and(|s| s.arguments.is_empty());
                let name = seg.map(|s| s.ident.to_string()).unwrap_or_default();
                if !simple {
                    self.diag.error(
                        t,
                        format!("unsupported type `{}`: {TYPES}", quote::quote!(#t)),
                    );
                    TyExprKind::Error
                } else {
                    match name.as_str() {
                        "f64" => TyExprKind::F64,
                        "usize" => TyExprKind::Usize,
                        "bool" => TyExprKind::Bool,
                        "f32" => {
                            self.diag.error(
                                t,
                                "`f32` is not supported: the model language computes in f64",
                            );
                            TyExprKind::Error
                        }
                        "i8" | "i16" | "i32" | "i64" | "i128" | "isize" | "u8" | "u16" | "u32"
                        | "u64" | "u128" => {
                            self.diag.error(
                                t,
                                format!(
                                    "`{name}` is not supported: integers in the model language \
                                     are `usize` compile-time constants"
                                ),
                            );
                            TyExprKind::Error
                        }
                        _ => match self.names.aliases.get(&name) {
                            Some(&id) => TyExprKind::Alias(id),
                            None => {
                                self.diag
                                    .error(t, format!("unknown type `{name}`: {TYPES}"));
                                TyExprKind::Error
                            }
                        },
                    }
                }
            }
            syn::Type::Array(a) => {
                let elem = self.ty(&a.elem);
                let len = self.const_expr(&a.len);
                TyExprKind::Array(Box::new(elem), Box::new(len))
            }
            syn::Type::Reference(r) => {
                if r.mutability.is_some() {
                    self.diag.error(
                        t,
                        "`&mut` is not supported: functions of the model cannot modify their \
                         arguments; return the new value instead",
                    );
                    TyExprKind::Error
                } else {
                    return TyExpr {
                        kind: self.ty(&r.elem).kind,
                        at: t,
                    };
                }
            }
            syn::Type::Paren(p) => self.ty(&p.elem).kind,
            syn::Type::Group(g) => self.ty(&g.elem).kind,
            syn::Type::Slice(_) => {
                self.diag.error(
                    t,
                    "slices are not supported: use arrays with a constant length, `[f64; N]`",
                );
                TyExprKind::Error
            }
            syn::Type::Tuple(tt) => {
                TyExprKind::Tuple(tt.elems.iter().map(|e| self.ty(e)).collect())
            }
            _ => {
                self.diag.error(t, format!("unsupported type: {TYPES}"));
                TyExprKind::Error
            }
        };
        TyExpr { kind, at: t }
    }

    /// Lowers a binding pattern and brings its names into the current scope.
    fn pattern(&mut self, p: &'a syn::Pat, kind: BindKind, poisoned: bool) -> Pat<'a> {
        match p {
            syn::Pat::Ident(pi) => {
                if pi.by_ref.is_some() {
                    self.diag.error(
                        p,
                        "`ref` bindings are not supported: bind by value (arrays are copied)",
                    );
                }
                if let Some((_, sub)) = &pi.subpat {
                    self.diag
                        .error(&**sub, "`@` patterns are not supported in an nmpc model");
                }
                let slot = self.new_slot();
                let binding = Binding {
                    slot,
                    mutable: pi.mutability.is_some(),
                    kind,
                    poisoned,
                };
                self.scopes
                    .last_mut()
                    .expect("a scope is open while lowering")
                    .insert(pi.ident.to_string(), binding);
                Pat::Bind(slot)
            }
            syn::Pat::Wild(_) => Pat::Wild,
            syn::Pat::Paren(pp) => self.pattern(&pp.pat, kind, poisoned),
            syn::Pat::Slice(s) => {
                let mut elems = Vec::new();
                for e in &s.elems {
                    if let syn::Pat::Rest(_) = e {
                        self.diag.error(
                            e,
                            "`..` in array patterns is not supported: name every element \
                             (`[a, b, _]`)",
                        );
                        return Pat::Wild;
                    }
                    elems.push(self.pattern(e, kind, poisoned));
                }
                Pat::Array(elems, p)
            }
            syn::Pat::Tuple(t) => {
                let mut elems = Vec::new();
                for e in &t.elems {
                    if let syn::Pat::Rest(_) = e {
                        self.diag.error(
                            e,
                            "`..` in tuple patterns is not supported: name every element \
                             (`(a, _)`)",
                        );
                        return Pat::Wild;
                    }
                    elems.push(self.pattern(e, kind, poisoned));
                }
                Pat::Tuple(elems, p)
            }
            _ => {
                self.diag.error(
                    p,
                    "unsupported pattern: bind a name (`x`, `mut x`), `_`, or the elements of an \
                     array (`[a, b, c]`)",
                );
                Pat::Wild
            }
        }
    }

    fn block(&mut self, b: &'a syn::Block) -> Block<'a> {
        self.scopes.push(Scope::new());
        let mut stmts = Vec::new();
        let mut tail = None;
        let n = b.stmts.len();
        for (k, s) in b.stmts.iter().enumerate() {
            match s {
                syn::Stmt::Local(l) => stmts.push(self.local(l)),
                syn::Stmt::Item(item) => {
                    self.diag.error(
                        item,
                        "items inside function bodies are not supported in an nmpc model: \
                         define constants, functions and imports at module level",
                    );
                }
                syn::Stmt::Expr(e, semi) => {
                    let x = self.expr(e);
                    if semi.is_none() && k + 1 == n {
                        tail = Some(Box::new(x));
                    } else {
                        stmts.push(Stmt::Expr(x));
                    }
                }
                syn::Stmt::Macro(m) => {
                    self.macro_error(&m.mac);
                }
            }
        }
        self.scopes.pop();
        Block { stmts, tail, at: b }
    }

    fn macro_error(&mut self, mac: &'a syn::Macro) {
        let name = mac
            .path
            .segments
            .last()
            .map(|s| s.ident.to_string())
            .unwrap_or_default();
        self.diag.error(
            mac,
            format!(
                "macro invocations (`{name}!`) are not supported in model code: the code \
                 generator reads plain expressions and statements only"
            ),
        );
    }

    fn local(&mut self, l: &'a syn::Local) -> Stmt<'a> {
        let (pat, ty) = match &l.pat {
            syn::Pat::Type(pt) => (&*pt.pat, Some(self.ty(&pt.ty))),
            p => (p, None),
        };
        let init = match &l.init {
            None => {
                self.diag.error(
                    l,
                    "`let` needs an initial value in an nmpc model: `let x = ...;`",
                );
                Expr {
                    kind: ExprKind::Error,
                    at: l,
                }
            }
            Some(init) => {
                if let Some((_, diverge)) = &init.diverge {
                    self.diag.error(
                        &**diverge,
                        "`let ... else` is not supported in an nmpc model",
                    );
                }
                self.expr(&init.expr)
            }
        };
        // The initialiser is lowered first: in `let a = a + 1.0;` it sees the old `a`.
        let poisoned = matches!(init.kind, ExprKind::Error);
        let pat = self.pattern(pat, BindKind::Let, poisoned);
        Stmt::Let { pat, ty, init }
    }

    /// Lowers an expression.
    pub fn expr(&mut self, e: &'a syn::Expr) -> Expr<'a> {
        // Parentheses only group: the node is the inner expression, so that errors are
        // spanned at it without the parentheses.
        let e = strip_parens(e);
        self.depth += 1;
        let kind = if self.depth > self.max_depth {
            self.error(
                e,
                format!(
                    "this expression nests more than {} levels deep; split it with `let` \
                     bindings",
                    self.max_depth
                ),
            )
        } else {
            self.expr_kind(e)
        };
        self.depth -= 1;
        Expr { kind, at: e }
    }

    fn boxed(&mut self, e: &'a syn::Expr) -> Box<Expr<'a>> {
        Box::new(self.expr(e))
    }

    fn expr_kind(&mut self, e: &'a syn::Expr) -> ExprKind<'a> {
        use syn::Expr as E;
        match e {
            E::Lit(l) => self.literal(&l.lit, e),
            E::Path(p) => self.path_value(p),
            E::Reference(r) => {
                if r.mutability.is_some() {
                    self.expr(&r.expr);
                    return self.error(
                        e,
                        "`&mut` is not supported: functions of the model cannot modify their \
                         arguments; return the new value instead",
                    );
                }
                // A shared borrow is transparent: arrays are values and nothing is mutated
                // through it.
                self.expr(&r.expr).kind
            }
            E::Unary(u) => match u.op {
                syn::UnOp::Neg(_) => ExprKind::Unary(UnOp::Neg, self.boxed(&u.expr)),
                syn::UnOp::Not(_) => ExprKind::Unary(UnOp::Not, self.boxed(&u.expr)),
                // A dereference of a (transparent) borrow.
                syn::UnOp::Deref(_) => self.expr(&u.expr).kind,
                _ => self.error(e, "unsupported unary operator"),
            },
            E::Binary(b) => self.binary(b, e),
            E::Assign(a) => {
                let value = self.boxed(&a.right);
                match self.place(&a.left) {
                    Some(place) => ExprKind::Assign(place, None, value),
                    None => ExprKind::Error,
                }
            }
            E::Cast(c) => self.cast(c, e),
            E::Index(i) => ExprKind::Index(self.boxed(&i.expr), self.boxed(&i.index)),
            E::Array(a) => ExprKind::Array(a.elems.iter().map(|x| self.expr(x)).collect()),
            E::Repeat(r) => {
                let elem = self.boxed(&r.expr);
                let len = self.const_expr(&r.len);
                ExprKind::Repeat(elem, Box::new(len))
            }
            E::Call(c) => self.call(c, e),
            E::MethodCall(m) => self.method_call(m, e),
            E::If(i) => self.if_expr(i),
            E::Block(b) => {
                if let Some(label) = &b.label {
                    self.diag
                        .error(label, "block labels are not supported in an nmpc model");
                }
                ExprKind::Block(Box::new(self.block(&b.block)))
            }
            E::ForLoop(f) => self.for_loop(f),
            E::Return(r) => {
                let value = r.expr.as_ref().map(|v| self.boxed(v));
                if !self.in_fn {
                    return self.error(e, "`return` is only allowed inside a function");
                }
                ExprKind::Return(value)
            }
            E::Break(b) => {
                if let Some(label) = &b.label {
                    return self.error(label, "loop labels are not supported in an nmpc model");
                }
                if let Some(v) = &b.expr {
                    return self.error(&**v, "`break` with a value is not supported");
                }
                if self.loop_depth == 0 {
                    return self.error(e, "`break` outside of a `for` loop");
                }
                ExprKind::Break
            }
            E::Continue(c) => {
                if let Some(label) = &c.label {
                    return self.error(label, "loop labels are not supported in an nmpc model");
                }
                if self.loop_depth == 0 {
                    return self.error(e, "`continue` outside of a `for` loop");
                }
                ExprKind::Continue
            }
            E::While(w) => {
                self.expr(&w.cond);
                self.loop_depth += 1;
                self.block(&w.body);
                self.loop_depth -= 1;
                self.error(
                    e,
                    "`while` loops are not supported: loops must be `for i in a..b` with \
                     compile-time constant bounds (they are unrolled)",
                )
            }
            E::Loop(l) => {
                self.loop_depth += 1;
                self.block(&l.body);
                self.loop_depth -= 1;
                self.error(
                    e,
                    "`loop` is not supported: loops must be `for i in a..b` with compile-time \
                     constant bounds (they are unrolled)",
                )
            }
            E::Match(m) => {
                self.expr(&m.expr);
                self.error(
                    e,
                    "`match` is not supported: use `if`/`else` on compile-time constant \
                     conditions, or `min`, `max` and `abs` for data-dependent choices",
                )
            }
            E::Closure(_) => self.error(
                e,
                "closures are not supported in an nmpc model: write a helper `fn` in the module",
            ),
            E::Macro(m) => {
                self.macro_error(&m.mac);
                ExprKind::Error
            }
            E::Range(_) => self.error(
                e,
                "ranges are only supported as the iterable of a `for` loop (`for i in 0..N`)",
            ),
            E::Tuple(t) => ExprKind::Tuple(t.elems.iter().map(|x| self.expr(x)).collect()),
            E::Field(f) => match &f.member {
                syn::Member::Unnamed(i) => ExprKind::Field(self.boxed(&f.base), i.index as usize),
                syn::Member::Named(_) => {
                    self.expr(&f.base);
                    self.error(
                        e,
                        "named fields are not supported: the model language has no structs (use \
                         tuples or arrays)",
                    )
                }
            },
            E::Struct(_) => self.error(e, "structs are not supported in an nmpc model"),
            E::Let(_) => self.error(
                e,
                "`let` in a condition (`if let`) is not supported: conditions are compile-time \
                 constant bools",
            ),
            E::Unsafe(_) => self.error(e, "`unsafe` blocks are not supported in an nmpc model"),
            E::Async(_) | E::Await(_) => {
                self.error(e, "`async` code is not supported in an nmpc model")
            }
            E::Try(_) | E::TryBlock(_) => {
                self.error(e, "the `?` operator is not supported in an nmpc model")
            }
            E::Const(_) => self.error(e, "`const` blocks are not supported in an nmpc model"),
            _ => self.error(e, "this expression is not supported in an nmpc model"),
        }
    }

    fn literal(&mut self, lit: &'a syn::Lit, e: &'a syn::Expr) -> ExprKind<'a> {
        match lit {
            syn::Lit::Float(f) => match f.suffix() {
                "" | "f64" => match f.base10_parse::<f64>() {
                    Ok(v) => ExprKind::Float(v),
                    Err(err) => self.error(e, err.to_string()),
                },
                _ => self.error(
                    e,
                    "only f64 float literals are supported: the model computes in f64",
                ),
            },
            syn::Lit::Int(i) => match i.suffix() {
                "" | "usize" => match i.base10_parse::<u64>() {
                    Ok(v) => ExprKind::Int(v),
                    Err(err) => self.error(e, err.to_string()),
                },
                "f64" => match i.base10_parse::<f64>() {
                    Ok(v) => ExprKind::Float(v),
                    Err(err) => self.error(e, err.to_string()),
                },
                "i32" => match i.base10_parse::<u64>() {
                    Ok(v) => ExprKind::Cast(
                        Box::new(Expr {
                            kind: ExprKind::Int(v),
                            at: e,
                        }),
                        CastTy::I32,
                    ),
                    Err(err) => self.error(e, err.to_string()),
                },
                s => self.error(
                    e,
                    format!(
                        "integer literals with suffix `{s}` are not supported: integers are \
                         usize constants (write f64 literals with a decimal point, `2.0`)"
                    ),
                ),
            },
            syn::Lit::Bool(b) => ExprKind::Bool(b.value),
            _ => self.error(
                e,
                "only number and bool literals are supported in an nmpc model",
            ),
        }
    }

    fn path_value(&mut self, p: &'a syn::ExprPath) -> ExprKind<'a> {
        if p.qself.is_some() || p.path.segments.iter().any(|s| !s.arguments.is_empty()) {
            return self.error(
                p,
                "qualified paths and generic arguments are not supported here",
            );
        }
        let segs = path_segments(&p.path);
        let single = segs.len() == 1 && p.path.leading_colon.is_none();
        if single {
            if let Some(b) = self.lookup(&segs[0]) {
                return ExprKind::Local(b.slot);
            }
        }
        let module_name = if single {
            Some(segs[0].as_str())
        } else if segs.len() == 2 && segs[0] == "self" {
            Some(segs[1].as_str())
        } else {
            None
        };
        if let Some(name) = module_name {
            if let Some(&id) = self.names.consts.get(name) {
                return ExprKind::Const(id);
            }
            if self.names.fns.contains_key(name) {
                return self.error(
                    p,
                    format!("`{name}` is a function, not a value: call it, `{name}(...)`"),
                );
            }
        }
        if let Some(v) = self.names.imports.value(&segs) {
            return ExprKind::Float(v);
        }
        let shown = quote::quote!(#p).to_string().replace(' ', "");
        if single && self.hidden.iter().any(|s| s.contains_key(&segs[0])) {
            return self.error(
                p,
                format!(
                    "`{shown}` is a local variable, but array lengths must be compile-time \
                     constants: use a literal or a `const` of the module"
                ),
            );
        }
        self.error(
            p,
            format!(
                "cannot find value `{shown}`: model code can use its local variables and \
                 parameters, the module's constants, and f64 constants such as \
                 `std::f64::consts::PI`"
            ),
        )
    }

    fn binary(&mut self, b: &'a syn::ExprBinary, e: &'a syn::Expr) -> ExprKind<'a> {
        use syn::BinOp as B;
        let plain = match b.op {
            B::Add(_) => Some(BinOp::Add),
            B::Sub(_) => Some(BinOp::Sub),
            B::Mul(_) => Some(BinOp::Mul),
            B::Div(_) => Some(BinOp::Div),
            B::Rem(_) => Some(BinOp::Rem),
            B::Lt(_) => Some(BinOp::Lt),
            B::Le(_) => Some(BinOp::Le),
            B::Gt(_) => Some(BinOp::Gt),
            B::Ge(_) => Some(BinOp::Ge),
            B::Eq(_) => Some(BinOp::Eq),
            B::Ne(_) => Some(BinOp::Ne),
            B::And(_) => Some(BinOp::And),
            B::Or(_) => Some(BinOp::Or),
            _ => None,
        };
        if let Some(op) = plain {
            return ExprKind::Binary(op, self.boxed(&b.left), self.boxed(&b.right));
        }
        let compound = match b.op {
            B::AddAssign(_) => Some(BinOp::Add),
            B::SubAssign(_) => Some(BinOp::Sub),
            B::MulAssign(_) => Some(BinOp::Mul),
            B::DivAssign(_) => Some(BinOp::Div),
            B::RemAssign(_) => Some(BinOp::Rem),
            _ => None,
        };
        if let Some(op) = compound {
            let value = self.boxed(&b.right);
            return match self.place(&b.left) {
                Some(place) => ExprKind::Assign(place, Some(op), value),
                None => ExprKind::Error,
            };
        }
        self.expr(&b.left);
        self.expr(&b.right);
        self.error(
            e,
            "bitwise and shift operators are not supported: the model language has \
             `+ - * /`, `%` on usize, comparisons and `&& || !`",
        )
    }

    fn place(&mut self, e: &'a syn::Expr) -> Option<Place<'a>> {
        let mut indices = Vec::new();
        let mut cur = e;
        loop {
            match cur {
                syn::Expr::Index(i) => {
                    indices.push(self.expr(&i.index));
                    cur = &i.expr;
                }
                syn::Expr::Paren(p) => cur = &p.expr,
                syn::Expr::Group(g) => cur = &g.expr,
                syn::Expr::Unary(u) if matches!(u.op, syn::UnOp::Deref(_)) => cur = &u.expr,
                syn::Expr::Field(_) => {
                    self.diag.error(
                        cur,
                        "assigning to a tuple field is not supported: rebuild the tuple, \
                         `t = (a, t.1);`",
                    );
                    return None;
                }
                syn::Expr::Path(p) if p.qself.is_none() && p.path.get_ident().is_some() => {
                    let name = p.path.get_ident().expect("checked").to_string();
                    let Some(b) = self.lookup(&name) else {
                        if self.names.consts.contains_key(&name) {
                            self.diag
                                .error(cur, format!("cannot assign to the constant `{name}`"));
                        } else {
                            self.diag.error(
                                cur,
                                format!(
                                    "cannot find variable `{name}` to assign to: declare it \
                                     first with `let mut {name} = ...;`"
                                ),
                            );
                        }
                        return None;
                    };
                    if !b.mutable {
                        let msg = match b.kind {
                            BindKind::Let => format!(
                                "cannot assign to `{name}`: it is not mutable; declare it \
                                 `let mut {name}`"
                            ),
                            BindKind::Param => format!(
                                "cannot assign to the parameter `{name}`: it is not mutable; \
                                 declare it `mut {name}` (the function then changes its own copy)"
                            ),
                            BindKind::LoopVar => {
                                format!("cannot assign to the loop variable `{name}`")
                            }
                        };
                        self.diag.error(cur, msg);
                        return None;
                    }
                    indices.reverse();
                    return Some(Place {
                        root: b.slot,
                        indices,
                    });
                }
                _ => {
                    self.diag.error(
                        cur,
                        "cannot assign to this expression: the left side of an assignment must \
                         be a local variable or an element of one (`a[i][j]`)",
                    );
                    return None;
                }
            }
        }
    }

    fn cast(&mut self, c: &'a syn::ExprCast, e: &'a syn::Expr) -> ExprKind<'a> {
        let inner = self.boxed(&c.expr);
        let target = match &*c.ty {
            syn::Type::Path(p) if p.qself.is_none() => p.path.get_ident().map(|i| i.to_string()),
            _ => None,
        };
        match target.as_deref() {
            Some("f64") => ExprKind::Cast(inner, CastTy::F64),
            Some("usize") => ExprKind::Cast(inner, CastTy::Usize),
            Some("i32") => ExprKind::Cast(inner, CastTy::I32),
            _ => self.error(
                e,
                "unsupported cast: the model language has `as f64`, `as usize` (of \
                 compile-time constants) and `as i32` (in the exponent of `powi`)",
            ),
        }
    }

    fn call(&mut self, c: &'a syn::ExprCall, e: &'a syn::Expr) -> ExprKind<'a> {
        let args: Vec<Expr<'a>> = c.args.iter().map(|a| self.expr(a)).collect();
        let func = strip_parens(&c.func);
        let syn::Expr::Path(p) = func else {
            return self.error(
                &*c.func,
                "only functions can be called: functions of this module, `nmpc::sinc`, and \
                 f64 functions such as `f64::sin(x)`",
            );
        };
        if p.qself.is_some() || p.path.segments.iter().any(|s| !s.arguments.is_empty()) {
            return self.error(
                func,
                "qualified paths and generic arguments are not supported here",
            );
        }
        let segs = path_segments(&p.path);
        let single = segs.len() == 1 && p.path.leading_colon.is_none();
        let module_name = if single {
            Some(segs[0].as_str())
        } else if segs.len() == 2 && segs[0] == "self" {
            Some(segs[1].as_str())
        } else {
            None
        };
        let shown = quote::quote!(#p).to_string().replace(' ', "");
        if let Some(&(id, arity)) = module_name.and_then(|n| self.names.fns.get(n)) {
            if args.len() != arity {
                return self.error(
                    e,
                    format!(
                        "`{shown}` takes {arity} argument{}, but {} {} given",
                        if arity == 1 { "" } else { "s" },
                        args.len(),
                        if args.len() == 1 { "was" } else { "were" }
                    ),
                );
            }
            self.calls.push((id, e));
            return ExprKind::Call(id, args);
        }
        if let Some((builtin, arity)) = self.names.imports.function(&segs) {
            if args.len() != arity {
                return self.error(
                    e,
                    format!(
                        "`{shown}` takes {arity} argument{}, but {} {} given",
                        if arity == 1 { "" } else { "s" },
                        args.len(),
                        if args.len() == 1 { "was" } else { "were" }
                    ),
                );
            }
            return ExprKind::Builtin(builtin, args);
        }
        if single && segs[0] == "sinc" {
            return self.error(
                func,
                "unknown function `sinc`: write `nmpc::sinc(x)`, or import it in the module \
                 with `use nmpc::sinc;`",
            );
        }
        if let Some(b) = self.lookup(&segs[0]).filter(|_| single) {
            if b.poisoned {
                return ExprKind::Error;
            }
            return self.error(
                func,
                format!("`{shown}` is a local variable, not a function"),
            );
        }
        self.error(
            func,
            format!(
                "unknown function `{shown}`: model code can call the functions of this module, \
                 `nmpc::sinc`, and f64 functions such as `f64::sin(x)` (or as methods, \
                 `x.sin()`)"
            ),
        )
    }

    fn method_call(&mut self, m: &'a syn::ExprMethodCall, e: &'a syn::Expr) -> ExprKind<'a> {
        let mut args = vec![self.expr(&m.receiver)];
        args.extend(m.args.iter().map(|a| self.expr(a)));
        let name = m.method.to_string();
        match names::method(&name) {
            Some(_) if m.turbofish.is_some() => self.error(
                &m.turbofish,
                "generic arguments are not supported on methods",
            ),
            Some((builtin, arity)) => {
                if args.len() != arity + 1 {
                    return self.error(
                        e,
                        format!(
                            "`{name}` takes {arity} argument{} besides the receiver, but {} {} \
                             given",
                            if arity == 1 { "" } else { "s" },
                            args.len() - 1,
                            if args.len() == 2 { "was" } else { "were" }
                        ),
                    );
                }
                ExprKind::Builtin(builtin, args)
            }
            // A method of a value that is already an error (the rest of a chain such as
            // `x.iter().map(..).sum()`) is not reported again.
            None if matches!(args[0].kind, ExprKind::Error) => ExprKind::Error,
            None => {
                let mut msg = format!(
                    "unknown method `{name}`: the model language supports {}",
                    names::METHODS
                );
                if let Some(hint) = names::method_hint(&name) {
                    msg.push_str("; ");
                    msg.push_str(hint);
                }
                self.error(&m.method, msg)
            }
        }
    }

    fn if_expr(&mut self, i: &'a syn::ExprIf) -> ExprKind<'a> {
        let cond = self.boxed(&i.cond);
        let then = Box::new(self.block(&i.then_branch));
        let otherwise = i.else_branch.as_ref().map(|(_, e)| self.boxed(e));
        ExprKind::If(cond, then, otherwise)
    }

    fn for_loop(&mut self, f: &'a syn::ExprForLoop) -> ExprKind<'a> {
        if let Some(label) = &f.label {
            self.diag
                .error(label, "loop labels are not supported in an nmpc model");
        }
        let range = self.range(&f.expr);
        self.scopes.push(Scope::new());
        let var = match &*f.pat {
            p @ (syn::Pat::Ident(_) | syn::Pat::Wild(_)) => {
                self.pattern(p, BindKind::LoopVar, false)
            }
            p => {
                self.diag.error(
                    p,
                    "the loop variable must be a name or `_` (it takes the usize values of the \
                     range)",
                );
                Pat::Wild
            }
        };
        self.loop_depth += 1;
        let body = Box::new(self.block(&f.body));
        self.loop_depth -= 1;
        self.scopes.pop();
        match range {
            Some(range) => ExprKind::For(For { var, range, body }),
            None => ExprKind::Error,
        }
    }

    fn range(&mut self, e: &'a syn::Expr) -> Option<Range<'a>> {
        let mut adapters = Vec::new();
        let mut cur = e;
        loop {
            match strip_parens(cur) {
                syn::Expr::MethodCall(m) if m.method == "rev" && m.args.is_empty() => {
                    adapters.push(Adapter::Rev);
                    cur = &m.receiver;
                }
                syn::Expr::MethodCall(m) if m.method == "step_by" && m.args.len() == 1 => {
                    adapters.push(Adapter::StepBy(self.boxed(&m.args[0])));
                    cur = &m.receiver;
                }
                r @ syn::Expr::Range(range) => {
                    let (Some(start), Some(end)) = (&range.start, &range.end) else {
                        self.diag.error(
                            r,
                            "a loop range needs both bounds: `for i in a..b` or `a..=b`",
                        );
                        return None;
                    };
                    adapters.reverse();
                    return Some(Range {
                        start: self.boxed(start),
                        end: self.boxed(end),
                        inclusive: matches!(range.limits, syn::RangeLimits::Closed(_)),
                        adapters,
                        at: e,
                    });
                }
                other => {
                    self.diag.error(
                        other,
                        "`for` loops must iterate over a range with compile-time constant \
                         bounds: `0..N`, `0..=N`, `(0..N).rev()` or `(a..b).step_by(k)`",
                    );
                    return None;
                }
            }
        }
    }
}
