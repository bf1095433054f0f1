//! One client connection: its requests answered, its scans written, the faults that hit it.

use super::*;

/// Writes telegrams to one client, applying the wire faults.
pub(super) struct Writer {
    pub(super) stream: TcpStream,
    pub(super) rng: Rng,
    pub(super) scan_telegrams: u64,
    /// A wire fault the plan wants on the next scan telegram.
    pub(super) force: Option<FaultKind>,
}

impl Writer {
    /// Writes one telegram with the wire faults due; `Ok(false)`: a scan went out corrupted.
    pub(super) fn write(
        &mut self,
        shared: &Shared,
        mut bytes: Vec<u8>,
        is_scan: bool,
    ) -> io::Result<bool> {
        let f = &shared.cfg.faults;
        let mut intact = true;
        let force = if is_scan { self.force.take() } else { None };
        let mut fragment = f.fragment;
        if is_scan {
            self.scan_telegrams += 1;
            let due = |every: Option<u64>, kind: FaultKind| {
                force == Some(kind)
                    || every.is_some_and(|n| n > 0 && self.scan_telegrams.is_multiple_of(n))
            };
            fragment |= force == Some(FaultKind::Fragment);
            if due(f.bad_checksum_every, FaultKind::BadChecksum) && bytes.len() > 20 {
                let last = bytes.len() - 1;
                if bytes[0..4] == [2, 2, 2, 2] {
                    bytes[last] ^= 0xA5;
                } else {
                    bytes[last / 2] = b'Z';
                }
                shared.stats.corrupted.fetch_add(1, Ordering::Relaxed);
                intact = false;
            }
            if due(f.garbage_every, FaultKind::Garbage) {
                let n = 1 + self.rng.below(40) as usize;
                // Line noise without STX, so it cannot look like a frame start.
                bytes.extend((0..n).map(|_| 3 + self.rng.below(253) as u8));
                shared.stats.garbage_runs.fetch_add(1, Ordering::Relaxed);
            }
            if due(f.bad_length_every, FaultKind::BadLength) && bytes.len() > 20 {
                if bytes[0..4] == [2, 2, 2, 2] {
                    let len = u32::from_be_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
                    bytes[4..8].copy_from_slice(&(len + 40_000).to_be_bytes());
                } else {
                    bytes.pop(); // the ETX
                }
                shared.stats.corrupted.fetch_add(1, Ordering::Relaxed);
                intact = false;
            }
        }
        if let Some(n) = f.trickle {
            for chunk in bytes.chunks(n.max(1)) {
                self.stream.write_all(chunk)?;
                std::thread::sleep(Duration::from_micros(200));
            }
            return Ok(intact);
        }
        if fragment {
            let mut at = 0;
            while at < bytes.len() {
                let n = (1 + self.rng.below(64) as usize).min(bytes.len() - at);
                self.stream.write_all(&bytes[at..at + n])?;
                at += n;
                if self.rng.below(8) == 0 {
                    std::thread::sleep(Duration::from_micros(300));
                }
            }
            return Ok(intact);
        }
        self.stream.write_all(&bytes)?;
        Ok(intact)
    }
}

