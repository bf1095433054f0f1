//! The tilt encoder's UDP datagrams, on the real-time clock and on the virtual one.

use super::*;

pub(super) fn encoder_datagram(
    shared: &Shared,
    dev: &Device,
    sim_s: f64,
    sequence: u16,
) -> EncoderDatagram {
    let s = &dev.generator.scanner;
    let tilt = s.tilt_at(sim_s);
    EncoderDatagram {
        flags: 0,
        sequence,
        device_time_us: shared.device_us(dev.clock_start_us, sim_s),
        position: s.ticks_for(tilt),
        speed: (s.tilt_rate_at(sim_s) * s.ticks_per_rad * f64::from(s.encoder_direction)).round()
            as i32,
    }
}

pub(super) fn encoder_loop(shared: &Arc<Shared>, target: SocketAddr) {
    let Ok(sock) = UdpSocket::bind(SocketAddr::new(target.ip(), 0))
        .or_else(|_| UdpSocket::bind("127.0.0.1:0"))
    else {
        log::warn!("sick-sim: cannot open a UDP socket for encoder datagrams");
        return;
    };
    let period = Duration::from_secs_f64(1.0 / shared.cfg.encoder_rate_hz.max(1.0));
    let mut sequence = 0u16;
    let mut next = Instant::now();
    while !shared.stop.load(Ordering::SeqCst) {
        next += period;
        let d = {
            let dev = shared.device();
            if dev.power_off_until.is_some() {
                None
            } else {
                let sim_s = dev.origin.elapsed().as_secs_f64();
                Some(encoder_datagram(shared, &dev, sim_s, sequence))
            }
        };
        if let Some(d) = d
            && sock.send_to(&d.encode(), target).is_ok()
        {
            shared
                .stats
                .encoder_datagrams
                .fetch_add(1, Ordering::Relaxed);
            sequence = sequence.wrapping_add(1);
        }
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
}

pub(super) fn send_virtual_encoder(
    shared: &Shared,
    socket: &mut Option<(UdpSocket, SocketAddr, u16)>,
    target: SocketAddr,
    t: f64,
    period: f64,
) {
    if socket.is_none() {
        *socket = UdpSocket::bind(SocketAddr::new(target.ip(), 0))
            .ok()
            .map(|s| (s, target, 0));
    }
    let Some((sock, target, seq)) = socket else {
        return;
    };
    let n = (shared.cfg.encoder_rate_hz * period).ceil().max(1.0) as usize;
    let dev = shared.device();
    for i in 0..n {
        let d = encoder_datagram(shared, &dev, t + period * i as f64 / n as f64, *seq);
        if sock.send_to(&d.encode(), *target).is_ok() {
            shared
                .stats
                .encoder_datagrams
                .fetch_add(1, Ordering::Relaxed);
        }
        *seq = seq.wrapping_add(1);
    }
}
