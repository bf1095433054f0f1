//! What the daemon publishes, as Foxglove messages. Sans-IO: payloads in, messages out.

use crate::clock::WallClock;
use crate::frames::{Site, names};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, KeyValuePair, Log, PackedElementField, PointCloud, Pose,
    Quaternion, SceneEntity, SceneUpdate, TextPrimitive, Timestamp, Vector3, log::Level,
    packed_element_field::NumericType,
};
use glam::{DQuat, DVec3};
use scorer::geometry::{Mount, PoseTrack};
use shm_types::{
    AttackCandidates, Beam, DaemonStatus, ScanLineHeader, ScoredCloudHeader, ScoredPoint,
    candidate_flags, daemon_state, point_class, quantity,
};

fn field(name: &str, offset: u32, t: NumericType) -> PackedElementField {
    PackedElementField {
        name: name.to_owned(),
        offset,
        r#type: t as i32,
    }
}

fn identity_pose() -> Pose {
    pose(DVec3::ZERO, DQuat::IDENTITY)
}

fn pose(p: DVec3, q: DQuat) -> Pose {
    Pose {
        position: Some(Vector3 {
            x: p.x,
            y: p.y,
            z: p.z,
        }),
        orientation: Some(Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }),
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// One scan line in the site frame: every echo through the mount and the vehicle pose at its own
/// time, as the scorer places it. Fields `x y z` (f32, m) and `intensity` (the RSSI). `None` when
/// no beam has a range.
pub fn scan_line(
    h: &ScanLineHeader,
    beams: &[Beam],
    mount: &Mount,
    poses: &PoseTrack,
    site: &Site,
    clock: &WallClock,
) -> Option<PointCloud> {
    let echoes = h.echo_count.max(1) as usize;
    let mut data = Vec::with_capacity(beams.len() * 16);
    for (i, b) in beams.iter().enumerate() {
        let range = f64::from(b.range_m);
        if !(range > 0.0 && range.is_finite()) {
            continue;
        }
        let beam = (i / echoes) as f64;
        let theta = f64::from(h.start_angle_rad) + beam * f64::from(h.step_rad);
        let t_ns = h.first_beam_ns + (beam * h.beam_interval_ns) as u64;
        let vehicle = mount.to_vehicle(range, theta.cos(), theta.sin(), f64::from(b.tilt_rad));
        let p = site.offset(poses.at(t_ns).pose.apply(vehicle));
        for v in [p.x, p.y, p.z, f32::from(b.rssi)] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    if data.is_empty() {
        return None;
    }
    Some(PointCloud {
        timestamp: Some(clock.timestamp(h.first_beam_ns)),
        frame_id: names::SITE.to_owned(),
        pose: Some(identity_pose()),
        point_stride: 16,
        fields: vec![
            field("x", 0, NumericType::Float32),
            field("y", 4, NumericType::Float32),
            field("z", 8, NumericType::Float32),
            field("intensity", 12, NumericType::Float32),
        ],
        data: data.into(),
    })
}

/// A class's colour (RGBA, 0–255): ground grey-green, pile orange, wall blue, fragment violet,
/// ramp cyan, unknown grey.
pub fn class_rgba(class: u8) -> [u8; 4] {
    match class {
        point_class::GROUND => [120, 160, 110, 255],
        point_class::PILE => [235, 140, 40, 255],
        point_class::WALL => [70, 110, 220, 255],
        point_class::FRAGMENT => [180, 90, 200, 255],
        point_class::RAMP => [60, 200, 210, 255],
        _ => [150, 150, 150, 255],
    }
}

/// The cloud a sweep was scored on, in the site frame, coloured by class. Fields `x y z` (f32),
/// `red green blue alpha` (u8, the class colour), `class` (u8, [`point_class`]) and `cluster` (u32).
pub fn scored_cloud(
    h: &ScoredCloudHeader,
    points: &[ScoredPoint],
    site: &Site,
    clock: &WallClock,
) -> PointCloud {
    // The cloud's origin relative to the site, in f64; each point's f32 offset is then small.
    let base = DVec3::from(h.origin) - site.origin();
    let mut data = Vec::with_capacity(points.len() * 24);
    for p in points {
        let w = (base + DVec3::from(p.offset.map(f64::from))).as_vec3();
        for v in [w.x, w.y, w.z] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&class_rgba(p.class));
        data.extend_from_slice(&[p.class, 0, 0, 0]);
        data.extend_from_slice(&p.cluster.to_le_bytes());
    }
    PointCloud {
        timestamp: Some(clock.timestamp(h.last_line_ns)),
        frame_id: names::SITE.to_owned(),
        pose: Some(identity_pose()),
        point_stride: 24,
        fields: vec![
            field("x", 0, NumericType::Float32),
            field("y", 4, NumericType::Float32),
            field("z", 8, NumericType::Float32),
            field("red", 12, NumericType::Uint8),
            field("green", 13, NumericType::Uint8),
            field("blue", 14, NumericType::Uint8),
            field("alpha", 15, NumericType::Uint8),
            field("class", 16, NumericType::Uint8),
            field("cluster", 20, NumericType::Uint32),
        ],
        data: data.into(),
    }
}

fn stamps(c: &AttackCandidates) -> Vec<KeyValuePair> {
    [
        ("sweep_id", c.sweep_id),
        ("last_line_monotonic_ns", c.last_line_ns),
        ("published_monotonic_ns", c.published_ns),
    ]
    .into_iter()
    .map(|(key, v)| KeyValuePair {
        key: key.to_owned(),
        value: v.to_string(),
    })
    .collect()
}

fn text(at: DVec3, size: f64, rgba: Color, s: String) -> TextPrimitive {
    TextPrimitive {
        pose: Some(pose(at, DQuat::IDENTITY)),
        billboard: true,
        font_size: size,
        scale_invariant: true,
        color: Some(rgba),
        text: s,
    }
}

/// Side of the square the ground plane is drawn as, m.
const GROUND_SIDE_M: f64 = 40.0;

/// The ground plane (a thin square under the cloud, turned to the plane's normal) and the pile's
/// volume as a `SceneUpdate` in the site frame. No plane when the daemon found none
/// (`NO_GROUND`).
pub fn ground(c: &AttackCandidates, site: &Site, clock: &WallClock) -> SceneUpdate {
    let stamp = clock.timestamp(c.last_line_ns);
    let n = DVec3::from(c.ground_normal);
    let found = c.flags & candidate_flags::NO_GROUND == 0 && n.is_finite() && n.length() > 0.5;
    let origin = DVec3::from(c.cloud_origin);
    let mut entity = SceneEntity {
        timestamp: Some(stamp),
        frame_id: names::SITE.to_owned(),
        id: "ground".to_owned(),
        metadata: stamps(c),
        ..Default::default()
    };
    let label_at = if found {
        let n = n.normalize();
        // The plane point under the cloud's origin.
        let on_plane = origin - n * (n.dot(origin) - c.ground_offset);
        let centre = on_plane - site.origin();
        let tilt = DQuat::from_rotation_arc(DVec3::Z, n);
        entity.cubes.push(CubePrimitive {
            pose: Some(pose(centre, tilt)),
            size: Some(Vector3 {
                x: GROUND_SIDE_M,
                y: GROUND_SIDE_M,
                z: 0.01,
            }),
            color: Some(color(0.35, 0.6, 0.35, 0.25)),
        });
        centre + n * 0.2
    } else {
        origin - site.origin()
    };
    let slope = n.z.clamp(-1.0, 1.0).acos().to_degrees();
    entity.texts.push(text(
        label_at,
        14.0,
        color(1.0, 1.0, 1.0, 0.9),
        if found {
            format!(
                "sweep {}: pile {:.1} m³ in {} pile(s); ground {:.1}° off level",
                c.sweep_id, c.pile_volume_m3, c.piles, slope
            )
        } else {
            format!("sweep {}: no ground plane", c.sweep_id)
        },
    ));
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    }
}

