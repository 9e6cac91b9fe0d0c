//! The scanner's control port client (TCP 20002, ASCII): identify, configure and start the 3D
//! panorama, poll its progress, abort. Each call waits for the reply, with a time-out.

use std::net::SocketAddr;
use std::time::Duration;

use bytes::BytesMut;
use onesite_acquisition::ScanId;
use onesite_vzctl::{Answer, ClientCodec, Property, RectFov, Request, Setting};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::mpsc;

use super::meter::{ConnectionGuard, LinkMeter};
use crate::daemon::config::PanoramaConfig;

/// Why a control exchange failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The connection could not be made or broke.
    #[error("scanner control port {addr}: {source}")]
    Io {
        /// The control port.
        addr: SocketAddr,
        /// The IO error.
        source: std::io::Error,
    },
    /// No reply within the time-out.
    #[error("scanner control port {addr}: no reply to {request} within {timeout_s} s")]
    Timeout {
        /// The control port.
        addr: SocketAddr,
        /// The request's wire name.
        request: String,
        /// The time-out, s.
        timeout_s: f64,
    },
    /// The scanner closed the connection.
    #[error("scanner control port {addr} closed the connection during {request}")]
    Closed {
        /// The control port.
        addr: SocketAddr,
        /// The request's wire name.
        request: String,
    },
    /// The reply was malformed or reported an error.
    #[error("scanner refused {request}: {message}")]
    Refused {
        /// The request's wire name.
        request: String,
        /// The scanner's words.
        message: String,
    },
    /// The instrument is not the expected one.
    #[error("the instrument identifies as `{ident}`, not a VZ-400")]
    WrongInstrument {
        /// What `INST_IDENT` returned.
        ident: String,
    },
}

/// A connected control-port client.
#[derive(Debug)]
pub struct ScannerControl {
    addr: SocketAddr,
    stream: TcpStream,
    codec: ClientCodec,
    buf: BytesMut,
    timeout: Duration,
    received: u64,
    connection: ConnectionGuard,
}

impl ScannerControl {
    /// Connects to the control port; `meter` counts the bytes of the connection.
    pub async fn connect(
        addr: SocketAddr,
        timeout: Duration,
        meter: LinkMeter,
    ) -> Result<Self, ControlError> {
        let stream = tokio::time::timeout(timeout, TcpStream::connect(addr))
            .await
            .map_err(|_| ControlError::Timeout {
                addr,
                request: "connect".into(),
                timeout_s: timeout.as_secs_f64(),
            })?
            .map_err(|source| ControlError::Io { addr, source })?;
        Ok(Self {
            addr,
            stream,
            codec: ClientCodec::new(),
            buf: BytesMut::new(),
            timeout,
            connection: meter.connection(),
            received: 0,
        })
    }

    fn count(&self) {
        let s = self.codec.line_stats();
        self.connection.update(
            self.received,
            s.line_bytes,
            s.discarded_bytes,
            self.buf.len() as u64,
        );
    }

    /// Sends one request and waits for its answer.
    pub async fn call(&mut self, request: Request) -> Result<Answer, ControlError> {
        let name = request.name().to_owned();
        let mut out = BytesMut::new();
        self.codec.encode_request(&request, &mut out);
        let addr = self.addr;
        self.stream
            .write_all(&out)
            .await
            .map_err(|source| ControlError::Io { addr, source })?;
        let reply = tokio::time::timeout(self.timeout, async {
            loop {
                let decoded = self.codec.decode_reply(&mut self.buf);
                self.count();
                match decoded {
                    Ok(Some(reply)) => return Ok(reply),
                    Ok(None) => {}
                    Err(e) => {
                        return Err(ControlError::Refused {
                            request: name.clone(),
                            message: e.to_string(),
                        })
                    }
                }
                let n = self
                    .stream
                    .read_buf(&mut self.buf)
                    .await
                    .map_err(|source| ControlError::Io { addr, source })?;
                self.received += n as u64;
                self.count();
                if n == 0 {
                    return Err(ControlError::Closed {
                        addr,
                        request: name.clone(),
                    });
                }
            }
        })
        .await
        .map_err(|_| ControlError::Timeout {
            addr,
            request: name.clone(),
            timeout_s: self.timeout.as_secs_f64(),
        })??;
        request.answer(&reply).map_err(|e| ControlError::Refused {
            request: name,
            message: e.to_string(),
        })
    }

