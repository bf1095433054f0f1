//! Typed argument readers and writers for both dialects, so that every telegram has one parser.
//!
//! CoLa B arguments are big-endian and fixed width by type, strings are `u16 length + bytes`.
//! CoLa A arguments are space-separated tokens: upper-case hex numbers without leading zeros (or
//! decimal with a `+`/`-` sign), signed values in two's complement of their width, floats as 8 hex
//! digits of their IEEE bits, strings as `<hex length> <bytes>` where the bytes may contain spaces.
//! A CoLa A telegram must therefore never be tokenised up front: the reader walks it field by field.

use std::fmt;

/// Why an argument could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArgErrorKind {
    /// The telegram ended before this field.
    UnexpectedEnd,
    /// A CoLa A token that is not a number.
    NotANumber,
    /// A number too large for the field's type.
    OutOfRange,
    /// A count larger than the bytes left could hold.
    CountTooLarge(u32),
    /// A value the field does not allow.
    InvalidValue,
    /// Bytes (CoLa B) or tokens (CoLa A) left over after the last field the command has.
    LeftOver(usize),
}

impl fmt::Display for ArgErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ArgErrorKind::UnexpectedEnd => f.write_str("telegram ends before it"),
            ArgErrorKind::NotANumber => f.write_str("not a number"),
            ArgErrorKind::OutOfRange => f.write_str("number out of range for its type"),
            ArgErrorKind::CountTooLarge(n) => {
                write!(f, "count {n} is more than the rest of the telegram holds")
            }
            ArgErrorKind::InvalidValue => f.write_str("value not allowed here"),
            ArgErrorKind::LeftOver(n) => {
                write!(f, "{n} bytes left over after the command's last argument")
            }
        }
    }
}

/// A field that could not be read, with its byte offset in the argument bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("field `{field}` at argument byte {offset}: {kind}")]
pub struct ArgError {
    /// The field being read, as the telegram listing names it.
    pub field: &'static str,
    /// Byte offset into the arguments (after the command name).
    pub offset: usize,
    /// What was wrong.
    pub kind: ArgErrorKind,
}

/// Fails when arguments are left after the last field a command has: a telegram that says more
/// than its command can is not one the driver understands, and is reported, not half-read.
pub fn all_read(r: &dyn ArgReader) -> Result<(), ArgError> {
    if r.at_end() {
        Ok(())
    } else {
        Err(ArgError {
            field: "end of arguments",
            offset: r.offset(),
            kind: ArgErrorKind::LeftOver(r.remaining()),
        })
    }
}

