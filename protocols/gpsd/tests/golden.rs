//! Golden vectors both ways. The wire lines follow the examples of gpsd_json(5) (the source
//! named in `../shared/reference/gpsd.md`) and the lines gpsd 3.22 itself sent on the
//! simulator's NMEA pseudo-terminal (`REAL_GPSD_3_22`, captured by the end-to-end test's setup).
//! Numbers are written in their shortest form, so encoding gives the same text back.

use onesite_gpsd::{
    decode_report, encode_report, Device, Devices, FixMode, Report, TimePair, Tpv, Version, Watch,
};
use rstest::rstest;

fn tpv_example() -> Tpv {
    Tpv {
        device: Some("/dev/pts/1".into()),
        mode: FixMode::ThreeD,
        time_unix_ns: Some(1_118_226_888_283_000_000),
        ept: Some(0.005),
        lat: Some(46.498293369),
        lon: Some(7.567411672),
        alt: Some(1343.127),
        epx: Some(10.5),
        epy: Some(12.25),
        epv: Some(32.321),
        track: Some(10.3788),
        speed: Some(0.091),
        climb: Some(-0.085),
        ..Tpv::default()
    }
}

fn pps_example() -> TimePair {
    TimePair {
        device: Some("/dev/ttyS0".into()),
        real_sec: 1_330_212_592,
        real_nsec: 0,
        clock_sec: 1_330_212_592,
        clock_nsec: 92_385,
        precision: Some(-20),
        ..TimePair::default()
    }
}

#[rstest]
#[case::version(
    r#"{"class":"VERSION","release":"3.22","rev":"3.22","proto_major":3,"proto_minor":14}"#,
    Report::Version(Version { release: "3.22".into(), rev: Some("3.22".into()), proto_major: 3, proto_minor: 14 })
)]
#[case::tpv(
    r#"{"class":"TPV","device":"/dev/pts/1","mode":3,"time":"2005-06-08T10:34:48.283Z","ept":0.005,"lat":46.498293369,"lon":7.567411672,"alt":1343.127,"epx":10.5,"epy":12.25,"epv":32.321,"track":10.3788,"speed":0.091,"climb":-0.085}"#,
    Report::Tpv(tpv_example())
)]
#[case::pps(
    r#"{"class":"PPS","device":"/dev/ttyS0","real_sec":1330212592,"real_nsec":0,"clock_sec":1330212592,"clock_nsec":92385,"precision":-20}"#,
    Report::Pps(pps_example())
)]
#[case::toff(
    r#"{"class":"TOFF","device":"/dev/ttyS0","real_sec":1330212592,"real_nsec":0,"clock_sec":1330212592,"clock_nsec":142835000,"precision":-1}"#,
    Report::Toff(TimePair { clock_nsec: 142_835_000, precision: Some(-1), ..pps_example() })
)]
#[case::watch(
    r#"{"class":"WATCH","enable":true,"json":true,"nmea":false,"raw":0,"scaled":false,"timing":false,"split24":false,"pps":true}"#,
    Report::Watch(Watch { enable: Some(true), json: Some(true), nmea: Some(false), raw: Some(0), scaled: Some(false), timing: Some(false), split24: Some(false), pps: Some(true), device: None })
)]
#[case::devices(
    r#"{"class":"DEVICES","devices":[{"class":"DEVICE","path":"/dev/pts/3","driver":"NMEA0183","activated":"2026-12-17T01:30:00.000Z","flags":1,"native":0,"bps":9600,"parity":"N","stopbits":1,"cycle":1.0}]}"#,
    Report::Devices(Devices { devices: vec![Device { path: Some("/dev/pts/3".into()), driver: Some("NMEA0183".into()), activated: Some("2026-12-17T01:30:00.000Z".into()), flags: Some(1), native: Some(0), bps: Some(9600), parity: Some("N".into()), stopbits: Some(1), cycle: Some(1.0) }] })
)]
#[case::error(
    r#"{"class":"ERROR","message":"Unrecognized request 'FOO'"}"#,
    Report::Error(onesite_gpsd::GpsdError { message: "Unrecognized request 'FOO'".into() })
)]
fn decodes_and_encodes(#[case] wire: &str, #[case] report: Report) {
    assert_eq!(decode_report(wire.as_bytes()).unwrap(), report);
    assert_eq!(encode_report(&report), format!("{wire}\r\n"));
}

