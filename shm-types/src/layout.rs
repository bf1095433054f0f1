//! The payloads' layout as data: every field's name, offset and type, read off the Rust types with
//! `offset_of!`, and the Python module generated from it (`examples/python/pilepose_shm.py`).
//!
//! Why generate: a Python process built on iceoryx2's binding declares each payload as a
//! `ctypes.Structure`. Written by hand, such a declaration drifts from the Rust type the first time
//! a field is added, and iceoryx2 catches the drift only when the type name's version was bumped.
//! Generated from here, and checked by a test that the committed file is what this module writes,
//! a layout change cannot reach Python silently.
//!
//! A field left out of a table here cannot go unnoticed either: [`check`] walks each table and
//! demands that every field starts where the one before it ends, and that the last one ends where
//! the type does. That is stricter than `#[repr(C)]`: the payloads have no padding at all (their
//! `reserved` fields fill it), since padding bytes are uninitialised memory another process reads,
//! and a dropped field could otherwise hide in it.

use crate::*;
use core::mem::{align_of, offset_of, size_of};

/// A primitive a field is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prim {
    /// `u8`.
    U8,
    /// `u16`.
    U16,
    /// `u32`.
    U32,
    /// `i32`.
    I32,
    /// `u64`.
    U64,
    /// `f32`.
    F32,
    /// `f64`.
    F64,
}

impl Prim {
    /// Size (and alignment) in bytes.
    pub fn size(self) -> usize {
        match self {
            Prim::U8 => 1,
            Prim::U16 => 2,
            Prim::U32 | Prim::I32 | Prim::F32 => 4,
            Prim::U64 | Prim::F64 => 8,
        }
    }

    /// The `ctypes` type.
    pub fn ctype(self) -> &'static str {
        match self {
            Prim::U8 => "ctypes.c_uint8",
            Prim::U16 => "ctypes.c_uint16",
            Prim::U32 => "ctypes.c_uint32",
            Prim::I32 => "ctypes.c_int32",
            Prim::U64 => "ctypes.c_uint64",
            Prim::F32 => "ctypes.c_float",
            Prim::F64 => "ctypes.c_double",
        }
    }
}

/// What a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Element {
    /// A primitive.
    Prim(Prim),
    /// Another payload type of this crate, by its Rust name.
    Struct(&'static str),
}

/// One field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// The Rust name.
    pub name: &'static str,
    /// Byte offset, from `offset_of!`.
    pub offset: usize,
    /// What it holds.
    pub element: Element,
    /// Elements: 1 for a scalar, N for `[T; N]`.
    pub len: usize,
}

/// One payload type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeLayout {
    /// The Rust name.
    pub name: &'static str,
    /// The iceoryx2 type name (with its version), which both sides must agree on.
    pub type_name: &'static str,
    /// `size_of`.
    pub size: usize,
    /// `align_of`.
    pub align: usize,
    /// The fields, in declaration order.
    pub fields: Vec<Field>,
}

macro_rules! field {
    ($t:ty, $name:ident, $prim:ident) => {
        field!($t, $name, $prim, 1)
    };
    ($t:ty, $name:ident, $prim:ident, $len:expr) => {
        Field {
            name: stringify!($name),
            offset: offset_of!($t, $name),
            element: Element::Prim(Prim::$prim),
            len: $len,
        }
    };
}

fn type_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` only returns the string the `#[type_name]` attribute gave the type.
    unsafe { <T as ZeroCopySend>::type_name() }
}

fn layout<T: ZeroCopySend>(name: &'static str, fields: Vec<Field>) -> TypeLayout {
    TypeLayout {
        name,
        type_name: type_name::<T>(),
        size: size_of::<T>(),
        align: align_of::<T>(),
        fields,
    }
}

