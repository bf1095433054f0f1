//! Helpers shared by pilepose's integration tests: where the shared recordings are, and a small SICK
//! device on 127.0.0.1 (until `sick-sim` lands) that answers a session's start-up and streams scans,
//! with faults on request.

use driver_sick::{
    Answer, Body, Channel, ChannelContent, Dialect, FrameDecoder, Request, ScanConfig, ScanData,
    Sector, Telegram,
};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The folder of shared SICK recordings, or `None` (with a note on stderr) when it is not there.
///
/// It is `$PILEPOSE_SHARED_DATA`, else `../shared/data/sick` beside the workspace. With
/// `PILEPOSE_REQUIRE_DATA=1` (as `.ci/run` sets) a missing folder fails the test instead.
pub fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("PILEPOSE_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/sick")
        });
    if dir.join("INDEX.md").is_file() {
        return Some(dir);
    }
    if std::env::var("PILEPOSE_REQUIRE_DATA").is_ok_and(|v| v == "1") {
        panic!(
            "PILEPOSE_REQUIRE_DATA=1 but the shared recordings are not at {}",
            dir.display()
        );
    }
    skip_note(&format!("shared recordings not found at {}", dir.display()));
    None
}

/// Says that a test skips, and why, where `cargo test` shows it: straight to the process's stderr
/// (`eprintln!` goes to the harness's capture, which a passing test never prints).
pub fn skip_note(why: &str) {
    use std::io::Write;
    let test = std::thread::current().name().unwrap_or("a test").to_owned();
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED {test}: {why} (set PILEPOSE_SHARED_DATA, or PILEPOSE_REQUIRE_DATA=1 to make this fail)"
    );
}

/// A Python interpreter with iceoryx2's binding (PyPI `iceoryx2`, as
/// `examples/python/requirements.txt` pins it), or `None` (with a note) when there is none.
///
/// It is `$PILEPOSE_PYTHON`; `.ci/run` makes a virtual environment and sets it, with
/// `PILEPOSE_REQUIRE_PYTHON=1` so that a missing or broken one fails the test instead.
pub fn python_with_iceoryx2() -> Option<PathBuf> {
    python_with("iceoryx2")
}

/// A Python interpreter that can import `module` (from `examples/python/requirements.txt`), or
/// `None` (with a note); as [`python_with_iceoryx2`], `PILEPOSE_REQUIRE_PYTHON=1` makes it required.
pub fn python_with(module: &str) -> Option<PathBuf> {
    let required = std::env::var("PILEPOSE_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    let why = match std::env::var_os("PILEPOSE_PYTHON").map(PathBuf::from) {
        None => "PILEPOSE_PYTHON is not set".to_owned(),
        Some(python) => match std::process::Command::new(&python)
            .args(["-c", &format!("import {module}")])
            .output()
        {
            Ok(out) if out.status.success() => return Some(python),
            Ok(out) => format!(
                "{} cannot import {module}: {}",
                python.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            ),
            Err(e) => format!("{} does not run: {e}", python.display()),
        },
    };
    if required {
        panic!("PILEPOSE_REQUIRE_PYTHON=1 but {why}");
    }
    use std::io::Write;
    let test = std::thread::current().name().unwrap_or("a test").to_owned();
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED {test}: {why} (python3 -m venv V && V/bin/pip install -r examples/python/requirements.txt, then PILEPOSE_PYTHON=V/bin/python)"
    );
    None
}

/// A shared cloud file (`../shared/data/clouds/NAME`), or `None` (with a note) when it is not there.
/// `PILEPOSE_REQUIRE_DATA=1` makes a missing file fail the test.
pub fn shared_cloud(name: &str) -> Option<PathBuf> {
    let sick = std::env::var_os("PILEPOSE_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/sick")
        });
    let f = sick.join("../clouds").join(name);
    if f.is_file() {
        return Some(f);
    }
    if std::env::var("PILEPOSE_REQUIRE_DATA").is_ok_and(|v| v == "1") {
        panic!(
            "PILEPOSE_REQUIRE_DATA=1 but the shared cloud {} is missing",
            f.display()
        );
    }
    skip_note(&format!("shared cloud {} not found", f.display()));
    None
}

/// A recording's path, or `None` when the shared folder is missing.
pub fn recording(name: &str) -> Option<PathBuf> {
    shared_data().map(|d| d.join(name))
}

