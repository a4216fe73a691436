//! The problem zoo (`nmpc_models::zoo`): cold starts and closed loops of standard NMPC
//! problems from the literature, checked against independent oracles — an RK4 of the
//! models' plain-Rust right-hand sides, the chain's rest position from its force
//! recursion, the CSTR's steady state and the quadrotor's hover thrust in closed form,
//! the obstacles' clearance along the loop. Short loops here; the full loops are the
//! `#[ignore]`d tests (`cargo test --release -p nmpc --test it zoo:: -- --ignored`).

use nmpc::prelude::*;
use nmpc::ClosedLoopRecord;
use nmpc_models::zoo::{self, cart_pole, chain, cstr, quadrotor, unicycle, Problem};

/// One classical RK4 step of `f` over `h`.
fn rk4(f: impl Fn(&[f64], &[f64]) -> Vec<f64>, x: &[f64], u: &[f64], h: f64) -> Vec<f64> {
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(a, b)| a + s * b).collect()
    };
    let k1 = f(x, u);
    let k2 = f(&add(x, &k1, h / 2.0), u);
    let k3 = f(&add(x, &k2, h / 2.0), u);
    let k4 = f(&add(x, &k3, h), u);
    (0..x.len())
        .map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        .collect()
}

/// Every solve of the loop solved.
fn all_solved(r: &ClosedLoopRecord) {
    for (n, s) in r.status.iter().enumerate() {
        assert!(
            s.is_solved(),
            "step {n}: {s:?} after {} its",
            r.iterations[n]
        );
    }
}

fn settings() -> SqpSettings {
    SqpSettings::default()
}

/// The cold start converges, and its trajectory is consistent with an independent RK4 of
/// the model's plain-Rust right-hand side, and within the force bound.
#[test]
fn cart_pole_cold_start_solves_and_matches_an_independent_integration() {
    let p = cart_pole::problem().unwrap();
    let mut sqp = p.solver(settings()).unwrap();
    let sol = sqp.solve(&p.x0).unwrap();
    assert!(
        sol.status.is_solved(),
        "{:?} after {}",
        sol.status,
        sol.iterations
    );
    let f = |x: &[f64], u: &[f64]| {
        cart_pole::cart_pole::f([x[0], x[1], x[2], x[3]], [u[0]], []).to_vec()
    };
    for k in 0..cart_pole::HORIZON {
        let next = rk4(f, sol.x(k), sol.u(k), cart_pole::DT);
        for (a, b) in next.iter().zip(sol.x(k + 1)) {
            assert!((a - b).abs() < 1e-7, "stage {k}: {a} vs {b}");
        }
        assert!(sol.u(k)[0].abs() <= cart_pole::FORCE_LIMIT + 1e-8);
    }
    // The swing-up uses the force bound: a hanging pendulum cannot be raised in 0.8 s
    // gently.
    let peak = (0..cart_pole::HORIZON)
        .map(|k| sol.u(k)[0].abs())
        .fold(0.0, f64::max);
    assert!(peak > 0.99 * cart_pole::FORCE_LIMIT, "peak force {peak}");
}

fn cart_pole_loop(steps: usize) -> ClosedLoopRecord {
    let p = cart_pole::problem().unwrap();
    let r = p.closed_loop(settings(), steps).unwrap();
    all_solved(&r);
    r
}

#[test]
fn cart_pole_closed_loop_swings_up() {
    // 40 steps (0.8 s): the pole passes the horizontal.
    let r = cart_pole_loop(40);
    let top = (0..=r.steps()).map(|n| r.x(n)[1]).fold(0.0, f64::max);
    assert!(top > std::f64::consts::FRAC_PI_2, "highest angle {top}");
}

#[test]
#[ignore = "the full 100-step loop; run in release"]
fn cart_pole_full_loop_stays_upright() {
    let r = cart_pole_loop(100);
    let x = r.final_state();
    assert!(
        (x[1] - std::f64::consts::PI).abs() < 0.05 && x[0].abs() < 0.1,
        "{x:?}"
    );
}