/// Every payload type, each after the types it holds.
pub fn types() -> Vec<TypeLayout> {
    vec![
        layout::<ScanLineHeader>(
            "ScanLineHeader",
            vec![
                field!(ScanLineHeader, first_beam_ns, U64),
                field!(ScanLineHeader, beam_interval_ns, F64),
                field!(ScanLineHeader, received_ns, U64),
                field!(ScanLineHeader, published_ns, U64),
                field!(ScanLineHeader, device_start_us, U64),
                field!(ScanLineHeader, device_transmit_us, U64),
                field!(ScanLineHeader, sweep_id, U64),
                field!(ScanLineHeader, sequence, U64),
                field!(ScanLineHeader, serial, U32),
                field!(ScanLineHeader, scan_counter, U16),
                field!(ScanLineHeader, telegram_counter, U16),
                field!(ScanLineHeader, start_angle_rad, F32),
                field!(ScanLineHeader, step_rad, F32),
                field!(ScanLineHeader, beam_count, U32),
                field!(ScanLineHeader, echo_count, U32),
                field!(ScanLineHeader, tilt_first_rad, F32),
                field!(ScanLineHeader, tilt_last_rad, F32),
                field!(ScanLineHeader, scans_lost_before, U32),
                field!(ScanLineHeader, flags, U32),
                field!(ScanLineHeader, scan_frequency_hz, F32),
                field!(ScanLineHeader, reserved, U32),
            ],
        ),
        layout::<Beam>(
            "Beam",
            vec![
                field!(Beam, range_m, F32),
                field!(Beam, tilt_rad, F32),
                field!(Beam, rssi, U16),
                field!(Beam, echo, U8),
                field!(Beam, reserved, U8),
            ],
        ),
        layout::<TiltSample>(
            "TiltSample",
            vec![
                field!(TiltSample, received_ns, U64),
                field!(TiltSample, device_us, U64),
                field!(TiltSample, angle_rad, F64),
                field!(TiltSample, rate_rad_s, F64),
                field!(TiltSample, ticks, U32),
                field!(TiltSample, source, U32),
                field!(TiltSample, sweep_id, U64),
            ],
        ),
        layout::<VehiclePose>(
            "VehiclePose",
            vec![
                field!(VehiclePose, stamp_ns, U64),
                field!(VehiclePose, position, F64, 3),
                field!(VehiclePose, orientation, F64, 4),
                field!(VehiclePose, position_sigma_m, F32),
                field!(VehiclePose, flags, U32),
            ],
        ),
        layout::<AttackCandidate>(
            "AttackCandidate",
            vec![
                field!(AttackCandidate, position, F64, 3),
                field!(AttackCandidate, heading_rad, F64),
                field!(AttackCandidate, score, F32),
                field!(AttackCandidate, volume_m3, F32),
                field!(AttackCandidate, quantities, F32, QUANTITIES),
                field!(AttackCandidate, coverage, F32),
                field!(AttackCandidate, reserved, U32),
            ],
        ),
        layout::<AttackCandidates>(
            "AttackCandidates",
            vec![
                field!(AttackCandidates, sweep_id, U64),
                field!(AttackCandidates, sweep_start_ns, U64),
                field!(AttackCandidates, sweep_end_ns, U64),
                field!(AttackCandidates, last_line_ns, U64),
                field!(AttackCandidates, published_ns, U64),
                field!(AttackCandidates, ground_normal, F64, 3),
                field!(AttackCandidates, ground_offset, F64),
                field!(AttackCandidates, cloud_evictions, U64),
                field!(AttackCandidates, sweeps_scored, U64),
                field!(AttackCandidates, lines_missed, U64),
                field!(AttackCandidates, cloud_origin, F64, 3),
                field!(AttackCandidates, cloud_rebases, U64),
                field!(AttackCandidates, cloud_out_of_range, U64),
                field!(AttackCandidates, mixed_pixels, U64),
                field!(AttackCandidates, poses_accepted, U64),
                field!(AttackCandidates, poses_rejected_content, U64),
                field!(AttackCandidates, poses_rejected_stamp, U64),
                field!(AttackCandidates, registration_translation, F64, 3),
                field!(AttackCandidates, registration_yaw_rad, F64),
                field!(AttackCandidates, registration_chunks, U64),
                field!(AttackCandidates, registration_held_chunks, U64),
                field!(AttackCandidates, pile_volume_m3, F32),
                field!(AttackCandidates, lines, U32),
                field!(AttackCandidates, cloud_points, U32),
                field!(AttackCandidates, pile_points, U32),
                field!(AttackCandidates, ground_points, U32),
                field!(AttackCandidates, piles, U32),
                field!(AttackCandidates, count, U32),
                field!(AttackCandidates, chosen, I32),
                field!(AttackCandidates, chosen_track, U32),
                field!(AttackCandidates, flags, U32),
                field!(AttackCandidates, method, U32),
                field!(AttackCandidates, reserved, U32),
                Field {
                    name: "candidates",
                    offset: offset_of!(AttackCandidates, candidates),
                    element: Element::Struct("AttackCandidate"),
                    len: MAX_CANDIDATES,
                },
            ],
        ),
        layout::<DaemonStatus>(
            "DaemonStatus",
            vec![
                field!(DaemonStatus, stamp_ns, U64),
                field!(DaemonStatus, connects, U64),
                field!(DaemonStatus, reconnects, U64),
                field!(DaemonStatus, frames, U64),
                field!(DaemonStatus, checksum_errors, U64),
                field!(DaemonStatus, resyncs, U64),
                field!(DaemonStatus, scans, U64),
                field!(DaemonStatus, scans_lost, U64),
                field!(DaemonStatus, duplicates, U64),
                field!(DaemonStatus, watchdog_trips, U64),
                field!(DaemonStatus, lines_published, U64),
                field!(DaemonStatus, lines_dropped, U64),
                field!(DaemonStatus, sweep_id, U64),
                field!(DaemonStatus, sweeps_scored, U64),
                field!(DaemonStatus, cloud_evictions, U64),
                field!(DaemonStatus, cloud_points, U64),
                field!(DaemonStatus, cloud_rebases, U64),
                field!(DaemonStatus, cloud_out_of_range, U64),
                field!(DaemonStatus, mixed_pixels, U64),
                field!(DaemonStatus, poses_accepted, U64),
                field!(DaemonStatus, poses_rejected_content, U64),
                field!(DaemonStatus, poses_rejected_stamp, U64),
                field!(DaemonStatus, device_restarts, U64),
                field!(DaemonStatus, disconnects, U64),
                field!(DaemonStatus, connect_failures, U64),
                field!(DaemonStatus, device_errors, U64),
                field!(DaemonStatus, tilt_datagrams, U64),
                field!(DaemonStatus, tilt_foreign, U64),
                field!(DaemonStatus, tilt_bad, U64),
                field!(DaemonStatus, scan_rate_hz, F32),
                field!(DaemonStatus, state, U32),
                field!(DaemonStatus, last_error_len, U32),
                field!(DaemonStatus, reserved, U32),
                field!(DaemonStatus, last_error, U8, ERROR_TEXT_LEN),
            ],
        ),
        layout::<ScoredCloudHeader>(
            "ScoredCloudHeader",
            vec![
                field!(ScoredCloudHeader, sweep_id, U64),
                field!(ScoredCloudHeader, last_line_ns, U64),
                field!(ScoredCloudHeader, published_ns, U64),
                field!(ScoredCloudHeader, origin, F64, 3),
                field!(ScoredCloudHeader, count, U32),
                field!(ScoredCloudHeader, reserved, U32),
            ],
        ),
        layout::<ScoredPoint>(
            "ScoredPoint",
            vec![
                field!(ScoredPoint, offset, F32, 3),
                field!(ScoredPoint, cluster, U32),
                field!(ScoredPoint, class, U8),
                field!(ScoredPoint, reserved, U8, 3),
            ],
        ),
    ]
}

