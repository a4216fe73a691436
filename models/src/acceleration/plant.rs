//! The plant of the closed loops: the plain ODE of a model integrated finely over each
//! sampling interval under the held control (the zero-order hold of (4.11)), with the
//! admissibility margin checked at every fine instant, i.e. *between* the samples that the
//! OCP constrains.

use crate::acceleration::admissible::PlanarAdmissibleSet;

/// Classical RK4 over one interval of length `dt` in `substeps` equal steps, for
/// ẋ = rhs(x) (the control is captured by `rhs`), calling `visit` at every fine instant
/// after the start (t = dt/substeps, 2dt/substeps, …, dt) with the state there.
pub fn integrate(
    x: &mut [f64],
    dt: f64,
    substeps: usize,
    rhs: impl Fn(&[f64], &mut [f64]),
    mut visit: impl FnMut(&[f64]),
) {
    let n = x.len();
    let h = dt / substeps as f64;
    let mut k = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut y = vec![0.0; n];
    for _ in 0..substeps {
        rhs(x, &mut k[0]);
        for (stage, weight) in [(1, 0.5), (2, 0.5), (3, 1.0)] {
            for i in 0..n {
                y[i] = x[i] + weight * h * k[stage - 1][i];
            }
            rhs(&y, &mut k[stage]);
        }
        for i in 0..n {
            x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        visit(x);
    }
}

/// The smallest slack of the planar admissible set at a world-frame state
/// (x₁, x₂, ẋ₁, ẋ₂): positive inside A, see [`PlanarAdmissibleSet::margin`]; NaN for a
/// non-finite state (whose slacks `PlanarAdmissibleSet::margin` would skip as NaN).
pub fn planar_margin(set: &PlanarAdmissibleSet, world: [f64; 4]) -> f64 {
    if world.iter().all(|v| v.is_finite()) {
        set.margin(world)
    } else {
        f64::NAN
    }
}

/// The signed distance of a world-frame state (x₁, x₂, ẋ₁, ẋ₂) to ∂A: the smaller of the
/// two axes' signed distances in their (x, v) planes (positive inside). NaN input gives
/// NaN, so that a broken run shows up in the series rather than as a panic.
pub fn distance_to_boundary(set: &PlanarAdmissibleSet, world: [f64; 4]) -> f64 {
    let d1 = set.axes[0].signed_distance(world[0], world[2]);
    let d2 = set.axes[1].signed_distance(world[1], world[3]);
    match (d1, d2) {
        (Ok(a), Ok(b)) => a.min(b),
        _ => f64::NAN,
    }
}
