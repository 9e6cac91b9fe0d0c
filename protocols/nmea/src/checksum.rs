//! The NMEA 0183 checksum: XOR of every character between the start character (`$` or `!`)
//! and the `*`, sent as two hexadecimal digits.

/// XOR of all bytes of `body` (the characters between the start character and `*`).
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0u8, |acc, b| acc ^ b)
}

/// Value of one ASCII hexadecimal digit (either case), or `None`.
pub(crate) fn hex_value(digit: u8) -> Option<u8> {
    match digit {
        b'0'..=b'9' => Some(digit - b'0'),
        b'A'..=b'F' => Some(digit - b'A' + 10),
        b'a'..=b'f' => Some(digit - b'a' + 10),
        _ => None,
    }
}

/// Two uppercase hexadecimal digits of `value`, as NMEA transmits them.
pub(crate) fn hex_digits(value: u8) -> [u8; 2] {
    const DIGITS: &[u8; 16] = b"0123456789ABCDEF";
    [
        DIGITS[usize::from(value >> 4)],
        DIGITS[usize::from(value & 0x0F)],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_checksum_of_gpsd_zda_example() {
        assert_eq!(checksum(b"GPZDA,160012.71,11,03,2004,-1,00"), 0x7D);
    }

    #[test]
    fn hex_round_trip() {
        for v in 0..=255u8 {
            let [h, l] = hex_digits(v);
            assert_eq!(hex_value(h).unwrap() * 16 + hex_value(l).unwrap(), v);
        }
        assert_eq!(hex_value(b'g'), None);
        assert_eq!(hex_value(b'a'), Some(10));
    }
}
