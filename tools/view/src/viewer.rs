//! The IO shell: subscribes to the daemon's services and logs what comes to Foxglove channels,
//! which the WebSocket server and the MCAP writer (either or both) take.

use crate::clock::WallClock;
use crate::frames::{self, Site};
use crate::messages;
use crate::raw;
use foxglove::messages::{FrameTransforms, Log, PointCloud, SceneUpdate};
use foxglove::{Channel, Context, RawChannel, Schema};
use glam::DVec3;
use scorer::geometry::{Mount, MountParams, PoseTrack};
use scorer::pose_gate::PoseGate;
use shm_types::{DaemonStatus, monotonic_ns, open};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What to do.
#[derive(Debug, Clone)]
pub struct Options {
    /// The daemon's iceoryx2 prefix.
    pub prefix: String,
    /// Serve the Foxglove WebSocket protocol here (host, port; port 0 picks one).
    pub server: Option<(String, u16)>,
    /// Write an MCAP file here.
    pub mcap: Option<PathBuf>,
    /// The lidar's mount (the daemon's `[mount]`), to place scan lines and the lidar frame.
    pub mount: MountParams,
    /// Stop after this long.
    pub seconds: Option<f64>,
    /// The daemon's configuration file's text, kept in the MCAP file for a replay.
    pub config_text: Option<String>,
}

/// Why the viewer could not run.
#[derive(Debug)]
pub enum ViewError {
    /// The iceoryx2 node or a service could not be opened.
    Ipc(String),
    /// The WebSocket server did not start (the port is taken, say).
    Server(String),
    /// The MCAP file could not be written.
    Mcap(String),
}

impl std::fmt::Display for ViewError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ViewError::Ipc(e) => write!(f, "iceoryx2: {e}"),
            ViewError::Server(e) => write!(f, "WebSocket server: {e}"),
            ViewError::Mcap(e) => write!(f, "MCAP: {e}"),
        }
    }
}

impl std::error::Error for ViewError {}

/// What a session saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Messages logged per topic.
    pub messages: BTreeMap<String, u64>,
    /// Candidate sets (sweeps) seen.
    pub sweeps: u64,
    /// The WebSocket port served on.
    pub port: Option<u16>,
    /// The MCAP file written.
    pub mcap: Option<PathBuf>,
}

impl Summary {
    /// As JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "messages": self.messages,
            "sweeps": self.sweeps,
            "port": self.port,
            "mcap": self.mcap,
        })
    }
}

/// The Foxglove topics.
pub mod topics {
    /// Each scan line, placed in the site frame (`PointCloud`).
    pub const SCAN_LINES: &str = "/pilepose/scan_lines";
    /// Each sweep's scored cloud, coloured by class (`PointCloud`).
    pub const CLOUD: &str = "/pilepose/cloud";
    /// The ground plane and the pile volume (`SceneUpdate`).
    pub const GROUND: &str = "/pilepose/ground";
    /// The candidates as arrows (`SceneUpdate`).
    pub const CANDIDATES: &str = "/pilepose/candidates";
    /// world → site → vehicle → tilt_unit → lidar (`FrameTransforms`).
    pub const TF: &str = "/tf";
    /// State changes, errors and choices (`Log`).
    pub const LOG: &str = "/pilepose/log";
    /// Each candidate set as JSON, with its monotonic stamps.
    pub const CANDIDATES_JSON: &str = "/pilepose/candidates_json";
    /// Each status as JSON, with its monotonic stamp.
    pub const STATUS_JSON: &str = "/pilepose/status_json";
    /// Prefix of the channels holding the daemon's CLOCK_MONOTONIC stamp of every message on the
    /// typed channels above (their Foxglove schemas have no field for it): `/pilepose/stamps` +
    /// the typed channel's topic (`/pilepose/stamps/tf`, ...), one JSON `{topic, log_time_ns,
    /// monotonic_ns}` at each message's log time, so their log times go forward as the typed
    /// channel's do. The JSON and raw channels carry theirs inline.
    pub const STAMPS: &str = "/pilepose/stamps";
    /// The typed channels, each with its stamps channel.
    pub const TYPED: [&str; 6] = [SCAN_LINES, CLOUD, GROUND, CANDIDATES, TF, LOG];

    /// The stamps channel of typed channel `topic`.
    pub fn stamps_of(topic: &str) -> String {
        format!("{STAMPS}{topic}")
    }
}

