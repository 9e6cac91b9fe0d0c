//! Payloads out of a libpcap or pcapng capture: link layer (Ethernet with VLAN tags, Linux SLL, BSD
//! loopback, raw IP), IPv4/IPv6, then UDP datagrams as they are, and TCP byte streams
//! reassembled per direction in sequence order (retransmissions dropped, gaps counted).

use std::collections::HashMap;
use std::io::Read;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};

use anyhow::Context;
use pcap_file::pcap::PcapReader;
use pcap_file::DataLink;

/// One UDP datagram's payload and its flow.
pub(crate) struct Datagram {
    pub flow: String,
    pub payload: Vec<u8>,
}

/// One direction of a TCP connection, reassembled.
pub(crate) struct TcpStream {
    pub flow: String,
    pub bytes: Vec<u8>,
    /// Sequence-space bytes missing from the capture.
    pub missing_bytes: u64,
}

/// What a capture holds for the decoder.
#[derive(Default)]
pub(crate) struct Capture {
    /// UDP payloads in capture order.
    pub datagrams: Vec<Datagram>,
    /// TCP streams in order of their first packet.
    pub tcp_streams: Vec<TcpStream>,
    /// Packets read.
    pub packets: u64,
    /// Packets that were not UDP/TCP over IP, or were IP fragments.
    pub skipped_packets: u64,
    /// The file ended inside a packet record.
    pub truncated: bool,
}

#[derive(Default)]
struct TcpFlow {
    order: usize,
    syn_seq: Option<u32>,
    segments: Vec<(u32, Vec<u8>)>,
}

/// Link types whose frames [`transport`] can take apart.
fn supported(link: DataLink) -> bool {
    matches!(
        link,
        DataLink::ETHERNET
            | DataLink::LINUX_SLL
            | DataLink::NULL
            | DataLink::LOOP
            | DataLink::RAW
            | DataLink::IPV4
            | DataLink::IPV6
    )
}

fn unsupported(name: &str, link: DataLink) -> anyhow::Error {
    anyhow::anyhow!(
        "{name} has link type {}; supported are Ethernet, Linux SLL, loopback and raw IP",
        u32::from(link)
    )
}

/// Reads the whole capture `name` (classic libpcap or pcapng, told by the first bytes) from
/// `reader`.
pub(crate) fn read_capture(mut reader: impl Read, name: &str) -> anyhow::Result<Capture> {
    let mut magic = [0u8; 4];
    reader
        .read_exact(&mut magic)
        .with_context(|| format!("{name} is too short for a capture"))?;
    let reader = std::io::Cursor::new(magic).chain(reader);
    if crate::sniff::sniff(&magic) == crate::sniff::FileKind::PcapNg {
        read_pcapng(reader, name)
    } else {
        read_pcap(reader, name)
    }
}

fn read_pcap(reader: impl Read, name: &str) -> anyhow::Result<Capture> {
    let mut pcap = PcapReader::new(reader)
        .with_context(|| format!("{name} is not a readable libpcap capture"))?;
    let link = pcap.header().datalink;
    if !supported(link) {
        return Err(unsupported(name, link));
    }
    let mut capture = Capture::default();
    let mut flows: HashMap<String, TcpFlow> = HashMap::new();
    while let Some(packet) = pcap.next_packet() {
        let packet = match packet {
            Ok(p) => p,
            Err(pcap_file::PcapError::IncompleteBuffer) => {
                capture.truncated = true;
                break;
            }
            Err(e) => {
                return Err(e)
                    .with_context(|| format!("{name}: cannot read packet {}", capture.packets + 1))
            }
        };
        add_packet(&mut capture, &mut flows, link, &packet.data);
    }
    finish(capture, flows)
}

