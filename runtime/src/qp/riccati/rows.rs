//! The inequality and equality rows of the QP and their part of the interior-point
//! iteration.
//!
//! # Rows
//! Every bound of a variable and every path or terminal constraint is one *row*
//! `lo ≤ aᵀ y_k ≤ hi` on the variables `y_k` of one stage, with `a = e_j` for a bound
//! (a *box* row) or a row of `G_k` / `G_T` (a *general* row). A row with `lo = hi` is an
//! **equality** `aᵀ y_k = e`; every other row contributes one *side* per finite bound,
//! `σ aᵀ y_k + s = b` with `σ = +1, b = hi` or `σ = −1, b = −lo`, a slack `s ≥ 0` and a
//! multiplier `λ ≥ 0`.
//!
//! Why equalities are not two opposite sides: `aᵀy ≤ e` and `−aᵀy ≤ −e` leave no interior,
//! `s₊ + s₋ = 0` at every feasible point, so an interior-point method can only approach
//! them through infeasible iterates, with slacks, multipliers and the primal error all tied
//! to `μ`. The QP then comes out accurate to a few `μ` only, which was too coarse for the
//! SQP on the chapter-4 robot with its orientation fixed (x₃ = x₆ = 0): its line search
//! rejected the QP steps and the SQP stalled at a stationarity of 0.04.
//!
//! # Elimination
//! With the residuals `r_i = σ aᵀy + s − b` and `r_c = s λ − σμ` (per side) the Newton
//! equations of a side give `Δs = −r_i − σ aᵀΔy` and `Δλ = (−r_c − λ Δs)/s`, and its
//! stationarity term `σ a Δλ` becomes `a (w aᵀΔy + γ)` with the weight `w = λ/s` and
//! `γ = σ (λ r_i − r_c)/s`; the sides of one row add up. An equality row carries a free
//! multiplier `η` and is solved with a dual regularisation `δ` (the Newton row
//! `aᵀΔy − δΔη = −r_q`, `r_q = aᵀy − e`): `Δη = (aᵀΔy + r_q)/δ`, i.e. `w = 1/δ`,
//! `γ = r_q/δ`. Since the residuals are always evaluated exactly, `δ` only perturbs the
//! Newton direction, not the solution: the iteration converges to the exact KKT point
//! (`r_q` shrinks by a factor of about `δ·aᵀH̃⁻¹a` per step; redundant equalities, such as a
//! fixed state whose dynamics are fixed too, stay solvable). Either way every row adds
//! `w a aᵀ` to its stage's Hessian block and `γ a` to its gradient: the Newton system keeps
//! the stage structure that the Riccati recursion needs.
//!
//! # Soft sides
//! A side may be soft (see [`crate::qp`]): it is then not a hard side but one of the
//! [`SoftSides`], with a second slack and multiplier and its own elimination (the
//! `soft` module), and a row with a soft side is never an equality. Its weight and
//! gradient term enter the same diagonals and per-row terms as the hard sides'.
//!
//! # Storage
//! Box rows need no coefficients: their sides and equalities address the variable in the
//! stacked vector directly, and their weights collect in one diagonal per variable. Only
//! general rows keep per-row values `aᵀy`. Sides are listed box sides first; the lists are
//! rebuilt (without allocating) whenever the values change which rows are equalities.

use crate::prelude::*;

use core::ops::Range;

use super::dense::{axpy, dot};
use super::soft::SoftSides;
use crate::layout::OcpDims;
use crate::qp::{QpData, QpStructure};

/// Which multiplier of the QP solution a general row's multiplier belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    /// Path constraint `i` (stage-major).
    Path(usize),
    /// Terminal constraint `i`.
    Terminal(usize),
}

/// The general rows of one stage.
#[derive(Clone, Debug)]
struct StageRows {
    /// Offset of `y_k` in the stacked variable.
    offset: usize,
    /// Length of `y_k`.
    n: usize,
    /// General rows (indices); row `g` has its `n` coefficients at
    /// `coefficients[coefficient_start + (g − rows.start)·n ..]`.
    rows: Range<usize>,
    coefficient_start: usize,
}

/// What a side or an equality constrains.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Subject {
    /// The variable with this index in the stacked vector.
    Variable(usize),
    /// The general row with this index.
    Row(usize),
}

/// A row that may carry a bound pair: a variable or a general row, with the structural
/// finiteness of its sides.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    subject: Subject,
    lower_finite: bool,
    upper_finite: bool,
    /// The constraint row ([`OcpDims::n_rows`]) for the soft weights.
    row: usize,
    lower_soft: bool,
    upper_soft: bool,
}

