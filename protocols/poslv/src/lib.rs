//! Sans-IO codec for the Applanix POS LV core binary protocol: `$GRP` data groups and `$MSG`
//! control messages (POS LV V4 ICD PUBS-ICD-000036; see `shared/reference/applanix-pos-lv.md`).
//!
//! * [`Framer`]: stream framer for TCP (control 5601, data 5602/5603) and raw recordings,
//!   `decode(&mut BytesMut) -> Result<Option<Frame>, FrameError>`, resynchronising after
//!   garbage and bad frames, with [`FramerStats`].
//! * [`decode_datagram`] / [`DatagramDecoder`]: UDP datagrams of whole frames (display port
//!   5600), through the same scanner.
//! * [`decode_frame`]: exactly one frame.
//! * [`encode_group`], [`encode_message`] (and `_into` variants appending to a buffer): frames
//!   with byte count, pad and checksum, for the simulators and the control client.
//!
//! Values keep the units of the wire (degrees, m, m/s, s) with the unit in every field name;
//! values the POS marks invalid (NaN/Inf floats, all-ones or maximum integers) are `None`.
//! No IO, no clock.
//!
//! ```
//! use bytes::BytesMut;
//! use onesite_poslv::{encode_group_into, Frame, Framer, Group, NavSolution, TimeDistance};
//!
//! // A simulator appending 200 Hz Group 1 frames to a socket buffer.
//! let mut out = BytesMut::new();
//! for i in 0..3 {
//!     let nav = NavSolution { latitude_deg: Some(44.0), heading_deg: Some(20.8), ..Default::default() };
//!     let time = TimeDistance::gps_pos(152182.0 + f64::from(i) * 0.005, 1756.0, 0.0);
//!     encode_group_into(&Group::NavSolution(nav), &time, &mut out).unwrap();
//! }
//! // A client pulling them off a TCP stream.
//! let mut framer = Framer::new();
//! while let Some(frame) = framer.decode(&mut out).unwrap() {
//!     let Frame::Group(g) = frame else { unreachable!() };
//!     assert_eq!(g.time.time1.seconds.map(|s| s.floor()), Some(152182.0));
//! }
//! assert_eq!(framer.stats().frames, 3);
//! ```
#![forbid(unsafe_code)]

mod datagram;
mod encode;
mod error;
mod frame;
mod framer;
pub mod groups;
mod ids;
pub mod messages;
mod time_tag;
mod wire;

pub use datagram::{decode_datagram, DatagramDecoder};
pub use encode::{
    encode_frame, encode_group, encode_group_into, encode_message, encode_message_into,
    MAX_ENCODED_LEN,
};
pub use error::{DecodeError, EncodeError, FrameError};
pub use frame::{
    decode_frame, Frame, GroupFrame, MessageFrame, MAX_FRAME_LEN, MIN_GROUP_LEN, MIN_MESSAGE_LEN,
    TERMINATOR,
};
pub use framer::{Framer, FramerStats, RejectedFrames};
pub use groups::{
    Event, GeneralStatus, GnssChannel, Group, ImuData, NavPerformance, NavSolution,
    PpsTimeRecovery, PrimaryGnssStatus, Versions,
};
pub use ids::{FrameKind, GroupId, MessageId, ResponseCode};
pub use messages::{
    Acknowledge, DataPortControl, GeneralInstallParams, Message, NavigationMode, ProgramControl,
};
pub use time_tag::{DistanceKind, DistanceTag, TimeBase, TimeDistance, TimeTag};
pub use wire::word_sum;