#[test]
fn tpv_with_hae_msl_and_leap_seconds_as_gpsd_3_20_sends() {
    let wire = r#"{"class":"TPV","device":"/dev/ttyACM0","status":2,"mode":3,"time":"2020-03-13T00:36:02.000Z","leapseconds":18,"ept":0.005,"lat":40.0,"lon":-105.25,"altHAE":1604.5,"altMSL":1625.25,"alt":1625.25,"epx":2.5,"epy":3.0,"epv":9.5,"track":279.5,"magtrack":288.25,"magvar":8.5,"speed":0.0,"climb":0.0,"eps":0.5,"epc":19.0,"geoidSep":-21.0,"eph":4.0,"sep":10.5}"#;
    let Report::Tpv(t) = decode_report(wire.as_bytes()).unwrap() else {
        panic!("not a TPV")
    };
    assert_eq!(t.leapseconds, Some(18));
    assert_eq!(t.alt_hae_m, Some(1604.5));
    assert_eq!(t.alt_msl_m, Some(1625.25));
    assert_eq!(t.time_unix_ns, Some(1_584_059_762_000_000_000));
    assert_eq!(t.eph, Some(4.0));
}

#[test]
fn unknown_classes_and_members_are_kept_not_refused() {
    let sky = r#"{"class":"SKY","device":"/dev/pts/1","satellites":[{"PRN":5,"el":31,"az":86,"ss":45,"used":true}]}"#;
    assert_eq!(
        decode_report(sky.as_bytes()).unwrap(),
        Report::Other {
            class: "SKY".into()
        }
    );
    let pps_plus = r#"{"class":"PPS","device":"/dev/pps0","real_sec":1,"real_nsec":0,"clock_sec":1,"clock_nsec":5,"precision":-20,"shm":"NTP2","qErr":-1234,"future":[1,2]}"#;
    let Report::Pps(p) = decode_report(pps_plus.as_bytes()).unwrap() else {
        panic!("not a PPS")
    };
    assert_eq!((p.shm.as_deref(), p.q_err_ps), (Some("NTP2"), Some(-1234)));
}

#[rstest]
#[case::not_json(r#"{"class":"TPV","mode":3"#, "not a JSON object")]
#[case::array(r#"[1,2]"#, "not a JSON object")]
#[case::no_class(r#"{"mode":3}"#, "no \"class\"")]
#[case::bad_mode(r#"{"class":"TPV","mode":7}"#, "mode 7 is not 0 to 3")]
#[case::bad_time(r#"{"class":"TPV","mode":3,"time":"noon"}"#, "not an ISO 8601")]
#[case::pps_nsec(
    r#"{"class":"PPS","real_sec":1,"real_nsec":1000000000,"clock_sec":1,"clock_nsec":0}"#,
    "real_nsec is 1000000000"
)]
#[case::pps_missing(r#"{"class":"PPS","real_sec":1}"#, "PPS report refused")]
#[case::duplicate_member(r#"{"class":"TPV","mode":2,"mode":3}"#, "member \"mode\" twice")]
#[case::duplicate_class(r#"{"class":"TPV","class":"PPS","mode":3}"#, "member \"class\" twice")]
#[case::huge_seconds(
    r#"{"class":"PPS","real_sec":1e300,"real_nsec":0,"clock_sec":1,"clock_nsec":0}"#,
    "PPS report refused"
)]
#[case::seconds_beyond_i64(
    r#"{"class":"PPS","real_sec":9223372036854775808,"real_nsec":0,"clock_sec":1,"clock_nsec":0}"#,
    "PPS report refused"
)]
#[case::nan_is_not_json(r#"{"class":"TPV","mode":3,"lat":NaN}"#, "not a JSON object")]
fn refusals_say_what_is_wrong(#[case] wire: &str, #[case] expected: &str) {
    let err = decode_report(wire.as_bytes()).unwrap_err();
    assert!(err.to_string().contains(expected), "{err}");
}

