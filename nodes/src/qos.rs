//! The QoS profiles of the suite. Streams are reliable and volatile (a rustdds transient-local
//! writer was seen to hand late joiners stale samples, DESIGN.md section 4); latched state
//! (`force/holding_force`, `grip/phase`) is reliable, transient-local, depth 1, checked by a late
//! rclpy subscriber in the interop tests. A late joiner gets the latest sample only thanks to the
//! vendored rustdds fix (`vendor/README.md`, tested below).

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Sensor and state streams (wrench, joint states, pressure, estimates): reliable, depth 100,
/// so a 1 kHz stream survives 0.1 s of a slow reader.
pub fn stream() -> QosProfile {
    reliable(100)
}

/// The bag recorder's subscriptions to streams: reliable, depth 1000, so a second of a 1 kHz
/// stream survives a stall of the writer thread (a chunk flush on a slow disk) in the reader's
/// history. The bag's `offered_qos_profiles` still records the publishers' depth-100 profile.
pub fn recording() -> QosProfile {
    reliable(1000)
}

/// The bag recorder's subscriptions to latched state: reliable, transient-local (so a recorder
/// started after a writer still gets its latest sample), depth 100. What a late-joining
/// recorder is sent is the writer's KEEP_LAST(1), the latest phase only; the depth is the
/// reader's own history, so that two samples that reach it before the recorder takes them
/// (a phase change right after a repaired one) are both recorded, where a depth-1 reader keeps
/// the second only. The bag's `offered_qos_profiles` still records the publishers' depth 1.
pub fn recording_latched() -> QosProfile {
    latched().history(History::KeepLast { depth: 100 })
}

/// Commands (stage targets, trajectories): reliable, depth 10 (rclpy's default).
pub fn command() -> QosProfile {
    reliable(10)
}

