//! A scan recording that starts in the middle of a stream: without the PPS replay prefix its
//! first echoes have no GPS time and are counted as such (scene statistics, refusal, the
//! calibration file); with the prefix ([`onesite::scan::PpsReplay`], as the daemon writes it)
//! it decodes to exactly the times of the whole stream. On an `onesite-sim` capture.

use std::path::Path;

use bytes::BytesMut;
use onesite::calib::pos_input::pos_records_from_bytes;
use onesite::calib::scene_rxp::read_scene;
use onesite::calib::{
    calibrate_stop, read_survey_csv, CalibrateError, CalibrationConfig, Scene, SceneBufferConfig,
    StopError,
};
use onesite::scan::{PpsReplay, ScanConfig, ScanDecoder, ScanEvent};
use onesite::timetag::TimeLabel;
use onesite_rxp::{Packet, PacketId};
use onesite_sim::capture::{capture, Capture};
use onesite_sim::Scenario;

/// Packets that describe the stream (the daemon's prologue): header, units, geometry ...
fn is_prologue(id: PacketId) -> bool {
    matches!(id.main, 1..=5 | 30 | 38 | 43 | 50 | 57) || (id.main, id.sub) == (65535, 65535)
}

/// The stream cut before the packet at `cut`: the header packets, then (with `replay`) the PPS
/// packets a live decoder would have kept there, then the stream from `cut`.
struct Cut {
    without_prefix: Vec<u8>,
    with_prefix: Vec<u8>,
    prefix_packets: usize,
}

/// A packet of the stream: its offset, id and the echoes the decoder gave after it (before the
/// next packet).
type PacketRow = (u64, PacketId, u64);

/// Decodes `stream` as the daemon's scanner driver does and cuts it before the packet `pick`
/// chooses.
fn cut_stream(stream: &[u8], week: u32, pick: impl Fn(&[PacketRow]) -> u64) -> Cut {
    let config = ScanConfig {
        label: TimeLabel::GpsWeek { week },
        emit_packets: true,
        ..ScanConfig::default()
    };
    let mut packets = Vec::new();
    let mut d = ScanDecoder::new(config);
    let mut buf = BytesMut::from(stream);
    while let Some(ev) = d.decode_eof(&mut buf).unwrap() {
        match ev {
            ScanEvent::Packet { offset, id, .. } => packets.push((offset, id, 0)),
            ScanEvent::Echo(_) => {
                if let Some(last) = packets.last_mut() {
                    last.2 += 1;
                }
            }
            _ => {}
        }
    }
    let cut = pick(&packets);
    let prologue_end = packets
        .iter()
        .find(|(_, id, _)| !is_prologue(*id))
        .map(|p| p.0)
        .unwrap() as usize;
    // Again, feeding the replay tracker the way the driver does, up to the cut.
    let mut replay = PpsReplay::new();
    let mut d = ScanDecoder::new(config);
    let mut buf = BytesMut::from(stream);
    let mut prefix = None;
    while let Some(ev) = d.decode_eof(&mut buf).unwrap() {
        match ev {
            ScanEvent::Packet { offset, packet, .. } => {
                if offset == cut {
                    prefix = Some((replay.prefix(), replay.packets(), replay.label_offset_ns()));
                    break;
                }
                match *packet {
                    Packet::Header(_) => replay.clear(),
                    Packet::PpsSync(_) => {
                        let end = d.framer().stream_offset() as usize;
                        replay.on_packet(offset, &stream[offset as usize..end]);
                    }
                    _ => {}
                }
            }
            ScanEvent::Pps { pps, verdict } => {
                replay.on_pps(
                    pps.stream_offset,
                    verdict,
                    d.tagger().clock().label_offset_ns(),
                );
            }
            _ => {}
        }
    }
    let (prefix, prefix_packets, label_offset) = prefix.unwrap();
    assert_eq!(label_offset, 0);
    assert!(replay.is_complete());
    let cut = cut as usize;
    Cut {
        without_prefix: [&stream[..prologue_end], &stream[cut..]].concat(),
        with_prefix: [&stream[..prologue_end], &prefix, &stream[cut..]].concat(),
        prefix_packets,
    }
}

fn small() -> Scenario {
    Scenario::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml"))
        .unwrap()
}

fn read(bytes: &[u8], week: u32) -> Scene {
    let scan = ScanConfig {
        label: TimeLabel::GpsWeek { week },
        ..ScanConfig::default()
    };
    let buffer = SceneBufferConfig {
        max_kept_points: 4_000_000,
        ..SceneBufferConfig::default()
    };
    let read = read_scene(bytes, scan, buffer, |_| {}).unwrap();
    let (scene, errors) = (read.scene, read.decode_errors);
    assert_eq!(errors, 0);
    scene
}

fn week_of(cap: &Capture) -> u32 {
    pos_records_from_bytes(&cap.pos_bin, None)
        .unwrap()
        .1
        .week
        .unwrap()
}