/// Reads typed arguments, in either dialect.
pub trait ArgReader {
    /// Current byte offset into the arguments.
    fn offset(&self) -> usize;
    /// Bytes not yet read.
    fn remaining(&self) -> usize;
    /// Whether nothing but whitespace is left.
    fn at_end(&self) -> bool;
    /// An unsigned number of at most `bits` bits.
    fn unsigned(&mut self, field: &'static str, bits: u32) -> Result<u64, ArgError>;
    /// A signed number of `bits` bits (two's complement in both dialects, or CoLa A `+`/`-` decimal).
    fn signed(&mut self, field: &'static str, bits: u32) -> Result<i64, ArgError>;
    /// An IEEE-754 single.
    fn f32(&mut self, field: &'static str) -> Result<f32, ArgError>;
    /// A string with a length prefix of `len_bits` bits (16 for variables, 8 in scan blocks).
    fn string(&mut self, field: &'static str, len_bits: u32) -> Result<Vec<u8>, ArgError>;
    /// A fixed-width name such as a channel's `DIST1` (CoLa B: `n` raw bytes; CoLa A: one token).
    fn fixed(&mut self, field: &'static str, n: usize) -> Result<Vec<u8>, ArgError>;
    /// The rest of the arguments, raw.
    fn rest(&mut self) -> Vec<u8>;
    /// Smallest wire size of one item of `bits` bits, used to bound counts before allocating.
    fn min_item_len(&self, bits: u32) -> usize;

    /// `u8`.
    fn u8(&mut self, field: &'static str) -> Result<u8, ArgError> {
        self.unsigned(field, 8).map(|v| v as u8)
    }
    /// `u16`.
    fn u16(&mut self, field: &'static str) -> Result<u16, ArgError> {
        self.unsigned(field, 16).map(|v| v as u16)
    }
    /// `n` `u16` values, appended to `out` (a scan's channel: each dialect has its fast way).
    fn u16_values(
        &mut self,
        field: &'static str,
        n: usize,
        out: &mut Vec<u16>,
    ) -> Result<(), ArgError>;
    /// `n` `u8` values, appended to `out`.
    fn u8_values(
        &mut self,
        field: &'static str,
        n: usize,
        out: &mut Vec<u8>,
    ) -> Result<(), ArgError>;
    /// `u32`.
    fn u32(&mut self, field: &'static str) -> Result<u32, ArgError> {
        self.unsigned(field, 32).map(|v| v as u32)
    }
    /// `i16`.
    fn i16(&mut self, field: &'static str) -> Result<i16, ArgError> {
        self.signed(field, 16).map(|v| v as i16)
    }
    /// `i32`.
    fn i32(&mut self, field: &'static str) -> Result<i32, ArgError> {
        self.signed(field, 32).map(|v| v as i32)
    }
    /// A count of items that each take at least `item_bits` on the wire, checked against what is left.
    fn count(&mut self, field: &'static str, item_bits: u32) -> Result<usize, ArgError> {
        let offset = self.offset();
        let n = self.u16(field)? as usize;
        let min = self.min_item_len(item_bits).max(1);
        if n.saturating_mul(min) > self.remaining() {
            return Err(ArgError {
                field,
                offset,
                kind: ArgErrorKind::CountTooLarge(n as u32),
            });
        }
        Ok(n)
    }
}

/// CoLa B argument reader.
#[derive(Debug, Clone)]
pub struct BinReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> BinReader<'a> {
    /// Reads `data` from its first byte.
    pub fn new(data: &'a [u8]) -> Self {
        BinReader { data, pos: 0 }
    }

    fn take(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], ArgError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(ArgError {
                field,
                offset: self.pos,
                kind: ArgErrorKind::UnexpectedEnd,
            }),
        }
    }
}

fn be(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0u64, |acc, &b| (acc << 8) | u64::from(b))
}

impl ArgReader for BinReader<'_> {
    fn u16_values(
        &mut self,
        field: &'static str,
        n: usize,
        out: &mut Vec<u16>,
    ) -> Result<(), ArgError> {
        let bytes = self.take(field, n.saturating_mul(2))?;
        out.extend(
            bytes
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]])),
        );
        Ok(())
    }
    fn u8_values(
        &mut self,
        field: &'static str,
        n: usize,
        out: &mut Vec<u8>,
    ) -> Result<(), ArgError> {
        out.extend_from_slice(self.take(field, n)?);
        Ok(())
    }
    fn offset(&self) -> usize {
        self.pos
    }
    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }
    fn at_end(&self) -> bool {
        self.pos >= self.data.len()
    }
    fn unsigned(&mut self, field: &'static str, bits: u32) -> Result<u64, ArgError> {
        Ok(be(self.take(field, (bits / 8) as usize)?))
    }
    fn signed(&mut self, field: &'static str, bits: u32) -> Result<i64, ArgError> {
        let raw = self.unsigned(field, bits)?;
        Ok(sign_extend(raw, bits))
    }
    fn f32(&mut self, field: &'static str) -> Result<f32, ArgError> {
        Ok(f32::from_bits(self.unsigned(field, 32)? as u32))
    }
    fn string(&mut self, field: &'static str, len_bits: u32) -> Result<Vec<u8>, ArgError> {
        let n = self.unsigned(field, len_bits)? as usize;
        Ok(self.take(field, n)?.to_vec())
    }
    fn fixed(&mut self, field: &'static str, n: usize) -> Result<Vec<u8>, ArgError> {
        Ok(self.take(field, n)?.to_vec())
    }
    fn rest(&mut self) -> Vec<u8> {
        let r = self.data[self.pos..].to_vec();
        self.pos = self.data.len();
        r
    }
    fn min_item_len(&self, bits: u32) -> usize {
        (bits / 8) as usize
    }
}