/// Faults the fake device injects.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Close the connection once, after this many scans in total.
    pub drop_after_scans: Option<u64>,
    /// After the drop, refuse connections for this long (the listener is closed: a power cycle).
    pub refuse_for: Option<Duration>,
    /// Stop sending, keeping the connection, once after this many scans, for this long.
    pub stall: Option<(u64, Duration)>,
    /// Refuse logins (answer SetAccessMode with 0).
    pub refuse_login: bool,
    /// Ignore CoLa B, as an old LMS100 firmware does: only CoLa A gets answers.
    pub cola_a_only: bool,
}

/// What the device has done, for assertions.
#[derive(Debug, Default)]
pub struct DeviceLog {
    /// Connections accepted.
    pub connections: AtomicU64,
    /// Scans sent.
    pub scans_sent: AtomicU64,
    /// Requests received, as "sXX Name".
    pub requests: Mutex<Vec<String>>,
}

/// A fake device streaming scans built from `template` with counters and clocks advancing.
pub struct FakeDevice {
    /// Where it listens.
    pub addr: SocketAddr,
    /// What it did.
    pub log: Arc<DeviceLog>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// A small LMS111-like scan: 50 Hz, 0.5°, 541 beams, one encoder.
pub fn lms111_template() -> ScanData {
    ScanData {
        version: 1,
        device_number: 1,
        serial: 18_090_362,
        device_status: [1, 0],
        scan_frequency: 5000,
        measurement_frequency: 360,
        encoders: vec![driver_sick::Encoder {
            position: 0,
            speed: 0,
        }],
        channels_16bit: vec![Channel {
            content: ChannelContent::Dist(1),
            scale: 1.0,
            offset: 0.0,
            start_angle: -450_000,
            step: 5000,
            values: (0..541).map(|i| 1000 + i as u16).collect(),
        }],
        event_flag_present: true,
        ..ScanData::default()
    }
}

impl FakeDevice {
    /// Starts listening on 127.0.0.1 (port 0) and serving one client at a time.
    pub fn start(template: ScanData, period: Duration, faults: Faults) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
        let addr = listener.local_addr().expect("local addr");
        let log = Arc::new(DeviceLog::default());
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (log, stop) = (Arc::clone(&log), Arc::clone(&stop));
            std::thread::spawn(move || serve(listener, addr, template, period, faults, &log, &stop))
        };
        FakeDevice {
            addr,
            log,
            stop,
            thread: Some(thread),
        }
    }

    /// Scans sent so far.
    pub fn scans_sent(&self) -> u64 {
        self.log.scans_sent.load(Ordering::SeqCst)
    }
}

