//! Property tests: requests and replies produced by an independent, test-side writer (its own
//! number formatting and spacing, not the crate's encoder) must decode to the value they were
//! written from, in any chunking; arbitrary bytes never panic and never pile up.

use bytes::BytesMut;
use onesite_vzctl::{
    ClientCodec, GpsSequence, NmeaFormat, PpsEdge, Property, RectFov, Reply, Request, ServerCodec,
    Setting, MAX_LINE_LEN,
};
use proptest::prelude::*;

/// Test-side decimal: `m` thousandths written with three decimals ("-12.050").
fn milli_text(m: i32) -> String {
    let sign = if m < 0 { "-" } else { "" };
    let a = m.unsigned_abs();
    format!("{sign}{}.{:03}", a / 1000, a % 1000)
}

fn milli(m: i32) -> f64 {
    f64::from(m) / 1000.0
}

fn sep(spaces: bool) -> &'static str {
    if spaces {
        ", "
    } else {
        ","
    }
}

fn ident_text() -> impl Strategy<Value = String> {
    "[A-Za-z0-9 /_.-]{0,24}"
}

/// (typed request, line as an independent writer would send it)
fn request_and_line() -> impl Strategy<Value = (Request, String)> {
    let angle = -400_000i32..400_000;
    prop_oneof![
        Just((Request::MeasAbort, "MEAS_ABORT()".to_string())),
        Just((Request::MeasStart, "MEAS_START( )".to_string())),
        Just((Request::MeasStop, "MEAS_STOP()".to_string())),
        any::<bool>().prop_map(|w| (
            Request::MeasBusy { wait: w },
            format!("MEAS_BUSY({})", u8::from(w))
        )),
        any::<u32>().prop_map(|n| (
            Request::MeasSetProg { program: n },
            format!("MEAS_SET_PROG({n})")
        )),
        (proptest::collection::vec(angle.clone(), 6), any::<bool>()).prop_map(|(a, sp)| {
            let fov = RectFov {
                theta_min_deg: milli(a[0]),
                theta_max_deg: milli(a[1]),
                theta_incr_deg: milli(a[2]),
                phi_min_deg: milli(a[3]),
                phi_max_deg: milli(a[4]),
                phi_incr_deg: milli(a[5]),
            };
            let args: Vec<String> = a.iter().map(|&m| milli_text(m)).collect();
            (
                Request::ScnSetRectFov(fov),
                format!("SCN_SET_RECT_FOV({})", args.join(sep(sp))),
            )
        }),
        (proptest::collection::vec(angle.clone(), 6), any::<u32>()).prop_map(|(a, n)| {
            let fov = RectFov {
                theta_min_deg: milli(a[0]),
                theta_max_deg: milli(a[1]),
                theta_incr_deg: milli(a[2]),
                phi_min_deg: milli(a[3]),
                phi_max_deg: milli(a[4]),
                phi_incr_deg: milli(a[5]),
            };
            let args: Vec<String> = a.iter().map(|&m| milli_text(m)).collect();
            (
                Request::ScnSetRectFovSeq { fov, iterations: n },
                format!("SCN_SET_RECT_FOV_SEQ({},{n})", args.join(",")),
            )
        }),
        proptest::collection::vec(angle.clone(), 4).prop_map(|a| (
            Request::ScnSetLineScan {
                theta_start_deg: milli(a[0]),
                theta_stop_deg: milli(a[1]),
                theta_incr_deg: milli(a[2]),
                phi_deg: milli(a[3]),
            },
            format!(
                "SCN_SET_LINE_SCAN({},{},{},{})",
                milli_text(a[0]),
                milli_text(a[1]),
                milli_text(a[2]),
                milli_text(a[3])
            )
        )),
        (
            proptest::collection::vec(angle.clone(), 3),
            proptest::option::of(angle)
        )
            .prop_map(|(a, phi)| {
                let mut line = format!(
                    "SCN_SET_SCAN({},{},{}",
                    milli_text(a[0]),
                    milli_text(a[1]),
                    milli_text(a[2])
                );
                if let Some(p) = phi {
                    line.push_str(&format!(",{}", milli_text(p)));
                }
                line.push(')');
                (
                    Request::ScnSetScan {
                        theta_start_deg: milli(a[0]),
                        theta_stop_deg: milli(a[1]),
                        theta_incr_deg: milli(a[2]),
                        phi_deg: phi.map(milli),
                    },
                    line,
                )
            }),
        any::<u32>().prop_map(|n| (
            Request::InclAcquire { mode: n },
            format!("INCL_ACQUIRE({n})")
        )),
        (0..12usize).prop_map(|i| {
            let p = onesite_vzctl::PROPERTIES[i];
            (Request::Get(p), p.name().to_string())
        }),
        any::<u32>().prop_map(|n| (
            Request::Set(Setting::StorMedia(n)),
            format!("STOR_MEDIA={n}")
        )),
        any::<u32>().prop_map(|n| (Request::Set(Setting::GpsMode(n)), format!("GPS_MODE = {n}"))),
        any::<bool>().prop_map(|b| (
            Request::Set(Setting::GpsExtEdge(if b {
                PpsEdge::Negative
            } else {
                PpsEdge::Positive
            })),
            format!("GPS_EXT_EDGE={}", u8::from(b))
        )),
        ident_text().prop_map(|s| {
            let typed = match s.as_str() {
                "GPGGA" => NmeaFormat::Gpgga,
                "GPZDA" => NmeaFormat::Gpzda,
                _ => NmeaFormat::Other(s.clone()),
            };
            (
                Request::Set(Setting::GpsExtFormat(typed)),
                format!("GPS_EXT_FORMAT=\"{s}\""),
            )
        }),
        ident_text().prop_map(|s| {
            let typed = match s.as_str() {
                "PPS_FIRST" => GpsSequence::PpsFirst,
                "DATA_FIRST" => GpsSequence::DataFirst,
                _ => GpsSequence::Other(s.clone()),
            };
            (
                Request::Set(Setting::GpsExtSequence(typed)),
                format!("GPS_EXT_SEQUENCE=\"{s}\""),
            )
        }),
        ident_text().prop_map(|s| (
            Request::Set(Setting::Timezone(s.clone())),
            format!("TIMEZONE=\"{s}\"")
        )),
    ]
}