/// The candidates as arrows on the ground along their headings, each with its rank, score and the
/// eight quantities; the chosen one red and larger, the others yellow fading with rank. One
/// entity, replaced every sweep.
pub fn candidates(c: &AttackCandidates, site: &Site, clock: &WallClock) -> SceneUpdate {
    let mut entity = SceneEntity {
        timestamp: Some(clock.timestamp(c.last_line_ns)),
        frame_id: names::SITE.to_owned(),
        id: "candidates".to_owned(),
        metadata: stamps(c),
        ..Default::default()
    };
    let count = (c.count as usize).min(c.candidates.len());
    for (rank, k) in c.candidates[..count].iter().enumerate() {
        let chosen = c.chosen >= 0 && rank == c.chosen as usize;
        let at = DVec3::from(k.position) - site.origin();
        let heading = DQuat::from_rotation_z(k.heading_rad);
        // The arrow ends at the attack point: the bucket comes from behind it.
        let length = if chosen { 2.0 } else { 1.2 };
        let tail = at - heading * DVec3::X * length + DVec3::Z * 0.05;
        let fade = 1.0 - 0.6 * rank as f64 / count.max(1) as f64;
        entity.arrows.push(ArrowPrimitive {
            pose: Some(pose(tail, heading)),
            shaft_length: length * 0.75,
            shaft_diameter: if chosen { 0.12 } else { 0.06 },
            head_length: length * 0.25,
            head_diameter: if chosen { 0.3 } else { 0.16 },
            color: Some(if chosen {
                color(0.95, 0.15, 0.1, 1.0)
            } else {
                color(0.95, 0.85, 0.2, fade)
            }),
        });
        let q: Vec<String> = quantity::NAMES
            .iter()
            .zip(k.quantities)
            .map(|(n, v)| format!("{n} {v:.3}"))
            .collect();
        entity.texts.push(text(
            at + DVec3::Z * if chosen { 0.9 } else { 0.5 },
            if chosen { 14.0 } else { 10.0 },
            color(1.0, 1.0, 1.0, if chosen { 1.0 } else { 0.7 }),
            format!(
                "{}#{} score {:.3} · {:.2} m³ in reach\n{}",
                if chosen { "chosen " } else { "" },
                rank + 1,
                k.score,
                k.volume_m3,
                q.join(" · ")
            ),
        ));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    }
}

