//! `pile-view` against the daemon on its simulated scanner (in this process, over real TCP and
//! real iceoryx2): a Foxglove WebSocket client decodes every channel it serves, and the MCAP file
//! `pile-view record` writes reads back with the `mcap` crate.

mod common;

use common::Daemon;
use foxglove::messages::{FrameTransforms, Log, PointCloud, SceneUpdate};
use prost::Message;
use serde_json::Value;
use shm_types::AttackCandidates;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Viewer(Child);

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Decodes a message of a channel by its schema name, into something the test can judge.
fn decode(schema: &str, data: &[u8]) -> Value {
    match schema {
        "foxglove.PointCloud" => {
            let m = PointCloud::decode(data).unwrap();
            serde_json::json!({"frame": m.frame_id, "points": m.data.len() / m.point_stride as usize,
                "fields": m.fields.iter().map(|f| f.name.clone()).collect::<Vec<_>>()})
        }
        "foxglove.SceneUpdate" => {
            let m = SceneUpdate::decode(data).unwrap();
            let e = &m.entities[0];
            serde_json::json!({"id": e.id, "frame": e.frame_id, "arrows": e.arrows.len(),
                "cubes": e.cubes.len(), "texts": e.texts.iter().map(|t| t.text.clone()).collect::<Vec<_>>()})
        }
        "foxglove.FrameTransforms" => {
            let m = FrameTransforms::decode(data).unwrap();
            serde_json::json!({"children": m.transforms.iter().map(|t| t.child_frame_id.clone()).collect::<Vec<_>>()})
        }
        "foxglove.Log" => {
            let m = Log::decode(data).unwrap();
            serde_json::json!({"message": m.message, "level": m.level})
        }
        _ => serde_json::from_slice(data).unwrap(),
    }
}

