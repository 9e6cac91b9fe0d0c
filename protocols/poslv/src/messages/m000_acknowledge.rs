//! Message 0: acknowledge (ICD S2 Table 47; byte count 44, total 52).

use crate::error::DecodeError;
use crate::ids::{MessageId, ResponseCode};
use crate::wire::{Reader, Writer};

/// Message 0, the POS's reply to every control message. The transaction number of the
/// frame echoes the client's.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Acknowledge {
    /// ID of the message being acknowledged.
    pub message_id: MessageId,
    /// Response code (ICD Table 48).
    pub response_code: ResponseCode,
    /// New-parameters status: 0 no change, 1 some parameters changed.
    pub new_params_status: u8,
    /// Name of the rejected parameter (up to 32 characters; empty when none).
    pub rejected_parameter_name: String,
}

impl Acknowledge {
    /// Data bytes after the transaction number, before the pad.
    pub const DATA_LEN: usize = 37;
    /// Width of the parameter name field, bytes.
    pub const NAME_LEN: usize = 32;

    /// An "accepted" acknowledge of `message_id` with no parameter change reported.
    pub fn accepted(message_id: MessageId) -> Self {
        Acknowledge {
            message_id,
            response_code: ResponseCode::ACCEPTED,
            ..Default::default()
        }
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Acknowledge {
            message_id: MessageId(r.u16("message_id")?),
            response_code: ResponseCode(r.u16("response_code")?),
            new_params_status: r.u8("new_params_status")?,
            rejected_parameter_name: r.text(Self::NAME_LEN, "rejected_parameter_name")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.u16(self.message_id.0);
        w.u16(self.response_code.0);
        w.u8(self.new_params_status);
        w.text(&self.rejected_parameter_name, Self::NAME_LEN);
    }
}
