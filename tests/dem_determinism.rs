//! Determinism: the same scene, seed and thread count give bit-identical states.

use integration_tests::{material, TestRng};
use sim_core::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, Particles, PlaneWall, SpatialOrder, Vec3,
    WorldSnapshot,
};

/// 2000 frictional, damped spheres with seeded random start velocities falling into a box.
fn pour(seed: u64, threads: usize) -> DemWorld {
    let m = material(1e7, 0.245, 0.5, 0.3, 2500.0);
    let mut rng = TestRng::new(seed);
    let mut p = Particles::default();
    for k in 0..2000 {
        let (ix, iy, iz) = (k % 10, (k / 10) % 10, k / 100);
        let x = Vec3::new(
            ix as f64 * 0.0041 - 0.0205,
            iy as f64 * 0.0041 - 0.0205,
            0.0021 + iz as f64 * 0.0041,
        );
        p.push(x, 0.002, 2500.0, 0);
        p.velocity[k] = Vec3::new(
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
        ) * 0.4;
    }
    let walls = vec![
        PlaneWall {
            point: Vec3::zeros(),
            normal: Vec3::z(),
            material: 0,
        },
        PlaneWall {
            point: Vec3::new(-0.025, 0.0, 0.0),
            normal: Vec3::x(),
            material: 0,
        },
        PlaneWall {
            point: Vec3::new(0.025, 0.0, 0.0),
            normal: -Vec3::x(),
            material: 0,
        },
        PlaneWall {
            point: Vec3::new(0.0, -0.025, 0.0),
            normal: Vec3::y(),
            material: 0,
        },
        PlaneWall {
            point: Vec3::new(0.0, 0.025, 0.0),
            normal: -Vec3::y(),
            material: 0,
        },
    ];
    let s = DemSettings {
        time_step: Some(2e-5),
        threads,
        ..DemSettings::default()
    };
    DemWorld::new(
        p,
        walls,
        ContactTable::new(vec![m], &[], ContactVariant::Consistent),
        s,
    )
    .expect("pour")
}

/// The pour of `seed` on `threads` threads with its settings changed by `edit`, run `steps`.
fn pour_run_with(
    seed: u64,
    threads: usize,
    steps: u64,
    edit: impl FnOnce(&mut DemSettings),
) -> DemWorld {
    let w = pour(seed, threads);
    let mut s = w.settings().clone();
    edit(&mut s);
    let p = w.particles().clone();
    let mut w = DemWorld::new(p, w.walls().to_vec(), w.contact_table().clone(), s).expect("pour");
    w.run(steps).expect("run");
    w
}

fn state_bits(w: &DemWorld) -> Vec<u64> {
    let p = w.particles();
    let mut bits = Vec::new();
    for i in 0..p.len() {
        for v in [p.position[i], p.velocity[i], p.angular_velocity[i]] {
            bits.extend(v.iter().map(|c| c.to_bits()));
        }
    }
    bits
}

fn run_twice(threads: usize) {
    let mut a = pour(42, threads);
    let mut b = pour(42, threads);
    a.run(5000).expect("run a");
    b.run(5000).expect("run b");
    let (sa, sb) = (state_bits(&a), state_bits(&b));
    let differing = sa.iter().zip(&sb).filter(|(x, y)| x != y).count();
    println!(
        "threads {threads}: {} contacts, {} neighbour builds, {differing} of {} state words differ",
        a.diagnostics().contacts,
        a.diagnostics().neighbor_builds,
        sa.len()
    );
    assert!(
        a.diagnostics().contacts > 500,
        "the pour must be in contact"
    );
    assert_eq!(differing, 0);
}

#[test]
fn bit_identical_with_one_thread() {
    run_twice(1);
}

#[test]
fn bit_identical_with_two_threads() {
    run_twice(2);
}