#[test]
fn a_foxglove_client_decodes_every_channel_pile_view_serves() {
    let daemon = Daemon::start("fgws");
    let mut viewer = Viewer(
        Command::new(env!("CARGO_BIN_EXE_pile-view"))
            .args(["--port", "0", "--prefix", &daemon.prefix])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // The port it picked, from its first words.
    let mut stderr = BufReader::new(viewer.0.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    let port: u16 = line
        .split("ws://127.0.0.1:")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {line:?}"));

    let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let mut request = tungstenite::client::IntoClientRequest::into_client_request(format!(
        "ws://127.0.0.1:{port}/"
    ))
    .unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, response) = tungstenite::client::client(request, stream).unwrap();
    assert_eq!(
        response.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1"
    );

    // channel id → (topic, schema name); subscription id = channel id.
    let mut channels: BTreeMap<u64, (String, String)> = BTreeMap::new();
    let mut got: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    let wanted: BTreeSet<&str> = [
        "/pilepose/scan_lines",
        "/pilepose/cloud",
        "/pilepose/ground",
        "/pilepose/candidates",
        "/tf",
        "/pilepose/log",
        "/pilepose/candidates_json",
        "/pilepose/status_json",
    ]
    .into();
    let mut server_info = None;
    let deadline = Instant::now() + Duration::from_secs(90);
    while Instant::now() < deadline {
        let done = wanted
            .iter()
            .all(|t| got.get(*t).is_some_and(|v| !v.is_empty()));
        // Two candidate sets, so that one has a chosen pose.
        if done && got["/pilepose/candidates_json"].len() >= 3 {
            break;
        }
        let msg = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        match msg {
            tungstenite::Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                match v["op"].as_str() {
                    Some("serverInfo") => server_info = Some(v),
                    Some("advertise") => {
                        let mut subs = Vec::new();
                        for c in v["channels"].as_array().unwrap() {
                            let id = c["id"].as_u64().unwrap();
                            let topic = c["topic"].as_str().unwrap().to_owned();
                            let schema = c["schemaName"].as_str().unwrap().to_owned();
                            assert!(
                                !topic.starts_with("/pilepose/raw/"),
                                "the raw channels are for MCAP only: {topic}"
                            );
                            subs.push(serde_json::json!({"id": id, "channelId": id}));
                            channels.insert(id, (topic, schema));
                        }
                        let sub = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                        ws.send(tungstenite::Message::text(sub.to_string()))
                            .unwrap();
                    }
                    _ => {}
                }
            }
            tungstenite::Message::Binary(b) => {
                // Message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
                if b.first() != Some(&1) {
                    continue;
                }
                let sub = u64::from(u32::from_le_bytes(b[1..5].try_into().unwrap()));
                let log_ns = u64::from_le_bytes(b[5..13].try_into().unwrap());
                // Wall-clock log times: after 2020, and not in the future.
                assert!(log_ns > 1_577_836_800_000_000_000, "{log_ns}");
                let (topic, schema) = &channels[&sub];
                got.entry(topic.clone())
                    .or_default()
                    .push(decode(schema, &b[13..]));
            }
            _ => {}
        }
    }
    let info = server_info.expect("a serverInfo message");
    assert_eq!(info["name"], "pile-view");
    for t in &wanted {
        assert!(
            got.get(*t).is_some_and(|v| !v.is_empty()),
            "nothing on {t}; got {:?}",
            got.keys()
        );
    }

    // What each channel says, against what the daemon published beside it.
    let sets = &got["/pilepose/candidates_json"];
    let last = sets.last().unwrap();
    let chosen = last["chosen"]
        .as_u64()
        .expect("a chosen pose by the third sweep") as usize;
    let k = &last["candidates"][chosen];
    // The twin cones' foot: 6 m around (14, ±2.2).
    let (x, y) = (k["x"].as_f64().unwrap(), k["y"].as_f64().unwrap());
    let off = ((14.0 - x).hypot(2.2 - y.abs()) - 6.0).abs();
    assert!(
        off < 0.5,
        "chosen ({x:.2}, {y:.2}) is {off:.2} m off the foot"
    );
    let scenes = &got["/pilepose/candidates"];
    let arrows: BTreeSet<u64> = scenes
        .iter()
        .map(|s| s["arrows"].as_u64().unwrap())
        .collect();
    let counts: BTreeSet<u64> = sets
        .iter()
        .map(|s| s["candidates"].as_array().unwrap().len() as u64)
        .collect();
    assert!(
        arrows.is_subset(&counts) || counts.is_subset(&arrows),
        "{arrows:?} vs {counts:?}"
    );
    assert!(scenes.iter().any(|s| {
        s["texts"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t.as_str().unwrap().starts_with("chosen #"))
    }));
    let ground = got["/pilepose/ground"].last().unwrap();
    assert_eq!(ground["cubes"], 1);
    assert!(
        ground["texts"][0]
            .as_str()
            .unwrap()
            .contains(" m³ in 1 pile(s)"),
        "{ground}"
    );
    let cloud = got["/pilepose/cloud"].last().unwrap();
    assert_eq!(cloud["frame"], "site");
    assert!(cloud["points"].as_u64().unwrap() > 1000, "{cloud}");
    assert_eq!(cloud["fields"][3], "red");
    let lines = got["/pilepose/scan_lines"].last().unwrap();
    assert!(lines["points"].as_u64().unwrap() > 10, "{lines}");
    assert_eq!(
        got["/tf"][0]["children"],
        serde_json::json!(["site", "vehicle", "tilt_unit", "lidar"])
    );
    // The daemon's state change, or (when the viewer saw it stream before this client had
    // subscribed: a log is not replayed to a late subscriber) the first choice it logged.
    let logs: Vec<&str> = got["/pilepose/log"]
        .iter()
        .map(|l| l["message"].as_str().unwrap())
        .collect();
    assert!(
        logs.iter().any(|m| m.starts_with("daemon streaming")
            || (m.starts_with("sweep ") && m.contains(": attack at ("))),
        "{logs:?}"
    );
    assert!(
        got["/pilepose/status_json"]
            .iter()
            .all(|s| s["monotonic_ns"].as_u64().unwrap() > 0)
    );
    let _ = ws.close(None);
    drop(viewer);
    drop(daemon);
}