    /// The RIEGL sequence for a remote 3D scan up to `MEAS_START`: abort anything running, wait
    /// until idle, check the instrument, select the program and the field of view, no internal
    /// storage, start. Returns the identification string.
    pub async fn start_panorama(
        &mut self,
        program: u8,
        panorama: &PanoramaConfig,
    ) -> Result<String, ControlError> {
        self.call(Request::MeasAbort).await?;
        self.call(Request::MeasBusy { wait: true }).await?;
        let ident = match self.call(Request::Get(Property::InstIdent)).await? {
            Answer::Ident(s) => s,
            other => other.result_text().unwrap_or_else(|| "nothing".to_owned()),
        };
        if !ident.starts_with("VZ-400") {
            return Err(ControlError::WrongInstrument { ident });
        }
        self.call(Request::MeasSetProg {
            program: u32::from(program),
        })
        .await?;
        self.call(Request::ScnSetRectFov(RectFov {
            theta_min_deg: panorama.theta_min_deg,
            theta_max_deg: panorama.theta_max_deg,
            theta_incr_deg: panorama.theta_step_deg,
            phi_min_deg: panorama.phi_min_deg,
            phi_max_deg: panorama.phi_max_deg,
            phi_incr_deg: panorama.phi_step_deg,
        }))
        .await?;
        self.call(Request::Set(Setting::StorMedia(0))).await?;
        self.call(Request::MeasStart).await?;
        Ok(ident)
    }

    /// Scan progress in percent and whether a measurement still runs.
    pub async fn progress(&mut self) -> Result<(f64, bool), ControlError> {
        let percent = match self.call(Request::Get(Property::ScnProgress)).await? {
            Answer::Percent(p) => p,
            _ => 0.0,
        };
        let busy = matches!(
            self.call(Request::MeasBusy { wait: false }).await?,
            Answer::Busy(true)
        );
        Ok((percent, busy))
    }

    /// Aborts the running measurement.
    pub async fn abort(&mut self) -> Result<(), ControlError> {
        self.call(Request::MeasAbort).await.map(|_| ())
    }
}

/// What a scan's control task reports.
#[derive(Debug)]
pub enum ControlEvent {
    /// The scanner accepted the program and started measuring.
    Started {
        /// The scan.
        scan: ScanId,
        /// What `INST_IDENT` returned.
        ident: String,
    },
    /// Progress, percent.
    Progress {
        /// The scan.
        scan: ScanId,
        /// 0 to 100.
        percent: f64,
    },
    /// The scanner is no longer busy: the measurement finished.
    Measured {
        /// The scan.
        scan: ScanId,
    },
    /// The exchange failed.
    Failed {
        /// The scan.
        scan: ScanId,
        /// Why.
        error: ControlError,
    },
}

/// What a scan's control task needs.
#[derive(Debug, Clone)]
pub struct ScanOrder {
    /// The scan.
    pub scan: ScanId,
    /// The control port.
    pub addr: SocketAddr,
    /// Measurement program.
    pub program: u8,
    /// Field of view.
    pub panorama: PanoramaConfig,
    /// Time-out of each request.
    pub timeout: Duration,
    /// Progress polling period.
    pub poll: Duration,
    /// The control link's byte count.
    pub meter: LinkMeter,
}

/// Programs and starts one scan, then polls its progress until the scanner is idle; every step
/// is reported on `tx`. Aborting the task (the hub does on an abandoned stop) drops the
/// connection; the hub sends `MEAS_ABORT` on a fresh one.
pub async fn run_scan(order: ScanOrder, tx: mpsc::Sender<ControlEvent>) {
    let scan = order.scan;
    let result = async {
        let mut c = ScannerControl::connect(order.addr, order.timeout, order.meter.clone()).await?;
        let ident = c.start_panorama(order.program, &order.panorama).await?;
        let _ = tx.send(ControlEvent::Started { scan, ident }).await;
        loop {
            tokio::time::sleep(order.poll).await;
            let (percent, busy) = c.progress().await?;
            let _ = tx.send(ControlEvent::Progress { scan, percent }).await;
            if !busy {
                return Ok(());
            }
        }
    }
    .await;
    let event = match result {
        Ok(()) => ControlEvent::Measured { scan },
        Err(error) => ControlEvent::Failed { scan, error },
    };
    let _ = tx.send(event).await;
}