/// The rows of the QP with their slacks, multipliers, residuals and Newton directions.
#[derive(Clone, Debug)]
pub struct Rows {
    stages: Vec<StageRows>,
    /// Every row with a finite side: box rows first, then general rows.
    candidates: Vec<Candidate>,
    general_target: Vec<Target>,
    coefficients: Vec<f64>,
    /// `1/δ` of the equality rows.
    equality_weight: f64,
    // Sides: subject, sign and bound; box sides first (`box_sides` of them).
    sides: usize,
    box_sides: usize,
    side_subject: Vec<usize>,
    side_sign: Vec<f64>,
    side_bound: Vec<f64>,
    // Equalities: subject and value `e`, box equalities first.
    equalities: usize,
    box_equalities: usize,
    equality_subject: Vec<usize>,
    equality_value: Vec<f64>,
    // Per variable of the stacked vector: the box rows' weight.
    box_weight: Vec<f64>,
    // Per general row.
    value: Vec<f64>,
    step_value: Vec<f64>,
    weight: Vec<f64>,
    gradient: Vec<f64>,
    multiplier: Vec<f64>,
    // Per equality.
    eta: Vec<f64>,
    deta: Vec<f64>,
    r_q: Vec<f64>,
    // Per side.
    s: Vec<f64>,
    lambda: Vec<f64>,
    r_i: Vec<f64>,
    r_c: Vec<f64>,
    ds: Vec<f64>,
    dlambda: Vec<f64>,
    inv_s: Vec<f64>,
    /// The step limit of the last `recover`.
    step_limit: f64,
    /// The soft sides.
    soft: SoftSides,
}

/// Which right-hand side [`Rows::eliminate`] builds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// New weights (the system is factorised) with the current `r_c`: the predictor, the
    /// starting point, or a problem without sides.
    Factorize,
    /// The same weights, with Mehrotra's corrector `r_c = s∘λ + Δs_aff∘Δλ_aff − σμ` for
    /// this `σμ`.
    Correct(f64),
}

/// The rows' residual norms and complementarity at an iterate (see [`Rows::residuals`]).
#[derive(Clone, Copy, Debug)]
pub struct RowResiduals {
    /// `‖r_i‖∞`.
    pub sides: f64,
    /// `‖r_q‖∞`.
    pub equalities: f64,
    /// `μ = sᵀλ / m` (zero without sides).
    pub mu: f64,
    /// `max(‖λ‖∞, ‖η‖∞)`.
    pub multiplier_scale: f64,
    /// `‖r_t‖∞`, the soft slacks' stationarity (zero without soft sides).
    pub soft_dual: f64,
}

/// One step of `‖·‖∞` (see [`norm_inf`]): the running maximum `max` of `|x|` and whether
/// a NaN was seen.
#[inline(always)]
fn max_abs(max: f64, nan: bool, x: f64) -> (f64, bool) {
    let a = x.abs();
    (if a > max { a } else { max }, nan | x.is_nan())
}

/// `‖v‖∞` (NaN if an entry is NaN).
pub fn norm_inf(v: &[f64]) -> f64 {
    // NaN is tracked on the side, so the maximum can be a plain comparison (which skips
    // NaN and compiles to one `max` instruction, unlike `f64::max`'s NaN handling); both
    // are branch-free, which lets the loop vectorise.
    let (max, nan) = v
        .iter()
        .fold((0.0f64, false), |(m, nan), &x| max_abs(m, nan, x));
    if nan {
        f64::NAN
    } else {
        max
    }
}

impl Rows {
    /// The rows of `s`: every variable and every path or terminal constraint with a finite
    /// side (structurally; which rows are equalities is decided by the values).
    pub fn new(s: &QpStructure) -> Self {
        let d = s.dims;
        let n_variables = d.n_variables();
        let mut candidates = Vec::new();
        for var in 0..n_variables {
            if s.lower_finite[var] || s.upper_finite[var] {
                candidates.push(Candidate {
                    subject: Subject::Variable(var),
                    lower_finite: s.lower_finite[var],
                    upper_finite: s.upper_finite[var],
                    row: var,
                    lower_soft: s.is_soft(var, false),
                    upper_soft: s.is_soft(var, true),
                });
            }
        }
        let mut stages = Vec::with_capacity(d.horizon + 1);
        let mut general_target = Vec::new();
        let mut coefficients_len = 0;
        for k in 0..=d.horizon {
            let vars = if k < d.horizon { d.z(k) } else { d.x(k) };
            let n = vars.len();
            let first = general_target.len();
            let coefficient_start = coefficients_len;
            let count = if k < d.horizon { d.ng } else { d.ngt };
            for j in 0..count {
                let (lo, hi, t, row) = if k < d.horizon {
                    let i = k * d.ng + j;
                    (
                        s.path_lower_finite[i],
                        s.path_upper_finite[i],
                        Target::Path(i),
                        n_variables + i,
                    )
                } else {
                    (
                        s.terminal_lower_finite[j],
                        s.terminal_upper_finite[j],
                        Target::Terminal(j),
                        n_variables + d.horizon * d.ng + j,
                    )
                };
                if lo || hi {
                    candidates.push(Candidate {
                        subject: Subject::Row(general_target.len()),
                        lower_finite: lo,
                        upper_finite: hi,
                        row,
                        lower_soft: s.is_soft(row, false),
                        upper_soft: s.is_soft(row, true),
                    });
                    general_target.push(t);
                    coefficients_len += n;
                }
            }
            stages.push(StageRows {
                offset: vars.start,
                n,
                rows: first..general_target.len(),
                coefficient_start,
            });
        }
        let rows = candidates.len();
        let generals = general_target.len();
        let sides = candidates
            .iter()
            .map(|c| usize::from(c.lower_finite) + usize::from(c.upper_finite))
            .sum();
        let per_general = || vec![0.0; generals];
        let per_side = || vec![0.0; sides];
        let per_row = || vec![0.0; rows];
        Self {
            stages,
            candidates,
            general_target,
            coefficients: vec![0.0; coefficients_len],
            equality_weight: 1.0,
            sides: 0,
            box_sides: 0,
            side_subject: vec![0; sides],
            side_sign: per_side(),
            side_bound: per_side(),
            equalities: 0,
            box_equalities: 0,
            equality_subject: vec![0; rows],
            equality_value: per_row(),
            box_weight: vec![0.0; n_variables],
            value: per_general(),
            step_value: per_general(),
            weight: per_general(),
            gradient: per_general(),
            multiplier: per_general(),
            eta: per_row(),
            deta: per_row(),
            r_q: per_row(),
            s: per_side(),
            lambda: per_side(),
            r_i: per_side(),
            r_c: per_side(),
            ds: per_side(),
            dlambda: per_side(),
            inv_s: per_side(),
            step_limit: 1.0,
            soft: SoftSides::new(s.soft_sides()),
        }
    }

