//! Every frame of every shared recording decodes, with the counts INDEX.md gives.

use driver_sick::tracker::fingerprint;
use driver_sick::{Body, FrameDecoder, FrameIssue, Framing, ScanData, ScanTracker, Telegram};
use pilepose_tests::recording;
use pilepose_tools::capture;

struct Decoded {
    scans: Vec<ScanData>,
    duplicates: u64,
    telegrams: usize,
    compact: usize,
    issues: Vec<FrameIssue>,
}

fn decode(name: &str) -> Option<Decoded> {
    let data = std::fs::read(recording(name)?).expect("read recording");
    let (_, cap) = capture::read(&data);
    assert!(cap.problems.is_empty(), "{name}: {:?}", cap.problems);
    let mut out = Decoded {
        scans: vec![],
        duplicates: 0,
        telegrams: 0,
        compact: 0,
        issues: vec![],
    };
    let mut decoders: Vec<FrameDecoder> = cap.flows.iter().map(|_| FrameDecoder::new()).collect();
    let mut tracker = ScanTracker::new();
    for seg in &cap.segments {
        if cap.datagrams.get(seg.flow).copied().unwrap_or(false) {
            continue; // other traffic in the capture (mDNS)
        }
        decoders[seg.flow].push(&seg.bytes);
        while let Some(item) = decoders[seg.flow].next_frame() {
            match item {
                Ok(f) if f.framing == Framing::Compact => {
                    let t =
                        driver_sick::CompactTelegram::decode(&f.payload).expect("compact decodes");
                    // The encoder gives back the device's own bytes, CRC included.
                    assert_eq!(
                        t.encode().expect("compact encodes"),
                        f.payload,
                        "{name}: compact telegram {} re-encodes differently",
                        out.compact
                    );
                    out.compact += 1;
                }
                Ok(f) => {
                    let t = Telegram::decode(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
                    // Every request, answer and scan the device (or its client) sent encodes back
                    // to the same bytes: the encoder checked against real devices, not only
                    // against our decoder.
                    if t.encode_payload() != f.payload {
                        let show =
                            |b: &[u8]| String::from_utf8_lossy(&b[..b.len().min(120)]).into_owned();
                        panic!(
                            "{name}: telegram {} re-encodes differently:\n recorded {:?}\n encoded  {:?}",
                            out.telegrams,
                            show(&f.payload),
                            show(&t.encode_payload())
                        );
                    }
                    out.telegrams += 1;
                    if let Body::Scan(s) = t.body {
                        match tracker.observe_timed(
                            s.scan_counter,
                            fingerprint(&f.payload),
                            s.time_since_startup_us,
                        ) {
                            driver_sick::ScanOrder::Duplicate => out.duplicates += 1,
                            // No device in the recordings restarted: the clock check must not
                            // invent one.
                            driver_sick::ScanOrder::Restart => {
                                panic!("{name}: scan {} read as a device restart", out.scans.len())
                            }
                            _ => {}
                        }
                        out.scans.push(*s);
                    }
                }
                // A capture that starts mid-stream begins with the tail of a frame.
                Err(FrameIssue::Garbage { offset: 0, .. }) if cap.mid_stream[seg.flow] => {}
                Err(i) => out.issues.push(i),
            }
        }
    }
    for d in &mut decoders {
        d.finish();
        while let Some(item) = d.next_frame() {
            if let Err(i) = item {
                out.issues.push(i);
            }
        }
    }
    assert!(
        out.issues.is_empty(),
        "{name}: every checksum valid, no damage: {:?}",
        out.issues
    );
    Some(out)
}

#[test]
fn lms111_has_175_scans_three_of_them_duplicates() {
    let Some(d) = decode("sick_scan_xd__20210302_lms111.pcapng.json") else {
        return;
    };
    assert_eq!(d.telegrams, 277);
    assert_eq!(d.scans.len(), 175);
    assert_eq!(d.duplicates, 3);
    let s = &d.scans[0];
    assert_eq!(
        (s.version, s.serial, s.device_status),
        (1, 18_090_362, [1, 0])
    );
    assert_eq!((s.scan_frequency, s.measurement_frequency), (5000, 360));
    assert_eq!(s.channels_16bit.len(), 1);
    assert_eq!(s.channels_16bit[0].values.len(), 541);
    assert_eq!(s.channels_16bit[0].start_angle, -450_000);
    assert_eq!(s.timestamp.map(|t| t.year), Some(1970));
}

#[test]
fn lms511_is_version_0_with_8_bit_rssi() {
    let Some(d) = decode("sick_scan_xd__20210302_lms511.pcapng.json") else {
        return;
    };
    assert_eq!(d.scans.len(), 174);
    let s = &d.scans[0];
    assert_eq!(
        (s.version, s.serial, s.scan_frequency),
        (0, 18_110_550, 2500)
    );
    assert_eq!(s.channels_16bit[0].values.len(), 1141);
    assert_eq!(s.channels_8bit.len(), 1);
    assert_eq!(s.channels_8bit[0].content.label(), "RSSI1");
}

#[test]
fn tim781s_has_16_bit_rssi() {
    let Some(d) = decode("sick_scan_xd__20210125-tim781s-scandata.pcapng.json") else {
        return;
    };
    assert_eq!(d.scans.len(), 140);
    let s = &d.scans[0];
    assert_eq!(s.channels_16bit.len(), 2);
    assert_eq!(s.channels_16bit[1].content.label(), "RSSI1");
    assert_eq!(s.channels_16bit[0].values.len(), 811);
}

#[test]
fn mrs1104_layers_carry_their_angle() {
    let Some(d) = decode("sick_scan_xd__20210722_mrs1104.pcapng.json") else {
        return;
    };
    assert_eq!(d.scans.len(), 96);
    let mut layers: Vec<i16> = d.scans.iter().map(|s| s.layer_angle).collect();
    layers.sort();
    layers.dedup();
    assert_eq!(layers, [-500, -250, 0, 250]);
}

#[test]
fn tim7xx_pcapng_reassembles_766_scans() {
    let Some(d) = decode("sick_scan_xd__example_tim7xx.pcapng") else {
        return;
    };
    assert_eq!(d.scans.len(), 766);
    assert!(
        d.scans
            .iter()
            .all(|s| s.channels_16bit[0].values.len() == 811)
    );
    let Some(small) = decode("sick_scan_xd__test_tim7xx.pcapng") else {
        return;
    };
    assert_eq!(small.scans.len(), 16);
}

#[test]
fn mrs1000_cola_a_matches_the_upstream_test() {
    let Some(d) = decode("martinteuchler_LMS1xx__mrs1000_colaa_3echo.txt") else {
        return;
    };
    assert_eq!(d.scans.len(), 1);
    let s = &d.scans[0];
    assert_eq!(s.serial, 17_300_004);
    assert_eq!(s.scan_frequency, 5000);
    assert_eq!((s.channels_16bit.len(), s.channels_8bit.len()), (3, 3));
    assert_eq!(s.channels_16bit[0].values.len(), 1101);
    assert_eq!(s.channels_16bit[1].values[47], 2566);
    assert_eq!(s.channels_8bit[0].values[100], 232);
    assert_eq!(s.layer_angle, -500);
    assert_eq!(s.channels_16bit[0].start_angle, -475_000);
}

#[test]
fn synthetic_encoder_files_carry_the_encoder_positions() {
    for name in [
        "SYNTHETIC_lms111_encoder_colab.stream",
        "SYNTHETIC_lms111_encoder_colab.hex",
        "SYNTHETIC_lms111_encoder_colaa.stream",
    ] {
        let Some(d) = decode(name) else { return };
        assert_eq!(d.scans.len(), 5, "{name}");
        for (i, s) in d.scans.iter().enumerate() {
            assert_eq!(s.encoders.len(), 1);
            assert_eq!(
                s.encoders[0].position,
                0x12340 + 37 * i as u32,
                "{name} scan {i}"
            );
            assert_eq!(s.encoders[0].speed, 1000);
            assert_eq!(s.channels_16bit[0].values.len(), 541);
        }
    }
}

#[test]
fn cola_a_and_cola_b_synthetic_files_decode_to_the_same_scans() {
    let (Some(a), Some(b)) = (
        decode("SYNTHETIC_lms111_encoder_colaa.stream"),
        decode("SYNTHETIC_lms111_encoder_colab.stream"),
    ) else {
        return;
    };
    assert_eq!(a.scans, b.scans);
}

#[test]
fn picoscan_compact_udp_rebuilds_96_telegrams() {
    let Some(d) = decode("sick_scan_xd__picoscan_compact_udp.json") else {
        return;
    };
    assert_eq!(d.compact, 96);
}
