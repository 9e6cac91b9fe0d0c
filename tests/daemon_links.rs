//! The daemon's links against misbehaving peers over real loopback sockets.

use std::sync::Arc;
use std::time::{Duration, Instant};

use onesite::daemon::clock::SystemClock;
use onesite::daemon::config::{LinkConfig, PosConfig, PosDataPort};
use onesite::daemon::drivers::pos::{self, PosEvent};
use tokio::net::TcpListener;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

/// A peer that accepts and closes at once is retried with a growing back-off (before, the
/// back-off reset on every accepted connection: a retry every 200 ms for ever).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_peer_that_accepts_and_closes_is_retried_ever_more_slowly() {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let accepts = Arc::new(std::sync::Mutex::new(Vec::<Instant>::new()));
    let seen = accepts.clone();
    let server = tokio::spawn(async move {
        loop {
            let Ok((sock, _)) = listener.accept().await else {
                return;
            };
            seen.lock().unwrap().push(Instant::now());
            drop(sock);
        }
    });
    let config = PosConfig {
        control: addr,
        data: addr,
        data_port: PosDataPort::RealTime,
        display_listen: None,
        groups: vec![1],
        rate_hz: 50,
        keepalive_s: 10.0,
    };
    let links = LinkConfig {
        backoff_first_s: 0.05,
        backoff_max_s: 0.8,
        backoff_reset_after_s: 1.0,
    };
    let (tx, mut rx) = mpsc::channel::<PosEvent>(1024);
    let cancel = CancellationToken::new();
    let task = tokio::spawn(pos::run_data(
        config,
        links,
        Arc::new(SystemClock),
        tx,
        cancel.clone(),
        Default::default(),
    ));
    let drain = tokio::spawn(async move {
        let mut links = 0;
        while let Some(ev) = rx.recv().await {
            if matches!(ev, PosEvent::Link(_)) {
                links += 1;
            }
        }
        links
    });
    tokio::time::sleep(Duration::from_secs(3)).await;
    cancel.cancel();
    task.await.unwrap();
    server.abort();
    let link_events = drain.await.unwrap();
    let times = accepts.lock().unwrap().clone();
    // 0.05 + 0.1 + 0.2 + 0.4 + 0.8 + 0.8 ... : 6 or 7 connections in 3 s (a reset on every
    // accepted connection would make 3 s / 0.05 s = 60).
    assert!(
        (4..=9).contains(&times.len()),
        "{} connections in 3 s",
        times.len()
    );
    let gaps: Vec<f64> = times
        .windows(2)
        .map(|w| w[1].duration_since(w[0]).as_secs_f64())
        .collect();
    for w in gaps.windows(2).take(3) {
        assert!(w[1] > w[0] * 1.5, "the back-off does not grow: {gaps:?}");
    }
    assert!(gaps.last().unwrap() >= &0.7, "{gaps:?}");
    // Each attempt is one link up and one link down in the event log, no more.
    assert_eq!(link_events, 2 * times.len(), "{gaps:?}");
}

/// The UDP display port takes datagrams from the POS's address only, and hands their frames
/// out as display frames (status only: before, a datagram from anyone on the network fed the
/// stop detector and could set the GPS week).
#[tokio::test]
async fn the_display_port_takes_the_pos_datagrams_only_and_for_the_status() {
    use onesite_poslv::{encode_group, Frame, Group, PrimaryGnssStatus, TimeDistance};
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen: std::net::SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let pos_ip: std::net::IpAddr = "127.0.0.2".parse().unwrap();
    let (tx, mut rx) = mpsc::channel::<PosEvent>(16);
    let cancel = CancellationToken::new();
    let task = tokio::spawn(pos::run_display(
        listen,
        pos_ip,
        Arc::new(SystemClock),
        tx,
        cancel.clone(),
    ));
    let datagram = |week: u32| {
        let g = PrimaryGnssStatus {
            gps_utc_week: Some(week),
            ..PrimaryGnssStatus::default()
        };
        encode_group(
            &Group::PrimaryGnssStatus(g),
            &TimeDistance::gps_pos(100.0, 1.0, 0.0),
        )
        .unwrap()
    };
    let stranger = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let pos_side = tokio::net::UdpSocket::bind("127.0.0.2:0").await.unwrap();
    // Until the listener is up, datagrams are lost: repeat both until one arrives.
    let got = tokio::time::timeout(Duration::from_secs(10), async {
        loop {
            stranger.send_to(&datagram(9999), listen).await.unwrap();
            pos_side.send_to(&datagram(2400), listen).await.unwrap();
            match tokio::time::timeout(Duration::from_millis(200), rx.recv()).await {
                Ok(Some(ev)) => return ev,
                Ok(None) => panic!("the display task ended"),
                Err(_) => continue,
            }
        }
    })
    .await
    .expect("no display frame in 10 s");
    match got {
        PosEvent::Display { frame, .. } => match *frame {
            Frame::Group(g) => match g.group {
                Group::PrimaryGnssStatus(s) => assert_eq!(s.gps_utc_week, Some(2400)),
                other => panic!("{other:?}"),
            },
            other => panic!("{other:?}"),
        },
        other => panic!("not a display frame: {other:?}"),
    }
    // Nothing from the stranger at all.
    while let Ok(ev) = rx.try_recv() {
        if let PosEvent::Display { frame, .. } = ev {
            if let Frame::Group(g) = *frame {
                if let Group::PrimaryGnssStatus(s) = g.group {
                    assert_eq!(s.gps_utc_week, Some(2400));
                }
            }
        }
    }
    cancel.cancel();
    task.await.unwrap();
}
