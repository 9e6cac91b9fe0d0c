//! gpsd as the time source, over real loopback: the daemon's gpsd client locks on the
//! simulator's gpsd server and measures the simulated host-clock error; and Debian's real
//! `gpsd`, reading the simulator's NMEA pseudo-terminal, sends `TPV` reports whose time and
//! position are the simulator's (skipped with a printed reason where gpsd cannot be had).
#![cfg(feature = "demo")]

use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use bytes::BytesMut;
use onesite::daemon::clock::SystemClock;
use onesite::daemon::config::LinkConfig;
use onesite::daemon::drivers::gpsd::{self, GpsdEvent};
use onesite::daemon::drivers::meter::LinkMeter;
use onesite_gpsd::{encode_watch, FixMode, Report, ReportDecoder, Watch};
use onesite_nmea::{TimeModel, TimeStatus};
use onesite_sim::gnss::GnssSim;
use onesite_sim::scenario::Scenario;
use onesite_sim::servers::{start, Which};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

fn small() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    Scenario::from_file(&path).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_daemons_gpsd_source_locks_on_the_simulators_gpsd_and_measures_the_host_error() {
    let mut sc = small();
    sc.gnss.host_clock_error_s = -2.5e-3;
    sc.gnss.host_pps_jitter_s = 5e-5;
    let sims = match start(Which::Gnss, sc.clone(), 11, 10.0).await {
        Ok(h) => h,
        Err(e) => {
            eprintln!("skipping: the GNSS simulator cannot start here ({e})");
            return;
        }
    };
    let address = sims.gnss_gpsd.unwrap();
    let (tx, mut rx) = mpsc::channel(256);
    let cancel = CancellationToken::new();
    let meter = LinkMeter::default();
    let client = tokio::spawn(gpsd::run(
        address,
        None,
        LinkConfig::default(),
        Arc::new(SystemClock),
        tx,
        cancel.clone(),
        meter.clone(),
    ));
    let mut model = TimeModel::new(Default::default());
    let (mut edges, mut fixes, mut link_up) = (0, 0, false);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    let mut last_edge = 0;
    while edges < 7 {
        let ev = tokio::time::timeout_at(deadline, rx.recv())
            .await
            .expect("seven PPS reports within 20 s")
            .unwrap();
        match ev {
            GpsdEvent::Pps {
                utc_unix_ns,
                edge_host_ns,
            } => {
                assert_eq!(utc_unix_ns % 1_000_000_000, 0, "PPS on a whole second");
                model.on_dated_edge(edge_host_ns, utc_unix_ns);
                last_edge = edge_host_ns;
                edges += 1;
            }
            GpsdEvent::Fix {
                mode,
                leap_seconds,
                utc_unix_ns,
                ..
            } => {
                assert_eq!(mode, FixMode::ThreeD);
                assert_eq!(leap_seconds, Some(sc.gnss.leap_seconds));
                assert!(utc_unix_ns.is_some());
                fixes += 1;
            }
            GpsdEvent::Link(l) => link_up |= l.up,
            GpsdEvent::Rejected(n) => panic!("{n} gpsd lines rejected"),
            GpsdEvent::Raw { .. } => {}
        }
    }
    cancel.cancel();
    let _ = client.await;
    sims.shutdown().await;
    assert!(link_up);
    // Every byte from gpsd is in a report line or counted as discarded.
    let bytes = meter.total();
    assert!(bytes.received > 1000 && bytes.balanced(), "{bytes}");
    assert!(fixes >= 5, "{fixes} TPV reports");
    let TimeStatus::Locked(lock) = model.status(last_edge + 300_000_000) else {
        panic!("not locked: {:?}", model.status(last_edge))
    };
    // UTC minus host = minus the host's error; 6 settled edges with 50 us jitter.
    let error_ns = -(lock.offset.offset_ns as f64);
    assert!(
        (error_ns - (-2.5e6)).abs() < 250e3,
        "host error {error_ns} ns"
    );
    let rms = lock.offset.jitter_rms_ns;
    assert!(rms > 5e3 && rms < 200e3, "jitter {rms} ns");
}

/// A free loopback port (bound, then released for gpsd).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

struct Gpsd(Child);