#[test]
fn pile_view_record_writes_an_mcap_that_reads_back_sweep_by_sweep() {
    let daemon = Daemon::start("fgmcap");
    let dir = std::env::temp_dir().join(format!("pile-view-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_pile-view"))
        .args(["record", file.to_str().unwrap(), "--seconds", "9"])
        .args(["--prefix", &daemon.prefix, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    drop(daemon);

    let bytes = std::fs::read(&file).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let mut schemas: BTreeMap<String, (String, String)> = BTreeMap::new();
    let mut per_topic: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        schemas.insert(
            m.channel.topic.clone(),
            (schema.name.clone(), m.channel.message_encoding.clone()),
        );
        per_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, m.data.to_vec()));
    }
    // Every channel, with its schema.
    let expect = [
        ("/pilepose/scan_lines", "foxglove.PointCloud", "protobuf"),
        ("/pilepose/cloud", "foxglove.PointCloud", "protobuf"),
        ("/pilepose/ground", "foxglove.SceneUpdate", "protobuf"),
        ("/pilepose/candidates", "foxglove.SceneUpdate", "protobuf"),
        ("/tf", "foxglove.FrameTransforms", "protobuf"),
        ("/pilepose/log", "foxglove.Log", "protobuf"),
        ("/pilepose/candidates_json", "pilepose.Candidates", "json"),
        ("/pilepose/status_json", "pilepose.Status", "json"),
        (
            "/pilepose/stamps/pilepose/scan_lines",
            "pilepose.Stamp",
            "json",
        ),
        ("/pilepose/stamps/pilepose/cloud", "pilepose.Stamp", "json"),
        ("/pilepose/stamps/pilepose/ground", "pilepose.Stamp", "json"),
        (
            "/pilepose/stamps/pilepose/candidates",
            "pilepose.Stamp",
            "json",
        ),
        ("/pilepose/stamps/tf", "pilepose.Stamp", "json"),
        ("/pilepose/stamps/pilepose/log", "pilepose.Stamp", "json"),
        (
            "/pilepose/raw/scan_lines",
            "pilepose::ScanLineHeader.v1+pilepose::Beam.v1",
            "pilepose-shm",
        ),
        (
            "/pilepose/raw/tilt",
            "pilepose::TiltSample.v1",
            "pilepose-shm",
        ),
        (
            "/pilepose/raw/vehicle_pose",
            "pilepose::VehiclePose.v1",
            "pilepose-shm",
        ),
        (
            "/pilepose/raw/candidates",
            "pilepose::AttackCandidates.v5+pilepose::AttackCandidate.v2",
            "pilepose-shm",
        ),
        (
            "/pilepose/raw/status",
            "pilepose::DaemonStatus.v5",
            "pilepose-shm",
        ),
    ];
    for (topic, schema, encoding) in expect {
        assert_eq!(
            schemas.get(topic),
            Some(&(schema.to_owned(), encoding.to_owned())),
            "{topic}"
        );
        // As many messages as the summary says were logged.
        assert_eq!(
            per_topic[topic].len() as u64,
            summary["messages"][topic].as_u64().unwrap(),
            "{topic}"
        );
        // Log times go forward on every channel.
        let times: Vec<u64> = per_topic[topic].iter().map(|m| m.0).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{topic}: {times:?}");
    }

    // Sweep by sweep: each raw candidate set has its scene, its JSON and its scored cloud at the
    // same log time, and they agree.
    let raw: Vec<(u64, AttackCandidates)> = per_topic["/pilepose/raw/candidates"]
        .iter()
        .map(|(t, b)| (*t, shm_types::bytes::read::<AttackCandidates>(b).unwrap().0))
        .collect();
    assert!(raw.len() >= 3, "{} sweeps in 9 s", raw.len());
    let at = |topic: &str, t: u64| -> Vec<&Vec<u8>> {
        per_topic[topic]
            .iter()
            .filter(|m| m.0 == t)
            .map(|m| &m.1)
            .collect()
    };
    for (t, c) in &raw {
        let json: Value = serde_json::from_slice(at("/pilepose/candidates_json", *t)[0]).unwrap();
        assert_eq!(json["sweep_id"], c.sweep_id);
        assert_eq!(json["published_monotonic_ns"], c.published_ns);
        assert_eq!(
            json["candidates"].as_array().unwrap().len(),
            c.count as usize
        );
        let scene = SceneUpdate::decode(at("/pilepose/candidates", *t)[0].as_slice()).unwrap();
        assert_eq!(scene.entities[0].arrows.len(), c.count as usize);
        let sweep_meta = &scene.entities[0].metadata[0];
        assert_eq!(
            (sweep_meta.key.as_str(), sweep_meta.value.clone()),
            ("sweep_id", c.sweep_id.to_string())
        );
        let clouds = at("/pilepose/cloud", *t);
        if let Some(cloud) = clouds.first() {
            let pc = PointCloud::decode(cloud.as_slice()).unwrap();
            assert_eq!(
                pc.data.len() / pc.point_stride as usize,
                c.cloud_points as usize
            );
            // The class byte: as many pile points as the candidates count.
            let pile = pc
                .data
                .chunks(pc.point_stride as usize)
                .filter(|p| p[16] == shm_types::point_class::PILE)
                .count();
            assert_eq!(pile, c.pile_points as usize);
        }
    }
    let clouds_matched = raw
        .iter()
        .filter(|(t, _)| !at("/pilepose/cloud", *t).is_empty())
        .count();
    assert!(
        clouds_matched + 1 >= raw.len(),
        "{clouds_matched} of {}",
        raw.len()
    );

    // Every message on a typed channel has its monotonic stamp on its stamps channel, at its log
    // time; for a sweep's scene it is the candidates' last line.
    let stamps = |topic: &str| -> Vec<Value> {
        per_topic[&format!("/pilepose/stamps{topic}")]
            .iter()
            .map(|(_, b)| serde_json::from_slice(b).unwrap())
            .collect()
    };
    // The typed channels, as the schema list above names them.
    assert_eq!(
        pilepose_view::viewer::topics::TYPED
            .iter()
            .filter(|t| schemas.get(**t).is_some_and(|s| s.1 == "protobuf"))
            .count(),
        6
    );
    for topic in pilepose_view::viewer::topics::TYPED {
        let of_topic = stamps(topic);
        assert_eq!(of_topic.len(), per_topic[topic].len(), "{topic}");
        for (v, (t, _)) in of_topic.iter().zip(&per_topic[topic]) {
            assert_eq!(v["topic"], topic);
            assert_eq!(v["log_time_ns"].as_u64(), Some(*t), "{topic}");
            assert!(v["monotonic_ns"].as_u64().is_some_and(|m| m > 0 && m < *t));
        }
    }
    let scene_stamps = stamps("/pilepose/candidates");
    for (t, c) in &raw {
        let stamp = scene_stamps
            .iter()
            .find(|v| v["log_time_ns"].as_u64() == Some(*t))
            .unwrap();
        assert_eq!(stamp["monotonic_ns"].as_u64(), Some(c.last_line_ns));
    }

    // The raw scan lines read back whole, in sequence, with their poses around them.
    let lines: Vec<_> = per_topic["/pilepose/raw/scan_lines"]
        .iter()
        .map(|(_, b)| pilepose_view::raw::read_scan_line(b).unwrap())
        .collect();
    assert!(lines.len() > 200, "{} lines in 9 s at 50 Hz", lines.len());
    assert!(
        lines
            .windows(2)
            .all(|w| w[1].0.sequence == w[0].0.sequence + 1)
    );
    assert!(lines.iter().all(|(h, b)| b.len() == h.beam_count as usize));
    assert!(per_topic["/pilepose/raw/vehicle_pose"].len() > 200);
}
