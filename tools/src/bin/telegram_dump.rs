//! `telegram-dump`: print every SICK telegram in capture files or from a live device.

use driver_sick::session::{Session, SessionConfig, SessionEvent};
use driver_sick::{Dialect, FrameDecoder, ScanTracker};
use pilepose_tools::args::number;
use pilepose_tools::dump::{Dumper, Options};
use pilepose_tools::logging;
use pilepose_tools::render::Meta;
use std::io::Write;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const HELP: &str = "\
telegram-dump: print every SICK telegram in capture files or from a live device

USAGE:
    telegram-dump [OPTIONS] INPUT...

INPUT:
    FILE             a capture; its format is detected from its content:
                     pcap, pcapng (TCP reassembled, retransmissions dropped by sequence number),
                     sick_scan_xd JSON, a JSON list of [time, \"hex\"] UDP payloads,
                     a raw CoLa A / CoLa B / compact byte stream, or a file of hex lines
    tcp://HOST:PORT  a live device: log in, start streaming, print until Ctrl-C or --count
    udp://ADDR:PORT  listen for picoScan/multiScan compact datagrams on ADDR:PORT (scans,
                     command id 1, and IMU samples, command id 2: acceleration, angular
                     rate, orientation, time)

OPTIONS:
    --json             one JSON object per telegram per line (and for the summary)
    --summary          print only the summary: counts per command, checksum errors,
                       resyncs, duplicates, scan-counter gaps
    --keep-duplicates  print byte-identical repeated scans (TCP retransmissions) too
    --count N          live inputs: stop after N scans (tcp) or N telegrams (udp)
    --timeout S        live inputs: stop after S seconds
    --dialect A|B      tcp: force a dialect instead of detecting it
    --level N          tcp: SetAccessMode user level (default 3)
    --password HASH    tcp: SetAccessMode password hash in hex (default F4724744;
                       TiM7xxS safety variants use 6FD62C05)
    -h, --help         print this help
    -V, --version      print the version

EXIT STATUS:
    0  everything decoded
    1  some input was damaged or could not be decoded (each problem is printed to stderr with
       the file and byte offset; everything decodable around it is still printed)
    2  usage error, or an input could not be opened at all

EXAMPLES:
    telegram-dump capture.pcapng
    telegram-dump --json ../shared/data/sick/sick_scan_xd__20210302_lms111.pcapng.json | head -1
    telegram-dump --summary recording.colab
    telegram-dump --json --count 100 tcp://192.168.0.1:2112 > scans.jsonl
    telegram-dump udp://127.0.0.1:2115

Set PILEPOSE_LOG=debug for the session's log on stderr.
";

/// Dumps one file: a raw stream is read in chunks as it is decoded; a container (pcap, pcapng,
/// JSON, hex lines) is read whole first.
fn dump_file(dumper: &mut Dumper<'_>, path: &str) -> std::io::Result<()> {
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut first = vec![0u8; 64 * 1024];
    let mut n = 0;
    while n < first.len() {
        match f.read(&mut first[n..])? {
            0 => break,
            k => n += k,
        }
    }
    first.truncate(n);
    let format = pilepose_tools::capture::detect(&first);
    log::info!("{path}: read as {}", format.label());
    if format == pilepose_tools::capture::Format::Raw {
        return dumper.raw_stream(&first, &mut f);
    }
    f.read_to_end(&mut first)?;
    dumper.file_bytes(&first);
    Ok(())
}

struct Args {
    opts: Options,
    inputs: Vec<String>,
    count: Option<u64>,
    timeout: Option<Duration>,
    dialect: Option<Dialect>,
    level: Option<u8>,
    password: Option<u32>,
}

fn parse_args() -> Result<Args, lexopt::Error> {
    use lexopt::prelude::*;
    let mut a = Args {
        opts: Options::default(),
        inputs: Vec::new(),
        count: None,
        timeout: None,
        dialect: None,
        level: None,
        password: None,
    };
    let mut p = lexopt::Parser::from_env();
    while let Some(arg) = p.next()? {
        match arg {
            Long("json") => a.opts.json = true,
            Long("summary") => a.opts.summary_only = true,
            Long("keep-duplicates") => a.opts.keep_duplicates = true,
            Long("count") => a.count = Some(number(&mut p, "count")?),
            Long("timeout") => {
                a.timeout = Some(Duration::from_secs_f64(
                    number::<f64>(&mut p, "timeout")?.max(0.0),
                ))
            }
            Long("dialect") => {
                a.dialect = Some(match p.value()?.string()?.as_str() {
                    "A" | "a" => Dialect::A,
                    "B" | "b" => Dialect::B,
                    other => return Err(format!("--dialect must be A or B, not {other:?}").into()),
                })
            }
            Long("level") => a.level = Some(number(&mut p, "level")?),
            Long("password") => {
                let v = p.value()?.string()?;
                a.password = Some(
                    u32::from_str_radix(v.trim_start_matches("0x"), 16)
                        .map_err(|_| format!("--password must be 8 hex digits, not {v:?}"))?,
                )
            }
            Short('h') | Long("help") => {
                print!("{HELP}");
                std::process::exit(0);
            }
            Short('V') | Long("version") => {
                println!("telegram-dump {}", env!("CARGO_PKG_VERSION"));
                std::process::exit(0);
            }
            Value(v) => a.inputs.push(v.string()?),
            _ => return Err(arg.unexpected()),
        }
    }
    if a.inputs.is_empty() {
        return Err("no INPUT given (see --help)".into());
    }
    // Options for live inputs only, given with none: they would be dropped without a word.
    let live = |scheme: &str| a.inputs.iter().any(|i| i.starts_with(scheme));
    let tcp = live("tcp://");
    for (given, name, applies) in [
        (a.count.is_some(), "--count", tcp || live("udp://")),
        (a.timeout.is_some(), "--timeout", tcp || live("udp://")),
        (a.dialect.is_some(), "--dialect", tcp),
        (a.level.is_some(), "--level", tcp),
        (a.password.is_some(), "--password", tcp),
    ] {
        if given && !applies {
            let what = if name == "--count" || name == "--timeout" {
                "live inputs (tcp:// or udp://)"
            } else {
                "a tcp:// input"
            };
            return Err(format!("{name} applies to {what}, and none is given").into());
        }
    }
    Ok(a)
}