fn log(stamp: Timestamp, level: Level, message: String) -> Log {
    Log {
        timestamp: Some(stamp),
        level: level as i32,
        message,
        name: "pileposed".to_owned(),
        file: String::new(),
        line: 0,
    }
}

/// What a status says that the last one did not: a state change, a new error.
pub fn status_logs(prev: Option<&DaemonStatus>, s: &DaemonStatus, clock: &WallClock) -> Vec<Log> {
    let stamp = clock.timestamp(s.stamp_ns);
    let mut out = Vec::new();
    if prev.is_none_or(|p| p.state != s.state) {
        let level = match s.state {
            daemon_state::STREAMING => Level::Info,
            daemon_state::BACKOFF => Level::Warning,
            _ => Level::Info,
        };
        out.push(log(
            stamp,
            level,
            format!(
                "daemon {} (connects {}, reconnects {}, scans {})",
                daemon_state::name(s.state),
                s.connects,
                s.reconnects,
                s.scans
            ),
        ));
    }
    if !s.error().is_empty() && prev.is_none_or(|p| p.error() != s.error()) {
        out.push(log(stamp, Level::Warning, format!("daemon: {}", s.error())));
    }
    out
}

/// A log line when the chosen pose changes or goes.
pub fn choice_log(c: &AttackCandidates, clock: &WallClock) -> Option<Log> {
    let stamp = clock.timestamp(c.last_line_ns);
    if c.flags & candidate_flags::NEW_CHOICE != 0 && c.chosen >= 0 && c.chosen < c.count as i32 {
        let k = &c.candidates[c.chosen as usize];
        return Some(log(
            stamp,
            Level::Info,
            format!(
                "sweep {}: attack at ({:.2}, {:.2}) heading {:.1}°, score {:.3}",
                c.sweep_id,
                k.position[0],
                k.position[1],
                k.heading_rad.to_degrees(),
                k.score
            ),
        ));
    }
    (c.flags & candidate_flags::CHOSEN_GONE != 0).then(|| {
        log(
            stamp,
            Level::Warning,
            format!("sweep {}: the chosen pose is gone", c.sweep_id),
        )
    })
}