fn read_pcapng(reader: impl Read, name: &str) -> anyhow::Result<Capture> {
    use pcap_file::pcapng::{Block, PcapNgReader};
    let mut ng = PcapNgReader::new(reader)
        .with_context(|| format!("{name} is not a readable pcapng capture"))?;
    let mut capture = Capture::default();
    let mut flows: HashMap<String, TcpFlow> = HashMap::new();
    let mut links: Vec<DataLink> = Vec::new();
    while let Some(block) = ng.next_block() {
        let block = match block {
            Ok(b) => b,
            Err(pcap_file::PcapError::IncompleteBuffer) => {
                capture.truncated = true;
                break;
            }
            Err(e) => {
                return Err(e)
                    .with_context(|| format!("{name}: cannot read packet {}", capture.packets + 1))
            }
        };
        let (interface, data) = match &block {
            Block::SectionHeader(_) => {
                links.clear();
                continue;
            }
            Block::InterfaceDescription(i) => {
                if !supported(i.linktype) {
                    return Err(unsupported(name, i.linktype));
                }
                links.push(i.linktype);
                continue;
            }
            Block::EnhancedPacket(p) => (p.interface_id as usize, &p.data),
            Block::SimplePacket(p) => (0, &p.data),
            Block::Packet(p) => (usize::from(p.interface_id), &p.data),
            _ => continue,
        };
        let Some(&link) = links.get(interface) else {
            anyhow::bail!(
                "{name}: packet {} refers to interface {interface}, which is not described",
                capture.packets + 1
            );
        };
        add_packet(&mut capture, &mut flows, link, data);
    }
    finish(capture, flows)
}

/// Adds one link-layer frame of the capture.
fn add_packet(
    capture: &mut Capture,
    flows: &mut HashMap<String, TcpFlow>,
    link: DataLink,
    data: &[u8],
) {
    capture.packets += 1;
    match transport(link, data) {
        Some(Transport::Udp { flow, payload }) => capture.datagrams.push(Datagram {
            flow,
            payload: payload.to_vec(),
        }),
        Some(Transport::Tcp {
            flow,
            seq,
            syn,
            payload,
        }) => {
            let next = flows.len();
            let f = flows.entry(flow).or_insert_with(|| TcpFlow {
                order: next,
                ..Default::default()
            });
            if syn {
                f.syn_seq = Some(seq);
            }
            let data_seq = if syn { seq.wrapping_add(1) } else { seq };
            if !payload.is_empty() {
                f.segments.push((data_seq, payload.to_vec()));
            }
        }
        None => capture.skipped_packets += 1,
    }
}

/// The TCP streams reassembled, in order of their first packet.
fn finish(mut capture: Capture, flows: HashMap<String, TcpFlow>) -> anyhow::Result<Capture> {
    let mut flows: Vec<(String, TcpFlow)> = flows.into_iter().collect();
    flows.sort_by_key(|(_, f)| f.order);
    capture.tcp_streams = flows
        .into_iter()
        .filter(|(_, f)| !f.segments.is_empty())
        .map(|(flow, f)| reassemble(flow, f))
        .collect();
    Ok(capture)
}

/// Orders the segments by sequence number relative to the stream start (wrap-safe), drops
/// bytes already delivered, and counts holes.
fn reassemble(flow: String, f: TcpFlow) -> TcpStream {
    let first = f.segments[0].0;
    let start = match f.syn_seq {
        Some(syn) => syn.wrapping_add(1),
        None => f
            .segments
            .iter()
            .map(|(s, _)| s.wrapping_sub(first) as i32)
            .min()
            .map_or(first, |d| first.wrapping_add(d as u32)),
    };
    let mut segments: Vec<(i64, Vec<u8>)> = f
        .segments
        .into_iter()
        .map(|(s, data)| (i64::from(s.wrapping_sub(start) as i32), data))
        .collect();
    segments.sort_by_key(|(off, _)| *off);
    let mut bytes = Vec::new();
    let mut next: i64 = 0;
    let mut missing_bytes = 0u64;
    for (off, data) in segments {
        let end = off + data.len() as i64;
        if end <= next {
            continue;
        }
        if off > next {
            missing_bytes += (off - next) as u64;
            next = off;
        }
        let skip = usize::try_from(next - off).unwrap_or(0);
        bytes.extend_from_slice(&data[skip..]);
        next = end;
    }
    TcpStream {
        flow,
        bytes,
        missing_bytes,
    }
}

enum Transport<'a> {
    Udp {
        flow: String,
        payload: &'a [u8],
    },
    Tcp {
        flow: String,
        seq: u32,
        syn: bool,
        payload: &'a [u8],
    },
}

