//! Golden sentences: published examples (gpsd, the NMEA 0183 tutorial examples, the u-blox
//! protocol specification) and hand-built lines whose checksums were computed by hand (Python
//! XOR), each decoded into a spelled-out struct and, where the line is in the layout the
//! encoder writes (u-blox), encoded back to the same bytes.

mod common;

use onesite_nmea::{
    encode_gga, encode_rmc, encode_zda, encode_zda_fields, parse_time_sentence, Date, GgaFields,
    GgaFix, LocalZone, ParseError, RmcFields, RmcFix, SentenceKind, Talker, TimeSentence,
    ZdaFields,
};

const S: u64 = 1_000_000_000;

fn tod(h: u64, m: u64, s: u64, ms: u64) -> u64 {
    ((h * 60 + m) * 60 + s) * S + ms * 1_000_000
}

fn date(y: i32, m: u8, d: u8) -> Date {
    Date::new(y, m, d).unwrap()
}

fn decode(line: &str) -> TimeSentence {
    parse_time_sentence(line).unwrap().unwrap()
}

fn crlf(line: &str) -> String {
    format!("{line}\r\n")
}

fn zda(talker: Talker, time_of_day_ns: u64, d: Date, zone: Option<LocalZone>) -> TimeSentence {
    TimeSentence {
        talker,
        kind: SentenceKind::Zda,
        time_of_day_ns: Some(time_of_day_ns),
        date: Some(d),
        local_zone: zone,
        gga: None,
        rmc: None,
    }
}

const ZERO_ZONE: LocalZone = LocalZone {
    hours: 0,
    minutes: 0,
};

// ---- ZDA ----

/// gpsd `driver_nmea0183.c` example, local zone -1 h.
#[test]
fn zda_gpsd_example_decodes() {
    let line = "$GPZDA,160012.71,11,03,2004,-1,00*7D";
    let expected = zda(
        Talker::GP,
        tod(16, 0, 12, 710),
        date(2004, 3, 11),
        Some(LocalZone {
            hours: -1,
            minutes: 0,
        }),
    );
    assert_eq!(decode(line), expected);
}

/// u-blox protocol specification ZDA example.
#[test]
fn zda_ublox_example_both_ways() {
    let line = "$GPZDA,082710.00,16,09,2002,00,00*64";
    let expected = zda(
        Talker::GP,
        tod(8, 27, 10, 0),
        date(2002, 9, 16),
        Some(ZERO_ZONE),
    );
    assert_eq!(decode(line), expected);
    assert_eq!(encode_zda(date(2002, 9, 16), tod(8, 27, 10, 0)), crlf(line));
}

/// Hand-built: multi-GNSS talker, last second of a year.
#[test]
fn zda_gn_new_year_eve_both_ways() {
    let line = "$GNZDA,235959.00,31,12,2025,00,00*7D";
    let expected = zda(
        Talker::GN,
        tod(23, 59, 59, 0),
        date(2025, 12, 31),
        Some(ZERO_ZONE),
    );
    assert_eq!(decode(line), expected);
    let fields = ZdaFields {
        talker: Talker::GN,
        date: date(2025, 12, 31),
        time_of_day_ns: tod(23, 59, 59, 0),
        local_zone: ZERO_ZONE,
    };
    assert_eq!(encode_zda_fields(&fields), crlf(line));
}

/// u-blox before the time is known: every time field empty.
#[test]
fn zda_empty_fields_decode_to_none() {
    let line = common::line("GPZDA,,,,,00,00");
    let s = decode(line.trim_end());
    assert_eq!(s.time_of_day_ns, None);
    assert_eq!(s.date, None);
    assert!(s.claims_valid_fix());
}

// ---- GGA ----