/// A different seed gives a different state (the comparison above can fail).
#[test]
fn different_seed_differs() {
    let mut a = pour(42, 2);
    let mut b = pour(43, 2);
    a.run(200).expect("run a");
    b.run(200).expect("run b");
    assert_ne!(state_bits(&a), state_bits(&b));
}

/// Splitting a run into pieces does not change the result: `run(a); run(b)` equals `run(a + b)`
/// up to the closing half kick, which is applied at the end of every run.
#[test]
fn run_in_pieces_matches_to_rounding() {
    let mut a = pour(5, 1);
    let mut b = pour(5, 1);
    a.run(1000).expect("run a");
    for _ in 0..10 {
        b.run(100).expect("run b");
    }
    let worst = a
        .particles()
        .position
        .iter()
        .zip(&b.particles().position)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    println!("largest position difference after 1000 steps in 1 vs 10 runs: {worst:.3e} m");
    assert!(worst < 1e-9, "pieces diverged by {worst:.3e} m");
}

/// Spatial renumbering changes nothing but the summation order: with a re-sort at every
/// neighbour build, the pour follows the unsorted one to rounding level (contact histories
/// follow their pairs through the renumbering), and stays deterministic.
#[test]
fn spatial_sorting_preserves_the_trajectory() {
    let sorted_world = |threads| {
        let w = pour(42, threads);
        let mut s = w.settings().clone();
        s.spatial_sort_every = 1;
        let p = w.particles().clone();
        DemWorld::new(p, w.walls().to_vec(), w.contact_table().clone(), s).expect("sorted pour")
    };
    let mut plain = pour(42, 1);
    let mut sorted = sorted_world(1);
    plain.run(3000).expect("plain");
    sorted.run(3000).expect("sorted");
    let sp = sorted.particles();
    let renumbered = (0..sp.len()).filter(|&k| sp.id[k] as usize != k).count();
    let mut worst = 0.0f64;
    for k in 0..sp.len() {
        let original = sp.id[k] as usize;
        worst = worst.max((sp.position[k] - plain.particles().position[original]).norm());
    }
    println!(
        "after 3000 steps, {} builds: {renumbered} of {} spheres renumbered; largest position difference to the unsorted run {worst:.3e} m; {} contacts",
        sorted.diagnostics().neighbor_builds,
        sp.len(),
        sorted.diagnostics().contacts
    );
    assert!(renumbered > sp.len() / 2, "the sort must actually renumber");
    assert!(
        sorted.diagnostics().contacts > 500,
        "frictional contacts with history must exist"
    );
    assert!(
        worst < 1e-10,
        "sorted run departs from the unsorted one by {worst:.3e} m"
    );
    // Deterministic with sorting too.
    let mut again = sorted_world(2);
    let mut twice = sorted_world(2);
    again.run(1000).expect("again");
    twice.run(1000).expect("twice");
    assert_eq!(state_bits(&again), state_bits(&twice));
}

/// Largest |a - b| over the spheres of two worlds, matched by original index (`Particles::id`),
/// of the quantity `pick` selects.
fn largest_difference(a: &DemWorld, b: &DemWorld, pick: impl Fn(&Particles, usize) -> Vec3) -> f64 {
    let (pa, pb) = (a.particles(), b.particles());
    let mut at_b = vec![0; pb.len()];
    for k in 0..pb.len() {
        at_b[pb.id[k] as usize] = k;
    }
    (0..pa.len())
        .map(|k| (pick(pa, k) - pick(pb, at_b[pa.id[k] as usize])).norm())
        .fold(0.0, f64::max)
}