    /// Loads coefficients and bounds, classifies the rows (`lo = hi`: equality) and lists
    /// the sides and equalities.
    pub fn fill(&mut self, d: &OcpDims, data: &QpData<'_>) {
        let (nz, ng, ngt) = (d.nz(), d.ng, d.ngt);
        for (k, st) in self.stages.iter().enumerate() {
            for (i, g) in st.rows.clone().enumerate() {
                let c = &mut self.coefficients
                    [st.coefficient_start + i * st.n..st.coefficient_start + (i + 1) * st.n];
                match self.general_target[g] {
                    Target::Path(idx) => {
                        let j = idx - k * ng;
                        for (col, cv) in c.iter_mut().enumerate() {
                            *cv = data.path_jacobian[k * ng * nz + j + col * ng];
                        }
                    }
                    Target::Terminal(j) => {
                        for (col, cv) in c.iter_mut().enumerate() {
                            *cv = data.terminal_jacobian[j + col * ngt];
                        }
                    }
                }
            }
        }
        let (mut sides, mut equalities) = (0, 0);
        self.soft.count = 0;
        for pass_box in [true, false] {
            for c in &self.candidates {
                let (subject, lo, hi) = match c.subject {
                    Subject::Variable(v) => (v, data.lower[v], data.upper[v]),
                    Subject::Row(g) => {
                        let (lo, hi) = match self.general_target[g] {
                            Target::Path(i) => (data.path_lower[i], data.path_upper[i]),
                            Target::Terminal(i) => (data.terminal_lower[i], data.terminal_upper[i]),
                        };
                        (g, lo, hi)
                    }
                };
                if matches!(c.subject, Subject::Variable(_)) != pass_box {
                    continue;
                }
                let soft = c.lower_soft || c.upper_soft;
                if c.lower_finite && c.upper_finite && lo == hi && !soft {
                    self.equality_subject[equalities] = subject;
                    self.equality_value[equalities] = lo;
                    equalities += 1;
                    continue;
                }
                for (finite, sign, bound, soft) in [
                    (c.upper_finite, 1.0, hi, c.upper_soft),
                    (c.lower_finite, -1.0, -lo, c.lower_soft),
                ] {
                    if soft {
                        let (l1, l2) = if sign > 0.0 {
                            (data.soft_l1_upper[c.row], data.soft_l2_upper[c.row])
                        } else {
                            (data.soft_l1_lower[c.row], data.soft_l2_lower[c.row])
                        };
                        self.soft.push(subject, sign, bound, l1, l2);
                    } else if finite {
                        self.side_subject[sides] = subject;
                        self.side_sign[sides] = sign;
                        self.side_bound[sides] = bound;
                        sides += 1;
                    }
                }
            }
            if pass_box {
                self.box_sides = sides;
                self.box_equalities = equalities;
                self.soft.boxes = self.soft.count;
            }
        }
        self.sides = sides;
        self.equalities = equalities;
    }

    /// Number of inequality sides, hard and soft.
    pub fn sides(&self) -> usize {
        self.sides + self.soft.count
    }

    /// Number of complementarity pairs: one per hard side, two per soft side.
    pub fn pairs(&self) -> usize {
        self.sides + self.soft.pairs()
    }

    /// `‖z‖∞` of the soft sides (the scale of their slacks' stationarity).
    pub fn soft_weight_scale(&self) -> f64 {
        self.soft.weight_norm()
    }

    /// Whether every soft weight is finite and non-negative.
    pub fn soft_weights_valid(&self) -> bool {
        let m = self.soft.count;
        self.soft.l1[..m]
            .iter()
            .chain(&self.soft.l2[..m])
            .all(|w| w.is_finite() && *w >= 0.0)
    }