struct Channels {
    scan_lines: Channel<PointCloud>,
    cloud: Channel<PointCloud>,
    ground: Channel<SceneUpdate>,
    candidates: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    log: Channel<Log>,
    candidates_json: Arc<RawChannel>,
    status_json: Arc<RawChannel>,
    /// Typed topic → its stamps channel.
    stamps: BTreeMap<&'static str, Arc<RawChannel>>,
    raw_lines: Arc<RawChannel>,
    raw_tilt: Arc<RawChannel>,
    raw_pose: Arc<RawChannel>,
    raw_candidates: Arc<RawChannel>,
    raw_status: Arc<RawChannel>,
}

fn json_channel(ctx: &Arc<Context>, topic: &str, name: &str) -> Result<Arc<RawChannel>, ViewError> {
    ctx.channel_builder(topic)
        .message_encoding("json")
        .schema(Schema::new(
            name,
            "jsonschema",
            br#"{"type":"object"}"#.to_vec(),
        ))
        .build_raw()
        .map_err(|e| ViewError::Mcap(format!("{topic}: {e}")))
}

fn raw_channel(
    ctx: &Arc<Context>,
    topic: &str,
    types: &[&str],
) -> Result<Arc<RawChannel>, ViewError> {
    let (name, data) = raw::schema(types);
    ctx.channel_builder(topic)
        .message_encoding(raw::ENCODING)
        .schema(Schema::new(name, raw::SCHEMA_ENCODING, data))
        .build_raw()
        .map_err(|e| ViewError::Mcap(format!("{topic}: {e}")))
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Result<Self, ViewError> {
        Ok(Channels {
            scan_lines: ctx.channel_builder(topics::SCAN_LINES).build(),
            cloud: ctx.channel_builder(topics::CLOUD).build(),
            ground: ctx.channel_builder(topics::GROUND).build(),
            candidates: ctx.channel_builder(topics::CANDIDATES).build(),
            tf: ctx.channel_builder(topics::TF).build(),
            log: ctx.channel_builder(topics::LOG).build(),
            candidates_json: json_channel(ctx, topics::CANDIDATES_JSON, "pilepose.Candidates")?,
            status_json: json_channel(ctx, topics::STATUS_JSON, "pilepose.Status")?,
            stamps: topics::TYPED
                .iter()
                .map(|&t| {
                    Ok((
                        t,
                        json_channel(ctx, &topics::stamps_of(t), "pilepose.Stamp")?,
                    ))
                })
                .collect::<Result<_, ViewError>>()?,
            raw_lines: raw_channel(ctx, raw::topics::SCAN_LINES, &["ScanLineHeader", "Beam"])?,
            raw_tilt: raw_channel(ctx, raw::topics::TILT, &["TiltSample"])?,
            raw_pose: raw_channel(ctx, raw::topics::VEHICLE_POSE, &["VehiclePose"])?,
            raw_candidates: raw_channel(
                ctx,
                raw::topics::CANDIDATES,
                &["AttackCandidates", "AttackCandidate"],
            )?,
            raw_status: raw_channel(ctx, raw::topics::STATUS, &["DaemonStatus"])?,
        })
    }
}

/// Counts what was logged where.
#[derive(Default)]
struct Counts(BTreeMap<String, u64>);

impl Counts {
    fn add(&mut self, topic: &str) {
        *self.0.entry(topic.to_owned()).or_default() += 1;
    }
}

fn log_raw(channel: &RawChannel, bytes: &[u8], unix_ns: u64) {
    channel.log_with_meta(bytes, foxglove::PartialMetadata::with_log_time(unix_ns));
}

impl Channels {
    /// Logs `msg` on the typed `channel` (topic `topic`) at `unix_ns`, and its monotonic stamp
    /// on the topic's stamps channel at the same log time.
    fn log_stamped<T: foxglove::Encode>(
        &self,
        channel: &Channel<T>,
        topic: &'static str,
        msg: &T,
        unix_ns: u64,
        monotonic_ns: u64,
        counts: &mut Counts,
    ) {
        channel.log_with_time(msg, unix_ns);
        counts.add(topic);
        if let Some(stamps) = self.stamps.get(topic) {
            let stamp = messages::stamp_json(topic, unix_ns, monotonic_ns);
            log_raw(stamps, stamp.to_string().as_bytes(), unix_ns);
            counts.add(&topics::stamps_of(topic));
        }
    }
}

fn ipc<T, E: std::fmt::Debug>(what: &str, r: Result<T, E>) -> Result<T, ViewError> {
    r.map_err(|e| ViewError::Ipc(format!("{what}: {e:?}")))
}

