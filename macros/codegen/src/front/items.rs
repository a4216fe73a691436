//! The module's items: which are allowed, which function is which kernel, and the lowering
//! of every constant, alias and function.

use std::collections::HashMap;

use syn::punctuated::Punctuated;
use syn::Token;

use super::ast::*;
use super::diag::Diagnostics;
use super::lower::{Lowerer, ModuleNames};

/// The allowed items, for error messages.
const ALLOWED_ITEMS: &str = "an #[nmpc_model] module may contain `const` items (f64, usize, \
bool or arrays of them), `fn` items (helpers and kernels), `type` aliases and `use` items; \
`#[cfg(test)]` items are ignored";

/// The expected forms of `#[dynamics]`, for error messages.
const DYNAMICS_FORMS: &str =
    "expected `#[dynamics(discrete)]` or `#[dynamics(continuous, rk4_steps = K)]`";

/// The name the macro gives to the generated model type inside the module.
const RESERVED: &str = "Model";

fn item_attrs(item: &syn::Item) -> &[syn::Attribute] {
    match item {
        syn::Item::Const(i) => &i.attrs,
        syn::Item::Enum(i) => &i.attrs,
        syn::Item::ExternCrate(i) => &i.attrs,
        syn::Item::Fn(i) => &i.attrs,
        syn::Item::ForeignMod(i) => &i.attrs,
        syn::Item::Impl(i) => &i.attrs,
        syn::Item::Macro(i) => &i.attrs,
        syn::Item::Mod(i) => &i.attrs,
        syn::Item::Static(i) => &i.attrs,
        syn::Item::Struct(i) => &i.attrs,
        syn::Item::Trait(i) => &i.attrs,
        syn::Item::TraitAlias(i) => &i.attrs,
        syn::Item::Type(i) => &i.attrs,
        syn::Item::Union(i) => &i.attrs,
        syn::Item::Use(i) => &i.attrs,
        _ => &[],
    }
}

fn item_kind(item: &syn::Item) -> &'static str {
    match item {
        syn::Item::Enum(_) => "an `enum`",
        syn::Item::ExternCrate(_) => "an `extern crate` item",
        syn::Item::ForeignMod(_) => "an `extern` block",
        syn::Item::Impl(_) => "an `impl` block",
        syn::Item::Macro(_) => "a macro invocation or definition",
        syn::Item::Mod(_) => "a nested module",
        syn::Item::Static(_) => "a `static`",
        syn::Item::Struct(_) => "a `struct`",
        syn::Item::Trait(_) | syn::Item::TraitAlias(_) => "a `trait`",
        syn::Item::Union(_) => "a `union`",
        _ => "this item",
    }
}

/// Whether an attribute is a kernel attribute, and which.
pub fn kernel_role(attr: &syn::Attribute) -> Option<KernelRole> {
    let ident = attr.path().get_ident()?;
    KernelRole::from_attribute(&ident.to_string())
}

/// `#[cfg(test)]` items are test code of the module and no part of the model; any other
/// `#[cfg]` would make the model depend on the build configuration, which the code
/// generator cannot see.
enum Cfg<'a> {
    None,
    Test,
    Other(&'a syn::Attribute),
}

fn cfg_of(attrs: &[syn::Attribute]) -> Cfg<'_> {
    for a in attrs {
        if a.path().is_ident("cfg") {
            let is_test = a.parse_args::<syn::Ident>().is_ok_and(|i| i == "test");
            return if is_test { Cfg::Test } else { Cfg::Other(a) };
        }
    }
    Cfg::None
}

