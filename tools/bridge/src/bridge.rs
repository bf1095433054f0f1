//! The IO shell: iceoryx2 subscriptions in, Zenoh puts out.

use crate::encode;
use shm_types::open;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// What to do.
#[derive(Debug, Clone)]
pub struct Options {
    /// The machine's name: the key chunk after `pilepose/`.
    pub machine: String,
    /// The daemon's iceoryx2 prefix.
    pub prefix: String,
    /// Zenoh endpoints to connect to (`tcp/10.0.0.5:7447`); none: discover peers by scouting.
    pub connect: Vec<String>,
    /// Zenoh endpoints to listen on.
    pub listen: Vec<String>,
    /// Whether to look for peers by multicast (off when endpoints are given).
    pub multicast: bool,
    /// Stop after this long.
    pub seconds: Option<f64>,
}

/// Why the bridge could not run.
#[derive(Debug)]
pub enum BridgeError {
    /// `--machine` is not one key chunk.
    Machine(String),
    /// The iceoryx2 side.
    Ipc(String),
    /// The Zenoh side.
    Zenoh(String),
}

impl std::fmt::Display for BridgeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BridgeError::Machine(m) => write!(
                f,
                "--machine {m:?}: letters, digits, '-', '_' and '.' only (it becomes a key chunk)"
            ),
            BridgeError::Ipc(e) => write!(f, "iceoryx2: {e}"),
            BridgeError::Zenoh(e) => write!(f, "zenoh: {e}"),
        }
    }
}

impl std::error::Error for BridgeError {}

/// What went out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Samples put, per key.
    pub samples: BTreeMap<String, u64>,
    /// Payload bytes put, per key.
    pub bytes: BTreeMap<String, u64>,
    /// Seconds it ran.
    pub seconds: f64,
}

impl Summary {
    fn add(&mut self, key: &str, n: usize) {
        *self.samples.entry(key.to_owned()).or_default() += 1;
        *self.bytes.entry(key.to_owned()).or_default() += n as u64;
    }

    /// As JSON, with the payload bytes per second.
    pub fn json(&self) -> serde_json::Value {
        let total: u64 = self.bytes.values().sum();
        serde_json::json!({
            "samples": self.samples,
            "bytes": self.bytes,
            "seconds": self.seconds,
            "bytes_per_second": total as f64 / self.seconds.max(1e-9),
        })
    }
}

/// The Zenoh configuration for these options: peer mode, the endpoints given.
pub fn zenoh_config(o: &Options) -> Result<zenoh::Config, BridgeError> {
    let mut c = zenoh::Config::default();
    let z = |e: zenoh::Error| BridgeError::Zenoh(e.to_string());
    c.insert_json5("mode", "\"peer\"").map_err(z)?;
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    c.insert_json5("connect/endpoints", &list(&o.connect))
        .map_err(z)?;
    c.insert_json5("listen/endpoints", &list(&o.listen))
        .map_err(z)?;
    c.insert_json5(
        "scouting/multicast/enabled",
        if o.multicast { "true" } else { "false" },
    )
    .map_err(z)?;
    Ok(c)
}

fn ipc<T, E: std::fmt::Debug>(what: &str, r: Result<T, E>) -> Result<T, BridgeError> {
    r.map_err(|e| BridgeError::Ipc(format!("{what}: {e:?}")))
}

fn unix_offset_ns() -> i128 {
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    wall - i128::from(shm_types::monotonic_ns())
}

/// Runs until `stop` or `seconds`. `ready` is called once both sides are open.
pub fn run(o: &Options, stop: &AtomicBool, ready: impl FnOnce()) -> Result<Summary, BridgeError> {
    if !encode::valid_machine(&o.machine) {
        return Err(BridgeError::Machine(o.machine.clone()));
    }
    let session = zenoh::open(zenoh_config(o)?)
        .wait()
        .map_err(|e| BridgeError::Zenoh(e.to_string()))?;
    let publisher = |topic: &str| {
        session
            .declare_publisher(encode::key(&o.machine, topic))
            .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
            .wait()
            .map_err(|e| BridgeError::Zenoh(e.to_string()))
    };
    let (p_cand, p_vol, p_status, p_map) = (
        publisher("candidates")?,
        publisher("volume")?,
        publisher("status")?,
        publisher("pile_map")?,
    );

    let node = ipc("node", open::node(&o.prefix))?;
    let limits = open::Limits::default();
    let cand_svc = ipc("candidates", open::candidates(&node, limits))?;
    let cands = ipc("candidates", cand_svc.subscriber_builder().create())?;
    let status_svc = ipc("status", open::status(&node, limits))?;
    let status = ipc("status", status_svc.subscriber_builder().create())?;
    let cloud_svc = ipc("scored cloud", open::cloud(&node, limits))?;
    let cloud = ipc("scored cloud", cloud_svc.subscriber_builder().create())?;
    ready();

    let offset = unix_offset_ns();
    let unix = |mono: u64| (i128::from(mono) + offset).max(0) as u64;
    let mut summary = Summary::default();
    let started = Instant::now();
    let deadline = o
        .seconds
        .map(|s| started + Duration::from_secs_f64(s.max(0.0)));
    let z = |e: zenoh::Error| BridgeError::Zenoh(e.to_string());
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        let mut got = false;
        while let Ok(Some(s)) = cands.receive() {
            got = true;
            let c = *s.payload();
            let t = unix(c.last_line_ns);
            let b = encode::candidates(&o.machine, &c, t);
            summary.add("candidates", b.len());
            p_cand.put(b).wait().map_err(z)?;
            let b = encode::volume(&o.machine, &c, t);
            summary.add("volume", b.len());
            p_vol.put(b).wait().map_err(z)?;
        }
        while let Ok(Some(s)) = status.receive() {
            got = true;
            let st = *s.payload();
            let b = encode::status(&o.machine, &st, unix(st.stamp_ns));
            summary.add("status", b.len());
            p_status.put(b).wait().map_err(z)?;
        }
        while let Ok(Some(s)) = cloud.receive() {
            got = true;
            let h = *s.user_header();
            let b = encode::pile_map(&o.machine, &h, s.payload(), unix(h.last_line_ns));
            summary.add("pile_map", b.len());
            p_map.put(b).wait().map_err(z)?;
        }
        if !got {
            // A sweep takes seconds and status comes once a second: look again in 20 ms.
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(listen: &[&str]) -> Options {
        Options {
            machine: "loader-1".into(),
            prefix: "iox2_".into(),
            connect: Vec::new(),
            listen: listen.iter().map(|s| (*s).to_owned()).collect(),
            multicast: false,
            seconds: None,
        }
    }

    #[test]
    fn it_listens_only_where_it_is_told() {
        // By default nowhere (an empty list, checked by hand with `ss -ltn`: no socket), and no
        // multicast scouting.
        let c = zenoh_config(&options(&[])).unwrap();
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        let c = zenoh_config(&options(&["tcp/127.0.0.1:0"])).unwrap();
        assert_eq!(
            c.get_json("listen/endpoints").unwrap(),
            r#"["tcp/127.0.0.1:0"]"#
        );
    }
}