/// A candidate set as JSON, every field with its monotonic stamps (Foxglove's Raw Messages and
/// Plot panels read it).
pub fn candidates_json(c: &AttackCandidates) -> serde_json::Value {
    let count = (c.count as usize).min(c.candidates.len());
    let list: Vec<serde_json::Value> = c.candidates[..count]
        .iter()
        .map(|k| {
            let mut q = serde_json::Map::new();
            for (n, v) in quantity::NAMES.iter().zip(k.quantities) {
                q.insert((*n).to_owned(), serde_json::json!(v));
            }
            serde_json::json!({
                "x": k.position[0], "y": k.position[1], "z": k.position[2],
                "heading_deg": k.heading_rad.to_degrees(),
                "score": k.score, "volume_m3": k.volume_m3, "coverage": k.coverage,
                "quantities": q,
            })
        })
        .collect();
    serde_json::json!({
        "sweep_id": c.sweep_id,
        "sweep_start_monotonic_ns": c.sweep_start_ns,
        "sweep_end_monotonic_ns": c.sweep_end_ns,
        "last_line_monotonic_ns": c.last_line_ns,
        "published_monotonic_ns": c.published_ns,
        "scoring_ms": (c.published_ns.saturating_sub(c.last_line_ns)) as f64 / 1e6,
        "chosen": (c.chosen >= 0).then_some(c.chosen),
        "chosen_track": c.chosen_track,
        "flags": candidate_flags::names(c.flags),
        "method": shm_types::method::name(c.method),
        "pile_volume_m3": c.pile_volume_m3,
        "piles": c.piles,
        "cloud_points": c.cloud_points,
        "pile_points": c.pile_points,
        "ground_points": c.ground_points,
        "ground_normal": c.ground_normal,
        "ground_offset": c.ground_offset,
        "cloud_origin": c.cloud_origin,
        "poses_accepted": c.poses_accepted,
        "poses_rejected_content": c.poses_rejected_content,
        "poses_rejected_stamp": c.poses_rejected_stamp,
        "mixed_pixels": c.mixed_pixels,
        "candidates": list,
    })
}

/// The monotonic stamp of a message logged on a typed channel (see `topics::STAMPS`).
pub fn stamp_json(topic: &str, log_time_ns: u64, monotonic_ns: u64) -> serde_json::Value {
    serde_json::json!({
        "topic": topic,
        "log_time_ns": log_time_ns,
        "monotonic_ns": monotonic_ns,
    })
}

