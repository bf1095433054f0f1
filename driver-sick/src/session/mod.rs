//! The TCP session: connect, detect the dialect, log in, configure, stream, and reconnect forever.
//!
//! [`Session::run`] blocks until the stop flag is raised. Everything it sees goes to one callback as
//! [`SessionEvent`]s: the telegrams it sends and receives, each scan with its host-time stamps, the
//! damage in the stream, and state changes. A watchdog trips after `watchdog_scan_periods` scan
//! periods without a scan; the session then closes, waits with capped exponential backoff and redoes
//! the whole start-up. It never gives up and never exits on its own.
//!
//! Answers are matched to requests by command name, since `sSN` events interleave with them.

mod config;
mod link;

pub use config::SessionConfig;

use crate::answer::Answer;
use crate::clock::{ScanClock, ScanTiming};
use crate::frame::{Frame, FrameIssue};
use crate::request::Request;
use crate::scan::{ScanData, latin1};
use crate::sopas_error::sopas_error_name;
use crate::telegram::{Body, CommandType, Dialect, Telegram};
use crate::tracker::{ScanOrder, ScanTracker, fingerprint};
use link::{Link, Received};
use std::fmt;
use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Where the session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionState {
    /// Opening the TCP connection.
    Connecting,
    /// Finding out whether the device speaks CoLa A or B.
    DetectingDialect,
    /// Logging in, reading identity, configuring.
    Configuring,
    /// Started; waiting for or receiving scans.
    Streaming,
    /// Waiting before the next connection attempt.
    Backoff,
    /// Stopped on request.
    Stopped,
}

impl SessionState {
    /// A lowercase name.
    pub fn label(self) -> &'static str {
        match self {
            SessionState::Connecting => "connecting",
            SessionState::DetectingDialect => "detecting-dialect",
            SessionState::Configuring => "configuring",
            SessionState::Streaming => "streaming",
            SessionState::Backoff => "backoff",
            SessionState::Stopped => "stopped",
        }
    }
}

/// Counters over the session's whole life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SessionCounters {
    /// Successful TCP connects.
    pub connects: u64,
    /// Failed connect attempts.
    pub connect_failures: u64,
    /// Connects after the first.
    pub reconnects: u64,
    /// Start-ups that failed after connecting.
    pub startup_failures: u64,
    /// Frames received.
    pub frames: u64,
    /// Checksum (and CRC) errors.
    pub checksum_errors: u64,
    /// Resyncs of the frame decoder.
    pub resyncs: u64,
    /// Bytes in no frame.
    pub dropped_bytes: u64,
    /// Scans delivered.
    pub scans: u64,
    /// Scans missing by scan-counter gaps.
    pub scans_lost: u64,
    /// Duplicate scans dropped.
    pub duplicates: u64,
    /// Scan-counter restarts (device rebooted).
    pub counter_restarts: u64,
    /// Watchdog trips.
    pub watchdog_trips: u64,
    /// Connections the device closed or that failed while streaming.
    pub disconnects: u64,
    /// `sFA` answers.
    pub device_errors: u64,
}

/// A scan with its stamps.
#[derive(Debug, Clone, PartialEq)]
pub struct StampedScan {
    /// The decoded telegram contents.
    pub scan: ScanData,
    /// Host-time stamps.
    pub timing: ScanTiming,
    /// How it relates to the scans before it.
    pub order: ScanOrder,
    /// The dialect it came in.
    pub dialect: Dialect,
}