/// Serves one connection until it closes, the simulator stops or a fault ends it.
pub(super) fn serve(stream: TcpStream, shared: &Arc<Shared>) -> io::Result<()> {
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(Duration::from_millis(2)))?;
    let generation = shared.device().generation;
    let mut reader = stream.try_clone()?;
    let mut writer = Writer {
        stream,
        rng: Rng::new(shared.cfg.seed ^ shared.stats.connections.load(Ordering::Relaxed)),
        scan_telegrams: 0,
        force: None,
    };
    let mut decoder = FrameDecoder::new();
    let mut responder = Responder::new();
    let mut buf = vec![0u8; 16 * 1024];
    let mut scans: Option<(Receiver<Arc<ScanData>>, Dialect)> = None;
    let mut dialect = Dialect::B;
    let mut last_events = Instant::now();
    let mut encoder_socket: Option<(UdpSocket, SocketAddr, u16)> = None;
    let mut pace: Option<(Instant, f64)> = None;
    let mut nonblocking = false;
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        {
            let dev = shared.device();
            if dev.generation != generation || dev.power_off_until.is_some() {
                return Ok(()); // power cycle: the connection dies with the device
            }
        }
        // While streaming a read must not wait: a 2 ms read timeout rounds up to a scheduler tick
        // (4 ms here). On the virtual clock it held the stream to ~120 scans/s; in real time it
        // delayed each scan by up to a tick, so lines reached the daemon with ±4 ms of jitter a
        // device does not have. Streaming, this loop waits on the scans instead (below).
        let streaming_wait = responder.streaming && (shared.cfg.virtual_clock || scans.is_some());
        if streaming_wait != nonblocking {
            reader.set_nonblocking(streaming_wait)?;
            nonblocking = streaming_wait;
        }
        match reader.read(&mut buf) {
            Ok(0) => return Ok(()),
            Ok(n) => decoder.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                decoder.settle()
            }
            Err(e) => return Err(e),
        }
        while let Some(item) = decoder.next_frame() {
            let Ok(frame) = item else { continue };
            let t = match Telegram::decode(&frame) {
                Ok(t) => t,
                Err(e) => {
                    // A real device answers what it cannot read; silence makes a client wait for
                    // its timeout (SICK's driver, 10 s) and start over.
                    log::info!("sick-sim: cannot read a request: {e}");
                    if let Some(answer) = refusal(&frame, &e) {
                        writer.write(shared, answer.encode(), false)?;
                    }
                    continue;
                }
            };
            dialect = t.dialect;
            let replies = {
                let mut dev = shared.device();
                let before = responder.streaming;
                let replies = responder.handle(&mut dev.state, &t);
                if responder.streaming && !before && !shared.cfg.virtual_clock {
                    let (tx, rx) = sync_channel(64);
                    dev.subscribers.push(tx);
                    scans = Some((rx, t.dialect));
                }
                replies
            };
            if !responder.streaming {
                scans = None;
            }
            for r in replies {
                match r {
                    Reply::Send(answer) => {
                        writer.write(shared, answer.encode(), false)?;
                    }
                    Reply::PollScan => {
                        let scan = {
                            let mut dev = shared.device();
                            make_scan(shared, &mut dev)
                        };
                        if let Some((_, s)) = scan {
                            let mut poll = Telegram::scan_event(dialect, (*s).clone());
                            poll.kind = CommandType::Sra;
                            writer.write(shared, poll.encode(), true)?;
                        }
                    }
                }
            }
        }
        // Recorded I/O events, once a second, for what the client subscribed.
        if !responder.events.is_empty() && last_events.elapsed() >= Duration::from_secs(1) {
            last_events = Instant::now();
            for (name, hex) in recorded_events(shared.cfg.model.kind) {
                if responder.events.iter().any(|e| e == name) {
                    writer.write(
                        shared,
                        raw_answer(dialect, CommandType::Ssn, name, hex).encode(),
                        false,
                    )?;
                }
            }
        }
        if !responder.streaming {
            continue;
        }
        if shared.cfg.virtual_clock {
            // As fast as the client reads: the blocking write is the clock.
            let made = {
                let mut dev = shared.device();
                if dev.state.measuring {
                    make_scan(shared, &mut dev).map(|(t, s)| (t, s, dev.state.active.period_s()))
                } else {
                    None
                }
            };
            if let Some((t, scan, period)) = made {
                if let Some(speed) = shared.cfg.speed.filter(|s| *s > 0.0) {
                    // Paced from this connection's first scan: sim second t goes out (t − t₀) /
                    // speed after it, so an outage does not come back as a burst.
                    let (wall0, t0) = *pace.get_or_insert((Instant::now(), t));
                    let due = wall0 + Duration::from_secs_f64((t - t0).max(0.0) / speed);
                    let now = Instant::now();
                    if due > now {
                        std::thread::sleep(due - now);
                    }
                }
                if let Some(target) = shared.cfg.encoder_udp {
                    send_virtual_encoder(shared, &mut encoder_socket, target, t, period);
                }
                if !deliver(shared, &mut writer, &scan, dialect)? {
                    return Ok(());
                }
            }
            continue;
        }
        if let Some((rx, d)) = &scans {
            let d = *d;
            // Sent the moment the device clock makes it; requests are read between scans.
            let first = match rx.recv_timeout(Duration::from_millis(2)) {
                Ok(scan) => Some(scan),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => {
                    scans = None;
                    None
                }
            };
            for scan in first.into_iter().chain(std::iter::from_fn(|| {
                scans.as_ref().and_then(|(rx, _)| rx.try_recv().ok())
            })) {
                if !deliver(shared, &mut writer, &scan, d)? {
                    return Ok(());
                }
            }
        }
    }
}

