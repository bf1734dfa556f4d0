//! A/B timing of the gripper step on a settled fill: reads the settled cup fill that
//! `jamgrip grip --settled packs` keeps (`packs/`), pushes the object into the bag at 0.2 m/s
//! for `periods` control periods, and prints the wall time per step and a digest of the end
//! state (FNV-1a over every sphere's and vertex's position and velocity bits), so two builds can
//! be compared for speed and for bit-identical states.
//!
//! `cargo run --release -p sim_core --example settled_steps -- [scene] [threads] [periods] [dir]`
//! (defaults: `params/gripper_eps.yaml`, 2, 200, `packs`; the directory must hold the scene's
//! settled fill for that thread count, which `jamgrip grip --settled DIR` writes).

use std::path::Path;
use std::time::Instant;

use sim_core::fidelity::Fidelity;
use sim_core::scene::{settled_file, GripperSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let scene = args
        .get(1)
        .map_or("params/gripper_eps.yaml", |s| s.as_str());
    let threads: usize = args.get(2).map_or(Ok(2), |s| s.parse())?;
    let periods: usize = args.get(3).map_or(Ok(200), |s| s.parse())?;
    let spec = GripperSpec::load(Path::new(scene))?.at_fidelity(Fidelity::Full);
    let dir = args.get(4).map_or("packs", |s| s.as_str());
    let file = Path::new(dir).join(settled_file::file_name(&spec, threads));
    let fill = settled_file::read(&file, &settled_file::key(&spec, threads))?;
    let mut rig = spec.rig_from_settled(fill)?;
    let start = rig.stage_position();
    let speed = 0.2;
    let steps0 = rig.world.step_count();
    let t0 = Instant::now();
    let mut force = 0.0;
    for k in 1..=periods {
        let target = start + speed * rig.period() * k as f64;
        force = rig.advance(target, 0.0)?.force_z;
    }
    let wall = t0.elapsed().as_secs_f64();
    let steps = rig.world.step_count() - steps0;
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let p = rig.world.particles();
    for v in p
        .position
        .iter()
        .chain(&p.velocity)
        .chain(&p.angular_velocity)
    {
        v.iter().for_each(|&x| eat(x));
    }
    let m = &rig.world.membranes()[0];
    for v in m.positions().iter().chain(m.velocities()) {
        v.iter().for_each(|&x| eat(x));
    }
    let d = rig.world.diagnostics();
    println!("file: {}", file.display());
    println!("threads: {threads}");
    println!("steps: {steps}");
    println!("wall_s: {wall:.3}");
    println!("us_per_step: {:.2}", wall / steps as f64 * 1e6);
    println!(
        "contacts: {} of {} listed pairs",
        d.contacts,
        rig.world.listed_pairs()
    );
    println!("membrane_contacts: {}", d.membrane_contacts);
    println!("object_contacts: {}", d.object_contacts);
    println!("last_force_z_n: {force:.12}");
    println!("state_digest: {h:016x}");
    Ok(())
}
