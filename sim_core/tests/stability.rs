//! The simulator's failure detector against the truth on a small stability grid (issue 5):
//! every run that diverges or leaves the contact law's valid overlap range is flagged, and no
//! stable, valid run is.

use sim_core::stability::{DropScene, Outcome};

#[test]
fn the_detector_flags_every_failed_run_and_no_stable_one() {
    let scene = DropScene {
        per_side: 3,
        duration: 0.08,
        ..DropScene::default()
    };
    let mut runs = Vec::new();
    for &dt_fraction in &[0.1, 0.9, 2.0] {
        for &youngs_modulus in &[1e5, 1e7, 1e9] {
            let r = scene.run(youngs_modulus, dt_fraction).unwrap();
            println!(
                "dt/dt_crit {dt_fraction:<4} E {youngs_modulus:.0e} Pa: truth {:<15} detected {:<15} \
                 peak overlap {:.3e} r (limit {}), energy gain {:+.2e} of the drop energy (limit {}), \
                 {} steps",
                r.truth.as_str(),
                r.detected.as_str(),
                r.peak_overlap_ratio,
                scene.max_overlap_ratio,
                r.energy_gain,
                scene.energy_tolerance,
                r.steps
            );
            runs.push(r);
        }
    }
    // The grid spans all three outcomes, so the comparison below is not vacuous.
    for o in [Outcome::Stable, Outcome::Diverged, Outcome::InvalidOverlap] {
        assert!(
            runs.iter().any(|r| r.truth == o),
            "no run is truly {}",
            o.as_str()
        );
    }
    for r in &runs {
        assert_eq!(
            r.truth.is_failure(),
            r.detected.is_failure(),
            "dt/dt_crit {} E {:e}: truth {}, detected {}",
            r.dt_fraction,
            r.youngs_modulus,
            r.truth.as_str(),
            r.detected.as_str()
        );
    }
}