/// The classic NMEA 0183 GGA example (12:35:19, 48 07.038 N, 11 31.000 E).
#[test]
fn gga_classic_example_decodes() {
    let line = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
    let expected = TimeSentence {
        talker: Talker::GP,
        kind: SentenceKind::Gga,
        time_of_day_ns: Some(tod(12, 35, 19, 0)),
        date: None,
        local_zone: None,
        gga: Some(GgaFix {
            latitude_deg: Some(48.0 + 7.038 / 60.0),
            longitude_deg: Some(11.0 + 31.0 / 60.0),
            quality: 1,
            satellites: Some(8),
            hdop: Some(0.9),
            altitude_m: Some(545.4),
            geoid_separation_m: Some(46.9),
        }),
        rmc: None,
    };
    assert_eq!(decode(line), expected);
}

/// u-blox protocol specification GGA example.
#[test]
fn gga_ublox_example_both_ways() {
    let line = "$GPGGA,092725.00,4717.11399,N,00833.91590,E,1,08,1.01,499.6,M,48.0,M,,*5B";
    let lat = 47.0 + 17.11399 / 60.0;
    let lon = 8.0 + 33.91590 / 60.0;
    let s = decode(line);
    assert_eq!(s.time_of_day_ns, Some(tod(9, 27, 25, 0)));
    let g = s.gga.unwrap();
    assert!((g.latitude_deg.unwrap() - lat).abs() < 1e-12);
    assert!((g.longitude_deg.unwrap() - lon).abs() < 1e-12);
    assert_eq!((g.quality, g.satellites), (1, Some(8)));
    assert_eq!(
        (g.hdop, g.altitude_m, g.geoid_separation_m),
        (Some(1.01), Some(499.6), Some(48.0))
    );
    let fields = GgaFields {
        talker: Talker::GP,
        time_of_day_ns: tod(9, 27, 25, 0),
        latitude_deg: lat,
        longitude_deg: lon,
        quality: 1,
        satellites: 8,
        hdop: 1.01,
        altitude_m: 499.6,
        geoid_separation_m: 48.0,
    };
    assert_eq!(encode_gga(&fields), crlf(line));
}

/// Hand-built: southern and western hemispheres, DGPS, at midnight.
#[test]
fn gga_south_west_both_ways() {
    let line = "$GNGGA,000000.00,3351.94872,S,15112.56120,W,2,12,0.78,58.3,M,22.1,M,,*7F";
    let lat = -(33.0 + 51.94872 / 60.0);
    let lon = -(151.0 + 12.56120 / 60.0);
    let s = decode(line);
    assert_eq!(
        (s.talker, s.kind, s.time_of_day_ns),
        (Talker::GN, SentenceKind::Gga, Some(0))
    );
    let g = s.gga.unwrap();
    assert!((g.latitude_deg.unwrap() - lat).abs() < 1e-12);
    assert!((g.longitude_deg.unwrap() - lon).abs() < 1e-12);
    assert_eq!((g.quality, g.satellites, g.hdop), (2, Some(12), Some(0.78)));
    let fields = GgaFields {
        talker: Talker::GN,
        time_of_day_ns: 0,
        latitude_deg: lat,
        longitude_deg: lon,
        quality: 2,
        satellites: 12,
        hdop: 0.78,
        altitude_m: 58.3,
        geoid_separation_m: 22.1,
    };
    assert_eq!(encode_gga(&fields), crlf(line));
}

/// u-blox without a fix: position and altitude empty, quality 0.
#[test]
fn gga_no_fix_decodes() {
    let line = "$GPGGA,235959.00,,,,,0,00,99.99,,,,,,*67";
    let expected = TimeSentence {
        talker: Talker::GP,
        kind: SentenceKind::Gga,
        time_of_day_ns: Some(tod(23, 59, 59, 0)),
        date: None,
        local_zone: None,
        gga: Some(GgaFix {
            latitude_deg: None,
            longitude_deg: None,
            quality: 0,
            satellites: Some(0),
            hdop: Some(99.99),
            altitude_m: None,
            geoid_separation_m: None,
        }),
        rmc: None,
    };
    let s = decode(line);
    assert_eq!(s, expected);
    assert!(!s.claims_valid_fix());
}

// ---- RMC ----

