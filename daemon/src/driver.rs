//! The driver thread: the SICK session in, scan lines with per-beam tilt out (zero-copy), plus the
//! daemon status. Its only links to the other threads are iceoryx2 services.

use crate::iox;
use crate::tilt::{SweepDetector, TickScale, TiltTrack};
use driver_sick::session::{
    Session, SessionConfig, SessionCounters, SessionEvent, SessionState, StampedScan,
};
use driver_sick::{ChannelContent, Dialect, ScanConfig, ScanDataConfig, ScanOrder, Sector};
use iceoryx2::prelude::*;
use pilepose_config::{Config, DialectChoice, TiltSource};
use shm_types::open;
use shm_types::{
    Beam, DaemonStatus, ScanLineHeader, TiltSample, daemon_state, line_flags, monotonic_ns,
};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The session settings a config asks for.
pub fn session_config(cfg: &Config) -> SessionConfig {
    let l = &cfg.lidar;
    let mut s = SessionConfig::new(l.address.clone());
    s.dialect = match l.dialect {
        DialectChoice::Auto => None,
        DialectChoice::A => Some(Dialect::A),
        DialectChoice::B => Some(Dialect::B),
    };
    s.user_level = l.user_level;
    s.password_hash =
        pilepose_config::password_hash(l).unwrap_or(driver_sick::request::HASH_AUTHORIZED_CLIENT);
    if let (Some(f), Some(r)) = (l.scan_frequency_hz, l.angular_resolution_deg) {
        s.scan_config = Some(ScanConfig {
            frequency: (f * 100.0).round() as u32,
            sectors: vec![Sector {
                resolution: (r * 10_000.0).round() as u32,
                start: 0,
                stop: 0,
            }],
        });
    }
    // The encoder block must be switched on for the sick-encoder tilt source.
    let encoder = cfg.tilt.source == TiltSource::SickEncoder;
    s.scan_data_config = Some(ScanDataConfig {
        remission: l.rssi,
        resolution: 1,
        encoder: [u8::from(encoder), 0],
        ..ScanDataConfig::default()
    });
    s.echo_filter = l.echo_filter.as_deref().map(|e| match e {
        "first" => 0,
        "all" => 1,
        _ => 2,
    });
    s.watchdog_scan_periods = l.watchdog_scan_periods;
    s.connect_timeout = Duration::from_secs_f64(l.connect_timeout_s);
    s.request_timeout = Duration::from_secs_f64(l.request_timeout_s);
    s.backoff_initial = Duration::from_secs_f64(l.backoff_initial_s);
    s.backoff_max = Duration::from_secs_f64(l.backoff_max_s);
    s
}

/// A scan waiting for the tilt samples that follow its last beam.
struct Pending {
    scan: StampedScan,
    arrived: Instant,
    after_reconnect: bool,
}

/// Turns stamped scans into scan lines and publishes them.
struct LinePublisher {
    cfg: Config,
    scale: TickScale,
    track: TiltTrack,
    sweep: SweepDetector,
    pending: VecDeque<Pending>,
    sequence: u64,
    lines_published: u64,
    lines_dropped: u64,
    reconnected: bool,
    lost_before: u32,
}

impl LinePublisher {
    fn new(cfg: &Config) -> Self {
        LinePublisher {
            cfg: cfg.clone(),
            scale: TickScale::from_config(&cfg.tilt),
            track: TiltTrack::new(4096),
            sweep: SweepDetector::new(&cfg.tilt),
            pending: VecDeque::new(),
            sequence: 0,
            lines_published: 0,
            lines_dropped: 0,
            reconnected: false,
            lost_before: 0,
        }
    }

    /// Whether a pending scan can go: the tilt is known past its last beam, or it waited too long.
    fn ready(&self, p: &Pending) -> bool {
        if self.cfg.tilt.source == TiltSource::None {
            return true;
        }
        let s = &p.scan;
        let n = s.scan.beam_count() as f64;
        let last_us = s.timing.device_start_us + (n * 1e6 / s.scan.shot_rate_hz().max(1.0)) as u64;
        let waited = p.arrived.elapsed().as_secs_f64();
        let period = 1.0 / s.scan.scan_frequency_hz().max(1.0);
        self.track.newest_us().is_some_and(|t| t >= last_us) || waited > 3.0 * period + 0.05
    }

