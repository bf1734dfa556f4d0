//! `jamgrip continuum` end to end: the printed figures match the library to the printed digits,
//! and bad input exits non-zero naming the field.

use std::process::Command;

use sim_core::continuum::{counterpressure, holding_force, CRITICAL_FRICTION};

fn jamgrip(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_jamgrip"))
        .args(args)
        .output()
        .expect("run jamgrip");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn value(stdout: &str, key: &str) -> f64 {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("no {key} in {stdout}"))
        .parse()
        .expect("a number")
}

#[test]
fn prints_the_continuum_figures() {
    let args = [
        "continuum",
        "--r-in",
        "0.01",
        "--r-out",
        "0.04",
        "--nu",
        "0.3",
        "--p-vac",
        "90000",
        "--mu",
        "1.16",
    ];
    let (ok, out, err) = jamgrip(&args);
    assert!(ok, "{err}");
    println!("{out}");
    let pc = counterpressure(4.0, 0.3, 90e3);
    assert!((value(&out, "counterpressure_pa") - pc).abs() < 1e-6);
    assert!((value(&out, "holding_force_n") - holding_force(0.01, pc, 1.16)).abs() < 1e-6);
    assert!((value(&out, "critical_friction") - CRITICAL_FRICTION).abs() < 1e-12);
    assert!(value(&out, "holding_force_n") > 0.0, "held above mu_c");
    // The default cap is the hemisphere: Eq. 8 itself.
    assert!((value(&out, "cap_holding_force_n") - value(&out, "holding_force_n")).abs() < 1e-6);
    assert!((value(&out, "critical_wrap_angle_deg") - 62.3).abs() < 0.05);
    // A 65 degree cap holds a sixteenth as much; 50 degrees pushes the object out.
    let mut cap = args.to_vec();
    cap.extend(["--wrap-angle", "65"]);
    let (ok, out, err) = jamgrip(&cap);
    assert!(ok, "{err}");
    let f65 = value(&out, "cap_holding_force_n");
    let last = cap.len() - 1;
    println!("65 deg cap: {f65} N");
    assert!(f65 > 0.0 && f65 < 0.1 * value(&out, "holding_force_n"));
    cap[last] = "50";
    let (_, out, _) = jamgrip(&cap);
    assert!(value(&out, "cap_holding_force_n") < 0.0);
    cap[last] = "120";
    let (_, out, _) = jamgrip(&cap);
    assert!(value(&out, "cap_holding_force_n") > value(&out, "holding_force_n"));
    for bad in ["0", "181", "nan"] {
        cap[last] = bad;
        let (ok, _, err) = jamgrip(&cap);
        assert!(
            !ok && err.contains("wrap_angle") && err.contains("(0, 180]"),
            "{err}"
        );
    }
}

/// `jamgrip continuum` arguments for the given values (strings, so that bad values pass through).
fn continuum_args(r_in: &str, r_out: &str, nu: &str, mu: &str) -> Vec<String> {
    [
        "continuum",
        "--r-in",
        r_in,
        "--r-out",
        r_out,
        "--nu",
        nu,
        &format!("--mu={mu}"),
    ]
    .iter()
    .map(|a| a.to_string())
    .collect()
}

#[test]
fn rejects_bad_input_naming_the_field() {
    for (args, field) in [
        (continuum_args("0.04", "0.01", "0.3", "1"), "r_out"),
        (continuum_args("0.01", "0.04", "0.6", "1"), "poisson_ratio"),
        (
            continuum_args("0.01", "0.04", "0.3", "-1"),
            "mu = -1 is out of range",
        ),
        (continuum_args("NaN", "0.04", "0.3", "1"), "r_in"),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (ok, _, err) = jamgrip(&args);
        println!("{err}");
        assert!(!ok);
        assert!(err.contains(field), "{err}");
    }
}

/// `jamgrip hollow-sphere-gaps` validates every gap (and the point count) before it packs or
/// writes anything.
#[test]
fn the_gap_study_refuses_a_bad_gap_before_writing() {
    let out = std::env::temp_dir().join(format!("jamgrip-gaps-{}", std::process::id()));
    let out_arg = out.to_str().expect("utf-8 temp path");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../params/hollow_sphere.yaml").to_string();
    let cases: [(&[&str], &str); 3] = [
        (&["--gaps", "0.0002,-0.001"], "hollow_sphere.inner_gap"),
        (&["--gaps", "0.0002,NaN"], "hollow_sphere.inner_gap"),
        (
            &["--gaps", "0.0002", "--points", "5"],
            "--points must be at least 9",
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["hollow-sphere-gaps", "--scene", &scene, "--out", out_arg];
        args.extend_from_slice(extra);
        let (ok, _, err) = jamgrip(&args);
        println!("{extra:?}: {}", err.trim());
        assert!(!ok, "{extra:?} was accepted");
        assert!(err.contains(expected), "{extra:?}: {err}");
        assert!(!out.exists(), "{extra:?}: {} was created", out.display());
    }
}

/// Piped into a reader that stops early (`jamgrip ... | head -1`), jamgrip ends by SIGPIPE as
/// Unix tools do: no panic message, no abort. (Before, the first `println!` after the reader
/// closed the pipe panicked, and the release build aborted.)
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_it_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    // The pipe's reader is closed before jamgrip starts, so its first line meets a closed pipe
    // (a reader closed after the spawn can lose the race on a busy machine, and find every
    // line already in the pipe's buffer).
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_jamgrip"))
        .args(["grip", "--fidelity", "analytic"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("run jamgrip");
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!(
        "status {:?} (signal {:?}), stderr: {stderr:?}",
        out.status,
        out.status.signal()
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE));
}