impl Drop for FakeDevice {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct DeviceState {
    template: ScanData,
    scan_counter: u16,
    telegram_counter: u16,
    clock_us: u32,
    dropped: bool,
    stalled: bool,
}

fn serve(
    mut listener: TcpListener,
    addr: SocketAddr,
    template: ScanData,
    period: Duration,
    faults: Faults,
    log: &DeviceLog,
    stop: &AtomicBool,
) {
    listener.set_nonblocking(true).expect("nonblocking");
    let mut st = DeviceState {
        template,
        scan_counter: 100,
        telegram_counter: 100,
        // Start near the u32 wrap so every test crosses it.
        clock_us: u32::MAX - 2_000_000,
        dropped: false,
        stalled: false,
    };
    while !stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, _)) => {
                log.connections.fetch_add(1, Ordering::SeqCst);
                let dropped = serve_client(stream, &mut st, period, &faults, log, stop);
                if dropped && let Some(d) = faults.refuse_for {
                    // A power cycle: nobody listens for a while.
                    drop(listener);
                    let until = Instant::now() + d;
                    while Instant::now() < until && !stop.load(Ordering::SeqCst) {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                    listener = loop {
                        match TcpListener::bind(addr) {
                            Ok(l) => break l,
                            Err(_) => std::thread::sleep(Duration::from_millis(20)),
                        }
                    };
                    listener.set_nonblocking(true).expect("nonblocking");
                }
            }
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

/// Serves one client; returns true when it closed the connection as the drop fault.
fn serve_client(
    mut stream: TcpStream,
    st: &mut DeviceState,
    period: Duration,
    faults: &Faults,
    log: &DeviceLog,
    stop: &AtomicBool,
) -> bool {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(1)));
    let mut decoder = FrameDecoder::new();
    let mut buf = [0u8; 4096];
    let mut streaming: Option<Dialect> = None;
    let mut next_scan = Instant::now();
    while !stop.load(Ordering::SeqCst) {
        match stream.read(&mut buf) {
            Ok(0) => return false,
            Ok(n) => decoder.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                decoder.settle()
            }
            Err(_) => return false,
        }
        while let Some(item) = decoder.next_frame() {
            let Ok(frame) = item else { continue };
            let Ok(t) = Telegram::decode(&frame) else {
                continue;
            };
            if faults.cola_a_only && t.dialect == Dialect::B {
                continue;
            }
            log.requests
                .lock()
                .expect("log")
                .push(format!("{} {}", t.kind, t.name));
            let Body::Request(req) = &t.body else {
                continue;
            };
            if let Request::Subscribe { event, on } = req
                && event == "LMDscandata"
            {
                streaming = on.then_some(t.dialect);
                next_scan = Instant::now();
            }
            if let Some(answer) = answer_for(req, faults) {
                let reply = Telegram::answer(t.dialect, answer);
                if stream.write_all(&reply.encode()).is_err() {
                    return false;
                }
            }
        }
        let Some(dialect) = streaming else { continue };
        if Instant::now() < next_scan {
            continue;
        }
        next_scan += period;
        let sent = log.scans_sent.load(Ordering::SeqCst);
        if let Some((after, how_long)) = faults.stall
            && !st.stalled
            && sent >= after
        {
            st.stalled = true;
            std::thread::sleep(how_long);
            next_scan = Instant::now();
        }
        if let Some(after) = faults.drop_after_scans
            && !st.dropped
            && sent >= after
        {
            st.dropped = true;
            let _ = stream.shutdown(std::net::Shutdown::Both);
            return true;
        }
        let mut scan = st.template.clone();
        scan.scan_counter = st.scan_counter;
        scan.telegram_counter = st.telegram_counter;
        scan.time_since_startup_us = st.clock_us;
        scan.time_of_transmission_us = st.clock_us.wrapping_add(3100);
        if let Some(e) = scan.encoders.first_mut() {
            e.position = u32::from(st.scan_counter).wrapping_mul(37);
        }
        st.scan_counter = st.scan_counter.wrapping_add(1);
        st.telegram_counter = st.telegram_counter.wrapping_add(1);
        st.clock_us = st.clock_us.wrapping_add(period.as_micros() as u32);
        if stream
            .write_all(&Telegram::scan_event(dialect, scan).encode())
            .is_err()
        {
            return false;
        }
        log.scans_sent.fetch_add(1, Ordering::SeqCst);
    }
    false
}

fn answer_for(req: &Request, faults: &Faults) -> Option<Answer> {
    Some(match req {
        Request::SetAccessMode { password_hash, .. } => Answer::AccessMode {
            granted: !faults.refuse_login
                && *password_hash == driver_sick::request::HASH_AUTHORIZED_CLIENT,
        },
        Request::Read(name) => match name.as_str() {
            "DeviceIdent" => Answer::DeviceIdent {
                name: b"LMS1xx (fake)".to_vec(),
                version: b"1.0".to_vec(),
            },
            "FirmwareVersion" => Answer::FirmwareVersion(b"V1.80".to_vec()),
            "SerialNumber" => Answer::SerialNumber(b"18090362".to_vec()),
            "SCdevicestate" => Answer::DeviceState(driver_sick::DeviceState::Ready),
            "LMPscancfg" => Answer::ScanConfig(ScanConfig {
                frequency: 5000,
                sectors: vec![Sector {
                    resolution: 5000,
                    start: -450_000,
                    stop: 2_250_000,
                }],
            }),
            _ => Answer::Error { code: 3 },
        },
        Request::SetScanConfig(c) => Answer::SetScanConfig {
            status: if c.frequency == 5000 || c.frequency == 2500 {
                0
            } else {
                1
            },
            config: c.clone(),
        },
        Request::WriteScanDataConfig(_) => Answer::WriteAck("LMDscandatacfg".into()),
        Request::StartMeasurement => Answer::StartMeasurement { status: 0 },
        Request::StopMeasurement => Answer::StopMeasurement { status: 0 },
        Request::Run => Answer::Run { ok: true },
        Request::Subscribe { event, on } => Answer::EventSubscription {
            event: event.clone(),
            on: *on,
        },
        _ => Answer::Error { code: 2 },
    })
}
