//! The closed-loop monitor of (2.37) on synthetic sequences with known decrease and known
//! violations.

use nmpc_certify::monitor::*;

fn settings(alpha: f64) -> MonitorSettings {
    MonitorSettings {
        certified_alpha: alpha,
        absolute_tolerance: 1e-9,
        relative_tolerance: 0.0,
    }
}

#[test]
fn geometric_decrease_has_a_known_empirical_alpha() {
    // V_k = 100·0.8^k and ℓ_k = 0.25·V_k: V_k − V_{k+1} = 0.2·V_k = 0.8·ℓ_k, so α̂ = 0.8.
    let values: Vec<f64> = (0..=30).map(|k| 100.0 * 0.8f64.powi(k)).collect();
    let costs: Vec<f64> = values.iter().map(|v| 0.25 * v).collect();
    let r = check_relaxed_lyapunov(&values, &costs, &settings(0.5)).unwrap();
    assert_eq!(r.steps.len(), 30);
    for s in &r.steps {
        assert!((s.empirical_alpha.unwrap() - 0.8).abs() < 1e-12);
        assert!((s.slack - 0.3 * s.decrease_measure).abs() < 1e-9);
        assert!(!s.violated);
    }
    let (_, min) = r.min_empirical_alpha.unwrap();
    assert!((min - 0.8).abs() < 1e-12);
    assert!(r.holds());
    // Certifying α = 0.9 > 0.8 flags every step.
    let r = check_relaxed_lyapunov(&values, &costs, &settings(0.9)).unwrap();
    assert_eq!(r.violations, (0..30).collect::<Vec<_>>());
}

#[test]
fn injected_violations_are_found_at_their_steps() {
    let mut values: Vec<f64> = (0..=20).map(|k| 50.0 - 2.0 * k as f64).collect();
    let costs = vec![2.0; 20];
    // α̂ = 1 everywhere, except: step 5 increases V (α̂ = −0.5), step 12 decreases too little
    // for α = 0.5 (α̂ = 0.25).
    values[6] = values[5] + 1.0;
    values[13] = values[12] - 0.5;
    let r = check_relaxed_lyapunov(&values, &costs, &settings(0.5)).unwrap();
    assert_eq!(r.violations, vec![5, 12]);
    assert_eq!(r.min_empirical_alpha.unwrap().0, 5);
    assert!((r.steps[5].empirical_alpha.unwrap() + 0.5).abs() < 1e-12);
    assert!((r.steps[12].empirical_alpha.unwrap() - 0.25).abs() < 1e-12);
    // The step after each injected value decreases by more than usual and holds.
    assert!(!r.steps[6].violated && !r.steps[13].violated);
}

#[test]
fn tolerance_absorbs_solver_inaccuracy_only() {
    // V stays constant with ℓ = 1e-7: α̂ = 0, violation of α = 0.5 by 5e-8.
    let values = [1.0, 1.0];
    let costs = [1e-7];
    let strict = check_relaxed_lyapunov(&values, &costs, &settings(0.5)).unwrap();
    assert_eq!(strict.violations, vec![0]);
    let tolerant = MonitorSettings {
        certified_alpha: 0.5,
        absolute_tolerance: 1e-7,
        relative_tolerance: 0.0,
    };
    assert!(check_relaxed_lyapunov(&values, &costs, &tolerant)
        .unwrap()
        .holds());
    let relative = MonitorSettings {
        certified_alpha: 0.5,
        absolute_tolerance: 0.0,
        relative_tolerance: 1e-7,
    };
    assert!(check_relaxed_lyapunov(&values, &costs, &relative)
        .unwrap()
        .holds());
}

#[test]
fn zero_stage_cost_has_no_empirical_alpha() {
    // At the set point V = ℓ = 0: no α̂, no violation; an increase from there is flagged.
    let r = check_relaxed_lyapunov(&[0.0, 0.0, 1.0], &[0.0, 0.0, 0.0], &settings(0.3)).unwrap();
    assert_eq!(r.steps[0].empirical_alpha, None);
    assert!(!r.steps[0].violated);
    assert!(r.steps[1].violated);
    assert_eq!(r.min_empirical_alpha, None);
}

#[test]
fn streaming_equals_the_slice_form() {
    let values: Vec<f64> = (0..=15).map(|k| 10.0 / (1.0 + k as f64)).collect();
    let costs: Vec<f64> = (0..=15).map(|k| 3.0 / (1.0 + k as f64).powi(2)).collect();
    let s = settings(0.6);
    let slice = check_relaxed_lyapunov(&values, &costs, &s).unwrap();
    let mut m = LyapunovMonitor::new(s).unwrap();
    assert_eq!(m.observe(values[0], costs[0]).unwrap(), None);
    for k in 1..values.len() {
        let c = m.observe(values[k], costs[k]).unwrap().unwrap();
        assert_eq!(c, slice.steps[k - 1]);
    }
    assert_eq!(m.report(), &slice);
    let records = check_records(values.iter().copied().zip(costs.iter().copied()), &s).unwrap();
    assert_eq!(records, slice);
    // V_k − V_{k+1} = 10/((k+1)(k+2)), ℓ_k = 3/(k+1)²: α̂_k = (10/3)(k+1)/(k+2) ≥ 5/3 > 1.
    assert!(slice.holds());
    assert!((slice.min_empirical_alpha.unwrap().1 - 5.0 / 3.0).abs() < 1e-12);
}

#[test]
fn bad_input_is_an_error() {
    let s = settings(0.5);
    assert!(check_relaxed_lyapunov(&[1.0, 0.5], &[0.1, 0.1, 0.1], &s).is_err());
    assert!(check_relaxed_lyapunov(&[1.0, f64::NAN], &[0.1], &s).is_err());
    assert!(check_relaxed_lyapunov(&[1.0, -0.5], &[0.1], &s).is_err());
    assert!(check_relaxed_lyapunov(&[1.0, 0.5], &[-0.1], &s).is_err());
    assert!(LyapunovMonitor::new(settings(1.5)).is_err());
    assert!(LyapunovMonitor::new(settings(f64::NAN)).is_err());
    assert!(LyapunovMonitor::new(MonitorSettings {
        absolute_tolerance: -1.0,
        ..settings(0.5)
    })
    .is_err());
    // An empty or single-value log has no steps.
    assert!(check_relaxed_lyapunov(&[], &[], &s)
        .unwrap()
        .steps
        .is_empty());
    assert!(check_relaxed_lyapunov(&[1.0], &[], &s).unwrap().holds());
}