/// Runs until `stop` is raised or `seconds` pass. `ready` is called once the server is up and the
/// subscriptions exist, before any data, with the WebSocket port if there is a server: from then
/// on nothing the daemon publishes is missed.
pub fn run(
    opts: &Options,
    stop: &AtomicBool,
    ready: impl FnOnce(Option<u16>),
) -> Result<Summary, ViewError> {
    let ctx = Context::new();
    let channels = Channels::new(&ctx)?;
    let mut summary = Summary::default();

    let server = match &opts.server {
        Some((host, port)) => {
            let handle = foxglove::WebSocketServer::new()
                .name("pile-view")
                .context(&ctx)
                .bind(host.clone(), *port)
                // The raw channels are for the recording; Foxglove cannot decode them.
                .channel_filter_fn(|ch| !ch.topic().starts_with(raw::topics::PREFIX))
                .start_blocking()
                .map_err(|e| ViewError::Server(format!("{host}:{port}: {e}")))?;
            summary.port = Some(handle.port());
            Some(handle)
        }
        None => None,
    };
    let mcap = match &opts.mcap {
        Some(path) => {
            let options = foxglove::McapWriteOptions::new()
                .compression(Some(foxglove::McapCompression::Lz4))
                .profile("pilepose");
            let writer = foxglove::McapWriter::with_options(options)
                .context(&ctx)
                .create_new_buffered_file(path)
                .map_err(|e| ViewError::Mcap(format!("{}: {e}", path.display())))?;
            let mut meta = BTreeMap::new();
            meta.insert("prefix".to_owned(), opts.prefix.clone());
            meta.insert(
                "writer".to_owned(),
                format!("pile-view {}", env!("CARGO_PKG_VERSION")),
            );
            if let Some(text) = &opts.config_text {
                meta.insert("config".to_owned(), text.clone());
            }
            writer
                .write_metadata(raw::METADATA, meta)
                .map_err(|e| ViewError::Mcap(format!("{}: {e}", path.display())))?;
            summary.mcap = Some(path.clone());
            Some(writer)
        }
        None => None,
    };

    let node = ipc("node", open::node(&opts.prefix))?;
    let limits = open::Limits::default();
    let lines_svc = ipc("scan lines", open::scan_lines(&node, limits))?;
    let lines = ipc("scan lines", lines_svc.subscriber_builder().create())?;
    let tilt_svc = ipc("tilt", open::tilt(&node, limits))?;
    let tilt = ipc("tilt", tilt_svc.subscriber_builder().create())?;
    let pose_svc = ipc("vehicle poses", open::vehicle_pose(&node, limits))?;
    let poses = ipc("vehicle poses", pose_svc.subscriber_builder().create())?;
    let cand_svc = ipc("candidates", open::candidates(&node, limits))?;
    let candidates = ipc("candidates", cand_svc.subscriber_builder().create())?;
    let status_svc = ipc("status", open::status(&node, limits))?;
    let status = ipc("status", status_svc.subscriber_builder().create())?;
    let cloud_svc = ipc("scored cloud", open::cloud(&node, limits))?;
    let cloud = ipc("scored cloud", cloud_svc.subscriber_builder().create())?;

    ready(summary.port);
    let clock = WallClock::now();
    let mount = Mount::new(&opts.mount);
    let mut track = PoseTrack::new(4096, 0.5);
    let mut gate = PoseGate::new();
    let mut site = Site::default();
    let mut last_tf_ns = 0u64;
    let mut last_status: Option<DaemonStatus> = None;
    let mut counts = Counts::default();
    let deadline = opts
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));

    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        let mut got = false;
        while let Ok(Some(s)) = poses.receive() {
            got = true;
            let p = *s.payload();
            let t = clock.unix_ns(p.stamp_ns);
            log_raw(&channels.raw_pose, shm_types::bytes::of(&p), t);
            counts.add(raw::topics::VEHICLE_POSE);
            if let Ok(ok) = gate.check(&assembly::feed::pose_input(&p), monotonic_ns()) {
                site.anchor(ok.pose.translation);
                track.push(ok);
            }
        }
        while let Ok(Some(s)) = tilt.receive() {
            got = true;
            let sample = *s.payload();
            log_raw(
                &channels.raw_tilt,
                shm_types::bytes::of(&sample),
                clock.unix_ns(sample.received_ns),
            );
            counts.add(raw::topics::TILT);
        }
        while let Ok(Some(s)) = lines.receive() {
            got = true;
            let h = *s.user_header();
            let t = clock.unix_ns(h.first_beam_ns);
            log_raw(&channels.raw_lines, &raw::scan_line(&h, s.payload()), t);
            counts.add(raw::topics::SCAN_LINES);
            let tilt_now = f64::from(h.tilt_first_rad);
            if !site.is_anchored() {
                // No pose yet: the machine stands at the world's origin, as the daemon takes it.
                site.anchor(DVec3::ZERO);
            }
            if let Some(pc) = messages::scan_line(&h, s.payload(), &mount, &track, &site, &clock) {
                let ch = &channels.scan_lines;
                channels.log_stamped(ch, topics::SCAN_LINES, &pc, t, h.first_beam_ns, &mut counts);
            }
            // The frame tree once a line, at its first beam: the tilt moves the lidar frame at
            // the line rate, and the pose there is the one its points were placed with. Never
            // back in time, so that the channel's log times only go forward.
            let tf_ns = h.first_beam_ns.max(last_tf_ns);
            last_tf_ns = tf_ns;
            let vehicle = track.at(tf_ns).pose;
            let tree = frames::tree(
                &site,
                vehicle,
                tilt_now,
                &opts.mount,
                clock.timestamp(tf_ns),
            );
            let tf_unix = clock.unix_ns(tf_ns);
            channels.log_stamped(&channels.tf, topics::TF, &tree, tf_unix, tf_ns, &mut counts);
        }
        while let Ok(Some(s)) = candidates.receive() {
            got = true;
            let c = *s.payload();
            let t = clock.unix_ns(c.last_line_ns);
            site.anchor(DVec3::from(c.cloud_origin));
            log_raw(&channels.raw_candidates, shm_types::bytes::of(&c), t);
            counts.add(raw::topics::CANDIDATES);
            let mono = c.last_line_ns;
            let ground = messages::ground(&c, &site, &clock);
            channels.log_stamped(
                &channels.ground,
                topics::GROUND,
                &ground,
                t,
                mono,
                &mut counts,
            );
            let arrows = messages::candidates(&c, &site, &clock);
            let ch = &channels.candidates;
            channels.log_stamped(ch, topics::CANDIDATES, &arrows, t, mono, &mut counts);
            log_raw(
                &channels.candidates_json,
                messages::candidates_json(&c).to_string().as_bytes(),
                t,
            );
            counts.add(topics::CANDIDATES_JSON);
            if let Some(l) = messages::choice_log(&c, &clock) {
                channels.log_stamped(&channels.log, topics::LOG, &l, t, mono, &mut counts);
            }
            summary.sweeps += 1;
        }
        while let Ok(Some(s)) = cloud.receive() {
            got = true;
            let h = *s.user_header();
            site.anchor(DVec3::from(h.origin));
            let pc = messages::scored_cloud(&h, s.payload(), &site, &clock);
            let (t, mono) = (clock.unix_ns(h.last_line_ns), h.last_line_ns);
            channels.log_stamped(&channels.cloud, topics::CLOUD, &pc, t, mono, &mut counts);
        }
        while let Ok(Some(s)) = status.receive() {
            got = true;
            let st = *s.payload();
            let t = clock.unix_ns(st.stamp_ns);
            log_raw(&channels.raw_status, shm_types::bytes::of(&st), t);
            counts.add(raw::topics::STATUS);
            log_raw(
                &channels.status_json,
                messages::status_json(&st).to_string().as_bytes(),
                t,
            );
            counts.add(topics::STATUS_JSON);
            for l in messages::status_logs(last_status.as_ref(), &st, &clock) {
                channels.log_stamped(&channels.log, topics::LOG, &l, t, st.stamp_ns, &mut counts);
            }
            last_status = Some(st);
        }
        if !got {
            // Nothing came: look again in 5 ms (a scan line comes every 20 ms at 50 Hz).
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    summary.messages = counts.0;
    if let Some(w) = mcap {
        w.close().map_err(|e| ViewError::Mcap(e.to_string()))?;
    }
    if let Some(s) = server {
        let _ = s.stop();
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Foxglove layout in docs/ names only topics and frames this viewer serves.
    #[test]
    fn the_layout_file_shows_what_the_viewer_serves() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../docs/foxglove/pilepose-layout.json");
        let text = std::fs::read_to_string(&path).unwrap();
        let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
        let served = [
            topics::SCAN_LINES,
            topics::CLOUD,
            topics::GROUND,
            topics::CANDIDATES,
            topics::TF,
            topics::LOG,
            topics::CANDIDATES_JSON,
            topics::STATUS_JSON,
        ];
        let panels = layout["configById"].as_object().unwrap();
        let three_d = &panels["3D!pilepose"];
        assert_eq!(three_d["followTf"], crate::frames::names::SITE);
        for topic in three_d["topics"].as_object().unwrap().keys() {
            assert!(served.contains(&topic.as_str()), "{topic}");
        }
        for path in text.split('"').filter(|s| s.starts_with("/pilepose/")) {
            let topic = path.split(['.', '[']).next().unwrap();
            assert!(served.contains(&topic), "{path}");
        }
        // Every panel the layout tree places is configured.
        let tree = layout["layout"].to_string();
        for id in panels.keys() {
            assert!(tree.contains(&format!("\"{id}\"")), "{id} is not placed");
        }
    }
}