    fn publish_ready(
        &mut self,
        lines: &iceoryx2::port::publisher::Publisher<ipc::Service, [Beam], ScanLineHeader>,
        wake: &iceoryx2::port::notifier::Notifier<ipc::Service>,
        force: bool,
    ) {
        let before = self.lines_published;
        while let Some(p) = self.pending.front() {
            if !force && !self.ready(p) {
                break;
            }
            let Some(p) = self.pending.pop_front() else {
                break;
            };
            self.publish(lines, &p);
        }
        if self.lines_published > before {
            let _ = wake.notify();
        }
    }

    fn publish(
        &mut self,
        lines: &iceoryx2::port::publisher::Publisher<ipc::Service, [Beam], ScanLineHeader>,
        p: &Pending,
    ) {
        let s = &p.scan.scan;
        let t = &p.scan.timing;
        let dists: Vec<_> = s
            .channels_16bit
            .iter()
            .filter(|c| matches!(c.content, ChannelContent::Dist(_)))
            .collect();
        let Some(first) = dists.first() else { return };
        let n = first.values.len();
        let echoes = dists.len();
        let beam_us = 1e6 / s.shot_rate_hz().max(1.0);
        let fixed = self.cfg.tilt.fixed_deg.to_radians();
        let mut flags = 0u32;
        let mut tilts = Vec::with_capacity(n);
        let sweep_before = self.sweep.sweep_id;
        let mut line_sweep = None;
        for i in 0..n {
            let us = t.device_start_us + (i as f64 * beam_us) as u64;
            let angle = match self.cfg.tilt.source {
                TiltSource::None => {
                    flags |= line_flags::TILT_FIXED;
                    fixed
                }
                _ => match self.track.at(us) {
                    Some(a) => {
                        if a.extrapolated {
                            flags |= line_flags::TILT_EXTRAPOLATED;
                        }
                        a.angle
                    }
                    None => {
                        flags |= line_flags::TILT_EXTRAPOLATED;
                        fixed
                    }
                },
            };
            if self.sweep.feed(angle) && i > 0 {
                flags |= line_flags::TILT_REVERSAL;
            }
            if i == 0 {
                line_sweep = Some(self.sweep.sweep_id);
            }
            tilts.push(angle);
        }
        let sweep_id = line_sweep.unwrap_or(self.sweep.sweep_id);
        if sweep_id != sweep_before || self.sequence == 0 {
            flags |= line_flags::SWEEP_START;
        }
        if self.lost_before > 0 {
            flags |= line_flags::GAP_BEFORE;
        }
        if p.after_reconnect {
            flags |= line_flags::AFTER_RECONNECT;
        }
        let rssi = |echo: u8| {
            s.channels_16bit
                .iter()
                .find(|c| c.content == ChannelContent::Rssi(echo))
                .map(|c| c.values.clone())
                .or_else(|| {
                    s.channels_8bit
                        .iter()
                        .find(|c| c.content == ChannelContent::Rssi(echo))
                        .map(|c| c.values.iter().map(|&v| u16::from(v)).collect())
                })
        };
        let rssis: Vec<Option<Vec<u16>>> = dists
            .iter()
            .map(|d| match d.content {
                ChannelContent::Dist(e) => rssi(e),
                _ => None,
            })
            .collect();
        let header = ScanLineHeader {
            first_beam_ns: t.host_start_ns,
            beam_interval_ns: t.beam_interval_ns,
            received_ns: t.host_receive_ns,
            published_ns: 0,
            device_start_us: t.device_start_us,
            device_transmit_us: t.device_transmit_us,
            sweep_id,
            sequence: self.sequence,
            serial: s.serial,
            scan_counter: s.scan_counter,
            telegram_counter: s.telegram_counter,
            start_angle_rad: (first.start_angle_deg() - 90.0).to_radians() as f32,
            step_rad: first.step_deg().to_radians() as f32,
            beam_count: n as u32,
            echo_count: echoes as u32,
            tilt_first_rad: tilts.first().copied().unwrap_or(0.0) as f32,
            tilt_last_rad: tilts.last().copied().unwrap_or(0.0) as f32,
            scans_lost_before: self.lost_before,
            flags,
            scan_frequency_hz: s.scan_frequency_hz() as f32,
            reserved: 0,
        };
        let len = n * echoes;
        let sent = lines.loan_slice_uninit(len).map(|mut sample| {
            *sample.user_header_mut() = ScanLineHeader {
                published_ns: monotonic_ns(),
                ..header
            };
            let sample = sample.write_from_fn(|k| {
                let (i, e) = (k / echoes, k % echoes);
                let d = &dists[e];
                let raw = d.values.get(i).copied().unwrap_or(0);
                let range_m = if raw == 0 {
                    0.0
                } else {
                    (f32::from(raw) * d.scale + d.offset) / 1000.0
                };
                Beam {
                    range_m,
                    tilt_rad: tilts[i] as f32,
                    rssi: rssis[e]
                        .as_ref()
                        .and_then(|r| r.get(i).copied())
                        .unwrap_or(0),
                    echo: e as u8,
                    reserved: 0,
                }
            });
            sample.send()
        });
        match sent {
            Ok(Ok(_)) => {
                self.lines_published += 1;
                self.sequence += 1;
                self.lost_before = 0;
            }
            Ok(Err(e)) => {
                self.lines_dropped += 1;
                log::warn!("scan line {} not sent: {e:?}", s.scan_counter);
            }
            Err(e) => {
                self.lines_dropped += 1;
                log::warn!("scan line {} not loaned: {e:?}", s.scan_counter);
            }
        }
    }
}