/// The rest position of the force recursion is an equilibrium of the generated model's
/// plain-Rust right-hand side, for every chain length.
#[test]
fn chain_rest_position_is_an_equilibrium() {
    fn check<const NX: usize>(masses: usize, f: impl Fn([f64; NX]) -> [f64; NX]) {
        let x = chain::rest_state(masses, chain::REFERENCE_END).unwrap();
        assert_eq!(x.len(), NX);
        let end = &x[3 * (masses - 2)..3 * (masses - 1)];
        for (a, b) in end.iter().zip(chain::REFERENCE_END) {
            assert!((a - b).abs() < 1e-12, "{masses} masses: end {end:?}");
        }
        let dx = f(x.clone().try_into().unwrap());
        let worst = dx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst < 1e-10, "{masses} masses: |ẋ| = {worst}");
    }
    check::<9>(3, |x| chain::chain3::f(x, [0.0; 3], x));
    check::<15>(4, |x| chain::chain4::f(x, [0.0; 3], x));
    check::<21>(5, |x| chain::chain5::f(x, [0.0; 3], x));
    check::<27>(6, |x| chain::chain6::f(x, [0.0; 3], x));
    check::<33>(7, |x| chain::chain7::f(x, [0.0; 3], x));
    check::<39>(8, |x| chain::chain8::f(x, [0.0; 3], x));
    assert!(chain::rest_state(2, chain::REFERENCE_END).is_err());
    assert!(chain::rest_state(4, [f64::NAN, 0.0, 0.0]).is_err());
    assert!(chain::problem(chain::chain3::Model, 4, chain::Wall::None).is_err());
}

fn chain_loop<M: Model + Clone>(p: &Problem<M>, masses: usize, steps: usize) {
    let cold = p.cold_start(settings()).unwrap();
    assert!(cold.status.is_solved(), "{} cold: {cold:?}", p.name);
    let r = p.closed_loop(settings(), steps).unwrap();
    all_solved(&r);
    let reference = chain::rest_state(masses, chain::REFERENCE_END).unwrap();
    let error = r
        .final_state()
        .iter()
        .zip(&reference)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(error < 2e-3, "{}: distance to rest {error}", p.name);
    if let chain::Wall::At(y) = chain::WALL {
        if p.ocp.state_bounds_of(1).0[1] == y {
            for n in 0..=r.steps() {
                for i in 0..masses - 1 {
                    assert!(
                        r.x(n)[3 * i + 1] >= y - 1e-7,
                        "{} step {n} mass {i}",
                        p.name
                    );
                }
            }
        }
    }
}

#[test]
fn chain_closed_loops_return_to_rest() {
    for wall in [chain::Wall::None, chain::WALL] {
        let p = chain::problem(chain::chain3::Model, 3, wall).unwrap();
        chain_loop(&p, 3, 30);
        let p = chain::problem(chain::chain4::Model, 4, wall).unwrap();
        chain_loop(&p, 4, 30);
    }
}

#[test]
#[ignore = "chains up to 8 masses; run in release"]
fn chain_full_loops_return_to_rest() {
    for wall in [chain::Wall::None, chain::WALL] {
        chain_loop(
            &chain::problem(chain::chain5::Model, 5, wall).unwrap(),
            5,
            40,
        );
        chain_loop(
            &chain::problem(chain::chain6::Model, 6, wall).unwrap(),
            6,
            40,
        );
        chain_loop(
            &chain::problem(chain::chain7::Model, 7, wall).unwrap(),
            7,
            40,
        );
        chain_loop(
            &chain::problem(chain::chain8::Model, 8, wall).unwrap(),
            8,
            40,
        );
    }
}

/// The closed-form steady state is one of the model (and the printed operating point to
/// the four digits the paper gives), and the loop settles at the optimal steady state,
/// which lies on the closed-form curve.
#[test]
fn cstr_settles_at_the_closed_form_steady_state() {
    let (c, tc) = cstr::steady_state(350.0);
    assert!(
        (c - 0.5).abs() < 1e-4 && (tc - 300.0).abs() < 1e-2,
        "{c} {tc}"
    );
    let dx = cstr::cstr::f([c, 350.0], [tc], []);
    assert!(dx[0].abs() < 1e-12 && dx[1].abs() < 1e-9, "{dx:?}");
    let p = cstr::problem().unwrap();
    let cold = p.cold_start(settings()).unwrap();
    assert!(cold.status.is_solved(), "{cold:?}");
    let r = p.closed_loop(settings(), p.loop_steps).unwrap();
    all_solved(&r);
    let x = r.final_state();
    let u = r.u(r.steps() - 1)[0];
    let (c, tc) = cstr::steady_state(x[1]);
    assert!(
        (x[0] - c).abs() < 1e-3 && (u - tc).abs() < 0.5,
        "{x:?} {u} vs {c} {tc}"
    );
    assert!(
        (x[1] - 350.0).abs() < 0.5 && (x[0] - 0.5).abs() < 0.01,
        "{x:?}"
    );
    for n in 0..r.steps() {
        let u = r.u(n)[0];
        assert!((cstr::COOLANT[0] - 1e-8..=cstr::COOLANT[1] + 1e-8).contains(&u));
    }
}

