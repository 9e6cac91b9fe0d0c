//! RXP packet decoder: the first four bytes give the id (a known one from the table, or any),
//! the rest the payload.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite_rxp::{Packet, PacketId};

const KNOWN: [(u16, u16); 40] = [
    (1, 0),
    (2, 0),
    (2, 1),
    (2, 2),
    (2, 3),
    (2, 4),
    (3, 0),
    (4, 0),
    (5, 0),
    (5, 1),
    (10, 0),
    (10, 1),
    (10, 2),
    (11, 0),
    (11, 1),
    (12, 0),
    (12, 1),
    (13, 0),
    (20, 0),
    (26, 0),
    (30, 0),
    (38, 0),
    (40, 0),
    (41, 0),
    (42, 0),
    (43, 0),
    (45, 0),
    (46, 0),
    (47, 0),
    (48, 0),
    (50, 0),
    (57, 0),
    (63, 0),
    (64, 0),
    (65, 0),
    (66, 0),
    (67, 0),
    (70, 0),
    (70, 1),
    (10005, 2),
];

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let id = if data[0] & 0x80 == 0 {
        let (m, s) = KNOWN[usize::from(data[1]) % KNOWN.len()];
        PacketId::new(m, s)
    } else {
        PacketId::new(
            u16::from_le_bytes([data[0] & 0x7F, data[1]]),
            u16::from_le_bytes([data[2], data[3]]),
        )
    };
    let payload = bytes::Bytes::copy_from_slice(&data[4..]);
    let _ = Packet::decode(id, &payload);
});
