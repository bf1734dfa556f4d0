//! A small hollow-sphere case (the paper's Fig. 9 scene, scaled down so it runs in seconds): the
//! pressure on the rigid inner sphere rises as the granulate's Young's modulus falls.

use sim_core::scene::HollowSphereSpec;

fn small_spec() -> HollowSphereSpec {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../params/hollow_sphere.yaml");
    let mut spec = HollowSphereSpec::load(&path).expect("the shipped scene loads");
    // About half the paper's radii, the same 2 mm spheres (2.25 diameters of granulate), a
    // level-2 mesh (320 triangles per membrane).
    spec.inner_radius = 0.01;
    spec.outer_radius = 0.019;
    spec.membrane.level = 2;
    spec.rest.max_time = 0.05;
    spec
}

#[test]
fn pressure_on_the_inner_sphere_rises_as_the_granulate_softens() {
    let spec = small_spec();
    let packing = spec.pack().expect("packing");
    println!(
        "{} spheres, volume fraction {:.3}",
        packing.positions.len(),
        packing.volume_fraction
    );
    let mut last = None;
    for e in [1e9, 3e8, 1e8] {
        let r = spec.run(e, &packing, 1, &mut |_| {}).expect("run");
        println!(
            "E {e:.0e} Pa: p = {:.1} Pa (spread {:.3}), at rest {} after {:.4} s ({} steps), \
             peak overlap/r {:.4}, valid {}",
            r.pressure,
            r.pressure_spread,
            r.at_rest,
            r.time,
            r.steps,
            r.peak_overlap_ratio,
            r.valid()
        );
        assert!(
            r.at_rest,
            "E = {e:e}: not at rest within {} s",
            spec.rest.max_time
        );
        assert!(r.valid(), "E = {e:e}: the run is flagged");
        assert!(r.pressure.is_finite() && r.pressure >= 0.0);
        if let Some(stiffer) = last {
            assert!(
                r.pressure > stiffer,
                "E = {e:e}: p = {} Pa is not above the stiffer granulate's {stiffer} Pa",
                r.pressure
            );
        }
        last = Some(r.pressure);
    }
}

#[test]
fn invalid_scene_values_name_the_field() {
    let mut spec = small_spec();
    spec.outer_radius = 0.012;
    let e = spec.validate().unwrap_err().to_string();
    assert!(e.contains("hollow_sphere.outer_radius"), "{e}");
    let mut spec = small_spec();
    spec.grain.poisson_ratio = 0.7;
    let e = spec.validate().unwrap_err().to_string();
    assert!(
        e.contains("hollow_sphere.grain") && e.contains("poisson"),
        "{e}"
    );
    let mut spec = small_spec();
    spec.membrane.level = 12;
    let e = spec.validate().unwrap_err().to_string();
    assert!(e.contains("hollow_sphere.membrane.level"), "{e}");
    // The fidelity fields: a step fraction outside (0, 1] or beside an absolute step, a bulk
    // Poisson's ratio outside (-1, 0.5].
    type Break = fn(&mut HollowSphereSpec);
    let cases: [(&str, &str, Break); 4] = [
        ("hollow_sphere.time_step_fraction", "(0, 1]", |s| {
            s.time_step_fraction = Some(1.5)
        }),
        ("hollow_sphere.time_step_fraction", "(0, 1]", |s| {
            s.time_step_fraction = Some(f64::NAN)
        }),
        ("hollow_sphere.time_step_fraction", "null when", |s| {
            s.time_step = Some(1e-6);
            s.time_step_fraction = Some(0.2);
        }),
        ("hollow_sphere.bulk_poisson_ratio", "(-1, 0.5]", |s| {
            s.bulk_poisson_ratio = 0.6
        }),
    ];
    for (field, range, break_it) in cases {
        let mut spec = small_spec();
        break_it(&mut spec);
        let e = spec.validate().unwrap_err().to_string();
        println!("{field}: {e}");
        assert!(e.contains(field) && e.contains(range), "{e}");
        assert!(spec.analytic_pressure().is_err());
    }
}

