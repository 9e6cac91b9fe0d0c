//! The live servers on loopback: POS data and control (acknowledge, 30 s keep-alive), scanner
//! control + data (frame scan, mid-scan disconnect and reconnection), GNSS pty + PPS events,
//! byte corruption counted by the decoder.

use bytes::BytesMut;
use onesite_poslv::messages::ProgramControl;
use onesite_poslv::{encode_message, Frame, Framer, Message};
use onesite_rxp::{Measurement, RxpReader};
use onesite_sim::servers::{start, Which};
use onesite_sim::Scenario;
use onesite_vzctl::{ClientCodec, RectFov, Reply, Request};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

fn small() -> Scenario {
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

async fn read_some(sock: &mut TcpStream, buf: &mut BytesMut) -> usize {
    match tokio::time::timeout(Duration::from_secs(20), sock.read_buf(buf)).await {
        Ok(Ok(n)) => n,
        _ => 0,
    }
}

#[tokio::test]
async fn pos_realtime_stream_decodes_with_zero_rejects() {
    let h = start(Which::Pos, small(), 1, 50.0).await.unwrap();
    let mut sock = TcpStream::connect(h.pos_realtime.unwrap()).await.unwrap();
    let mut f = Framer::new();
    let mut buf = BytesMut::new();
    let mut groups = 0;
    while groups < 500 {
        assert!(read_some(&mut sock, &mut buf).await > 0, "stream ended");
        while let Some(fr) = f.decode(&mut buf).unwrap() {
            if matches!(fr, Frame::Group(_)) {
                groups += 1;
            }
        }
    }
    assert_eq!(f.stats().rejected.total(), 0);
    assert_eq!(f.stats().bytes_discarded, 0);
    h.shutdown().await;
}

#[tokio::test]
async fn pos_control_acknowledges_with_the_client_transaction() {
    let h = start(Which::Pos, small(), 1, 10.0).await.unwrap();
    let mut sock = TcpStream::connect(h.pos_control.unwrap()).await.unwrap();
    let msg = encode_message(&Message::ProgramControl(ProgramControl::alive()), 4242).unwrap();
    sock.write_all(&msg).await.unwrap();
    let mut f = Framer::new();
    let mut buf = BytesMut::new();
    let ack = loop {
        assert!(read_some(&mut sock, &mut buf).await > 0);
        if let Some(Frame::Message(m)) = f.decode(&mut buf).unwrap() {
            break m;
        }
    };
    assert_eq!(ack.transaction, 4242);
    match ack.message {
        Message::Acknowledge(a) => {
            assert_eq!(a.message_id.0, 90);
            assert_eq!(a.response_code.0, 1);
        }
        other => panic!("not an acknowledge: {other:?}"),
    }
    h.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn a_silent_control_client_is_dropped_after_30_simulated_seconds() {
    let h = start(Which::Pos, small(), 1, 1.0).await.unwrap();
    let mut sock = TcpStream::connect(h.pos_control.unwrap()).await.unwrap();
    let mut time = h.sim_time();
    let t0 = *time.borrow();
    let mut b = [0u8; 16];
    // keep alive at 20 s: still connected at 40 s
    while *time.borrow() < t0 + 20.0 {
        time.changed().await.unwrap();
    }
    let msg = encode_message(&Message::ProgramControl(ProgramControl::alive()), 1).unwrap();
    sock.write_all(&msg).await.unwrap();
    let mut ack = vec![0u8; 52];
    sock.read_exact(&mut ack).await.unwrap();
    let t_alive = *time.borrow();
    let n = sock.read(&mut b).await.unwrap();
    assert_eq!(n, 0, "closed");
    let t_closed = *time.borrow();
    assert!(
        t_closed - t_alive >= 30.0 && t_closed - t_alive < 31.0,
        "dropped after {} s",
        t_closed - t_alive
    );
    h.shutdown().await;
}

async fn scanner_request(ctl: &mut TcpStream, codec: &mut ClientCodec, req: Request) {
    let mut out = BytesMut::new();
    codec.encode_request(&req, &mut out);
    ctl.write_all(&out).await.unwrap();
    let mut buf = BytesMut::new();
    loop {
        assert!(read_some(ctl, &mut buf).await > 0);
        if let Some(reply) = codec.decode_reply(&mut buf).unwrap() {
            assert!(!reply.is_error(), "{reply:?}");
            return;
        }
    }
}

fn fov() -> RectFov {
    RectFov {
        theta_min_deg: 60.0,
        theta_max_deg: 100.0,
        theta_incr_deg: 0.25,
        phi_min_deg: 0.0,
        phi_max_deg: 90.0,
        phi_incr_deg: 0.5,
    }
}

/// Reads the data port until `frame_stop` (true) or EOF (false); panics after 60 s.
async fn read_scan(data: &mut TcpStream, reader: &mut RxpReader) -> bool {
    let mut buf = BytesMut::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    loop {
        assert!(
            std::time::Instant::now() < deadline,
            "no frame_stop and no EOF"
        );
        let n = read_some(data, &mut buf).await;
        while let Some(m) = reader.decode(&mut buf).unwrap() {
            if matches!(m, Measurement::FrameStop) {
                return true;
            }
        }
        if n == 0 {
            return false;
        }
    }
}

#[tokio::test]
async fn commanded_frame_scan_streams_and_decodes() {
    let h = start(Which::Scanner, small(), 1, 20.0).await.unwrap();
    let mut data = TcpStream::connect(h.scanner_data.unwrap()).await.unwrap();
    let mut ctl = TcpStream::connect(h.scanner_control.unwrap())
        .await
        .unwrap();
    let mut codec = ClientCodec::new();
    scanner_request(&mut ctl, &mut codec, Request::ScnSetRectFov(fov())).await;
    scanner_request(&mut ctl, &mut codec, Request::MeasStart).await;
    let mut reader = RxpReader::new();
    assert!(read_scan(&mut data, &mut reader).await);
    assert_eq!(reader.assembler().stats().shots, 161 * 181);
    assert_eq!(reader.framer().stats().garbage_bytes, 0);
    assert_eq!(reader.decode_errors(), 0);
    scanner_request(&mut ctl, &mut codec, Request::MeasBusy { wait: true }).await;
    h.shutdown().await;
}

#[tokio::test]
async fn mid_scan_disconnect_then_reconnection_continues_the_frame() {
    let mut sc = small();
    sc.faults.disconnect_scan_at_fraction = Some(0.5);
    let h = start(Which::Scanner, sc, 1, 2.0).await.unwrap();
    let mut data = TcpStream::connect(h.scanner_data.unwrap()).await.unwrap();
    let mut ctl = TcpStream::connect(h.scanner_control.unwrap())
        .await
        .unwrap();
    let mut codec = ClientCodec::new();
    // about 1.5 s of simulated scanning: time to reconnect before the frame ends
    let long = RectFov {
        theta_incr_deg: 0.2,
        phi_incr_deg: 0.1,
        ..fov()
    };
    scanner_request(&mut ctl, &mut codec, Request::ScnSetRectFov(long)).await;
    scanner_request(&mut ctl, &mut codec, Request::MeasStart).await;
    let mut first = RxpReader::new();
    assert!(
        !read_scan(&mut data, &mut first).await,
        "the connection drops before the frame ends"
    );
    let shots_first = first.assembler().stats().shots;
    assert!(
        shots_first > 1000 && shots_first < 201 * 901,
        "{shots_first}"
    );
    let mut data = TcpStream::connect(h.scanner_data.unwrap()).await.unwrap();
    let mut second = RxpReader::new();
    assert!(
        read_scan(&mut data, &mut second).await,
        "the reconnection sees the frame end"
    );
    assert_eq!(second.decode_errors(), 0);
    assert_eq!(second.framer().stats().garbage_bytes, 0);
    h.shutdown().await;
}

#[tokio::test]
async fn corrupted_bytes_are_counted_as_rejected_frames() {
    let mut sc = small();
    sc.faults.corrupt_byte_rate = 2e-3;
    sc.faults.split_writes = true;
    let h = start(Which::Pos, sc, 1, 50.0).await.unwrap();
    let mut sock = TcpStream::connect(h.pos_realtime.unwrap()).await.unwrap();
    let mut f = Framer::new();
    let mut buf = BytesMut::new();
    let mut frames = 0;
    while frames < 1000 {
        assert!(read_some(&mut sock, &mut buf).await > 0);
        loop {
            match f.decode(&mut buf) {
                Ok(Some(_)) => frames += 1,
                Ok(None) => break,
                Err(_) => {}
            }
        }
    }
    // 140-byte frames at 0.2 % per byte: about a quarter of the frames are hit
    let rejected = f.stats().rejected.total();
    assert!(rejected > 50, "rejected {rejected} of {frames}");
    h.shutdown().await;
}

#[tokio::test]
async fn gnss_pty_carries_nmea_and_pps_events_arrive() {
    let h = match start(Which::Gnss, small(), 1, 10.0).await {
        Ok(h) => h,
        Err(e) => {
            eprintln!("skipping: no pseudo-terminal here ({e})");
            return;
        }
    };
    let mut pps = h.pps_events();
    let path = h.gnss_tty.clone().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::Read as _;
        let mut f = std::fs::File::open(path).unwrap();
        let mut got = Vec::new();
        let mut b = [0u8; 256];
        while got.len() < 600 {
            match f.read(&mut b) {
                Ok(n) if n > 0 => got.extend_from_slice(&b[..n]),
                Ok(_) => std::thread::sleep(Duration::from_millis(10)),
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
        let _ = tx.send(got);
    });
    let a = tokio::time::timeout(Duration::from_secs(10), pps.recv())
        .await
        .unwrap()
        .unwrap();
    let b = tokio::time::timeout(Duration::from_secs(10), pps.recv())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(b.gps.ns() - a.gps.ns(), 1_000_000_000);
    assert_eq!(a.gps.ns() % 1_000_000_000, 0);
    let got =
        tokio::task::spawn_blocking(move || rx.recv_timeout(Duration::from_secs(20)).unwrap())
            .await
            .unwrap();
    let mut framer = onesite_nmea::NmeaFramer::new();
    let mut buf = BytesMut::from(&got[..]);
    let mut n = 0;
    while let Some(line) = framer.decode(&mut buf).unwrap() {
        if onesite_nmea::parse_time_sentence(line.as_str())
            .unwrap()
            .is_some()
        {
            n += 1;
        }
    }
    assert!(n >= 3, "{n} sentences");
    h.shutdown().await;
}

#[tokio::test]
async fn display_port_sends_whole_frames_to_subscribers() {
    let h = start(Which::Pos, small(), 1, 20.0).await.unwrap();
    let udp = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    udp.send_to(b"hello", h.pos_display.unwrap()).await.unwrap();
    let mut b = vec![0u8; 65536];
    let n = tokio::time::timeout(Duration::from_secs(20), udp.recv(&mut b))
        .await
        .unwrap()
        .unwrap();
    let frames = onesite_poslv::decode_datagram(&b[..n]);
    assert!(frames.len() >= 6, "groups 1, 2, 3, 10 and two echoes");
    assert!(frames.iter().all(|f| f.is_ok()));
    h.shutdown().await;
}

#[tokio::test]
async fn a_stall_holds_the_data_back_and_then_delivers_it() {
    let mut sc = small();
    sc.faults.stall = Some(onesite_sim::scenario::Window {
        from_s: 1.0,
        duration_s: 2.0,
    });
    let h = start(Which::Pos, sc, 1, 10.0).await.unwrap();
    let time = h.sim_time();
    let mut sock = TcpStream::connect(h.pos_realtime.unwrap()).await.unwrap();
    let mut f = Framer::new();
    let mut buf = BytesMut::new();
    let mut late = 0;
    loop {
        assert!(read_some(&mut sock, &mut buf).await > 0);
        let now = *time.borrow();
        let mut done = false;
        while let Some(fr) = f.decode(&mut buf).unwrap() {
            if let Frame::Group(g) = fr {
                let t = g.time.time2.seconds.unwrap() - onesite_sim::pos_sim::POS_TIME_AT_START_S;
                if (1.0..2.9).contains(&t) {
                    assert!(
                        now >= 3.0 - 1e-9,
                        "frame of {t} s arrived at {now} s, inside the stall"
                    );
                    late += 1;
                }
                done |= t > 3.5;
            }
        }
        if done {
            break;
        }
    }
    assert!(
        late > 100,
        "the held frames are delivered after the stall ({late})"
    );
    assert_eq!(f.stats().rejected.total(), 0);
    h.shutdown().await;
}

#[tokio::test]
async fn corrupted_rxp_is_counted_and_decoding_goes_on() {
    let mut sc = small();
    sc.faults.corrupt_byte_rate = 1e-4;
    let h = start(Which::Scanner, sc, 1, 20.0).await.unwrap();
    let mut data = TcpStream::connect(h.scanner_data.unwrap()).await.unwrap();
    let mut ctl = TcpStream::connect(h.scanner_control.unwrap())
        .await
        .unwrap();
    let mut codec = ClientCodec::new();
    let long = RectFov {
        theta_incr_deg: 0.2,
        phi_incr_deg: 0.2,
        ..fov()
    };
    scanner_request(&mut ctl, &mut codec, Request::ScnSetRectFov(long)).await;
    scanner_request(&mut ctl, &mut codec, Request::MeasStart).await;
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::new();
    let mut total = 0;
    while total < 1_000_000 {
        let n = read_some(&mut data, &mut buf).await;
        assert!(n > 0);
        total += n;
        // a corrupted packet costs that packet: errors are returned and decoding continues
        loop {
            match reader.decode(&mut buf) {
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(_) => {}
            }
        }
    }
    let fs = reader.framer().stats();
    let hurt =
        fs.garbage_bytes + fs.bad_escapes + fs.bad_long_ids + fs.oversized + reader.decode_errors();
    assert!(
        hurt > 0,
        "corruption at 1e-4 per byte over {total} bytes went unnoticed"
    );
    assert!(reader.assembler().stats().shots > 20_000);
    h.shutdown().await;
}

async fn scanner_reply(ctl: &mut TcpStream, codec: &mut ClientCodec, req: &Request) -> Reply {
    let mut out = BytesMut::new();
    codec.encode_request(req, &mut out);
    ctl.write_all(&out).await.unwrap();
    let mut buf = BytesMut::new();
    loop {
        assert!(read_some(ctl, &mut buf).await > 0);
        if let Some(reply) = codec.decode_reply(&mut buf).unwrap() {
            return reply;
        }
    }
}

/// Internal seconds of a 32-bit `time_unit` counter, unwrapped next to `near_s`.
fn unwrap_ticks(ticks: u32, near_s: f64) -> f64 {
    let unit = f64::from(onesite_sim::scanner::clock::TIME_UNIT_S);
    let wrap = 4_294_967_296.0 * unit;
    let t = f64::from(ticks) * unit;
    t + ((near_s - t) / wrap).round() * wrap
}

/// Window scans over the control port: steps the scanner cannot do are refused with an error
/// reply; a window's shots come at the slew + line timing of a VZ-400 (checked against the
/// head angle the `inclination` packets report during the slew), and the next window slews
/// from where the last one ended.
#[tokio::test]
async fn window_scans_over_the_control_port_have_the_vz400_timing() {
    let sc = small();
    let h = start(Which::Scanner, sc.clone(), 1, 20.0).await.unwrap();
    let mut data = TcpStream::connect(h.scanner_data.unwrap()).await.unwrap();
    let reader = tokio::spawn(async move {
        let mut reader = RxpReader::new();
        let mut buf = BytesMut::new();
        let mut ms = Vec::new();
        let mut frames = 0;
        while frames < 2 {
            assert!(read_some(&mut data, &mut buf).await > 0, "stream ended");
            while let Some(m) = reader.decode(&mut buf).unwrap() {
                frames += usize::from(matches!(m, Measurement::FrameStop));
                ms.push(m);
            }
        }
        ms
    });
    let mut ctl = TcpStream::connect(h.scanner_control.unwrap())
        .await
        .unwrap();
    let mut codec = ClientCodec::new();
    let refused = [
        (
            0.0024,
            0.1,
            0.0,
            10.0,
            "slower than the mirror's slowest of 3 lines/s",
        ),
        (
            0.3,
            0.1,
            0.0,
            10.0,
            "coarser than the scanner's maximum of 0.288 deg",
        ),
        (
            0.1,
            0.6,
            0.0,
            10.0,
            "coarser than the scanner's maximum of 0.5 deg",
        ),
        (0.1, 0.1, 0.0, 361.0, "at most one revolution long"),
        (0.1, 0.1, 360.0, 365.0, "starting in [0, 360) deg"),
    ];
    for (dt, dp, p0, p1, why) in refused {
        let req = Request::ScnSetRectFov(RectFov {
            theta_min_deg: 60.0,
            theta_max_deg: 100.0,
            theta_incr_deg: dt,
            phi_min_deg: p0,
            phi_max_deg: p1,
            phi_incr_deg: dp,
        });
        let reply = scanner_reply(&mut ctl, &mut codec, &req).await;
        assert!(reply.is_error(), "accepted {req:?}");
        assert!(reply.prompt.contains(why), "{}", reply.prompt);
    }
    // The head rests at 90 deg (the line-scan angle). The windows look at the west wall.
    // 90 -> 300 deg the shorter way is back through the seam, 150 deg, 2.5 s; then 21 lines
    // of 1/120 s; 310 -> 290 deg is 20 deg back, 0.33 s, then 21 lines.
    let windows = [(300.0, 310.0, 90.0), (290.0, 300.0, 310.0)];
    for (p0, p1, _) in windows {
        let fov = RectFov {
            theta_min_deg: 85.0,
            theta_max_deg: 95.0,
            theta_incr_deg: 0.1,
            phi_min_deg: p0,
            phi_max_deg: p1,
            phi_incr_deg: 0.5,
        };
        scanner_request(&mut ctl, &mut codec, Request::ScnSetRectFov(fov)).await;
        scanner_request(&mut ctl, &mut codec, Request::MeasStart).await;
        let progress = scanner_reply(
            &mut ctl,
            &mut codec,
            &Request::Get(onesite_vzctl::Property::ScnProgress),
        )
        .await;
        assert_eq!(progress.result.as_deref(), Some("0"), "during the slew");
        scanner_request(&mut ctl, &mut codec, Request::MeasBusy { wait: true }).await;
    }
    let ms = tokio::time::timeout(Duration::from_secs(60), reader)
        .await
        .unwrap()
        .unwrap();
    let offset = sc.scanner.clock_offset_s;
    let rate = 1.0 + sc.scanner.clock_drift_ppm * 1e-6;
    let true_s = |internal: f64| (internal - offset) / rate;
    let hr = f64::from(onesite_sim::scanner::clock::time_unit_hi_prec_s());
    let frames: Vec<&[Measurement]> = ms
        .split(|m| matches!(m, Measurement::FrameStop))
        .take(2)
        .collect();
    let line = 1.0 / 120.0;
    for (k, (frame, (p0, _, from))) in frames.iter().zip(windows).enumerate() {
        // The shorter way from the rest angle to the window, signed, deg.
        let delta: f64 = (p0 - from + 180.0f64).rem_euclid(360.0) - 180.0;
        let slew_s = delta.abs() / 60.0;
        let start = frame
            .iter()
            .rposition(|m| matches!(m, Measurement::FrameStart(_)))
            .unwrap();
        let frame = &frame[start..];
        let echoes: Vec<&onesite_rxp::Echo> = frame
            .iter()
            .filter_map(|m| match m {
                Measurement::Echo(e) => Some(e),
                _ => None,
            })
            .collect();
        assert!(echoes.len() > 500, "frame {k}: {} echoes", echoes.len());
        // Shot indices count from the stream's first shot: this frame's first is a multiple of
        // 101 shots a line after the previous frame's 21 lines.
        let first_index = if k == 0 { 0 } else { 21 * 101 };
        // The command time, from each shot: shot time - slew - j x line - (theta - 30) / 100 x
        // line; every shot gives the same one.
        let commands: Vec<f64> = echoes
            .iter()
            .map(|e| {
                let i = (e.shot_index - first_index) as f64;
                let (j, n) = ((i / 101.0).floor(), i % 101.0);
                let theta = 85.0 + n * 0.1;
                true_s(e.systime as f64 * hr) - slew_s - j * line - (theta - 30.0) / 100.0 * line
            })
            .collect();
        let t_cmd = commands[0];
        assert!(
            commands.iter().all(|t| (t - t_cmd).abs() < 1e-8),
            "frame {k}: shots off the model"
        );
        // The head during the slew, as the inclination packets report it: it left its rest
        // angle at t_cmd and turns at 60 deg/s the shorter way to p0.
        let mut seen = 0;
        for m in frame {
            if let Measurement::Inclination(p) = m {
                let t = true_s(unwrap_ticks(p.systime, offset + t_cmd * rate));
                if t > t_cmd && t < t_cmd + slew_s {
                    let got = f64::from(p.frame_angle) / 1_382_400.0 * 360.0;
                    let want = (from + delta.signum() * 60.0 * (t - t_cmd)).rem_euclid(360.0);
                    let off = (got - want + 180.0).rem_euclid(360.0) - 180.0;
                    assert!(off.abs() < 1e-3, "head at {got}, model {want}");
                    seen += 1;
                }
            }
        }
        let want_seen = if k == 0 { 4 } else { 0 };
        assert!(
            seen >= want_seen,
            "frame {k}: {seen} inclination samples during the slew"
        );
    }
    h.shutdown().await;
}
