//! `jamgrip make-box`: the benchmark box at any size, for both codes (the scaling study of
//! `bench/compare_liggghts.sh --scaling`).
//!
//! The spheres sit on the bench scene's lattice (4.6 mm spacing, a seeded jitter of up to
//! 0.2 mm per axis, about 11.8 layers as in the 5200-sphere bench), and the footprint grows
//! with N. The jamgrip scene is `params/bench_box.yaml` with its four side walls moved; that
//! file is compiled in, so the command works from any directory. At 5200 spheres the walls
//! land exactly where the bench's are (±0.05 m).

use std::fmt::Write as _;
use std::path::Path;

/// The bench scene: the template whose side walls `make-box` moves.
const BENCH_SCENE: &str = include_str!("../../../../params/bench_box.yaml");

/// Lattice spacing of the bench's start positions, m.
const SPACING: f64 = 0.0046;
/// Largest jitter per axis, m.
const JITTER: f64 = 0.0002;
/// Layers of the bench box (5200 spheres, 21 x 21 per layer).
const LAYERS: f64 = 11.8;
/// Gap between a side wall and the edge of the lattice's first cell, m: the first centre sits
/// 1.7 mm + 2.3 mm = 4 mm from the wall, so a sphere (r = 2 mm) starts at least 1.8 mm clear
/// of it (the jitter moves it by up to 0.2 mm).
const WALL_MARGIN: f64 = 0.0017;

/// The four files of one box, ready to be written.
#[derive(Debug)]
pub struct BoxFiles {
    /// Half the side of the square footprint, m (the side walls are at ±this).
    pub half_width: f64,
    /// The jamgrip scene (`box.yaml`).
    pub scene_yaml: String,
    /// Start positions for jamgrip (`box_positions.csv`).
    pub positions_csv: String,
    /// The same positions as a LIGGGHTS data file (`box_positions.data`).
    pub positions_data: String,
    /// The LIGGGHTS input (`liggghts_box.in`).
    pub liggghts_input: String,
}

/// Generates the box of `n` spheres, jitter seed `seed`. Nothing is written.
pub fn generate(n: usize, seed: u64) -> Result<BoxFiles, String> {
    generate_from(BENCH_SCENE, n, seed)
}

/// [`generate`] with the scene template given (`template` must hold each side wall's
/// `point:` exactly once, as `params/bench_box.yaml` does).
fn generate_from(template: &str, n: usize, seed: u64) -> Result<BoxFiles, String> {
    use rand_core::{Rng, SeedableRng};
    if n == 0 {
        return Err("--particles = 0 is out of range: valid range is [1, inf)".into());
    }
    let per_side = ((n as f64 / LAYERS).sqrt().round() as usize).max(1);
    let half = 0.5 * per_side as f64 * SPACING + WALL_MARGIN;
    let scene_yaml = move_side_walls(template, half)?;

    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut uniform = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut csv = String::from("x_m,y_m,z_m\n");
    let mut data = format!(
        "LIGGGHTS data file: benchmark box, {n} spheres of d = 4 mm, rho = 2500\n\n\
         {n} atoms\n1 atom types\n\n\
         {:.6} {:.6} xlo xhi\n{:.6} {:.6} ylo yhi\n-0.001 0.2 zlo zhi\n\nAtoms\n\n",
        -half, half, -half, half
    );
    for k in 0..n {
        let (ix, iy, iz) = (
            k % per_side,
            (k / per_side) % per_side,
            k / (per_side * per_side),
        );
        let mut c = [
            -half + WALL_MARGIN + (ix as f64 + 0.5) * SPACING,
            -half + WALL_MARGIN + (iy as f64 + 0.5) * SPACING,
            0.0046 + iz as f64 * SPACING,
        ];
        for x in &mut c {
            *x += (uniform() - 0.5) * 2.0 * JITTER;
        }
        // Writing to a String cannot fail.
        let _ = writeln!(csv, "{:.9},{:.9},{:.9}", c[0], c[1], c[2]);
        let _ = writeln!(
            data,
            "{} 1 0.004 2500 {:.9} {:.9} {:.9}",
            k + 1,
            c[0],
            c[1],
            c[2]
        );
    }
    Ok(BoxFiles {
        half_width: half,
        scene_yaml,
        positions_csv: csv,
        positions_data: data,
        liggghts_input: liggghts_input(n, half),
    })
}

/// The template with its side walls at x = ±`half` and y = ±`half`.
fn move_side_walls(template: &str, half: f64) -> Result<String, String> {
    let moves = [
        (
            "point: [-0.05, 0.0, 0.0]",
            format!("point: [{:.6}, 0.0, 0.0]", -half),
        ),
        (
            "point: [0.05, 0.0, 0.0]",
            format!("point: [{half:.6}, 0.0, 0.0]"),
        ),
        (
            "point: [0.0, -0.05, 0.0]",
            format!("point: [0.0, {:.6}, 0.0]", -half),
        ),
        (
            "point: [0.0, 0.05, 0.0]",
            format!("point: [0.0, {half:.6}, 0.0]"),
        ),
    ];
    let mut yaml = template.to_string();
    for (from, to) in &moves {
        let found = yaml.matches(from).count();
        if found != 1 {
            return Err(format!(
                "params/bench_box.yaml holds `{from}` {found} times, not once: make-box cannot \
                 tell which side wall to move (the template must keep the bench's four side \
                 walls as they are)"
            ));
        }
        yaml = yaml.replace(from, to);
    }
    Ok(yaml)
}