/// CoLa A argument reader.
#[derive(Debug, Clone)]
pub struct AsciiReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> AsciiReader<'a> {
    /// Reads `data` from its first byte.
    pub fn new(data: &'a [u8]) -> Self {
        AsciiReader { data, pos: 0 }
    }

    fn token(&mut self, field: &'static str) -> Result<(usize, &'a [u8]), ArgError> {
        while self.pos < self.data.len() && self.data[self.pos] == b' ' {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.data.len() && self.data[self.pos] != b' ' {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(ArgError {
                field,
                offset: start,
                kind: ArgErrorKind::UnexpectedEnd,
            });
        }
        Ok((start, &self.data[start..self.pos]))
    }

    /// A number token: `(value as i128, was it decimal-signed)`.
    fn number(&mut self, field: &'static str) -> Result<(usize, i128, bool), ArgError> {
        let (offset, tok) = self.token(field)?;
        let bad = ArgError {
            field,
            offset,
            kind: ArgErrorKind::NotANumber,
        };
        let (digits, radix, neg, signed) = match tok[0] {
            b'+' => (&tok[1..], 10, false, true),
            b'-' => (&tok[1..], 10, true, true),
            _ => (tok, 16, false, false),
        };
        if digits.is_empty() || digits.len() > 20 {
            return Err(bad);
        }
        // u64 arithmetic (i128 and char::to_digit made this the slowest step of a CoLa A scan):
        // 16 hex digits always fit; a longer decimal that overflows is out of range anyway.
        let mut v: u64 = 0;
        for &c in digits {
            let d = match c {
                b'0'..=b'9' => c - b'0',
                b'A'..=b'F' if radix == 16 => c - b'A' + 10,
                b'a'..=b'f' if radix == 16 => c - b'a' + 10,
                _ => return Err(bad),
            };
            v = match v
                .checked_mul(radix)
                .and_then(|v| v.checked_add(u64::from(d)))
            {
                Some(v) => v,
                None => {
                    return Err(ArgError {
                        field,
                        offset,
                        kind: ArgErrorKind::OutOfRange,
                    });
                }
            };
        }
        let v = i128::from(v);
        Ok((offset, if neg { -v } else { v }, signed))
    }
}

fn sign_extend(raw: u64, bits: u32) -> i64 {
    let shift = 64 - bits;
    ((raw << shift) as i64) >> shift
}

/// The value of each byte as a hex digit, 16 and up for what is not one.
const HEX_DIGIT: [u8; 256] = {
    let mut t = [0xFFu8; 256];
    let mut i = 0;
    while i < 10 {
        t[b'0' as usize + i] = i as u8;
        i += 1;
    }
    let mut i = 0;
    while i < 6 {
        t[b'A' as usize + i] = 10 + i as u8;
        t[b'a' as usize + i] = 10 + i as u8;
        i += 1;
    }
    t
};

impl AsciiReader<'_> {
    /// One unsigned hex token of at most `bits` bits: the tight loop behind the channel data of a
    /// CoLa A scan (a general token, `+`/`-` decimal included, goes through [`Self::number`]).
    fn hex_value(&mut self, field: &'static str, bits: u32) -> Result<u64, ArgError> {
        let d = self.data;
        let mut p = self.pos;
        while p < d.len() && d[p] == b' ' {
            p += 1;
        }
        let start = p;
        let mut v: u64 = 0;
        for &c in &d[start..] {
            if c == b' ' {
                break;
            }
            let digit = HEX_DIGIT[usize::from(c)];
            if digit > 15 || p - start >= 16 {
                // Not plain hex (a signed decimal, or garbage): the general reader decides.
                self.pos = start;
                return self.unsigned(field, bits);
            }
            v = (v << 4) | u64::from(digit);
            p += 1;
        }
        if p == start {
            return Err(ArgError {
                field,
                offset: start,
                kind: ArgErrorKind::UnexpectedEnd,
            });
        }
        if v >> bits != 0 {
            return Err(ArgError {
                field,
                offset: start,
                kind: ArgErrorKind::OutOfRange,
            });
        }
        self.pos = p;
        Ok(v)
    }
}

