//! `capture`: every stream decodes with zero rejected frames, the survey reduces back to the
//! targets within the noise, the truth file parses, and one seed gives identical bytes.

use bytes::BytesMut;
use onesite_core::geodesy::{Ecef, Geodetic};
use onesite_core::survey::{Observation, Orientation, Setup, SetupSpec};
use onesite_poslv::{Frame, Framer, Group};
use onesite_rxp::{Measurement, RxpReader};
use onesite_sim::capture::{capture, Capture};
use onesite_sim::scenario::FieldOfView;
use onesite_sim::truth::Truth;
use onesite_sim::Scenario;

fn small() -> Scenario {
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    let mut sc = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    sc.scanner.frame_scan = FieldOfView {
        theta_min_deg: 60.0,
        theta_max_deg: 100.0,
        theta_step_deg: 0.4,
        phi_min_deg: 0.0,
        phi_max_deg: 360.0,
        phi_step_deg: 0.8,
    };
    sc
}

fn run() -> Capture {
    capture(&small(), 3).unwrap()
}

#[test]
fn pos_bin_decodes_with_zero_rejects() {
    let c = run();
    let mut f = Framer::new();
    let mut buf = BytesMut::from(&c.pos_bin[..]);
    let mut counts = std::collections::BTreeMap::new();
    let mut last_status = None;
    while let Some(frame) = f.decode(&mut buf).unwrap() {
        if let Frame::Group(g) = &frame {
            *counts.entry(g.group.id().0).or_insert(0u32) += 1;
            if let Group::NavSolution(n) = &g.group {
                last_status = n.alignment_status;
            }
        }
    }
    assert!(buf.is_empty());
    assert_eq!(f.stats().rejected.total(), 0, "{:?}", f.stats());
    assert_eq!(f.stats().bytes_discarded, 0);
    let dur =
        c.truth.capture.as_ref().unwrap().end_sow_s - c.truth.capture.as_ref().unwrap().start_sow_s;
    let g1 = f64::from(counts[&1]);
    assert!(
        (g1 - dur * 100.0).abs() <= 1.0,
        "group 1 count {g1} over {dur} s"
    );
    for id in [2, 3, 7, 10] {
        assert!(counts[&id] >= dur as u32 - 1, "group {id}: {:?}", counts);
    }
    assert_eq!(last_status, Some(0), "aligned at the calibration stop");
}

#[test]
fn scan_rxp_decodes_with_zero_rejects_and_all_shots() {
    let c = run();
    let mut r = RxpReader::new();
    let mut buf = BytesMut::from(&c.scan_rxp[..]);
    let mut frames = (0, 0);
    let mut pps = 0;
    while let Some(m) = r.decode_eof(&mut buf).unwrap() {
        match m {
            Measurement::FrameStart(_) => frames.0 += 1,
            Measurement::FrameStop => frames.1 += 1,
            Measurement::Pps(_) => pps += 1,
            _ => {}
        }
    }
    assert_eq!(r.framer().stats().garbage_bytes, 0);
    assert_eq!(r.decode_errors(), 0);
    let cap = c.truth.capture.as_ref().unwrap();
    assert_eq!(r.assembler().stats().shots, cap.shots);
    assert_eq!(r.assembler().stats().echoes, cap.echoes);
    assert_eq!(frames, (1, 1));
    assert!(pps >= 4, "two PPS pairs before the scan at least");
}

#[test]
fn nmea_log_parses_and_pps_is_once_a_second() {
    let c = run();
    let mut f = onesite_nmea::NmeaFramer::new();
    let mut buf = BytesMut::from(&c.nmea_log[..]);
    let mut n = 0;
    while let Some(line) = f.decode(&mut buf).unwrap() {
        onesite_nmea::parse_time_sentence(line.as_str())
            .unwrap()
            .expect("a time sentence");
        n += 1;
    }
    assert!(n >= 3);
    assert_eq!(n % 3, 0, "ZDA, GGA, RMC per second");
    let edges: Vec<i64> = c
        .pps_csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for w in edges.windows(2) {
        assert_eq!(w[1] - w[0], 1_000_000_000);
    }
    assert_eq!(edges[0] % 1_000_000_000, 0, "edges on whole GPS seconds");
}

#[test]
fn survey_reduces_to_the_true_targets_within_noise() {
    let c = run();
    let station: toml::Value = toml::from_str(&c.station_toml).unwrap();
    let s = &station["setup"][0];
    let st = &s["station"];
    let spec = SetupSpec {
        name: "A".into(),
        station: Geodetic::from_deg(
            st["lat_deg"].as_float().unwrap(),
            st["lon_deg"].as_float().unwrap(),
            st["h_m"].as_float().unwrap(),
        ),
        instrument_height_m: s["instrument_height_m"].as_float().unwrap(),
        orientation: Orientation::BacksightAzimuth {
            azimuth_rad: s["backsight_azimuth_deg"].as_float().unwrap().to_radians(),
        },
        backsight_hz_rad: 0.0,
        deflection: None,
    };
    let setup = Setup::new(spec).unwrap();
    let truth: Vec<(String, [f64; 3])> = c
        .targets_ecef_csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                [
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                    f[3].parse().unwrap(),
                ],
            )
        })
        .collect();
    let mut n = 0;
    for l in c
        .observations_csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("id"))
    {
        let f: Vec<&str> = l.split(',').collect();
        let o = Observation::from_deg_slant(
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
            0.0,
        );
        let e = setup.reduce(&o).unwrap();
        let t = truth.iter().find(|t| t.0 == f[0]).unwrap().1;
        let d = (e.0 - Ecef::new(t[0], t[1], t[2]).0).norm();
        // 1 mm + 1.5 ppm distance and 1" angles at ~15 m: well under 5 mm
        assert!(d < 0.005, "{}: {d} m", f[0]);
        n += 1;
    }
    assert_eq!(n, truth.len());
}

#[test]
fn truth_parses_and_one_seed_gives_identical_bytes() {
    let a = run();
    let b = run();
    assert_eq!(a.pos_bin, b.pos_bin);
    assert_eq!(a.scan_rxp, b.scan_rxp);
    assert_eq!(a.nmea_log, b.nmea_log);
    assert_eq!(a.observations_csv, b.observations_csv);
    let text = a.truth.to_toml();
    let back: Truth = toml::from_str(&text).unwrap();
    assert_eq!(back.mounting.boresight_deg, small().mounting.boresight_deg);
    assert_eq!(back.targets.len(), 11);
    let other = capture(&small(), 4).unwrap();
    assert_ne!(a.scan_rxp, other.scan_rxp);
    assert_ne!(a.pos_bin, other.pos_bin);
}
