//! The Riccati backend's re-centring of a stalled warm start
//! (`RiccatiSettings::recentre_stalled_warm_start`) on the cart-pole swing-up's real-time
//! iterations, whose first steps warm-start each QP from the previous sample's multipliers
//! while the iterate is still far from the loop's trajectory.

use nmpc::SqpSettings;
use nmpc::{simulate, ClosedLoopRecord, RiccatiQp, RiccatiSettings, Simulation, Sqp, SqpMode};
use nmpc_models::zoo::cart_pole;

/// The first `steps` real-time iterations of the swing-up with QP settings `qp`.
fn rti_loop(qp: RiccatiSettings, steps: usize) -> ClosedLoopRecord {
    let p = cart_pole::problem().unwrap();
    let settings = SqpSettings {
        mode: SqpMode::RealTimeIteration,
        ..SqpSettings::default()
    };
    let mut sqp = Sqp::<_, RiccatiQp>::with_qp_settings(p.ocp.clone(), settings, qp).unwrap();
    let options = Simulation {
        max_steps: steps,
        stop_on_failure: true,
    };
    simulate(&mut sqp, &p.x0, &options, |_, _| false).unwrap()
}

/// The loop's QPs are the same whatever their start, so the controls of the loops with and
/// without the re-centring agree with those of cold-started QPs (the oracle: no warm start
/// at all) to the QP tolerance; and the re-centring takes fewer interior-point iterations
/// than leaving the stalled warm starts alone (measured: the worst solve of these steps 20
/// → 11, `benches/RESULTS.md`).
#[test]
fn recentring_a_stalled_warm_start_keeps_the_solution_and_saves_iterations() {
    let steps = 10;
    let recentred = rti_loop(RiccatiSettings::default(), steps);
    let stalled = rti_loop(
        RiccatiSettings {
            recentre_stalled_warm_start: false,
            ..RiccatiSettings::default()
        },
        steps,
    );
    let cold = rti_loop(
        RiccatiSettings {
            warm_start: false,
            ..RiccatiSettings::default()
        },
        steps,
    );
    for rec in [&recentred, &stalled, &cold] {
        assert_eq!(rec.steps(), steps);
        assert!(
            rec.status.iter().all(|s| s.has_iterate()),
            "{:?}",
            rec.status
        );
    }
    for n in 0..steps {
        for rec in [&recentred, &stalled] {
            let (a, b) = (rec.u(n)[0], cold.u(n)[0]);
            assert!(
                (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
                "step {n}: {a} vs {b}"
            );
        }
    }
    let worst = |rec: &ClosedLoopRecord| rec.qp_iterations.iter().copied().max().unwrap();
    let total = |rec: &ClosedLoopRecord| rec.qp_iterations.iter().sum::<u32>();
    assert!(
        worst(&recentred) < worst(&stalled) && total(&recentred) < total(&stalled),
        "worst {} vs {}, total {} vs {} ({:?} vs {:?})",
        worst(&recentred),
        worst(&stalled),
        total(&recentred),
        total(&stalled),
        recentred.qp_iterations,
        stalled.qp_iterations
    );
}
