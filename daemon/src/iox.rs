//! iceoryx2 set-up shared by the daemon's threads: one configuration (prefix), nodes without
//! iceoryx2's own signal handlers, stale-resource cleanup, and services opened with retries.

use iceoryx2::config::Config;
use iceoryx2::prelude::*;
use std::time::Duration;

/// An iceoryx2 configuration with the given resource prefix.
pub fn config(prefix: &str) -> Result<Config, String> {
    let mut cfg = Config::default();
    cfg.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| format!("ipc.prefix {prefix:?}: {e:?}"))?;
    Ok(cfg)
}

/// A node named `name`. Signal handling stays with the daemon (signal-hook), never iceoryx2's.
pub fn node(cfg: &Config, name: &str) -> Result<Node<ipc::Service>, String> {
    let node_name: NodeName = name
        .try_into()
        .map_err(|e| format!("node name {name:?}: {e:?}"))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| format!("cannot create iceoryx2 node {name}: {e:?}"))
}

/// Removes what dead nodes (a `kill -9`ed daemon) left behind. Returns how many were cleaned.
pub fn remove_stale(cfg: &Config) -> usize {
    let mut cleaned = 0;
    let _ = Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            cleaned += 1;
        }
        CallbackProgression::Continue
    });
    cleaned
}

/// Removes every file iceoryx2 keeps under `prefix` (its shared memory in /dev/shm, its node and
/// service files in /tmp/iceoryx2), for a prefix no process uses any more: a test's own, once its
/// daemon stopped. Returns how many were removed.
pub fn remove_files(prefix: &str) -> usize {
    let mut removed = 0;
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix)
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    removed
}

/// Runs `open` until it succeeds, cleaning stale resources between tries (a crashed predecessor's
/// ports can make the first attempts fail with `ExceedsMax…` or a corrupted-state error).
pub fn retry<T, E: std::fmt::Debug>(
    what: &str,
    cfg: &Config,
    mut open: impl FnMut() -> Result<T, E>,
) -> Result<T, String> {
    let mut last = None;
    for attempt in 0..20 {
        match open() {
            Ok(v) => return Ok(v),
            Err(e) => {
                log::debug!("{what}: attempt {attempt}: {e:?}");
                last = Some(format!("{e:?}"));
                remove_stale(cfg);
                std::thread::sleep(Duration::from_millis(25 * (attempt + 1)));
            }
        }
    }
    Err(format!("cannot open {what}: {}", last.unwrap_or_default()))
}

/// An event service as `shm_types::open` opens it.
type EventPorts = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// A port (`create`: a notifier or a listener) of the event `open_event` opens ("`what` event",
/// then "`what` `port`"), each retried as [`retry`] does. The port keeps the service open.
fn event_port<P, E: std::fmt::Debug, F: std::fmt::Debug>(
    what: &str,
    port: &str,
    cfg: &Config,
    open_event: impl FnMut() -> Result<EventPorts, E>,
    create: impl Fn(&EventPorts) -> Result<P, F>,
) -> Result<P, String> {
    let event = retry(&format!("{what} event"), cfg, open_event)?;
    retry(&format!("{what} {port}"), cfg, || create(&event))
}

/// The notifier of the event `open_event` opens (a scan line's, the candidates').
pub fn notifier<E: std::fmt::Debug>(
    what: &str,
    cfg: &Config,
    open_event: impl FnMut() -> Result<EventPorts, E>,
) -> Result<iceoryx2::port::notifier::Notifier<ipc::Service>, String> {
    event_port(what, "notifier", cfg, open_event, |e| {
        e.notifier_builder().create()
    })
}

/// The listener of the event `open_event` opens.
pub fn listener<E: std::fmt::Debug>(
    what: &str,
    cfg: &Config,
    open_event: impl FnMut() -> Result<EventPorts, E>,
) -> Result<iceoryx2::port::listener::Listener<ipc::Service>, String> {
    event_port(what, "listener", cfg, open_event, |e| {
        e.listener_builder().create()
    })
}

/// The service limits the `[ipc]` section sets.
pub fn limits(cfg: &pilepose_config::Config) -> shm_types::open::Limits {
    shm_types::open::Limits {
        max_subscribers: cfg.ipc.max_subscribers,
        line_buffer: cfg.ipc.subscriber_buffer,
    }
}
