//! The POS LV decoder against the real capture (`../shared/data/poslv/`, or
//! `$ONESITE_TESTDATA/poslv/`; skipped with a reason when absent), and `onesite decode poslv`
//! end to end: pcap (UDP and reassembled TCP), raw bytes with garbage, and its errors.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use bytes::BytesMut;
use onesite_poslv::{decode_datagram, Frame, FrameKind, Framer, Group, GroupFrame};
use pcap_file::pcap::{PcapPacket, PcapReader, PcapWriter};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const CAPTURE: &str = "poslv/clearpath_basic_data_smoke.pcap";

fn capture_path() -> Option<PathBuf> {
    let dir = std::env::var_os("ONESITE_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join("shared")
                .join("data")
        });
    let path = dir.join(CAPTURE);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "skipped: {} not found (set ONESITE_TESTDATA)",
            path.display()
        );
        None
    }
}

/// UDP payloads of the capture, parsed here independently of the CLI (Ethernet + IPv4 +
/// UDP, fixed offsets).
fn datagrams(path: &Path) -> Vec<Vec<u8>> {
    let mut reader = PcapReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut out = Vec::new();
    while let Some(packet) = reader.next_packet() {
        let data = packet.unwrap().data;
        let ip = &data[14..];
        assert_eq!(ip[9], 17, "all UDP");
        let udp = &ip[usize::from(ip[0] & 0x0f) * 4..];
        let len = usize::from(u16::from_be_bytes([udp[4], udp[5]]));
        out.push(udp[8..len].to_vec());
    }
    out
}

/// The capture's frames as raw bytes, split by the byte count.
fn frame_bytes(datagrams: &[Vec<u8>]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for d in datagrams {
        let mut at = 0;
        while at < d.len() {
            let len = usize::from(u16::from_le_bytes([d[at + 6], d[at + 7]])) + 8;
            out.push(d[at..at + len].to_vec());
            at += len;
        }
    }
    out
}

fn onesite(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .output()
        .unwrap()
}

fn json_lines(out: &Output) -> Vec<Value> {
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("every stdout line is JSON"))
        .collect()
}

fn without_flow(mut v: Value) -> Value {
    v.as_object_mut().unwrap().remove("flow");
    v
}

fn close(actual: f64, expected: f64, tol: f64, what: &str) {
    assert!(
        (actual - expected).abs() <= tol,
        "{what}: {actual} vs published {expected}"
    );
}

#[test]
fn real_capture_every_frame_decodes_with_published_values() {
    let Some(path) = capture_path() else { return };
    let datagrams = datagrams(&path);
    assert_eq!(datagrams.len(), 241);
    let mut frames = Vec::new();
    for d in &datagrams {
        for event in decode_datagram(d) {
            frames.push(event.expect("every frame of the real capture passes"));
        }
    }
    assert_eq!(frames.len(), 2973);

    let mut by_id: BTreeMap<(FrameKind, u16), usize> = BTreeMap::new();
    for f in &frames {
        *by_id.entry((f.kind(), f.raw_id())).or_default() += 1;
    }
    let groups: Vec<(u16, usize)> = by_id
        .iter()
        .filter(|((k, _), _)| *k == FrameKind::Group)
        .map(|((_, i), n)| (*i, *n))
        .collect();
    assert_eq!(
        groups,
        [
            (1, 82),
            (2, 80),
            (3, 80),
            (4, 80),
            (7, 80),
            (8, 80),
            (10, 80),
            (12, 73),
            (13, 73),
            (21, 80),
            (99, 80),
            (20000, 80)
        ]
    );
    let messages: Vec<u16> = by_id
        .iter()
        .filter(|((k, _), _)| *k == FrameKind::Message)
        .map(|((_, i), _)| *i)
        .collect();
    assert_eq!(
        messages,
        [
            20, 21, 22, 23, 24, 30, 32, 33, 34, 35, 36, 37, 38, 39, 41, 50, 51, 52, 53, 56, 61, 62,
            91, 92, 93
        ]
    );
    assert!(by_id
        .iter()
        .filter(|((k, _), _)| *k == FrameKind::Message)
        .all(|(_, n)| *n == 81));

    // Every known group decoded to its typed form; Group 3 with its 19 channels.
    for f in &frames {
        if let Frame::Group(GroupFrame { group, .. }) = f {
            let known = matches!(group.id().0, 1 | 2 | 3 | 4 | 7 | 10 | 99);
            assert_eq!(!group.is_unknown(), known, "{:?}", group.id());
            if let Group::PrimaryGnssStatus(g) = group {
                assert_eq!(g.channels.len(), usize::from(g.sv_tracked.unwrap()));
            }
        }
    }

    let last = frames
        .iter()
        .rev()
        .find_map(|f| match f {
            Frame::Group(GroupFrame {
                group: Group::NavSolution(n),
                ..
            }) => Some(n),
            _ => None,
        })
        .unwrap();
    close(last.latitude_deg.unwrap(), 44.2449408681, 1e-10, "latitude");
    close(
        last.longitude_deg.unwrap(),
        -76.5096210157,
        1e-10,
        "longitude",
    );
    close(last.roll_deg.unwrap(), 2.04550977266, 1e-11, "roll");
    close(last.pitch_deg.unwrap(), 1.3181307736, 1e-10, "pitch");
    close(last.heading_deg.unwrap(), 20.812475085, 1e-9, "heading");
    close(
        last.angular_rate_longitudinal_deg_s.unwrap().into(),
        -0.0550379,
        1e-7,
        "rate",
    );
    close(
        last.acceleration_transverse_m_s2.unwrap().into(),
        0.0397075638,
        1e-9,
        "accel",
    );
}