/// The classic NMEA 0183 RMC example (23 March 1994).
#[test]
fn rmc_classic_example_decodes() {
    let line = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
    let expected = TimeSentence {
        talker: Talker::GP,
        kind: SentenceKind::Rmc,
        time_of_day_ns: Some(tod(12, 35, 19, 0)),
        date: Some(date(1994, 3, 23)),
        local_zone: None,
        gga: None,
        rmc: Some(RmcFix {
            valid: true,
            latitude_deg: Some(48.0 + 7.038 / 60.0),
            longitude_deg: Some(11.0 + 31.0 / 60.0),
            speed_knots: Some(22.4),
            course_deg: Some(84.4),
        }),
    };
    assert_eq!(decode(line), expected);
}

/// u-blox protocol specification RMC example (9 December 2002).
#[test]
fn rmc_ublox_example_both_ways() {
    let line = "$GPRMC,083559.00,A,4717.11437,N,00833.91522,E,0.004,77.52,091202,,,A*57";
    let lat = 47.0 + 17.11437 / 60.0;
    let lon = 8.0 + 33.91522 / 60.0;
    let s = decode(line);
    assert_eq!(s.time_of_day_ns, Some(tod(8, 35, 59, 0)));
    assert_eq!(s.date, Some(date(2002, 12, 9)));
    let r = s.rmc.unwrap();
    assert!(r.valid);
    assert!((r.latitude_deg.unwrap() - lat).abs() < 1e-12);
    assert!((r.longitude_deg.unwrap() - lon).abs() < 1e-12);
    assert_eq!((r.speed_knots, r.course_deg), (Some(0.004), Some(77.52)));
    let fields = RmcFields {
        talker: Talker::GP,
        time_of_day_ns: tod(8, 35, 59, 0),
        date: date(2002, 12, 9),
        valid: true,
        latitude_deg: lat,
        longitude_deg: lon,
        speed_knots: 0.004,
        course_deg: Some(77.52),
    };
    assert_eq!(encode_rmc(&fields), crlf(line));
}

/// Hand-built: no fix yet (status V, mode N), empty position.
#[test]
fn rmc_no_fix_both_ways() {
    let line = "$GNRMC,235959.00,V,,,,,,,311225,,,N*64";
    let expected = TimeSentence {
        talker: Talker::GN,
        kind: SentenceKind::Rmc,
        time_of_day_ns: Some(tod(23, 59, 59, 0)),
        date: Some(date(2025, 12, 31)),
        local_zone: None,
        gga: None,
        rmc: Some(RmcFix {
            valid: false,
            latitude_deg: None,
            longitude_deg: None,
            speed_knots: None,
            course_deg: None,
        }),
    };
    let s = decode(line);
    assert_eq!(s, expected);
    assert!(!s.claims_valid_fix());
    let fields = RmcFields {
        talker: Talker::GN,
        time_of_day_ns: tod(23, 59, 59, 0),
        date: date(2025, 12, 31),
        valid: false,
        latitude_deg: f64::NAN,
        longitude_deg: f64::NAN,
        speed_knots: f64::NAN,
        course_deg: None,
    };
    assert_eq!(encode_rmc(&fields), crlf(line));
}

/// Hand-built: southern/western fix, no course, first day of 2026.
#[test]
fn rmc_south_west_without_course_both_ways() {
    let line = "$GNRMC,000000.00,A,3351.94872,S,15112.56120,W,12.345,,010126,,,A*56";
    let lat = -(33.0 + 51.94872 / 60.0);
    let lon = -(151.0 + 12.56120 / 60.0);
    let s = decode(line);
    assert_eq!(s.date, Some(date(2026, 1, 1)));
    let r = s.rmc.unwrap();
    assert_eq!((r.speed_knots, r.course_deg), (Some(12.345), None));
    let fields = RmcFields {
        talker: Talker::GN,
        time_of_day_ns: 0,
        date: date(2026, 1, 1),
        valid: true,
        latitude_deg: lat,
        longitude_deg: lon,
        speed_knots: 12.345,
        course_deg: None,
    };
    assert_eq!(encode_rmc(&fields), crlf(line));
}

// ---- other sentences and malformed cases, one exact error each ----

