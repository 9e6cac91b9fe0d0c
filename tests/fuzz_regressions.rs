//! Fuzzing findings, one test each, on the input bytes kept in `tests/data/fuzz/` (see
//! `RELIABILITY.md`). Every input once panicked (overflow checks on) or gave a silently wrong
//! GPS time (release); each test checks the typed, counted rejection that replaced it and that
//! the good data around it survives.
//!
//! The scanner inputs were made with the crate's own writer; the ignored test
//! `write_scanner_inputs` rewrites them (`cargo test --test fuzz_regressions -- --ignored`).

use std::path::PathBuf;

use bytes::BytesMut;
use onesite::scan::EchoRecord;
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent};
use onesite::timetag::{LockState, PpsVerdict, Rejection, TimeLabel};
use onesite_rxp::packet::{Header, PpsSource, PpsSync, RawEcho, ShotValues, Units};
use onesite_rxp::{PacketId, RxpWriter};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(name)
}

fn read(name: &str) -> Vec<u8> {
    std::fs::read(data(name)).unwrap_or_else(|e| panic!("{}: {e}", data(name).display()))
}

struct Decoded {
    decoder: ScanDecoder,
    echoes: Vec<EchoRecord>,
    verdicts: Vec<PpsVerdict>,
}

/// Decodes in 7-byte chunks (a split inside every packet) and at the end of stream.
fn decode(bytes: &[u8], label: TimeLabel) -> Decoded {
    let mut decoder = ScanDecoder::new(ScanConfig {
        label,
        ..ScanConfig::default()
    });
    let mut echoes = Vec::new();
    let mut verdicts = Vec::new();
    let mut buf = BytesMut::new();
    let mut take = |e: ScanEvent| match e {
        ScanEvent::Echo(r) => echoes.push(r),
        ScanEvent::Pps { verdict, .. } => verdicts.push(verdict),
        _ => {}
    };
    for piece in bytes.chunks(7) {
        buf.extend_from_slice(piece);
        loop {
            match decoder.decode(&mut buf) {
                Ok(Some(e)) => take(e),
                Ok(None) => break,
                Err(_) => {}
            }
        }
    }
    loop {
        match decoder.decode_eof(&mut buf) {
            Ok(Some(e)) => take(e),
            Ok(None) => break,
            Err(_) => {}
        }
    }
    Decoded {
        decoder,
        echoes,
        verdicts,
    }
}

const WEEK: TimeLabel = TimeLabel::GpsWeek { week: 2400 };

/// Issue 16, `src/timetag/mod.rs:112`: one long-id `pps_sync_hr_ext` (70/1) packet whose `pps`
/// (µs) is 2^62 overflowed `pps * NS_PER_US`.
#[test]
fn pps_hr_ext_with_a_huge_label_is_rejected_and_counted() {
    let bytes = read("scan_pps_hr_huge_label.rxp");
    assert_eq!(bytes.len(), 32, "one long-id packet, nothing else");
    let d = decode(&bytes, WEEK);
    assert_eq!(
        d.verdicts,
        vec![PpsVerdict::Rejected(Rejection::LabelOutOfRange {
            label_ns: i64::MAX
        })]
    );
    let stats = d.decoder.tagger().clock().stats();
    assert_eq!(
        (stats.out_of_range, stats.rejected, stats.accepted),
        (1, 1, 0)
    );
}

/// Issue 16, `src/timetag/clock.rs:242/:247`: labels near `i64::MAX` overflowed the label
/// unwrapping (`last + period_ns / 2`, `raw_ns + label_offset_ns`). A good pulse train follows
/// and still locks.
#[test]
fn labels_near_i64_max_are_rejected_and_a_good_train_still_locks() {
    let d = decode(&read("scan_pps_labels_near_i64_max.rxp"), WEEK);
    let stats = d.decoder.tagger().clock().stats();
    assert_eq!(stats.out_of_range, 2, "{stats:?}");
    assert!(d.verdicts[..2]
        .iter()
        .all(|v| matches!(v, PpsVerdict::Rejected(Rejection::LabelOutOfRange { .. }))));
    assert_eq!(stats.accepted, 2);
    let locked: Vec<_> = d
        .echoes
        .iter()
        .filter(|e| e.lock == LockState::Locked)
        .collect();
    assert_eq!(locked.len(), 3);
    // The good train's labels: 100 s and 101 s of week 2400; the shots at 101.5 s.
    let t = locked[0].gps.unwrap();
    assert_eq!(t.week(), 2400);
    assert!((t.sow_s() - 101.5).abs() < 1e-6, "{}", t.sow_s());
}

/// Issue 16, `src/timetag/label.rs:47`: a week >= 15,251 (from POS Group 3) overflowed
/// `week * NS_PER_WEEK` once shots were PPS-locked. Now the echoes keep their internal time,
/// lose the GPS time (unlocked) and are counted; with a good week the same bytes lock.
#[test]
fn a_week_beyond_the_range_leaves_locked_shots_without_gps_time_and_counts_them() {
    let bytes = read("scan_locked_shots.rxp");
    for week in [15_251, u32::from(u16::MAX), u32::MAX] {
        let d = decode(&bytes, TimeLabel::GpsWeek { week });
        assert_eq!(d.echoes.len(), 3);
        assert!(d
            .echoes
            .iter()
            .all(|e| e.gps.is_none() && e.lock == LockState::Unlocked && e.internal_s > 0.0));
        assert_eq!(d.decoder.gps_out_of_range(), 3, "week {week}");
    }
    let good = decode(&bytes, WEEK);
    assert!(good.echoes.iter().all(|e| e.lock == LockState::Locked));
    assert_eq!(good.decoder.gps_out_of_range(), 0);
    // UTC-day labels with an absurd day: the same rule.
    let day = decode(
        &bytes,
        TimeLabel::UtcDay {
            unix_day: i64::MAX,
            leap_s: None,
        },
    );
    assert_eq!(day.decoder.gps_out_of_range(), 3);
}

