//! Field access shared by the packet layouts: one trait per wire value type, and the
//! `fixed_packet!` macro that turns a layout table into a struct with decode and encode.

use crate::bits::{BitReader, BitWriter};
use crate::error::DecodeError;
use crate::id::PacketId;

/// A value stored in a bit field of a given width.
pub(crate) trait Field: Sized {
    /// Reads the field; `None` when it does not fit in the payload.
    fn read(r: &BitReader<'_>, offset: usize, width: u32) -> Option<Self>;
    /// Writes the field (values wider than the field are truncated to its width).
    fn write(&self, w: &mut BitWriter, offset: usize, width: u32);
}

macro_rules! unsigned_field {
    ($($t:ty),*) => {$(
        impl Field for $t {
            fn read(r: &BitReader<'_>, offset: usize, width: u32) -> Option<Self> {
                r.uint(offset, width).map(|v| v as $t)
            }
            fn write(&self, w: &mut BitWriter, offset: usize, width: u32) {
                w.put_uint(offset, width, u64::from(*self));
            }
        }
    )*};
}
unsigned_field!(u8, u16, u32, u64);

macro_rules! signed_field {
    ($($t:ty),*) => {$(
        impl Field for $t {
            fn read(r: &BitReader<'_>, offset: usize, width: u32) -> Option<Self> {
                r.int(offset, width).map(|v| v as $t)
            }
            fn write(&self, w: &mut BitWriter, offset: usize, width: u32) {
                w.put_int(offset, width, i64::from(*self));
            }
        }
    )*};
}
signed_field!(i8, i16, i32, i64);

impl Field for f32 {
    fn read(r: &BitReader<'_>, offset: usize, _width: u32) -> Option<Self> {
        r.f32(offset)
    }
    fn write(&self, w: &mut BitWriter, offset: usize, _width: u32) {
        w.put_f32(offset, *self);
    }
}

impl Field for f64 {
    fn read(r: &BitReader<'_>, offset: usize, _width: u32) -> Option<Self> {
        r.f64(offset)
    }
    fn write(&self, w: &mut BitWriter, offset: usize, _width: u32) {
        w.put_f64(offset, *self);
    }
}

impl Field for bool {
    fn read(r: &BitReader<'_>, offset: usize, width: u32) -> Option<Self> {
        r.uint(offset, width).map(|v| v != 0)
    }
    fn write(&self, w: &mut BitWriter, offset: usize, width: u32) {
        w.put_uint(offset, width, u64::from(*self));
    }
}

/// `char[n]` fields: the width is given in bits (8 * n).
impl Field for String {
    fn read(r: &BitReader<'_>, offset: usize, width: u32) -> Option<Self> {
        r.text(offset, width as usize / 8)
    }
    fn write(&self, w: &mut BitWriter, offset: usize, width: u32) {
        w.put_text(offset, width as usize / 8, self);
    }
}

/// Reads one field or reports which one is missing.
pub(crate) fn read<T: Field>(
    r: &BitReader<'_>,
    id: PacketId,
    field: &'static str,
    offset: usize,
    width: u32,
) -> Result<T, DecodeError> {
    T::read(r, offset, width).ok_or(DecodeError::Truncated {
        id,
        field,
        offset,
        end: offset + width as usize,
        have_bits: r.len_bits(),
    })
}

/// Declares a fixed-layout packet: `name: Type = offset, width;` per field (widths in bits;
/// `String` fields give 8 * their char count).
macro_rules! fixed_packet {
    (
        $(#[$meta:meta])*
        $name:ident = $id:expr, bits = $bits:expr;
        $( $(#[$fmeta:meta])* $field:ident : $ty:ty = $off:expr, $width:expr; )*
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Default)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize))]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl $name {
            /// The packet id.
            pub const ID: $crate::id::PacketId = $id;
            /// Payload length in bits of this layout.
            pub const BITS: usize = $bits;

            /// Decodes the payload (longer payloads of newer sub ids: the tail is ignored).
            pub fn decode(
                r: &$crate::bits::BitReader<'_>,
            ) -> Result<Self, $crate::error::DecodeError> {
                Ok(Self {
                    $( $field: $crate::packet::field::read(
                        r, Self::ID, stringify!($field), $off, $width)?, )*
                })
            }
        }

        impl $crate::packet::Body for $name {
            fn id(&self) -> $crate::id::PacketId {
                Self::ID
            }
            fn encode(&self, w: &mut $crate::bits::BitWriter) {
                w.reserve_bits(Self::BITS);
                $( $crate::packet::field::Field::write(&self.$field, w, $off, $width); )*
            }
        }
    };
}
pub(crate) use fixed_packet;
