//! The tilt-reader thread for `tilt.source = "udp"`: encoder datagrams from the configured source in,
//! [`TiltSample`]s out on the tilt service.

use crate::iox;
use assembly::tilt::TickScale;
use driver_sick::{EncoderDatagram, TickUnwrapper};
use pilepose_config::Config;
use shm_types::open;
use shm_types::{TiltSample, monotonic_ns};
use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

/// Whether a datagram's sender is the configured source (IP, or IP:port).
pub fn source_allowed(allowed: Option<&str>, from: SocketAddr) -> bool {
    match allowed {
        None => true,
        Some(a) => match (a.parse::<SocketAddr>(), a.parse::<IpAddr>()) {
            (Ok(sa), _) => sa == from,
            (_, Ok(ip)) => ip == from.ip(),
            _ => false,
        },
    }
}

/// What the tilt reader has seen, shared with the driver thread, which publishes it in the status.
#[derive(Debug, Default)]
pub struct TiltCounters {
    /// Datagrams from the source that decoded and were published.
    pub accepted: AtomicU64,
    /// Datagrams from other senders than `tilt.udp-source`, dropped.
    pub foreign: AtomicU64,
    /// Datagrams from the source that did not decode.
    pub bad: AtomicU64,
}

/// Runs until `stop`. Adds one to `endpoints_up` once its publisher and UDP socket exist.
pub fn run(
    cfg: &Config,
    ipc_cfg: &iceoryx2::config::Config,
    stop: &AtomicBool,
    endpoints_up: &AtomicUsize,
    counters: &TiltCounters,
) -> Result<(), String> {
    let node = iox::node(ipc_cfg, "pileposed-tilt")?;
    let svc = iox::retry("the tilt service", ipc_cfg, || {
        open::tilt(&node, iox::limits(cfg))
    })?;
    let publisher = iox::retry("the tilt publisher", ipc_cfg, || {
        svc.publisher_builder().create()
    })?;
    let socket = UdpSocket::bind(&cfg.tilt.udp_listen)
        .map_err(|e| format!("tilt.udp-listen {}: {e}", cfg.tilt.udp_listen))?;
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .map_err(|e| e.to_string())?;
    endpoints_up.fetch_add(1, Ordering::SeqCst);
    let scale = TickScale::from_config(&cfg.tilt);
    let mut unwrap = TickUnwrapper::new();
    let mut buf = [0u8; 256];
    let (mut accepted, mut rejected) = (0u64, 0u64);
    log::info!(
        "tilt: listening for encoder datagrams on {}",
        cfg.tilt.udp_listen
    );
    if cfg.tilt.udp_source.is_none() {
        log::warn!(
            "tilt: tilt.udp-source is not set, so datagrams from any sender are taken as the encoder's; set it to the encoder's address"
        );
    }
    while !stop.load(Ordering::Relaxed) {
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(r) => r,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => return Err(format!("tilt socket: {e}")),
        };
        if !source_allowed(cfg.tilt.udp_source.as_deref(), from) {
            rejected += 1;
            counters.foreign.fetch_add(1, Ordering::Relaxed);
            if rejected.is_power_of_two() {
                log::warn!("tilt: ignored {rejected} datagram(s) from {from}, not tilt.udp-source");
            }
            continue;
        }
        match EncoderDatagram::decode(&buf[..n]) {
            Ok(d) => {
                accepted += 1;
                counters.accepted.fetch_add(1, Ordering::Relaxed);
                let sample = TiltSample {
                    received_ns: monotonic_ns(),
                    device_us: unwrap.unwrap(d.device_time_us),
                    angle_rad: scale.angle(d.position),
                    rate_rad_s: f64::from(d.speed) * f64::from(scale.direction)
                        / scale.ticks_per_rad,
                    ticks: d.position,
                    source: 1,
                    sweep_id: 0,
                };
                if let Err(e) = publisher.send_copy(sample) {
                    log::debug!("tilt sample not sent: {e:?}");
                }
            }
            Err(e) => {
                counters.bad.fetch_add(1, Ordering::Relaxed);
                log::warn!("tilt: datagram from {from}: {e}");
            }
        }
    }
    log::info!("tilt: stopped ({accepted} datagrams, {rejected} from other sources)");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_configured_source_is_accepted() {
        let from: SocketAddr = "127.0.0.1:5000".parse().unwrap();
        assert!(source_allowed(None, from));
        assert!(source_allowed(Some("127.0.0.1"), from));
        assert!(source_allowed(Some("127.0.0.1:5000"), from));
        assert!(!source_allowed(Some("127.0.0.1:5001"), from));
        assert!(!source_allowed(Some("127.0.0.2"), from));
    }
}
