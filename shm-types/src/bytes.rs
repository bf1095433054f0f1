//! The payloads as bytes and back: what a recorder writes and a replayer reads (an MCAP channel
//! carries each sample byte for byte, so a replay feeds the scorer exactly what it saw live).
//!
//! Sound because of two facts about every [`Plain`] type, both checked: it has no padding (every
//! byte is a field's, so none is uninitialised; `layout::check` in this crate's tests), and every
//! bit pattern is a valid value (its fields are integers, floats and arrays of them; no `bool`, no
//! enum, no reference).

use crate::*;

/// A payload type that is plain bytes. Implemented here for the wire types only; `unsafe` so that
/// no other crate can claim it for a type with padding or invalid bit patterns.
///
/// # Safety
/// The type must be `#[repr(C)]` without padding, and every bit pattern of its size must be a
/// valid value.
pub unsafe trait Plain: Copy + 'static {}

// SAFETY: each is `#[repr(C)]` of integers, floats and arrays of them, without padding
// (`layout::check` walks every field; see tests/python_module.rs).
unsafe impl Plain for ScanLineHeader {}
// SAFETY: as above.
unsafe impl Plain for Beam {}
// SAFETY: as above.
unsafe impl Plain for TiltSample {}
// SAFETY: as above.
unsafe impl Plain for VehiclePose {}
// SAFETY: as above.
unsafe impl Plain for AttackCandidate {}
// SAFETY: as above.
unsafe impl Plain for AttackCandidates {}
// SAFETY: as above.
unsafe impl Plain for DaemonStatus {}
// SAFETY: as above.
unsafe impl Plain for ScoredCloudHeader {}
// SAFETY: as above.
unsafe impl Plain for ScoredPoint {}

/// A value's bytes.
pub fn of<T: Plain>(v: &T) -> &[u8] {
    // SAFETY: `T: Plain` has no padding, so all `size_of::<T>()` bytes are initialised.
    unsafe { core::slice::from_raw_parts((v as *const T).cast::<u8>(), core::mem::size_of::<T>()) }
}

/// A slice's bytes.
pub fn of_slice<T: Plain>(v: &[T]) -> &[u8] {
    // SAFETY: as in `of`, element by element; a slice has no padding between elements.
    unsafe { core::slice::from_raw_parts(v.as_ptr().cast::<u8>(), core::mem::size_of_val(v)) }
}

/// Why bytes are not a value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LengthError {
    /// What was read.
    pub what: &'static str,
    /// Bytes given.
    pub got: usize,
    /// Bytes one value needs.
    pub size: usize,
}

impl core::fmt::Display for LengthError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} bytes are not a {} ({} bytes each)",
            self.got, self.what, self.size
        )
    }
}

impl std::error::Error for LengthError {}

/// The value at the start of `b`, and the bytes after it. Any alignment.
pub fn read<T: Plain>(b: &[u8]) -> Result<(T, &[u8]), LengthError> {
    let size = core::mem::size_of::<T>();
    if b.len() < size {
        return Err(LengthError {
            what: core::any::type_name::<T>(),
            got: b.len(),
            size,
        });
    }
    // SAFETY: `size` bytes are there, `read_unaligned` needs no alignment, and every bit pattern
    // is a valid `T` (`Plain`).
    let v = unsafe { core::ptr::read_unaligned(b.as_ptr().cast::<T>()) };
    Ok((v, &b[size..]))
}

/// All of `b` as values; its length must be a whole number of them.
pub fn read_all<T: Plain>(b: &[u8]) -> Result<Vec<T>, LengthError> {
    let size = core::mem::size_of::<T>();
    if !b.len().is_multiple_of(size) {
        return Err(LengthError {
            what: core::any::type_name::<T>(),
            got: b.len(),
            size,
        });
    }
    let mut out = Vec::with_capacity(b.len() / size);
    let mut rest = b;
    while !rest.is_empty() {
        let (v, r) = read::<T>(rest)?;
        out.push(v);
        rest = r;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_go_to_bytes_and_back() {
        let pose = VehiclePose {
            stamp_ns: 123,
            position: [512_345.6, 6_543_210.9, 120.0],
            orientation: [0.0, 0.0, 0.5f64.sin(), 0.5f64.cos()],
            position_sigma_m: 0.02,
            flags: pose_flags::VALID,
        };
        let b = of(&pose);
        assert_eq!(b.len(), 72);
        assert_eq!(&b[..8], &123u64.to_le_bytes());
        // Unaligned: one byte in.
        let mut shifted = vec![0u8];
        shifted.extend_from_slice(b);
        shifted.push(7);
        let (back, rest) = read::<VehiclePose>(&shifted[1..]).unwrap();
        assert_eq!(back, pose);
        assert_eq!(rest, [7]);
        let beams = [
            Beam {
                range_m: 1.5,
                ..Default::default()
            },
            Beam {
                range_m: 2.5,
                echo: 1,
                ..Default::default()
            },
        ];
        assert_eq!(read_all::<Beam>(of_slice(&beams)).unwrap(), beams);
        let err = read_all::<Beam>(&of_slice(&beams)[..23]).unwrap_err();
        assert_eq!((err.got, err.size), (23, 12));
        assert!(read::<DaemonStatus>(&[0; 10]).is_err());
    }
}
