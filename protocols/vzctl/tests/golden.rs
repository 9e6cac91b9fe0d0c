//! Golden lines both ways: every typed request and reply against its spelled-out wire bytes
//! (the forms of `shared/reference/riegl-vz400-rxp.md` §1.4 under the `wire` assumptions).

use bytes::BytesMut;
use onesite_vzctl::{
    Answer, ClientCodec, GpsSequence, NmeaFormat, PpsEdge, Property, RawRequest, RectFov, Reply,
    ReplyError, Request, RequestError, RequestForm, ServerCodec, Setting,
};

fn vz400_fov() -> RectFov {
    // RIEGL ctrlifc_demo1.c on a VZ-400: 30,130,0.08, 0,360,0.08.
    RectFov {
        theta_min_deg: 30.0,
        theta_max_deg: 130.0,
        theta_incr_deg: 0.08,
        phi_min_deg: 0.0,
        phi_max_deg: 360.0,
        phi_incr_deg: 0.08,
    }
}

fn request_table() -> Vec<(Request, &'static str)> {
    vec![
        (Request::MeasAbort, "MEAS_ABORT()"),
        (Request::MeasBusy { wait: true }, "MEAS_BUSY(1)"),
        (Request::MeasBusy { wait: false }, "MEAS_BUSY(0)"),
        (Request::Get(Property::InstIdent), "INST_IDENT"),
        (Request::Get(Property::MeasProg), "MEAS_PROG"),
        (Request::MeasSetProg { program: 1 }, "MEAS_SET_PROG(1)"),
        (
            Request::ScnSetRectFov(vz400_fov()),
            "SCN_SET_RECT_FOV(30,130,0.08,0,360,0.08)",
        ),
        (
            Request::ScnSetRectFovSeq {
                fov: vz400_fov(),
                iterations: 0,
            },
            "SCN_SET_RECT_FOV_SEQ(30,130,0.08,0,360,0.08,0)",
        ),
        (
            Request::ScnSetLineScan {
                theta_start_deg: 30.0,
                theta_stop_deg: 130.0,
                theta_incr_deg: 10.0,
                phi_deg: 180.0,
            },
            "SCN_SET_LINE_SCAN(30,130,10,180)",
        ),
        (
            Request::ScnSetScan {
                theta_start_deg: 30.0,
                theta_stop_deg: 130.0,
                theta_incr_deg: 0.5,
                phi_deg: None,
            },
            "SCN_SET_SCAN(30,130,0.5)",
        ),
        (
            Request::ScnSetScan {
                theta_start_deg: -10.0,
                theta_stop_deg: 10.0,
                theta_incr_deg: 0.25,
                phi_deg: Some(90.5),
            },
            "SCN_SET_SCAN(-10,10,0.25,90.5)",
        ),
        (
            Request::ScnAlignPhi {
                phi_deg: 45.0,
                wait: true,
            },
            "SCN_ALIGN_PHI(45,1)",
        ),
        (Request::MeasStart, "MEAS_START()"),
        (Request::MeasStop, "MEAS_STOP()"),
        (Request::Get(Property::ScnProgress), "SCN_PROGRESS"),
        (Request::Get(Property::StorMedia), "STOR_MEDIA"),
        (Request::Set(Setting::StorMedia(0)), "STOR_MEDIA=0"),
        (Request::Get(Property::StorMem), "STOR_MEM"),
        (Request::Set(Setting::GpsMode(2)), "GPS_MODE=2"),
        (
            Request::Set(Setting::GpsExtComBaudrate(3)),
            "GPS_EXT_COM_BAUDRATE=3",
        ),
        (
            Request::Set(Setting::GpsExtEdge(PpsEdge::Positive)),
            "GPS_EXT_EDGE=0",
        ),
        (
            Request::Set(Setting::GpsExtEdge(PpsEdge::Negative)),
            "GPS_EXT_EDGE=1",
        ),
        (
            Request::Set(Setting::GpsExtFormat(NmeaFormat::Gpgga)),
            "GPS_EXT_FORMAT=\"GPGGA\"",
        ),
        (
            Request::Set(Setting::GpsExtFormat(NmeaFormat::Gpzda)),
            "GPS_EXT_FORMAT=\"GPZDA\"",
        ),
        (
            Request::Set(Setting::GpsExtSequence(GpsSequence::PpsFirst)),
            "GPS_EXT_SEQUENCE=\"PPS_FIRST\"",
        ),
        (
            Request::Set(Setting::GpsExtSequence(GpsSequence::DataFirst)),
            "GPS_EXT_SEQUENCE=\"DATA_FIRST\"",
        ),
        (Request::Set(Setting::HmiSound(false)), "HMI_SOUND=0"),
        (
            Request::Set(Setting::Timezone("Europe/Vienna".into())),
            "TIMEZONE=\"Europe/Vienna\"",
        ),
        (Request::InclAcquire { mode: 1 }, "INCL_ACQUIRE(1)"),
        (Request::Shutdown, "SHUTDOWN()"),
        (
            Request::Other(RawRequest {
                name: "REFLSAS_START".into(),
                form: RequestForm::Call(vec!["1".into()]),
            }),
            "REFLSAS_START(1)",
        ),
    ]
}

