//! `jamgrip make-box`: the benchmark box at any size, for both codes (the scaling study of
//! `bench/compare_liggghts.sh --scaling`).
//!
//! The spheres sit on the bench scene's lattice (4.6 mm spacing, a seeded jitter of up to
//! 0.2 mm per axis, about 11.8 layers as in the 5200-sphere bench), and the footprint grows
//! with N. The jamgrip scene is `params/bench_box.yaml` and the LIGGGHTS input
//! `bench/liggghts_box.in`, each with its four side walls moved; both files are compiled in,
//! so the command works from any directory and the two codes' scenes cannot drift apart. At
//! 5200 spheres the walls land exactly where the bench's are (±0.05 m).

use std::fmt::Write as _;
use std::path::Path;

/// The bench scene: the template whose side walls `make-box` moves.
const BENCH_SCENE: &str = include_str!("../../../../params/bench_box.yaml");
/// The bench's LIGGGHTS input: the template of the generated one.
const BENCH_INPUT: &str = include_str!("../../../../bench/liggghts_box.in");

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
        liggghts_input: liggghts_input(n, half)?,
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
    replace_each_once(template, "params/bench_box.yaml", &moves)
}

/// `bench/liggghts_box.in` (the copy of `shared/bench/liggghts_box.in`) with its comment header
/// replaced and its side planes at ±`half`, so both codes' scenes come from the bench's files.
fn liggghts_input(n: usize, half: f64) -> Result<String, String> {
    let body: String = BENCH_INPUT
        .lines()
        .skip_while(|l| l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let moves = [
        ("xplane -0.05\n", format!("xplane {:.6}\n", -half)),
        ("xplane 0.05\n", format!("xplane {half:.6}\n")),
        ("yplane -0.05\n", format!("yplane {:.6}\n", -half)),
        ("yplane 0.05\n", format!("yplane {half:.6}\n")),
    ];
    let body = replace_each_once(&body, "bench/liggghts_box.in", &moves)?;
    Ok(format!(
        "# Generated by jamgrip make-box: the bench input with a {n}-sphere box of half-width \
         {half:.6} m.\n{body}"
    ))
}

/// `text` with each `from` replaced by its `to`; refused unless every `from` occurs exactly once
/// (else make-box cannot tell which wall to move).
fn replace_each_once(text: &str, name: &str, moves: &[(&str, String)]) -> Result<String, String> {
    let mut out = text.to_string();
    for (from, to) in moves {
        let found = out.matches(from).count();
        if found != 1 {
            return Err(format!(
                "{name} holds `{}` {found} times, not once: make-box cannot tell which side \
                 wall to move (the template must keep the bench's four side walls as they are)",
                from.trim_end()
            ));
        }
        out = out.replace(from, to);
    }
    Ok(out)
}

/// Generates the box and writes its four files into `out` (created); returns what it wrote.
/// A refused box (no spheres, a template without its side walls) writes nothing.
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
        // The LIGGGHTS input is the bench's, header and plane formatting aside.
        let generated: Vec<_> = files.liggghts_input.lines().skip(1).collect();
        let bench_input: Vec<_> = BENCH_INPUT
            .lines()
            .skip_while(|l| l.starts_with('#'))
            .collect();
        assert_eq!(generated.len(), bench_input.len());
        for (g, b) in generated.iter().zip(&bench_input) {
            assert_eq!(g.replace("0.050000", "0.05"), *b);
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
