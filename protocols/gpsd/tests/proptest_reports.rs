//! Property tests: reports written by a test-side encoder (plain `format!`, independent of the
//! crate's serde encoder) decode to the values written; the crate's encoder round-trips; a
//! stream of reports cut anywhere decodes to the same reports.

use bytes::BytesMut;
use onesite_gpsd::{decode_report, encode_report, FixMode, Report, ReportDecoder, TimePair, Tpv};
use proptest::prelude::*;

/// Civil date of a day count since 1970-01-01 (Howard Hinnant's algorithm), test side.
fn civil(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// gpsd's time text of a Unix millisecond count, test side.
fn iso(ms: i64) -> String {
    let (days, rem) = (ms.div_euclid(86_400_000), ms.rem_euclid(86_400_000));
    let (y, mo, d) = civil(days);
    let s = rem / 1000;
    format!(
        "{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z",
        s / 3600,
        s / 60 % 60,
        s % 60,
        rem % 1000
    )
}

fn pps_text(class: &str, p: &TimePair) -> String {
    format!(
        "{{\"class\":\"{class}\",\"device\":\"{}\",\"real_sec\":{},\"real_nsec\":{},\"clock_sec\":{},\"clock_nsec\":{},\"precision\":{}}}",
        p.device.as_deref().unwrap_or_default(),
        p.real_sec,
        p.real_nsec,
        p.clock_sec,
        p.clock_nsec,
        p.precision.unwrap_or_default()
    )
}

prop_compose! {
    fn time_pair()(
        real_sec in 0i64..4_000_000_000,
        real_nsec in 0i64..1_000_000_000,
        clock_sec in 0i64..4_000_000_000,
        clock_nsec in 0i64..1_000_000_000,
        precision in -30i32..0,
        dev in "/dev/[a-z]{3,6}[0-9]",
    ) -> TimePair {
        TimePair { device: Some(dev), real_sec, real_nsec, clock_sec, clock_nsec, precision: Some(precision), ..TimePair::default() }
    }
}

prop_compose! {
    // Years 1970 to about 2096, whole milliseconds (gpsd's resolution).
    fn tpv_fields()(
        ms in 0i64..4_000_000_000_000,
        mode in 0u8..=3,
        lat in -90.0f64..90.0,
        lon in -180.0f64..180.0,
        alt in -500.0f64..9000.0,
        speed in 0.0f64..100.0,
        leap in proptest::option::of(10i32..40),
    ) -> (i64, u8, f64, f64, f64, f64, Option<i32>) {
        (ms, mode, lat, lon, alt, speed, leap)
    }
}

fn report() -> impl Strategy<Value = Report> {
    prop_oneof![
        time_pair().prop_map(Report::Pps),
        time_pair().prop_map(Report::Toff),
        tpv_fields().prop_map(|(ms, mode, lat, lon, alt, speed, leap)| Report::Tpv(Tpv {
            mode: FixMode::try_from(mode).unwrap(),
            time_unix_ns: Some(ms * 1_000_000),
            leapseconds: leap,
            lat: Some(lat),
            lon: Some(lon),
            alt_hae_m: Some(alt),
            speed: Some(speed),
            ..Tpv::default()
        })),
        "[A-Z]{3,8}"
            .prop_filter("a known class", |c| !matches!(
                c.as_str(),
                "VERSION" | "DEVICES" | "DEVICE" | "WATCH" | "TPV" | "PPS" | "TOFF" | "ERROR"
            ))
            .prop_map(|class| Report::Other { class }),
    ]
}

proptest! {
    #[test]
    fn independently_written_pps_and_toff_decode_to_their_numbers(p in time_pair()) {
        prop_assert_eq!(decode_report(pps_text("PPS", &p).as_bytes()).unwrap(), Report::Pps(p.clone()));
        prop_assert_eq!(decode_report(pps_text("TOFF", &p).as_bytes()).unwrap(), Report::Toff(p.clone()));
        prop_assert_eq!(p.real_unix_ns(), Some(p.real_sec * 1_000_000_000 + p.real_nsec));
    }

    #[test]
    fn independently_written_tpv_decodes_to_its_numbers(f in tpv_fields()) {
        let (ms, mode, lat, lon, alt, speed, leap) = f;
        let leap_text = leap.map(|l| format!(",\"leapseconds\":{l}")).unwrap_or_default();
        let text = format!(
            "{{\"class\":\"TPV\",\"device\":\"/dev/pts/9\",\"mode\":{mode},\"time\":\"{}\"{leap_text},\"lat\":{lat:.9},\"lon\":{lon:.9},\"altHAE\":{alt:.3},\"speed\":{speed:.3},\"sky\":{{\"n\":1}}}}",
            iso(ms)
        );
        let Report::Tpv(t) = decode_report(text.as_bytes()).unwrap() else {
            panic!("not a TPV: {text}")
        };
        prop_assert_eq!(u8::from(t.mode), mode);
        prop_assert_eq!(t.time_unix_ns, Some(ms * 1_000_000));
        prop_assert_eq!(t.leapseconds, leap);
        prop_assert!((t.lat.unwrap() - lat).abs() < 1e-9);
        prop_assert!((t.lon.unwrap() - lon).abs() < 1e-9);
        prop_assert!((t.alt_hae_m.unwrap() - alt).abs() < 1e-3);
        prop_assert!((t.speed.unwrap() - speed).abs() < 1e-3);
    }

    #[test]
    fn the_encoder_round_trips(r in report()) {
        let line = encode_report(&r);
        prop_assert!(line.ends_with("\r\n"));
        prop_assert_eq!(decode_report(line.trim_end().as_bytes()).unwrap(), r);
    }

    #[test]
    fn a_stream_cut_anywhere_gives_the_same_reports(
        reports in proptest::collection::vec(report(), 1..12),
        cuts in proptest::collection::vec(any::<prop::sample::Index>(), 0..8),
    ) {
        let stream: Vec<u8> = reports.iter().flat_map(|r| encode_report(r).into_bytes()).collect();
        let mut at: Vec<usize> = cuts.iter().map(|c| c.index(stream.len() + 1)).collect();
        at.sort_unstable();
        let mut d = ReportDecoder::new();
        let mut buf = BytesMut::new();
        let mut got = Vec::new();
        let mut from = 0;
        for cut in at.into_iter().chain(std::iter::once(stream.len())) {
            buf.extend_from_slice(&stream[from..cut]);
            from = cut;
            while let Some(r) = d.decode(&mut buf).unwrap() {
                got.push(r);
            }
        }
        prop_assert_eq!(&got, &reports);
        let others = reports.iter().filter(|r| matches!(r, Report::Other { .. })).count() as u64;
        prop_assert_eq!(d.stats().other_classes, others);
        prop_assert_eq!(d.stats().reports + others, reports.len() as u64);
        prop_assert_eq!(d.stats().rejected(), 0);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut d = ReportDecoder::new();
        let mut buf = BytesMut::from(&bytes[..]);
        let mut n = 0;
        loop {
            match d.decode_eof(&mut buf) {
                Ok(None) => break,
                _ => n += 1,
            }
            prop_assert!(n <= bytes.len() + 1);
        }
        prop_assert!(buf.is_empty());
    }
}