/// With an initial gap between the inner membrane and the rigid sphere, a stiff granulate
/// shrinks too little under the vacuum to press on the sphere, while a softer one closes most of
/// the gap: the pressure falls much more steeply with E than without the gap (Fig. 9's shape;
/// without a gap it hardly depends on E, as the continuum p_c, which does not depend on E at all).
#[test]
fn an_initial_gap_steepens_the_fall_of_the_pressure_with_stiffness() {
    let sweep = |gap: f64| {
        let mut spec = small_spec();
        spec.inner_gap = gap;
        let packing = spec.pack().expect("packing");
        [SOFT, STIFF].map(|e| {
            let r = spec.run(e, &packing, 1, &mut |_| {}).expect("run");
            println!(
                "gap {:.2} mm, E {e:.0e} Pa: p = {:.1} Pa, at rest {}, peak overlap/r {:.4}, valid {}",
                gap * 1e3,
                r.pressure,
                r.at_rest,
                r.peak_overlap_ratio,
                r.valid()
            );
            assert!(r.at_rest && r.valid(), "gap {gap} m, E = {e:e}: the run is flagged");
            r.pressure
        })
    };
    let [soft, stiff] = sweep(0.0);
    let [soft_gap, stiff_gap] = sweep(GAP);
    let (ratio, ratio_gap) = (stiff / soft, stiff_gap / soft_gap);
    println!(
        "p(1e10) / p(1e8): {ratio:.3} without the gap, {ratio_gap:.3} with it (must be below half); \
         p(1e10) with / without the gap: {:.3} (must be below 0.1)",
        stiff_gap / stiff
    );
    assert!(
        stiff_gap < 0.1 * stiff,
        "the stiff granulate still presses: {stiff_gap} Pa"
    );
    assert!(
        ratio_gap < 0.5 * ratio,
        "the gap did not steepen p(E): {ratio_gap} against {ratio}"
    );
}

/// Gap (m) and the two moduli (Pa) of the test above, all in the overlap detector's valid range.
const GAP: f64 = 6e-4;
const SOFT: f64 = 1e8;
const STIFF: f64 = 1e10;

/// The membrane has no thickness, so a grain pressing on it also overlaps the rigid sphere
/// behind it. The scene keeps those grain-sphere contacts (`sphere_touches_grains`, the way
/// Fig. 9 was made); without them the inner membrane alone must pass the pressure on. It does,
/// with a loss that grows as the grains soften and dent the latex deeper: in the full scene
/// 0.8 % less at E = 1e10 Pa, 6.1 % at 1e8 (README, "Contacts through the membrane"); in this
/// small one 3.2 % at 1e9 and 11.8 % at 1e8.
#[test]
fn the_inner_membrane_alone_passes_the_pressure_on_to_the_sphere() {
    let spec = small_spec();
    let packing = spec.pack().expect("packing");
    let membrane_only = HollowSphereSpec {
        sphere_touches_grains: false,
        ..spec.clone()
    };
    let mut loss_at_stiffer = None;
    for e in [1e9, 1e8] {
        let with = spec.run(e, &packing, 1, &mut |_| {}).expect("run");
        let without = membrane_only.run(e, &packing, 1, &mut |_| {}).expect("run");
        let loss = 1.0 - without.pressure / with.pressure;
        println!(
            "E {e:.0e} Pa: p = {:.1} Pa with the grain contacts, {:.1} Pa through the membrane \
             only ({:.2} % less; tolerance 15 %), at rest {} / {}, valid {} / {}",
            with.pressure,
            without.pressure,
            100.0 * loss,
            with.at_rest,
            without.at_rest,
            with.valid(),
            without.valid()
        );
        assert!(with.at_rest && without.at_rest && with.valid() && without.valid());
        assert!(loss > 0.0 && loss < 0.15, "loss {loss}");
        if let Some(stiffer) = loss_at_stiffer {
            assert!(
                loss > stiffer,
                "loss {loss} at {e:e} Pa, {stiffer} when stiffer"
            );
        }
        loss_at_stiffer = Some(loss);
    }
}
