//! GNSS time input: NMEA 0183 from a serial device, read in a blocking thread (serialport is
//! blocking) and stamped with the host time at each read; PPS edges come from [`crate::daemon::pps`].

use std::io::Read;
use std::path::PathBuf;
use std::thread;
use std::time::Duration;

use bytes::{Bytes, BytesMut};
use onesite_nmea::{NmeaFramer, NmeaLine};
use tokio::sync::mpsc;

use super::LinkChange;
use crate::daemon::clock::SharedClock;

/// What the GNSS reader reports.
#[derive(Debug, Clone)]
pub enum GnssEvent {
    /// Raw bytes as read (for the NMEA log).
    Raw {
        /// The bytes.
        bytes: Bytes,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// One checked NMEA line, with the receive time of the read that completed it.
    Line {
        /// The line.
        line: NmeaLine,
        /// Host receive time, ns.
        host_ns: i64,
    },
    /// Lines rejected so far.
    Rejected(u64),
    /// The port opened or failed.
    Link(LinkChange),
}

/// Opens the serial device and reads it until the receiver is dropped; on a read error the
/// port is reopened after a pause. Returns the receiver of the events.
pub fn spawn_serial_reader(
    path: PathBuf,
    baud: u32,
    clock: SharedClock,
) -> mpsc::Receiver<GnssEvent> {
    let (tx, rx) = mpsc::channel(256);
    thread::spawn(move || {
        let name = path.display().to_string();
        loop {
            let port = serialport::new(&name, baud)
                .timeout(Duration::from_millis(200))
                .open();
            let mut port = match port {
                Ok(p) => {
                    let link = LinkChange {
                        link: "gnss",
                        up: true,
                        what: format!("opened {name} at {baud} Bd"),
                        host_ns: clock.now_ns(),
                    };
                    if tx.blocking_send(GnssEvent::Link(link)).is_err() {
                        return;
                    }
                    p
                }
                Err(e) => {
                    let link = LinkChange {
                        link: "gnss",
                        up: false,
                        what: format!("cannot open {name}: {e}"),
                        host_ns: clock.now_ns(),
                    };
                    if tx.blocking_send(GnssEvent::Link(link)).is_err() {
                        return;
                    }
                    thread::sleep(Duration::from_secs(1));
                    continue;
                }
            };
            let why = read_port(&mut *port, &clock, &tx);
            let link = LinkChange {
                link: "gnss",
                up: false,
                what: why,
                host_ns: clock.now_ns(),
            };
            if tx.blocking_send(GnssEvent::Link(link)).is_err() || tx.is_closed() {
                return;
            }
            thread::sleep(Duration::from_millis(500));
        }
    });
    rx
}

fn read_port(port: &mut dyn Read, clock: &SharedClock, tx: &mpsc::Sender<GnssEvent>) -> String {
    let mut framer = NmeaFramer::new();
    let mut buf = BytesMut::with_capacity(4096);
    let mut chunk = [0u8; 1024];
    let mut rejected = 0;
    loop {
        if tx.is_closed() {
            return "stopped".into();
        }
        let n = match port.read(&mut chunk) {
            Ok(0) => return "the serial port closed".into(),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return format!("serial read failed: {e}"),
        };
        let host_ns = clock.now_ns();
        let raw = Bytes::copy_from_slice(&chunk[..n]);
        if tx
            .blocking_send(GnssEvent::Raw {
                bytes: raw,
                host_ns,
            })
            .is_err()
        {
            return "stopped".into();
        }
        buf.extend_from_slice(&chunk[..n]);
        loop {
            match framer.decode(&mut buf) {
                Ok(Some(line)) => {
                    if tx.blocking_send(GnssEvent::Line { line, host_ns }).is_err() {
                        return "stopped".into();
                    }
                }
                Ok(None) => break,
                Err(error) => tracing::debug!(%error, "NMEA line rejected"),
            }
        }
        let now_rejected = framer.stats().rejected_lines();
        if now_rejected != rejected {
            rejected = now_rejected;
            let _ = tx.blocking_send(GnssEvent::Rejected(rejected));
        }
    }
}