#[test]
fn requests_encode_to_golden_lines_and_decode_back() {
    for (request, line) in request_table() {
        let mut out = BytesMut::new();
        ClientCodec::new().encode_request(&request, &mut out);
        assert_eq!(&out[..], format!("{line}\r\n").as_bytes(), "{request:?}");

        let mut input = BytesMut::from(format!("{line}\r\n").as_bytes());
        let decoded = ServerCodec::new().decode_request(&mut input).unwrap();
        assert_eq!(decoded, Some(request), "{line}");
        assert!(input.is_empty());
    }
}

#[test]
fn decoder_accepts_blanks_and_bare_lf() {
    let mut input = BytesMut::from(
        &b"  SCN_SET_RECT_FOV( 30.0000, 130.0000, 0.0400, 0.0000, 360.0000, 0.0500)\n"[..],
    );
    let decoded = ServerCodec::new()
        .decode_request(&mut input)
        .unwrap()
        .unwrap();
    // The RiSCAN PRO .pat form of the same call.
    assert_eq!(
        decoded,
        Request::ScnSetRectFov(RectFov {
            theta_min_deg: 30.0,
            theta_max_deg: 130.0,
            theta_incr_deg: 0.04,
            phi_min_deg: 0.0,
            phi_max_deg: 360.0,
            phi_incr_deg: 0.05,
        })
    );
}

#[test]
fn malformed_requests_give_exact_errors() {
    let cases: Vec<(&str, RequestError)> = vec![
        (
            "MEAS_BUSY(2)",
            RequestError::BadValue {
                name: "MEAS_BUSY".into(),
                index: 0,
                text: "2".into(),
                expected: "0 or 1",
            },
        ),
        (
            "INST_IDENT=\"x\"",
            RequestError::WrongForm {
                name: "INST_IDENT".into(),
                form: "set",
            },
        ),
        (
            "MEAS_START",
            RequestError::WrongForm {
                name: "MEAS_START".into(),
                form: "get",
            },
        ),
        (
            "SCN_SET_RECT_FOV(30,130)",
            RequestError::ArgCount {
                name: "SCN_SET_RECT_FOV".into(),
                expected: "6",
                found: 2,
            },
        ),
        (
            "SCN_SET_LINE_SCAN(30,130,nan,0)",
            RequestError::BadValue {
                name: "SCN_SET_LINE_SCAN".into(),
                index: 2,
                text: "nan".into(),
                expected: "a finite number",
            },
        ),
        (
            "TIMEZONE=Europe",
            RequestError::BadValue {
                name: "TIMEZONE".into(),
                index: 0,
                text: "Europe".into(),
                expected: "a double-quoted string",
            },
        ),
        (
            "meas_start()",
            RequestError::Line(onesite_vzctl::LineError::Syntax {
                column: 0,
                line: "meas_start()".into(),
            }),
        ),
        (
            "MEAS_START(",
            RequestError::Line(onesite_vzctl::LineError::Syntax {
                column: 10,
                line: "MEAS_START(".into(),
            }),
        ),
    ];
    for (line, expected) in cases {
        let mut codec = ServerCodec::new();
        let mut input = BytesMut::from(format!("{line}\r\nMEAS_STOP()\r\n").as_bytes());
        assert_eq!(codec.decode_request(&mut input), Err(expected), "{line}");
        // The bad line costs only itself.
        assert_eq!(
            codec.decode_request(&mut input),
            Ok(Some(Request::MeasStop))
        );
        assert_eq!(codec.stats().rejected_lines, 1);
        assert_eq!(codec.stats().requests, 1);
    }
}