/// What the session reports.
#[derive(Debug)]
pub enum SessionEvent<'a> {
    /// The state changed.
    State(SessionState),
    /// A telegram was sent.
    Sent(&'a Telegram),
    /// A telegram was received (scans too, before their [`SessionEvent::Scan`]).
    Received(&'a Telegram, &'a Frame),
    /// A scan, stamped (duplicates are not delivered).
    Scan(&'a StampedScan),
    /// Damage in the stream (it cost only the frames it names).
    Issue(&'a FrameIssue),
    /// Nothing happened for a tick (see [`Session::set_tick`]): a chance for periodic work such as
    /// publishing a status while the device is silent or unreachable.
    Tick,
    /// Something went wrong; the session deals with it (reconnects) and says what it did.
    Problem(&'a SessionError),
}

/// Why a start-up or a stream ended.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// TCP connect failed.
    #[error("connect to {address} failed: {source}")]
    Connect {
        /// The address.
        address: String,
        /// The socket error.
        source: io::Error,
    },
    /// The connection failed or was closed.
    #[error("connection lost: {0}")]
    Io(#[from] io::Error),
    /// Neither CoLa B nor CoLa A got an answer.
    #[error("device answered neither CoLa B nor CoLa A within {0:?}")]
    NoDialect(Duration),
    /// A request got no answer in time.
    #[error("no answer to {command} within {timeout:?}")]
    Timeout {
        /// The request.
        command: String,
        /// How long we waited.
        timeout: Duration,
    },
    /// The device answered `sFA`.
    #[error("device refused {command}: sFA {code:#x} ({name})")]
    Device {
        /// The request.
        command: String,
        /// The SOPAS error code.
        code: u16,
        /// Its name.
        name: &'static str,
    },
    /// The device said no in its answer (login refused, scan config rejected, start not allowed).
    #[error("device rejected {command}: {why}")]
    Rejected {
        /// The request.
        command: String,
        /// What it said.
        why: String,
    },
    /// No scan for too long.
    #[error("watchdog: no scan for {0:?}")]
    Watchdog(Duration),
}

/// What the device told us about itself during start-up.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DeviceIdentity {
    /// DeviceIdent name.
    pub name: String,
    /// DeviceIdent version.
    pub version: String,
    /// FirmwareVersion.
    pub firmware: String,
    /// SerialNumber.
    pub serial: String,
}

/// Host monotonic time, injected so tests and simulations can run on their own clock.
pub trait HostClock: Send {
    /// Nanoseconds on a monotonic clock.
    fn now_ns(&self) -> u64;
}

/// [`HostClock`] on the host's CLOCK_MONOTONIC: the clock of every `*_ns` field pilepose publishes, so a
/// beam's stamp can be compared with a stamp taken by any other process on the machine (a vehicle pose
/// from the localisation, a subscriber's receive time). `Instant` would not do: its epoch is hidden.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl HostClock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }
}

/// CLOCK_MONOTONIC in nanoseconds.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// The session. See the [module docs](self).
pub struct Session {
    cfg: SessionConfig,
    counters: SessionCounters,
    state: SessionState,
    clock: ScanClock,
    tracker: ScanTracker,
    host: Box<dyn HostClock>,
    identity: DeviceIdentity,
    dialect: Option<Dialect>,
    tick: Duration,
    last_tick: Instant,
}

type Sink<'s> = dyn FnMut(&SessionEvent<'_>, &SessionCounters) + 's;

impl Session {
    /// A session with the host's monotonic clock.
    pub fn new(cfg: SessionConfig) -> Self {
        Self::with_clock(cfg, Box::new(MonotonicClock))
    }

    /// A session stamping with `host`.
    pub fn with_clock(cfg: SessionConfig, host: Box<dyn HostClock>) -> Self {
        Session {
            cfg,
            counters: SessionCounters::default(),
            state: SessionState::Connecting,
            clock: ScanClock::new(),
            tracker: ScanTracker::new(),
            host,
            identity: DeviceIdentity::default(),
            dialect: None,
            tick: Duration::from_millis(100),
            last_tick: Instant::now(),
        }
    }

    /// How often [`SessionEvent::Tick`] is delivered when nothing else happens (default 100 ms).
    pub fn set_tick(&mut self, tick: Duration) {
        self.tick = tick.max(Duration::from_millis(1));
    }

    fn maybe_tick(&mut self, sink: &mut Sink<'_>) {
        if self.last_tick.elapsed() >= self.tick {
            self.last_tick = Instant::now();
            sink(&SessionEvent::Tick, &self.counters);
        }
    }

