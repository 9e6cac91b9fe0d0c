//! VZ-400 control port: ASCII requests through `onesite-vzctl`'s server codec.
//!
//! `SCN_SET_RECT_FOV` stores a frame pattern that the next `MEAS_START` scans (a 3D frame);
//! `MEAS_START` without one starts 2D line scanning (`SCN_SET_LINE_SCAN` sets that pattern);
//! `MEAS_STOP` / `MEAS_ABORT` stop; `MEAS_BUSY(1)` answers once the scanner is idle (in
//! simulated time); `SCN_PROGRESS` reports the frame progress (0 % while the head turns to
//! the window).
//!
//! A frame scan takes the time a VZ-400 would ([`crate::scanner::timing`]): the head turns
//! from where the last measurement left it to `phi_min` at its fastest rate (60 deg/s by
//! default), the shorter way round, then every line costs a whole mirror sweep of the line
//! field (theta 30..130 deg by default) whatever the window's theta range, at least 1/120 s
//! and at least `phi_step / 60 deg/s`; the head stays on the last line's angle.
//!
//! `SCN_SET_RECT_FOV` is refused with an error reply (one sentence) when the pattern breaks
//! the scanner's limits: a step finer or coarser than the scenario's `theta_step_*_deg` /
//! `phi_step_*_deg`, a theta step that would need a line slower than `line_rate_min_hz`
//! (3 lines/s: at 122 kHz any theta step finer than 0.00246 deg), a theta range outside the
//! line field, or a phi range outside the convention below.
//!
//! **Windows across the frame's 0/360 deg seam**: `phi_min` lies in [0, 360) and `phi_max`
//! in `phi_min ..= phi_min + 360`; a window over the seam is given with `phi_max` beyond 360
//! (355..365 deg scans from 355 deg through 0 to 5 deg). Lines are at
//! `phi_min + j * phi_step` and their written `frame_angle` wraps: the raw angle modulo one
//! revolution (`frame_circle_count`), so a line at 361 deg reads 1 deg.

use super::world::{lock, Shared};
use crate::scenario::FieldOfView;
use bytes::BytesMut;
use onesite_vzctl::{Answer, Reply, Request, ServerCodec};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;

/// Identification string (`INST_IDENT`).
pub const INST_IDENT: &str = "VZ-400 S9999400 onesite-sim";

pub(crate) async fn serve_control(
    listener: TcpListener,
    state: Shared,
    time: watch::Receiver<f64>,
) {
    loop {
        let Ok((sock, _)) = listener.accept().await else {
            return;
        };
        tokio::spawn(connection(sock, state.clone(), time.clone()));
    }
}

fn fov_of(f: &onesite_vzctl::RectFov) -> FieldOfView {
    FieldOfView {
        theta_min_deg: f.theta_min_deg,
        theta_max_deg: f.theta_max_deg,
        theta_step_deg: f.theta_incr_deg,
        phi_min_deg: f.phi_min_deg,
        phi_max_deg: f.phi_max_deg,
        phi_step_deg: f.phi_incr_deg,
    }
}

/// Handles one request; `None` means "wait until idle, then answer `Busy(false)`".
fn handle(state: &Shared, req: &Request) -> Option<Reply> {
    let mut s = lock(state);
    let Some(sc) = s.scanner.as_mut() else {
        return Some(Reply::error("no scanner"));
    };
    let answer = match req {
        Request::MeasAbort | Request::MeasStop => {
            sc.sim.stop();
            Answer::Done
        }
        Request::MeasBusy { wait } => {
            if *wait && sc.sim.is_measuring() {
                return None;
            }
            Answer::Busy(sc.sim.is_measuring())
        }
        Request::MeasSetProg { program } => {
            sc.program = *program;
            Answer::Done
        }
        Request::ScnSetRectFov(f) | Request::ScnSetRectFovSeq { fov: f, .. } => {
            let fov = fov_of(f);
            if let Err(e) = sc.sim.check_frame(&fov) {
                return Some(Reply::error(&format!("field of view refused: {e}")));
            }
            sc.pending_fov = Some(fov);
            Answer::Done
        }
        Request::ScnSetLineScan { .. }
        | Request::ScnSetScan { .. }
        | Request::ScnAlignPhi { .. } => Answer::Done,
        Request::MeasStart => {
            match sc.pending_fov.take() {
                Some(f) => {
                    sc.sim.start_frame_scan(f);
                }
                None => sc.sim.start_line_scanning(),
            }
            Answer::Done
        }
        Request::InclAcquire { .. } => Answer::Inclination {
            roll_deg: 0.0,
            pitch_deg: 0.0,
        },
        Request::Shutdown => {
            sc.sim.stop();
            Answer::Done
        }
        Request::Get(p) => match p {
            onesite_vzctl::Property::InstIdent => Answer::Ident(INST_IDENT.into()),
            onesite_vzctl::Property::MeasProg => Answer::Program(sc.program),
            onesite_vzctl::Property::ScnProgress => Answer::Percent(
                sc.sim
                    .frame_progress()
                    .map_or(if sc.sim.is_measuring() { 0.0 } else { 100.0 }, |x| {
                        (x * 100.0).floor()
                    }),
            ),
            onesite_vzctl::Property::StorMem => Answer::Percent(0.0),
            other => Answer::Raw(sc.props.get(other.name()).cloned().or(Some("0".into()))),
        },
        Request::Set(setting) => {
            let raw = setting.clone();
            let name = raw.property().name().to_string();
            sc.props.insert(name, format!("{:?}", raw));
            Answer::Done
        }
        _ => Answer::Done,
    };
    Some(answer.to_reply())
}

async fn connection(mut sock: TcpStream, state: Shared, mut time: watch::Receiver<f64>) {
    let mut codec = ServerCodec::new();
    let mut buf = BytesMut::with_capacity(1024);
    loop {
        match sock.read_buf(&mut buf).await {
            Ok(0) | Err(_) => return,
            Ok(_) => {}
        }
        loop {
            let req = match codec.decode_request(&mut buf) {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(_) => {
                    let mut out = BytesMut::new();
                    codec.encode_reply(&Reply::error("syntax error"), &mut out);
                    if sock.write_all(&out).await.is_err() {
                        return;
                    }
                    continue;
                }
            };
            let reply = loop {
                if let Some(r) = handle(&state, &req) {
                    break r;
                }
                if time.changed().await.is_err() {
                    return;
                }
            };
            let mut out = BytesMut::new();
            codec.encode_reply(&reply, &mut out);
            if sock.write_all(&out).await.is_err() {
                return;
            }
        }
    }
}
