//! The simulated gpsd on TCP: `VERSION` on connect, `DEVICES` + `WATCH` in answer to
//! `?WATCH={...}`, then every `TPV` (and, with `"pps":true`, every `PPS`) from the feed task.
//! Reports follow the host's clock, not the simulation speed (see [`crate::gpsd_feed`]): the
//! system's real-time clock, or under tokio's paused time the daemon's clock that follows
//! tokio's ([`super::HostClock`]).

use std::sync::Arc;
use std::time::Duration;

use bytes::BytesMut;
use onesite_gpsd::{
    encode_report, parse_command, Command, CommandFramer, GpsdError, Report, Watch,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{broadcast, watch};

use super::HostClock;
use crate::gpsd_feed::{watch_reply, GpsdFeed};

/// One line of the feed, by kind (a client sees `PPS` only if it asked for it).
#[derive(Debug, Clone)]
pub(crate) enum FeedLine {
    /// A `PPS` report line.
    Pps(Arc<str>),
    /// A `TPV` report line.
    Tpv(Arc<str>),
}

/// How long until the host clock reads `host_ns`.
fn until(clock: &HostClock, host_ns: i64) -> Duration {
    Duration::from_nanos(u64::try_from(host_ns.saturating_sub(clock())).unwrap_or(0))
}

/// Produces one `PPS` just after each edge and one `TPV` `tpv_delay_s` later, until the
/// sender has no more use (the task is aborted at shutdown).
pub(crate) async fn run_feed(
    mut feed: GpsdFeed,
    tpv_delay_s: f64,
    sim_time: watch::Receiver<f64>,
    tx: broadcast::Sender<FeedLine>,
    clock: HostClock,
) {
    // gpsd reports an edge a little after it (its PPS thread wakes on the kernel's event).
    let report_latency_ns = 1_000_000;
    let tpv_delay_ns = (tpv_delay_s.clamp(0.0, 0.9) * 1e9) as i64;
    let mut second = feed.next_second_after(clock());
    loop {
        let edge = feed.edge_host_ns(second);
        tokio::time::sleep(until(&clock, edge + report_latency_ns)).await;
        let t_s = *sim_time.borrow();
        if !feed.pps_lost(t_s) {
            let line = encode_report(&feed.pps(second));
            let _ = tx.send(FeedLine::Pps(line.into()));
        }
        tokio::time::sleep(until(&clock, edge + tpv_delay_ns)).await;
        let t_s = *sim_time.borrow();
        let line = encode_report(&feed.tpv(second, t_s));
        let _ = tx.send(FeedLine::Tpv(line.into()));
        // A host clock that jumped (or a slow wake-up) continues at the next edge to come.
        second = (second + 1).max(feed.next_second_after(clock()));
    }
}

/// Accepts clients until the listener fails.
pub(crate) async fn serve(
    listener: TcpListener,
    tx: broadcast::Sender<FeedLine>,
    device: Arc<str>,
) {
    loop {
        let Ok((sock, _)) = listener.accept().await else {
            return;
        };
        let _ = sock.set_nodelay(true);
        tokio::spawn(client(sock, tx.subscribe(), device.clone()));
    }
}

async fn client(mut sock: TcpStream, mut feed: broadcast::Receiver<FeedLine>, device: Arc<str>) {
    if sock
        .write_all(encode_report(&GpsdFeed::version()).as_bytes())
        .await
        .is_err()
    {
        return;
    }
    let mut policy = Watch::default();
    let mut framer = CommandFramer::new();
    let mut buf = BytesMut::with_capacity(1024);
    loop {
        tokio::select! {
            r = sock.read_buf(&mut buf) => {
                if !matches!(r, Ok(n) if n > 0) {
                    return;
                }
                let mut out = String::new();
                loop {
                    match framer.decode(&mut buf) {
                        Ok(Some(text)) => answer(&text, &mut policy, &device, &mut out),
                        Ok(None) => break,
                        Err(e) => out.push_str(&encode_report(&Report::Error(GpsdError { message: e.to_string() }))),
                    }
                }
                if !out.is_empty() && sock.write_all(out.as_bytes()).await.is_err() {
                    return;
                }
            }
            line = feed.recv() => {
                let text = match line {
                    Ok(FeedLine::Pps(t)) if policy.pps == Some(true) => t,
                    Ok(FeedLine::Tpv(t)) => t,
                    Ok(FeedLine::Pps(_)) | Err(broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(broadcast::error::RecvError::Closed) => return,
                };
                let streaming = policy.enable == Some(true) && policy.json == Some(true);
                if streaming && sock.write_all(text.as_bytes()).await.is_err() {
                    return;
                }
            }
        }
    }
}

/// gpsd's answer to one request, appended to `out`; a `?WATCH={...}` updates `policy`.
fn answer(text: &str, policy: &mut Watch, device: &str, out: &mut String) {
    let replies: Vec<Report> = match parse_command(text) {
        Ok(Command::Watch(Some(w))) => {
            merge(policy, w);
            watch_reply(device, policy).into()
        }
        Ok(Command::Watch(None)) => vec![Report::Watch(policy.clone())],
        Ok(Command::Version) => vec![GpsdFeed::version()],
        Ok(Command::Devices) => watch_reply(device, policy)[..1].to_vec(),
        Ok(Command::Other { name }) => vec![Report::Error(GpsdError {
            message: format!("Unrecognized request '{name}'"),
        })],
        Ok(_) => Vec::new(),
        Err(e) => vec![Report::Error(GpsdError {
            message: e.to_string(),
        })],
    };
    for r in &replies {
        out.push_str(&encode_report(r));
    }
}

/// Members set in the request replace those in force.
fn merge(policy: &mut Watch, w: Watch) {
    macro_rules! take {
        ($($f:ident),*) => { $( if w.$f.is_some() { policy.$f = w.$f.clone(); } )* };
    }
    take!(enable, json, nmea, raw, scaled, timing, split24, pps, device);
}