/// Writes one scan, applying the scan-count faults. `Ok(false)`: the connection is to be closed.
pub(super) fn deliver(
    shared: &Shared,
    writer: &mut Writer,
    scan: &ScanData,
    dialect: Dialect,
) -> io::Result<bool> {
    let f = &shared.cfg.faults;
    let sent = shared.stats.scans_sent.load(Ordering::Relaxed);
    let planned = f.plan.as_ref().and_then(|plan| {
        let mut g = shared.plan.lock().unwrap_or_else(|p| p.into_inner());
        let (next_at, rng) = &mut *g;
        let fired: u64 = shared
            .stats
            .plan_fired
            .iter()
            .map(|n| n.load(Ordering::Relaxed))
            .sum();
        if sent < *next_at
            || plan.kinds.is_empty()
            || plan.limit.is_some_and(|l| fired >= l)
            || shared.plan_off.load(Ordering::SeqCst)
        {
            return None;
        }
        let kind = plan.kinds[rng.below(plan.kinds.len() as u64) as usize];
        *next_at = sent + plan_gap(plan, rng);
        let i = FaultKind::ALL.iter().position(|k| *k == kind).unwrap_or(0);
        shared.stats.plan_fired[i].fetch_add(1, Ordering::Relaxed);
        Some((kind, plan.outage))
    });
    if let Some((kind, _)) = planned {
        log::info!(
            "sick-sim: planned fault after {sent} scans, on scan counter {}: {}",
            scan.scan_counter,
            kind.name()
        );
    }
    let close = planned.is_some_and(|(k, _)| k == FaultKind::Close);
    if close
        || (f.close_after.is_some_and(|n| sent >= n)
            && !shared.fired_close.swap(true, Ordering::SeqCst))
    {
        if !close {
            shared.stats.faults_fired.fetch_add(1, Ordering::Relaxed);
            log::info!("sick-sim: fault: closing the connection after {sent} scans");
        }
        // Between telegrams: the scan just made never goes out.
        shared.stats.destroy_one();
        let _ = writer.stream.shutdown(std::net::Shutdown::Both);
        if close {
            shared.stats.recovered(FaultKind::Close);
        }
        return Ok(false);
    }
    if let Some((FaultKind::Stall, outage)) = planned {
        // Nothing for the outage, then the connection is reset: the scan held back never goes
        // out, so no byte of it can reach a client that gave up waiting.
        std::thread::sleep(outage);
        shared.stats.destroy_one();
        shared.stats.recovered(FaultKind::Stall);
        let _ = writer.stream.shutdown(std::net::Shutdown::Both);
        return Ok(false);
    }
    if let Some((n, how_long)) = f.silent
        && sent >= n
        && !shared.fired_silent.swap(true, Ordering::SeqCst)
    {
        shared.stats.faults_fired.fetch_add(1, Ordering::Relaxed);
        log::info!("sick-sim: fault: silent for {how_long:?}");
        std::thread::sleep(how_long);
        shared.stats.destroy_one();
        return Ok(true);
    }
    let power = planned.and_then(|(k, outage)| (k == FaultKind::PowerCycle).then_some(outage));
    let power = power.or_else(|| {
        f.power_cycle
            .filter(|(n, _)| sent >= *n && !shared.fired_power.swap(true, Ordering::SeqCst))
            .map(|(_, d)| {
                shared.stats.faults_fired.fetch_add(1, Ordering::Relaxed);
                d
            })
    });
    if let Some(how_long) = power {
        log::info!("sick-sim: fault: power cycle, off for {how_long:?}");
        // The scan just made, and any destroyed since the last one written, are followed by a
        // counter that starts again: no client can count them.
        shared.stats.destroy_one();
        shared.stats.restarted();
        let mut dev = shared.device();
        dev.power_off_until = Some(Instant::now() + how_long);
        dev.generation += 1;
        dev.subscribers.clear();
        let _ = writer.stream.shutdown(std::net::Shutdown::Both);
        return Ok(false);
    }
    writer.force = planned.map(|(k, _)| k);
    let intact = writer.write(
        shared,
        Telegram::scan_event(dialect, scan.clone()).encode(),
        true,
    )?;
    if intact {
        shared.stats.written_one();
    } else {
        shared.stats.destroy_one();
    }
    shared.stats.scans_sent.fetch_add(1, Ordering::Relaxed);
    Ok(true)
}
