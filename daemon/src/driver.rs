//! The driver thread: the SICK session in, scan lines with per-beam tilt out (zero-copy), plus the
//! daemon status. Its only links to the other threads are iceoryx2 services.

use crate::iox;
use assembly::line::Assembler;
use driver_sick::session::{Session, SessionConfig, SessionCounters, SessionEvent, SessionState};
use driver_sick::{Dialect, ScanConfig, ScanDataConfig, Sector};
use iceoryx2::prelude::*;
use pilepose_config::{Config, DialectChoice, TiltSource};
use shm_types::open;
use shm_types::{Beam, DaemonStatus, ScanLineHeader, TiltSample, daemon_state, monotonic_ns};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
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

/// Scan lines out of the assembler into the scan-line service.
struct LinePublisher {
    assembler: Assembler,
    beams: Vec<Beam>,
    sequence: u64,
    lines_published: u64,
    lines_dropped: u64,
}

impl LinePublisher {
    fn new(cfg: &Config) -> Self {
        LinePublisher {
            assembler: Assembler::new(&cfg.tilt),
            beams: Vec::with_capacity(shm_types::MAX_BEAMS_PER_LINE),
            sequence: 0,
            lines_published: 0,
            lines_dropped: 0,
        }
    }

    /// Publishes every line that is ready (every pending one with `force`), then wakes the
    /// subscribers once.
    fn publish_ready(
        &mut self,
        lines: &iceoryx2::port::publisher::Publisher<ipc::Service, [Beam], ScanLineHeader>,
        wake: &iceoryx2::port::notifier::Notifier<ipc::Service>,
        force: bool,
    ) {
        let before = self.lines_published;
        let now = Instant::now();
        while let Some(header) = self.assembler.next_line(now, force, &mut self.beams) {
            let sent = lines.loan_slice_uninit(self.beams.len()).map(|mut sample| {
                *sample.user_header_mut() = ScanLineHeader {
                    sequence: self.sequence,
                    published_ns: monotonic_ns(),
                    ..header
                };
                sample.write_from_slice(&self.beams).send()
            });
            match sent {
                Ok(Ok(_)) => {
                    self.lines_published += 1;
                    self.sequence += 1;
                }
                Ok(Err(e)) => {
                    self.lines_dropped += 1;
                    log::warn!("scan line {} not sent: {e:?}", header.scan_counter);
                }
                Err(e) => {
                    self.lines_dropped += 1;
                    log::warn!("scan line {} not loaned: {e:?}", header.scan_counter);
                }
            }
        }
        if self.lines_published > before {
            let _ = wake.notify();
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

/// Runs the driver thread until `stop`. Adds one to `endpoints_up` once its iceoryx2 endpoints exist.
pub fn run(
    cfg: &Config,
    ipc_cfg: &iceoryx2::config::Config,
    stop: &AtomicBool,
    endpoints_up: &AtomicUsize,
    tilt: &crate::tilt_reader::TiltCounters,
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
    let lines_notifier = iox::notifier("the scan-line", ipc_cfg, || open::scan_line_event(&node))?;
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
    endpoints_up.fetch_add(1, Ordering::SeqCst);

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
            status.device_restarts = c.counter_restarts;
            status.disconnects = c.disconnects;
            status.connect_failures = c.connect_failures;
            status.device_errors = c.device_errors;
            status.tilt_datagrams = tilt.accepted.load(Ordering::Relaxed);
            status.tilt_foreign = tilt.foreign.load(Ordering::Relaxed);
            status.tilt_bad = tilt.bad.load(Ordering::Relaxed);
            status.lines_published = p.lines_published;
            status.lines_dropped = p.lines_dropped;
            status.sweep_id = p.assembler.sweep_id();
            while let Ok(Some(c)) = cand_sub.receive() {
                let c = c.payload();
                status.sweeps_scored = c.sweeps_scored;
                status.cloud_evictions = c.cloud_evictions;
                status.cloud_points = u64::from(c.cloud_points);
                status.cloud_rebases = c.cloud_rebases;
                status.cloud_out_of_range = c.cloud_out_of_range;
                status.mixed_pixels = c.mixed_pixels;
                status.poses_accepted = c.poses_accepted;
                status.poses_rejected_content = c.poses_rejected_content;
                status.poses_rejected_stamp = c.poses_rejected_stamp;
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
                publisher.assembler.push_tilt(t.device_us, t.angle_rad);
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
                let ticks = s.scan.encoders.first().map(|e| e.position);
                let device_us = s.timing.device_start_us;
                let angle = publisher.assembler.push_scan((*s).clone(), now);
                // The scan's encoder is published as a tilt sample for other processes.
                if let (Some(angle), Some(ticks), Some(tp)) = (angle, ticks, &tilt_pub) {
                    let _ = tp.send_copy(TiltSample {
                        received_ns: monotonic_ns(),
                        device_us,
                        angle_rad: angle,
                        rate_rad_s: 0.0,
                        ticks,
                        source: 0,
                        sweep_id: publisher.assembler.sweep_id(),
                    });
                }
                publisher.publish_ready(&lines, &lines_notifier, false);
            }
            SessionEvent::State(st) => {
                status.state = state_code(*st);
                if *st == SessionState::Streaming {
                    log::info!("driver: streaming from {}", cfg.lidar.address);
                    was_streaming = true;
                } else if was_streaming && *st == SessionState::Connecting {
                    publisher.assembler.reconnected();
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
