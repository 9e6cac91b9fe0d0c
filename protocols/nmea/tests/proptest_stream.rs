//! Property tests: streams of sentences written by the test-side writer (`common`), with
//! random garbage between them and random read sizes, all decode to the values written;
//! single corrupted bytes never produce a wrong sentence; arbitrary bytes never panic and
//! never make the framer buffer more than one capped line.

mod common;

use bytes::BytesMut;
use common::{units_to_deg, Spec};
use onesite_nmea::{parse_time_sentence, Date, NmeaFramer, TimeSentence, MAX_LINE_LEN};
use proptest::prelude::*;

const CENTIS_PER_DAY: u32 = 8_640_000;
/// 90 and 180 degrees in 1e-5 minutes of arc.
const LAT_MAX: i64 = 90 * 6_000_000;
const LON_MAX: i64 = 180 * 6_000_000;

fn ymd(min_year: i32, max_year: i32) -> impl Strategy<Value = (i32, u8, u8)> {
    (min_year..=max_year, 1u8..=12, 1u8..=31).prop_filter_map("real date", |(y, m, d)| {
        Date::new(y, m, d).map(|_| (y, m, d))
    })
}

fn spec() -> impl Strategy<Value = Spec> {
    prop_oneof![
        (0..CENTIS_PER_DAY, ymd(1983, 2100)).prop_map(|(centis, ymd)| Spec::Zda { centis, ymd }),
        (
            0..CENTIS_PER_DAY,
            -LAT_MAX..=LAT_MAX,
            -LON_MAX..=LON_MAX,
            0u8..=8,
            0u8..=40,
            0u16..=9999,
            -4000i32..=90000
        )
            .prop_map(
                |(centis, lat, lon, quality, sats, hdop_centi, alt_dm)| Spec::Gga {
                    centis,
                    lat,
                    lon,
                    quality,
                    sats,
                    hdop_centi,
                    alt_dm
                }
            ),
        (
            0..CENTIS_PER_DAY,
            any::<bool>(),
            -LAT_MAX..=LAT_MAX,
            -LON_MAX..=LON_MAX,
            0u32..=999_999,
            ymd(2000, 2082)
        )
            .prop_map(|(centis, valid, lat, lon, speed_milli, ymd)| Spec::Rmc {
                centis,
                valid,
                lat,
                lon,
                speed_milli,
                ymd
            }),
    ]
}

/// Decodes `stream` fed in reads of the given sizes (cycled), parsing every line.
fn decode_all(stream: &[u8], read_sizes: &[usize]) -> Vec<TimeSentence> {
    let mut framer = NmeaFramer::new();
    let mut buf = BytesMut::new();
    let mut out = Vec::new();
    let mut rest = stream;
    let mut sizes = read_sizes.iter().cycle();
    let mut drain = |framer: &mut NmeaFramer, buf: &mut BytesMut, eof: bool| loop {
        let r = if eof {
            framer.decode_eof(buf)
        } else {
            framer.decode(buf)
        };
        match r {
            Ok(Some(line)) => {
                if let Ok(Some(s)) = parse_time_sentence(line.as_str()) {
                    out.push(s);
                }
            }
            Ok(None) => break,
            Err(_) => {}
        }
    };
    while !rest.is_empty() {
        let n = (*sizes.next().unwrap_or(&1)).clamp(1, rest.len());
        let (now, later) = rest.split_at(n);
        buf.extend_from_slice(now);
        rest = later;
        drain(&mut framer, &mut buf, false);
        assert!(buf.len() <= MAX_LINE_LEN);
    }
    drain(&mut framer, &mut buf, true);
    out
}

fn close(a: Option<f64>, b: f64, tol: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() <= tol)
}

/// Whether `s` carries exactly the values `spec` wrote.
fn matches(spec: &Spec, s: &TimeSentence) -> bool {
    let tol_deg = 1e-9;
    match *spec {
        Spec::Zda {
            centis,
            ymd: (y, m, d),
        } => {
            s.time_of_day_ns == Some(u64::from(centis) * 10_000_000)
                && s.date == Date::new(y, m, d)
                && s.gga.is_none()
        }
        Spec::Gga {
            centis,
            lat,
            lon,
            quality,
            sats,
            hdop_centi,
            alt_dm,
        } => {
            let Some(g) = s.gga else { return false };
            s.time_of_day_ns == Some(u64::from(centis) * 10_000_000)
                && s.date.is_none()
                && close(g.latitude_deg, units_to_deg(lat), tol_deg)
                && close(g.longitude_deg, units_to_deg(lon), tol_deg)
                && g.quality == quality
                && g.satellites == Some(u32::from(sats))
                && close(g.hdop, f64::from(hdop_centi) / 100.0, 1e-9)
                && close(g.altitude_m, f64::from(alt_dm) / 10.0, 1e-9)
        }
        Spec::Rmc {
            centis,
            valid,
            lat,
            lon,
            speed_milli,
            ymd: (y, m, d),
        } => {
            let Some(r) = s.rmc else { return false };
            s.time_of_day_ns == Some(u64::from(centis) * 10_000_000)
                && s.date == Date::new(y, m, d)
                && r.valid == valid
                && close(r.latitude_deg, units_to_deg(lat), tol_deg)
                && close(r.longitude_deg, units_to_deg(lon), tol_deg)
                && close(r.speed_knots, f64::from(speed_milli) / 1000.0, 1e-9)
                && r.course_deg.is_none()
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn sentences_between_garbage_all_decode(
        items in prop::collection::vec((spec(), prop::collection::vec(any::<u8>(), 0..40)), 1..12),
        read_sizes in prop::collection::vec(1usize..64, 1..8),
    ) {
        let mut stream = Vec::new();
        for (spec, garbage) in &items {
            stream.extend_from_slice(garbage);
            stream.extend_from_slice(spec.to_line().as_bytes());
        }
        let decoded = decode_all(&stream, &read_sizes);
        prop_assert_eq!(decoded.len(), items.len());
        for ((spec, _), s) in items.iter().zip(&decoded) {
            prop_assert!(matches(spec, s), "{:?} decoded as {:?}", spec, s);
        }
    }

    #[test]
    fn one_corrupted_byte_never_yields_a_wrong_sentence(
        specs in prop::collection::vec(spec(), 1..6),
        pos in any::<prop::sample::Index>(),
        replacement in any::<u8>(),
    ) {
        let mut stream: Vec<u8> = specs.iter().flat_map(|s| s.to_line().into_bytes()).collect();
        let i = pos.index(stream.len());
        prop_assume!(stream[i] != replacement);
        // A checksum digit changing case keeps its value: not a corruption of the content.
        prop_assume!(!stream[i].eq_ignore_ascii_case(&replacement));
        let in_content = !matches!(stream[i], b'\r' | b'\n');
        stream[i] = replacement;
        let decoded = decode_all(&stream, &[usize::MAX]);
        if in_content {
            // Any change between `$` and the checksum digits costs that sentence.
            prop_assert_eq!(decoded.len(), specs.len() - 1, "corruption went unnoticed");
        }
        for s in &decoded {
            prop_assert!(specs.iter().any(|spec| matches(spec, s)), "wrong sentence accepted: {:?}", s);
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(
        stream in prop::collection::vec(
            prop_oneof![any::<u8>(), Just(b'$'), Just(b'*'), Just(b'\r'), Just(b'\n'), Just(b',')],
            0..600
        ),
        read_sizes in prop::collection::vec(1usize..200, 1..4),
    ) {
        let _ = decode_all(&stream, &read_sizes);
    }
}