    /// `link.recv`, waking every tick to deliver [`SessionEvent::Tick`].
    fn recv(
        &mut self,
        link: &mut Link,
        deadline: Instant,
        stop: &AtomicBool,
        sink: &mut Sink<'_>,
    ) -> io::Result<Received> {
        loop {
            let until = deadline.min(Instant::now() + self.tick);
            match link.recv(until, stop)? {
                Received::Timeout if Instant::now() < deadline => self.maybe_tick(sink),
                other => {
                    self.maybe_tick(sink);
                    return Ok(other);
                }
            }
        }
    }

    /// The counters.
    pub fn counters(&self) -> SessionCounters {
        self.counters
    }

    /// The current state.
    pub fn state(&self) -> SessionState {
        self.state
    }

    /// The identity read at the last start-up.
    pub fn identity(&self) -> &DeviceIdentity {
        &self.identity
    }

    /// The dialect in use (after detection).
    pub fn dialect(&self) -> Option<Dialect> {
        self.dialect
    }

    fn set_state(&mut self, s: SessionState, sink: &mut Sink<'_>) {
        if self.state != s {
            self.state = s;
            sink(&SessionEvent::State(s), &self.counters);
        }
    }

    fn problem(&mut self, e: &SessionError, sink: &mut Sink<'_>) {
        log::warn!("{}: {e}", self.cfg.address);
        sink(&SessionEvent::Problem(e), &self.counters);
    }

    /// Runs until `stop` is raised: connects, starts streaming, and reconnects after any failure.
    pub fn run(&mut self, stop: &AtomicBool, sink: &mut Sink<'_>) {
        let mut backoff = self.cfg.backoff_initial;
        let mut failed_attempts = 0u64;
        let mut outage_since: Option<Instant> = None;
        while !stop.load(Ordering::Relaxed) {
            self.set_state(SessionState::Connecting, sink);
            let attempt = Instant::now();
            let stream = match link::connect(
                &self.cfg.address,
                self.cfg.connect_timeout,
                self.cfg.keepalive,
            ) {
                Ok(s) => s,
                Err(source) => {
                    self.counters.connect_failures += 1;
                    failed_attempts += 1;
                    outage_since.get_or_insert(attempt);
                    let e = SessionError::Connect {
                        address: self.cfg.address.clone(),
                        source,
                    };
                    // An unreachable device is tried every second or so: say so on the first
                    // failure and then at 2, 4, 8… so the log stays readable through a long outage.
                    if failed_attempts.is_power_of_two() {
                        if failed_attempts > 1 {
                            log::warn!(
                                "{}: still unreachable after {failed_attempts} attempts",
                                self.cfg.address
                            );
                        }
                        self.problem(&e, sink);
                    } else {
                        sink(&SessionEvent::Problem(&e), &self.counters);
                    }
                    self.wait_backoff(attempt, &mut backoff, stop, sink);
                    continue;
                }
            };
            if let Some(since) = outage_since.take() {
                log::info!(
                    "{}: reachable again after {failed_attempts} failed attempts ({:.1} s)",
                    self.cfg.address,
                    since.elapsed().as_secs_f64()
                );
            }
            failed_attempts = 0;
            self.counters.connects += 1;
            if self.counters.connects > 1 {
                self.counters.reconnects += 1;
            }
            log::info!("{}: connected", self.cfg.address);
            let mut link = Link::new(stream);
            // The device may have restarted while we were away: its clock starts anew.
            self.clock.reset();
            let result = self.startup(&mut link, stop, sink).and_then(|()| {
                backoff = self.cfg.backoff_initial;
                self.stream(&mut link, stop, sink)
            });
            self.absorb_decoder_stats(&link);
            match result {
                Ok(()) => {
                    // Stopped: unsubscribe politely, then close.
                    let off = Request::Subscribe {
                        event: "LMDscandata".into(),
                        on: false,
                    };
                    if let Some(d) = self.dialect {
                        let t = Telegram::request(d, off);
                        if link.send(&t.encode()).is_ok() {
                            sink(&SessionEvent::Sent(&t), &self.counters);
                        }
                    }
                    link.close();
                    break;
                }
                Err(e) => {
                    if self.state == SessionState::Streaming {
                        self.counters.disconnects += 1;
                    } else {
                        self.counters.startup_failures += 1;
                    }
                    self.problem(&e, sink);
                    link.close();
                    self.wait_backoff(Instant::now(), &mut backoff, stop, sink);
                }
            }
        }
        self.set_state(SessionState::Stopped, sink);
    }

