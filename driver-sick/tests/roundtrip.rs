//! Property tests: any scan, request or answer encodes and decodes to itself in both dialects, and the
//! frame decoder gives the same frames whatever the chunking.

use driver_sick::frame::decode_all;
use driver_sick::{
    Answer, Channel, ChannelContent, Dialect, Encoder, FrameDecoder, Request, ScanData, Telegram,
};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f32> {
    prop_oneof![Just(1.0f32), Just(0.1f32), -1e6f32..1e6f32]
}

fn channel<T: std::fmt::Debug + Clone + 'static>(
    values: impl Strategy<Value = T> + 'static,
) -> impl Strategy<Value = Channel<T>> {
    (
        prop_oneof![
            (1u8..=5).prop_map(ChannelContent::Dist),
            (1u8..=5).prop_map(ChannelContent::Rssi),
            Just(ChannelContent::Other(b"ANGL1".to_vec()))
        ],
        finite(),
        finite(),
        any::<i32>(),
        any::<u16>(),
        proptest::collection::vec(values, 0..300),
    )
        .prop_map(
            |(content, scale, offset, start_angle, step, values)| Channel {
                content,
                scale,
                offset,
                start_angle,
                step,
                values,
            },
        )
}

fn scan() -> impl Strategy<Value = ScanData> {
    (
        (
            any::<u16>(),
            any::<u16>(),
            any::<u32>(),
            any::<[u8; 2]>(),
            any::<u16>(),
            any::<u16>(),
        ),
        (
            any::<u32>(),
            any::<u32>(),
            any::<i16>(),
            any::<u32>(),
            any::<u32>(),
        ),
        proptest::collection::vec((any::<u32>(), any::<u16>()), 0..3),
        proptest::collection::vec(channel(any::<u16>()), 0..4),
        proptest::collection::vec(channel(any::<u8>()), 0..3),
        (proptest::option::of("[ -~]{0,20}"), any::<bool>()),
    )
        .prop_map(|(a, b, enc, c16, c8, (name, event))| ScanData {
            version: a.0,
            device_number: a.1,
            serial: a.2,
            device_status: a.3,
            telegram_counter: a.4,
            scan_counter: a.5,
            time_since_startup_us: b.0,
            time_of_transmission_us: b.1,
            layer_angle: b.2,
            scan_frequency: b.3,
            measurement_frequency: b.4,
            encoders: enc
                .into_iter()
                .map(|(position, speed)| Encoder { position, speed })
                .collect(),
            channels_16bit: c16,
            channels_8bit: c8,
            device_name: name.map(String::into_bytes),
            event_flag_present: event,
            ..ScanData::default()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn scans_round_trip_in_both_dialects(s in scan(), chunk in 1usize..64) {
        for dialect in [Dialect::A, Dialect::B] {
            let wire = Telegram::scan_event(dialect, s.clone()).encode();
            let mut d = FrameDecoder::new();
            let mut frames = Vec::new();
            for c in wire.chunks(chunk) {
                d.push(c);
                while let Some(item) = d.next_frame() {
                    frames.push(item.expect("no damage"));
                }
            }
            d.finish();
            while let Some(item) = d.next_frame() {
                frames.push(item.expect("no damage"));
            }
            prop_assert_eq!(frames.len(), 1);
            let t = Telegram::decode(&frames[0]).expect("decodes");
            prop_assert_eq!(t.scan(), Some(&s));
        }
    }

    #[test]
    fn requests_round_trip(level in any::<u8>(), hash in any::<u32>(), freq in any::<u32>(), start in any::<i32>(), on in any::<bool>()) {
        let reqs = [
            Request::SetAccessMode { level, password_hash: hash },
            Request::SetScanConfig(driver_sick::ScanConfig {
                frequency: freq,
                sectors: vec![driver_sick::Sector { resolution: 5000, start, stop: start / 2 }],
            }),
            Request::Subscribe { event: "LMDscandata".into(), on },
            Request::Read("SCdevicestate".into()),
            Request::WriteScanDataConfig(driver_sick::ScanDataConfig {
                encoder: [u8::from(on), 0],
                output_interval: level.into(),
                ..Default::default()
            }),
        ];
        for r in reqs {
            for dialect in [Dialect::A, Dialect::B] {
                let t = Telegram::request(dialect, r.clone());
                let frames = decode_all(&t.encode());
                let back = Telegram::decode(frames[0].as_ref().expect("frame")).expect("decodes");
                prop_assert_eq!(back, t);
            }
        }
    }

    #[test]
    fn answers_round_trip(code in any::<u16>(), status in 0u8..6, serial in "[ -~]{0,30}") {
        let answers = [
            Answer::Error { code },
            Answer::SerialNumber(serial.clone().into_bytes()),
            Answer::DeviceIdent { name: serial.into_bytes(), version: b"V1 2".to_vec() },
            Answer::SetScanConfig { status, config: driver_sick::ScanConfig { frequency: 2500, sectors: vec![] } },
            Answer::Run { ok: status > 2 },
        ];
        for a in answers {
            for dialect in [Dialect::A, Dialect::B] {
                let t = Telegram::answer(dialect, a.clone());
                let frames = decode_all(&t.encode());
                let back = Telegram::decode(frames[0].as_ref().expect("frame")).expect("decodes");
                prop_assert_eq!(back, t);
            }
        }
    }
}
