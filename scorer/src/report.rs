//! What a scored sweep looks like outside the process: the JSON object `pile-eval score --json`
//! prints (and the daemon's snapshots hold), and the labelled cloud as binary PLY.
//!
//! Written by hand: the schema is flat, and the scorer stays free of serialisation crates.

use crate::cloud::CloudPoint;
use crate::features::Class;
use crate::frame::LocalFrame;
use crate::pipeline::{Candidate, SweepResult};
use crate::ranking::QUANTITY_NAMES;
use std::fmt::Write as _;

/// The header comment word that names the cloud's local frame: `comment origin x y z heading-rad h`
/// (PLY; `# origin …` in PCD and XYZ). The heading is the frame's x axis (radians, world).
pub const ORIGIN_COMMENT: &str = "origin";

/// The word before the local frame's heading in that comment.
pub const HEADING_WORD: &str = "heading-rad";

/// `origin x y z heading-rad h`, every number in its shortest form that reads back exactly.
fn frame_words(f: &LocalFrame) -> String {
    format!(
        "{ORIGIN_COMMENT} {} {} {} {HEADING_WORD} {}",
        f.origin.x, f.origin.y, f.origin.z, f.yaw
    )
}

/// A finite number as JSON (non-finite values, which JSON cannot hold, become null).
pub fn num(x: f64) -> String {
    if x.is_finite() {
        // Shortest round-trip form; integers keep a ".0" off, as JSON allows.
        format!("{x}")
    } else {
        "null".into()
    }
}

fn vec3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

/// One candidate as a JSON object.
pub fn candidate_json(c: &Candidate) -> String {
    let mut s = String::new();
    let q = c.q.paper();
    let _ = write!(
        s,
        "{{\"position\": {}, \"position_ground\": {}, \"heading_deg\": {}, \"offset_deg\": {}",
        vec3(c.position.to_array()),
        vec3(c.position_ground.to_array()),
        num(c.heading.to_degrees()),
        num(c.offset_deg)
    );
    for (name, v) in QUANTITY_NAMES.iter().zip(q) {
        let _ = write!(s, ", \"{name}\": {}", num(v));
    }
    let _ = write!(
        s,
        ", \"BS_signed\": {}, \"CS_signed\": {}, \"DS_signed\": {}, \"volume_m3\": {}, \"fill_m3\": {}, \"coverage\": {}, \"quadric_points\": {}, \"score\": {}, \"sweep_score\": {}}}",
        num(c.q.b_side),
        num(c.q.c_side),
        num(c.q.d_side),
        num(c.q.volume),
        num(c.q.fill),
        num(c.q.coverage),
        c.q.d_points,
        num(c.score),
        num(c.sweep_score)
    );
    s
}

/// The whole result as one JSON object: `ground_plane` {normal, offset} in the cloud's frame,
/// `counts` per class, `volume_m3`, `candidates` (with every quantity), `top` (indices into
/// `candidates`, best first), and what the run found besides.
pub fn result_json(r: &SweepResult, candidates: &[Candidate], top: &[usize]) -> String {
    let mut s = String::from("{");
    let n = r.frame.plane.normal;
    let _ = write!(
        s,
        "\"ground_plane\": {{\"normal\": {}, \"offset\": {}, \"found\": {}, \"inlier_fraction\": {}}}",
        vec3(n.to_array()),
        num(r.frame.plane.offset),
        r.ground.is_some(),
        num(r.ground.map_or(0.0, |g| g.inlier_fraction))
    );
    let _ = write!(
        s,
        ", \"origin\": {}, \"local_heading_deg\": {}",
        vec3(r.frame.local.origin.to_array()),
        num(r.frame.local.yaw.to_degrees())
    );
    s.push_str(", \"counts\": {");
    for (i, c) in Class::ALL.iter().enumerate() {
        let _ = write!(
            s,
            "{}\"{}\": {}",
            if i > 0 { ", " } else { "" },
            c.name(),
            r.counts[*c as usize]
        );
    }
    let _ = write!(
        s,
        "}}, \"piles\": {}, \"volume_m3\": {}, \"feet\": {}, \"candidates\": [",
        r.piles,
        num(r.pile_volume),
        r.feet
    );
    for (i, c) in candidates.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        s.push_str(&candidate_json(c));
    }
    s.push_str("], \"top\": [");
    for (i, t) in top.iter().enumerate() {
        let _ = write!(s, "{}{t}", if i > 0 { ", " } else { "" });
    }
    let t = &r.times;
    let _ = write!(
        s,
        "], \"times_ms\": {{\"classify\": {}, \"ground\": {}, \"cluster\": {}, \"surfaces\": {}, \"candidates\": {}, \"total\": {}}}}}",
        num(t.classify_ms),
        num(t.ground_ms),
        num(t.cluster_ms),
        num(t.surface_ms),
        num(t.candidates_ms),
        num(t.total_ms)
    );
    s
}

