//! The admissible set of a double-integrator axis (chapter 4, theory of barriers), checked
//! by simulation: states inside stay feasible under braking, states outside violate the
//! bound under every admissible control.

use nmpc_models::acceleration::admissible::{AxisLimits, PlanarAdmissibleSet};

/// A small deterministic generator of uniform numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Exact zero-order-hold step of ẍ = u over h.
fn step(x: f64, v: f64, u: f64, h: f64) -> (f64, f64) {
    (x + v * h + 0.5 * u * h * h, v + u * h)
}

/// max |x| and max |v| over [0, 8 s] under a state-feedback policy held constant over steps
/// of 1 ms; the peak of x inside a step (where v changes sign) is included exactly. With
/// `stop_at_rest`, a step in which the control would reverse the motion ends at rest (the
/// continuous-time braking control switches to 0 when v reaches 0).
fn run(
    x0: f64,
    v0: f64,
    stop_at_rest: bool,
    policy: &mut dyn FnMut(f64, f64) -> f64,
) -> (f64, f64) {
    let h = 1e-3;
    let (mut x, mut v) = (x0, v0);
    let (mut mx, mut mv) = (x.abs(), v.abs());
    for _ in 0..8000 {
        let u = policy(x, v);
        let tc = if u != 0.0 { -v / u } else { f64::INFINITY };
        if tc > 0.0 && tc < h {
            let peak = x + v * tc + 0.5 * u * tc * tc;
            mx = mx.max(peak.abs());
            if stop_at_rest {
                x = peak;
                v = 0.0;
                continue;
            }
        }
        (x, v) = step(x, v, u, h);
        mx = mx.max(x.abs());
        mv = mv.max(v.abs());
    }
    (mx, mv)
}

fn limits() -> Vec<AxisLimits> {
    vec![
        AxisLimits::new(1.0, 1.0, 1.0).unwrap(),
        AxisLimits::new(2.0, 0.8, 0.5).unwrap(),
        AxisLimits::new(0.5, 3.0, 2.0).unwrap(),
    ]
}

#[test]
fn states_just_inside_stay_feasible_under_braking() {
    let mut rng = Lcg(1);
    for axis in limits() {
        let vm = axis.reachable_speed();
        for _ in 0..200 {
            // A point on the upper barrier x = x̄ − v²/(2ā), moved inward by 1e-6.
            let v = rng.range(0.0, vm) * (1.0 - 1e-9);
            let x = axis.position - v * v / (2.0 * axis.acceleration) - 1e-6;
            if x < -axis.position {
                continue;
            }
            assert!(axis.contains(x, v));
            let (mx, mv) = run(x, v, true, &mut |_, v| axis.braking_control(v));
            assert!(
                mx <= axis.position + 1e-12,
                "{axis:?} from ({x}, {v}): max |x| = {mx}"
            );
            assert!(mv <= axis.velocity + 1e-12);
            // The mirror state on the lower barrier.
            let (mx, _) = run(-x, -v, true, &mut |_, v| axis.braking_control(v));
            assert!(mx <= axis.position + 1e-12);
        }
    }
}

#[test]
fn states_just_outside_violate_the_bound_for_every_control() {
    let mut rng = Lcg(2);
    for axis in limits() {
        let vm = axis.reachable_speed();
        for _ in 0..40 {
            let v = rng.range(0.05 * vm, vm);
            let x = axis.position - v * v / (2.0 * axis.acceleration) + 1e-4;
            if x.abs() > axis.position {
                continue;
            }
            assert!(!axis.contains(x, v), "({x}, {v}) is outside the barrier");
            // Full braking (u = −ā), the control that keeps x smallest, still crosses x̄ ...
            let (mx, _) = run(x, v, true, &mut |_, v| axis.braking_control(v));
            assert!(mx > axis.position, "braking from ({x}, {v}) stays inside");
            // ... and so does every other admissible control: random bang-bang switching,
            // random constant controls and a saturated PD law.
            let switch = rng.range(0.0, 2.0);
            let level = rng.range(-1.0, 1.0) * axis.acceleration;
            let mut t = 0.0;
            let mut bang = |_: f64, _: f64| {
                t += 1e-3;
                if t < switch {
                    -axis.acceleration
                } else {
                    axis.acceleration
                }
            };
            assert!(run(x, v, false, &mut bang).0 > axis.position);
            assert!(run(x, v, false, &mut |_, _| level).0 > axis.position);
            let a_bar = axis.acceleration;
            let mut pd = |x: f64, v: f64| (-10.0 * x - 5.0 * v).clamp(-a_bar, a_bar);
            assert!(run(x, v, false, &mut pd).0 > axis.position);
        }
    }
}

