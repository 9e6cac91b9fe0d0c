//! Property tests: streams of sentences written by the test-side writer (`common`), with
//! random garbage between them and random read sizes, all decode to the values written;
//! single corrupted bytes never produce a wrong sentence; arbitrary bytes never panic and
//! never make the framer buffer more than one capped line.

mod common;

use bytes::BytesMut;
use common::{units_to_deg, Spec};
use onesite_nmea::{
    encode_gga, encode_rmc, encode_zda_fields, parse_time_sentence, Date, GgaFields, LocalZone,
    NmeaFramer, RmcFields, SentenceKind, TimeSentence, ZdaFields, MAX_LINE_LEN,
};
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

/// The crate's encoder applied to a decoded sentence (the test-side writer uses the same
/// layout, so the result must be the original line).
fn re_encode(s: &TimeSentence) -> Option<String> {
    let tod = s.time_of_day_ns?;
    Some(match s.kind {
        SentenceKind::Zda => encode_zda_fields(&ZdaFields {
            talker: s.talker,
            date: s.date?,
            time_of_day_ns: tod,
            local_zone: s.local_zone.unwrap_or(LocalZone {
                hours: 0,
                minutes: 0,
            }),
        }),
        SentenceKind::Gga => {
            let g = s.gga?;
            encode_gga(&GgaFields {
                talker: s.talker,
                time_of_day_ns: tod,
                latitude_deg: g.latitude_deg?,
                longitude_deg: g.longitude_deg?,
                quality: g.quality,
                satellites: g.satellites?,
                hdop: g.hdop?,
                altitude_m: g.altitude_m?,
                geoid_separation_m: g.geoid_separation_m?,
            })
        }
        SentenceKind::Rmc => {
            let r = s.rmc?;
            encode_rmc(&RmcFields {
                talker: s.talker,
                time_of_day_ns: tod,
                date: s.date?,
                valid: r.valid,
                latitude_deg: r.latitude_deg?,
                longitude_deg: r.longitude_deg?,
                speed_knots: r.speed_knots?,
                course_deg: r.course_deg,
            })
        }
    })
}

/// Characters a time sentence's fields are made of, plus a few that should not be there.
fn field_text() -> impl Strategy<Value = String> {
    prop::collection::vec(
        prop::sample::select(b"0123456789.,-+NSEWAVMDe*$ ".to_vec()),
        0..70,
    )
    .prop_map(|v| String::from_utf8(v).unwrap_or_default())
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

    #[test]
    fn decode_then_encode_gives_the_line_back(spec in spec()) {
        let line = spec.to_line();
        let decoded = parse_time_sentence(line.trim_end()).unwrap().unwrap();
        prop_assert_eq!(re_encode(&decoded), Some(line));
    }

    /// The `nmea` crate sees lines with valid checksums and random fields: no panic (the
    /// daemon is built with `panic = "abort"`), and an accepted sentence re-parses the same.
    #[test]
    fn random_fields_with_valid_checksum_never_panic(
        formatter in prop::sample::select(vec!["GPZDA", "GNGGA", "GPRMC"]),
        fields in field_text(),
    ) {
        let line = common::line(&format!("{formatter},{fields}"));
        if let Ok(Some(s)) = parse_time_sentence(line.trim_end()) {
            prop_assert_eq!(parse_time_sentence(line.trim_end()), Ok(Some(s)));
        }
    }

    /// Valid sentences with a few characters replaced, checksum recomputed: whatever the
    /// parser accepts stays within range.
    #[test]
    fn mutated_fields_with_valid_checksum_stay_in_range(
        spec in spec(),
        edits in prop::collection::vec(
            (any::<prop::sample::Index>(), prop::sample::select(b"0123456789.,-NSEWAV9".to_vec())),
            1..4
        ),
    ) {
        let line = spec.to_line();
        let mut body = line.trim_end().as_bytes()[1..line.trim_end().len() - 3].to_vec();
        for (at, c) in edits {
            let i = 6 + at.index(body.len() - 6);
            body[i] = c;
        }
        let mutated = common::line(&String::from_utf8(body).unwrap());
        if let Ok(Some(s)) = parse_time_sentence(mutated.trim_end()) {
            prop_assert!(s.time_of_day_ns.is_none_or(|t| t < 86_400 * 1_000_000_000));
            if let Some(g) = s.gga {
                prop_assert!(g.quality <= 8);
            }
        }
    }
}
