//! `jamgrip core-latency`: the round trip of one cache line between two CPUs of this machine.
//!
//! Two threads, pinned to two CPUs, hand a counter back and forth through one atomic word; the
//! time per hand-over-and-back is the CPUs' cache-to-cache round trip. It is what a fork-join
//! or a shared sphere at a thread chunk's border costs, and on a VM it is a property of where
//! the host placed the vCPUs, which can change while the VM runs: on the bench host it was about
//! 90 ns at some times and about 370 ns at others (two cores of one CCX against two CCDs), and
//! the 2-thread DEM throughput followed it (README, "Against LIGGGHTS"). `bench/compare_liggghts.sh`
//! prints it before and after its runs.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The measured round trips, ns: one per batch.
#[derive(Debug)]
pub struct CoreLatency {
    pub cpus: (usize, usize),
    pub batches_ns: Vec<f64>,
}

impl CoreLatency {
    /// Prints `key: value` lines: the median, the range and the CPUs.
    pub fn print(&self) {
        let mut sorted = self.batches_ns.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        println!("cpus: {} {}", self.cpus.0, self.cpus.1);
        println!("batches: {}", sorted.len());
        println!("core_round_trip_ns: {median:.1}");
        println!(
            "core_round_trip_ns_range: {:.1}-{:.1}",
            sorted[0],
            sorted[sorted.len() - 1]
        );
    }
}

/// Pins the calling thread to `cpu`.
#[cfg(target_os = "linux")]
fn pin_to(cpu: usize) -> Result<(), String> {
    // SAFETY: `set` is a plain bit set, zeroed and then filled by the libc macros; the call
    // only reads it.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!(
            "--cpus: cannot pin a thread to CPU {cpu}: {}",
            std::io::Error::last_os_error()
        ))
    }
}

#[cfg(not(target_os = "linux"))]
fn pin_to(_cpu: usize) -> Result<(), String> {
    Err("core-latency pins threads to CPUs, which needs Linux".into())
}

/// Measures `batches` batches of `round_trips` round trips between CPUs `a` and `b`.
pub fn measure(
    a: usize,
    b: usize,
    round_trips: u64,
    batches: usize,
) -> Result<CoreLatency, String> {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if a == b {
        return Err(format!("--cpus: two different CPUs, got {a} twice"));
    }
    if a.max(b) >= cpus {
        return Err(format!(
            "--cpus: CPUs below {cpus} (this machine's count), got {a} and {b}"
        ));
    }
    if round_trips == 0 {
        return Err("--round-trips: must be at least 1".into());
    }
    if batches == 0 {
        return Err("--batches: must be at least 1".into());
    }
    // Odd values: the peer's turn; even: the caller's. 128-byte alignment keeps the word off
    // any other line (and off the adjacent-line prefetch pair).
    #[repr(align(128))]
    struct Line(AtomicU64);
    let line = Line(AtomicU64::new(0));
    let total = round_trips * batches as u64;
    // Either side that cannot go on stores STOP, which ends the other's wait.
    const STOP: u64 = u64::MAX;
    let wait_for = |want: u64| -> Result<(), String> {
        loop {
            match line.0.load(Ordering::Acquire) {
                v if v == want => return Ok(()),
                STOP => return Err("the other thread stopped".into()),
                _ => std::hint::spin_loop(),
            }
        }
    };
    let stop_on_error = |r: Result<(), String>| {
        if r.is_err() {
            line.0.store(STOP, Ordering::Release);
        }
        r
    };
    std::thread::scope(|s| {
        let peer = s.spawn(|| {
            stop_on_error((|| {
                pin_to(b)?;
                for k in 0..total {
                    wait_for(2 * k + 1)?;
                    line.0.store(2 * k + 2, Ordering::Release);
                }
                Ok(())
            })())
        });
        // The timing side runs on a thread of its own too, so the caller's affinity is left alone.
        let timer = s.spawn(|| {
            let mut batches_ns = Vec::with_capacity(batches);
            let r = stop_on_error((|| {
                pin_to(a)?;
                for batch in 0..batches as u64 {
                    let t0 = Instant::now();
                    for k in batch * round_trips..(batch + 1) * round_trips {
                        line.0.store(2 * k + 1, Ordering::Release);
                        wait_for(2 * k + 2)?;
                    }
                    batches_ns.push(t0.elapsed().as_nanos() as f64 / round_trips as f64);
                }
                Ok(())
            })());
            (r, batches_ns)
        });
        let panicked = |_| "a measuring thread panicked".to_string();
        let (mine, batches_ns) = timer.join().map_err(panicked)?;
        let theirs = peer.join().map_err(panicked)?;
        // The first failure is the informative one (the other side only saw STOP).
        match (mine, theirs) {
            (Err(e), _) if !e.starts_with("the other") => Err(e),
            (_, Err(e)) if !e.starts_with("the other") => Err(e),
            (Err(e), _) | (_, Err(e)) => Err(e),
            (Ok(()), Ok(())) => Ok(CoreLatency {
                cpus: (a, b),
                batches_ns,
            }),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A round trip takes time (at least a few ns even on one die) and stays far below a
    /// scheduler quantum; bad arguments name their flag.
    #[test]
    fn two_cpus_hand_a_line_back_and_forth() {
        if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
            println!("one CPU: nothing to measure");
            return;
        }
        let m = measure(0, 1, 20_000, 3).expect("measure");
        println!("round trips per batch: {:?} ns", m.batches_ns);
        assert_eq!(m.batches_ns.len(), 3);
        assert!(m.batches_ns.iter().all(|&t| t > 5.0 && t < 100_000.0));
        assert!(measure(0, 0, 10, 1).unwrap_err().starts_with("--cpus"));
        assert!(measure(0, 4096, 10, 1).unwrap_err().starts_with("--cpus"));
        assert!(measure(0, 1, 0, 1)
            .unwrap_err()
            .starts_with("--round-trips"));
        assert!(measure(0, 1, 10, 0).unwrap_err().starts_with("--batches"));
    }
}
