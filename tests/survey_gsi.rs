//! Leica GSI-8 and GSI-16 observations: a test-side encoder writes blocks with every angle
//! unit digit (2 gon, 3 deg, 4 DDD.MMSSS, 5 mil) and every length unit digit (0, 1, 6, 7, 8),
//! the parser must give the values back to half the last digit; any text gives rows or an
//! error, never a panic.

use std::path::Path;

use onesite::survey_io::{is_gsi, parse_gsi};
use onesite_core::survey::Distance;
use proptest::prelude::*;

const FOOT_M: f64 = 0.3048;

/// Data integer and half its resolution (deg) for an angle in `unit`.
fn encode_angle(deg: f64, unit: u8) -> (u64, f64) {
    match unit {
        2 => ((deg / 0.9 * 1e5).round() as u64, 0.5e-5 * 0.9),
        3 => ((deg * 1e5).round() as u64, 0.5e-5),
        4 => {
            let tenths = (deg * 36_000.0).round() as u64; // 0.1 arcsec
            let (d, rest) = (tenths / 36_000, tenths % 36_000);
            (
                d * 100_000 + (rest / 600) * 1000 + rest % 600,
                0.05 / 3600.0,
            )
        }
        5 => (
            (deg / 360.0 * 6400.0 * 1e4).round() as u64,
            0.5e-4 * 360.0 / 6400.0,
        ),
        _ => unreachable!(),
    }
}

/// Data integer and half its resolution (m) for a length in `unit`.
fn encode_length(m: f64, unit: u8) -> (u64, f64) {
    let (scale, per_m) = match unit {
        0 => (1e3, 1.0),
        1 => (1e3, 1.0 / FOOT_M),
        6 => (1e4, 1.0),
        7 => (1e4, 1.0 / FOOT_M),
        8 => (1e5, 1.0),
        _ => unreachable!(),
    };
    ((m * per_m * scale).round() as u64, 0.5 / scale / per_m)
}

fn word(wi: u8, unit: u8, value: u64, gsi16: bool) -> String {
    let width = if gsi16 { 16 } else { 8 };
    format!(
        "{wi:02}..{}{unit}+{value:0width$} ",
        if wi == 21 || wi == 22 { "3" } else { "0" }
    )
}

