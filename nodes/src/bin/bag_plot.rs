//! `bag_plot DIR [--out FILE]`: draws a recorded grip without ROS: the load cell force
//! (`load_cell/wrench`), the stage position (`stage/joint_states`) and the pressure difference
//! (`vacuum/pressure`) over sim time, with the grip phases (`grip/phase`) shaded. Writes
//! `DIR/grip.png` unless `--out` says otherwise and prints the path.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use msgs::geometry_msgs::WrenchStamped;
use msgs::rosgraph_msgs::Clock;
use msgs::sensor_msgs::{FluidPressure, JointState};
use plotters::prelude::*;

fn decode<T: serde::de::DeserializeOwned>(data: &[u8]) -> Option<T> {
    if data.len() < 4 {
        return None;
    }
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&data[4..])
        .ok()
        .map(|(v, _)| v)
}

fn secs(t: &msgs::builtin_interfaces::Time) -> f64 {
    t.seconds()
}

#[derive(Default)]
struct Series {
    force: Vec<(f64, f64)>,
    stage: Vec<(f64, f64)>,
    pressure: Vec<(f64, f64)>,
    /// (wall log time ns, phase)
    phases: Vec<(u64, String)>,
    /// (wall log time ns, sim time s) from /clock, to place the phases in sim time.
    clock: Vec<(u64, f64)>,
}

fn read(dir: &Path) -> Result<Series, String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!(
            "{}: no .mcap file (is it a bag directory?)",
            dir.display()
        ));
    }
    let mut s = Series::default();
    let ambient = 101325.0;
    for f in files {
        let bytes = std::fs::read(&f).map_err(|e| format!("{}: {e}", f.display()))?;
        let stream =
            mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: {e}", f.display()))?;
        for m in stream {
            let Ok(m) = m else { break }; // a truncated last chunk (a killed recorder)
            let topic = m.channel.topic.as_str();
            let data = &m.data;
            if topic.ends_with("/load_cell/wrench") {
                if let Some(w) = decode::<WrenchStamped>(data) {
                    s.force.push((secs(&w.header.stamp), w.wrench.force.z));
                }
            } else if topic.ends_with("/stage/joint_states") {
                if let Some(j) = decode::<JointState>(data) {
                    if let Some(z) = j.position.first() {
                        s.stage.push((secs(&j.header.stamp), z * 1e3));
                    }
                }
            } else if topic.ends_with("/vacuum/pressure") {
                if let Some(p) = decode::<FluidPressure>(data) {
                    s.pressure
                        .push((secs(&p.header.stamp), (ambient - p.fluid_pressure) * 1e-3));
                }
            } else if topic.ends_with("/grip/phase") {
                if let Some(p) = decode::<msgs::std_msgs::String>(data) {
                    s.phases.push((m.log_time, p.data));
                }
            } else if topic.ends_with("/clock") {
                if let Some(c) = decode::<Clock>(data) {
                    s.clock.push((m.log_time, secs(&c.clock)));
                }
            }
        }
    }
    for v in [&mut s.force, &mut s.stage, &mut s.pressure] {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    s.clock.sort_by_key(|c| c.0);
    Ok(s)
}

fn sim_time_at(clock: &[(u64, f64)], log_ns: u64) -> Option<f64> {
    let i = clock.partition_point(|c| c.0 <= log_ns);
    clock.get(i.saturating_sub(1)).map(|c| c.1)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = args.first().map(PathBuf::from) else {
        nodes::eprint_line!("usage: bag_plot DIR [--out FILE.png]");
        std::process::exit(2);
    };
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from)
        .unwrap_or_else(|| dir.join("grip.png"));
    if let Err(e) = plot(&dir, &out) {
        nodes::eprint_line!("error: {e}");
        std::process::exit(2);
    }
    println!("plot: {}", out.display());
}

fn plot(dir: &Path, out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    sim_core::charts::register_font()?;
    let s = read(dir)?;
    if s.force.is_empty() {
        return Err(format!("{}: no load_cell/wrench messages", dir.display()).into());
    }
    // Phase intervals in sim time.
    let mut spans: Vec<(f64, String)> = s
        .phases
        .iter()
        .filter_map(|(log, p)| sim_time_at(&s.clock, *log).map(|t| (t, p.clone())))
        .collect();
    spans.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The window: from fluidize (or the first sample) to a little after done.
    let t0 = spans
        .iter()
        .find(|p| p.1 == "fluidize")
        .map_or(s.force[0].0, |p| p.0 - 0.02);
    let t1 = spans
        .iter()
        .rev()
        .find(|p| p.1 == "done" || p.1 == "failed")
        .map_or(s.force.last().unwrap().0, |p| p.0 + 0.05);
    let colors: BTreeMap<&str, RGBColor> = BTreeMap::from([
        ("fluidize", RGBColor(200, 220, 255)),
        ("immersion", RGBColor(255, 230, 200)),
        ("relaxation", RGBColor(220, 255, 220)),
        ("evacuation", RGBColor(255, 210, 210)),
        ("pull", RGBColor(235, 215, 255)),
    ]);
    let root = BitMapBackend::new(out, (1100, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((3, 1));
    let series: [(&str, &Vec<(f64, f64)>, RGBColor); 3] = [
        ("load cell force_z (N)", &s.force, RGBColor(200, 30, 30)),
        ("stage_z (mm)", &s.stage, RGBColor(30, 30, 200)),
        (
            "pressure difference (kPa)",
            &s.pressure,
            RGBColor(30, 130, 30),
        ),
    ];
    for (k, (label, data, color)) in series.iter().enumerate() {
        let window: Vec<(f64, f64)> = data
            .iter()
            .copied()
            .filter(|p| p.0 >= t0 && p.0 <= t1)
            .collect();
        let (lo, hi) = window
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.1).max(1e-3);
        let mut chart = ChartBuilder::on(&panels[k])
            .caption(
                if k == 0 {
                    format!("{} (phases shaded)", dir.display())
                } else {
                    String::new()
                },
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .x_desc("sim time (s)")
            .y_desc(*label)
            .label_style(("sans-serif", 13))
            .draw()?;
        for (i, (start, phase)) in spans.iter().enumerate() {
            let end = spans.get(i + 1).map_or(t1, |n| n.0);
            if let Some(c) = colors.get(phase.as_str()) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(start.max(t0), lo - pad), (end.min(t1), hi + pad)],
                    c.filled(),
                )))?;
                if k == 0 {
                    chart.draw_series(std::iter::once(Text::new(
                        phase.clone(),
                        (start.max(t0), hi + pad * 0.5),
                        ("sans-serif", 12),
                    )))?;
                }
            }
        }
        chart.draw_series(LineSeries::new(window, color.stroke_width(2)))?;
    }
    root.present()?;
    Ok(())
}
