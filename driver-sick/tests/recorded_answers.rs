//! The answers real devices sent in the shared recordings (`../shared/data/sick/*.pcapng.json`),
//! read by driver-sick alone: each typed answer reads as its type with the values the device sent,
//! and writes back to the bytes it came in. Without the recordings the tests say so and skip
//! (`PILEPOSE_REQUIRE_DATA=1` makes that a failure).

use driver_sick::frame::decode_all;
use driver_sick::{Answer, Body, CommandType, DeviceState, Telegram};
use std::path::PathBuf;

fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("PILEPOSE_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/sick")
        });
    if dir.join("INDEX.md").is_file() {
        return Some(dir);
    }
    assert!(
        std::env::var("PILEPOSE_REQUIRE_DATA").as_deref() != Ok("1"),
        "PILEPOSE_REQUIRE_DATA=1 but the shared recordings are not at {}",
        dir.display()
    );
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED {}: shared recordings not found at {} (set PILEPOSE_SHARED_DATA)",
        std::thread::current().name().unwrap_or("a test"),
        dir.display()
    );
    None
}

/// Every TCP payload of a `pcap_json_converter` file, in order, as one byte stream (both
/// directions: each segment here holds whole frames).
fn tcp_stream(file: &str) -> Option<Vec<u8>> {
    let text = std::fs::read_to_string(shared_data()?.join(file)).expect("read the recording");
    let mut out = Vec::new();
    for line in text.lines() {
        let Some(rest) = line.trim().strip_prefix("\"tcp.payload\": \"") else {
            continue;
        };
        let hex = rest.trim_end_matches(['"', ',']);
        out.extend(
            hex.split(':')
                .map(|b| u8::from_str_radix(b, 16).expect("hex byte")),
        );
    }
    Some(out)
}

/// The answers of a recording with the bytes each came in.
fn answers(file: &str) -> Option<Vec<(Answer, CommandType, Vec<u8>)>> {
    let bytes = tcp_stream(file)?;
    let mut out = Vec::new();
    for frame in decode_all(&bytes) {
        let frame = frame.expect("a recorded frame");
        let t = Telegram::decode(&frame).expect("a recorded telegram");
        if let Body::Answer(a) = &t.body {
            let at = frame.offset as usize;
            out.push((a.clone(), t.kind, bytes[at..at + frame.wire_len].to_vec()));
        }
    }
    Some(out)
}

const RECORDINGS: [&str; 4] = [
    "sick_scan_xd__20210302_lms111.pcapng.json",
    "sick_scan_xd__20210302_lms511.pcapng.json",
    "sick_scan_xd__20210125-tim781s-scandata.pcapng.json",
    "sick_scan_xd__20210722_mrs1104.pcapng.json",
];

#[test]
fn every_recorded_answer_writes_back_to_its_bytes() {
    for file in RECORDINGS {
        let Some(all) = answers(file) else { return };
        assert!(all.len() > 10, "{file}: {} answers", all.len());
        for (answer, kind, raw) in all {
            let t = Telegram::decode(&decode_all(&raw)[0].clone().unwrap()).unwrap();
            assert_eq!(t.encode(), raw, "{file}: {answer:?} ({kind:?})");
        }
    }
}

#[test]
fn the_lms111_start_up_answers_read_as_their_types() {
    let Some(all) = answers("sick_scan_xd__20210302_lms111.pcapng.json") else {
        return;
    };
    let typed = |want: &dyn Fn(&Answer) -> bool| all.iter().filter(|(a, ..)| want(a)).count();
    assert_eq!(
        typed(&|a| *a == Answer::AccessMode { granted: true }),
        1,
        "{all:?}"
    );
    assert_eq!(
        typed(&|a| *a == Answer::FirmwareVersion(b"V1.80.2  ".to_vec())),
        1
    );
    assert_eq!(typed(&|a| *a == Answer::DeviceState(DeviceState::Busy)), 1);
    // 111.0 hours, in tenths.
    assert_eq!(typed(&|a| *a == Answer::OperatingHours(1110)), 1);
    assert_eq!(typed(&|a| *a == Answer::PowerOnCount(63)), 1);
    assert_eq!(
        typed(&|a| *a == Answer::LocationName(b"not defined".to_vec())),
        1
    );
    // Read, written, read again: 0.5° from −44.9997° to 224.9997° (1/10000°).
    assert_eq!(
        typed(
            &|a| matches!(a, Answer::OutputRange(r) if r.sectors.len() == 1
            && r.sectors[0].resolution == 5000
            && r.sectors[0].start == -449_997
            && r.sectors[0].stop == 2_249_997)
        ),
        2
    );
    assert_eq!(typed(&|a| matches!(a, Answer::ScanDataConfig(_))), 1);
    assert_eq!(typed(&|a| *a == Answer::StartMeasurement { status: 0 }), 1);
    assert_eq!(typed(&|a| *a == Answer::Run { ok: true }), 1);
    let subscriptions = typed(&|a| matches!(a, Answer::EventSubscription { on: true, .. }));
    assert!(subscriptions >= 3, "{subscriptions}");
    let acks = typed(&|a| matches!(a, Answer::WriteAck(_)));
    assert!(
        acks >= 3,
        "EIHstCola, LMPoutputRange, LMDscandatacfg: {acks}"
    );
    // Nothing the driver types fell through to the raw answer.
    for (a, kind, _) in &all {
        if let Answer::Other { name, .. } = a {
            assert!(
                !matches!(
                    name.as_str(),
                    "SetAccessMode"
                        | "FirmwareVersion"
                        | "SCdevicestate"
                        | "ODoprh"
                        | "ODpwrc"
                        | "LocationName"
                        | "LMPoutputRange"
                        | "LMDscandatacfg"
                        | "LMCstartmeas"
                        | "Run"
                ),
                "{kind:?} {name} kept raw"
            );
        }
    }
}

#[test]
fn the_mrs1104_answers_its_ident_and_its_errors() {
    let Some(all) = answers("sick_scan_xd__20210722_mrs1104.pcapng.json") else {
        return;
    };
    assert!(all.iter().any(|(a, ..)| *a
        == Answer::DeviceIdent {
            name: b"MRS1xxxx".to_vec(),
            version: b"1.0.0.0R".to_vec()
        }));
    assert!(
        all.iter()
            .any(|(a, ..)| *a == Answer::SerialNumber(b"17100001".to_vec()))
    );
    let errors: Vec<u16> = all
        .iter()
        .filter_map(|(a, ..)| match a {
            Answer::Error { code } => Some(*code),
            _ => None,
        })
        .collect();
    assert_eq!(errors, [4, 15]);
    assert!(
        all.iter()
            .any(|(a, ..)| *a == Answer::StopMeasurement { status: 0 })
    );
}