fn state_code(s: SessionState) -> u32 {
    match s {
        SessionState::Connecting => daemon_state::CONNECTING,
        SessionState::DetectingDialect | SessionState::Configuring => daemon_state::CONFIGURING,
        SessionState::Streaming => daemon_state::STREAMING,
        SessionState::Backoff => daemon_state::BACKOFF,
        SessionState::Stopped => daemon_state::STOPPING,
    }
}

/// Runs the driver thread until `stop`.
pub fn run(
    cfg: &Config,
    ipc_cfg: &iceoryx2::config::Config,
    stop: &AtomicBool,
) -> Result<(), String> {
    let node = iox::node(ipc_cfg, "pileposed-driver")?;
    let limits = iox::limits(cfg);
    let lines_svc = iox::retry("the scan-line service", ipc_cfg, || {
        open::scan_lines(&node, limits)
    })?;
    let lines = iox::retry("the scan-line publisher", ipc_cfg, || {
        lines_svc
            .publisher_builder()
            .initial_max_slice_len(shm_types::MAX_BEAMS_PER_LINE)
            .allocation_strategy(AllocationStrategy::Static)
            .create()
    })?;
    // An event beside the scan lines wakes subscribers that wait instead of polling.
    let lines_event = iox::retry("the scan-line event", ipc_cfg, || {
        open::scan_line_event(&node)
    })?;
    let lines_notifier = iox::retry("the scan-line notifier", ipc_cfg, || {
        lines_event.notifier_builder().create()
    })?;
    let status_svc = iox::retry("the status service", ipc_cfg, || {
        open::status(&node, limits)
    })?;
    let status_pub = iox::retry("the status publisher", ipc_cfg, || {
        status_svc.publisher_builder().create()
    })?;
    // The scorer's cloud counters come with its candidate sets; the status carries them on.
    let cand_svc = iox::retry("the candidate service", ipc_cfg, || {
        open::candidates(&node, limits)
    })?;
    let cand_sub = iox::retry("the candidate subscriber", ipc_cfg, || {
        cand_svc.subscriber_builder().create()
    })?;
    let tilt_svc = iox::retry("the tilt service", ipc_cfg, || open::tilt(&node, limits))?;
    // The scan's encoder is published as tilt samples; UDP tilt arrives from the tilt-reader thread.
    let tilt_pub = match cfg.tilt.source {
        TiltSource::SickEncoder => Some(iox::retry("the tilt publisher", ipc_cfg, || {
            tilt_svc.publisher_builder().create()
        })?),
        _ => None,
    };
    let tilt_sub = match cfg.tilt.source {
        TiltSource::Udp => Some(iox::retry("the tilt subscriber", ipc_cfg, || {
            tilt_svc.subscriber_builder().buffer_size(1024).create()
        })?),
        _ => None,
    };

    let mut publisher = LinePublisher::new(cfg);
    let mut status = DaemonStatus::default();
    let mut last_status = Instant::now() - Duration::from_secs(10);
    let mut rate_window: VecDeque<Instant> = VecDeque::new();
    let mut was_streaming = false;
    let mut session = Session::new(session_config(cfg));
    session.set_tick(Duration::from_millis(20));
    let mut send_status =
        |status: &mut DaemonStatus, c: &SessionCounters, p: &LinePublisher, force: bool| {
            if !force && last_status.elapsed() < Duration::from_millis(500) {
                return;
            }
            last_status = Instant::now();
            status.stamp_ns = monotonic_ns();
            status.connects = c.connects;
            status.reconnects = c.reconnects;
            status.frames = c.frames;
            status.checksum_errors = c.checksum_errors;
            status.resyncs = c.resyncs;
            status.scans = c.scans;
            status.scans_lost = c.scans_lost;
            status.duplicates = c.duplicates;
            status.watchdog_trips = c.watchdog_trips;
            status.lines_published = p.lines_published;
            status.lines_dropped = p.lines_dropped;
            status.sweep_id = p.sweep.sweep_id;
            while let Ok(Some(c)) = cand_sub.receive() {
                let c = c.payload();
                status.sweeps_scored = c.sweeps_scored;
                status.cloud_evictions = c.cloud_evictions;
                status.cloud_points = u64::from(c.cloud_points);
            }
            if let Err(e) = status_pub.send_copy(*status) {
                log::debug!("status not sent: {e:?}");
            }
        };
    log::info!(
        "driver: lidar at {}, tilt source {:?}",
        cfg.lidar.address,
        cfg.tilt.source
    );
    session.run(stop, &mut |event, counters| {
        if let Some(sub) = &tilt_sub {
            while let Ok(Some(sample)) = sub.receive() {
                let t: &TiltSample = sample.payload();
                publisher.track.push(t.device_us, t.angle_rad);
            }
        }
        match event {
            SessionEvent::Scan(s) => {
                let now = Instant::now();
                rate_window.push_back(now);
                while rate_window
                    .front()
                    .is_some_and(|t| now.duration_since(*t) > Duration::from_secs(1))
                {
                    rate_window.pop_front();
                }
                status.scan_rate_hz = rate_window.len() as f32;
                if let ScanOrder::Gap { lost } = s.order {
                    publisher.lost_before += u32::from(lost);
                }
                if let (Some(enc), Some(tp)) = (s.scan.encoders.first(), &tilt_pub) {
                    let angle = publisher.scale.angle(enc.position);
                    publisher.track.push(s.timing.device_start_us, angle);
                    let _ = tp.send_copy(TiltSample {
                        received_ns: monotonic_ns(),
                        device_us: s.timing.device_start_us,
                        angle_rad: angle,
                        rate_rad_s: 0.0,
                        ticks: enc.position,
                        source: 0,
                        sweep_id: publisher.sweep.sweep_id,
                    });
                }
                let after_reconnect = std::mem::take(&mut publisher.reconnected);
                publisher.pending.push_back(Pending {
                    scan: (*s).clone(),
                    arrived: Instant::now(),
                    after_reconnect,
                });
                publisher.publish_ready(&lines, &lines_notifier, false);
            }
            SessionEvent::State(st) => {
                status.state = state_code(*st);
                if *st == SessionState::Streaming {
                    log::info!("driver: streaming from {}", cfg.lidar.address);
                    was_streaming = true;
                } else if was_streaming && *st == SessionState::Connecting {
                    publisher.reconnected = true;
                    publisher.publish_ready(&lines, &lines_notifier, true);
                }
                send_status(&mut status, counters, &publisher, true);
            }
            SessionEvent::Problem(e) => {
                status.set_error(&e.to_string());
                send_status(&mut status, counters, &publisher, true);
            }
            SessionEvent::Tick => {
                publisher.publish_ready(&lines, &lines_notifier, false);
                send_status(&mut status, counters, &publisher, false);
            }
            SessionEvent::Issue(i) => log::debug!("driver: {i}"),
            SessionEvent::Sent(_) | SessionEvent::Received(..) => {}
        }
    });
    publisher.publish_ready(&lines, &lines_notifier, true);
    status.state = daemon_state::STOPPING;
    let counters = session.counters();
    send_status(&mut status, &counters, &publisher, true);
    log::info!("driver: stopped ({counters})");
    let _ = stop.load(Ordering::Relaxed);
    Ok(())
}
