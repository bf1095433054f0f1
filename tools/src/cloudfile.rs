//! Point-cloud files for `pile-eval`: PLY (ascii, binary little and big endian), PCD (ascii and
//! binary) and XYZ text. Only x, y and z are read; every other property (a label, intensity,
//! normals) is skipped. Errors name the file and the line or byte offset; nothing here panics on
//! input.

use glam::DVec3;
use scorer::frame::LocalFrame;
use std::fmt;

/// Why a cloud file cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CloudError {
    /// The file could not be read.
    Io {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
    /// A problem on a line of text (header or ascii data).
    Line {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A problem in binary data.
    Offset {
        /// The file.
        path: String,
        /// Byte offset from the start of the file.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// The format could not be told, or is not supported.
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for CloudError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CloudError::Io { path, message } => write!(f, "{path}: cannot read: {message}"),
            CloudError::Line {
                path,
                line,
                message,
            } => write!(f, "{path}: line {line}: {message}"),
            CloudError::Offset {
                path,
                offset,
                message,
            } => write!(f, "{path}: byte offset {offset}: {message}"),
            CloudError::Format { path, message } => write!(f, "{path}: {message}"),
        }
    }
}

impl std::error::Error for CloudError {}

/// Reads a cloud file, choosing the format by extension, else by its first bytes.
pub fn read(path: &str) -> Result<Vec<DVec3>, CloudError> {
    let bytes = std::fs::read(path).map_err(|e| CloudError::Io {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    parse(&bytes, path)
}

/// The local frame a file names (`comment origin x y z heading-rad h` in a PLY header,
/// `# origin …` in a PCD header or at the top of an XYZ file, as the daemon's snapshots and
/// `pile-eval --export` write it; without `heading-rad h`, as files before it were written, the
/// world's axes), if any.
pub fn frame_comment(bytes: &[u8]) -> Option<LocalFrame> {
    // The header: a PLY's up to end_header, a PCD's up to DATA, an XYZ file's first lines.
    let head = &bytes[..bytes.len().min(4096)];
    let end = if bytes.starts_with(b"ply") {
        head.windows(10).position(|w| w == b"end_header")?
    } else {
        head.windows(4)
            .position(|w| w == b"DATA")
            .unwrap_or(head.len())
    };
    let header = String::from_utf8_lossy(&head[..end]);
    let word = scorer::report::ORIGIN_COMMENT;
    header.lines().take(64).find_map(|l| {
        let w: Vec<&str> = l.split_whitespace().collect();
        let (xyz, heading) = match w.as_slice() {
            ["comment" | "#", o, x, y, z] if *o == word => ([*x, *y, *z], "0"),
            ["comment" | "#", o, x, y, z, h, yaw]
                if *o == word && *h == scorer::report::HEADING_WORD =>
            {
                ([*x, *y, *z], *yaw)
            }
            _ => return None,
        };
        let [x, y, z] = xyz.map(|v| v.parse::<f64>().ok());
        let p = DVec3::new(x?, y?, z?);
        let yaw: f64 = heading.parse().ok()?;
        (p.is_finite() && yaw.is_finite()).then(|| LocalFrame::new(p, yaw))
    })
}

/// Parses a cloud from bytes (`path` names it in errors).
pub fn parse(bytes: &[u8], path: &str) -> Result<Vec<DVec3>, CloudError> {
    let lower = path.to_ascii_lowercase();
    if lower.ends_with(".ply") || bytes.starts_with(b"ply") {
        parse_ply(bytes, path)
    } else if lower.ends_with(".pcd")
        || bytes.starts_with(b"# .PCD")
        || bytes.starts_with(b"VERSION")
    {
        parse_pcd(bytes, path)
    } else {
        parse_xyz(bytes, path)
    }
}

/// One scalar type of PLY or PCD.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn ply(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn pcd(kind: &str, size: usize) -> Option<Scalar> {
        Some(match (kind, size) {
            ("I", 1) => Scalar::I8,
            ("U", 1) => Scalar::U8,
            ("I", 2) => Scalar::I16,
            ("U", 2) => Scalar::U16,
            ("I", 4) => Scalar::I32,
            ("U", 4) => Scalar::U32,
            ("F", 4) => Scalar::F32,
            ("F", 8) => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Reads one value; `None` past the end.
    fn read(self, b: &[u8], big: bool) -> Option<f64> {
        let b = b.get(..self.size())?;
        let mut a = [0u8; 8];
        a[..b.len()].copy_from_slice(b);
        if big {
            a[..b.len()].reverse();
        }
        Some(match self {
            Scalar::I8 => f64::from(a[0] as i8),
            Scalar::U8 => f64::from(a[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes([a[0], a[1]])),
            Scalar::U16 => f64::from(u16::from_le_bytes([a[0], a[1]])),
            Scalar::I32 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::U32 => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::F32 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
}

/// Header lines with their 1-based line numbers, and the byte offset where the data starts.
type Header<'a> = (Vec<(usize, &'a str)>, usize);

/// The header lines of a text header, each with its 1-based line number, and the byte offset
/// where the data starts (after the line `end`).
fn header_lines<'a>(
    bytes: &'a [u8],
    path: &str,
    is_end: impl Fn(&str) -> bool,
) -> Result<Header<'a>, CloudError> {
    let mut lines = Vec::new();
    let mut at = 0;
    let mut n = 0;
    while at < bytes.len() {
        n += 1;
        let end = bytes[at..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| at + p);
        let line = std::str::from_utf8(&bytes[at..end])
            .map_err(|_| CloudError::Line {
                path: path.to_owned(),
                line: n,
                message: "the header is not text".into(),
            })?
            .trim_end_matches('\r');
        at = (end + 1).min(bytes.len());
        if is_end(line) {
            lines.push((n, line));
            return Ok((lines, at));
        }
        lines.push((n, line));
        if n > 10_000 {
            break;
        }
    }
    Err(CloudError::Format {
        path: path.to_owned(),
        message: "the header never ends".into(),
    })
}

struct PlyElement {
    name: String,
    count: usize,
    /// (name, scalar, list count type if a list).
    props: Vec<(String, Scalar, Option<Scalar>)>,
}

fn parse_ply(bytes: &[u8], path: &str) -> Result<Vec<DVec3>, CloudError> {
    let (lines, data_at) = header_lines(bytes, path, |l| l.trim() == "end_header")?;
    let line_err = |line: usize, message: String| CloudError::Line {
        path: path.to_owned(),
        line,
        message,
    };
    if lines.first().map(|l| l.1.trim()) != Some("ply") {
        return Err(line_err(1, "a PLY file starts with the line `ply`".into()));
    }
    let mut format = None;
    let mut elements: Vec<PlyElement> = Vec::new();
    for &(n, line) in &lines[1..] {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => 0,
                    "binary_little_endian" => 1,
                    "binary_big_endian" => 2,
                    other => return Err(line_err(n, format!("unknown format {other:?}"))),
                })
            }
            ["comment", ..] | ["obj_info", ..] | ["end_header"] | [] => {}
            ["element", name, count] => {
                let count = count
                    .parse()
                    .map_err(|_| line_err(n, format!("element count {count:?} is not a number")))?;
                elements.push(PlyElement {
                    name: (*name).to_owned(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", ct, vt, name] => {
                let (Some(c), Some(v)) = (Scalar::ply(ct), Scalar::ply(vt)) else {
                    return Err(line_err(n, format!("unknown list types {ct:?} {vt:?}")));
                };
                let Some(e) = elements.last_mut() else {
                    return Err(line_err(n, "a property before any element".into()));
                };
                e.props.push(((*name).to_owned(), v, Some(c)));
            }
            ["property", t, name] => {
                let Some(s) = Scalar::ply(t) else {
                    return Err(line_err(n, format!("unknown property type {t:?}")));
                };
                let Some(e) = elements.last_mut() else {
                    return Err(line_err(n, "a property before any element".into()));
                };
                e.props.push(((*name).to_owned(), s, None));
            }
            _ => return Err(line_err(n, format!("cannot read header line {line:?}"))),
        }
    }
    let Some(format) = format else {
        return Err(line_err(2, "no `format` line".into()));
    };
    let Some(vi) = elements.iter().position(|e| e.name == "vertex") else {
        return Err(CloudError::Format {
            path: path.to_owned(),
            message: "no `element vertex`".into(),
        });
    };
    let col = |name: &str| elements[vi].props.iter().position(|p| p.0 == name);
    let (Some(xi), Some(yi), Some(zi)) = (col("x"), col("y"), col("z")) else {
        return Err(CloudError::Format {
            path: path.to_owned(),
            message: "the vertex element needs properties x, y and z".into(),
        });
    };
    if elements[vi].props[xi].2.is_some()
        || elements[vi].props[yi].2.is_some()
        || elements[vi].props[zi].2.is_some()
    {
        return Err(CloudError::Format {
            path: path.to_owned(),
            message: "x, y and z must be scalars, not lists".into(),
        });
    }
    let mut out = Vec::with_capacity(elements[vi].count.min(bytes.len() / 3));
    if format == 0 {
        // ASCII: one element instance per line, elements in header order.
        let text = std::str::from_utf8(&bytes[data_at..]).map_err(|e| CloudError::Offset {
            path: path.to_owned(),
            offset: data_at + e.valid_up_to(),
            message: "ascii data is not text".into(),
        })?;
        let first_line = lines.last().map_or(0, |l| l.0) + 1;
        let mut rows = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        for (ei, e) in elements.iter().enumerate() {
            for _ in 0..e.count {
                let Some((k, row)) = rows.next() else {
                    return Err(line_err(
                        first_line + text.lines().count(),
                        format!("the file ends inside element {:?}", e.name),
                    ));
                };
                if ei != vi {
                    continue;
                }
                let vals: Vec<&str> = row.split_whitespace().collect();
                let get = |i: usize| -> Result<f64, CloudError> {
                    vals.get(i)
                        .and_then(|v| v.parse::<f64>().ok())
                        .ok_or_else(|| {
                            line_err(first_line + k, format!("column {} is not a number", i + 1))
                        })
                };
                let p = DVec3::new(get(xi)?, get(yi)?, get(zi)?);
                if p.is_finite() {
                    out.push(p);
                }
            }
        }
        return Ok(out);
    }
    let big = format == 2;
    let mut at = data_at;
    let short = |at: usize, what: &str| CloudError::Offset {
        path: path.to_owned(),
        offset: at,
        message: format!("the file ends inside {what}"),
    };
    for (ei, e) in elements.iter().enumerate() {
        if e.props.is_empty() {
            continue; // takes no bytes, however many there are
        }
        for _ in 0..e.count {
            let mut xyz = [0.0; 3];
            for (pi, (_, s, list)) in e.props.iter().enumerate() {
                match list {
                    Some(ct) => {
                        let n = ct
                            .read(&bytes[at.min(bytes.len())..], big)
                            .ok_or_else(|| short(at, "a list count"))?;
                        if !(0.0..=1e7).contains(&n) {
                            return Err(CloudError::Offset {
                                path: path.to_owned(),
                                offset: at,
                                message: format!("list count {n} is impossible"),
                            });
                        }
                        at += ct.size() + n as usize * s.size();
                        if at > bytes.len() {
                            return Err(short(at, "a list"));
                        }
                    }
                    None => {
                        let v = s
                            .read(&bytes[at.min(bytes.len())..], big)
                            .ok_or_else(|| short(at, &format!("element {:?}", e.name)))?;
                        if ei == vi {
                            if pi == xi {
                                xyz[0] = v;
                            } else if pi == yi {
                                xyz[1] = v;
                            } else if pi == zi {
                                xyz[2] = v;
                            }
                        }
                        at += s.size();
                    }
                }
            }
            let p = DVec3::from(xyz);
            if ei == vi && p.is_finite() {
                out.push(p);
            }
        }
    }
    Ok(out)
}

fn parse_pcd(bytes: &[u8], path: &str) -> Result<Vec<DVec3>, CloudError> {
    let (lines, data_at) = header_lines(bytes, path, |l| l.starts_with("DATA"))?;
    let line_err = |line: usize, message: String| CloudError::Line {
        path: path.to_owned(),
        line,
        message,
    };
    let mut fields: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut types: Vec<String> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let mut points: Option<usize> = None;
    let mut data = "";
    let mut data_line = 0;
    for &(n, line) in &lines {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        let nums = |what: &str| -> Result<Vec<usize>, CloudError> {
            rest.iter()
                .map(|v| {
                    v.parse::<usize>()
                        .map_err(|_| line_err(n, format!("{what} {v:?} is not a count")))
                })
                .collect()
        };
        match key {
            k if k.starts_with('#') => {}
            "VERSION" | "VIEWPOINT" | "WIDTH" | "HEIGHT" => {}
            "FIELDS" => fields = rest.iter().map(|s| (*s).to_owned()).collect(),
            "SIZE" => sizes = nums("SIZE")?,
            "TYPE" => types = rest.iter().map(|s| (*s).to_owned()).collect(),
            "COUNT" => counts = nums("COUNT")?,
            "POINTS" => points = nums("POINTS")?.first().copied(),
            "DATA" => {
                data = rest.first().copied().unwrap_or("");
                data_line = n;
            }
            other => return Err(line_err(n, format!("unknown header key {other:?}"))),
        }
    }
    if counts.is_empty() {
        counts = vec![1; fields.len()];
    }
    if sizes.len() != fields.len() || types.len() != fields.len() || counts.len() != fields.len() {
        return Err(CloudError::Format {
            path: path.to_owned(),
            message: format!(
                "FIELDS, SIZE, TYPE and COUNT disagree ({}, {}, {}, {} entries)",
                fields.len(),
                sizes.len(),
                types.len(),
                counts.len()
            ),
        });
    }
    let scalars: Vec<Scalar> = types
        .iter()
        .zip(&sizes)
        .map(|(t, s)| {
            Scalar::pcd(t, *s).ok_or_else(|| CloudError::Format {
                path: path.to_owned(),
                message: format!("unsupported field type {t} of size {s}"),
            })
        })
        .collect::<Result<_, _>>()?;
    let index = |name: &str| fields.iter().position(|f| f == name);
    let (Some(xi), Some(yi), Some(zi)) = (index("x"), index("y"), index("z")) else {
        return Err(CloudError::Format {
            path: path.to_owned(),
            message: "FIELDS needs x, y and z".into(),
        });
    };
    let points = points.ok_or_else(|| CloudError::Format {
        path: path.to_owned(),
        message: "no POINTS line".into(),
    })?;
    let mut out = Vec::with_capacity(points.min(bytes.len() / 3));
    match data {
        "ascii" => {
            let text = std::str::from_utf8(&bytes[data_at..]).map_err(|e| CloudError::Offset {
                path: path.to_owned(),
                offset: data_at + e.valid_up_to(),
                message: "ascii data is not text".into(),
            })?;
            // Column of each field's first value.
            let mut col = Vec::with_capacity(fields.len());
            let mut c = 0usize;
            for n in &counts {
                col.push(c);
                c = c.saturating_add(*n);
            }
            for (k, row) in text
                .lines()
                .filter(|l| !l.trim().is_empty())
                .take(points)
                .enumerate()
            {
                let vals: Vec<&str> = row.split_whitespace().collect();
                let get = |f: usize| -> Result<f64, CloudError> {
                    let v = vals.get(col[f]).ok_or_else(|| {
                        line_err(
                            data_line + 1 + k,
                            format!("no column for field {}", fields[f]),
                        )
                    })?;
                    // Organised clouds mark missing points with nan.
                    if v.eq_ignore_ascii_case("nan") {
                        return Ok(f64::NAN);
                    }
                    v.parse::<f64>()
                        .map_err(|_| line_err(data_line + 1 + k, format!("{v:?} is not a number")))
                };
                let p = DVec3::new(get(xi)?, get(yi)?, get(zi)?);
                if p.is_finite() {
                    out.push(p);
                }
            }
        }
        "binary" => {
            let mut offs = Vec::with_capacity(fields.len());
            let mut stride = 0usize;
            for (s, n) in scalars.iter().zip(&counts) {
                offs.push(stride);
                stride = s
                    .size()
                    .checked_mul(*n)
                    .and_then(|b| stride.checked_add(b))
                    .filter(|&b| b <= bytes.len())
                    .ok_or_else(|| CloudError::Format {
                        path: path.to_owned(),
                        message: "a point is larger than the whole file (COUNT/SIZE)".into(),
                    })?;
            }
            for k in 0..points {
                let at = k
                    .checked_mul(stride)
                    .and_then(|o| o.checked_add(data_at))
                    .unwrap_or(usize::MAX);
                let rec = at
                    .checked_add(stride)
                    .and_then(|end| bytes.get(at..end))
                    .ok_or_else(|| CloudError::Offset {
                        path: path.to_owned(),
                        offset: at,
                        message: format!("the file ends inside point {k} of {points}"),
                    })?;
                let get = |f: usize| {
                    rec.get(offs[f]..)
                        .and_then(|r| scalars[f].read(r, false))
                        .unwrap_or(f64::NAN)
                };
                let p = DVec3::new(get(xi), get(yi), get(zi));
                if p.is_finite() {
                    out.push(p);
                }
            }
        }
        "binary_compressed" => {
            return Err(line_err(
                data_line,
                "DATA binary_compressed is not supported (convert with pcl_convert_pcd_ascii_binary)".into(),
            ));
        }
        other => return Err(line_err(data_line, format!("unknown DATA {other:?}"))),
    }
    Ok(out)
}

fn parse_xyz(bytes: &[u8], path: &str) -> Result<Vec<DVec3>, CloudError> {
    let text = std::str::from_utf8(bytes).map_err(|e| CloudError::Offset {
        path: path.to_owned(),
        offset: e.valid_up_to(),
        message: "an XYZ file is text, and this is not".into(),
    })?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("//") {
            continue;
        }
        // No allocation per line: a field capture has millions of them.
        let values = || {
            line.split(|c: char| c.is_whitespace() || c == ',' || c == ';')
                .filter(|s| !s.is_empty())
        };
        let mut n = [0.0f64; 3];
        let mut parsed = 0;
        for (slot, v) in n.iter_mut().zip(values()) {
            match v.parse() {
                Ok(x) => *slot = x,
                Err(_) => break,
            }
            parsed += 1;
        }
        match parsed {
            3 => {
                let p = DVec3::from_array(n);
                if p.is_finite() {
                    out.push(p);
                }
            }
            // A header row of column names is allowed first.
            _ if out.is_empty() && values().all(|v| v.parse::<f64>().is_err()) => {}
            _ => {
                return Err(CloudError::Line {
                    path: path.to_owned(),
                    line: k + 1,
                    message: format!("expected x y z numbers, got {line:?}"),
                });
            }
        }
    }
    Ok(out)
}

/// Attack poses from a CSV file with columns `x`, `y`, `heading_deg` (named in a header, any
/// order; other columns ignored): world (x, y) and heading in radians.
pub fn read_poses(path: &str) -> Result<Vec<(glam::DVec2, f64)>, CloudError> {
    let text = std::fs::read_to_string(path).map_err(|e| CloudError::Io {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    parse_poses(&text, path)
}

/// Parses the `--at` CSV.
pub fn parse_poses(text: &str, path: &str) -> Result<Vec<(glam::DVec2, f64)>, CloudError> {
    let err = |line: usize, message: String| CloudError::Line {
        path: path.to_owned(),
        line,
        message,
    };
    let mut rows = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hn, header)) = rows.next() else {
        return Err(err(1, "empty: expected a header `x,y,heading_deg`".into()));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |n: &str| names.iter().position(|c| *c == n);
    let (Some(xi), Some(yi), Some(hi)) = (col("x"), col("y"), col("heading_deg")) else {
        return Err(err(
            hn + 1,
            format!("the header needs columns x, y and heading_deg, not {header:?}"),
        ));
    };
    let mut out = Vec::new();
    for (k, row) in rows {
        let vals: Vec<&str> = row.split(',').map(str::trim).collect();
        let get = |i: usize, name: &str| -> Result<f64, CloudError> {
            vals.get(i)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        k + 1,
                        format!("{name} is missing or not a number in {row:?}"),
                    )
                })
        };
        out.push((
            glam::DVec2::new(get(xi, "x")?, get(yi, "y")?),
            get(hi, "heading_deg")?.to_radians(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ply_binary(points: &[[f32; 3]], big: bool) -> Vec<u8> {
        let fmt = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let mut b = format!(
            "ply\nformat {fmt} 1.0\ncomment x\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar label\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
            points.len()
        )
        .into_bytes();
        for p in points {
            for v in p {
                b.extend_from_slice(&if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                });
            }
            b.push(7);
        }
        b.push(3);
        for i in 0..3i32 {
            b.extend_from_slice(&if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
        b
    }

    #[test]
    fn ply_in_three_encodings_ignores_other_properties() {
        let pts = [[1.0f32, 2.0, 3.0], [-4.5, 0.25, 1e3]];
        for big in [false, true] {
            let got = parse(&ply_binary(&pts, big), "a.ply").unwrap();
            assert_eq!(
                got,
                vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(-4.5, 0.25, 1000.0)]
            );
        }
        let ascii = "ply\nformat ascii 1.0\nelement vertex 2\nproperty uchar label\nproperty double x\nproperty double y\nproperty double z\nend_header\n1 1.5 2.5 3.5\n0 4 5 6\n";
        assert_eq!(
            parse(ascii.as_bytes(), "a.ply").unwrap(),
            vec![DVec3::new(1.5, 2.5, 3.5), DVec3::new(4.0, 5.0, 6.0)]
        );
    }

    #[test]
    fn errors_name_the_line_or_offset() {
        let mut b = ply_binary(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], false);
        let header = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        b.truncate(header + 13 + 5);
        let e = parse(&b, "t.ply").unwrap_err().to_string();
        assert!(
            e.starts_with("t.ply: byte offset ") && e.contains("ends inside"),
            "{e}"
        );
        let e = parse(
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n",
            "t.ply",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "t.ply: line 4: unknown property type \"flot\"");
        let e = parse(b"1 2 3\n4 five 6\n", "t.xyz")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.xyz: line 2:"), "{e}");
        let e = parse(
            b"VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 1\nDATA ascii\n1 2\n",
            "t.pcd",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("needs x, y and z"), "{e}");
    }

    #[test]
    fn pcd_ascii_and_binary_skip_nan_points() {
        let ascii = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3 9\nnan nan nan 0\n4 5 6 1\n";
        assert_eq!(parse(ascii.as_bytes(), "a.pcd").unwrap().len(), 2);
        let mut b = b"VERSION 0.7\nFIELDS x y z rgb\nSIZE 8 8 8 4\nTYPE F F F U\nCOUNT 1 1 1 1\nPOINTS 2\nDATA binary\n".to_vec();
        for p in [[1.0f64, 2.0, 3.0], [4.0, 5.0, 6.0]] {
            for v in p {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&[0, 0, 0, 0]);
        }
        assert_eq!(parse(&b, "b.pcd").unwrap()[1], DVec3::new(4.0, 5.0, 6.0));
        b.truncate(b.len() - 3);
        assert!(
            parse(&b, "b.pcd")
                .unwrap_err()
                .to_string()
                .contains("point 1 of 2")
        );
    }

    #[test]
    fn the_frame_comment_reads_back_both_forms() {
        let new = b"ply\nformat ascii 1.0\ncomment origin 512345.6 -0.1 1e-9 heading-rad -2.5\nend_header\n";
        let f = frame_comment(new).unwrap();
        assert_eq!(f.origin, DVec3::new(512_345.6, -0.1, 1e-9));
        assert_eq!(f.yaw, -2.5);
        // Files written before the heading: the world's axes.
        let old = frame_comment(b"# origin 1 2 3\n1 2 3\n").unwrap();
        assert_eq!((old.origin, old.yaw), (DVec3::new(1.0, 2.0, 3.0), 0.0));
        assert!(frame_comment(b"# origin 1 2\n").is_none());
        assert!(frame_comment(b"# origin 1 2 3 heading-rad nan\n").is_none());
        assert!(frame_comment(b"# origin 1 2 3 yaw 0.5\n").is_none());
    }

    #[test]
    fn xyz_and_poses() {
        let pts = parse(b"# comment\nx y z\n1,2,3\n4 5 6 200 17\n", "a.txt").unwrap();
        assert_eq!(
            pts,
            vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0)]
        );
        let poses = parse_poses("heading_deg,x,y\n90,1,2\n", "p.csv").unwrap();
        assert_eq!(poses[0].0, glam::DVec2::new(1.0, 2.0));
        assert!((poses[0].1 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let e = parse_poses("x,y,heading_deg\n1,2\n", "p.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv: line 2: heading_deg"), "{e}");
    }

    proptest! {
        #[test]
        fn no_input_makes_a_reader_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400), kind in 0..3usize) {
            let name = ["f.ply", "f.pcd", "f.xyz"][kind];
            let _ = parse(&bytes, name);
        }

        #[test]
        fn damaged_valid_files_never_panic(pts in proptest::collection::vec([-1e3f32..1e3, -1e3f32..1e3, -1e3f32..1e3], 1..20), cut in 0usize..2000, flip in 0usize..2000) {
            let mut b = ply_binary(&pts, false);
            let i = flip % b.len();
            b[i] ^= 0x55;
            b.truncate(cut.min(b.len()));
            let _ = parse(&b, "f.ply");
        }
    }
}