/// On two threads the forces on the second chunk's spheres from the first chunk's rows (the
/// overflow lists) are added after the parallel kernel. Run in 40 pieces of 50 steps, the
/// 2-thread pour follows the 1-thread one to rounding, forces and torques included, so every
/// such term is in place when a run returns (a lost or doubled one is a contact force, 1e-4 N
/// and up here).
#[test]
fn two_threads_follow_one_thread_with_every_force_in_place_when_a_run_returns() {
    let mut one = pour(42, 1);
    let mut two = pour(42, 2);
    for _ in 0..40 {
        one.run(50).expect("1 thread");
        two.run(50).expect("2 threads");
    }
    let dx = largest_difference(&one, &two, |p, k| p.position[k]);
    let df = largest_difference(&one, &two, |p, k| p.force[k]);
    let dt = largest_difference(&one, &two, |p, k| p.torque[k]);
    let f_max = one
        .particles()
        .force
        .iter()
        .map(|f| f.norm())
        .fold(0.0, f64::max);
    println!(
        "after 2000 steps in 40 runs, {} contacts: position {dx:.3e} m, force {df:.3e} N (largest \
         force {f_max:.3e} N), torque {dt:.3e} N m apart between 1 and 2 threads",
        two.diagnostics().contacts
    );
    assert!(
        two.diagnostics().contacts > 500,
        "the pour must be in contact"
    );
    assert!(dx < 1e-10, "positions {dx:.3e} m apart");
    assert!(df < 1e-9 * f_max, "forces {df:.3e} N apart");
    assert!(dt < 1e-12, "torques {dt:.3e} N m apart");
}

/// Slab renumbering ([`SpatialOrder::Slabs`]) changes only the summation order on two threads,
/// and nothing at all on one (where it is not applied): the renumbered 2-thread pour follows the
/// plain one to rounding and is deterministic; on one thread every sphere keeps its index and
/// the state is bit-identical.
#[test]
fn slab_renumbering_changes_only_the_summation_order() {
    let slabs = |s: &mut DemSettings| {
        s.spatial_sort_every = 1;
        s.spatial_order = SpatialOrder::Slabs;
    };
    let plain = pour_run_with(42, 2, 3000, |_| {});
    let sorted = pour_run_with(42, 2, 3000, slabs);
    let sp = sorted.particles();
    let renumbered = (0..sp.len()).filter(|&k| sp.id[k] as usize != k).count();
    let dx = largest_difference(&plain, &sorted, |p, k| p.position[k]);
    println!(
        "2 threads, 3000 steps: {renumbered} of {} spheres renumbered into slabs; largest position \
         difference to the plain run {dx:.3e} m; {} contacts",
        sp.len(),
        sorted.diagnostics().contacts
    );
    assert!(renumbered > sp.len() / 2, "the sort must actually renumber");
    assert!(
        sorted.diagnostics().contacts > 500,
        "the pour must be in contact"
    );
    assert!(
        dx < 1e-10,
        "slab run departs from the plain one by {dx:.3e} m"
    );
    let again = pour_run_with(42, 2, 3000, slabs);
    assert_eq!(state_bits(&again), state_bits(&sorted));
    let one_plain = pour_run_with(42, 1, 1000, |_| {});
    let one_slabs = pour_run_with(42, 1, 1000, slabs);
    assert!(one_slabs
        .particles()
        .id
        .iter()
        .enumerate()
        .all(|(k, &id)| id as usize == k));
    assert_eq!(state_bits(&one_slabs), state_bits(&one_plain));
}

