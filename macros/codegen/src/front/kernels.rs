//! Kernel signatures: each kernel takes the model's flat input arrays in the fixed order
//! `(x, u, p)` (terminal kernels `(x, p)`) and returns what its role requires; all kernels
//! agree on the sizes `NX`, `NU`, `NP`.

use crate::ir::{Dims, TimeDomain};
use crate::symbolic::eval::Evaluator;
use crate::symbolic::value::Ty;

use super::ast::*;

/// One model input array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arg {
    /// `x: [f64; NX]`
    State,
    /// `u: [f64; NU]`
    Control,
    /// `p: [f64; NP]`
    Param,
}

impl Arg {
    fn name(self) -> &'static str {
        match self {
            Arg::State => "x",
            Arg::Control => "u",
            Arg::Param => "p",
        }
    }

    fn size(self) -> &'static str {
        match self {
            Arg::State => "NX",
            Arg::Control => "NU",
            Arg::Param => "NP",
        }
    }

    fn what(self) -> &'static str {
        match self {
            Arg::State => "states",
            Arg::Control => "controls",
            Arg::Param => "parameters",
        }
    }
}

/// A kernel whose own signature is valid.
#[derive(Clone, Debug)]
pub struct KernelSig {
    /// Which kernel.
    pub role: KernelRole,
    /// Its function.
    pub func: FnId,
    /// The input arrays in parameter order, with their lengths.
    pub inputs: Vec<(Arg, usize)>,
    /// The output: `Some(n)` for `[f64; n]`, `None` for `f64`.
    pub output: Option<usize>,
}

/// The checked kernels of a model.
pub struct Signatures {
    /// The sizes (of the reference kernels; see [`check`]).
    pub dims: Dims,
    /// Discrete or continuous (`None` if `#[dynamics]` is missing or malformed).
    pub time_domain: Option<TimeDomain>,
    /// Every kernel whose own signature is valid, in source order.
    pub kernels: Vec<KernelSig>,
}

fn expected_inputs(role: KernelRole) -> &'static [Arg] {
    if role.is_terminal() {
        &[Arg::State, Arg::Param]
    } else {
        &[Arg::State, Arg::Control, Arg::Param]
    }
}

fn form(role: KernelRole) -> String {
    let params = if role.is_terminal() {
        "x: [f64; NX], p: [f64; NP]"
    } else {
        "x: [f64; NX], u: [f64; NU], p: [f64; NP]"
    };
    let ret = match role {
        KernelRole::Dynamics => "[f64; NX]",
        KernelRole::StageCost | KernelRole::TerminalCost => "f64",
        KernelRole::PathConstraint => "[f64; NG]",
        KernelRole::TerminalConstraint => "[f64; NGT]",
    };
    format!("`fn({params}) -> {ret}`")
}

