//! multiScan/picoScan compact IMU telegrams (command id 2), little-endian, CRC-32 protected.
//!
//! Unlike a scan telegram (command id 1) an IMU telegram has no counter, no module chain and no
//! size field: it is 64 bytes, always.
//!
//! ```text
//! 0   02 02 02 02
//! 4   command id u32 = 2                 8  telegram version u32 (1)
//! 12  acceleration x, y, z f32 (m/s², gravity included)
//! 24  angular rate x, y, z f32 (rad/s)
//! 36  orientation quaternion w, x, y, z f32
//! 52  transmit time u64 µs (since 1970, sensor clock)
//! 60  CRC-32 (zlib) over bytes 0..60, u32 LE
//! ```
//!
//! The layout is SICK's (the multiScan100 / picoScan150 compact format description, and
//! sick_scan_xd's `CompactDataParser::ParseHeader`, which reads these fields in this order).

use crate::compact::{CompactError, CompactTelegram, Le};
use std::fmt;

/// The command id of an IMU telegram.
pub const COMPACT_IMU_COMMAND: u32 = 2;

/// Bytes in an IMU telegram, magic and CRC included.
pub const COMPACT_IMU_LEN: usize = 64;

/// One IMU sample as the device sends it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CompactImu {
    /// Telegram version (1).
    pub version: u32,
    /// Acceleration along the sensor's x, y, z, m/s², gravity included.
    pub acceleration: [f32; 3],
    /// Angular rate about x, y, z, rad/s.
    pub angular_rate: [f32; 3],
    /// Orientation quaternion as sent: w, x, y, z.
    pub orientation_wxyz: [f32; 4],
    /// Transmit time, µs since 1970 (sensor clock).
    pub timestamp_transmit_us: u64,
}

impl CompactImu {
    /// Decodes one whole IMU telegram (a UDP datagram, or a [`crate::Frame`] payload), CRC checked.
    pub fn decode(bytes: &[u8]) -> Result<Self, CompactError> {
        if bytes.len() < 8 {
            return Err(CompactError::Truncated {
                field: "header",
                offset: bytes.len(),
            });
        }
        if bytes[..4] != [2, 2, 2, 2] {
            return Err(CompactError::NoMagic);
        }
        let mut r = Le::new(bytes, 4);
        let command = r.u32("command id")?;
        if command != COMPACT_IMU_COMMAND {
            return Err(CompactError::Impossible {
                field: "command id",
                offset: 4,
                value: u64::from(command),
            });
        }
        if bytes.len() != COMPACT_IMU_LEN {
            // A fixed size: shorter is cut off, longer is not one telegram.
            return Err(if bytes.len() < COMPACT_IMU_LEN {
                CompactError::Truncated {
                    field: "IMU telegram",
                    offset: bytes.len(),
                }
            } else {
                CompactError::Impossible {
                    field: "IMU telegram length",
                    offset: 0,
                    value: bytes.len() as u64,
                }
            });
        }
        let found = u32::from_le_bytes([bytes[60], bytes[61], bytes[62], bytes[63]]);
        let computed = crc32fast::hash(&bytes[..60]);
        if found != computed {
            return Err(CompactError::BadCrc { found, computed });
        }
        let version = r.u32("telegram version")?;
        let mut three = |name| -> Result<[f32; 3], CompactError> {
            Ok([r.f32(name)?, r.f32(name)?, r.f32(name)?])
        };
        let acceleration = three("acceleration")?;
        let angular_rate = three("angular rate")?;
        let orientation_wxyz = [
            r.f32("orientation w")?,
            r.f32("orientation x")?,
            r.f32("orientation y")?,
            r.f32("orientation z")?,
        ];
        let timestamp_transmit_us = r.u64("transmit timestamp")?;
        Ok(CompactImu {
            version,
            acceleration,
            angular_rate,
            orientation_wxyz,
            timestamp_transmit_us,
        })
    }

    /// Encodes the telegram as a device sends it, CRC included: the inverse of [`Self::decode`].
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(COMPACT_IMU_LEN);
        out.extend_from_slice(&[2, 2, 2, 2]);
        out.extend_from_slice(&COMPACT_IMU_COMMAND.to_le_bytes());
        out.extend_from_slice(&self.version.to_le_bytes());
        let floats = self
            .acceleration
            .iter()
            .chain(&self.angular_rate)
            .chain(&self.orientation_wxyz);
        for v in floats {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.timestamp_transmit_us.to_le_bytes());
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }
}

impl fmt::Display for CompactImu {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [ax, ay, az] = self.acceleration;
        let [gx, gy, gz] = self.angular_rate;
        let [w, x, y, z] = self.orientation_wxyz;
        write!(
            f,
            "compact IMU v{} t={}µs accel ({ax:.3}, {ay:.3}, {az:.3}) m/s² rate ({gx:.4}, {gy:.4}, {gz:.4}) rad/s orientation wxyz ({w:.4}, {x:.4}, {y:.4}, {z:.4})",
            self.version, self.timestamp_transmit_us
        )
    }
}

/// A compact telegram of either kind.
#[derive(Debug, Clone, PartialEq)]
pub enum CompactMessage {
    /// Scan data (command id 1).
    Scan(CompactTelegram),
    /// An IMU sample (command id 2).
    Imu(CompactImu),
}