impl ArgReader for AsciiReader<'_> {
    fn u16_values(
        &mut self,
        field: &'static str,
        n: usize,
        out: &mut Vec<u16>,
    ) -> Result<(), ArgError> {
        for _ in 0..n {
            out.push(self.hex_value(field, 16)? as u16);
        }
        Ok(())
    }
    fn u8_values(
        &mut self,
        field: &'static str,
        n: usize,
        out: &mut Vec<u8>,
    ) -> Result<(), ArgError> {
        for _ in 0..n {
            out.push(self.hex_value(field, 8)? as u8);
        }
        Ok(())
    }
    fn offset(&self) -> usize {
        self.pos
    }
    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }
    fn at_end(&self) -> bool {
        self.data[self.pos..].iter().all(|&b| b == b' ')
    }
    fn unsigned(&mut self, field: &'static str, bits: u32) -> Result<u64, ArgError> {
        let (offset, v, _) = self.number(field)?;
        if v < 0 || v >= (1i128 << bits) {
            return Err(ArgError {
                field,
                offset,
                kind: ArgErrorKind::OutOfRange,
            });
        }
        Ok(v as u64)
    }
    fn signed(&mut self, field: &'static str, bits: u32) -> Result<i64, ArgError> {
        let (offset, v, decimal) = self.number(field)?;
        let out_of_range = ArgError {
            field,
            offset,
            kind: ArgErrorKind::OutOfRange,
        };
        if decimal {
            let limit = 1i128 << (bits - 1);
            if v < -limit || v >= limit {
                return Err(out_of_range);
            }
            Ok(v as i64)
        } else {
            if v >= (1i128 << bits) {
                return Err(out_of_range);
            }
            Ok(sign_extend(v as u64, bits))
        }
    }
    fn f32(&mut self, field: &'static str) -> Result<f32, ArgError> {
        let (offset, tok) = self.token(field)?;
        let bits = std::str::from_utf8(tok)
            .ok()
            .filter(|t| t.len() <= 8)
            .and_then(|t| u32::from_str_radix(t, 16).ok())
            .ok_or(ArgError {
                field,
                offset,
                kind: ArgErrorKind::NotANumber,
            })?;
        Ok(f32::from_bits(bits))
    }
    fn string(&mut self, field: &'static str, len_bits: u32) -> Result<Vec<u8>, ArgError> {
        let n = self.unsigned(field, len_bits)? as usize;
        if n == 0 {
            return Ok(Vec::new());
        }
        // Exactly one blank separates the length from the bytes, which may themselves hold blanks.
        if self.data.get(self.pos) == Some(&b' ') {
            self.pos += 1;
        }
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let Some(end) = end else {
            return Err(ArgError {
                field,
                offset: self.pos,
                kind: ArgErrorKind::UnexpectedEnd,
            });
        };
        let s = self.data[self.pos..end].to_vec();
        self.pos = end;
        Ok(s)
    }
    fn fixed(&mut self, field: &'static str, _n: usize) -> Result<Vec<u8>, ArgError> {
        Ok(self.token(field)?.1.to_vec())
    }
    fn rest(&mut self) -> Vec<u8> {
        while self.pos < self.data.len() && self.data[self.pos] == b' ' {
            self.pos += 1;
        }
        let r = self.data[self.pos..].to_vec();
        self.pos = self.data.len();
        r
    }
    fn min_item_len(&self, _bits: u32) -> usize {
        // The shortest token is one digit and its blank.
        2
    }
}

/// How a CoLa A writer renders signed numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignedStyle {
    /// Two's complement hex of the field width, as devices answer (`FFF92230`).
    Hex,
    /// `+`/`-` decimal, as drivers send requests (`-450000`).
    Decimal,
}

/// Writes typed arguments, in either dialect.
pub trait ArgWriter {
    /// An unsigned number of `bits` bits.
    fn unsigned(&mut self, v: u64, bits: u32);
    /// A signed number of `bits` bits.
    fn signed(&mut self, v: i64, bits: u32);
    /// An IEEE-754 single.
    fn f32(&mut self, v: f32);
    /// A length-prefixed string (`len_bits` 16 or 8).
    fn string(&mut self, s: &[u8], len_bits: u32);
    /// A fixed-width name (`DIST1`).
    fn fixed(&mut self, s: &[u8]);
    /// Raw bytes (already encoded for this dialect).
    fn raw(&mut self, bytes: &[u8]);