#[test]
fn membership_matches_the_three_constraints() {
    let axis = AxisLimits::new(1.0, 1.0, 1.0).unwrap();
    assert!(axis.contains(0.5, 1.0), "on the barrier: 0.5 + 1/2 = 1");
    assert!(!axis.contains(0.5 + 1e-12, 1.0));
    assert!(axis.contains(-1.0, 1.0), "moving inward from the far wall");
    assert!(!axis.contains(1.0, 1e-6), "at the wall, moving out");
    assert!(axis.contains(1.0, -1.0));
    assert!(!axis.contains(0.0, 1.0 + 1e-12), "speed bound");
    assert!(!axis.contains(f64::NAN, 0.0));
    let m = axis.margin(0.2, -0.6);
    assert!((m.position - 0.8).abs() < 1e-15);
    assert!((m.velocity - 0.4).abs() < 1e-15);
    assert!((m.braking - (1.0 - (0.2 - 0.18f64).abs())).abs() < 1e-15);
    // With v̄ > 2√(āx̄) the kernel's speeds stop at 2√(āx̄).
    let fast = AxisLimits::new(1.0, 5.0, 1.0).unwrap();
    assert_eq!(fast.reachable_speed(), 2.0);
    assert!(fast.contains(-1.0, 2.0));
    assert!(!fast.contains(-1.0, 2.0 + 1e-9));
}

#[test]
fn constraint_function_and_gradient() {
    let axis = AxisLimits::new(1.5, 2.0, 0.7).unwrap();
    let mut rng = Lcg(3);
    for _ in 0..200 {
        let (x, v) = (rng.range(-1.5, 1.5), rng.range(-2.0, 2.0));
        let g = axis.stopping_position_gradient(x, v);
        let h = 1e-6;
        let dx = (axis.stopping_position(x + h, v) - axis.stopping_position(x - h, v)) / (2.0 * h);
        let dv = (axis.stopping_position(x, v + h) - axis.stopping_position(x, v - h)) / (2.0 * h);
        assert!((g[0] - dx).abs() < 1e-8 && (g[1] - dv).abs() < 1e-8);
        let [up, down] = axis.barrier_constraints(x, v);
        let inside_barrier = up <= 0.0 && down <= 0.0;
        assert_eq!(
            inside_barrier && x.abs() <= 1.5 && v.abs() <= 2.0,
            axis.contains(x, v)
        );
    }
    // v|v| is C¹: the gradient is continuous through v = 0 (both one-sided values 0).
    assert_eq!(
        axis.stopping_position_gradient(0.0, 1e-300)[1],
        axis.stopping_position_gradient(0.0, -1e-300)[1]
    );
}

#[test]
fn signed_distance_against_a_sampled_boundary() {
    let mut rng = Lcg(4);
    for axis in limits() {
        let (xb, vm) = (axis.position, axis.reachable_speed());
        // Dense samples of ∂A: the barrier arcs plus the straight pieces.
        let mut boundary = axis.barrier_curve(4001);
        let top_right = xb - vm * vm / (2.0 * axis.acceleration);
        for i in 0..=4000 {
            let s = i as f64 / 4000.0;
            boundary.push([xb, -vm * s]);
            boundary.push([-xb, vm * s]);
            boundary.push([-xb + s * (top_right + xb), vm]);
            boundary.push([-top_right + s * (xb + top_right), -vm]);
        }
        for _ in 0..100 {
            let (x, v) = (
                rng.range(-1.5 * xb, 1.5 * xb),
                rng.range(-1.5 * vm, 1.5 * vm),
            );
            let d = axis.signed_distance(x, v).unwrap();
            let brute = boundary
                .iter()
                .map(|p| (p[0] - x).hypot(p[1] - v))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d >= 0.0, axis.contains(x, v), "sign at ({x}, {v})");
            // The sampled boundary overestimates the distance by at most its spacing.
            assert!(d.abs() <= brute + 1e-12, "({x}, {v}): {d} vs {brute}");
            assert!(
                brute - d.abs() < 2e-3 * xb.max(vm),
                "({x}, {v}): {d} vs {brute}"
            );
        }
    }
    let axis = AxisLimits::new(1.0, 1.0, 1.0).unwrap();
    assert_eq!(axis.signed_distance(0.0, 0.0).unwrap(), 1.0);
    assert!(axis.signed_distance(0.5, 1.0).unwrap().abs() < 1e-15);
    assert!(axis.signed_distance(f64::NAN, 0.0).is_err());
}