impl Drop for Gpsd {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn find_gpsd() -> Option<std::path::PathBuf> {
    let out = Command::new("sh")
        .args(["-c", "command -v gpsd || ls /usr/sbin/gpsd"])
        .output()
        .ok()?;
    let path = String::from_utf8(out.stdout).ok()?;
    let path = path.lines().next()?.trim();
    (!path.is_empty()).then(|| path.into())
}

async fn connect_retrying(address: SocketAddr) -> TcpStream {
    for _ in 0..100 {
        if let Ok(s) = TcpStream::connect(address).await {
            return s;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("gpsd did not listen on {address}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_gpsd_on_the_simulators_pty_reports_its_time_and_position() {
    let Some(gpsd_bin) = find_gpsd() else {
        eprintln!("skipping: gpsd is not installed (Debian: apt-get install gpsd; .ci/run tries)");
        return;
    };
    let sc = small();
    let seed = 5;
    let sims = match start(Which::Gnss, sc.clone(), seed, 1.0).await {
        Ok(h) => h,
        Err(e) => {
            eprintln!("skipping: no pseudo-terminal here ({e})");
            return;
        }
    };
    let tty = sims.gnss_tty.clone().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    // Foreground, no wait for a client, our own port and control socket (a system gpsd on
    // 2947 and /run/gpsd.sock is left alone), read-only (a pty takes no configuration).
    let child = Command::new(&gpsd_bin)
        .args(["-N", "-n", "-b", "-S", &port.to_string(), "-F"])
        .arg(dir.path().join("gpsd.sock"))
        .arg(&tty)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn();
    let _gpsd = match child {
        Ok(c) => Gpsd(c),
        Err(e) => {
            eprintln!("skipping: {} cannot run ({e})", gpsd_bin.display());
            sims.shutdown().await;
            return;
        }
    };
    let mut sock = connect_retrying(SocketAddr::from(([127, 0, 0, 1], port))).await;
    let watch = Watch {
        enable: Some(true),
        json: Some(true),
        ..Watch::default()
    };
    sock.write_all(encode_watch(&watch).as_bytes())
        .await
        .unwrap();
    let mut decoder = ReportDecoder::new();
    let mut buf = BytesMut::new();
    let (mut version, mut tpvs) = (None, Vec::new());
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    while tpvs.len() < 3 {
        let n = tokio::time::timeout_at(deadline, sock.read_buf(&mut buf))
            .await
            .expect("three TPV reports with a fix within 30 s")
            .unwrap();
        assert!(n > 0, "gpsd closed the connection");
        while let Some(r) = decoder.decode(&mut buf).unwrap() {
            match r {
                Report::Version(v) => version = Some(v),
                Report::Tpv(t) if t.mode == FixMode::ThreeD && t.time_unix_ns.is_some() => {
                    tpvs.push(t)
                }
                _ => {}
            }
        }
    }
    let sim_now_s = *sims.sim_time().borrow();
    sims.shutdown().await;
    let v = version.expect("VERSION first");
    assert_eq!(
        v.proto_major,
        onesite_gpsd::PROTO_MAJOR,
        "gpsd {}",
        v.release
    );
    assert_eq!(decoder.stats().rejected(), 0);
    // The simulator's clock: GPS time = scenario start + simulated time; UTC = GPS - leap.
    let start_gps = onesite_core::GpsTime::from_week_sow(sc.start.gps_week, sc.start.sow_s);
    let receiver = GnssSim::new(&sc, seed);
    let leap_ns = i64::from(sc.gnss.leap_seconds) * 1_000_000_000;
    let epoch_ns = onesite_core::time::GPS_EPOCH_UNIX_S * 1_000_000_000;
    for t in &tpvs {
        let utc = t.time_unix_ns.unwrap();
        assert_eq!(utc % 1_000_000_000, 0, "a fix on the whole second");
        let t_s = (utc + leap_ns - epoch_ns - start_gps.ns()) as f64 * 1e-9;
        assert!(
            (0.0..=sim_now_s + 0.5).contains(&t_s),
            "fix at {t_s} s, simulation at {sim_now_s} s"
        );
        let want = receiver.fix_at(t_s);
        let (lat, lon) = (t.lat.unwrap(), t.lon.unwrap());
        // NMEA carries minutes to 5 decimals (about 2 cm): 1e-6 degrees is 11 cm.
        assert!(
            (lat - want.latitude_deg).abs() < 1e-6,
            "lat {lat} vs {}",
            want.latitude_deg
        );
        assert!(
            (lon - want.longitude_deg).abs() < 1e-6,
            "lon {lon} vs {}",
            want.longitude_deg
        );
        if let Some(h) = t.alt_hae_m {
            assert!(
                (h - want.height_m).abs() < 0.2,
                "height {h} vs {}",
                want.height_m
            );
        }
    }
}