/// Reads the items of `module` (which must have a body) into a [`ModelDef`], reporting
/// every item-level problem and every problem found while lowering the bodies.
pub fn lower_module<'a>(
    module: &'a syn::ItemMod,
    items: &'a [syn::Item],
    diag: &mut Diagnostics,
    max_depth: usize,
) -> ModelDef<'a> {
    // Pass 1: classify the items and collect the module-level names, so that bodies may
    // use constants and call functions defined anywhere in the module.
    let mut names = ModuleNames::default();
    let mut consts: Vec<&'a syn::ItemConst> = Vec::new();
    let mut aliases: Vec<&'a syn::ItemType> = Vec::new();
    let mut fns: Vec<&'a syn::ItemFn> = Vec::new();
    for item in items {
        let attrs = item_attrs(item);
        match cfg_of(attrs) {
            Cfg::Test => continue,
            Cfg::Other(a) => {
                diag.error(
                    a,
                    "conditional compilation is not supported in an #[nmpc_model] module \
                     (the code generator cannot see the build configuration); only \
                     `#[cfg(test)]` items are allowed, and they are ignored",
                );
                continue;
            }
            Cfg::None => {}
        }
        if !matches!(item, syn::Item::Fn(_)) {
            for a in attrs {
                if let Some(role) = kernel_role(a) {
                    diag.error(
                        a,
                        format!(
                            "#[{}] marks a function of the module: `fn ...`",
                            role.attribute()
                        ),
                    );
                }
            }
        }
        match item {
            syn::Item::Const(c) => {
                names
                    .consts
                    .insert(c.ident.to_string(), ConstId(consts.len()));
                consts.push(c);
            }
            syn::Item::Type(t) => {
                if !t.generics.params.is_empty() {
                    diag.error(&t.generics, "generic type aliases are not supported");
                }
                if t.ident == RESERVED {
                    diag.error(
                        &t.ident,
                        "the name `Model` is reserved: #[nmpc_model] defines `Model` in this \
                         module",
                    );
                }
                names
                    .aliases
                    .insert(t.ident.to_string(), AliasId(aliases.len()));
                aliases.push(t);
            }
            syn::Item::Fn(f) => {
                if f.attrs.iter().any(|a| a.path().is_ident("test")) {
                    continue;
                }
                names.fns.insert(
                    f.sig.ident.to_string(),
                    (FnId(fns.len()), f.sig.inputs.len()),
                );
                fns.push(f);
            }
            syn::Item::Use(u) => {
                names.imports.add(u);
                if names.imports.imports_name(RESERVED) {
                    diag.error(
                        u,
                        "this imports a `Model`, but #[nmpc_model] defines `Model` in this \
                         module; import the trait with a glob (`use nmpc::prelude::*;`) or \
                         refer to it by path",
                    );
                }
            }
            syn::Item::Mod(_) => diag.error(
                item,
                format!(
                    "nested modules are not allowed: {ALLOWED_ITEMS} (a test module needs \
                     `#[cfg(test)]`)"
                ),
            ),
            other => diag.error(
                other,
                format!("{} is not allowed here: {ALLOWED_ITEMS}", item_kind(other)),
            ),
        }
    }

    // Pass 2: lower everything.
    let mut lowerer = Lowerer::new(&names, diag, max_depth);
    let consts = consts
        .into_iter()
        .map(|c| ConstDef {
            name: &c.ident,
            ty: lowerer.ty(&c.ty),
            init: lowerer.const_expr(&c.expr),
        })
        .collect();
    let aliases = aliases
        .into_iter()
        .map(|t| AliasDef {
            name: &t.ident,
            ty: lowerer.ty(&t.ty),
        })
        .collect();
    let fn_defs: Vec<FnDef<'a>> = fns.iter().map(|f| lowerer.function(f)).collect();
    drop(lowerer);

    let kernels = kernel_attributes(module, &fns, &names, diag);
    for (id, f) in fn_defs.iter().enumerate() {
        let is_kernel = kernels.iter().any(|k| k.func == FnId(id));
        if !is_kernel && f.ret.is_none() {
            diag.error(
                f.name,
                format!(
                    "`{}` returns nothing: a function of the model must return f64, usize, \
                     bool or an array (functions are inlined and have no side effects)",
                    f.name
                ),
            );
        }
    }
    ModelDef {
        name: &module.ident,
        consts,
        aliases,
        fns: fn_defs,
        kernels,
    }
}