fn reply_table() -> Vec<(Request, Answer, &'static str)> {
    vec![
        (Request::MeasAbort, Answer::Done, "<OK>\r\n"),
        (
            Request::MeasBusy { wait: false },
            Answer::Busy(true),
            "1\r\n<OK>\r\n",
        ),
        (
            Request::Get(Property::InstIdent),
            Answer::Ident("VZ-400 S9999222".into()),
            "\"VZ-400 S9999222\"\r\n<OK>\r\n",
        ),
        (
            Request::Get(Property::MeasProg),
            Answer::Program(1),
            "1\r\n<OK>\r\n",
        ),
        (
            Request::Get(Property::ScnProgress),
            Answer::Percent(42.5),
            "42.5\r\n<OK>\r\n",
        ),
        (
            Request::Get(Property::GpsExtSequence),
            Answer::Setting(Setting::GpsExtSequence(GpsSequence::PpsFirst)),
            "\"PPS_FIRST\"\r\n<OK>\r\n",
        ),
        (
            Request::InclAcquire { mode: 1 },
            Answer::Inclination {
                roll_deg: -0.125,
                pitch_deg: 1.5,
            },
            "-0.125,1.5\r\n<OK>\r\n",
        ),
    ]
}

#[test]
fn replies_encode_to_golden_lines_and_decode_back() {
    for (request, answer, bytes) in reply_table() {
        let mut out = BytesMut::new();
        ServerCodec::new().encode_reply(&answer.to_reply(), &mut out);
        assert_eq!(&out[..], bytes.as_bytes(), "{answer:?}");

        let mut input = BytesMut::from(bytes.as_bytes());
        let reply = ClientCodec::new()
            .decode_reply(&mut input)
            .unwrap()
            .unwrap();
        assert_eq!(request.answer(&reply), Ok(answer), "{bytes:?}");
    }
}

#[test]
fn remarks_and_error_prompt() {
    let reply = Reply {
        result: Some("0".into()),
        remarks: vec!["laser warming up".into(), "second remark".into()],
        prompt: "OK".into(),
    };
    let bytes = b"0\r\n#laser warming up\r\n#second remark\r\n<OK>\r\n";
    let mut out = BytesMut::new();
    ServerCodec::new().encode_reply(&reply, &mut out);
    assert_eq!(&out[..], bytes);
    let decoded = ClientCodec::new()
        .decode_reply(&mut BytesMut::from(&bytes[..]))
        .unwrap()
        .unwrap();
    assert_eq!(decoded, reply);

    let failed = b"<ERR unknown command FOO>\r\n";
    let mut out = BytesMut::new();
    ServerCodec::new().encode_reply(&Reply::error("unknown command FOO"), &mut out);
    assert_eq!(&out[..], failed);
    let decoded = ClientCodec::new()
        .decode_reply(&mut BytesMut::from(&failed[..]))
        .unwrap()
        .unwrap();
    assert!(decoded.is_error());
    assert_eq!(
        Request::MeasStart.answer(&decoded),
        Err(ReplyError::Failed {
            prompt: "ERR unknown command FOO".into()
        })
    );
}