/// (reply, its bytes as an independent writer would send them)
fn reply_and_bytes() -> impl Strategy<Value = (Reply, Vec<u8>)> {
    (
        proptest::option::of("[A-Za-z0-9\",.-][A-Za-z0-9 \",.-]{0,30}"),
        proptest::collection::vec("[A-Za-z0-9 .:-]{0,30}", 0..4),
        "(OK|ERR [a-z ]{0,20}|[A-Z]{0,8})",
        any::<bool>(),
    )
        .prop_map(|(result, remarks, prompt, bare_lf)| {
            let eol = if bare_lf { "\n" } else { "\r\n" };
            let mut text = String::new();
            if let Some(r) = &result {
                text.push_str(&format!("{r}{eol}"));
            }
            for m in &remarks {
                text.push_str(&format!("#{m}{eol}"));
            }
            text.push_str(&format!("<{prompt}>{eol}"));
            let reply = Reply {
                result: result.map(|r| r.trim().to_string()),
                remarks: remarks.iter().map(|m| m.trim().to_string()).collect(),
                // The reader ignores blanks around the prompt text, as around every line.
                prompt: prompt.trim().to_string(),
            };
            (reply, text.into_bytes())
        })
}

/// Splits `bytes` at the given cut points (taken modulo the length, sorted).
fn chunks(bytes: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
    let mut points: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    points.sort_unstable();
    let mut out = Vec::new();
    let mut last = 0;
    for p in points {
        out.push(bytes[last..p].to_vec());
        last = p;
    }
    out.push(bytes[last..].to_vec());
    out
}

proptest! {
    #[test]
    fn independent_request_lines_decode((request, line) in request_and_line()) {
        let mut buf = BytesMut::from(format!("{line}\r\n").as_bytes());
        let decoded = ServerCodec::new().decode_request(&mut buf).unwrap();
        prop_assert_eq!(decoded.as_ref(), Some(&request));
        // And the crate's own encoding of the same request decodes to it as well.
        let mut out = BytesMut::new();
        ClientCodec::new().encode_request(&request, &mut out);
        prop_assert_eq!(ServerCodec::new().decode_request(&mut out).unwrap(), Some(request));
    }

    #[test]
    fn request_stream_in_any_chunking(
        items in proptest::collection::vec(request_and_line(), 1..8),
        cuts in proptest::collection::vec(any::<usize>(), 0..6),
    ) {
        let mut bytes = Vec::new();
        for (_, line) in &items {
            bytes.extend_from_slice(line.as_bytes());
            bytes.extend_from_slice(b"\r\n");
        }
        let mut codec = ServerCodec::new();
        let mut buf = BytesMut::new();
        let mut got = Vec::new();
        for chunk in chunks(&bytes, &cuts) {
            buf.extend_from_slice(&chunk);
            while let Some(r) = codec.decode_request(&mut buf).unwrap() {
                got.push(r);
            }
        }
        let expected: Vec<Request> = items.into_iter().map(|(r, _)| r).collect();
        prop_assert_eq!(got, expected);
    }

    #[test]
    fn independent_replies_decode_in_any_chunking(
        items in proptest::collection::vec(reply_and_bytes(), 1..6),
        cuts in proptest::collection::vec(any::<usize>(), 0..6),
    ) {
        let bytes: Vec<u8> = items.iter().flat_map(|(_, b)| b.clone()).collect();
        let mut codec = ClientCodec::new();
        let mut buf = BytesMut::new();
        let mut got = Vec::new();
        for chunk in chunks(&bytes, &cuts) {
            buf.extend_from_slice(&chunk);
            while let Some(r) = codec.decode_reply(&mut buf).unwrap() {
                got.push(r);
            }
        }
        let expected: Vec<Reply> = items.into_iter().map(|(r, _)| r).collect();
        prop_assert_eq!(got, expected);
    }

    #[test]
    fn arbitrary_bytes_never_panic_nor_pile_up(
        data in proptest::collection::vec(any::<u8>(), 0..4096),
        cuts in proptest::collection::vec(any::<usize>(), 0..8),
    ) {
        let mut server = ServerCodec::new();
        let mut client = ClientCodec::new();
        let (mut sbuf, mut cbuf) = (BytesMut::new(), BytesMut::new());
        for chunk in chunks(&data, &cuts) {
            sbuf.extend_from_slice(&chunk);
            cbuf.extend_from_slice(&chunk);
            for _ in 0..10_000 {
                if let Ok(None) = server.decode_request(&mut sbuf) { break; }
            }
            for _ in 0..10_000 {
                if let Ok(None) = client.decode_reply(&mut cbuf) { break; }
            }
            prop_assert!(sbuf.len() <= MAX_LINE_LEN + 1);
            prop_assert!(cbuf.len() <= MAX_LINE_LEN + 1);
        }
        let _ = client.decode_reply_eof(&mut cbuf);
        let s = server.line_stats();
        prop_assert!(s.discarded_bytes <= data.len() as u64);
    }
}

#[test]
fn property_names_round_trip() {
    for p in onesite_vzctl::PROPERTIES {
        assert_eq!(Property::from_name(p.name()), Some(p));
    }
}
