//! The real VZ-6000 capture (`shared/data/rxp/130501_232206_cut.rxp`) against RiVLib's published
//! values (`shared/data/README.md`). Skips with a printed reason when the file is absent.

use std::collections::BTreeMap;
use std::path::PathBuf;

use bytes::BytesMut;
use onesite_rxp::{Echo, EchoType, Measurement, PacketId, RxpReader};

fn data_file() -> Option<PathBuf> {
    let dir = std::env::var_os("ONESITE_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    let path = dir.join("rxp/130501_232206_cut.rxp");
    if path.is_file() {
        Some(path)
    } else {
        println!(
            "skipping: {} not found (set ONESITE_TESTDATA)",
            path.display()
        );
        None
    }
}

struct Decoded {
    events: Vec<Measurement>,
    reader: RxpReader,
    errors: usize,
}

fn decode_all(bytes: &[u8], chunk: usize) -> Decoded {
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::new();
    let mut events = Vec::new();
    let mut errors = 0;
    for piece in bytes.chunks(chunk) {
        buf.extend_from_slice(piece);
        loop {
            match reader.decode(&mut buf) {
                Ok(Some(m)) => events.push(m),
                Ok(None) => break,
                Err(e) => {
                    println!("error: {e}");
                    errors += 1;
                }
            }
        }
    }
    loop {
        match reader.decode_eof(&mut buf) {
            Ok(Some(m)) => events.push(m),
            Ok(None) => break,
            Err(e) => {
                println!("error: {e}");
                errors += 1;
            }
        }
    }
    Decoded {
        events,
        reader,
        errors,
    }
}

fn echoes(events: &[Measurement]) -> Vec<Echo> {
    events
        .iter()
        .filter_map(|m| match m {
            Measurement::Echo(e) => Some(*e),
            _ => None,
        })
        .collect()
}

#[test]
fn real_file_decodes_cleanly_and_matches_rivlib() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let d = decode_all(&bytes, 65536);

    println!("packets by type:");
    for (id, n) in d.reader.packet_counts() {
        println!("  {id:<40} {n}");
    }
    let fs = d.reader.framer().stats();
    let asm = d.reader.assembler().stats();
    println!("framer: {fs:?}");
    println!("assembler: {asm:?}");

    assert_eq!(d.errors, 0);
    assert!(fs.preamble);
    assert_eq!(fs.garbage_bytes, 0);
    assert_eq!(
        fs.bad_escapes + fs.oversized + fs.bad_long_ids + fs.unresolved_short_ids,
        0
    );
    assert_eq!(fs.truncated_tail_bytes, 0);
    assert!(
        fs.escapes > 0,
        "the file holds escape pairs inside packed packets"
    );
    assert_eq!(
        asm.echoes_without_shot + asm.missing_echoes + asm.echoes_without_units,
        0
    );
    assert_eq!(asm.orphan_shot_frames + asm.orphan_echo_frames, 0);
    let total: u64 = d.reader.packet_counts().values().sum();
    assert_eq!(total, fs.packets);

    let counts = d.reader.packet_counts();
    assert_eq!(counts[&PacketId::PACKED_KEY_SHOT_HR], 1536);
    assert_eq!(counts[&PacketId::PACKED_FRAME_SHOT_HR], 1536);
    assert_eq!(counts[&PacketId::PACKED_KEY_ECHO_HR], 4848);
    assert_eq!(counts[&PacketId::PACKED_FRAME_ECHO_HR], 3507);
    assert_eq!(counts[&PacketId::PPS_SYNC], 9);
    assert_eq!(counts[&PacketId::PPS_SYNC_EXT], 9);

    let units = d.reader.assembler().units().unwrap();
    assert_eq!(units.level, 2);
    assert_eq!(units.line_circle_count, 2_304_000);
    assert_eq!(units.frame_circle_count, 1_382_400);

    let all = echoes(&d.events);
    println!("echoes: {}, shots: {}", all.len(), asm.shots);
    assert_eq!(all.len(), 185_925);
    assert_eq!(asm.echoes, 185_925);

    // RiVLib, not synchronised to PPS: the first point.
    let first = all[0];
    println!("first echo: {first:?}");
    assert!(first.systime_hr);
    assert_eq!(first.range_raw, 562);
    assert_eq!(first.range_m, 562.0 * f64::from(units.range_unit_m));
    assert!((first.range_m - 0.1405).abs() < 1e-7);
    assert_eq!(first.amplitude_db, 0.69_f32);
    assert_eq!(first.deviation, 3);
    // The published value, bit-identical (written as text to keep all its digits).
    let published: f64 = "31.917255942733149".parse().unwrap();
    assert_eq!(first.internal_time_s, published);
    assert_eq!(first.echo_type, EchoType::Single);

    // Summary statistics of the whole file (printed for the record, loosely checked).
    let single = all
        .iter()
        .filter(|e| e.echo_type == EchoType::Single)
        .count();
    let max_returns = all.iter().map(|e| e.num_returns).max().unwrap_or(0);
    let negative = all.iter().filter(|e| e.range_m < 0.0).count();
    let (rmin, rmax) = all.iter().fold((f64::MAX, f64::MIN), |(a, b), e| {
        (a.min(e.range_m), b.max(e.range_m))
    });
    let theta: Vec<f64> = all.iter().map(|e| e.line_angle_rad.to_degrees()).collect();
    let tmin = theta.iter().cloned().fold(f64::MAX, f64::min);
    let tmax = theta.iter().cloned().fold(f64::MIN, f64::max);
    let t_last = all.last().map(|e| e.internal_time_s).unwrap_or(0.0);
    println!(
        "single {single}, max returns {max_returns}, negative ranges {negative}, range {rmin:.4}..{rmax:.1} m, \
         line angle {tmin:.2}..{tmax:.2} deg, internal time {:.3}..{t_last:.3} s",
        first.internal_time_s
    );
    assert!(single > all.len() / 2);
    assert!(max_returns >= 2);
    // The raw line angle is the mirror's, not theta: the beam turns twice as fast as the
    // mirror, so the 60 deg theta range of the pattern (60..120) is about 30 deg of mirror.
    assert!((0.0..360.0).contains(&tmin) && (0.0..360.0).contains(&tmax));
    assert!(
        (20.0..35.0).contains(&(tmax - tmin)),
        "line angles {tmin}..{tmax}"
    );
    let mut by_type: BTreeMap<&str, usize> = BTreeMap::new();
    for m in &d.events {
        let k = match m {
            Measurement::Echo(_) => "echo",
            Measurement::Pps(_) => "pps",
            Measurement::LineStart(_) => "line_start",
            Measurement::LineStop => "line_stop",
            Measurement::FrameStart(_) => "frame_start",
            Measurement::FrameStop => "frame_stop",
            Measurement::MeasStart => "meas_start",
            Measurement::MeasStop => "meas_stop",
            Measurement::Inclination(_) => "inclination",
            Measurement::HkIncl(_) => "hk_incl",
            Measurement::HkGps(_) => "hk_gps",
            Measurement::HkTime(_) => "hk_time",
            Measurement::Metadata(_) => "metadata",
            _ => "other",
        };
        *by_type.entry(k).or_insert(0) += 1;
    }
    println!("events: {by_type:?}");
    assert_eq!(by_type["pps"], 18);
    assert_eq!(by_type["line_stop"], 65);
}