    fn absorb_decoder_stats(&mut self, link: &Link) {
        let s = link.decoder().stats();
        self.counters.checksum_errors += s.checksum_errors;
        self.counters.resyncs += s.resyncs;
        self.counters.dropped_bytes += s.dropped_bytes;
    }

    /// Waits until `backoff` after `from` (the start of the attempt that failed), then doubles it.
    fn wait_backoff(
        &mut self,
        from: Instant,
        backoff: &mut Duration,
        stop: &AtomicBool,
        sink: &mut Sink<'_>,
    ) {
        self.set_state(SessionState::Backoff, sink);
        let until = from + *backoff;
        while !stop.load(Ordering::Relaxed) && Instant::now() < until {
            std::thread::sleep(
                Duration::from_millis(20).min(until.saturating_duration_since(Instant::now())),
            );
        }
        *backoff = (*backoff * 2).min(self.cfg.backoff_max);
    }

    /// Handles one received item outside request matching: scans are stamped and delivered.
    fn deliver(
        &mut self,
        item: Received,
        dialect: Dialect,
        sink: &mut Sink<'_>,
    ) -> Option<Telegram> {
        match item {
            Received::Issue(i) => {
                sink(&SessionEvent::Issue(&i), &self.counters);
                None
            }
            Received::Frame(frame) => {
                self.counters.frames += 1;
                let host_ns = self.host.now_ns();
                let t = match Telegram::decode(&frame) {
                    Ok(t) => t,
                    Err(e) => {
                        log::warn!("{}: {e}", self.cfg.address);
                        return None;
                    }
                };
                sink(&SessionEvent::Received(&t, &frame), &self.counters);
                if let Body::Scan(scan) = &t.body {
                    let order = self.tracker.observe_timed(
                        scan.scan_counter,
                        fingerprint(&frame.payload),
                        scan.time_since_startup_us,
                    );
                    match order {
                        ScanOrder::Duplicate => {
                            self.counters.duplicates += 1;
                            return Some(t);
                        }
                        ScanOrder::Gap { lost } => {
                            log::info!(
                                "scan {}: {lost} scan(s) lost before it (stream byte {})",
                                scan.scan_counter,
                                frame.offset
                            );
                            self.counters.scans_lost += u64::from(lost);
                        }
                        ScanOrder::Restart => self.counters.counter_restarts += 1,
                        ScanOrder::First | ScanOrder::Next => {}
                    }
                    self.counters.scans += 1;
                    let timing = self.clock.stamp(scan, host_ns);
                    let stamped = StampedScan {
                        scan: (**scan).clone(),
                        timing,
                        order,
                        dialect,
                    };
                    sink(&SessionEvent::Scan(&stamped), &self.counters);
                }
                if let Body::Answer(Answer::Error { .. }) = t.body {
                    self.counters.device_errors += 1;
                }
                Some(t)
            }
            Received::Timeout | Received::Stopped => None,
        }
    }

    /// Sends a request and waits for the answer with the same name; events in between are delivered.
    fn request(
        &mut self,
        link: &mut Link,
        dialect: Dialect,
        req: Request,
        timeout: Duration,
        stop: &AtomicBool,
        sink: &mut Sink<'_>,
    ) -> Result<Option<Answer>, SessionError> {
        let t = Telegram::request(dialect, req);
        link.send(&t.encode())?;
        sink(&SessionEvent::Sent(&t), &self.counters);
        let command = format!("{} {}", t.kind, t.name);
        let want = answer_type(t.kind);
        let deadline = Instant::now() + timeout;
        loop {
            let item = self.recv(link, deadline, stop, sink)?;
            match item {
                Received::Timeout => return Err(SessionError::Timeout { command, timeout }),
                Received::Stopped => return Ok(None),
                other => {
                    let Some(answer) = self.deliver(other, dialect, sink) else {
                        continue;
                    };
                    if answer.dialect != dialect {
                        continue;
                    }
                    match answer.body {
                        Body::Answer(Answer::Error { code }) => {
                            return Err(SessionError::Device {
                                command,
                                code,
                                name: sopas_error_name(code),
                            });
                        }
                        Body::Answer(a)
                            if (Some(answer.kind) == want.0 || Some(answer.kind) == want.1)
                                && answer.name == t.name =>
                        {
                            return Ok(Some(a));
                        }
                        _ => {}
                    }
                }
            }
        }
    }

