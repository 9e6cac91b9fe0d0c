//! POS LV control port (TCP, one master, Message 0 acknowledges, 30 s simulated keep-alive)
//! and the display-port subscriptions.

use super::world::{lock, Shared, CONTROL_TIMEOUT_S};
use crate::pos_sim::ControlEffect;
use bytes::BytesMut;
use onesite_poslv::{Frame, Framer};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};
use tokio::sync::watch;

/// Accepts control clients; a second client while one is connected is closed at once.
pub(crate) async fn serve_control(
    listener: TcpListener,
    state: Shared,
    time: watch::Receiver<f64>,
) {
    let busy = Arc::new(AtomicBool::new(false));
    loop {
        let Ok((sock, _)) = listener.accept().await else {
            return;
        };
        if busy.swap(true, Ordering::SeqCst) {
            drop(sock);
            continue;
        }
        let (state, time, busy) = (state.clone(), time.clone(), busy.clone());
        tokio::spawn(async move {
            control_connection(sock, state, time).await;
            busy.store(false, Ordering::SeqCst);
        });
    }
}

async fn control_connection(mut sock: TcpStream, state: Shared, mut time: watch::Receiver<f64>) {
    let mut framer = Framer::new();
    let mut buf = BytesMut::with_capacity(4096);
    let mut last_message_s = *time.borrow();
    loop {
        tokio::select! {
            r = sock.read_buf(&mut buf) => {
                match r {
                    Ok(0) | Err(_) => return,
                    Ok(_) => {}
                }
                let mut reply = BytesMut::new();
                let mut close = false;
                loop {
                    match framer.decode(&mut buf) {
                        Ok(Some(frame @ Frame::Message(_))) => {
                            last_message_s = *time.borrow();
                            let mut s = lock(&state);
                            if let Some(p) = s.pos.as_mut() {
                                let (ack, effect) = p.handle_control(&frame);
                                reply.extend_from_slice(&ack);
                                close |= effect == ControlEffect::Disconnect;
                            }
                        }
                        Ok(Some(Frame::Group(_))) => {}
                        Ok(None) => break,
                        Err(_) => continue,
                    }
                }
                if !reply.is_empty() && sock.write_all(&reply).await.is_err() {
                    return;
                }
                if close {
                    let _ = sock.shutdown().await;
                    return;
                }
            }
            changed = time.changed() => {
                if changed.is_err() {
                    return;
                }
                if *time.borrow() - last_message_s > CONTROL_TIMEOUT_S {
                    let _ = sock.shutdown().await;
                    return;
                }
            }
        }
    }
}

/// Registers the sender of any datagram as a display-port listener.
pub(crate) async fn serve_display_subscriptions(
    udp: Arc<UdpSocket>,
    peers: Arc<Mutex<Vec<SocketAddr>>>,
) {
    let mut b = [0u8; 64];
    loop {
        let Ok((_, from)) = udp.recv_from(&mut b).await else {
            return;
        };
        let mut p = peers.lock().unwrap_or_else(|e| e.into_inner());
        if !p.contains(&from) {
            p.push(from);
        }
    }
}