/// The two-level neighbour list: the kernel walks the contact list, filtered from the cell
/// search's candidates, and sums the touching pairs in partner order whatever the contact skin,
/// so on one thread the state is bit-identical for a one-level list (contact skin = skin), the
/// default and a far smaller contact skin. (On more threads the chunk split, which weighs the
/// listed pairs, moves with the skin, and so does the overflow's summation order.)
#[test]
fn the_contact_skin_changes_the_work_not_the_state() {
    let with_contact_skin =
        |contact_skin: Option<f64>| pour_run_with(42, 1, 3000, |s| s.contact_skin = contact_skin);
    let skin = DemSettings::default().skin;
    let one_level = with_contact_skin(Some(skin));
    let reference = state_bits(&one_level);
    let d = one_level.diagnostics();
    println!(
        "contact skin {skin:.1e} m (one level): {} contact-list builds, {} cell searches, {} contacts",
        d.neighbor_builds, d.neighbor_searches, d.contacts
    );
    assert_eq!(d.neighbor_builds, d.neighbor_searches);
    assert!(d.contacts > 500, "the pour must be in contact");
    for contact_skin in [None, Some(skin / 16.0)] {
        let w = with_contact_skin(contact_skin);
        let d = w.diagnostics();
        let differing = state_bits(&w)
            .iter()
            .zip(&reference)
            .filter(|(x, y)| x != y)
            .count();
        println!(
            "contact skin {:.1e} m: {} contact-list builds, {} cell searches, {differing} state words differ",
            w.settings().contact_skin(),
            d.neighbor_builds,
            d.neighbor_searches
        );
        assert!(
            d.neighbor_builds > 2 * d.neighbor_searches,
            "the contact list must be filtered between searches"
        );
        assert_eq!(differing, 0);
    }
}

/// The hot loops run with the best instruction set the CPU has (AVX-512 or AVX2) or with the
/// x86-64 baseline: the state is the same bit for bit (no fused multiply-add, IEEE rounding in
/// every register width), on one thread and on two.
#[test]
fn the_instruction_set_changes_the_speed_not_the_state() {
    use sim_core::dem::{Isa, VectorInstructions};
    let with_isa =
        |threads, choice| pour_run_with(42, threads, 3000, |s| s.vector_instructions = choice);
    for threads in [1, 2] {
        let best = with_isa(threads, VectorInstructions::Auto);
        let baseline = with_isa(threads, VectorInstructions::Baseline);
        let (a, b) = (state_bits(&best), state_bits(&baseline));
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        println!(
            "threads {threads}: {} against {}: {differing} of {} state words differ, {} contacts",
            best.isa(),
            baseline.isa(),
            a.len(),
            best.diagnostics().contacts
        );
        assert_eq!(baseline.isa(), Isa::Baseline);
        assert_eq!(best.isa(), Isa::detect());
        assert!(
            best.diagnostics().contacts > 500,
            "the pour must be in contact"
        );
        assert_eq!(differing, 0);
    }
}

/// A world taken apart into plain data ([`DemWorld::snapshot`]), written as CBOR (the settled
/// gripper files' format), read back and rebuilt ([`DemWorld::from_snapshot`]) steps on bit for
/// bit as the world itself: contact histories, both neighbour lists, the spatial renumbering's
/// schedule and the thread chunks are all in it. Checked mid-pour on 1 and 2 threads, with
/// renumbering every 3 cell searches.
#[test]
fn a_world_rebuilt_from_its_snapshot_steps_on_bit_for_bit() {
    for threads in [1, 2] {
        let w = pour(42, threads);
        let mut s = w.settings().clone();
        s.spatial_sort_every = 3;
        let p = w.particles().clone();
        let mut original =
            DemWorld::new(p, w.walls().to_vec(), w.contact_table().clone(), s).expect("pour");
        original.run(1500).expect("run");
        let mut bytes = Vec::new();
        ciborium::into_writer(&original.snapshot().expect("snapshot"), &mut bytes).unwrap();
        let snapshot: WorldSnapshot = ciborium::from_reader(&bytes[..]).unwrap();
        let mut rebuilt = DemWorld::from_snapshot(snapshot).expect("rebuilt");
        assert_eq!(state_bits(&rebuilt), state_bits(&original));
        original.run(1500).expect("original runs on");
        rebuilt.run(1500).expect("rebuilt runs on");
        let (a, b) = (state_bits(&original), state_bits(&rebuilt));
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        println!(
            "threads {threads}: snapshot of {} bytes at step 1500; after 1500 more, {} contacts, {} \
             cell searches, {differing} of {} state words differ",
            bytes.len(),
            rebuilt.diagnostics().contacts,
            rebuilt.diagnostics().neighbor_searches,
            a.len()
        );
        assert!(rebuilt.diagnostics().contacts > 500);
        assert_eq!(differing, 0);
        assert_eq!(rebuilt.diagnostics(), original.diagnostics());
        assert_eq!(rebuilt.particles().id, original.particles().id);
    }
}