#[test]
fn intersample_overshoot_is_bounded_and_tight() {
    let mut rng = Lcg(5);
    for axis in limits() {
        let h = 0.2;
        let bound = axis.intersample_overshoot(h);
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            // Half of the samples are uniform in X, half hug the upper barrier at the speeds
            // v ≤ āh where an overshoot is possible.
            let (x, v) = if i % 2 == 0 {
                (
                    rng.range(-axis.position, axis.position),
                    rng.range(-axis.velocity, axis.velocity),
                )
            } else {
                let v = rng.range(0.0, axis.acceleration * h);
                (
                    axis.position - v * v / (2.0 * axis.acceleration) - rng.range(0.0, 1e-3),
                    v,
                )
            };
            if !axis.contains(x, v) {
                continue;
            }
            let u = rng.range(-1.0, 1.0) * axis.acceleration;
            // The OCP imposes A at both samples of the step.
            let (xn, vn) = step(x, v, u, h);
            if !axis.contains(xn, vn) {
                continue;
            }
            let mut peak = x.abs().max(xn.abs());
            if u != 0.0 {
                let tc = -v / u;
                if tc > 0.0 && tc < h {
                    peak = peak.max((x + v * tc + 0.5 * u * tc * tc).abs());
                }
            }
            worst = worst.max(peak - axis.position);
        }
        assert!(worst <= bound + 1e-12, "{axis:?}: {worst} > {bound}");
        // The bound is attained from the barrier point with v = āhσ² under u = −āσ,
        // σ = (√5 − 1)/2: the peak is x̄ + āh²σ⁵/2 and the end sample lies on x = x̄.
        let sigma = 0.5 * (5f64.sqrt() - 1.0);
        // σ⁵ = (5√5 − 11)/2 (powers of the golden ratio).
        let closed = (5.0 * 5f64.sqrt() - 11.0) / 4.0 * axis.acceleration * h * h;
        assert!((bound - closed).abs() < 1e-15);
        let v = axis.acceleration * h * sigma * sigma;
        let x = axis.position - v * v / (2.0 * axis.acceleration);
        let u = -axis.acceleration * sigma;
        let tc = -v / u;
        let peak = x + v * tc + 0.5 * u * tc * tc;
        let (xn, vn) = step(x, v, u, h);
        assert!(axis.contains(x, v));
        assert!((xn - axis.position).abs() < 1e-14 && vn < 0.0);
        assert!((peak - axis.position - bound).abs() < 1e-14);
        assert!(
            worst > 0.9 * bound,
            "sampling near the barrier comes close: {worst}"
        );
    }
}

#[test]
fn planar_set_is_the_product_of_the_axes() {
    let set = PlanarAdmissibleSet::THESIS_SECTION_4_5;
    set.validate().unwrap();
    let a = set.axes[0];
    let mut rng = Lcg(6);
    for _ in 0..500 {
        let s = [
            rng.range(-1.2, 1.2),
            rng.range(-1.2, 1.2),
            rng.range(-1.2, 1.2),
            rng.range(-1.2, 1.2),
        ];
        assert_eq!(
            set.contains(s),
            a.contains(s[0], s[2]) && a.contains(s[1], s[3])
        );
        assert_eq!(set.contains(s), set.margin(s) >= 0.0);
        let g = set.barrier_constraints(s);
        assert_eq!(g[0..2], a.barrier_constraints(s[0], s[2]));
        assert_eq!(g[2..4], a.barrier_constraints(s[1], s[3]));
    }
    assert!(AxisLimits::new(0.0, 1.0, 1.0).is_err());
    assert!(AxisLimits::new(1.0, f64::INFINITY, 1.0).is_err());
}

#[test]
fn planar_margin_of_a_nan_state_is_nan_not_a_finite_slack() {
    let set = PlanarAdmissibleSet::THESIS_SECTION_4_5;
    // Each component NaN in turn, the others well inside: the margin must not hide it.
    for k in 0..4 {
        let mut s = [0.1, -0.1, 0.05, 0.0];
        s[k] = f64::NAN;
        assert!(set.margin(s).is_nan(), "component {k}: {}", set.margin(s));
        assert!(!set.contains(s));
    }
    assert!(set.margin([0.1, -0.1, 0.05, 0.0]) > 0.0);
}