/// Finds the kernel attributes of the functions, checks that each role appears at most once
/// and that the required ones (`#[dynamics]`, `#[stage_cost]`) are present.
fn kernel_attributes<'a>(
    module: &'a syn::ItemMod,
    fns: &[&'a syn::ItemFn],
    names: &ModuleNames,
    diag: &mut Diagnostics,
) -> Vec<KernelDef<'a>> {
    let mut kernels: Vec<KernelDef<'a>> = Vec::new();
    let mut by_role: HashMap<KernelRole, &'a syn::Ident> = HashMap::new();
    for (id, f) in fns.iter().enumerate() {
        let mut own: Option<KernelRole> = None;
        for attr in &f.attrs {
            let Some(role) = kernel_role(attr) else {
                continue;
            };
            let dynamics = if role == KernelRole::Dynamics {
                parse_dynamics(attr, names, diag)
            } else {
                if !matches!(attr.meta, syn::Meta::Path(_)) {
                    diag.error(attr, format!("#[{}] takes no arguments", role.attribute()));
                }
                None
            };
            if let Some(first) = own {
                diag.error(
                    attr,
                    format!(
                        "`{}` is already the #[{}] function: a function can be only one kernel",
                        f.sig.ident,
                        first.attribute()
                    ),
                );
                continue;
            }
            if let Some(other) = by_role.get(&role) {
                diag.error(
                    attr,
                    format!(
                        "duplicate #[{0}]: `{1}` is already the #[{0}] function; a model has at \
                         most one",
                        role.attribute(),
                        other
                    ),
                );
                continue;
            }
            own = Some(role);
            by_role.insert(role, &f.sig.ident);
            kernels.push(KernelDef {
                role,
                func: FnId(id),
                attr,
                dynamics,
            });
        }
    }
    if !by_role.contains_key(&KernelRole::Dynamics) {
        diag.error(
            &module.ident,
            format!(
                "the model `{}` has no dynamics: mark its dynamics function with \
                 `#[dynamics(discrete)]` (returns x⁺) or `#[dynamics(continuous, rk4_steps = K)]` \
                 (returns ẋ)",
                module.ident
            ),
        );
    }
    if !by_role.contains_key(&KernelRole::StageCost) {
        diag.error(
            &module.ident,
            format!(
                "the model `{}` has no stage cost: mark a function \
                 `fn(x: [f64; NX], u: [f64; NU], p: [f64; NP]) -> f64` with `#[stage_cost]`",
                module.ident
            ),
        );
    }
    kernels
}

/// Parses the arguments of `#[dynamics(...)]`.
fn parse_dynamics(
    attr: &syn::Attribute,
    names: &ModuleNames,
    diag: &mut Diagnostics,
) -> Option<DynamicsKind> {
    let syn::Meta::List(list) = &attr.meta else {
        diag.error(attr, DYNAMICS_FORMS);
        return None;
    };
    let metas = match list.parse_args_with(Punctuated::<syn::Meta, Token![,]>::parse_terminated) {
        Ok(m) => m,
        Err(e) => {
            diag.push(syn::Error::new(e.span(), format!("{e}; {DYNAMICS_FORMS}")));
            return None;
        }
    };
    let mut continuous: Option<bool> = None;
    let mut steps: Option<Rk4Steps> = None;
    let mut ok = true;
    for m in &metas {
        match m {
            syn::Meta::Path(p) if p.is_ident("discrete") || p.is_ident("continuous") => {
                if continuous.is_some() {
                    diag.error(p, "the time domain is given twice");
                    ok = false;
                }
                continuous = Some(p.is_ident("continuous"));
            }
            syn::Meta::NameValue(nv) if nv.path.is_ident("rk4_steps") => {
                if steps.is_some() {
                    diag.error(m, "`rk4_steps` is given twice");
                    ok = false;
                }
                match rk4_steps(&nv.value, names) {
                    Some(s) => steps = Some(s),
                    None => {
                        diag.error(
                            &nv.value,
                            "`rk4_steps` must be a positive integer literal or a usize `const` \
                             of the module",
                        );
                        ok = false;
                    }
                }
            }
            other => {
                diag.error(other, format!("unknown dynamics option; {DYNAMICS_FORMS}"));
                ok = false;
            }
        }
    }
    match (continuous, steps) {
        (None, _) => {
            diag.error(
                attr,
                format!("the time domain is missing; {DYNAMICS_FORMS}"),
            );
            None
        }
        (Some(false), Some(_)) => {
            diag.error(
                attr,
                "`rk4_steps` applies to continuous dynamics only: \
                 `#[dynamics(continuous, rk4_steps = K)]`",
            );
            None
        }
        (Some(true), None) => {
            diag.error(
                attr,
                "continuous dynamics need the number of RK4 steps per interval: \
                 `#[dynamics(continuous, rk4_steps = K)]`",
            );
            None
        }
        _ if !ok => None,
        (Some(false), None) => Some(DynamicsKind::Discrete),
        (Some(true), Some(rk4_steps)) => Some(DynamicsKind::Continuous { rk4_steps }),
    }
}

fn rk4_steps(value: &syn::Expr, names: &ModuleNames) -> Option<Rk4Steps> {
    match value {
        syn::Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Int(i),
            ..
        }) if matches!(i.suffix(), "" | "usize") => i.base10_parse().ok().map(Rk4Steps::Literal),
        syn::Expr::Path(p) if p.qself.is_none() => {
            let segs: Vec<String> = p
                .path
                .segments
                .iter()
                .map(|s| s.ident.to_string())
                .collect();
            let name = match segs.as_slice() {
                [n] => n,
                [s, n] if s == "self" => n,
                _ => return None,
            };
            names.consts.get(name).map(|&id| Rk4Steps::Const(id))
        }
        _ => None,
    }
}