    fn detect_dialect(
        &mut self,
        link: &mut Link,
        stop: &AtomicBool,
        sink: &mut Sink<'_>,
    ) -> Result<Dialect, SessionError> {
        if let Some(d) = self.cfg.dialect {
            return Ok(d);
        }
        self.set_state(SessionState::DetectingDialect, sink);
        for dialect in [Dialect::B, Dialect::A] {
            let probe = Telegram::request(dialect, Request::Read("DeviceIdent".into()));
            link.send(&probe.encode())?;
            sink(&SessionEvent::Sent(&probe), &self.counters);
            let deadline = Instant::now() + self.cfg.dialect_probe_timeout;
            loop {
                match self.recv(link, deadline, stop, sink)? {
                    Received::Timeout => break,
                    Received::Stopped => return Ok(dialect),
                    other => {
                        // Any telegram in a dialect tells us the device speaks it (even an sFA).
                        if let Some(t) = self.deliver(other, dialect, sink) {
                            if let Body::Answer(Answer::DeviceIdent { name, version }) = &t.body {
                                self.identity.name = latin1(name);
                                self.identity.version = latin1(version);
                            }
                            log::info!(
                                "{}: device speaks CoLa {}",
                                self.cfg.address,
                                t.dialect.label()
                            );
                            return Ok(t.dialect);
                        }
                    }
                }
            }
        }
        Err(SessionError::NoDialect(self.cfg.dialect_probe_timeout))
    }

    fn startup(
        &mut self,
        link: &mut Link,
        stop: &AtomicBool,
        sink: &mut Sink<'_>,
    ) -> Result<(), SessionError> {
        let dialect = self.detect_dialect(link, stop, sink)?;
        self.dialect = Some(dialect);
        self.set_state(SessionState::Configuring, sink);
        let timeout = self.cfg.request_timeout;
        macro_rules! ask {
            ($req:expr) => {
                match self.request(link, dialect, $req, timeout, stop, sink)? {
                    Some(a) => a,
                    None => return Ok(()),
                }
            };
        }
        if self.identity.name.is_empty()
            && let Answer::DeviceIdent { name, version } = ask!(Request::Read("DeviceIdent".into()))
        {
            self.identity.name = latin1(&name);
            self.identity.version = latin1(&version);
        }
        // Identity beyond DeviceIdent is informative: a device that lacks a variable still streams.
        for (var, slot) in [("FirmwareVersion", 0), ("SerialNumber", 1)] {
            match self.request(
                link,
                dialect,
                Request::Read(var.into()),
                timeout,
                stop,
                sink,
            ) {
                Ok(Some(Answer::FirmwareVersion(v))) if slot == 0 => {
                    self.identity.firmware = latin1(&v)
                }
                Ok(Some(Answer::SerialNumber(v))) if slot == 1 => self.identity.serial = latin1(&v),
                Ok(_) => {}
                Err(e @ SessionError::Device { .. }) => log::info!("{}: {e}", self.cfg.address),
                Err(e) => return Err(e),
            }
        }
        log::info!(
            "{}: {} {} firmware {} serial {}",
            self.cfg.address,
            self.identity.name,
            self.identity.version,
            self.identity.firmware,
            self.identity.serial
        );
        let login = Request::SetAccessMode {
            level: self.cfg.user_level,
            password_hash: self.cfg.password_hash,
        };
        if let Answer::AccessMode { granted: false } = ask!(login) {
            return Err(SessionError::Rejected {
                command: "sMN SetAccessMode".into(),
                why: format!(
                    "login refused for user level {} with hash {:08X}",
                    self.cfg.user_level, self.cfg.password_hash
                ),
            });
        }
        if let Some(mut cfg) = self.cfg.scan_config.clone() {
            // A sector of 0…0 means "the device's own field of view": read it first.
            if cfg.sectors.iter().all(|s| s.start == 0 && s.stop == 0)
                && let Answer::ScanConfig(current) = ask!(Request::Read("LMPscancfg".into()))
                && let Some(dev) = current.sectors.first()
            {
                for s in &mut cfg.sectors {
                    s.start = dev.start;
                    s.stop = dev.stop;
                }
            }
            self.cfg.scan_config = Some(cfg);
        }
        if let Some(cfg) = self.cfg.scan_config.clone()
            && let Answer::SetScanConfig { status, .. } = ask!(Request::SetScanConfig(cfg))
            && status != 0
        {
            return Err(SessionError::Rejected {
                command: "sMN mLMPsetscancfg".into(),
                why: format!(
                    "status {status} ({})",
                    crate::set_scan_config_status_name(status)
                ),
            });
        }
        if let Some(cfg) = self.cfg.scan_data_config {
            ask!(Request::WriteScanDataConfig(cfg));
        }
        if let Some(f) = self.cfg.echo_filter {
            ask!(Request::WriteEchoFilter(f));
        }
        if let Some(r) = self.cfg.output_range.clone() {
            ask!(Request::WriteOutputRange(r));
        }
        if let Answer::StartMeasurement { status } = ask!(Request::StartMeasurement)
            && status != 0
        {
            return Err(SessionError::Rejected {
                command: "sMN LMCstartmeas".into(),
                why: format!("status {status}"),
            });
        }
        if let Answer::Run { ok: false } = ask!(Request::Run) {
            return Err(SessionError::Rejected {
                command: "sMN Run".into(),
                why: "settings not applied".into(),
            });
        }
        ask!(Request::Subscribe {
            event: "LMDscandata".into(),
            on: true,
        });
        self.set_state(SessionState::Streaming, sink);
        Ok(())
    }

