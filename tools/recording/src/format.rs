//! The recording's channels: each carries one iceoryx2 service's samples byte for byte, as the
//! daemon's processes exchanged them (`shm_types::bytes`), so that a replay feeds the scorer
//! exactly what it saw live. `pile-view` writes them to MCAP only; its WebSocket server does not
//! offer them (Foxglove cannot decode them, and the points are on other channels).
//!
//! Each channel's schema is the payload's layout (`shm_types::layout`) as JSON, named by the
//! iceoryx2 type name with its version, so a file says what its bytes are without this code.

use shm_types::layout::{self, Element};

/// Message encoding of the raw channels: the `shm-types` payload, little-endian, no padding.
pub const ENCODING: &str = "pilepose-shm";
/// Schema encoding: the payload's layout as JSON (fields, offsets, types).
pub const SCHEMA_ENCODING: &str = "pilepose-layout-json";

/// The MCAP metadata record pile-view writes: `config` (the daemon's TOML, when it was given
/// one), `prefix`, `writer`.
pub const METADATA: &str = "pilepose";

/// Topics of the raw channels.
pub mod topics {
    /// `ScanLineHeader` bytes, then `beam_count × echo_count` `Beam`s.
    pub const SCAN_LINES: &str = "/pilepose/raw/scan_lines";
    /// `TiltSample`.
    pub const TILT: &str = "/pilepose/raw/tilt";
    /// `VehiclePose`.
    pub const VEHICLE_POSE: &str = "/pilepose/raw/vehicle_pose";
    /// `AttackCandidates`.
    pub const CANDIDATES: &str = "/pilepose/raw/candidates";
    /// `DaemonStatus`.
    pub const STATUS: &str = "/pilepose/raw/status";
    /// Every raw topic starts so.
    pub const PREFIX: &str = "/pilepose/raw/";
}

/// The schema of a raw channel: (name, data) for these payload types (a scan line is a header
/// followed by beams).
pub fn schema(types: &[&str]) -> (String, Vec<u8>) {
    let all = layout::types();
    let mut names = Vec::new();
    let mut described = Vec::new();
    for name in types {
        let Some(t) = all.iter().find(|t| t.name == *name) else {
            continue;
        };
        names.push(t.type_name);
        let fields: Vec<serde_json::Value> = t
            .fields
            .iter()
            .map(|f| {
                let element = match f.element {
                    Element::Prim(p) => format!("{p:?}").to_lowercase(),
                    Element::Struct(s) => s.to_owned(),
                };
                serde_json::json!({"name": f.name, "offset": f.offset, "type": element, "len": f.len})
            })
            .collect();
        described.push(serde_json::json!({
            "name": t.name, "type_name": t.type_name, "size": t.size, "fields": fields,
        }));
    }
    let doc = serde_json::json!({
        "encoding": "little-endian, #[repr(C)] without padding; a slice payload follows its header",
        "types": described,
    });
    (names.join("+"), doc.to_string().into_bytes())
}

/// A scan line as one message: its header's bytes, then its beams'.
pub fn scan_line(header: &shm_types::ScanLineHeader, beams: &[shm_types::Beam]) -> Vec<u8> {
    let mut out = Vec::with_capacity(112 + beams.len() * 12);
    out.extend_from_slice(shm_types::bytes::of(header));
    out.extend_from_slice(shm_types::bytes::of_slice(beams));
    out
}

/// Why a recorded scan line does not read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ScanLineError {
    /// Too short for the header, or the beams are not whole.
    Length(shm_types::bytes::LengthError),
    /// The header's beam and echo counts do not match the beams that follow.
    Count {
        /// `beam_count × echo_count`.
        header: usize,
        /// Beams in the message.
        beams: usize,
    },
}

impl std::fmt::Display for ScanLineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScanLineError::Length(e) => write!(f, "{e}"),
            ScanLineError::Count { header, beams } => {
                write!(f, "the header counts {header} beams, {beams} follow")
            }
        }
    }
}

impl std::error::Error for ScanLineError {}

/// A recorded scan line back.
pub fn read_scan_line(
    b: &[u8],
) -> Result<(shm_types::ScanLineHeader, Vec<shm_types::Beam>), ScanLineError> {
    let (h, rest) =
        shm_types::bytes::read::<shm_types::ScanLineHeader>(b).map_err(ScanLineError::Length)?;
    let beams =
        shm_types::bytes::read_all::<shm_types::Beam>(rest).map_err(ScanLineError::Length)?;
    let header = h.beam_count as usize * h.echo_count.max(1) as usize;
    if header != beams.len() {
        return Err(ScanLineError::Count {
            header,
            beams: beams.len(),
        });
    }
    Ok((h, beams))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::{Beam, ScanLineHeader};

    #[test]
    fn a_scan_line_reads_back_as_it_was_and_a_damaged_one_is_named() {
        let h = ScanLineHeader {
            sequence: 9,
            beam_count: 2,
            echo_count: 1,
            ..Default::default()
        };
        let beams = [
            Beam {
                range_m: 4.5,
                tilt_rad: 0.2,
                ..Default::default()
            },
            Beam {
                range_m: 5.5,
                tilt_rad: 0.21,
                ..Default::default()
            },
        ];
        let b = scan_line(&h, &beams);
        assert_eq!(b.len(), 112 + 24);
        assert_eq!(read_scan_line(&b).unwrap(), (h, beams.to_vec()));
        assert_eq!(
            read_scan_line(&b[..112 + 12]),
            Err(ScanLineError::Count {
                header: 2,
                beams: 1
            })
        );
        assert!(matches!(
            read_scan_line(&b[..50]),
            Err(ScanLineError::Length(_))
        ));
    }

    #[test]
    fn a_schema_names_its_types_and_their_fields() {
        let (name, data) = schema(&["ScanLineHeader", "Beam"]);
        assert_eq!(name, "pilepose::ScanLineHeader.v1+pilepose::Beam.v1");
        let doc: serde_json::Value = serde_json::from_slice(&data).unwrap();
        assert_eq!(doc["types"][1]["size"], 12);
        assert_eq!(doc["types"][1]["fields"][2]["name"], "rssi");
        assert_eq!(doc["types"][1]["fields"][2]["offset"], 8);
        assert_eq!(doc["types"][1]["fields"][2]["type"], "u16");
    }
}
