//! PPS edges for the NMEA + PPS time model, read in a blocking thread and sent to the async side
//! through a bounded channel (the ntpd-rs pattern).
//!
//! Two sources:
//! - a kernel PPS device (`/dev/ppsN`), through the `pps-time` crate, which wraps the one
//!   ioctl this needs: the kernel timestamps the edge in its interrupt handler, so this is the
//!   precise source. On a serial line, `ldattach PPS /dev/ttyS0` turns the DCD line into such a
//!   device;
//! - the DCD line of the NMEA serial port, polled every millisecond through `serialport`'s
//!   safe API: good to about 1 ms, enough to pair an edge with its NMEA second and to watch the
//!   host clock, not to discipline it.

use std::path::PathBuf;
use std::thread;
use std::time::Duration;

use tokio::sync::mpsc;

use super::clock::SharedClock;

/// One PPS edge as seen by the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PpsEdge {
    /// Host time of the edge, ns since the Unix epoch (host clock).
    pub host_ns: i64,
}

/// Why the PPS source stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PpsError {
    /// The device or port could not be opened or read.
    #[error("PPS source {path}: {message}")]
    Device {
        /// The device or port.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Starts reading a kernel PPS device in a blocking thread. The thread ends when the receiver
/// is dropped or the device fails (the error is sent as the last item).
#[cfg(target_os = "linux")]
pub fn spawn_kernel_pps(device: PathBuf) -> mpsc::Receiver<Result<PpsEdge, PpsError>> {
    let (tx, rx) = mpsc::channel(16);
    thread::spawn(move || {
        let dev = match pps_time::PpsDevice::new(device.clone()) {
            Ok(d) => d,
            Err(e) => {
                let _ = tx.blocking_send(Err(PpsError::Device {
                    path: device,
                    message: e.to_string(),
                }));
                return;
            }
        };
        let mut last_sequence = None;
        loop {
            match dev.fetch_timeout(2, 0) {
                Ok(data) => {
                    let info = data.info;
                    if last_sequence == Some(info.assert_sequence) {
                        continue;
                    }
                    last_sequence = Some(info.assert_sequence);
                    let host_ns =
                        info.assert_tu.sec * 1_000_000_000 + i64::from(info.assert_tu.nsec);
                    if tx.blocking_send(Ok(PpsEdge { host_ns })).is_err() {
                        return;
                    }
                }
                Err(e) if e.raw_os_error() == Some(110) => {
                    // ETIMEDOUT: no edge for 2 s; keep waiting, the time model reports "no PPS".
                    if tx.is_closed() {
                        return;
                    }
                }
                Err(e) => {
                    let _ = tx.blocking_send(Err(PpsError::Device {
                        path: device,
                        message: e.to_string(),
                    }));
                    return;
                }
            }
        }
    });
    rx
}

/// Starts polling the DCD line of a serial port for rising edges, once per millisecond.
pub fn spawn_dcd_pps(
    port: Box<dyn serialport::SerialPort>,
    path: PathBuf,
    clock: SharedClock,
) -> mpsc::Receiver<Result<PpsEdge, PpsError>> {
    let (tx, rx) = mpsc::channel(16);
    thread::spawn(move || {
        let mut port = port;
        let mut previous = false;
        loop {
            match port.read_carrier_detect() {
                Ok(level) => {
                    if level && !previous {
                        let edge = PpsEdge {
                            host_ns: clock.now_ns(),
                        };
                        if tx.blocking_send(Ok(edge)).is_err() {
                            return;
                        }
                    }
                    previous = level;
                }
                Err(e) => {
                    let _ = tx.blocking_send(Err(PpsError::Device {
                        path: path.clone(),
                        message: e.to_string(),
                    }));
                    return;
                }
            }
            if tx.is_closed() {
                return;
            }
            thread::sleep(Duration::from_millis(1));
        }
    });
    rx
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_missing_kernel_device_is_reported_with_its_path() {
        let mut rx = spawn_kernel_pps(PathBuf::from("/dev/pps-does-not-exist"));
        let first = rx.recv().await.unwrap();
        let err = first.unwrap_err();
        assert!(err.to_string().contains("/dev/pps-does-not-exist"), "{err}");
    }
}
