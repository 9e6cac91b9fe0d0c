//! End to end: the daemon's tokio codecs read the live simulators with zero rejected frames,
//! and `onesite survey`'s file reader reduces the simulated survey to the true targets.

use futures::StreamExt;
use onesite::codec::poslv::PoslvCodec;
use onesite::codec::rxp::RxpCodec;
use onesite_sim::capture::capture;
use onesite_sim::scenario::FieldOfView;
use onesite_sim::servers::{start, Which};
use onesite_sim::Scenario;
use std::time::Duration;
use tokio::io::AsyncWriteExt;
use tokio::net::TcpStream;
use tokio_util::codec::FramedRead;

fn small() -> Scenario {
    let path = format!("{}/config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

#[tokio::test]
async fn poslv_codec_reads_the_live_realtime_port_without_rejects() {
    let h = start(Which::Pos, small(), 2, 50.0).await.unwrap();
    let sock = TcpStream::connect(h.pos_realtime.unwrap()).await.unwrap();
    let mut framed = FramedRead::new(sock, PoslvCodec::new());
    let mut n = 0;
    while n < 400 {
        let f = tokio::time::timeout(Duration::from_secs(20), framed.next())
            .await
            .unwrap();
        f.expect("stream open").unwrap();
        n += 1;
    }
    assert_eq!(framed.decoder().stats().rejected.total(), 0);
    assert_eq!(framed.decoder().stats().bytes_discarded, 0);
    h.shutdown().await;
}

#[tokio::test]
async fn rxp_codec_reads_a_commanded_frame_scan_without_rejects() {
    let h = start(Which::Scanner, small(), 2, 20.0).await.unwrap();
    let data = TcpStream::connect(h.scanner_data.unwrap()).await.unwrap();
    let mut ctl = TcpStream::connect(h.scanner_control.unwrap())
        .await
        .unwrap();
    ctl.write_all(b"SCN_SET_RECT_FOV(60,100,0.25,0,45,0.5)\r\nMEAS_START()\r\n")
        .await
        .unwrap();
    let mut framed = FramedRead::new(data, RxpCodec::new());
    let frame_stop = onesite_rxp::PacketId::FRAME_STOP;
    loop {
        let p = tokio::time::timeout(Duration::from_secs(20), framed.next())
            .await
            .unwrap();
        let p = p.expect("stream open").unwrap();
        if p.id == frame_stop {
            break;
        }
    }
    let s = framed.decoder().stats();
    assert_eq!(
        s.garbage_bytes + s.bad_escapes + s.oversized + s.bad_long_ids + s.unresolved_short_ids,
        0
    );
    h.shutdown().await;
}

#[test]
fn onesite_survey_reader_reduces_the_simulated_survey_to_the_truth() {
    let mut sc = small();
    sc.scanner.frame_scan = FieldOfView {
        theta_min_deg: 80.0,
        theta_max_deg: 90.0,
        theta_step_deg: 1.0,
        phi_min_deg: 0.0,
        phi_max_deg: 10.0,
        phi_step_deg: 1.0,
    };
    let c = capture(&sc, 7).unwrap();
    let dir = tempfile::tempdir().unwrap();
    c.write_to(dir.path()).unwrap();
    let input = onesite::survey_io::load(
        &dir.path().join("station.toml"),
        &[dir.path().join("observations.csv")],
    )
    .unwrap();
    let targets = onesite::survey_io::reduce(&input).unwrap();
    assert_eq!(targets.len(), c.truth.targets.len());
    for t in &targets {
        let truth = c.truth.targets.iter().find(|x| x.id == t.id).unwrap();
        let d = (t.ecef.0 - nalgebra::Vector3::from(truth.ecef_m)).norm();
        assert!(d < 0.005, "{}: {d} m from the truth", t.id);
    }
}