#[test]
fn other_sentences_are_not_time_sentences() {
    for body in [
        "GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00",
        "PUBX,00,081350.00,4717.113210,N,00833.915187,E,546.589,G3,2.1,2.0,0.007,77.52,0.007,,0.92,1.19,0.77,9,0,0",
        "GPZDAX,1",
        "GPZD",
    ] {
        let l = common::line(body);
        assert_eq!(parse_time_sentence(l.trim_end()), Ok(None), "{body}");
    }
    let ais = common::line("!AIVDM,1,1,,A,13aEOK?P00PD2wVMdLDRhgvL289?,0");
    assert_eq!(parse_time_sentence(ais.trim_end()), Ok(None));
}

#[test]
fn zda_nonexistent_date_is_invalid_date() {
    let l = common::line("GPZDA,120000.00,30,02,2024,00,00");
    assert_eq!(
        parse_time_sentence(l.trim_end()),
        Err(ParseError::InvalidDate {
            kind: SentenceKind::Zda,
            year: 2024,
            month: 2,
            day: 30
        })
    );
}

#[test]
fn zda_partly_empty_date_is_partial_date() {
    let l = common::line("GPZDA,120000.00,,02,2024,00,00");
    assert_eq!(
        parse_time_sentence(l.trim_end()),
        Err(ParseError::PartialDate {
            day: None,
            month: Some(2),
            year: Some(2024)
        })
    );
}

#[test]
fn malformed_time_field_is_malformed() {
    let l = common::line("GPGGA,12a519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
    assert!(matches!(
        parse_time_sentence(l.trim_end()),
        Err(ParseError::Malformed {
            kind: SentenceKind::Gga,
            ..
        })
    ));
}

/// The nmea crate reads the seconds as a float: `nan`, `inf` or an exponent in the time field
/// would pass its range check (NaN compares false) and be taken as a whole minute.
#[test]
fn non_numeric_seconds_in_the_time_field_are_malformed() {
    for (body, kind) in [
        ("GPZDA,1234nan,17,12,2026,00,00", SentenceKind::Zda),
        ("GPZDA,1234inf,17,12,2026,00,00", SentenceKind::Zda),
        (
            "GPGGA,1234e1,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            SentenceKind::Gga,
        ),
        (
            "GPRMC,12345.5,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
            SentenceKind::Rmc,
        ),
        ("GPZDA,123456.,17,12,2026,00,00", SentenceKind::Zda),
    ] {
        let l = common::line(body);
        match parse_time_sentence(l.trim_end()) {
            Err(ParseError::Malformed { kind: k, detail }) => {
                assert_eq!(k, kind, "{body}");
                assert!(detail.contains("time field"), "{body}: {detail}");
            }
            other => panic!("{body}: {other:?}"),
        }
    }
    // Whole seconds and long fractions are times.
    for body in [
        "GPZDA,123456,17,12,2026,00,00",
        "GPZDA,123456.1234,17,12,2026,00,00",
    ] {
        let l = common::line(body);
        assert!(parse_time_sentence(l.trim_end()).is_ok(), "{body}");
    }
}

/// Pinned limitation of nmea 0.7: a leap second (`60` seconds) is rejected.
#[test]
fn leap_second_is_rejected_by_the_nmea_crate() {
    let l = common::line("GPZDA,235960.00,31,12,2016,00,00");
    assert!(matches!(
        parse_time_sentence(l.trim_end()),
        Err(ParseError::Malformed {
            kind: SentenceKind::Zda,
            ..
        })
    ));
}

#[test]
fn wrong_checksum_without_the_framer_is_malformed() {
    assert!(matches!(
        parse_time_sentence("$GPZDA,082710.00,16,09,2002,00,00*65"),
        Err(ParseError::Malformed {
            kind: SentenceKind::Zda,
            ..
        })
    ));
}

#[test]
fn test_side_writer_agrees_with_golden_lines() {
    assert_eq!(
        common::line("GPZDA,082710.00,16,09,2002,00,00"),
        crlf("$GPZDA,082710.00,16,09,2002,00,00*64")
    );
}
