//! Writes a long raw capture for speed measurements: the real scans of a recording, re-encoded
//! (our encoder gives back the device's bytes) with scan counters and clocks running on, repeated
//! until the file has the size asked for.
//!
//! ```sh
//! cargo run --release -p pilepose-tools --example big_capture -- \
//!     ../shared/data/sick/sick_scan_xd__20210302_lms511.pcapng.json B 300 /tmp/lms511-300MiB.colab
//! time target/release/telegram-dump --summary /tmp/lms511-300MiB.colab
//! ```

use driver_sick::{Body, Dialect, FrameDecoder, Telegram};
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [recording, dialect, mib, out] = args.as_slice() else {
        eprintln!("usage: big_capture RECORDING A|B MIB OUT");
        std::process::exit(2);
    };
    let dialect = match dialect.as_str() {
        "A" => Dialect::A,
        "B" => Dialect::B,
        other => {
            eprintln!("dialect {other:?} is not A or B");
            std::process::exit(2);
        }
    };
    let want = mib.parse::<u64>().unwrap_or(300) << 20;
    let data = std::fs::read(recording).unwrap_or_else(|e| {
        eprintln!("{recording}: {e}");
        std::process::exit(2);
    });
    let (_, cap) = pilepose_tools::capture::read(&data);
    let mut scans = Vec::new();
    for flow in 0..cap.flows.len() {
        let mut d = FrameDecoder::new();
        for seg in cap.segments.iter().filter(|s| s.flow == flow) {
            d.push(&seg.bytes);
        }
        d.finish();
        while let Some(item) = d.next_frame() {
            if let Ok(f) = item
                && let Ok(t) = Telegram::decode(&f)
                && let Body::Scan(s) = t.body
            {
                scans.push(*s);
            }
        }
    }
    if scans.is_empty() {
        eprintln!("{recording}: no scans");
        std::process::exit(1);
    }
    let period_us = (1e6 / scans[0].scan_frequency_hz().max(1.0)) as u32;
    let mut file = std::io::BufWriter::new(std::fs::File::create(out).unwrap_or_else(|e| {
        eprintln!("{out}: {e}");
        std::process::exit(2);
    }));
    let (mut written, mut n) = (0u64, 0u32);
    let mut template = scans.iter().cycle();
    while written < want {
        let mut s = template.next().cloned().unwrap_or_else(|| scans[0].clone());
        s.scan_counter = n as u16;
        s.telegram_counter = n as u16;
        s.time_since_startup_us = 1_000_000u32.wrapping_add(n.wrapping_mul(period_us));
        s.time_of_transmission_us = s.time_since_startup_us.wrapping_add(2_000);
        let bytes = Telegram::scan_event(dialect, s).encode();
        file.write_all(&bytes).unwrap();
        written += bytes.len() as u64;
        n += 1;
    }
    file.flush().unwrap();
    eprintln!(
        "{out}: {n} scans, {:.1} MiB, {} real scans repeated",
        written as f64 / 1048576.0,
        scans.len()
    );
}