/// The loop keeps out of every obstacle at every sample and reaches the goal.
#[test]
fn unicycle_avoids_the_obstacles() {
    let p = unicycle::problem().unwrap();
    let cold = p.cold_start(settings()).unwrap();
    assert!(cold.status.is_solved(), "{cold:?}");
    let r = p.closed_loop(settings(), p.loop_steps).unwrap();
    all_solved(&r);
    for n in 0..=r.steps() {
        let x = r.x(n);
        for o in unicycle::unicycle::OBSTACLES {
            let dist = ((x[0] - o[0]).powi(2) + (x[1] - o[1]).powi(2)).sqrt();
            assert!(dist >= o[2] - 1e-6, "step {n}: {dist} inside r = {}", o[2]);
        }
    }
    let x = r.final_state();
    let miss = (x[0] - unicycle::GOAL[0]).hypot(x[1] - unicycle::GOAL[1]);
    assert!(miss < 0.05, "final {x:?}");
}

/// The quadrotor reaches the hover point and ends at the hover thrust `m g / 4` per rotor.
#[test]
fn quadrotor_hovers_at_the_target() {
    let p = quadrotor::problem().unwrap();
    let cold = p.cold_start(settings()).unwrap();
    assert!(cold.status.is_solved(), "{cold:?}");
    let r = p.closed_loop(settings(), p.loop_steps).unwrap();
    all_solved(&r);
    let x = r.final_state();
    for i in 0..3 {
        assert!((x[i] - quadrotor::TARGET[i]).abs() < 1e-2, "{x:?}");
    }
    let hover = quadrotor::quadrotor::MASS * quadrotor::quadrotor::GRAVITY / 4.0;
    for &f in r.u(r.steps() - 1) {
        assert!((f - hover).abs() < 1e-2, "thrust {f} vs {hover}");
    }
}

/// Every zoo problem's cold start, at the default settings.
#[test]
fn every_cold_start_converges_at_defaults() {
    fn solved<M: Model + Clone>(p: &Problem<M>) {
        let c = p.cold_start(SqpSettings::default()).unwrap();
        assert!(c.status.is_solved(), "{}: {c:?}", p.name);
        assert!(c.iterations <= SqpSettings::default().max_iter);
    }
    solved(&zoo::cart_pole::problem().unwrap());
    solved(&zoo::cstr::problem().unwrap());
    solved(&zoo::unicycle::problem().unwrap());
    solved(&zoo::quadrotor::problem().unwrap());
    solved(&chain::problem(chain::chain3::Model, 3, chain::WALL).unwrap());
}

/// The zoo as demo cases (short loops): every cold start is solved at the default settings,
/// every step of every loop is solved, and the runs name what their plots show (the
/// unicycle's obstacles are the model's, a planar run's plane indexes its states).
#[test]
fn zoo_cases_solve_their_cold_starts_and_loops_at_the_default_settings() {
    // The corridor runs are meant to fail with hard bounds (models/tests/it/corridor.rs).
    let cases: Vec<_> = zoo::cases::cases()
        .into_iter()
        .filter(|c| c.scenario != zoo::cases::CORRIDOR_SCENARIO)
        .collect();
    assert_eq!(cases.len(), 6);
    for case in &cases {
        let run = case.run(nmpc_models::RunLength::Short).unwrap();
        let metric = |name: &str| run.metric(name).unwrap().value;
        assert_eq!(metric("cold start solved"), 1.0, "{}", case.label);
        assert!(metric("cold-start SQP iterations") >= 1.0, "{}", case.label);
        assert!(
            run.converged && metric("unsolved steps") == 0.0,
            "{}",
            case.label
        );
        assert_eq!(
            run.record.steps(),
            zoo::cases::SHORT_STEPS,
            "{}",
            case.label
        );
        assert!(metric("worst solve time") >= metric("median solve time"));
        assert_eq!(
            run.state_names.len() * (run.record.steps() + 1),
            run.record.states.len()
        );
        if let Some([a, b]) = run.plane {
            assert!(a < run.state_names.len() && b < run.state_names.len());
        }
    }
    let unicycle_run = cases
        .iter()
        .find(|c| c.scenario == "zoo-unicycle")
        .unwrap()
        .run(nmpc_models::RunLength::Short)
        .unwrap();
    let obstacles: Vec<[f64; 3]> = unicycle_run
        .aims
        .iter()
        .filter_map(|a| match a {
            nmpc_models::Aim::Obstacle { centre, radius, .. } => {
                Some([centre[0], centre[1], *radius])
            }
            _ => None,
        })
        .collect();
    assert_eq!(obstacles, unicycle::unicycle::OBSTACLES.to_vec());
}