    /// Sets the dual regularisation `δ` of the equality rows.
    pub fn set_equality_regularization(&mut self, delta: f64) {
        self.equality_weight = 1.0 / delta;
    }

    /// `1 + ‖(b, e)‖∞`: the scale of the right-hand sides (bounds and equality values).
    pub fn rhs_scale(&self) -> f64 {
        1.0 + norm_inf(&self.side_bound[..self.sides])
            .max(norm_inf(&self.equality_value[..self.equalities]))
            .max(self.soft.rhs_norm())
    }

    /// `out_g = a_gᵀ y_k` for every general row.
    fn values(&self, y: &[f64], out: &mut [f64]) {
        for st in &self.stages {
            let yk = &y[st.offset..st.offset + st.n];
            let c = &self.coefficients[st.coefficient_start..];
            for (i, g) in st.rows.clone().enumerate() {
                out[g] = dot(&c[i * st.n..(i + 1) * st.n], yk);
            }
        }
    }

    /// `out += Σ_g a_g x_g` over the general rows (each `a_g` placed at its stage).
    fn add_transpose(&self, x: &[f64], out: &mut [f64]) {
        for st in &self.stages {
            let ok = &mut out[st.offset..st.offset + st.n];
            let c = &self.coefficients[st.coefficient_start..];
            for (i, g) in st.rows.clone().enumerate() {
                if x[g] != 0.0 {
                    axpy(x[g], &c[i * st.n..(i + 1) * st.n], ok);
                }
            }
        }
    }

    /// `aᵀy` of side `i`.
    #[inline]
    fn side_lhs(&self, i: usize, y: &[f64], values: &[f64]) -> f64 {
        let subject = self.side_subject[i];
        if i < self.box_sides {
            y[subject]
        } else {
            values[subject]
        }
    }

    /// Starting values of the iterate for the least-squares start: `s = λ = 1`, `η = 0`
    /// (see `RiccatiQp::initial_point`).
    pub fn unit_start(&mut self) {
        let m = self.sides;
        self.s[..m].fill(1.0);
        self.lambda[..m].fill(1.0);
        self.eta.fill(0.0);
        self.soft.unit_start();
    }

    /// Raises every slack and multiplier of the hard sides to at least `delta` (see
    /// `RiccatiQp::interior_point`: the re-centring of a stalled warm start). The soft
    /// sides keep theirs: their multipliers are capped by the penalty weights.
    pub fn raise_to(&mut self, delta: f64) {
        let m = self.sides;
        for v in [&mut self.s[..m], &mut self.lambda[..m]] {
            for x in v.iter_mut() {
                *x = x.max(delta);
            }
        }
    }

    /// After the least-squares solve: `η ← Δη`, and `s = b − σaᵀy`, `λ = −s`, each shifted
    /// into the positive orthant (by `1 − min` if its minimum is not positive).
    pub fn finish_start(&mut self, y: &[f64]) {
        let m = self.sides;
        let mut value = core::mem::take(&mut self.value);
        self.values(y, &mut value);
        for i in 0..m {
            let s = self.side_bound[i] - self.side_sign[i] * self.side_lhs(i, y, &value);
            self.s[i] = s;
            self.lambda[i] = -s;
        }
        self.soft.finish_start(|part, subject| {
            if part == 0 {
                y[subject]
            } else {
                value[subject]
            }
        });
        self.value = value;
        let e = self.equalities;
        self.eta[..e].copy_from_slice(&self.deta[..e]);
        for v in [&mut self.s[..m], &mut self.lambda[..m]] {
            let min = v.iter().fold(f64::INFINITY, |a, x| a.min(*x));
            if min <= 0.0 {
                for x in v.iter_mut() {
                    *x += 1.0 - min;
                }
            }
        }
    }