    /// `u8`.
    fn u8(&mut self, v: u8) {
        self.unsigned(u64::from(v), 8)
    }
    /// `u16`.
    fn u16(&mut self, v: u16) {
        self.unsigned(u64::from(v), 16)
    }
    /// `u32`.
    fn u32(&mut self, v: u32) {
        self.unsigned(u64::from(v), 32)
    }
    /// `i16`.
    fn i16(&mut self, v: i16) {
        self.signed(i64::from(v), 16)
    }
    /// `i32`.
    fn i32(&mut self, v: i32) {
        self.signed(i64::from(v), 32)
    }
}

/// CoLa B argument writer.
#[derive(Debug, Default, Clone)]
pub struct BinWriter {
    /// The bytes written so far.
    pub out: Vec<u8>,
}

impl ArgWriter for BinWriter {
    fn unsigned(&mut self, v: u64, bits: u32) {
        let n = (bits / 8) as usize;
        self.out.extend_from_slice(&v.to_be_bytes()[8 - n..]);
    }
    fn signed(&mut self, v: i64, bits: u32) {
        self.unsigned(v as u64, bits)
    }
    fn f32(&mut self, v: f32) {
        self.out.extend_from_slice(&v.to_bits().to_be_bytes());
    }
    fn string(&mut self, s: &[u8], len_bits: u32) {
        self.unsigned(s.len() as u64, len_bits);
        self.out.extend_from_slice(s);
    }
    fn fixed(&mut self, s: &[u8]) {
        self.out.extend_from_slice(s);
    }
    fn raw(&mut self, bytes: &[u8]) {
        self.out.extend_from_slice(bytes);
    }
}

/// CoLa A argument writer: every argument is preceded by one blank.
#[derive(Debug, Clone)]
pub struct AsciiWriter {
    /// The bytes written so far.
    pub out: Vec<u8>,
    /// How signed numbers are rendered.
    pub signed_style: SignedStyle,
}

impl AsciiWriter {
    /// A writer rendering signed numbers as `style` says.
    pub fn new(signed_style: SignedStyle) -> Self {
        AsciiWriter {
            out: Vec::new(),
            signed_style,
        }
    }
    fn hex(&mut self, v: u64) {
        use std::io::Write;
        let _ = write!(self.out, " {v:X}");
    }
}

