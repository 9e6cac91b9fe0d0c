//! Every POS LV group and message body decoder: the input picks the kind and ID and gives
//! the body; the crate's encoder wraps it in a valid frame (length, pad, checksum) so the
//! bytes reach the body decoder instead of stopping at the checksum.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite_poslv::{
    decode_frame, encode_group, encode_message, Group, GroupId, Message, MessageId, TimeDistance,
};

const GROUPS: [u16; 12] = [1, 2, 3, 4, 5, 6, 7, 10, 99, 12, 20000, 0];
const MESSAGES: [u16; 8] = [0, 20, 50, 52, 61, 90, 32, 54];

fuzz_target!(|data: &[u8]| {
    if data.len() < 3 {
        return;
    }
    let pick = usize::from(data[1]);
    let any_id = u16::from_le_bytes([data[1], data[2]]);
    let body = bytes::Bytes::copy_from_slice(&data[3..]);
    let encoded = if data[0] & 1 == 0 {
        let id = if data[0] & 2 == 0 {
            GROUPS[pick % GROUPS.len()]
        } else {
            any_id
        };
        encode_group(
            &Group::Unknown {
                id: GroupId(id),
                payload: body,
            },
            &TimeDistance::gps_pos(1.0, 2.0, 0.0),
        )
    } else {
        let id = if data[0] & 2 == 0 {
            MESSAGES[pick % MESSAGES.len()]
        } else {
            any_id
        };
        encode_message(
            &Message::Unknown {
                id: MessageId(id),
                payload: body,
            },
            u16::from(data[0]),
        )
    };
    if let Ok(bytes) = encoded {
        let _ = decode_frame(&bytes);
    }
    // And the raw input as a frame.
    let _ = decode_frame(data);
});