/// A status as JSON.
pub fn status_json(s: &DaemonStatus) -> serde_json::Value {
    serde_json::json!({
        "monotonic_ns": s.stamp_ns,
        "state": daemon_state::name(s.state),
        "connects": s.connects, "reconnects": s.reconnects, "disconnects": s.disconnects,
        "connect_failures": s.connect_failures,
        "frames": s.frames, "checksum_errors": s.checksum_errors, "resyncs": s.resyncs,
        "scans": s.scans, "scans_lost": s.scans_lost, "duplicates": s.duplicates,
        "device_restarts": s.device_restarts, "device_errors": s.device_errors,
        "watchdog_trips": s.watchdog_trips,
        "lines_published": s.lines_published, "lines_dropped": s.lines_dropped,
        "sweep_id": s.sweep_id, "sweeps_scored": s.sweeps_scored,
        "cloud_points": s.cloud_points, "cloud_evictions": s.cloud_evictions,
        "cloud_rebases": s.cloud_rebases, "cloud_out_of_range": s.cloud_out_of_range,
        "mixed_pixels": s.mixed_pixels,
        "poses_accepted": s.poses_accepted,
        "poses_rejected_content": s.poses_rejected_content,
        "poses_rejected_stamp": s.poses_rejected_stamp,
        "tilt_datagrams": s.tilt_datagrams, "tilt_foreign": s.tilt_foreign, "tilt_bad": s.tilt_bad,
        "scan_rate_hz": s.scan_rate_hz,
        "last_error": s.error(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use scorer::geometry::{MountParams, Rigid, StampedPose};
    use shm_types::AttackCandidate;

    fn f32_at(data: &[u8], at: usize) -> f32 {
        f32::from_le_bytes(data[at..at + 4].try_into().unwrap())
    }

    #[test]
    fn a_scan_line_lands_where_the_pose_at_each_beam_puts_it() {
        let mount_params = MountParams::default();
        let mount = Mount::new(&mount_params);
        let mut poses = PoseTrack::new(16, 1.0);
        // The machine drives +x at 1 m/s: 1 m between beam 0 and beam 1.
        for (t, x) in [(0u64, 500_000.0), (1_000_000_000, 500_001.0)] {
            poses.push(StampedPose {
                stamp_ns: t,
                pose: Rigid {
                    rotation: DQuat::IDENTITY,
                    translation: DVec3::new(x, 6_000_000.0, 0.0),
                },
            });
        }
        let mut site = Site::default();
        site.anchor(DVec3::new(500_000.0, 6_000_000.0, 0.0));
        let h = ScanLineHeader {
            first_beam_ns: 0,
            beam_interval_ns: 1e9,
            start_angle_rad: 0.0,
            step_rad: 0.0,
            beam_count: 3,
            echo_count: 1,
            ..Default::default()
        };
        let beams = [
            Beam {
                range_m: 5.0,
                rssi: 100,
                ..Default::default()
            },
            Beam {
                range_m: 5.0,
                ..Default::default()
            },
            Beam::default(), // no echo: left out
        ];
        let cloud = scan_line(
            &h,
            &beams,
            &mount,
            &poses,
            &site,
            &WallClock::with_offset(0),
        )
        .unwrap();
        assert_eq!(cloud.data.len(), 2 * 16);
        let first = mount.to_vehicle(5.0, 1.0, 0.0, 0.0);
        assert!((f32_at(&cloud.data, 0) - first.x as f32).abs() < 1e-4);
        assert!((f32_at(&cloud.data, 16) - (first.x + 1.0) as f32).abs() < 1e-4);
        assert!((f32_at(&cloud.data, 8) - first.z as f32).abs() < 1e-4);
        assert_eq!(f32_at(&cloud.data, 12), 100.0);
        assert_eq!(cloud.frame_id, "site");
    }

    #[test]
    fn the_scored_cloud_keeps_millimetres_at_utm_coordinates() {
        let origin = [512_345.678, 6_543_210.987, 120.5];
        let mut site = Site::default();
        site.anchor(DVec3::new(512_300.0, 6_543_200.0, 120.0));
        let h = ScoredCloudHeader {
            origin,
            count: 1,
            ..Default::default()
        };
        let p = ScoredPoint {
            offset: [1.0, -2.0, 0.25],
            cluster: 3,
            class: point_class::PILE,
            reserved: [0; 3],
        };
        let cloud = scored_cloud(&h, &[p], &site, &WallClock::with_offset(0));
        let x = f32_at(&cloud.data, 0) as f64 + 512_300.0;
        let y = f32_at(&cloud.data, 4) as f64 + 6_543_200.0;
        assert!((x - 512_346.678).abs() < 1e-3, "{x}");
        assert!((y - 6_543_208.987).abs() < 1e-3, "{y}");
        assert_eq!(&cloud.data[12..16], &class_rgba(point_class::PILE));
        assert_eq!(cloud.data[16], point_class::PILE);
        assert_eq!(
            u32::from_le_bytes(cloud.data[20..24].try_into().unwrap()),
            3
        );
    }

    #[test]
    fn candidates_become_arrows_ending_at_the_attack_point() {
        let mut c = AttackCandidates {
            count: 2,
            chosen: 1,
            flags: candidate_flags::NEW_CHOICE,
            ground_normal: [0.0, 0.0, 1.0],
            ..Default::default()
        };
        c.candidates[0] = AttackCandidate {
            position: [10.0, 0.0, 0.0],
            heading_rad: 0.0,
            score: 0.5,
            ..Default::default()
        };
        c.candidates[1] = AttackCandidate {
            position: [8.0, 3.0, 0.0],
            heading_rad: std::f64::consts::FRAC_PI_2,
            score: 0.4,
            ..Default::default()
        };
        let clock = WallClock::with_offset(0);
        let u = candidates(&c, &Site::default(), &clock);
        let e = &u.entities[0];
        assert_eq!((e.arrows.len(), e.texts.len()), (2, 2));
        // The chosen one (rank 2) heads +y and ends at (8, 3).
        let a = &e.arrows[1];
        let p = a.pose.as_ref().unwrap().position.as_ref().unwrap();
        assert!(
            (p.x - 8.0).abs() < 1e-9 && (p.y - 1.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!((a.shaft_length + a.head_length - 2.0).abs() < 1e-9);
        assert_eq!(a.color.as_ref().unwrap().r, 0.95);
        assert!(e.texts[1].text.starts_with("chosen #2 score 0.400"));
        let log = choice_log(&c, &clock).unwrap();
        assert!(
            log.message.contains("attack at (8.00, 3.00) heading 90.0°"),
            "{}",
            log.message
        );
        let j = candidates_json(&c);
        assert_eq!(j["chosen"], 1);
        assert_eq!(j["flags"][0], "NEW_CHOICE");
        assert_eq!(j["candidates"][1]["heading_deg"], 90.0);
    }

    #[test]
    fn the_ground_plane_lies_under_the_cloud_turned_to_its_normal() {
        let n = DVec3::new(0.0, 0.1, 1.0).normalize();
        let c = AttackCandidates {
            ground_normal: n.to_array(),
            ground_offset: 0.5,
            cloud_origin: [3.0, 4.0, 9.0],
            pile_volume_m3: 83.8,
            piles: 1,
            ..Default::default()
        };
        let u = ground(&c, &Site::default(), &WallClock::with_offset(0));
        let cube = &u.entities[0].cubes[0];
        let p = cube.pose.as_ref().unwrap().position.as_ref().unwrap();
        let centre = DVec3::new(p.x, p.y, p.z);
        assert!((n.dot(centre) - 0.5).abs() < 1e-9, "on the plane");
        let q = cube.pose.as_ref().unwrap().orientation.as_ref().unwrap();
        let up = DQuat::from_xyzw(q.x, q.y, q.z, q.w) * DVec3::Z;
        assert!((up - n).length() < 1e-9);
        assert!(u.entities[0].texts[0].text.contains("pile 83.8 m³"));
        let none = AttackCandidates {
            flags: candidate_flags::NO_GROUND,
            ..c
        };
        assert!(
            ground(&none, &Site::default(), &WallClock::with_offset(0)).entities[0]
                .cubes
                .is_empty()
        );
    }

    #[test]
    fn a_state_change_and_a_new_error_are_logged_once() {
        let clock = WallClock::with_offset(0);
        let mut s = DaemonStatus {
            state: daemon_state::CONNECTING,
            ..Default::default()
        };
        assert_eq!(status_logs(None, &s, &clock).len(), 1);
        let prev = s;
        assert!(status_logs(Some(&prev), &s, &clock).is_empty());
        s.state = daemon_state::BACKOFF;
        s.set_error("connection refused");
        let logs = status_logs(Some(&prev), &s, &clock);
        assert_eq!(logs.len(), 2);
        assert_eq!(logs[0].level, Level::Warning as i32);
        assert!(logs[1].message.contains("connection refused"));
    }
}