fn main() {
    logging::init(log::LevelFilter::Warn);
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("telegram-dump: {e}");
            std::process::exit(2);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(&stop));
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut err = std::io::stderr();
    let mut unreadable = false;
    let mut dumper = Dumper::new(args.opts, &mut out, &mut err);
    for input in &args.inputs {
        dumper.source = input.clone();
        if let Some(addr) = input.strip_prefix("tcp://") {
            live_tcp(&mut dumper, addr, &args, &stop);
        } else if let Some(addr) = input.strip_prefix("udp://") {
            if let Err(e) = live_udp(&mut dumper, addr, &args, &stop) {
                dumper.problem(&format!("cannot listen on {addr}: {e}"));
                unreadable = true;
            }
        } else {
            if let Err(e) = dump_file(&mut dumper, input) {
                dumper.problem(&format!("cannot read: {e}"));
                unreadable = true;
            }
        }
    }
    if args.opts.summary_only {
        dumper.print_summary();
    }
    let problems = dumper.summary.problems;
    drop(dumper);
    let _ = out.flush();
    std::process::exit(if unreadable {
        2
    } else if problems > 0 {
        1
    } else {
        0
    });
}

fn live_tcp(dumper: &mut Dumper<'_>, addr: &str, args: &Args, stop: &AtomicBool) {
    let mut cfg = SessionConfig::new(addr);
    cfg.dialect = args.dialect;
    if let Some(l) = args.level {
        cfg.user_level = l;
    }
    if let Some(h) = args.password {
        cfg.password_hash = h;
    }
    let mut session = Session::new(cfg);
    let local_stop = AtomicBool::new(false);
    let started = Instant::now();
    let mut scans = 0u64;
    let mut tracker = ScanTracker::new();
    // The session checks one flag; mirror Ctrl-C, --count and --timeout into it from the callback and a
    // watcher thread.
    std::thread::scope(|scope| {
        scope.spawn(|| {
            while !local_stop.load(Ordering::Relaxed) {
                if stop.load(Ordering::Relaxed)
                    || args.timeout.is_some_and(|t| started.elapsed() >= t)
                {
                    local_stop.store(true, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        });
        session.run(&local_stop, &mut |event, _counters| match event {
            SessionEvent::Received(t, frame) => {
                if args.count.is_some_and(|n| scans >= n) {
                    return; // --count reached: what arrives while the session winds down is not printed
                }
                let meta = Meta {
                    offset: frame.offset,
                    time_s: Some(started.elapsed().as_secs_f64()),
                    flow: None,
                };
                dumper.telegram(t, &frame.payload, &meta, &mut tracker);
                if t.scan().is_some() {
                    scans += 1;
                    if args.count.is_some_and(|n| scans >= n) {
                        local_stop.store(true, Ordering::Relaxed);
                    }
                }
            }
            SessionEvent::Issue(i) => dumper.problem(&i.to_string()),
            SessionEvent::Problem(e) => log::warn!("{e}"),
            SessionEvent::State(s) => log::info!("session {}", s.label()),
            SessionEvent::Sent(t) => {
                if args.count.is_none_or(|n| scans < n) {
                    let meta = Meta {
                        offset: 0,
                        time_s: Some(started.elapsed().as_secs_f64()),
                        flow: Some("sent".into()),
                    };
                    dumper.telegram(t, &t.encode_payload(), &meta, &mut tracker);
                }
            }
            SessionEvent::Scan(_) | SessionEvent::Tick => {}
        });
        local_stop.store(true, Ordering::Relaxed);
    });
    let c = session.counters();
    log::info!("{addr}: {c}");
}

fn live_udp(
    dumper: &mut Dumper<'_>,
    addr: &str,
    args: &Args,
    stop: &AtomicBool,
) -> std::io::Result<()> {
    let socket = UdpSocket::bind(addr)?;
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    let started = Instant::now();
    let mut buf = vec![0u8; 65536];
    let mut seen = 0u64;
    let mut offset = 0u64;
    let mut tracker = ScanTracker::new();
    while !stop.load(Ordering::Relaxed) && args.timeout.is_none_or(|t| started.elapsed() < t) {
        let (n, _from) = match socket.recv_from(&mut buf) {
            Ok(r) => r,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => return Err(e),
        };
        // Each datagram is framed on its own, so one bad datagram never spills into the next.
        let mut decoder = FrameDecoder::new();
        decoder.push(&buf[..n]);
        decoder.finish();
        while let Some(item) = decoder.next_frame() {
            let meta = Meta {
                offset: offset
                    + item
                        .as_ref()
                        .map(|f| f.offset)
                        .unwrap_or_else(|i| i.offset()),
                time_s: Some(started.elapsed().as_secs_f64()),
                flow: None,
            };
            dumper.item(item, meta, &mut tracker);
            seen += 1;
        }
        dumper.add_stats(decoder.stats());
        offset += n as u64;
        if args.count.is_some_and(|c| seen >= c) {
            break;
        }
    }
    Ok(())
}