    fn stream(
        &mut self,
        link: &mut Link,
        stop: &AtomicBool,
        sink: &mut Sink<'_>,
    ) -> Result<(), SessionError> {
        let dialect = self.dialect.unwrap_or(Dialect::B);
        let mut limit = self.cfg.first_scan_timeout;
        let mut last_scan = Instant::now();
        let scans_before = self.counters.scans;
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let deadline = last_scan + limit;
            match self.recv(link, deadline, stop, sink)? {
                Received::Stopped => return Ok(()),
                Received::Timeout => {
                    self.counters.watchdog_trips += 1;
                    return Err(SessionError::Watchdog(limit));
                }
                other => {
                    let before = self.counters.scans;
                    let t = self.deliver(other, dialect, sink);
                    if self.counters.scans > before {
                        last_scan = Instant::now();
                        if let Some(scan) = t.as_ref().and_then(Telegram::scan) {
                            let period = 1.0 / scan.scan_frequency_hz().max(0.1);
                            limit = Duration::from_secs_f64(
                                period * f64::from(self.cfg.watchdog_scan_periods),
                            )
                            .max(self.cfg.watchdog_min);
                        }
                    }
                    if self.counters.scans == scans_before + 1 {
                        log::info!("{}: first scan received", self.cfg.address);
                    }
                }
            }
        }
    }
}

fn answer_type(kind: CommandType) -> (Option<CommandType>, Option<CommandType>) {
    match kind {
        CommandType::Srn => (Some(CommandType::Sra), None),
        CommandType::Swn => (Some(CommandType::Swa), None),
        CommandType::Smn => (Some(CommandType::San), Some(CommandType::Sma)),
        CommandType::Sen => (Some(CommandType::Sea), None),
        CommandType::Sri => (Some(CommandType::Sra), None),
        _ => (None, None),
    }
}

impl fmt::Display for SessionCounters {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "connects {} reconnects {} frames {} scans {} lost {} duplicates {} checksum errors {} resyncs {} watchdog {}",
            self.connects,
            self.reconnects,
            self.frames,
            self.scans,
            self.scans_lost,
            self.duplicates,
            self.checksum_errors,
            self.resyncs,
            self.watchdog_trips
        )
    }
}