/// The reference's PPS rule (§10) applied to this crate's events: with the two most recent
/// distinct pulses `(sys0, pps0)`, `(sys1, pps1)` received before the shot,
/// `time = pps1/1000 + (systime_hr/65536 - sys1) * ((pps1 - pps0)/1000) / (sys1 - sys0)`;
/// echoes count once the second distinct pulse has been received. RiVLib's published output:
/// 177,208 points, the first three at the times, ranges, amplitudes and deviations below.
#[test]
fn real_file_pps_synchronised_echoes_match_rivlib() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let d = decode_all(&bytes, 1 << 20);
    let mut pulses: Vec<(u32, u64)> = Vec::new();
    let mut synced = Vec::new();
    for m in &d.events {
        match m {
            Measurement::Pps(p) => {
                let pulse = (p.ticks32(), p.pps);
                if pulses.last() != Some(&pulse) {
                    pulses.push(pulse);
                }
            }
            Measurement::Echo(e) if pulses.len() >= 2 => {
                let (sys0, pps0) = pulses[pulses.len() - 2];
                let (sys1, pps1) = pulses[pulses.len() - 1];
                let seconds_per_tick =
                    ((pps1 - pps0) as f64 / 1000.0) / f64::from(sys1.wrapping_sub(sys0));
                let t = pps1 as f64 / 1000.0 + e.ticks_since(sys1) * seconds_per_tick;
                synced.push((t, *e));
            }
            _ => {}
        }
    }
    assert_eq!(
        pulses.len(),
        9,
        "each pulse arrives twice (pps_sync_ext, pps_sync)"
    );
    assert_eq!(synced.len(), 177_208);
    // PDAL's RxpReaderTest values (full digits; the data README rounds them).
    let published = [
        ("342656.34233957872", "2.6865001276019029", "19.8699989", 4),
        ("342656.34235912003", "2.687250127637526", "19.5299988", 2),
        ("342656.34237866144", "2.6917501278512646", "19.3699989", 5),
    ];
    for ((t, e), (time, range, ampl, dev)) in synced.iter().zip(published) {
        let time: f64 = time.parse().unwrap();
        let range: f64 = range.parse().unwrap();
        let ampl: f32 = ampl.parse().unwrap();
        println!(
            "synced echo: t {t:.11} (RiVLib {time:.11}), range {}, ampl {}",
            e.range_m, e.amplitude_db
        );
        assert_eq!(*t, time);
        assert_eq!(e.range_m, range);
        assert_eq!(e.amplitude_db, ampl);
        assert_eq!(e.deviation, dev);
        assert_eq!(e.echo_type, EchoType::Single);
    }
}