// --- the generator of the scanner inputs ---------------------------------------------------

const TIME_UNIT_S: f32 = 1.25e-7;
/// 32-bit ticks per second at the nominal unit.
const TICKS_PER_S: u64 = 8_000_000;

fn prologue(w: &mut RxpWriter) {
    w.preamble();
    w.header(&Header {
        type_id: "VZ-400".into(),
        build: "fuzz-regression".into(),
        serial: "S0".into(),
        id_table: vec![PacketId::PPS_SYNC, PacketId::ECHO],
    });
    w.write(&Units {
        level: 2,
        range_unit_m: 0.00025,
        line_circle_count: 1 << 24,
        frame_circle_count: 1 << 30,
        time_unit_s: TIME_UNIT_S,
        amplitude_unit_db: Some(0.01),
        time_unit_hi_prec_s: Some(TIME_UNIT_S / 65_536.0),
        ..Default::default()
    });
}

fn pps(w: &mut RxpWriter, source: PpsSource, systime: u64, pps: u64) {
    w.write(&PpsSync {
        source,
        systime,
        pps,
        utc: None,
        stream_offset: 0,
    });
}

/// Two good pulses (100 s, 101 s of week, ms labels) and three shots half a second later.
fn good_train(w: &mut RxpWriter, counter0: u64) {
    pps(w, PpsSource::PpsSync, counter0, 100_000);
    pps(w, PpsSource::PpsSync, counter0 + TICKS_PER_S, 101_000);
    let shots: Vec<ShotValues> = (0..3)
        .map(|k| ShotValues {
            systime: counter0 + TICKS_PER_S * 3 / 2 + k,
            num_echoes: 1,
            line_angle: 1000,
            frame_angle: 2000,
        })
        .collect();
    for s in &shots {
        w.plain_shot(
            false,
            s,
            &[RawEcho {
                range: 4000,
                ampl: 100,
                ..RawEcho::default()
            }],
        );
    }
}

/// `onesite survey`'s station file (the `file_station` target, 2026-12-17): a TOML error
/// right after a line holding a multi-byte character once sliced the text inside that
/// character while looking up the key to name. Now a typed error naming the file.
#[test]
fn a_station_file_error_after_a_multibyte_character_is_a_typed_error() {
    let text = String::from_utf8(read("station_multibyte_key_before_error.toml")).unwrap();
    let path = std::path::Path::new("station.toml");
    let err = onesite::survey_io::parse_station_file(&text, path).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("station.toml"), "{message}");
}

/// A coordinate file's `crs` directive (the `file_coordinates` target, stop 24): a bare value
/// with 256 single quotes in a row was quoted through `toml::Value`'s display, whose writer
/// counts a run of quotes in a `u8` and overflowed. Now quoted by hand: the value reaches the
/// frame check and is refused as no CRS, naming the file.
#[test]
fn a_directive_value_with_256_quotes_in_a_row_is_refused_not_a_panic() {
    let text = String::from_utf8(read("coordinates_directive_256_quotes.csv")).unwrap();
    assert!(text.contains(&"'".repeat(256)));
    let path = std::path::Path::new("DIR/coords.csv");
    match onesite::survey_io::parse_coordinate_csv(&text, path, None) {
        Ok(file) => panic!("accepted: {:?}", file.rows.len()),
        Err(e) => assert!(e.to_string().contains("DIR/coords.csv"), "{e}"),
    }
    // The quoting itself round-trips quotes, backslashes and control characters.
    let odd = format!(
        "# crs = a{}\\b\u{7f}\u{1}\"c\nid,x_m,y_m,z_m\n",
        "'".repeat(300)
    );
    let e = onesite::survey_io::parse_coordinate_csv(&odd, path, None).unwrap_err();
    assert!(e.to_string().contains("crs"), "{e}");
}

#[test]
#[ignore = "rewrites tests/data/fuzz/scan_*.rxp"]
fn write_scanner_inputs() {
    std::fs::create_dir_all(data("")).unwrap();
    // One long-id 70/1 packet: pps = 2^62 µs.
    let mut w = RxpWriter::new();
    w.write(&PpsSync {
        source: PpsSource::PpsSyncHrExt,
        systime: 1 << 20,
        pps: 1 << 62,
        utc: Some(Default::default()),
        stream_offset: 0,
    });
    std::fs::write(data("scan_pps_hr_huge_label.rxp"), w.take()).unwrap();

    // Two 70/0 pulses with labels just below i64::MAX ns, then a good train.
    let mut w = RxpWriter::new();
    prologue(&mut w);
    let near = (i64::MAX / 1000) as u64;
    pps(&mut w, PpsSource::PpsSyncHr, 1 << 30, near - 2_000_000);
    pps(
        &mut w,
        PpsSource::PpsSyncHr,
        (1 << 30) + (TICKS_PER_S << 16),
        near,
    );
    good_train(&mut w, 1 << 20);
    std::fs::write(data("scan_pps_labels_near_i64_max.rxp"), w.take()).unwrap();

    // A good train with shots: locked, whatever the week.
    let mut w = RxpWriter::new();
    prologue(&mut w);
    good_train(&mut w, 1 << 20);
    std::fs::write(data("scan_locked_shots.rxp"), w.take()).unwrap();
}