/// A damaged snapshot is refused with what does not fit, before anything steps (the world
/// would otherwise index out of bounds later): a velocity missing, a neighbour naming a sphere
/// that is not there.
#[test]
fn a_damaged_snapshot_is_refused_with_what_does_not_fit() {
    let mut w = pour(7, 2);
    w.run(200).expect("run");
    let mut bytes = Vec::new();
    ciborium::into_writer(&w.snapshot().expect("snapshot"), &mut bytes).unwrap();
    let value: ciborium::Value = ciborium::from_reader(&bytes[..]).unwrap();
    let damaged = |edit: &dyn Fn(&mut ciborium::Value)| {
        let mut v = value.clone();
        edit(&mut v);
        let mut b = Vec::new();
        ciborium::into_writer(&v, &mut b).unwrap();
        let s: WorldSnapshot = ciborium::from_reader(&b[..]).unwrap();
        DemWorld::from_snapshot(s)
            .err()
            .expect("refused")
            .to_string()
    };
    let e = damaged(&|v| {
        let velocity = field(field(v, "particles"), "velocity");
        velocity.as_array_mut().unwrap().pop();
    });
    println!("{e}");
    assert!(
        e.contains("velocity has 1999 entries for 2000 spheres"),
        "{e}"
    );
    let e = damaged(&|v| {
        let partner = field(field(v, "neighbors"), "partner");
        partner.as_array_mut().unwrap()[0] = ciborium::Value::Integer(5000.into());
    });
    println!("{e}");
    assert!(e.contains("contact list names a sphere beyond 2000"), "{e}");
    let e = damaged(&|v| {
        let threads = field(field(v, "settings"), "threads");
        *threads = ciborium::Value::Integer(0.into());
    });
    println!("{e}");
    assert!(e.contains("threads 0 outside [1, 256]"), "{e}");
}

/// The entry `name` of a CBOR map.
fn field<'a>(v: &'a mut ciborium::Value, name: &str) -> &'a mut ciborium::Value {
    let map = v.as_map_mut().expect("a map");
    let entry = map.iter_mut().find(|(k, _)| k.as_text() == Some(name));
    &mut entry.expect(name).1
}

/// FNV-1a over 64-bit words.
fn digest(words: &[u64]) -> u64 {
    words.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, w| {
        w.to_le_bytes().iter().fold(h, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    })
}

/// The step computes the bits it computed when the committed results were made: the pour's
/// state after 3000 steps (spheres against spheres and walls, sticking and sliding, contacts
/// made and lost) on 1 and 2 threads has the digest recorded with the pair-by-pair force kernel
/// of commit 613e405. The committed studies reproduce to the last digit only while this
/// holds; a change of the law's arithmetic or of the order of the force sums fails here (the
/// batched kernel of `dem/world/pair_kernel.rs` keeps both).
#[test]
fn the_step_computes_the_bits_of_the_committed_results() {
    for (threads, recorded) in [(1, 0xe3d6_f2bd_8eea_88b5u64), (2, 0x49b4_a429_98de_9988)] {
        let mut w = pour(42, threads);
        w.run(3000).expect("run");
        let got = digest(&state_bits(&w));
        let d = w.diagnostics();
        println!(
            "threads {threads}: {} sphere contacts, {} wall contacts, digest {got:#018x} \
             (recorded {recorded:#018x})",
            d.contacts, d.wall_contacts
        );
        assert!(d.contacts > 1000 && d.wall_contacts > 100);
        assert_eq!(got, recorded, "threads {threads}");
    }
}