/// `shared/bench/liggghts_box.in` with the box's side planes at ±`half`.
fn liggghts_input(n: usize, half: f64) -> String {
    format!(
        "# Generated by jamgrip make-box: the bench input with a {n}-sphere box of half-width {half:.6} m.\n\
atom_style granular\natom_modify map array\nboundary f f f\nnewton off\ncommunicate single vel yes\n\
units si\nread_data box_positions.data\nneighbor 0.0008 bin\nneigh_modify delay 0\n\
fix m1 all property/global youngsModulus peratomtype 1e7\n\
fix m2 all property/global poissonsRatio peratomtype 0.245\n\
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5\n\
fix m4 all property/global coefficientFriction peratomtypepair 1 0.16\n\
pair_style gran model hertz tangential history\npair_coeff * *\ntimestep 2e-6\n\
fix gravi all gravity 9.81 vector 0 0 -1\n\
fix zw all wall/gran model hertz tangential history primitive type 1 zplane 0.0\n\
fix xw1 all wall/gran model hertz tangential history primitive type 1 xplane {m:.6}\n\
fix xw2 all wall/gran model hertz tangential history primitive type 1 xplane {h:.6}\n\
fix yw1 all wall/gran model hertz tangential history primitive type 1 yplane {m:.6}\n\
fix yw2 all wall/gran model hertz tangential history primitive type 1 yplane {h:.6}\n\
fix integr all nve/sphere\ncompute zmean all reduce ave z\ncompute cn all contact/atom\n\
compute cnmean all reduce ave c_cn\nthermo_style custom step c_zmean c_cnmean ke\nthermo 5000\n\
run 5000\nrun 40000\n",
        m = -half,
        h = half
    )
}

/// Generates the box and writes its four files into `out` (created); returns what it wrote.
/// On an error nothing is written.
pub fn make_box(n: usize, seed: u64, out: &Path) -> Result<BoxFiles, Box<dyn std::error::Error>> {
    let files = generate(n, seed)?;
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("box_positions.csv"), &files.positions_csv)?;
    std::fs::write(out.join("box_positions.data"), &files.positions_data)?;
    std::fs::write(out.join("box.yaml"), &files.scene_yaml)?;
    std::fs::write(out.join("liggghts_box.in"), &files.liggghts_input)?;
    println!("particles: {n}");
    println!("half_width_m: {:.6}", files.half_width);
    println!("directory: {}", out.display());
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::scene::box_scene::BoxScene;

    fn load(n: usize, seed: u64, tag: &str) -> (BoxFiles, BoxScene) {
        let dir = std::env::temp_dir().join(format!("jamgrip-box-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let files = make_box(n, seed, &dir).expect("box written");
        let scene = BoxScene::load(&dir.join("box.yaml")).expect("box scene loads");
        let _ = std::fs::remove_dir_all(&dir);
        (files, scene)
    }

    #[test]
    fn the_box_of_5200_spheres_has_the_bench_walls() {
        let (files, scene) = load(5200, 1, "5200");
        let bench = BoxScene::load(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../params/bench_box.yaml"
        )))
        .expect("bench scene loads");
        println!("half width {} m", files.half_width);
        assert!((files.half_width - 0.05).abs() < 1e-12);
        assert_eq!(scene.walls.len(), bench.walls.len());
        for (a, b) in scene.walls.iter().zip(&bench.walls) {
            assert_eq!(a.normal, b.normal);
            assert!(
                (a.point - b.point).norm() < 1e-12,
                "{:?} vs {:?}",
                a.point,
                b.point
            );
        }
        assert_eq!(scene.particles.len(), 5200);
        assert_eq!(scene.steps, bench.steps);
        assert_eq!(scene.settings.skin, bench.settings.skin);
    }

    #[test]
    fn a_larger_box_keeps_its_spheres_inside_its_moved_walls() {
        let (files, scene) = load(20000, 3, "20000");
        let half = files.half_width;
        println!("20000 spheres, half width {half} m");
        assert!(half > 0.09 && half < 0.11, "{half}");
        assert_eq!(scene.particles.len(), 20000);
        for x in &scene.particles.position {
            let r = 0.002;
            assert!(
                x.x.abs() + r < half && x.y.abs() + r < half && x.z > r,
                "{x:?}"
            );
        }
        let sides: Vec<_> = scene.walls.iter().filter(|w| w.normal.z == 0.0).collect();
        assert_eq!(sides.len(), 4);
        for w in sides {
            assert!(
                (w.point.dot(&w.normal) + half).abs() < 1e-6,
                "{:?}",
                w.point
            );
        }
        let input = &files.liggghts_input;
        assert!(input.contains(&format!("xplane {:.6}\n", -half)));
        assert!(input.contains(&format!("yplane {half:.6}\n")));
        let atoms = files
            .positions_data
            .split("Atoms\n\n")
            .nth(1)
            .expect("Atoms section");
        assert_eq!(atoms.lines().count(), 20000);
    }

    #[test]
    fn a_template_without_a_side_wall_and_zero_spheres_are_refused() {
        let template = BENCH_SCENE.replace("point: [0.05, 0.0, 0.0]", "point: [0.06, 0.0, 0.0]");
        let e = generate_from(&template, 100, 1).unwrap_err();
        println!("{e}");
        assert!(e.contains("`point: [0.05, 0.0, 0.0]` 0 times"), "{e}");
        let e = generate(0, 1).unwrap_err();
        assert!(e.contains("--particles") && e.contains("[1, inf)"), "{e}");
        let dir = std::env::temp_dir().join(format!("jamgrip-box-none-{}", std::process::id()));
        assert!(make_box(0, 1, &dir).is_err());
        assert!(!dir.exists(), "a refused box writes nothing");
    }
}
