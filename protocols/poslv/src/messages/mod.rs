//! `$MSG` control messages: the [`Message`] enum, one struct per file, and the body codec.

mod m000_acknowledge;
mod m020_general_install_params;
mod m050_navigation_mode;
mod m052_data_port_control;
mod m090_program_control;

pub use m000_acknowledge::Acknowledge;
pub use m020_general_install_params::GeneralInstallParams;
pub use m050_navigation_mode::NavigationMode;
pub use m052_data_port_control::DataPortControl;
pub use m090_program_control::ProgramControl;

use bytes::Bytes;

use crate::error::{DecodeError, EncodeError};
use crate::ids::MessageId;
use crate::wire::{parse_body, Reader, Writer};

/// Bytes of a message frame before its data: `$MSG`, ID, byte count, transaction number.
pub const MESSAGE_HEADER_LEN: usize = 10;

/// A decoded `$MSG` message body. IDs without a decoder here become [`Message::Unknown`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Message {
    /// Message 0.
    Acknowledge(Acknowledge),
    /// Message 20.
    GeneralInstallParams(GeneralInstallParams),
    /// Message 50.
    NavigationMode(NavigationMode),
    /// Message 52 (primary / real-time data port).
    PrimaryDataPortControl(DataPortControl),
    /// Message 61 (secondary / logging data port).
    SecondaryDataPortControl(DataPortControl),
    /// Message 90.
    ProgramControl(ProgramControl),
    /// Any other message: its ID and the bytes between the transaction number and the
    /// checksum (data and pad).
    Unknown {
        /// Message ID.
        id: MessageId,
        /// Data and pad bytes.
        payload: Bytes,
    },
}

impl Message {
    /// The message ID this body is sent with.
    pub fn id(&self) -> MessageId {
        match self {
            Message::Acknowledge(_) => MessageId::ACKNOWLEDGE,
            Message::GeneralInstallParams(_) => MessageId::GENERAL_INSTALL_PARAMS,
            Message::NavigationMode(_) => MessageId::NAVIGATION_MODE,
            Message::PrimaryDataPortControl(_) => MessageId::PRIMARY_DATA_PORT_CONTROL,
            Message::SecondaryDataPortControl(_) => MessageId::SECONDARY_DATA_PORT_CONTROL,
            Message::ProgramControl(_) => MessageId::PROGRAM_CONTROL,
            Message::Unknown { id, .. } => *id,
        }
    }

    /// True for [`Message::Unknown`].
    pub fn is_unknown(&self) -> bool {
        matches!(self, Message::Unknown { .. })
    }

    /// Decodes the body (bytes after the transaction number up to the checksum) of `id`.
    pub(crate) fn decode_body(id: MessageId, body: Bytes) -> Result<Message, DecodeError> {
        Ok(match id {
            MessageId::ACKNOWLEDGE => Message::Acknowledge(parse(
                &body,
                Some(Acknowledge::DATA_LEN),
                Acknowledge::read,
            )?),
            MessageId::GENERAL_INSTALL_PARAMS => Message::GeneralInstallParams(parse(
                &body,
                Some(GeneralInstallParams::DATA_LEN),
                GeneralInstallParams::read,
            )?),
            MessageId::NAVIGATION_MODE => Message::NavigationMode(parse(
                &body,
                Some(NavigationMode::DATA_LEN),
                NavigationMode::read,
            )?),
            MessageId::PRIMARY_DATA_PORT_CONTROL => {
                Message::PrimaryDataPortControl(parse(&body, None, DataPortControl::read)?)
            }
            MessageId::SECONDARY_DATA_PORT_CONTROL => {
                Message::SecondaryDataPortControl(parse(&body, None, DataPortControl::read)?)
            }
            MessageId::PROGRAM_CONTROL => Message::ProgramControl(parse(
                &body,
                Some(ProgramControl::DATA_LEN),
                ProgramControl::read,
            )?),
            id => Message::Unknown { id, payload: body },
        })
    }

    /// Writes the data bytes (no pad) of this message.
    pub(crate) fn write_data(&self, w: &mut Writer<'_>) -> Result<(), EncodeError> {
        match self {
            Message::Acknowledge(m) => m.write(w),
            Message::GeneralInstallParams(m) => m.write(w),
            Message::NavigationMode(m) => m.write(w),
            Message::PrimaryDataPortControl(m) | Message::SecondaryDataPortControl(m) => {
                let count = m.check()?;
                m.write(w, count);
            }
            Message::ProgramControl(m) => m.write(w),
            Message::Unknown { payload, .. } => w.bytes(payload),
        }
        Ok(())
    }
}

fn parse<T>(
    body: &[u8],
    fixed_data_len: Option<usize>,
    read: impl FnOnce(&mut Reader<'_>) -> Result<T, DecodeError>,
) -> Result<T, DecodeError> {
    parse_body(body, MESSAGE_HEADER_LEN, fixed_data_len, read)
}

macro_rules! from_struct {
    ($($ty:ty => $variant:ident),*) => {
        $(impl From<$ty> for Message {
            fn from(value: $ty) -> Message {
                Message::$variant(value)
            }
        })*
    };
}

from_struct!(
    Acknowledge => Acknowledge,
    GeneralInstallParams => GeneralInstallParams,
    NavigationMode => NavigationMode,
    ProgramControl => ProgramControl
);