    /// Warm start from a guess of the signed multipliers (layout of
    /// [`crate::qp::QpSolution`]): per side `s = max(b, floor²/max(σν, floor))`, the
    /// distance of `y = 0` from its bound (raised so that no iterate starts on the
    /// boundary, where an interior-point step cannot move), and `λ = max(σν, floor²/s)`;
    /// `η = ν` per equality. The limits are symmetric in `s` and `λ`: every side whose
    /// slack or multiplier is small starts on a complementarity product `sλ ≥ floor²`,
    /// the same for all (a centred start). An inactive side (small `σν`) gets
    /// `λ = floor²/s` instead of `λ = floor`, whose products would reach `floor · b`
    /// (measured along the benchmark loops: 15 % fewer interior-point iterations per full
    /// SQP solve on the holonomic and arm problems, 4 % on path following); an active side
    /// (bound reached, `b ≈ 0`) gets `s = floor²/(σν)` instead of `s = floor`, whose
    /// product `floor · σν` grows with the multiplier (on the square path, whose
    /// multipliers reach 10³, `μ` started at 3·10⁻³ with a floor of 10⁻⁶). Measured
    /// against `s = max(b, floor)`: interior-point iterations per full solve, sinusoid
    /// 4.41 → 2.91, square 14.15 → 11.67; per real-time iteration (then with a floor of
    /// 10⁻²), sinusoid 7.40 → 4.90, square 12.25 → 11.93, Newton–Euler arm 2.23 → 2.35; the
    /// other loops within ±0.02. It is also what lets the real-time iteration use the
    /// small floor (see `RiccatiSettings::warm_start_floor`). Returns whether the guess
    /// had a non-zero multiplier (an all-zero guess carries no scale information, and the
    /// caller should start cold instead).
    pub fn warm_start(
        &mut self,
        bounds: &[f64],
        path: &[f64],
        terminal: &[f64],
        floor: f64,
    ) -> bool {
        let general = |g: usize| match self.general_target[g] {
            Target::Path(i) => path[i],
            Target::Terminal(i) => terminal[i],
        };
        let mut informative = false;
        for i in 0..self.equalities {
            let subject = self.equality_subject[i];
            let nu = if i < self.box_equalities {
                bounds[subject]
            } else {
                general(subject)
            };
            informative |= nu != 0.0;
            self.eta[i] = nu;
        }
        for i in 0..self.sides {
            let subject = self.side_subject[i];
            let nu = if i < self.box_sides {
                bounds[subject]
            } else {
                general(subject)
            };
            informative |= nu != 0.0;
            let guess = self.side_sign[i] * nu;
            let slack = self.side_bound[i].max(floor * floor / guess.max(floor));
            self.s[i] = slack;
            self.lambda[i] = guess.max(floor * floor / slack);
        }
        informative |= self.soft.warm_start(
            |part, subject| {
                if part == 0 {
                    bounds[subject]
                } else {
                    general(subject)
                }
            },
            floor,
        );
        informative
    }

    /// Residuals at `y`: `r_i = σ aᵀy + s − b` per side and `r_q = aᵀy − e` per equality;
    /// adds the rows' stationarity term `Σ a (Σ σλ + η)` to `r_d` and sets the
    /// predictor's complementarity residual `r_c = s∘λ`. The norms and `μ` are taken in
    /// the same passes (sums in index order, so that `μ` is the number [`Rows::mu`]
    /// computes).
    pub fn residuals(&mut self, y: &[f64], r_d: &mut [f64]) -> RowResiduals {
        let mut value = core::mem::take(&mut self.value);
        self.values(y, &mut value);
        self.multiplier.fill(0.0);
        let (e, eb) = (self.equalities, self.box_equalities);
        // Box equalities address `y` and `r_d`, general ones the row values and `multiplier`;
        // every subject carries at most one equality, so the split keeps each sum's order.
        for (range, lhs, out) in [
            (0..eb, y, &mut *r_d),
            (eb..e, &value[..], &mut self.multiplier[..]),
        ] {
            let subject = &self.equality_subject[range.clone()];
            let n = subject.len();
            let (target, eta, r_q) = (
                &self.equality_value[range.clone()][..n],
                &self.eta[range.clone()][..n],
                &mut self.r_q[range][..n],
            );
            for i in 0..n {
                r_q[i] = lhs[subject[i]] - target[i];
                out[subject[i]] += eta[i];
            }
        }
        let (m, mb) = (self.sides, self.box_sides);
        let (mut r_max, mut r_nan, mut sum) = (0.0f64, false, 0.0f64);
        // Box sides first, as in the lists: the two sides of one subject stay in order.
        for (range, lhs, out) in [
            (0..mb, y, &mut *r_d),
            (mb..m, &value[..], &mut self.multiplier[..]),
        ] {
            let subject = &self.side_subject[range.clone()];
            let n = subject.len();
            let (sign, bound, s, lambda) = (
                &self.side_sign[range.clone()][..n],
                &self.side_bound[range.clone()][..n],
                &self.s[range.clone()][..n],
                &self.lambda[range.clone()][..n],
            );
            let (r_i, r_c) = (&mut self.r_i[range.clone()][..n], &mut self.r_c[range][..n]);
            // Equal lengths: one bounds check per side covers both `lhs` and `out`.
            let out = &mut out[..lhs.len()];
            for i in 0..n {
                let r = sign[i] * lhs[subject[i]] + s[i] - bound[i];
                r_i[i] = r;
                out[subject[i]] += sign[i] * lambda[i];
                let c = s[i] * lambda[i];
                r_c[i] = c;
                // `0 + s₀λ₀ = s₀λ₀` (no `−0` among positive slacks and multipliers): the
                // same sum as `dense::dot`.
                sum += c;
                (r_max, r_nan) = max_abs(r_max, r_nan, r);
            }
        }
        let soft = if self.soft.count > 0 {
            self.soft
                .residuals([y, &value], [r_d, &mut self.multiplier])
        } else {
            Default::default()
        };
        self.value = value;
        self.add_transpose(&self.multiplier, r_d);
        let pairs = m + self.soft.pairs();
        RowResiduals {
            sides: if r_nan {
                f64::NAN
            } else {
                r_max.max(soft.primal)
            },
            equalities: norm_inf(&self.r_q[..e]),
            mu: if pairs == 0 {
                0.0
            } else {
                (sum + soft.complementarity) / pairs as f64
            },
            // A separate pass: over a contiguous slice the maximum vectorises, which
            // costs less than one more step per side in the loop above.
            multiplier_scale: norm_inf(&self.lambda[..m])
                .max(norm_inf(&self.eta[..e]))
                .max(soft.multiplier_scale),
            soft_dual: soft.dual,
        }
    }