impl CompactMessage {
    /// Decodes one whole compact telegram of either kind, by its command id.
    pub fn decode(bytes: &[u8]) -> Result<Self, CompactError> {
        let command = bytes
            .get(4..8)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        if bytes.len() >= 4 && bytes[..4] == [2, 2, 2, 2] && command == Some(COMPACT_IMU_COMMAND) {
            CompactImu::decode(bytes).map(CompactMessage::Imu)
        } else {
            CompactTelegram::decode(bytes).map(CompactMessage::Scan)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An IMU telegram laid out field by field from SICK's description, not by our encoder: a
    /// sensor lying level and turning slowly about z.
    fn from_the_layout() -> Vec<u8> {
        let mut b = vec![0x02, 0x02, 0x02, 0x02];
        b.extend_from_slice(&[0x02, 0x00, 0x00, 0x00]); // command id 2
        b.extend_from_slice(&[0x01, 0x00, 0x00, 0x00]); // telegram version 1
        b.extend_from_slice(&0.125f32.to_le_bytes()); // acceleration x
        b.extend_from_slice(&(-0.25f32).to_le_bytes()); // y
        b.extend_from_slice(&9.8125f32.to_le_bytes()); // z: gravity
        b.extend_from_slice(&0.0f32.to_le_bytes()); // angular rate x
        b.extend_from_slice(&0.0f32.to_le_bytes()); // y
        b.extend_from_slice(&0.5f32.to_le_bytes()); // z
        b.extend_from_slice(&1.0f32.to_le_bytes()); // orientation w
        b.extend_from_slice(&0.0f32.to_le_bytes()); // x
        b.extend_from_slice(&0.0f32.to_le_bytes()); // y
        b.extend_from_slice(&0.0f32.to_le_bytes()); // z
        // 2024-05-01 12:00:00.123456 UTC in µs.
        b.extend_from_slice(&1_714_564_800_123_456u64.to_le_bytes());
        assert_eq!(b.len(), 60);
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn an_imu_telegram_from_sicks_layout_decodes_field_by_field() {
        let b = from_the_layout();
        let imu = CompactImu::decode(&b).unwrap();
        assert_eq!(imu.version, 1);
        assert_eq!(imu.acceleration, [0.125, -0.25, 9.8125]);
        assert_eq!(imu.angular_rate, [0.0, 0.0, 0.5]);
        assert_eq!(imu.orientation_wxyz, [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(imu.timestamp_transmit_us, 1_714_564_800_123_456);
        assert_eq!(imu.encode(), b, "the encoder writes SICK's layout back");
        assert_eq!(CompactMessage::decode(&b), Ok(CompactMessage::Imu(imu)));
        assert!(imu.to_string().contains("accel (0.125, -0.250, 9.812)"));
    }

    #[test]
    fn damage_is_named() {
        let good = from_the_layout();
        let mut b = good.clone();
        b[20] ^= 1;
        assert!(matches!(
            CompactImu::decode(&b),
            Err(CompactError::BadCrc { .. })
        ));
        assert_eq!(
            CompactImu::decode(&good[..40]),
            Err(CompactError::Truncated {
                field: "IMU telegram",
                offset: 40
            })
        );
        let mut long = good.clone();
        long.extend_from_slice(&[0; 4]);
        assert!(matches!(
            CompactImu::decode(&long),
            Err(CompactError::Impossible { value: 68, .. })
        ));
        let mut scan = good.clone();
        scan[4] = 1;
        assert!(matches!(
            CompactImu::decode(&scan),
            Err(CompactError::Impossible {
                field: "command id",
                value: 1,
                ..
            })
        ));
        assert_eq!(
            CompactImu::decode(&[3, 2, 2, 2, 2, 0, 0, 0]),
            Err(CompactError::NoMagic)
        );
        for n in 0..good.len() {
            let _ = CompactMessage::decode(&good[..n]);
        }
    }

    proptest::proptest! {
        #[test]
        fn any_sample_round_trips_and_any_damage_with_its_crc_fixed_decodes_or_is_named(
            f in proptest::collection::vec(proptest::num::f32::ANY, 10),
            version in proptest::prelude::any::<u32>(),
            t in proptest::prelude::any::<u64>(),
            flip in 8usize..60, bit in 0u8..8,
        ) {
            let imu = CompactImu {
                version,
                acceleration: [f[0], f[1], f[2]],
                angular_rate: [f[3], f[4], f[5]],
                orientation_wxyz: [f[6], f[7], f[8], f[9]],
                timestamp_transmit_us: t,
            };
            let b = imu.encode();
            proptest::prop_assert_eq!(b.len(), COMPACT_IMU_LEN);
            // Bitwise: NaNs compare unequal, their bits do not.
            proptest::prop_assert_eq!(CompactImu::decode(&b).unwrap().encode(), b.clone());
            let mut d = b.clone();
            d[flip] ^= 1 << bit;
            let crc = crc32fast::hash(&d[..60]);
            d[60..].copy_from_slice(&crc.to_le_bytes());
            // Past the id every byte is data: the damaged telegram still decodes, to its bytes.
            proptest::prop_assert_eq!(CompactImu::decode(&d).unwrap().encode(), d);
        }
    }
}