#[test]
fn cli_pcap_prints_every_frame_and_a_clean_summary() {
    let Some(path) = capture_path() else { return };
    let out = onesite(&["decode", "poslv", "--pcap", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 2973);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(": 2973 frames (948 groups, 2025 messages"),
        "{stderr}"
    );
    assert!(
        stderr.contains("0 bytes discarded; 0 checksum failures; 0 other rejected"),
        "{stderr}"
    );
    assert!(stderr.contains("241 UDP datagrams"), "{stderr}");

    let last = lines
        .iter()
        .rev()
        .find(|l| l["kind"] == "group" && l["id"] == 1)
        .unwrap();
    assert_eq!(last["time1_type"], "gps_seconds_of_week");
    assert_eq!(last["time2_type"], "pos_time");
    close(
        last["latitude_deg"].as_f64().unwrap(),
        44.2449408681,
        1e-10,
        "latitude",
    );
    close(
        last["heading_deg"].as_f64().unwrap(),
        20.812475085,
        1e-9,
        "heading",
    );
    close(
        last["acceleration_transverse_m_s2"].as_f64().unwrap(),
        0.0397075638,
        1e-9,
        "accel",
    );
    let m20 = lines
        .iter()
        .rev()
        .find(|l| l["kind"] == "message" && l["id"] == 20)
        .unwrap();
    assert_eq!(
        m20["ref_to_primary_gnss_lever_arm_m"],
        serde_json::json!([0.43, -0.065, -0.47])
    );
    assert_eq!(m20["transaction"], 65534);
    let g99 = lines.iter().rev().find(|l| l["id"] == 99).unwrap();
    assert!(g99["system_version"]
        .as_str()
        .unwrap()
        .starts_with("LV-110,VER5,S/N5268"));
}

/// Seeded garbage that likes the framer's sync bytes.
fn garbage(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut g = Vec::new();
    for _ in 0..rng.gen_range(0..4) {
        match rng.gen_range(0..5) {
            0 => g.extend_from_slice(b"$GRP"),
            1 => g.extend_from_slice(b"$MSG"),
            2 => g.push(b'$'),
            _ => g.extend((0..rng.gen_range(1..30)).map(|_| rng.gen::<u8>())),
        }
    }
    g
}

