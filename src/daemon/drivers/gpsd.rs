//! GNSS time from gpsd: a TCP client of gpsd's JSON protocol (`../shared/reference/gpsd.md`).
//! On each connection it sends `?WATCH={"enable":true,"json":true,"pps":true}` and reads the
//! reports: every `PPS` gives the GNSS UTC of an edge and the host clock at it (gpsd took that
//! time stamp from the kernel PPS device), which go to the same time model as the kernel-PPS
//! path; `TPV` gives the fix. It reconnects with the `[links]` back-off.

use std::net::SocketAddr;

use bytes::{Bytes, BytesMut};
use onesite_gpsd::{encode_watch, FixMode, Report, ReportDecoder, Watch, PROTO_MAJOR};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tracing::Instrument;

use super::meter::LinkMeter;
use super::{Held, LinkChange, ValidSpan};
use crate::daemon::backoff::Backoff;
use crate::daemon::clock::SharedClock;
use crate::daemon::config::LinkConfig;

/// The link name of the gpsd connection (the acquisition core's GNSS link).
pub const LINK: &str = "gnss";

/// What the gpsd client reports to the hub.
#[derive(Debug, Clone)]
pub enum GpsdEvent {
    /// Raw bytes as read (for the session's `gpsd.log`).
    Raw {
        /// The bytes.
        bytes: Bytes,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// A `PPS` report: one edge on both clocks.
    Pps {
        /// GNSS UTC of the edge, Unix ns (no leap seconds).
        utc_unix_ns: i64,
        /// Host clock at the edge, ns since the Unix epoch, as gpsd stamped it.
        edge_host_ns: i64,
    },
    /// A `TPV` report.
    Fix {
        /// Fix mode.
        mode: FixMode,
        /// UTC of the fix, Unix ns, if sent.
        utc_unix_ns: Option<i64>,
        /// GPS - UTC, s, if the receiver knows it.
        leap_seconds: Option<i32>,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// Lines lost so far on this connection (framing and decoding, and `PPS` reports whose
    /// times overflow).
    Rejected(u64),
    /// The connection came up or went down.
    Link(LinkChange),
}

/// Runs the gpsd client until cancelled.
pub async fn run(
    address: SocketAddr,
    device: Option<String>,
    links: LinkConfig,
    clock: SharedClock,
    tx: mpsc::Sender<GpsdEvent>,
    cancel: CancellationToken,
    meter: LinkMeter,
) {
    let span = tracing::info_span!("gnss.gpsd", addr = %address);
    async move {
        let mut backoff = Backoff::from_config(&links);
        let watch = Watch {
            enable: Some(true),
            json: Some(true),
            pps: Some(true),
            device,
            ..Watch::default()
        };
        // A refused connection is reported once, not at every retry.
        let mut reported_down = false;
        while !cancel.is_cancelled() {
            let connect = tokio::select! {
                () = cancel.cancelled() => break,
                r = TcpStream::connect(address) => r,
            };
            match connect {
                Ok(stream) => {
                    link(&tx, &clock, true, format!("connected to gpsd at {address}")).await;
                    let held = hold(stream, &watch, &clock, &tx, &cancel, &meter).await;
                    backoff.held_valid(held.valid);
                    link(&tx, &clock, false, held.why).await;
                    reported_down = true;
                }
                Err(e) if !reported_down => {
                    let why = format!("cannot connect to gpsd at {address}: {e}");
                    link(&tx, &clock, false, why).await;
                    reported_down = true;
                }
                Err(e) => tracing::debug!(error = %e, "gpsd connect failed"),
            }
            let delay = backoff.next_delay();
            tokio::select! {
                () = cancel.cancelled() => break,
                () = tokio::time::sleep(delay) => {}
            }
        }
    }
    .instrument(span)
    .await;
}

async fn link(tx: &mpsc::Sender<GpsdEvent>, clock: &SharedClock, up: bool, what: String) {
    let change = LinkChange {
        link: LINK,
        up,
        what,
        host_ns: clock.now_ns(),
    };
    let _ = tx.send(GpsdEvent::Link(change)).await;
}

/// Holds one connection: sends the watch request, reads reports until the peer closes, a
/// read fails, gpsd speaks an incompatible protocol, or the hub stops.
async fn hold(
    mut stream: TcpStream,
    watch: &Watch,
    clock: &SharedClock,
    tx: &mpsc::Sender<GpsdEvent>,
    cancel: &CancellationToken,
    meter: &LinkMeter,
) -> Held {
    let mut valid = ValidSpan::default();
    let connection = meter.connection();
    let mut received = 0u64;
    if let Err(e) = stream.write_all(encode_watch(watch).as_bytes()).await {
        return valid.end(format!("cannot send the watch request to gpsd: {e}"));
    }
    let mut decoder = ReportDecoder::new();
    let mut buf = BytesMut::with_capacity(16 * 1024);
    let mut rejected = 0;
    // PPS reports whose times overflow i64 ns: decoded, but no edge; counted with the lines
    // the decoder refused.
    let mut unusable_pps = 0;
    loop {
        let n = tokio::select! {
            () = cancel.cancelled() => return valid.end("stopped"),
            r = stream.read_buf(&mut buf) => r,
        };
        let host_ns = clock.now_ns();
        match n {
            Ok(0) => return valid.end("gpsd closed the connection"),
            Ok(n) => {
                received += n as u64;
                let bytes = Bytes::copy_from_slice(&buf[buf.len() - n..]);
                if tx.send(GpsdEvent::Raw { bytes, host_ns }).await.is_err() {
                    return valid.end("stopped");
                }
            }
            Err(e) => return valid.end(format!("gpsd read failed: {e}")),
        }
        loop {
            let decoded = decoder.decode(&mut buf);
            // Counted at every line, so that a return below leaves the balance exact.
            let framed = decoder.stats().framer;
            connection.update(
                received,
                framed.line_bytes,
                framed.discarded_bytes(),
                buf.len() as u64,
            );
            let report = match decoded {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(error) => {
                    tracing::debug!(%error, "gpsd line rejected");
                    continue;
                }
            };
            let event = match report {
                Report::Version(v) if v.proto_major != PROTO_MAJOR => {
                    return valid.end(format!(
                        "gpsd {} speaks protocol {}.{}, this daemon speaks {PROTO_MAJOR}.x",
                        v.release, v.proto_major, v.proto_minor
                    ));
                }
                Report::Pps(p) => match (p.real_unix_ns(), p.clock_unix_ns()) {
                    (Some(utc_unix_ns), Some(edge_host_ns)) => {
                        valid.saw(host_ns);
                        GpsdEvent::Pps {
                            utc_unix_ns,
                            edge_host_ns,
                        }
                    }
                    _ => {
                        unusable_pps += 1;
                        continue;
                    }
                },
                Report::Tpv(t) => {
                    valid.saw(host_ns);
                    GpsdEvent::Fix {
                        mode: t.mode,
                        utc_unix_ns: t.time_unix_ns,
                        leap_seconds: t.leapseconds,
                        host_ns,
                    }
                }
                Report::Error(e) => {
                    tracing::warn!(message = %e.message, "gpsd refused a request");
                    continue;
                }
                _ => continue,
            };
            if tx.send(event).await.is_err() {
                return valid.end("stopped");
            }
        }
        let now_rejected = decoder.stats().rejected() + unusable_pps;
        if now_rejected != rejected {
            rejected = now_rejected;
            let _ = tx.send(GpsdEvent::Rejected(rejected)).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::time::Duration;

    use super::*;
    use crate::daemon::clock::SystemClock;

    /// A one-connection gpsd on loopback: reads the watch request, sends `lines`, then holds
    /// the connection open (the client, not the peer, must end it).
    async fn fake_gpsd(lines: &'static str) -> (SocketAddr, tokio::task::JoinHandle<()>) {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let address = listener.local_addr().unwrap();
        let server = tokio::spawn(async move {
            let (mut peer, _) = listener.accept().await.unwrap();
            let mut watch = [0u8; 256];
            let _ = peer.read(&mut watch).await.unwrap();
            peer.write_all(lines.as_bytes()).await.unwrap();
            let mut rest = Vec::new();
            let _ = peer.read_to_end(&mut rest).await;
        });
        (address, server)
    }

    /// The client on `address`, with its events and its stop.
    fn client(
        address: SocketAddr,
    ) -> (
        mpsc::Receiver<GpsdEvent>,
        CancellationToken,
        tokio::task::JoinHandle<()>,
    ) {
        let (tx, rx) = mpsc::channel(64);
        let cancel = CancellationToken::new();
        let task = tokio::spawn(run(
            address,
            None,
            LinkConfig::default(),
            Arc::new(SystemClock),
            tx,
            cancel.clone(),
            LinkMeter::default(),
        ));
        (rx, cancel, task)
    }

    async fn next(rx: &mut mpsc::Receiver<GpsdEvent>) -> Option<GpsdEvent> {
        tokio::time::timeout(Duration::from_secs(10), rx.recv())
            .await
            .ok()
            .flatten()
    }

    /// A gpsd of another protocol major ends the connection with its versions named, before
    /// any of its reports is used.
    #[tokio::test]
    async fn a_gpsd_of_another_protocol_major_ends_the_connection() {
        let (address, server) = fake_gpsd(concat!(
            r#"{"class":"VERSION","release":"4.0","rev":"4.0","proto_major":4,"proto_minor":0}"#,
            "\r\n",
            r#"{"class":"PPS","device":"/dev/pps0","real_sec":1330212592,"real_nsec":0,"clock_sec":1330212592,"clock_nsec":92385,"precision":-20}"#,
            "\r\n",
        ))
        .await;
        let (mut rx, cancel, task) = client(address);
        let mut ups = 0;
        let why = loop {
            match next(&mut rx).await.expect("a link event within 10 s") {
                GpsdEvent::Link(l) if l.up => ups += 1,
                GpsdEvent::Link(l) => break l.what,
                e @ (GpsdEvent::Pps { .. } | GpsdEvent::Fix { .. }) => {
                    panic!("a report of an incompatible gpsd was used: {e:?}")
                }
                GpsdEvent::Raw { .. } | GpsdEvent::Rejected(_) => {}
            }
        };
        cancel.cancel();
        task.await.unwrap();
        server.abort();
        assert_eq!(ups, 1);
        assert!(
            why.contains("gpsd 4.0 speaks protocol 4.0, this daemon speaks 3.x"),
            "{why}"
        );
    }

    /// A `PPS` whose seconds overflow i64 ns gives no edge and is counted; the next one is
    /// used.
    #[tokio::test]
    async fn a_pps_whose_time_overflows_is_counted_and_the_next_is_used() {
        let (address, server) = fake_gpsd(concat!(
            r#"{"class":"VERSION","release":"3.22","rev":"3.22","proto_major":3,"proto_minor":14}"#,
            "\r\n",
            r#"{"class":"PPS","real_sec":9223372036854775807,"real_nsec":0,"clock_sec":1,"clock_nsec":0}"#,
            "\r\n",
            r#"{"class":"PPS","real_sec":1330212593,"real_nsec":0,"clock_sec":1330212593,"clock_nsec":1000}"#,
            "\r\n",
        ))
        .await;
        let (mut rx, cancel, task) = client(address);
        let (mut edge, mut rejected) = (None, 0);
        // The count goes out after the read's lines, so after the edge.
        while edge.is_none() || rejected == 0 {
            match next(&mut rx)
                .await
                .expect("an edge and a count within 10 s")
            {
                GpsdEvent::Pps {
                    utc_unix_ns,
                    edge_host_ns,
                } => edge = Some((utc_unix_ns, edge_host_ns)),
                GpsdEvent::Rejected(n) => rejected = n,
                GpsdEvent::Link(l) if !l.up => panic!("link down: {}", l.what),
                _ => {}
            }
        }
        cancel.cancel();
        task.await.unwrap();
        server.abort();
        assert_eq!(
            edge,
            Some((1_330_212_593_000_000_000, 1_330_212_593_000_001_000))
        );
        assert_eq!(rejected, 1);
    }
}