#[test]
fn a_recording_cut_mid_rotation_counts_its_untimed_echoes_and_the_prefix_restores_them() {
    let cap = capture(&small(), 5).unwrap();
    let week = week_of(&cap);
    let full = read(&cap.scan_rxp, week);
    assert_eq!(full.stats.echoes_untimed, 0, "{:?}", full.stats);
    // Half-way through the frame scan, at the line start (no shot open there) before the
    // first echo past the middle (the scene has empty sectors: the sky).
    let cut = cut_stream(&cap.scan_rxp, week, |packets| {
        let find = |want: PacketId| packets.iter().position(|(_, id, _)| *id == want).unwrap();
        let (start, stop) = (find(PacketId::FRAME_START_UP), find(PacketId::FRAME_STOP));
        let middle = (packets[start].0 + packets[stop].0) / 2;
        let echo = packets
            .iter()
            .position(|(o, _, echoes)| *o >= middle && *echoes > 0)
            .unwrap();
        packets[..echo]
            .iter()
            .rev()
            .find(|(_, id, _)| *id == PacketId::LINE_START_UP)
            .unwrap()
            .0
    });

    let bare = read(&cut.without_prefix, week);
    let s = &bare.stats;
    println!(
        "cut without prefix: {} echoes, {} without GPS time, {:.3} % not locked",
        s.echoes_seen,
        s.echoes_untimed,
        100.0 * s.unlocked_fraction()
    );
    assert!(s.echoes_untimed > 1000, "{s:?}");
    assert!(!s.pps_locked());
    assert_eq!(
        s.echoes_not_locked(),
        s.echoes_untimed + s.echoes_not_pps_locked
    );
    assert!(s.unlocked_fraction() >= s.echoes_untimed as f64 / s.echoes_seen as f64);

    let replayed = read(&cut.with_prefix, week);
    // pps_sync_ext + pps_sync of the two newest pulses.
    assert_eq!(cut.prefix_packets, 4);
    assert_eq!(replayed.stats.echoes_untimed, 0);
    assert_eq!(replayed.stats.echoes_seen, bare.stats.echoes_seen);
    assert!(replayed.stats.pps_locked());
    // The same echoes with the same times as the whole stream's last ones.
    let n = replayed.points.len();
    assert!(n > 10, "{n}");
    assert_eq!(replayed.stats.last_time, full.stats.last_time);
    assert_eq!(replayed.points[..], full.points[full.points.len() - n..]);
}

#[test]
fn the_calibration_file_counts_untimed_echoes_and_the_prefix_gives_the_whole_streams_result() {
    let cap = capture(&small(), 5).unwrap();
    let week = week_of(&cap);
    let (pos, _) = pos_records_from_bytes(&cap.pos_bin, Some(week)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("targets.csv");
    std::fs::write(&csv, &cap.targets_ecef_csv).unwrap();
    let survey = read_survey_csv(&csv, 0.001).unwrap();
    // Cut at the frame start, as the daemon armed before the prefix existed.
    let cut = cut_stream(&cap.scan_rxp, week, |packets| {
        packets
            .iter()
            .find(|(_, id, _)| *id == PacketId::FRAME_START_UP)
            .unwrap()
            .0
    });
    let bare = read(&cut.without_prefix, week);
    let untimed = bare.stats.echoes_untimed;
    assert!(untimed > 1000, "{:?}", bare.stats);

    // The default limit (0) refuses it, naming the untimed echoes.
    let err =
        calibrate_stop(&bare, &pos, survey.clone(), CalibrationConfig::default()).unwrap_err();
    match &err {
        CalibrateError::Stop {
            source: StopError::ScannerNotPpsLocked { untimed: u, .. },
            ..
        } => assert_eq!(*u, untimed),
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("without any GPS time"), "{err}");

    // Accepted with a lenient limit: the file says so.
    let lenient = CalibrationConfig {
        max_unlocked_fraction: 1.0,
        ..CalibrationConfig::default()
    };
    let cal = calibrate_stop(&bare, &pos, survey.clone(), lenient).unwrap();
    let file = cal.to_file("2026-12-17T00:00:00Z", "small");
    assert_eq!(file.quality.untimed_echoes, untimed);
    assert!(!file.quality.pps_locked);
    assert!(file.quality.unlocked_echo_fraction >= untimed as f64 / bare.stats.echoes_seen as f64);
    let text = toml::to_string(&file).unwrap();
    assert!(
        text.contains(&format!("untimed_echoes = {untimed}")),
        "{text}"
    );
    assert!(cal
        .summary()
        .contains(&format!("{untimed} echoes without GPS time")));

    // With the prefix: the whole stream's calibration, bit for bit.
    let replayed = read(&cut.with_prefix, week);
    assert_eq!(replayed.stats.echoes_untimed, 0);
    let full = read(&cap.scan_rxp, week);
    let a = calibrate_stop(&full, &pos, survey.clone(), CalibrationConfig::default()).unwrap();
    let b = calibrate_stop(&replayed, &pos, survey, CalibrationConfig::default()).unwrap();
    assert_eq!(a.lever_arm_m, b.lever_arm_m);
    assert_eq!(a.angles_rad, b.angles_rad);
    assert_eq!(b.untimed_echoes(), 0);
    assert!(b.pps_locked());
}