#[test]
fn raw_frames_with_seeded_garbage_decode_all_and_only_them() {
    let Some(path) = capture_path() else { return };
    let frames = frame_bytes(&datagrams(&path));
    let mut rng = ChaCha8Rng::seed_from_u64(0x2012_0625);
    let mut raw = Vec::new();
    let mut garbage_len = 0;
    for f in &frames {
        let g = garbage(&mut rng);
        garbage_len += g.len();
        raw.extend_from_slice(&g);
        raw.extend_from_slice(f);
    }
    let tail = garbage(&mut rng);
    garbage_len += tail.len();
    raw.extend_from_slice(&tail);
    assert!(garbage_len > 10_000, "the garbage is substantial");

    // Through the stream framer, in reads of random sizes.
    let expected: Vec<Frame> = frames
        .iter()
        .map(|f| onesite_poslv::decode_frame(f).unwrap())
        .collect();
    let mut framer = Framer::new();
    let mut buf = BytesMut::new();
    let mut decoded = Vec::new();
    let mut rest = &raw[..];
    while !rest.is_empty() {
        let n = rng.gen_range(1..1500).min(rest.len());
        buf.extend_from_slice(&rest[..n]);
        rest = &rest[n..];
        loop {
            match framer.decode(&mut buf) {
                Ok(Some(f)) => decoded.push(f),
                Ok(None) => break,
                Err(_) => {}
            }
        }
    }
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(Some(f)) => decoded.push(f),
            Ok(None) => break,
            Err(_) => {}
        }
    }
    assert_eq!(decoded.len(), expected.len());
    assert!(
        decoded == expected,
        "the stream framer returns exactly the capture's frames"
    );
    assert_eq!(framer.stats().bytes_discarded, garbage_len as u64);

    // Through the CLI's raw path: the same JSON as from the pcap, in the same order.
    let dir = tempfile::tempdir().unwrap();
    let raw_path = dir.path().join("port5602.bin");
    std::fs::write(&raw_path, &raw).unwrap();
    let out = onesite(&["decode", "poslv", raw_path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(": 2973 frames"), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "{garbage_len} bytes discarded; 0 checksum failures"
        )),
        "{stderr}"
    );
    let from_raw = json_lines(&out);
    let from_pcap: Vec<Value> = json_lines(&onesite(&[
        "decode",
        "poslv",
        "--pcap",
        path.to_str().unwrap(),
    ]))
    .into_iter()
    .map(without_flow)
    .collect();
    assert_eq!(from_raw.len(), from_pcap.len());
    assert!(
        from_raw == from_pcap,
        "raw and pcap paths agree field by field"
    );
}

// ---------- TCP reassembly, on a synthetic capture ----------

fn ethernet_ipv4_tcp(
    src: [u8; 4],
    dst: [u8; 4],
    ports: (u16, u16),
    seq: u32,
    flags: u8,
    data: &[u8],
) -> Vec<u8> {
    let mut p = vec![0u8; 12];
    p.extend_from_slice(&[0x08, 0x00]); // IPv4
    let total = (20 + 20 + data.len()) as u16;
    p.extend_from_slice(&[0x45, 0]);
    p.extend_from_slice(&total.to_be_bytes());
    p.extend_from_slice(&[0, 0, 0x40, 0, 64, 6, 0, 0]); // id, DF, TTL, TCP, checksum (unchecked)
    p.extend_from_slice(&src);
    p.extend_from_slice(&dst);
    p.extend_from_slice(&ports.0.to_be_bytes());
    p.extend_from_slice(&ports.1.to_be_bytes());
    p.extend_from_slice(&seq.to_be_bytes());
    p.extend_from_slice(&[0, 0, 0, 0, 0x50, flags, 0xff, 0xff, 0, 0, 0, 0]);
    p.extend_from_slice(data);
    p
}

