//! `jamgrip counterpressure-map` end to end: the CSV holds the closed forms on the grid, with the
//! sign changes where the paper draws its lines (for the printed Eq. 3), and the PNG is written.

use std::process::Command;

use sim_core::continuum::{counterpressure, counterpressure_as_published};

#[test]
fn writes_the_sign_map_csv_and_png() {
    let out = std::env::temp_dir().join(format!("jamgrip-cpmap-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_jamgrip"))
        .args(["counterpressure-map", "--resolution", "41", "--out"])
        .arg(&out)
        .output()
        .expect("run jamgrip");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let csv = std::fs::read_to_string(out.join("data.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "radius_ratio,poisson_ratio,pc_over_pvac,pc_over_pvac_as_printed"
    );
    let rows: Vec<[f64; 4]> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    assert_eq!(rows.len(), 41 * 41);
    let mut worst = 0.0f64;
    for &[rho, nu, solved, printed] in &rows {
        let scale = solved.abs().max(1e-300);
        worst = worst.max((solved - counterpressure(rho, nu, 1.0)).abs() / scale.max(1.0));
        let p = counterpressure_as_published(rho, nu, 1.0);
        // The grid's nu is printed to 6 digits (the top row is 1/2 less 1e-9): an absolute
        // allowance of 1e-8 covers that rounding near the zero line.
        assert!(
            (printed - p).abs() <= 1e-8 * p.abs() + 1e-8,
            "{rho} {nu}: {printed} vs {p}"
        );
        // The printed formula changes sign at 2^(1/3) (for nu < 1/2), as the paper's Fig. 6.
        if nu < 0.49 && (rho - 2f64.cbrt()).abs() > 0.02 {
            assert_eq!(
                printed > 0.0,
                rho > 2f64.cbrt(),
                "printed sign at {rho}, {nu}"
            );
        }
        // The solved one is positive for every r_out > r_in and nu < 1/2, zero at nu = 1/2.
        if rho > 1.0 && nu < 0.49 {
            assert!(solved > 0.0, "solved sign at {rho}, {nu}");
        }
        if (nu - 0.5).abs() < 1e-12 {
            assert!(solved.abs() < 1e-12 && printed.abs() < 1e-12);
        }
    }
    println!("largest relative CSV deviation from the closed form: {worst:e} (9 digits printed)");
    assert!(worst < 1e-8);
    let png = std::fs::metadata(out.join("plot.png")).unwrap();
    assert!(png.len() > 10_000, "plot.png has {} bytes", png.len());
    std::fs::remove_dir_all(&out).ok();
}
