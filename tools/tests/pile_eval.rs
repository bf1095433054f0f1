//! pile-eval as a user runs it: the JSON contract on the shared cone cloud, every file format on a
//! simulated sweep, `--at`, `--export`, and the errors and exit codes for bad input.

use glam::{DVec2, DVec3};
use pilepose_tests::shared_cloud;
use pilepose_tools::sim::device::DeviceModel;
use pilepose_tools::sim::scanner::ScannerConfig;
use pilepose_tools::sim::scene::Scene;
use pilepose_tools::sim::sweep::sweep_points;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn eval(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pile-eval"))
        .args(args)
        .output()
        .expect("run pile-eval")
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: stdout {:?} stderr {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pile-eval-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

/// Every candidate within `tol` m of a circular foot (centre, radius), heading into the pile.
/// The same candidates in the same order: positions to 1 µm, headings to 1e-6°, scores to 1e-9,
/// and the same volume to 1e-9 relative.
fn same_candidates(a: &Value, b: &Value, what: &str) {
    let (ca, cb) = (
        a["candidates"].as_array().unwrap(),
        b["candidates"].as_array().unwrap(),
    );
    assert_eq!(ca.len(), cb.len(), "{what}");
    assert!(
        (f(&a["volume_m3"]) - f(&b["volume_m3"])).abs() < 1e-9 * f(&b["volume_m3"]),
        "{what}: volume {} against {}",
        a["volume_m3"],
        b["volume_m3"]
    );
    for (x, y) in ca.iter().zip(cb) {
        for k in 0..3 {
            assert!(
                (f(&x["position"][k]) - f(&y["position"][k])).abs() < 1e-6,
                "{what}: {x} {y}"
            );
        }
        assert!(
            (f(&x["heading_deg"]) - f(&y["heading_deg"])).abs() < 1e-6,
            "{what}: {x} {y}"
        );
        assert!(
            (f(&x["score"]) - f(&y["score"])).abs() < 1e-9,
            "{what}: {x} {y}"
        );
    }
}

fn on_foot(out: &Value, centre: DVec2, radius: f64, tol: f64) {
    let cands = out["candidates"].as_array().unwrap();
    assert!(!cands.is_empty());
    for c in cands {
        let p = DVec2::new(f(&c["position"][0]), f(&c["position"][1]));
        let r = (p - centre).length();
        assert!(
            (r - radius).abs() < tol,
            "candidate at {p}: {r:.2} m from the centre"
        );
        let into = (centre - p).to_angle().to_degrees();
        let d = (f(&c["heading_deg"]) - into + 540.0).rem_euclid(360.0) - 180.0;
        assert!(
            d.abs() < 25.0,
            "candidate at {p} heads {d:.0}° off the centre"
        );
        for q in [
            "AC",
            "AC_discrete",
            "BC",
            "BS",
            "CC",
            "CS",
            "DC",
            "DS",
            "score",
        ] {
            assert!(c[q].is_number(), "{q} in {c}");
        }
    }
    let top: Vec<usize> = out["top"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap() as usize)
        .collect();
    let scores: Vec<f64> = top.iter().map(|&t| f(&cands[t]["score"])).collect();
    assert!(scores.windows(2).all(|w| w[0] >= w[1]), "{scores:?}");
}

#[test]
fn the_contract_holds_on_the_shared_cone() {
    let Some(cloud) = shared_cloud("cone-14m.ply") else {
        return;
    };
    let out = eval(&["score", s(&cloud), "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = json(&out);
    let n = &j["ground_plane"]["normal"];
    let n = DVec3::new(f(&n[0]), f(&n[1]), f(&n[2]));
    assert!((n.length() - 1.0).abs() < 1e-9);
    assert!(n.angle_between(DVec3::Z).to_degrees() < 0.5, "{n}");
    assert!(f(&j["ground_plane"]["offset"]).abs() < 0.02);
    assert!(
        j["counts"]["pile"].as_u64().unwrap() > 1000
            && j["counts"]["ground"].as_u64().unwrap() > 5000
    );
    // One cone, h 3.2 m, r 5 m; the scan sees its front half (the hull closes over the back).
    let v = f(&j["volume_m3"]);
    assert!(v > 40.0 && v < 90.0, "volume {v}");
    on_foot(&j, DVec2::new(14.0, 1.5), 5.0, 0.6);
    // The same with --at: four poses on the foot, in their order.
    let dir = scratch("at");
    let csv = dir.join("poses.csv");
    let poses: Vec<(f64, f64, f64)> = [-0.5f64, -0.2, 0.0, 0.3]
        .iter()
        .map(|a| (14.0 - 5.0 * a.cos(), 1.5 + 5.0 * a.sin(), -a.to_degrees()))
        .collect();
    let mut text = String::from("x,y,heading_deg\n");
    for p in &poses {
        text += &format!("{},{},{}\n", p.0, p.1, p.2);
    }
    std::fs::write(&csv, text).unwrap();
    let out = eval(&["score", s(&cloud), "--at", s(&csv), "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let j = json(&out);
    let cands = j["candidates"].as_array().unwrap();
    assert_eq!(cands.len(), 4);
    for (c, p) in cands.iter().zip(&poses) {
        assert!(
            (f(&c["position"][0]) - p.0).abs() < 1e-6 && (f(&c["position"][1]) - p.1).abs() < 1e-6
        );
        assert!(
            (f(&c["heading_deg"]) - p.2).abs() < 0.05,
            "{} vs {}",
            c["heading_deg"],
            p.2
        );
        // All on the cone's visible face: convex across the bucket.
        assert!(f(&c["DC"]) > 0.0 && f(&c["CC"]) > 0.0, "{c}");
    }
    assert_eq!(j["top"].as_array().unwrap().len(), 4);
    let _ = std::fs::remove_dir_all(dir);
}

/// A simulated sweep of a cone (h 3 m, r 5 m at (12, 0)) as points.
fn cone_sweep() -> Vec<DVec3> {
    sweep_points(
        DeviceModel::parse("lms111").unwrap(),
        &Scene::builtin("cone").unwrap(),
        &ScannerConfig::default(),
        3,
    )
}

fn write_ply_ascii(p: &Path, pts: &[DVec3]) {
    let mut t = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float intensity\nproperty double x\nproperty double y\nproperty double z\nend_header\n",
        pts.len()
    );
    for q in pts {
        t += &format!("0.5 {} {} {}\n", q.x, q.y, q.z);
    }
    std::fs::write(p, t).unwrap();
}

fn write_pcd(p: &Path, pts: &[DVec3], binary: bool) {
    let mut b = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z label\nSIZE 8 8 8 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH {0}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {0}\nDATA {1}\n",
        pts.len(),
        if binary { "binary" } else { "ascii" }
    )
    .into_bytes();
    for q in pts {
        if binary {
            for v in [q.x, q.y, q.z] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&7u32.to_le_bytes());
        } else {
            b.extend_from_slice(format!("{} {} {} 7\n", q.x, q.y, q.z).as_bytes());
        }
    }
    std::fs::write(p, b).unwrap();
}

#[test]
fn every_format_gives_the_same_candidates() {
    let pts = cone_sweep();
    assert!(pts.len() > 15_000, "{}", pts.len());
    let dir = scratch("formats");
    let files = [
        dir.join("c.xyz"),
        dir.join("c.ply"),
        dir.join("a.pcd"),
        dir.join("b.pcd"),
    ];
    let xyz: String = pts
        .iter()
        .map(|q| format!("{} {} {}\n", q.x, q.y, q.z))
        .collect();
    std::fs::write(&files[0], xyz).unwrap();
    write_ply_ascii(&files[1], &pts);
    write_pcd(&files[2], &pts, false);
    write_pcd(&files[3], &pts, true);
    let outs: Vec<Value> = files
        .iter()
        .map(|p| {
            let o = eval(&["score", s(p), "--json"]);
            assert_eq!(
                o.status.code(),
                Some(0),
                "{}: {}",
                p.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            json(&o)
        })
        .collect();
    on_foot(&outs[0], DVec2::new(12.0, 0.0), 5.0, 0.6);
    for o in &outs[1..] {
        assert_eq!(
            o["candidates"], outs[0]["candidates"],
            "the formats disagree"
        );
        assert_eq!(o["counts"], outs[0]["counts"]);
    }
    // --export writes each point with its class and cluster.
    let exported = dir.join("labelled.ply");
    let o = eval(&["score", s(&files[3]), "--export", s(&exported)]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("ground plane: normal") && text.contains("rank"),
        "{text}"
    );
    let b = std::fs::read(&exported).unwrap();
    let header =
        String::from_utf8_lossy(&b[..b.windows(11).position(|w| w == b"end_header\n").unwrap()])
            .to_string();
    assert!(header.contains("property uchar class") && header.contains("property int cluster"));
    let piles = outs[0]["counts"]["pile"].as_u64().unwrap() as usize;
    let body = &b[header.len() + 11..];
    let pile_rows = body.chunks_exact(29).filter(|r| r[24] == 2).count();
    assert_eq!(
        pile_rows, piles,
        "the export's pile points are the counted ones"
    );
    // The exported cloud scores the same again (doubles: the same voxels, each mean turned out of
    // the local frame and back, so to rounding, not to the bit).
    let again = json(&eval(&["score", s(&exported), "--json"]));
    assert_eq!(again["counts"], outs[0]["counts"], "the same classes");
    same_candidates(&again, &outs[0], "exported");
    let _ = std::fs::remove_dir_all(dir);
}

/// The text measures only the top K in full (as the daemon does) and JSON every candidate: the
/// rows the text prints are JSON's top K, every quantity of them, to the text's four decimals.
#[test]
fn the_texts_top_rows_are_the_jsons_top_k_in_full() {
    let dir = scratch("text");
    let file = dir.join("c.xyz");
    let xyz: String = cone_sweep()
        .iter()
        .map(|q| format!("{} {} {}\n", q.x, q.y, q.z))
        .collect();
    std::fs::write(&file, xyz).unwrap();
    let j = json(&eval(&["score", s(&file), "--json"]));
    let text = eval(&["score", s(&file)]);
    assert_eq!(text.status.code(), Some(0));
    let text = String::from_utf8_lossy(&text.stdout).to_string();
    let header = text.lines().find(|l| l.starts_with("rank")).unwrap();
    let names: Vec<&str> = header.split_whitespace().skip(6).collect();
    assert_eq!(names.len(), 8, "{header}");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("rank"))
        .skip(1)
        .take_while(|l| !l.starts_with("time:"))
        .map(|l| {
            l.split_whitespace()
                .map(|w| w.trim_end_matches('°').parse().unwrap())
                .collect()
        })
        .collect();
    let top = j["top"].as_array().unwrap();
    assert_eq!(rows.len(), top.len(), "{text}");
    assert!(rows.len() >= 5, "{text}");
    let cands = j["candidates"].as_array().unwrap();
    for (row, t) in rows.iter().zip(top) {
        let c = &cands[t.as_u64().unwrap() as usize];
        let near = |a: f64, b: f64, decimals: i32| (a - b).abs() <= 0.51 * 10f64.powi(-decimals);
        assert!(near(row[1], f(&c["position"][0]), 3), "{row:?} {c}");
        assert!(near(row[2], f(&c["position"][1]), 3), "{row:?} {c}");
        assert!(near(row[4], f(&c["heading_deg"]), 1), "{row:?} {c}");
        assert!(near(row[5], f(&c["score"]), 4), "{row:?} {c}");
        for (k, name) in names.iter().enumerate() {
            assert!(near(row[6 + k], f(&c[*name]), 4), "{name}: {row:?} {c}");
        }
        // Measured, not left at zero: B and C hold the cone's face in every top row.
        assert!(f(&c["BC"]) != 0.0 && f(&c["CC"]) > 0.0, "{c}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_input_names_the_place_and_exits_2_and_no_pile_exits_1() {
    let dir = scratch("bad");
    let pts = cone_sweep();
    // A binary PLY cut short.
    let ply = dir.join("short.ply");
    let mut b = format!("ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n", pts.len()).into_bytes();
    for q in &pts[..100] {
        for v in [q.x as f32, q.y as f32, q.z as f32] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(&ply, &b).unwrap();
    let o = eval(&["score", s(&ply)]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("short.ply: byte offset ") && e.contains("ends inside"),
        "{e}"
    );
    // A text line that is not x y z.
    let xyz = dir.join("bad.xyz");
    std::fs::write(&xyz, "1 2 3\n4 5 6\n7 eight 9\n").unwrap();
    let e = String::from_utf8_lossy(&eval(&["score", s(&xyz)]).stderr).to_string();
    assert!(e.contains("bad.xyz: line 3:"), "{e}");
    // Poses without a heading column.
    let good = dir.join("good.xyz");
    std::fs::write(
        &good,
        pts.iter()
            .map(|q| format!("{} {} {}\n", q.x, q.y, q.z))
            .collect::<String>(),
    )
    .unwrap();
    let csv = dir.join("p.csv");
    std::fs::write(&csv, "x,y\n1,2\n").unwrap();
    let o = eval(&["score", s(&good), "--at", s(&csv)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("p.csv: line 1: the header needs"));
    // A missing file, a missing argument, an unknown command.
    assert_eq!(
        eval(&["score", s(&dir.join("nope.ply"))]).status.code(),
        Some(2)
    );
    assert_eq!(eval(&["score"]).status.code(), Some(2));
    assert_eq!(eval(&["measure", "x"]).status.code(), Some(2));
    // A flat site: no pile, no candidates, exit 1 (the JSON still comes).
    let flat = sweep_points(
        DeviceModel::parse("lms111").unwrap(),
        &Scene::builtin("flat").unwrap(),
        &ScannerConfig::default(),
        1,
    );
    let flat_file = dir.join("flat.xyz");
    std::fs::write(
        &flat_file,
        flat.iter()
            .map(|q| format!("{} {} {}\n", q.x, q.y, q.z))
            .collect::<String>(),
    )
    .unwrap();
    let o = eval(&["score", s(&flat_file), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let j = json(&o);
    assert_eq!(j["candidates"].as_array().unwrap().len(), 0);
    assert_eq!(j["counts"]["pile"], 0);
    // --help has examples.
    let h = eval(&["--help"]);
    assert_eq!(h.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&h.stdout).contains("EXAMPLES"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn exports_keep_full_doubles_and_the_origin_at_utm_coordinates() {
    // A simulated sweep moved 6 500 km north: scored, exported as PLY, PCD and XYZ, each export
    // reads back to the voxels' coordinates to the last bit, lands in the same voxels (the origin
    // travels with the file), and gives the same candidates.
    let dir = scratch("export-utm");
    let t = DVec3::new(512_345.678_901, 6_543_210.987_654, 120.25);
    let pts: Vec<DVec3> = cone_sweep().iter().map(|p| *p + t).collect();
    let input = dir.join("in.xyz");
    let text: String = pts
        .iter()
        .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
        .collect();
    std::fs::write(&input, text).unwrap();
    let first = json(&eval(&["score", s(&input), "--json"]));
    let cands = first["candidates"].as_array().unwrap();
    assert!(cands.len() > 10, "{} candidates", cands.len());
    for ext in ["ply", "pcd", "xyz"] {
        let out = dir.join(format!("out.{ext}"));
        let r = eval(&["score", s(&input), "--json", "--export", s(&out)]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let bytes = std::fs::read(&out).unwrap();
        let frame = pilepose_tools::cloudfile::frame_comment(&bytes).expect("a frame");
        assert_eq!(
            frame.origin.to_array(),
            [
                f(&first["origin"][0]),
                f(&first["origin"][1]),
                f(&first["origin"][2])
            ]
        );
        assert!((frame.yaw.to_degrees() - f(&first["local_heading_deg"])).abs() < 1e-9);
        let back = pilepose_tools::cloudfile::parse(&bytes, s(&out)).unwrap();
        let voxels = pilepose_tools::eval::voxelise(&pts, &scorer::params::Params::default(), None)
            .unwrap()
            .0;
        assert_eq!(back.len(), voxels.len(), "{ext}");
        for (a, b) in back.iter().zip(&voxels) {
            assert_eq!(
                a.to_array(),
                b.position.to_array(),
                "{ext}: a coordinate changed"
            );
        }
        // The same voxels, so the same candidates; to 1e-9 relative, not to the bit: a voxel's
        // mean is stored as origin + mean at 6 500 km, which rounds it by up to 1e-9 m.
        let again = json(&eval(&["score", s(&out), "--json"]));
        same_candidates(&again, &first, ext);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
