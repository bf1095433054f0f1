//! The tilt-encoder UDP datagram: pilepose's own small format for a tilt unit that reports its encoder
//! over UDP, stamped with the lidar's device clock (sick-sim sends it; the daemon's tilt reader reads it).
//!
//! All fields big-endian, as in CoLa B. 24 bytes:
//!
//! ```text
//! offset size field
//!  0     4    magic "TENC" (54 45 4E 43)
//!  4     1    version = 1
//!  5     1    flags: bit 0 = index pulse seen since the last datagram; other bits 0
//!  6     2    sequence number, u16, +1 per datagram, wraps
//!  8     4    device time, µs since power-up, u32 (the same clock as LMDscandata's stamps; wraps)
//! 12     4    position, encoder ticks, u32 (wraps; counting backwards from 0 gives 4294967295)
//! 16     4    speed, ticks/s, i32 (signed: negative while the count decreases)
//! 20     4    CRC-32 (IEEE, as zlib) of bytes 0..20, u32
//! ```

/// Datagram length in bytes.
pub const ENCODER_DATAGRAM_LEN: usize = 24;
const MAGIC: [u8; 4] = *b"TENC";

/// One encoder reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EncoderDatagram {
    /// Flags (bit 0: index pulse).
    pub flags: u8,
    /// Sequence number.
    pub sequence: u16,
    /// Device µs since power-up.
    pub device_time_us: u32,
    /// Position in ticks.
    pub position: u32,
    /// Speed in ticks/s.
    pub speed: i32,
}

/// Why a datagram is not an encoder datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EncoderDatagramError {
    /// Not 24 bytes.
    #[error("encoder datagram is {0} bytes, expected 24")]
    Length(usize),
    /// Does not start with "TENC".
    #[error("encoder datagram does not start with \"TENC\" (byte offset 0)")]
    Magic,
    /// A version this code does not know.
    #[error("encoder datagram version {0} at byte offset 4 is not supported (expected 1)")]
    Version(u8),
    /// The CRC does not match.
    #[error("encoder datagram CRC {found:#010x} at byte offset 20, computed {computed:#010x}")]
    Crc {
        /// On the wire.
        found: u32,
        /// Computed.
        computed: u32,
    },
}

fn be32(b: &[u8], at: usize) -> u32 {
    u32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

impl EncoderDatagram {
    /// The 24 bytes on the wire.
    pub fn encode(&self) -> [u8; ENCODER_DATAGRAM_LEN] {
        let mut b = [0u8; ENCODER_DATAGRAM_LEN];
        b[..4].copy_from_slice(&MAGIC);
        b[4] = 1;
        b[5] = self.flags;
        b[6..8].copy_from_slice(&self.sequence.to_be_bytes());
        b[8..12].copy_from_slice(&self.device_time_us.to_be_bytes());
        b[12..16].copy_from_slice(&self.position.to_be_bytes());
        b[16..20].copy_from_slice(&self.speed.to_be_bytes());
        let crc = crc32fast::hash(&b[..20]);
        b[20..].copy_from_slice(&crc.to_be_bytes());
        b
    }

    /// Reads a datagram, checking length, magic, version and CRC.
    pub fn decode(b: &[u8]) -> Result<Self, EncoderDatagramError> {
        if b.len() != ENCODER_DATAGRAM_LEN {
            return Err(EncoderDatagramError::Length(b.len()));
        }
        if b[..4] != MAGIC {
            return Err(EncoderDatagramError::Magic);
        }
        if b[4] != 1 {
            return Err(EncoderDatagramError::Version(b[4]));
        }
        let found = be32(b, 20);
        let computed = crc32fast::hash(&b[..20]);
        if found != computed {
            return Err(EncoderDatagramError::Crc { found, computed });
        }
        Ok(EncoderDatagram {
            flags: b[5],
            sequence: u16::from_be_bytes([b[6], b[7]]),
            device_time_us: be32(b, 8),
            position: be32(b, 12),
            speed: be32(b, 16) as i32,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_every_check() {
        let d = EncoderDatagram {
            flags: 1,
            sequence: 65535,
            device_time_us: u32::MAX - 5,
            position: 4_294_967_295,
            speed: -1200,
        };
        let wire = d.encode();
        assert_eq!(&wire[..8], b"TENC\x01\x01\xff\xff");
        assert_eq!(EncoderDatagram::decode(&wire), Ok(d));
        assert_eq!(
            EncoderDatagram::decode(&wire[..23]),
            Err(EncoderDatagramError::Length(23))
        );
        let mut bad = wire;
        bad[13] ^= 1;
        assert!(matches!(
            EncoderDatagram::decode(&bad),
            Err(EncoderDatagramError::Crc { .. })
        ));
        let mut v2 = wire;
        v2[4] = 2;
        assert_eq!(
            EncoderDatagram::decode(&v2),
            Err(EncoderDatagramError::Version(2))
        );
    }
}