/// The cloud as binary little-endian PLY: `double x y z`, `uchar class` (0 unknown, 1 ground,
/// 2 pile, 3 wall, 4 fragment, 5 ramp), `int cluster` (−1 for none). Doubles, so that reading it back
/// (`pile-eval score`) gives the very same points; the header's `comment origin x y z
/// heading-rad h` is the cloud's local frame, so they land in the very same voxels.
pub fn ply(
    points: &[CloudPoint],
    local: LocalFrame,
    classes: &[Class],
    clusters: &[Option<u32>],
    comment: &str,
) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\ncomment {}\ncomment {}\ncomment class 0 unknown 1 ground 2 pile 3 wall 4 fragment 5 ramp\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nproperty uchar class\nproperty int cluster\nend_header\n",
        comment.replace('\n', " "),
        frame_words(&local),
        points.len()
    )
    .into_bytes();
    binary_records(&mut out, points, classes, clusters);
    out
}

/// Appends each point as `f64 x y z` (little-endian), `u8 class` and `i32 cluster` (−1 for none):
/// the body of both binary formats.
fn binary_records(
    out: &mut Vec<u8>,
    points: &[CloudPoint],
    classes: &[Class],
    clusters: &[Option<u32>],
) {
    out.reserve(points.len() * 29);
    for (i, p) in points.iter().enumerate() {
        for v in p.position.to_array() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.push(classes.get(i).map_or(0, |c| *c as u8));
        let cl = clusters.get(i).copied().flatten().map_or(-1, |c| c as i32);
        out.extend_from_slice(&cl.to_le_bytes());
    }
}

/// The cloud as binary PCD (v0.7): `x y z` as `F 8`, `class` as `U 1`, `cluster` as `I 4`, and the
/// local frame as a `# origin x y z heading-rad h` comment. Doubles, as in [`ply`].
pub fn pcd(
    points: &[CloudPoint],
    local: LocalFrame,
    classes: &[Class],
    clusters: &[Option<u32>],
) -> Vec<u8> {
    let mut out = format!(
        "# .PCD v0.7 - pilepose labelled cloud\n# {}\nVERSION 0.7\nFIELDS x y z class cluster\nSIZE 8 8 8 1 4\nTYPE F F F U I\nCOUNT 1 1 1 1 1\nWIDTH {}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA binary\n",
        frame_words(&local),
        points.len(),
        points.len()
    )
    .into_bytes();
    binary_records(&mut out, points, classes, clusters);
    out
}

/// The cloud as XYZ text: `x y z class cluster` a line, each coordinate in its shortest form that
/// reads back to the same double, after a `# origin x y z heading-rad h` comment.
pub fn xyz(
    points: &[CloudPoint],
    local: LocalFrame,
    classes: &[Class],
    clusters: &[Option<u32>],
) -> Vec<u8> {
    let mut s = format!("# {}\n# x y z class cluster\n", frame_words(&local));
    for (i, p) in points.iter().enumerate() {
        let cl = clusters.get(i).copied().flatten().map_or(-1, |c| c as i64);
        let _ = writeln!(
            s,
            "{} {} {} {} {cl}",
            p.position.x,
            p.position.y,
            p.position.z,
            classes.get(i).map_or(0, |c| *c as u8)
        );
    }
    s.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_json() {
        assert_eq!(num(1.5), "1.5");
        assert_eq!(num(-0.0), "-0");
        assert_eq!(num(f64::NAN), "null");
        assert_eq!(num(1e-7), "0.0000001");
    }

    #[test]
    fn ply_header_counts_and_sizes() {
        let pts = vec![
            CloudPoint {
                position: glam::DVec3::new(1.0, 2.0, 3.0),
                feature: None,
            };
            3
        ];
        let o = glam::DVec3::new(512_345.678_901_234, -0.1, 1e-9);
        let b = ply(
            &pts,
            LocalFrame::new(o, 0.25),
            &[Class::Pile; 3],
            &[Some(0), None, Some(1)],
            "test",
        );
        let text = String::from_utf8_lossy(&b);
        let header_end = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert!(text.contains("element vertex 3"));
        assert!(
            text.contains("comment origin 512345.678901234 -0.1 0.000000001 heading-rad 0.25\n")
        );
        assert_eq!(b.len() - header_end, 3 * 29);
        let body = &b[header_end..];
        assert_eq!(f64::from_le_bytes(body[8..16].try_into().unwrap()), 2.0);
        assert_eq!(body[24], 2);
        assert_eq!(
            i32::from_le_bytes(body[29 + 25..29 + 29].try_into().unwrap()),
            -1
        );
    }
}