#[test]
fn reply_shape_errors() {
    let missing = ClientCodec::new()
        .decode_reply(&mut BytesMut::from(&b"<OK>\r\n"[..]))
        .unwrap()
        .unwrap();
    assert_eq!(
        Request::Get(Property::InstIdent).answer(&missing),
        Err(ReplyError::MissingResult {
            request: "INST_IDENT"
        })
    );
    let bad = Reply::ok(Some("yes".into()));
    assert_eq!(
        Request::MeasBusy { wait: false }.answer(&bad),
        Err(ReplyError::BadResult {
            request: "MEAS_BUSY",
            text: "yes".into(),
            expected: "0 or 1"
        })
    );
    let mut codec = ClientCodec::new();
    let mut input = BytesMut::from(&b"1\r\n2\r\n<OK>\r\n3\r\n<OK>\r\n"[..]);
    assert_eq!(
        codec.decode_reply(&mut input),
        Err(ReplyError::ExtraResult { line: "2".into() })
    );
    // The spoiled reply is consumed whole; the next one is intact.
    assert_eq!(
        codec.decode_reply(&mut input),
        Ok(Some(Reply::ok(Some("3".into()))))
    );
    assert_eq!(codec.stats().rejected_replies, 1);
    assert_eq!(codec.stats().replies, 1);
}

#[test]
fn encoder_never_breaks_the_framing() {
    let reply = Reply {
        result: Some("a\r\nb".into()),
        remarks: vec!["é".into()],
        prompt: "OK".into(),
    };
    let mut out = BytesMut::new();
    ServerCodec::new().encode_reply(&reply, &mut out);
    assert_eq!(&out[..], b"a??b\r\n#?\r\n<OK>\r\n");
}

#[test]
fn exchanges_pair_replies_with_requests_in_order() {
    let mut client = ClientCodec::new();
    let mut out = BytesMut::new();
    client
        .send(Request::MeasBusy { wait: false }, &mut out)
        .unwrap();
    client
        .send(Request::Get(Property::InstIdent), &mut out)
        .unwrap();
    client.send(Request::MeasStart, &mut out).unwrap();
    assert_eq!(&out[..], b"MEAS_BUSY(0)\r\nINST_IDENT\r\nMEAS_START()\r\n");
    assert_eq!(client.pending(), 3);
    // The second reply is spoiled by a control byte; pairing survives it.
    let mut input =
        BytesMut::from(&b"0\r\n<OK>\r\n\"VZ\x01400\"\r\n<OK>\r\n<ERR busy>\r\n<OK>\r\n"[..]);
    let first = client.decode_exchange(&mut input).unwrap();
    assert_eq!(first.request, Some(Request::MeasBusy { wait: false }));
    assert_eq!(first.answer, Ok(Answer::Busy(false)));
    let second = client.decode_exchange(&mut input).unwrap();
    assert_eq!(second.request, Some(Request::Get(Property::InstIdent)));
    assert_eq!(second.reply, None);
    assert!(matches!(second.answer, Err(ReplyError::Line(_))));
    let third = client.decode_exchange(&mut input).unwrap();
    assert_eq!(
        third.answer,
        Err(ReplyError::Failed {
            prompt: "ERR busy".into()
        })
    );
    // Nothing pending: an unsolicited prompt.
    let extra = client.decode_exchange(&mut input).unwrap();
    assert_eq!(extra.request, None);
    assert_eq!(extra.answer, Ok(Answer::Raw(None)));
    assert!(client.decode_exchange(&mut input).is_none());

    let mut full = ClientCodec::new();
    let mut sink = BytesMut::new();
    for _ in 0..onesite_vzctl::MAX_PENDING {
        full.send(Request::MeasStop, &mut sink).unwrap();
    }
    assert!(full.send(Request::MeasStop, &mut sink).is_err());
}