    /// `μ = (sᵀλ + Σ_soft sλ + tκ) / pairs` (zero without sides).
    pub fn mu(&self) -> f64 {
        let m = self.sides;
        let pairs = self.pairs();
        if pairs == 0 {
            return 0.0;
        }
        let soft = if self.soft.count > 0 {
            self.soft.complementarity()
        } else {
            0.0
        };
        (dot(&self.s[..m], &self.lambda[..m]) + soft) / pairs as f64
    }

    /// Sets `r_c = c` on every side (the starting point's right-hand side, after
    /// [`Rows::residuals`] set it to `s∘λ`).
    pub fn set_complementarity(&mut self, c: f64) {
        let m = self.sides;
        self.r_c[..m].fill(c);
        self.soft.set_complementarity(c);
    }

    /// The weights `w` and `1/s` (for [`Step::Factorize`]) and the gradient terms `γ` of
    /// every row; adds `Σ γ a` to `q`. [`Step::Correct`] first turns the predictor's
    /// `r_c = s∘λ` into Mehrotra's corrector `r_c = s∘λ + Δs_aff∘Δλ_aff − σμ`, with the
    /// predictor's directions (which must be the current ones; the corrector's
    /// [`Rows::recover`] then overwrites them).
    pub fn eliminate(&mut self, step: Step, q: &mut [f64]) {
        // One copy of the loops per case, so that the test is not made per side.
        match step {
            Step::Factorize => self.eliminate_rows::<true>(0.0, q),
            Step::Correct(sigma_mu) => self.eliminate_rows::<false>(sigma_mu, q),
        }
    }

    /// [`Rows::eliminate`]: `FACTORIZE` for [`Step::Factorize`], else the corrector with
    /// `σμ = sigma_mu`.
    fn eliminate_rows<const FACTORIZE: bool>(&mut self, sigma_mu: f64, q: &mut [f64]) {
        let w_eq = self.equality_weight;
        if FACTORIZE {
            self.box_weight.fill(0.0);
            self.weight.fill(0.0);
        }
        self.gradient.fill(0.0);
        let (e, eb) = (self.equalities, self.box_equalities);
        for (range, weights, gradient) in [
            (0..eb, &mut self.box_weight, &mut *q),
            (eb..e, &mut self.weight, &mut self.gradient[..]),
        ] {
            let subject = &self.equality_subject[range.clone()];
            let r_q = &self.r_q[range][..subject.len()];
            for (&subject, &r_q) in subject.iter().zip(r_q) {
                if FACTORIZE {
                    weights[subject] += w_eq;
                }
                gradient[subject] += w_eq * r_q;
            }
        }
        let (m, mb) = (self.sides, self.box_sides);
        for (range, weights, gradient) in [
            (0..mb, &mut self.box_weight, &mut *q),
            (mb..m, &mut self.weight, &mut self.gradient[..]),
        ] {
            let subject = &self.side_subject[range.clone()];
            let n = subject.len();
            let (sign, s, lambda, r_i, ds, dl) = (
                &self.side_sign[range.clone()][..n],
                &self.s[range.clone()][..n],
                &self.lambda[range.clone()][..n],
                &self.r_i[range.clone()][..n],
                &self.ds[range.clone()][..n],
                &self.dlambda[range.clone()][..n],
            );
            let (r_c, inv_s) = (
                &mut self.r_c[range.clone()][..n],
                &mut self.inv_s[range][..n],
            );
            // Equal lengths: one bounds check per side covers both targets.
            let weights = &mut weights[..gradient.len()];
            for i in 0..n {
                let (inv, rc) = if FACTORIZE {
                    let inv = 1.0 / s[i];
                    inv_s[i] = inv;
                    weights[subject[i]] += lambda[i] * inv;
                    (inv, r_c[i])
                } else {
                    let rc = r_c[i] + ds[i] * dl[i] - sigma_mu;
                    r_c[i] = rc;
                    (inv_s[i], rc)
                };
                gradient[subject[i]] += sign[i] * (lambda[i] * r_i[i] - rc) * inv;
            }
        }
        if self.soft.count > 0 {
            self.soft.eliminate::<FACTORIZE>(
                sigma_mu,
                [&mut self.box_weight, &mut self.weight],
                [q, &mut self.gradient],
            );
        }
        self.add_transpose(&self.gradient, q);
    }