impl ArgWriter for AsciiWriter {
    fn unsigned(&mut self, v: u64, _bits: u32) {
        self.hex(v)
    }
    fn signed(&mut self, v: i64, bits: u32) {
        match self.signed_style {
            SignedStyle::Hex => {
                let mask = if bits == 64 {
                    u64::MAX
                } else {
                    (1u64 << bits) - 1
                };
                self.hex(v as u64 & mask)
            }
            SignedStyle::Decimal => {
                use std::io::Write;
                let _ = write!(self.out, " {v:+}");
            }
        }
    }
    fn f32(&mut self, v: f32) {
        use std::io::Write;
        let _ = write!(self.out, " {:08X}", v.to_bits());
    }
    fn string(&mut self, s: &[u8], _len_bits: u32) {
        self.hex(s.len() as u64);
        if !s.is_empty() {
            self.out.push(b' ');
            self.out.extend_from_slice(s);
        }
    }
    fn fixed(&mut self, s: &[u8]) {
        self.out.push(b' ');
        self.out.extend_from_slice(s);
    }
    fn raw(&mut self, bytes: &[u8]) {
        self.out.push(b' ');
        self.out.extend_from_slice(bytes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_reads_hex_twos_complement_and_signed_decimal() {
        let mut sut = AsciiReader::new(b"FFF92230 -450000 FE0C 3F800000 B not defined 0 7");
        assert_eq!(sut.i32("start").unwrap(), -450_000);
        assert_eq!(sut.i32("start").unwrap(), -450_000);
        assert_eq!(sut.i16("layer").unwrap(), -500);
        assert_eq!(sut.f32("scale").unwrap(), 1.0);
        assert_eq!(sut.string("name", 16).unwrap(), b"not defined");
        assert_eq!(sut.string("empty", 16).unwrap(), b"");
        assert_eq!(sut.u8("last").unwrap(), 7);
        assert!(sut.at_end());
        let err = sut.u8("more").unwrap_err();
        assert_eq!(err.kind, ArgErrorKind::UnexpectedEnd);
    }

    #[test]
    fn ascii_rejects_out_of_range_and_non_numbers() {
        assert_eq!(
            AsciiReader::new(b"100").u8("x").unwrap_err().kind,
            ArgErrorKind::OutOfRange
        );
        let err = AsciiReader::new(b"  XYZ").u16("y").unwrap_err();
        assert_eq!((err.offset, err.kind), (2, ArgErrorKind::NotANumber));
    }

    #[test]
    fn ascii_number_edges() {
        let u32_of = |t: &[u8]| AsciiReader::new(t).u32("x");
        let kind = |t: &[u8]| u32_of(t).unwrap_err().kind;
        // A sign alone has no digits; twenty decimal digits are still a number, 21 are not.
        assert_eq!(kind(b"+"), ArgErrorKind::NotANumber);
        assert_eq!(kind(b"-"), ArgErrorKind::NotANumber);
        assert_eq!(u32_of(b"+00000000000000000042").unwrap(), 42);
        assert_eq!(kind(b"+000000000000000000042"), ArgErrorKind::NotANumber);
        // Hex letters in either case; the bytes next to the digit and letter ranges are not digits
        // (in the fast path's table as in the general reader).
        assert_eq!(u32_of(b"aBcD").unwrap(), 0xABCD);
        for bad in [
            &b"1/"[..],
            b"0/",
            b"/",
            b"1:",
            b"@1",
            b"1G",
            b"`1",
            b"1g",
            b"1[",
            b"+1A",
            b"+1a",
        ] {
            assert_eq!(
                kind(bad),
                ArgErrorKind::NotANumber,
                "{}",
                String::from_utf8_lossy(bad)
            );
            let mut out = Vec::new();
            let err = AsciiReader::new(bad)
                .u16_values("v", 1, &mut out)
                .unwrap_err();
            assert_eq!(
                err.kind,
                ArgErrorKind::NotANumber,
                "{}",
                String::from_utf8_lossy(bad)
            );
        }
        // Signed: decimal within ±2^(bits−1), hex as two's complement within the width.
        let i16_of = |t: &[u8]| AsciiReader::new(t).i16("y");
        assert_eq!(i16_of(b"-32768").unwrap(), i16::MIN);
        assert_eq!(i16_of(b"+32767").unwrap(), i16::MAX);
        assert_eq!(
            i16_of(b"-32769").unwrap_err().kind,
            ArgErrorKind::OutOfRange
        );
        assert_eq!(
            i16_of(b"+32768").unwrap_err().kind,
            ArgErrorKind::OutOfRange
        );
        assert_eq!(i16_of(b"8000").unwrap(), i16::MIN);
        assert_eq!(i16_of(b"10000").unwrap_err().kind, ArgErrorKind::OutOfRange);
        // Unsigned: no negative numbers.
        assert_eq!(kind(b"-1"), ArgErrorKind::OutOfRange);
        assert_eq!(u32_of(b"+4294967295").unwrap(), u32::MAX);
    }

    #[test]
    fn the_rest_of_cola_a_arguments_starts_at_their_first_byte() {
        let mut r = AsciiReader::new(b"7   ab  c ");
        r.u8("n").unwrap();
        assert_eq!(r.rest(), b"ab  c ");
        assert!(r.at_end());
        let mut r = BinReader::new(b"\x07 ab");
        r.u8("n").unwrap();
        assert_eq!(r.rest(), b" ab", "binary keeps every byte");
    }

    #[test]
    fn counts_are_checked_against_what_is_left_in_either_dialect() {
        // CoLa B: a count of 3 u16 items needs 6 bytes after it.
        let bin = [0u8, 3, 0, 1, 0, 2, 0, 3];
        let mut r = BinReader::new(&bin);
        assert_eq!(r.count("n", 16).unwrap(), 3);
        assert_eq!((r.offset(), r.remaining()), (2, 6));
        assert_eq!(
            BinReader::new(&bin[..7]).count("n", 16).unwrap_err().kind,
            ArgErrorKind::CountTooLarge(3)
        );
        // Four u8 items fit in 4 bytes (but not 4 u16 ones).
        let bin = [0u8, 4, 1, 2, 3, 4];
        assert_eq!(BinReader::new(&bin).count("n", 8).unwrap(), 4);
        assert!(BinReader::new(&bin).count("n", 16).is_err());
        let mut r = BinReader::new(&bin);
        r.u16("n").unwrap();
        let err = all_read(&r).unwrap_err();
        assert_eq!((err.offset, err.kind), (2, ArgErrorKind::LeftOver(4)));
        // CoLa A: each item takes at least a digit and a blank; errors say where.
        assert_eq!(AsciiReader::new(b"3 1 2 3").count("n", 16).unwrap(), 3);
        let mut r = AsciiReader::new(b"99 5 1 2");
        r.u8("first").unwrap();
        assert_eq!(r.offset(), 2);
        let err = r.count("n", 16).unwrap_err();
        assert_eq!((err.offset, err.kind), (2, ArgErrorKind::CountTooLarge(5)));
        assert_eq!(
            AsciiReader::new(b"4 1 2 3").count("n", 8).unwrap_err().kind,
            ArgErrorKind::CountTooLarge(4)
        );
    }

    #[test]
    fn writers_round_trip_through_readers() {
        for style in [SignedStyle::Hex, SignedStyle::Decimal] {
            let mut a = AsciiWriter::new(style);
            let mut b = BinWriter::default();
            for w in [&mut a as &mut dyn ArgWriter, &mut b] {
                w.u8(3);
                w.i32(-50_000);
                w.i16(-500);
                w.f32(0.1);
                w.string(b"a b", 16);
                w.u32(0xF472_4744);
            }
            let mut ra = AsciiReader::new(&a.out);
            let mut rb = BinReader::new(&b.out);
            for r in [&mut ra as &mut dyn ArgReader, &mut rb] {
                assert_eq!(r.u8("a").unwrap(), 3);
                assert_eq!(r.i32("b").unwrap(), -50_000);
                assert_eq!(r.i16("c").unwrap(), -500);
                assert_eq!(r.f32("d").unwrap(), 0.1);
                assert_eq!(r.string("e", 16).unwrap(), b"a b");
                assert_eq!(r.u32("f").unwrap(), 0xF472_4744);
                assert!(r.at_end());
            }
        }
    }

    #[test]
    fn channel_values_in_cola_a_read_fast_and_fall_back_for_anything_else() {
        let mut out = Vec::new();
        let mut r = AsciiReader::new(b" 0 ff FFFF +12 a0B1");
        r.u16_values("v", 5, &mut out).unwrap();
        assert_eq!(out, [0, 0xFF, 0xFFFF, 12, 0xA0B1]);
        assert!(r.at_end());
        // Too large for 16 bits, not a number, missing: each named with its offset.
        let err = |text: &[u8], n| {
            let mut out = Vec::new();
            AsciiReader::new(text)
                .u16_values("v", n, &mut out)
                .unwrap_err()
        };
        assert_eq!(err(b" 1 10000", 2).kind, ArgErrorKind::OutOfRange);
        assert_eq!(err(b" 1 10000", 2).offset, 3);
        assert_eq!(err(b" 1 1G", 2).kind, ArgErrorKind::NotANumber);
        assert_eq!(err(b" 1 ", 2).kind, ArgErrorKind::UnexpectedEnd);
        assert_eq!(err(b" 12345678901234567", 1).kind, ArgErrorKind::OutOfRange);
        let mut bytes = Vec::new();
        AsciiReader::new(b" 7F 80 FF")
            .u8_values("b", 3, &mut bytes)
            .unwrap();
        assert_eq!(bytes, [0x7F, 0x80, 0xFF]);
        assert_eq!(
            AsciiReader::new(b" 100")
                .u8_values("b", 1, &mut bytes)
                .unwrap_err()
                .kind,
            ArgErrorKind::OutOfRange
        );
    }
}