fn transport(link: DataLink, frame: &[u8]) -> Option<Transport<'_>> {
    let ip = match link {
        DataLink::ETHERNET => {
            let mut at = 12;
            let mut ethertype = u16::from_be_bytes([*frame.get(at)?, *frame.get(at + 1)?]);
            while ethertype == 0x8100 || ethertype == 0x88a8 {
                at += 4;
                ethertype = u16::from_be_bytes([*frame.get(at)?, *frame.get(at + 1)?]);
            }
            frame.get(at + 2..)?
        }
        DataLink::LINUX_SLL => frame.get(16..)?,
        DataLink::NULL | DataLink::LOOP => frame.get(4..)?,
        _ => frame,
    };
    let (src, dst, proto, payload) = match ip.first()? >> 4 {
        4 => {
            let ihl = usize::from(ip[0] & 0x0f) * 4;
            let total = usize::from(u16::from_be_bytes([*ip.get(2)?, *ip.get(3)?]));
            let frag = u16::from_be_bytes([*ip.get(6)?, *ip.get(7)?]);
            if frag & 0x3fff != 0 || ihl < 20 {
                return None; // a fragment, or a broken header
            }
            let src = IpAddr::V4(Ipv4Addr::from(<[u8; 4]>::try_from(ip.get(12..16)?).ok()?));
            let dst = IpAddr::V4(Ipv4Addr::from(<[u8; 4]>::try_from(ip.get(16..20)?).ok()?));
            (src, dst, *ip.get(9)?, ip.get(ihl..total.min(ip.len()))?)
        }
        6 => {
            let len = usize::from(u16::from_be_bytes([*ip.get(4)?, *ip.get(5)?]));
            let src = IpAddr::V6(Ipv6Addr::from(<[u8; 16]>::try_from(ip.get(8..24)?).ok()?));
            let dst = IpAddr::V6(Ipv6Addr::from(<[u8; 16]>::try_from(ip.get(24..40)?).ok()?));
            (src, dst, *ip.get(6)?, ip.get(40..(40 + len).min(ip.len()))?)
        }
        _ => return None,
    };
    let port = |at: usize| {
        Some(u16::from_be_bytes([
            *payload.get(at)?,
            *payload.get(at + 1)?,
        ]))
    };
    let flow = |sp, dp| {
        format!(
            "{} > {}",
            SocketAddr::new(src, sp),
            SocketAddr::new(dst, dp)
        )
    };
    match proto {
        17 => {
            let len = usize::from(port(4)?);
            // max then min: clamp panics when a short datagram puts its bounds out of order.
            let data = payload.get(8..len.max(8).min(payload.len()))?;
            Some(Transport::Udp {
                flow: flow(port(0)?, port(2)?),
                payload: data,
            })
        }
        6 => {
            let seq = u32::from_be_bytes(payload.get(4..8)?.try_into().ok()?);
            let offset = usize::from(payload.get(12)? >> 4) * 4;
            let syn = payload.get(13)? & 0x02 != 0;
            let data = payload.get(offset.max(20)..)?;
            Some(Transport::Tcp {
                flow: flow(port(0)?, port(2)?),
                seq,
                syn,
                payload: data,
            })
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A raw IPv4 packet of 20 header bytes and `udp` as its UDP part.
    fn raw_ipv4_udp(udp: &[u8]) -> Vec<u8> {
        let total = (20 + udp.len()) as u16;
        let mut ip = vec![
            0x45, 0, 0, 0, 0, 0, 0, 0, 64, 17, 0, 0, 127, 0, 0, 1, 127, 0, 0, 1,
        ];
        ip[2..4].copy_from_slice(&total.to_be_bytes());
        ip.extend_from_slice(udp);
        ip
    }

    #[test]
    fn a_udp_part_shorter_than_its_header_is_skipped_not_a_panic() {
        // Six bytes of UDP (ports and length, no checksum): before, `clamp(8, 6)` panicked.
        let short = raw_ipv4_udp(&[0x15, 0xb3, 0x15, 0xb4, 0, 6]);
        assert!(transport(DataLink::RAW, &short).is_none());
        let whole = raw_ipv4_udp(&[0x15, 0xb3, 0x15, 0xb4, 0, 12, 0, 0, b'$', b'G', b'R', b'P']);
        match transport(DataLink::RAW, &whole) {
            Some(Transport::Udp { flow, payload }) => {
                assert_eq!(flow, "127.0.0.1:5555 > 127.0.0.1:5556");
                assert_eq!(payload, b"$GRP");
            }
            _ => panic!("the datagram is not read"),
        }
    }
}