    /// Adds the weights `Σ w a aᵀ` of stage `k`'s rows to the lower triangle of its block
    /// (column-major, leading dimension `ld`, `y_k`'s variables first).
    pub fn add_weights(&self, k: usize, block: &mut [f64], ld: usize) {
        let st = &self.stages[k];
        for (v, w) in self.box_weight[st.offset..st.offset + st.n]
            .iter()
            .enumerate()
        {
            block[v + v * ld] += w;
        }
        let c = &self.coefficients[st.coefficient_start..];
        for (i, g) in st.rows.clone().enumerate() {
            let w = self.weight[g];
            if w == 0.0 {
                continue;
            }
            let a = &c[i * st.n..(i + 1) * st.n];
            for (j, &aj) in a.iter().enumerate() {
                if aj != 0.0 {
                    axpy(w * aj, &a[j..], &mut block[j + j * ld..j * ld + st.n]);
                }
            }
        }
    }

    /// Recovers `Δs = −r_i − σaᵀΔy`, `Δλ = (−r_c − λΔs)/s` and `Δη = (aᵀΔy + r_q)/δ` from
    /// the primal direction, and in the same pass the step limit of [`Rows::max_step`].
    pub fn recover(&mut self, dy: &[f64]) {
        let mut step_value = core::mem::take(&mut self.step_value);
        self.values(dy, &mut step_value);
        let (m, mb) = (self.sides, self.box_sides);
        // The limits of the slacks and of the multipliers, each a running minimum.
        let (mut alpha_s, mut alpha_l) = (1.0f64, 1.0f64);
        for (range, lhs) in [(0..mb, dy), (mb..m, &step_value[..])] {
            let subject = &self.side_subject[range.clone()];
            let n = subject.len();
            let (sign, s, lambda, r_i, r_c, inv_s) = (
                &self.side_sign[range.clone()][..n],
                &self.s[range.clone()][..n],
                &self.lambda[range.clone()][..n],
                &self.r_i[range.clone()][..n],
                &self.r_c[range.clone()][..n],
                &self.inv_s[range.clone()][..n],
            );
            let (ds_out, dl_out) = (
                &mut self.ds[range.clone()][..n],
                &mut self.dlambda[range][..n],
            );
            for i in 0..n {
                let ds = -r_i[i] - sign[i] * lhs[subject[i]];
                let dl = (-r_c[i] - lambda[i] * ds) * inv_s[i];
                ds_out[i] = ds;
                dl_out[i] = dl;
                // `x + α dx < 0` exactly when `−x/dx < α`; it implies `dx < 0` since every
                // slack and multiplier is positive, and the division is only needed where
                // the current step would leave the orthant.
                //
                // The full step is tested first: for `α ≤ 1` and `dx < 0`, rounding is
                // monotone, so `fl(x + fl(α dx)) ≥ fl(x + dx)`; a side that the full step
                // keeps non-negative is never limiting (and `x + dx` needs no product).
                if s[i] + ds < 0.0 && s[i] + alpha_s * ds < 0.0 {
                    alpha_s = -s[i] / ds;
                }
                if lambda[i] + dl < 0.0 && lambda[i] + alpha_l * dl < 0.0 {
                    alpha_l = -lambda[i] / dl;
                }
            }
        }
        if self.soft.count > 0 {
            let mut alpha = (alpha_s, alpha_l);
            self.soft.recover([dy, &step_value], &mut alpha);
            (alpha_s, alpha_l) = alpha;
        }
        self.step_limit = if alpha_l < alpha_s { alpha_l } else { alpha_s };
        let (e, eb) = (self.equalities, self.box_equalities);
        let w_eq = self.equality_weight;
        for (range, lhs) in [(0..eb, dy), (eb..e, &step_value[..])] {
            let subject = &self.equality_subject[range.clone()];
            let n = subject.len();
            let (r_q, deta) = (&self.r_q[range.clone()][..n], &mut self.deta[range][..n]);
            for i in 0..n {
                deta[i] = w_eq * (lhs[subject[i]] + r_q[i]);
            }
        }
        self.step_value = step_value;
    }