/// Latched state: reliable, transient-local, depth 1.
pub fn latched() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock`: reliable, depth 10 (a best-effort `/clock` reader such as rclpy's TimeSource
/// matches a reliable writer).
pub fn clock() -> QosProfile {
    reliable(10)
}

/// Services: rmw's default (reliable, volatile, depth 10).
pub fn services() -> QosProfile {
    reliable(10)
}

/// Markers and diagnostics: reliable, depth 10.
pub fn status() -> QosProfile {
    reliable(10)
}

/// A late-joining transient-local reader gets the writer's latest KEEP_LAST `depth` samples and
/// nothing older: the guarantee the latched topics (`force/holding_force`, `grip/phase`) give
/// `ros2 topic echo --once`. Stock rustdds 0.15.1 sent a late joiner every sample written since
/// its last cache cleaning (up to 6 s of history); the fix is in `vendor/rustdds` (see
/// `vendor/README.md`), and this test fails without it (measured: all 5 samples delivered).
///
/// Three participants in this process on a domain of their own, writer and readers on the wire;
/// the writer has the suite's [`latched`] profile (and the same with depth 3).
#[cfg(test)]
mod late_joiner_tests {
    use std::time::{Duration, Instant};

    use rustdds::no_key::{DataReader, DataWriter};
    use rustdds::policy::{Durability, History, Reliability};
    use rustdds::{
        CDRDeserializerAdapter, CDRSerializerAdapter, DomainParticipant, QosPolicyBuilder,
        TopicKind,
    };
    use rustdds::{DataWriterStatus, StatusEvented};

    type Reader = DataReader<u32, CDRDeserializerAdapter<u32>>;
    type Writer = DataWriter<u32, CDRSerializerAdapter<u32>>;
    const TYPE: &str = "std_msgs::msg::dds_::UInt32_";

    /// The readers' QoS: reliable, transient-local, keeping every sample they get.
    fn qos(history: History) -> rustdds::QosPolicies {
        QosPolicyBuilder::new()
            .reliability(Reliability::Reliable {
                max_blocking_time: rustdds::Duration::from_millis(100),
            })
            .durability(Durability::TransientLocal)
            .history(history)
            .build()
    }

    /// Every sample `reader` receives within `window`, in order.
    fn collect(reader: &mut Reader, until: impl Fn(&[u32]) -> bool, window: Duration) -> Vec<u32> {
        let mut got = Vec::new();
        let end = Instant::now() + window;
        while Instant::now() < end && !until(&got) {
            while let Ok(Some(s)) = reader.take_next_sample() {
                got.push(s.into_value());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        while let Ok(Some(s)) = reader.take_next_sample() {
            got.push(s.into_value());
        }
        got
    }

    /// What an early and a late reader, both with `reader_qos`, receive of `1..=5` written with
    /// `writer_qos`. The early reader takes as the samples arrive, or, `early_takes_late`, only
    /// once all five are acknowledged (a reader whose task was busy).
    fn late_joiner_receives(
        domain: u16,
        writer_qos: super::QosProfile,
        reader_qos: rustdds::QosPolicies,
        early_takes_late: bool,
    ) -> (Vec<u32>, Vec<u32>) {
        let wp = DomainParticipant::new(domain).expect("writer participant");
        let rp = DomainParticipant::new(domain).expect("reader participant");
        let topic_name = format!("late_joiner_{domain}");
        let wq = rustdds::QosPolicies::from(writer_qos);
        let wt = wp
            .create_topic(topic_name.clone(), TYPE.into(), &wq, TopicKind::NoKey)
            .unwrap();
        let rt = rp
            .create_topic(topic_name.clone(), TYPE.into(), &wq, TopicKind::NoKey)
            .unwrap();
        let writer: Writer = wp
            .create_publisher(&wq)
            .unwrap()
            .create_datawriter_no_key_cdr(&wt, None)
            .unwrap();
        // A reader present from the start, keeping everything: the samples are delivered and
        // acknowledged while it listens, as the suite's own subscribers do.
        let subscriber = rp.create_subscriber(&reader_qos).unwrap();
        let mut early: Reader = subscriber
            .create_datareader_no_key_cdr(&rt, Some(reader_qos.clone()))
            .unwrap();
        let t0 = Instant::now();
        let mut matched = false;
        while !matched && t0.elapsed() < Duration::from_secs(10) {
            match writer.try_recv_status() {
                Some(DataWriterStatus::PublicationMatched { .. }) => matched = true,
                Some(_) => {}
                None => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        assert!(matched, "the early reader matched the writer within 10 s");
        for v in 1..=5u32 {
            writer.write(v, None).unwrap();
        }
        let mut early_got = if early_takes_late {
            Vec::new()
        } else {
            collect(&mut early, |g| g.len() >= 5, Duration::from_secs(5))
        };
        assert!(
            writer
                .wait_for_acknowledgments(Duration::from_secs(5))
                .unwrap(),
            "samples acknowledged"
        );
        if early_takes_late {
            // Acknowledged is received; give the reader's own thread a moment to store them.
            std::thread::sleep(Duration::from_millis(200));
            early_got = collect(&mut early, |_| true, Duration::ZERO);
        }
        // Well inside rustdds's 6 s cache-cleaning period of the writer.
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "setup took {:?}",
            t0.elapsed()
        );
        // The late joiner in a participant of its own: readers of one rustdds participant share
        // its topic cache, so a second reader beside `early` would read `early`'s samples.
        let lp = DomainParticipant::new(domain).expect("late reader participant");
        let lt = lp
            .create_topic(topic_name, TYPE.into(), &wq, TopicKind::NoKey)
            .unwrap();
        let mut late: Reader = lp
            .create_subscriber(&reader_qos)
            .unwrap()
            .create_datareader_no_key_cdr(&lt, Some(reader_qos))
            .unwrap();
        let late_got = collect(&mut late, |_| false, Duration::from_millis(1500));
        (early_got, late_got)
    }

    fn test_domain(offset: u16) -> u16 {
        // Away from the interop tests' random domains (1..=201) and from each other.
        210 + (std::process::id() % 5) as u16 * 4 + offset
    }

    #[test]
    fn a_late_joiner_of_a_keep_last_1_writer_gets_only_the_latest_sample() {
        let (early, late) = late_joiner_receives(
            test_domain(0),
            super::latched(),
            qos(History::KeepAll),
            false,
        );
        println!("depth 1: early reader got {early:?}, late joiner got {late:?}");
        assert_eq!(early, vec![1, 2, 3, 4, 5]);
        assert_eq!(
            late,
            vec![5],
            "a KEEP_LAST(1) writer owes a late joiner its latest sample only"
        );
    }

    #[test]
    fn a_late_joiner_of_a_keep_last_3_writer_gets_the_latest_three_in_order() {
        let depth_3 = super::latched().history(super::History::KeepLast { depth: 3 });
        let (early, late) =
            late_joiner_receives(test_domain(1), depth_3, qos(History::KeepAll), false);
        println!("depth 3: early reader got {early:?}, late joiner got {late:?}");
        assert_eq!(early, vec![1, 2, 3, 4, 5]);
        assert_eq!(late, vec![3, 4, 5]);
    }

    /// The recorder's reader of a latched topic: a reader of depth 1 that takes only after five
    /// phases reached it keeps the last one (what the bag would lose), the recorder's
    /// [`super::recording_latched`] keeps all five, and a recorder joining late is still sent
    /// only the writer's latest (the writer's depth decides that, not the reader's).
    #[test]
    fn the_recorder_keeps_every_latched_sample_it_receives_and_joins_late_as_depth_1() {
        let depth_1 = rustdds::QosPolicies::from(super::latched());
        let (early, late) = late_joiner_receives(test_domain(2), super::latched(), depth_1, true);
        println!("depth-1 reader taking late got {early:?}, late joiner {late:?}");
        assert_eq!(
            early,
            vec![5],
            "a depth-1 reader keeps only the last sample"
        );
        assert_eq!(late, vec![5]);
        let recorder = rustdds::QosPolicies::from(super::recording_latched());
        let (early, late) = late_joiner_receives(test_domain(3), super::latched(), recorder, true);
        println!("recorder's reader taking late got {early:?}, late recorder {late:?}");
        assert_eq!(early, vec![1, 2, 3, 4, 5]);
        assert_eq!(late, vec![5]);
    }
}