/// Checks every kernel's signature, then that all kernels agree on `NX`, `NU` and `NP`
/// (the `#[dynamics]` function is the reference; without a valid one, the first valid
/// kernel that has the array), and evaluates `rk4_steps`.
pub fn check<'a>(def: &ModelDef<'a>, ev: &mut Evaluator<'_, 'a>) -> Signatures {
    let mut sigs = Vec::new();
    // Every input array whose type is a valid `[f64; n]`, also of kernels whose signature
    // is otherwise wrong, for the agreement check: (role, function, arg, n, source).
    let mut arrays: Vec<(KernelRole, FnId, Arg, usize, At<'a>)> = Vec::new();
    for k in &def.kernels {
        let f = &def.fns[k.func.0];
        let attr = k.role.attribute();
        let expected = expected_inputs(k.role);
        if f.params.len() != expected.len() {
            let at: At<'a> = if f.params.is_empty() {
                f.name
            } else {
                &f.sig.inputs
            };
            ev.diag().error(
                at,
                format!(
                    "wrong signature for a #[{attr}] function: it must be {}, but `{}` has {} \
                     parameter{}",
                    form(k.role),
                    f.name,
                    f.params.len(),
                    if f.params.len() == 1 { "" } else { "s" }
                ),
            );
            continue;
        }
        let mut ok = true;
        let mut inputs = Vec::new();
        for (param, &arg) in f.params.iter().zip(expected) {
            let Ok(ty) = ev.resolve_ty(&param.ty) else {
                ok = false;
                continue;
            };
            match ty.f64_array_len() {
                Some(n) => {
                    inputs.push((arg, n));
                    arrays.push((k.role, k.func, arg, n, param.ty.at));
                }
                None => {
                    if ty != Ty::Unknown {
                        ev.diag().error(
                            param.ty.at,
                            format!(
                                "wrong signature for a #[{attr}] function: parameter {} is `{}` \
                                 and must be `[f64; {}]` (the {}); the signature is {}",
                                expected.iter().position(|a| *a == arg).unwrap_or(0) + 1,
                                ty,
                                arg.size(),
                                arg.what(),
                                form(k.role)
                            ),
                        );
                    }
                    ok = false;
                }
            }
        }
        let ret = match &f.ret {
            Some(t) => ev.resolve_ty(t).ok(),
            None => Some(Ty::Unit),
        };
        let ret_at: At<'a> = match &f.ret {
            Some(t) => t.at,
            None => f.name,
        };
        let output = match (k.role, ret) {
            (_, None) | (_, Some(Ty::Unknown)) => {
                ok = false;
                None
            }
            (KernelRole::StageCost | KernelRole::TerminalCost, Some(Ty::F64)) => None,
            (KernelRole::Dynamics, Some(ty)) => {
                let nx = inputs.first().map(|&(_, n)| n);
                match (ty.f64_array_len(), nx) {
                    (Some(n), Some(nx)) if n == nx => Some(n),
                    (Some(n), Some(nx)) => {
                        ev.diag().error(
                            ret_at,
                            format!(
                                "wrong signature for a #[dynamics] function: it returns `[f64; \
                                 {n}]`, but the state `x` has {nx} elements (array length \
                                 mismatch: the dynamics return the next state, or ẋ, `[f64; NX]`)"
                            ),
                        );
                        ok = false;
                        None
                    }
                    (Some(n), None) => Some(n),
                    (None, _) => {
                        ev.diag().error(
                            ret_at,
                            format!(
                                "wrong signature for a #[dynamics] function: it returns `{ty}`, \
                                 but must return `[f64; NX]`; the signature is {}",
                                form(k.role)
                            ),
                        );
                        ok = false;
                        None
                    }
                }
            }
            (KernelRole::PathConstraint | KernelRole::TerminalConstraint, Some(ty))
                if ty.f64_array_len().is_some() =>
            {
                ty.f64_array_len()
            }
            (_, Some(ty)) => {
                ev.diag().error(
                    ret_at,
                    format!(
                        "wrong signature for a #[{attr}] function: it returns `{ty}`; the \
                         signature is {}",
                        form(k.role)
                    ),
                );
                ok = false;
                None
            }
        };
        if ok {
            sigs.push(KernelSig {
                role: k.role,
                func: k.func,
                inputs,
                output,
            });
        }
    }

    // Agreement on NX, NU, NP.
    let mut dims = Dims::default();
    for arg in [Arg::State, Arg::Control, Arg::Param] {
        let of_arg = || arrays.iter().filter(|a| a.2 == arg);
        let reference = of_arg()
            .find(|a| a.0 == KernelRole::Dynamics)
            .or_else(|| of_arg().next());
        let Some(&(ref_role, ref_func, _, n, _)) = reference else {
            continue;
        };
        match arg {
            Arg::State => dims.nx = n,
            Arg::Control => dims.nu = n,
            Arg::Param => dims.np = n,
        }
        let ref_name = def.fns[ref_func.0].name;
        for &(_, _, _, m, at) in of_arg() {
            if m != n {
                ev.diag().error(
                    at,
                    format!(
                        "array length mismatch: `{}` has {m} elements here, but {n} in the \
                         #[{}] function `{ref_name}`; all kernels of a model must agree on {} \
                         (the number of {})",
                        arg.name(),
                        ref_role.attribute(),
                        arg.size(),
                        arg.what()
                    ),
                );
            }
        }
    }
    for s in &sigs {
        match s.role {
            KernelRole::PathConstraint => dims.ng = s.output.unwrap_or(0),
            KernelRole::TerminalConstraint => dims.ngt = s.output.unwrap_or(0),
            _ => {}
        }
    }

    let time_domain = def
        .kernels
        .iter()
        .find(|k| k.role == KernelRole::Dynamics)
        .and_then(|k| time_domain(k, def, ev));
    Signatures {
        dims,
        time_domain,
        kernels: sigs,
    }
}

fn time_domain<'a>(
    k: &KernelDef<'a>,
    def: &ModelDef<'a>,
    ev: &mut Evaluator<'_, 'a>,
) -> Option<TimeDomain> {
    let steps = match k.dynamics.as_ref()? {
        DynamicsKind::Discrete => return Some(TimeDomain::Discrete),
        DynamicsKind::Continuous { rk4_steps } => *rk4_steps,
    };
    let value = match steps {
        Rk4Steps::Literal(n) => n,
        Rk4Steps::Const(id) => match ev.const_value(id, k.attr) {
            Ok(crate::symbolic::value::Value::Int(n)) => n,
            Ok(crate::symbolic::value::Value::Poison) | Err(_) => return None,
            Ok(other) => {
                ev.diag().error(
                    k.attr,
                    format!(
                        "`rk4_steps` must be a positive integer, but `{}` is `{}`",
                        def.consts[id.0].name,
                        other.ty()
                    ),
                );
                return None;
            }
        },
    };
    let max = ev.limits().max_rk4_steps;
    if value == 0 {
        ev.diag().error(
            k.attr,
            "`rk4_steps` must be at least 1 (the number of RK4 steps per interval)",
        );
        return None;
    }
    if value > max {
        ev.diag().error(
            k.attr,
            format!("`rk4_steps` is {value}; the limit is {max}"),
        );
        return None;
    }
    Some(TimeDomain::Continuous {
        rk4_steps: value as usize,
    })
}