/// What gpsd 3.22 (Debian 12) sent on a pseudo-terminal fed with ZDA, GGA and RMC, after
/// `?WATCH={"enable":true,"json":true};` (captured 2026-12-17).
const REAL_GPSD_3_22: [&str; 5] = [
    r#"{"class":"VERSION","release":"3.22","rev":"3.22","proto_major":3,"proto_minor":14}"#,
    r#"{"class":"DEVICES","devices":[{"class":"DEVICE","path":"/dev/pts/0","activated":"2026-12-17T02:23:07.567Z","native":0,"bps":38400,"parity":"N","stopbits":1,"cycle":1.00}]}"#,
    r#"{"class":"WATCH","enable":true,"json":true,"nmea":false,"raw":0,"scaled":false,"timing":false,"split24":false,"pps":false}"#,
    r#"{"class":"DEVICE","path":"/dev/pts/0","driver":"NMEA0183","activated":"2026-12-17T02:23:08.565Z","native":0,"bps":38400,"parity":"N","stopbits":1,"cycle":1.00}"#,
    r#"{"class":"TPV","device":"/dev/pts/0","status":3,"mode":3,"time":"2026-12-17T02:23:09.000Z","ept":0.005,"lat":48.210033000,"lon":16.363449000,"altHAE":210.0000,"altMSL":165.0000,"alt":165.0000,"magvar":4.5,"speed":0.000,"climb":0.000,"geoidSep":45.000,"eph":15.200}"#,
];

#[test]
fn what_real_gpsd_3_22_sends_decodes() {
    let r: Vec<Report> = REAL_GPSD_3_22
        .iter()
        .map(|l| decode_report(l.as_bytes()).unwrap())
        .collect();
    let Report::Version(v) = &r[0] else {
        panic!("{:?}", r[0])
    };
    assert_eq!((v.release.as_str(), v.proto_major), ("3.22", 3));
    let Report::Devices(d) = &r[1] else {
        panic!("{:?}", r[1])
    };
    assert_eq!(d.devices[0].path.as_deref(), Some("/dev/pts/0"));
    assert_eq!(d.devices[0].cycle, Some(1.0));
    let Report::Watch(w) = &r[2] else {
        panic!("{:?}", r[2])
    };
    assert_eq!((w.enable, w.pps), (Some(true), Some(false)));
    let Report::Device(d) = &r[3] else {
        panic!("{:?}", r[3])
    };
    assert_eq!(d.driver.as_deref(), Some("NMEA0183"));
    let Report::Tpv(t) = &r[4] else {
        panic!("{:?}", r[4])
    };
    assert_eq!(t.mode, FixMode::ThreeD);
    assert_eq!(t.time_unix_ns, Some(1_797_474_189_000_000_000));
    assert_eq!((t.lat, t.lon), (Some(48.210033), Some(16.363449)));
    assert_eq!(
        (t.alt_hae_m, t.alt_msl_m, t.eph),
        (Some(210.0), Some(165.0), Some(15.2))
    );
}

#[test]
fn non_utf8_bytes_inside_a_line_are_refused() {
    // A Latin-1 byte inside a string, and one outside any string.
    for line in [
        &b"{\"class\":\"ERROR\",\"message\":\"d\xe9p\xf4t\"}"[..],
        &b"{\"class\":\"TPV\",\"mode\":3\xff}"[..],
    ] {
        let err = decode_report(line).unwrap_err();
        assert!(err.to_string().contains("not a JSON object"), "{err}");
    }
}

#[test]
fn pps_seconds_whose_nanoseconds_overflow_give_no_time() {
    let wire = r#"{"class":"PPS","real_sec":9223372036854775807,"real_nsec":0,"clock_sec":-9223372036854775808,"clock_nsec":5}"#;
    let Report::Pps(p) = decode_report(wire.as_bytes()).unwrap() else {
        panic!("not a PPS")
    };
    assert_eq!((p.real_unix_ns(), p.clock_unix_ns()), (None, None));
}