fn block(id: &str, n: u32, words: &[String], gsi16: bool) -> String {
    let width = if gsi16 { 16 } else { 8 };
    let mut s = if gsi16 {
        "*".to_string()
    } else {
        String::new()
    };
    s.push_str(&format!("11{n:04}+{id:0>width$} "));
    for w in words {
        s.push_str(w);
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn every_unit_digit_round_trips(
        hz in 0.0f64..359.9999, zen in 0.0f64..180.0, slant in 0.0f64..900.0,
        ht in 0.0f64..3.0, au in prop::sample::select(vec![2u8, 3, 4, 5]),
        vu in prop::sample::select(vec![2u8, 3, 4, 5]),
        lu in prop::sample::select(vec![0u8, 1, 6, 7, 8]),
        ru in prop::sample::select(vec![0u8, 1, 6, 7, 8]),
        gsi16: bool, id in "[A-Z][A-Z0-9]{0,6}", horizontal: bool,
    ) {
        let (h, h_tol) = encode_angle(hz, au);
        let (v, v_tol) = encode_angle(zen, vu);
        let (d, d_tol) = encode_length(slant, lu);
        let (r, r_tol) = encode_length(ht, ru);
        let dist_wi = if horizontal { 32 } else { 31 };
        let text = block(&id, 7, &[word(21, au, h, gsi16), word(22, vu, v, gsi16),
            word(dist_wi, lu, d, gsi16), word(87, ru, r, gsi16)], gsi16) + "\r\n";
        prop_assert!(is_gsi(&text, Path::new("x.txt")));
        let rows = parse_gsi(&text, Path::new("t.gsi")).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(rows.len(), 1);
        let o = &rows[0].observation;
        prop_assert_eq!(&rows[0].id, &id);
        prop_assert_eq!(rows[0].line, 1);
        prop_assert!((o.hz_deg() - hz).abs() <= h_tol + 1e-9, "{} vs {hz}", o.hz_deg());
        prop_assert!((o.zenith_deg() - zen).abs() <= v_tol + 1e-9, "{} vs {zen}", o.zenith_deg());
        let got = match o.distance {
            Distance::SlantM(s) => { prop_assert!(!horizontal); s }
            Distance::HorizontalM(s) => { prop_assert!(horizontal); s }
        };
        prop_assert!((got - slant).abs() <= d_tol + 1e-9, "{got} vs {slant}");
        prop_assert!((o.target_height_m - ht).abs() <= r_tol + 1e-9);
    }

    #[test]
    fn any_text_gives_rows_or_an_error(text in "(\\*?[0-9]{2}[0-9. ]{4}[+-][0-9A-Z ]{0,20} ?){0,6}(\n|\r\n)?") {
        let _ = parse_gsi(&text, Path::new("t.gsi"));
    }

    #[test]
    fn any_bytes_give_rows_or_an_error(text in "\\PC{0,200}") {
        let _ = parse_gsi(&text, Path::new("t.gsi"));
    }
}

#[test]
fn known_blocks_by_hand() {
    // GSI-8: Hz 123.45678 gon, V 98.76543 gon, slope 12.3456 m (unit 6), reflector 1.5 m.
    let text = "110012+00000H66 21.322+12345678 22.322+09876543 31..06+00123456 87..10+00001500 \n\
                410013+00000013 42....+000TREES \n\
                *110013+000000000000P100 21.324+0000000012345120 22.324+0000000009000000 31..08+0000000001234567 \n";
    let rows = parse_gsi(text, Path::new("t.gsi")).unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0].id, "H66");
    assert!((rows[0].observation.hz_deg() - 123.45678 * 0.9).abs() < 1e-12);
    assert!((rows[0].observation.zenith_deg() - 98.76543 * 0.9).abs() < 1e-12);
    assert!((rows[0].observation.slant_m() - 12.3456).abs() < 1e-12);
    assert!((rows[0].observation.target_height_m - 1.5).abs() < 1e-12);
    // The code block (41, 42) is skipped; the GSI-16 block is line 3, DDD.MMSSS 123 45 12.0.
    assert_eq!((rows[1].id.as_str(), rows[1].line), ("P100", 3));
    assert!((rows[1].observation.hz_deg() - (123.0 + 45.0 / 60.0 + 12.0 / 3600.0)).abs() < 1e-12);
    assert!((rows[1].observation.zenith_deg() - 90.0).abs() < 1e-12);
    assert!((rows[1].observation.slant_m() - 12.34567).abs() < 1e-12);
    assert_eq!(rows[1].observation.target_height_m, 0.0);
    // Refused: a word index twice, 61 minutes, a short word.
    let e = parse_gsi(
        "110001+000000T1 21.323+01000000 21.323+01000000 31..00+00005000\n",
        Path::new("t.gsi"),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.gsi:1: word 3 `21.323+01000000`: word index 21 given twice in the block"
    );
    let e = parse_gsi(
        "110001+000000T1 21.324+01061000 22.323+09000000 31..00+00005000\n",
        Path::new("t.gsi"),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("word 2 `21.324+01061000`: sexagesimal DDD.MMSSS with 61 minutes"),
        "{e}"
    );
    let e = parse_gsi("110001+000000T1 21.323+0100 \n", Path::new("t.gsi")).unwrap_err();
    assert_eq!(e.to_string(), "t.gsi:1: word 2 `21.323+0100`: 12 characters where words are 16 (8 data characters and a blank)");
    assert!(!is_gsi(
        "id,hz_deg,zenith_deg,slant_m\n",
        Path::new("o.csv")
    ));
}
