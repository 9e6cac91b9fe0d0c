//! Simulated-time determinism (chunking and speed do not change the bytes) and the faults that
//! live in the world steppers: PPS lost, the vehicle creeping during a stop.

use bytes::BytesMut;
use onesite_poslv::{Frame, Framer, Group};
use onesite_rxp::{Measurement, RxpReader};
use onesite_sim::gnss::{GnssEvent, GnssSim};
use onesite_sim::pos_sim::PosSim;
use onesite_sim::scanner::ScannerSim;
use onesite_sim::scenario::{FieldOfView, Window};
use onesite_sim::servers::{start, Which};
use onesite_sim::trajectory::Trajectory;
use onesite_sim::Scenario;
use std::time::Duration;
use tokio::io::AsyncReadExt;

fn small() -> Scenario {
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

fn fov() -> FieldOfView {
    FieldOfView {
        theta_min_deg: 70.0,
        theta_max_deg: 90.0,
        theta_step_deg: 0.5,
        phi_min_deg: 0.0,
        phi_max_deg: 360.0,
        phi_step_deg: 2.0,
    }
}

/// Equal byte strings (reports the first difference instead of printing megabytes).
fn same(a: &[u8], b: &[u8]) {
    if let Some(i) = a.iter().zip(b).position(|(x, y)| x != y) {
        panic!("streams differ at byte {i} of {} / {}", a.len(), b.len());
    }
    assert_eq!(a.len(), b.len());
}

fn scanner_bytes(sc: &Scenario, chunk_s: f64) -> Vec<u8> {
    let mut sim = ScannerSim::new(sc, 3);
    let mut out = Vec::new();
    let mut t = 0.0;
    let mut started = false;
    while t < 35.0 {
        t = (t + chunk_s).min(35.0);
        if !started && t >= 28.0 {
            out.extend_from_slice(&sim.advance_to(28.0));
            sim.start_frame_scan(fov());
            started = true;
        }
        out.extend_from_slice(&sim.advance_to(t));
    }
    out
}

#[test]
fn chunking_of_simulated_time_does_not_change_the_bytes() {
    let sc = small();
    same(&scanner_bytes(&sc, 0.05), &scanner_bytes(&sc, 0.37));
    let pos = |chunk: f64| {
        let mut p = PosSim::new(&sc, 3);
        let mut v = Vec::new();
        let mut t = 0.0;
        while t < 12.0 {
            t = (t + chunk).min(12.0);
            v.extend_from_slice(&p.advance_to(t).realtime);
        }
        v
    };
    same(&pos(0.01), &pos(0.73));
}

#[test]
fn pps_lost_window_removes_the_edges_from_scanner_and_gnss() {
    let mut sc = small();
    sc.faults.pps_lost = Some(Window {
        from_s: 30.0,
        duration_s: 3.0,
    });
    let bytes = scanner_bytes(&sc, 0.1);
    let mut r = RxpReader::new();
    let mut buf = BytesMut::from(&bytes[..]);
    let mut pps_ms = Vec::new();
    while let Some(m) = r.decode_eof(&mut buf).unwrap() {
        if let Measurement::Pps(p) = m {
            if !p.source.is_ext() {
                pps_ms.push(p.pps);
            }
        }
    }
    let gaps: Vec<u64> = pps_ms.windows(2).map(|w| w[1] - w[0]).collect();
    assert_eq!(
        gaps.iter().filter(|&&g| g == 4000).count(),
        1,
        "one 4 s gap: {gaps:?}"
    );
    assert!(gaps.iter().all(|&g| g == 1000 || g == 4000));
    let mut g = GnssSim::new(&sc, 3);
    let edges: Vec<f64> = g
        .advance_to(40.0)
        .into_iter()
        .filter_map(|e| match e {
            GnssEvent::Pps { t_s, .. } => Some(t_s),
            _ => None,
        })
        .collect();
    assert!(edges.iter().all(|t| !(30.0..33.0).contains(t)));
    assert_eq!(edges.len(), 40 - 3);
}

#[test]
fn creeping_vehicle_moves_during_the_stop_and_the_pos_reports_it() {
    let mut sc = small();
    sc.faults.creep_mps = 0.02;
    let tr = Trajectory::from_scenario(&sc);
    let stop = tr.segments[tr.calibration_stop().unwrap()];
    let a = tr.state_at(stop.t0_s + 1.0).position_s;
    let b = tr.state_at(stop.t0_s + 11.0).position_s;
    assert!(((b - a).norm() - 0.2).abs() < 1e-9);
    let mut p = PosSim::new(&sc, 3);
    let out = p.advance_to(stop.t0_s + 5.0);
    let mut f = Framer::new();
    let mut buf = out.realtime;
    let mut last_speed = None;
    while let Some(fr) = f.decode(&mut buf).unwrap() {
        if let Frame::Group(g) = fr {
            if let Group::NavSolution(n) = g.group {
                last_speed = n.speed_m_s;
            }
        }
    }
    assert!((last_speed.unwrap() - 0.02).abs() < 1e-4);
}

/// Frames of one POS real-time connection at `speed`, until simulated time `until_s`.
async fn live_frames(speed: f64) -> Vec<Frame> {
    let h = start(Which::Pos, small(), 5, speed).await.unwrap();
    let mut sock = tokio::net::TcpStream::connect(h.pos_realtime.unwrap())
        .await
        .unwrap();
    let mut f = Framer::new();
    let mut buf = BytesMut::new();
    let mut frames = Vec::new();
    while frames.len() < 600 {
        let n = tokio::time::timeout(Duration::from_secs(20), sock.read_buf(&mut buf))
            .await
            .unwrap()
            .unwrap();
        assert!(n > 0);
        while let Some(fr) = f.decode(&mut buf).unwrap() {
            frames.push(fr);
        }
    }
    h.shutdown().await;
    frames
}

fn time2(f: &Frame) -> Option<f64> {
    match f {
        Frame::Group(g) => g.time.time2.seconds,
        Frame::Message(_) => None,
    }
}

#[tokio::test]
async fn the_speed_factor_does_not_change_the_bytes() {
    let slow = live_frames(20.0).await;
    let fast = live_frames(80.0).await;
    // the clients connect at different simulated times: compare the overlap
    let start = time2(&slow[0]).unwrap().max(time2(&fast[0]).unwrap());
    let from = |v: &[Frame]| {
        v.iter()
            .position(|f| time2(f).is_some_and(|t| t >= start + 0.5))
            .unwrap()
    };
    let (a, b) = (&slow[from(&slow)..], &fast[from(&fast)..]);
    let n = a.len().min(b.len()) - 10;
    assert!(n > 200);
    assert_eq!(&a[..n], &b[..n]);
}