#[test]
fn cli_pcap_reassembles_tcp_out_of_order_with_retransmissions() {
    // A data-port stream (5602 -> client) of real frames, or encoded ones without the capture.
    let stream_frames: Vec<Vec<u8>> = match capture_path() {
        Some(path) => frame_bytes(&datagrams(&path))
            .into_iter()
            .take(120)
            .collect(),
        None => (0..40u32)
            .map(|i| {
                let nav = onesite_poslv::NavSolution {
                    latitude_deg: Some(f64::from(i)),
                    ..Default::default()
                };
                let time = onesite_poslv::TimeDistance::gps_pos(f64::from(i) * 0.005, 1.0, 0.0);
                onesite_poslv::encode_group(&nav.into(), &time)
                    .unwrap()
                    .to_vec()
            })
            .collect(),
    };
    let stream = stream_frames.concat();
    let pos = [192, 168, 53, 100];
    let host = [192, 168, 53, 1];
    let isn = u32::MAX - 700; // the sequence numbers wrap inside the stream
    let mut rng = ChaCha8Rng::seed_from_u64(5602);
    let mut segments = Vec::new();
    let mut at = 0;
    while at < stream.len() {
        let n = rng.gen_range(1..1400).min(stream.len() - at);
        segments.push((
            isn.wrapping_add(1).wrapping_add(at as u32),
            stream[at..at + n].to_vec(),
        ));
        at += n;
    }
    // Swap neighbours, retransmit some, and add an overlapping resend.
    for i in (1..segments.len()).step_by(3) {
        segments.swap(i - 1, i);
    }
    let resend: Vec<_> = segments.iter().step_by(4).cloned().collect();
    segments.extend(resend);
    let (s0, d0) = segments[0].clone();
    let half = d0.len() / 2;
    segments.push((s0.wrapping_add(half as u32), d0[half..].to_vec()));

    let keepalive =
        onesite_poslv::encode_message(&onesite_poslv::ProgramControl::alive().into(), 77).unwrap();
    let mut pcap = PcapWriter::new(Vec::new()).unwrap();
    let mut t = 0u64;
    let mut write = |pcap: &mut PcapWriter<Vec<u8>>, bytes: Vec<u8>| {
        t += 1;
        pcap.write_packet(&PcapPacket::new(
            Duration::from_millis(t),
            bytes.len() as u32,
            &bytes,
        ))
        .unwrap();
    };
    write(
        &mut pcap,
        ethernet_ipv4_tcp(pos, host, (5602, 40000), isn, 0x12, &[]),
    ); // SYN-ACK
    write(
        &mut pcap,
        ethernet_ipv4_tcp(host, pos, (40000, 5601), 10, 0x18, &keepalive),
    );
    for (seq, data) in segments {
        write(
            &mut pcap,
            ethernet_ipv4_tcp(pos, host, (5602, 40000), seq, 0x18, &data),
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tcp.pcap");
    std::fs::write(&path, pcap.into_writer()).unwrap();

    let out = onesite(&["decode", "poslv", "--pcap", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("2 TCP streams (0 bytes missing)"),
        "{stderr}"
    );
    assert!(
        stderr.contains("0 bytes discarded; 0 checksum failures"),
        "{stderr}"
    );
    let lines = json_lines(&out);
    assert_eq!(lines.len(), stream_frames.len() + 1);
    assert_eq!(lines[0]["flow"], "192.168.53.100:5602 > 192.168.53.1:40000");
    let control: Vec<&Value> = lines
        .iter()
        .filter(|l| l["flow"] == "192.168.53.1:40000 > 192.168.53.100:5601")
        .collect();
    assert_eq!(control.len(), 1, "the other direction is its own stream");
    assert_eq!(
        (
            control[0]["id"].as_u64(),
            control[0]["transaction"].as_u64()
        ),
        (Some(90), Some(77))
    );

    // Field for field what the raw path prints for the same bytes.
    let raw_path = dir.path().join("stream.bin");
    std::fs::write(&raw_path, &stream).unwrap();
    let raw = json_lines(&onesite(&[
        "decode",
        "poslv",
        "--raw",
        raw_path.to_str().unwrap(),
    ]));
    let tcp: Vec<Value> = lines
        .into_iter()
        .filter(|l| l["flow"] == "192.168.53.100:5602 > 192.168.53.1:40000")
        .map(without_flow)
        .collect();
    assert!(raw == tcp, "reassembled TCP decodes like the raw stream");
}

#[test]
fn cli_errors_name_the_file_and_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.bin");
    let out = onesite(&["decode", "poslv", missing.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("cannot open") && stderr.contains("nope.bin"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "one sentence: {stderr}");

    let not_pcap = dir.path().join("text.pcap");
    std::fs::write(&not_pcap, b"this is not a capture at all").unwrap();
    let out = onesite(&["decode", "poslv", "--pcap", not_pcap.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("text.pcap is text of no known kind, not a pcap or pcapng capture"),
        "{stderr}"
    );

    let pcap = PcapWriter::new(Vec::new()).unwrap().into_writer();
    let pcap_path = dir.path().join("capture.pcap");
    std::fs::write(&pcap_path, pcap).unwrap();
    let out = onesite(&["decode", "poslv", pcap_path.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("capture.pcap is a pcap capture, not a POS LV recording")
            && stderr.contains("--pcap"),
        "{stderr}"
    );
}

#[test]
fn cli_raw_reports_a_corrupt_frame_and_keeps_going() {
    let alive =
        onesite_poslv::encode_message(&onesite_poslv::ProgramControl::alive().into(), 1).unwrap();
    let mut bad = alive.to_vec();
    bad[11] ^= 0x40;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.bin");
    std::fs::write(&path, [&alive[..], &bad, &alive].concat()).unwrap();
    let out = onesite(&["decode", "poslv", path.to_str().unwrap()]);
    assert!(out.status.success());
    assert_eq!(json_lines(&out).len(), 2);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("rejected message 90: checksum word"),
        "{stderr}"
    );
    assert!(
        stderr.contains("16 bytes discarded; 1 checksum failures"),
        "{stderr}"
    );
}