/// Why a layout table does not describe its type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LayoutError {
    /// A field does not start where the one before it ends: a field is missing from the table,
    /// the order is wrong, or the type has padding there.
    Gap {
        /// The type.
        ty: &'static str,
        /// The field.
        field: &'static str,
        /// Where the field before it ends.
        expected: usize,
        /// Where `offset_of!` says it is.
        actual: usize,
    },
    /// The fields end before the type does: the last ones are missing, or it has tail padding.
    Short {
        /// The type.
        ty: &'static str,
        /// Where the last field ends.
        fields_end: usize,
        /// `size_of`.
        size: usize,
    },
    /// A field holds a type that comes later in [`types`], or is not one.
    UnknownElement {
        /// The type.
        ty: &'static str,
        /// The field.
        field: &'static str,
    },
}

impl core::fmt::Display for LayoutError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LayoutError::Gap {
                ty,
                field,
                expected,
                actual,
            } => write!(
                f,
                "{ty}.{field} is at byte {actual}, not at {expected} where the field before it ends: a field is missing from the layout table, or the type has padding"
            ),
            LayoutError::Short {
                ty,
                fields_end,
                size,
            } => write!(
                f,
                "{ty}'s fields end at byte {fields_end} of {size}: its last fields are missing from the layout table, or the type has tail padding"
            ),
            LayoutError::UnknownElement { ty, field } => {
                write!(
                    f,
                    "{ty}.{field} holds a type the table does not list before it"
                )
            }
        }
    }
}

impl std::error::Error for LayoutError {}

/// Checks that every table covers its type field by field, without padding.
pub fn check(types: &[TypeLayout]) -> Result<(), LayoutError> {
    for (i, t) in types.iter().enumerate() {
        let mut end = 0;
        for f in &t.fields {
            let size = match f.element {
                Element::Prim(p) => p.size(),
                Element::Struct(name) => {
                    let inner = types[..i].iter().find(|u| u.name == name).ok_or(
                        LayoutError::UnknownElement {
                            ty: t.name,
                            field: f.name,
                        },
                    )?;
                    inner.size
                }
            };
            if f.offset != end {
                return Err(LayoutError::Gap {
                    ty: t.name,
                    field: f.name,
                    expected: end,
                    actual: f.offset,
                });
            }
            end = f.offset + size * f.len;
        }
        if end != t.size {
            return Err(LayoutError::Short {
                ty: t.name,
                fields_end: end,
                size: t.size,
            });
        }
    }
    Ok(())
}
