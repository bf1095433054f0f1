//! Decode throughput: frame + telegram decoding of real LMS111 scans in CoLa A and CoLa B.
//!
//! `cargo bench -p driver-sick --bench decode`. The input is the shared synthetic-encoder streams
//! (five real LMS111 scans each, 541 beams, with an encoder block) repeated to about 1–2 MB; without
//! `../shared` it falls back to scans encoded here of the same shape. divan prints bytes/s and items/s
//! (items = telegrams).

use divan::counter::{BytesCount, ItemsCount};
use driver_sick::{Dialect, FrameDecoder, Telegram};
use std::path::PathBuf;

fn main() {
    divan::main();
}

const REPEAT: usize = 200;

fn stream(file: &str, dialect: Dialect) -> (Vec<u8>, usize) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/sick")
        .join(file);
    let one = std::fs::read(&path).unwrap_or_else(|_| {
        let mut scan = driver_sick::ScanData {
            version: 1,
            scan_frequency: 5000,
            measurement_frequency: 360,
            encoders: vec![driver_sick::Encoder {
                position: 0x12340,
                speed: 1000,
            }],
            ..Default::default()
        };
        scan.channels_16bit.push(driver_sick::Channel {
            content: driver_sick::ChannelContent::Dist(1),
            scale: 1.0,
            offset: 0.0,
            start_angle: -450_000,
            step: 5000,
            values: (0..541).map(|i| 80 + (i * 7 % 3000) as u16).collect(),
        });
        (0..5)
            .flat_map(|_| Telegram::scan_event(dialect, scan.clone()).encode())
            .collect()
    });
    let data: Vec<u8> = std::iter::repeat_n(one.as_slice(), REPEAT)
        .flatten()
        .copied()
        .collect();
    (data, 5 * REPEAT)
}

fn decode(data: &[u8]) -> usize {
    let mut d = FrameDecoder::new();
    let mut n = 0;
    // Feed TCP-sized chunks, as the session does.
    for chunk in data.chunks(1448) {
        d.push(chunk);
        while let Some(Ok(frame)) = d.next_frame() {
            if Telegram::decode(&frame).is_ok() {
                n += 1;
            }
        }
    }
    n
}

fn bench_decode(bencher: divan::Bencher, file: &str, dialect: Dialect) {
    let (data, telegrams) = stream(file, dialect);
    assert_eq!(decode(&data), telegrams);
    bencher
        .counter(BytesCount::new(data.len()))
        .counter(ItemsCount::new(telegrams))
        .bench(|| decode(divan::black_box(&data)));
}

#[divan::bench(sample_count = 20)]
fn cola_b(bencher: divan::Bencher) {
    bench_decode(bencher, "SYNTHETIC_lms111_encoder_colab.stream", Dialect::B);
}

#[divan::bench(sample_count = 20)]
fn cola_a(bencher: divan::Bencher) {
    bench_decode(bencher, "SYNTHETIC_lms111_encoder_colaa.stream", Dialect::A);
}

#[divan::bench(sample_count = 20)]
fn framing_only_cola_b(bencher: divan::Bencher) {
    let (data, telegrams) = stream("SYNTHETIC_lms111_encoder_colab.stream", Dialect::B);
    bencher
        .counter(BytesCount::new(data.len()))
        .counter(ItemsCount::new(telegrams))
        .bench(|| {
            let mut d = FrameDecoder::new();
            let mut n = 0;
            for chunk in data.chunks(1448) {
                d.push(chunk);
                while let Some(Ok(_)) = d.next_frame() {
                    n += 1;
                }
            }
            n
        });
}