    /// Largest `α ∈ (0, 1]` keeping `s + αΔs ≥ 0` and `λ + αΔλ ≥ 0` for the directions of
    /// the last [`Rows::recover`] (which computes it).
    pub fn max_step(&self) -> f64 {
        self.step_limit
    }
    /// The step along the current directions, at most `alpha`, to the minimum of the
    /// complementarity on the segment.
    ///
    /// Along the step `μ(α) = μ + aα + bα²` is a quadratic with `a = (sᵀΔλ + λᵀΔs)/m`
    /// and `b = ΔsᵀΔλ/m` (`m` pairs, soft ones included). For a Newton direction from an
    /// iterate whose primal and dual residuals are zero, its equations
    /// (`HΔy + EᵀΔπ + Σ a(σΔλ + Δη) = 0`, `EΔy = 0`, `Δs = −σaᵀΔy`, `aᵀΔy = δΔη`) give
    /// `ΔsᵀΔλ = ΔyᵀHΔy + δ‖Δη‖²` (plus the soft slacks' `Z Δt²`), non-negative since `Δy`
    /// satisfies the dynamics, on which the QP is convex. So `μ(α)` is convex, and its
    /// minimiser `α* = −a/(2b)` can lie well inside the step to the boundary: a longer
    /// step raises the complementarity again. A QP whose Hessian is small against its
    /// barrier terms does this at every iteration (a CSTR whose coolant temperature is
    /// penalised by `≈ 2·10⁻⁴ (ΔT_c)²` over a 90 K box): the iterate overshoots from near
    /// one bound of a state to near the other, the stale multiplier of the side it left
    /// pulls it back, and Mehrotra's method settles into a cycle of period four with
    /// `μ ≈ 10⁻²` and every residual at rounding, until the iteration limit. Stopping at
    /// `α*` is never worse for `μ` than the longer step, and it breaks the cycle.
    ///
    /// The caller applies this only once the primal and dual residuals are within their
    /// tolerances, where the argument holds: with larger residuals `b` may have either
    /// sign, and a shorter step also holds back the residuals, which shrink by `1 − α`
    /// (cutting at `α*` there too cost interior-point iterations along the benchmark
    /// loops, see `RiccatiQp::interior_point`). The step is kept where `μ(α)` is not
    /// convex (`b ≤ 0`) or does not decrease at first (`a ≥ 0`).
    pub fn limit_to_complementarity_minimum(&self, alpha: f64) -> f64 {
        let m = self.sides;
        let (s, l, ds, dl) = (
            &self.s[..m],
            &self.lambda[..m],
            &self.ds[..m],
            &self.dlambda[..m],
        );
        let (mut slope, mut curvature) = (0.0, 0.0);
        for i in 0..m {
            slope += s[i] * dl[i] + l[i] * ds[i];
            curvature += ds[i] * dl[i];
        }
        if self.soft.count > 0 {
            let (a, b) = self.soft.complementarity_slope_curvature();
            slope += a;
            curvature += b;
        }
        // `−a < 2bα` is `α* < α` without a division (`b > 0`).
        if curvature > 0.0 && slope < 0.0 && -slope < 2.0 * curvature * alpha {
            -slope / (2.0 * curvature)
        } else {
            alpha
        }
    }

    /// `μ` after a step of length `alpha` along the current directions.
    pub fn mu_after(&self, alpha: f64) -> f64 {
        let m = self.sides;
        let pairs = self.pairs();
        if pairs == 0 {
            return 0.0;
        }
        let (s, l, ds, dl) = (
            &self.s[..m],
            &self.lambda[..m],
            &self.ds[..m],
            &self.dlambda[..m],
        );
        let mut sum = 0.0;
        for i in 0..m {
            sum += (s[i] + alpha * ds[i]) * (l[i] + alpha * dl[i]);
        }
        if self.soft.count > 0 {
            sum += self.soft.complementarity_after(alpha);
        }
        sum / pairs as f64
    }

    /// `s, λ, η += α (Δs, Δλ, Δη)`.
    pub fn take_step(&mut self, alpha: f64) {
        let (m, e) = (self.sides, self.equalities);
        axpy(alpha, &self.ds[..m], &mut self.s[..m]);
        axpy(alpha, &self.dlambda[..m], &mut self.lambda[..m]);
        axpy(alpha, &self.deta[..e], &mut self.eta[..e]);
        self.soft.take_step(alpha);
    }

    /// Whether every multiplier is finite.
    pub fn finite(&self) -> bool {
        self.lambda[..self.sides]
            .iter()
            .chain(&self.eta[..self.equalities])
            .all(|v| v.is_finite())
            && self.soft.finite()
    }

    /// `bᵀλ + eᵀη`, the rows' part of a Farkas certificate's value.
    pub fn farkas_value(&self) -> f64 {
        dot(&self.side_bound[..self.sides], &self.lambda[..self.sides])
            + dot(
                &self.equality_value[..self.equalities],
                &self.eta[..self.equalities],
            )
            + self.soft.farkas_value()
    }

    /// Writes the signed multipliers `Σ σλ + η` of every row into the solution's bound,
    /// path and terminal multipliers (which must be zeroed before).
    pub fn output(&self, bounds: &mut [f64], path: &mut [f64], terminal: &mut [f64]) {
        let mut general = |g: usize, v: f64| match self.general_target[g] {
            Target::Path(i) => path[i] += v,
            Target::Terminal(i) => terminal[i] += v,
        };
        for i in 0..self.equalities {
            let subject = self.equality_subject[i];
            if i < self.box_equalities {
                bounds[subject] += self.eta[i];
            } else {
                general(subject, self.eta[i]);
            }
        }
        for i in 0..self.sides {
            let subject = self.side_subject[i];
            let v = self.side_sign[i] * self.lambda[i];
            if i < self.box_sides {
                bounds[subject] += v;
            } else {
                general(subject, v);
            }
        }
        self.soft.output(|part, subject, v| {
            if part == 0 {
                bounds[subject] += v;
            } else {
                general(subject, v);
            }
        });
    }
}
