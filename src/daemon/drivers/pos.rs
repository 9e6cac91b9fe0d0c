//! POS LV drivers: the TCP data port (real-time 5602 or logging 5603) and the TCP control port
//! (group selection, acknowledgements, keep-alive before the POS's 30 s timeout), plus the
//! optional UDP display port.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use bytes::{Bytes, BytesMut};
use futures::{SinkExt, StreamExt};
use onesite_poslv::{
    DataPortControl, Frame, Framer, FramerStats, GroupId, Message, MessageFrame, ProgramControl,
    ResponseCode,
};
use tokio::io::AsyncReadExt;
use tokio::net::{TcpStream, UdpSocket};
use tokio::sync::mpsc;
use tokio_util::codec::Framed;
use tokio_util::io::InspectReader;
use tokio_util::sync::CancellationToken;
use tracing::Instrument;

use super::meter::LinkMeter;
use super::{Held, LinkChange, ValidSpan};
use crate::codec::poslv::PoslvCodec;
use crate::daemon::backoff::Backoff;
use crate::daemon::clock::SharedClock;
use crate::daemon::config::{LinkConfig, PosConfig, PosDataPort};

/// What the POS drivers report to the hub.
#[derive(Debug, Clone)]
pub enum PosEvent {
    /// Raw bytes as read from the data port (for the capture), with the host receive time.
    Raw {
        /// The bytes.
        bytes: Bytes,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// A decoded frame from the data port, stamped with the receive time of the read that
    /// completed it.
    Frame {
        /// The frame.
        frame: Box<Frame>,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// A decoded frame from the UDP display port: for the status only (it is not recorded,
    /// so it neither feeds the stop detector nor gives the week).
    Display {
        /// The frame.
        frame: Box<Frame>,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// The data-port framer's counts after a read that changed them.
    Stats(FramerStats),
    /// The POS answered a control message.
    Acknowledged {
        /// Which message.
        message_id: u16,
        /// The response code.
        code: ResponseCode,
    },
    /// A link change.
    Link(LinkChange),
}

/// Reads the data port until cancelled, reconnecting with back-off; `meter` counts its bytes.
pub async fn run_data(
    config: PosConfig,
    links: LinkConfig,
    clock: SharedClock,
    tx: mpsc::Sender<PosEvent>,
    cancel: CancellationToken,
    meter: LinkMeter,
) {
    let span = tracing::info_span!("pos.data", addr = %config.data);
    supervise(
        "pos.data",
        config.data,
        &links,
        &clock,
        &tx,
        &cancel,
        |stream| read_data(stream, &clock, &tx, &cancel, &meter),
    )
    .instrument(span)
    .await;
}

/// Connects to `addr`, holds the connection with `hold` until it returns why it ended, and
/// reconnects with back-off, until cancelled. Link changes go to the hub.
async fn supervise<F, Fut>(
    name: &'static str,
    addr: SocketAddr,
    links: &LinkConfig,
    clock: &SharedClock,
    tx: &mpsc::Sender<PosEvent>,
    cancel: &CancellationToken,
    mut hold: F,
) where
    F: FnMut(TcpStream) -> Fut,
    Fut: std::future::Future<Output = Held>,
{
    let mut backoff = Backoff::from_config(links);
    while !cancel.is_cancelled() {
        let connect = tokio::select! {
            () = cancel.cancelled() => break,
            r = TcpStream::connect(addr) => r,
        };
        match connect {
            Ok(stream) => {
                link(tx, clock, name, true, format!("connected to {addr}")).await;
                let held = hold(stream).await;
                backoff.held_valid(held.valid);
                link(tx, clock, name, false, held.why).await;
            }
            Err(e) => tracing::debug!(error = %e, "connect failed"),
        }
        let delay = backoff.next_delay();
        tokio::select! {
            () = cancel.cancelled() => break,
            () = tokio::time::sleep(delay) => {}
        }
    }
}

async fn read_data(
    mut stream: TcpStream,
    clock: &SharedClock,
    tx: &mpsc::Sender<PosEvent>,
    cancel: &CancellationToken,
    meter: &LinkMeter,
) -> Held {
    let mut framer = Framer::new();
    let mut buf = BytesMut::with_capacity(64 * 1024);
    let mut last_rejected = 0;
    let mut valid = ValidSpan::default();
    let connection = meter.connection();
    let mut received = 0u64;
    let count = |framer: &Framer, received: u64, buf: &BytesMut| {
        let s = framer.stats();
        connection.update(
            received,
            s.bytes_accepted,
            s.bytes_discarded,
            buf.len() as u64,
        );
    };
    loop {
        let n = tokio::select! {
            () = cancel.cancelled() => return valid.end("cancelled"),
            r = stream.read_buf(&mut buf) => r,
        };
        let host_ns = clock.now_ns();
        match n {
            Ok(0) => return valid.end("the POS closed the data connection"),
            Ok(n) => {
                received += n as u64;
                count(&framer, received, &buf);
                let raw = Bytes::copy_from_slice(&buf[buf.len() - n..]);
                if tx
                    .send(PosEvent::Raw {
                        bytes: raw,
                        host_ns,
                    })
                    .await
                    .is_err()
                {
                    return valid.end("hub gone");
                }
            }
            Err(e) => return valid.end(format!("data port read failed: {e}")),
        }
        loop {
            match framer.decode(&mut buf) {
                Ok(Some(frame)) => {
                    valid.saw(host_ns);
                    let event = PosEvent::Frame {
                        frame: Box::new(frame),
                        host_ns,
                    };
                    if tx.send(event).await.is_err() {
                        return valid.end("hub gone");
                    }
                }
                Ok(None) => break,
                Err(error) => tracing::debug!(%error, "frame rejected"),
            }
            count(&framer, received, &buf);
        }
        count(&framer, received, &buf);
        let rejected = framer.stats().rejected.total();
        if rejected != last_rejected {
            last_rejected = rejected;
            let _ = tx.send(PosEvent::Stats(*framer.stats())).await;
        }
    }
}

/// Holds the control connection: selects the groups and rate on the data port, waits for the
/// acknowledgement, then sends Message 90 "controller alive" every `keepalive_s`.
pub async fn run_control(
    config: PosConfig,
    links: LinkConfig,
    clock: SharedClock,
    tx: mpsc::Sender<PosEvent>,
    cancel: CancellationToken,
    meter: LinkMeter,
) {
    let span = tracing::info_span!("pos.control", addr = %config.control);
    supervise(
        "pos.control",
        config.control,
        &links,
        &clock,
        &tx,
        &cancel,
        |stream| hold_control(stream, &config, &clock, &tx, &cancel, &meter),
    )
    .instrument(span)
    .await;
}

/// The group-selection message for the configured data port.
pub fn group_selection(config: &PosConfig) -> Message {
    let control = DataPortControl {
        groups: config.groups.iter().copied().map(GroupId).collect(),
        output_rate_hz: Some(config.rate_hz),
    };
    match config.data_port {
        PosDataPort::RealTime => Message::PrimaryDataPortControl(control),
        PosDataPort::Logging => Message::SecondaryDataPortControl(control),
    }
}

async fn hold_control(
    stream: TcpStream,
    config: &PosConfig,
    clock: &SharedClock,
    tx: &mpsc::Sender<PosEvent>,
    cancel: &CancellationToken,
    meter: &LinkMeter,
) -> Held {
    let mut valid = ValidSpan::default();
    let connection = meter.connection();
    // The bytes read under the codec, for the link's byte balance.
    let received = Arc::new(AtomicU64::new(0));
    let counted = received.clone();
    let stream = InspectReader::new(stream, move |b: &[u8]| {
        counted.fetch_add(b.len() as u64, Ordering::Relaxed);
    });
    let mut framed = Framed::new(stream, PoslvCodec::new());
    let mut transaction: u16 = 1;
    let selection = Frame::Message(MessageFrame {
        transaction,
        message: group_selection(config),
    });
    if let Err(e) = framed.send(&selection).await {
        return valid.end(format!("sending the group selection failed: {e}"));
    }
    let mut keepalive = tokio::time::interval(Duration::from_secs_f64(config.keepalive_s));
    keepalive.tick().await;
    loop {
        tokio::select! {
            () = cancel.cancelled() => return valid.end("cancelled"),
            _ = keepalive.tick() => {
                transaction = transaction.wrapping_add(1).max(1);
                let alive = Frame::Message(MessageFrame {
                    transaction,
                    message: ProgramControl::alive().into(),
                });
                if let Err(e) = framed.send(&alive).await {
                    return valid.end(format!("keep-alive failed: {e}"));
                }
            }
            item = framed.next() => {
                let s = framed.codec().stats();
                connection.update(
                    received.load(Ordering::Relaxed),
                    s.bytes_accepted,
                    s.bytes_discarded,
                    framed.read_buffer().len() as u64,
                );
                match item {
                    None => return valid.end("the POS closed the control connection"),
                    Some(Err(e)) => return valid.end(format!("control port read failed: {e}")),
                    Some(Ok(Frame::Message(MessageFrame { message: Message::Acknowledge(ack), .. }))) => {
                        valid.saw(clock.now_ns());
                        if ack.response_code != ResponseCode::ACCEPTED {
                            tracing::warn!(message = ack.message_id.0, code = %ack.response_code, "POS refused a control message");
                        }
                        let _ = tx.send(PosEvent::Acknowledged { message_id: ack.message_id.0, code: ack.response_code }).await;
                    }
                    Some(Ok(_)) => valid.saw(clock.now_ns()),
                }
            }
        }
    }
}

/// Listens on the UDP display port (monitoring only) and forwards the frames of datagrams sent
/// from `pos_ip` (the POS's address: a datagram is taken from anyone who can reach the port
/// otherwise) as [`PosEvent::Display`]; others are dropped and counted in the log.
pub async fn run_display(
    listen: SocketAddr,
    pos_ip: std::net::IpAddr,
    clock: SharedClock,
    tx: mpsc::Sender<PosEvent>,
    cancel: CancellationToken,
) {
    let span = tracing::info_span!("pos.display", addr = %listen);
    async move {
        let socket = match UdpSocket::bind(listen).await {
            Ok(s) => s,
            Err(e) => {
                link(
                    &tx,
                    &clock,
                    "pos.display",
                    false,
                    format!("cannot bind {listen}: {e}"),
                )
                .await;
                return;
            }
        };
        let mut decoder = onesite_poslv::DatagramDecoder::new();
        let mut buf = vec![0u8; 65_536];
        let mut strangers = 0u64;
        loop {
            let (n, from) = tokio::select! {
                () = cancel.cancelled() => return,
                r = socket.recv_from(&mut buf) => match r { Ok(r) => r, Err(_) => continue },
            };
            let host_ns = clock.now_ns();
            if from.ip() != pos_ip {
                strangers += 1;
                if strangers.is_power_of_two() {
                    tracing::warn!(%from, %pos_ip, datagrams = strangers, "display datagrams from another address than the POS's dropped");
                }
                continue;
            }
            for frame in decoder.decode(&buf[..n]).into_iter().flatten() {
                if tx
                    .send(PosEvent::Display {
                        frame: Box::new(frame),
                        host_ns,
                    })
                    .await
                    .is_err()
                {
                    return;
                }
            }
        }
    }
    .instrument(span)
    .await;
}

async fn link(
    tx: &mpsc::Sender<PosEvent>,
    clock: &SharedClock,
    name: &'static str,
    up: bool,
    what: String,
) {
    tracing::info!(up, %what, "{name}");
    let _ = tx
        .send(PosEvent::Link(LinkChange {
            link: name,
            up,
            what,
            host_ns: clock.now_ns(),
        }))
        .await;
}
