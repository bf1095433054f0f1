//! An MCAP recording → the scorer's events, in the order the daemon's scorer took them.
//!
//! The order: the scorer thread takes every vehicle pose that has arrived before each scan line
//! (`daemon::scoring`), so a line is taken after every pose stamped before the line was published.
//! Sorting lines by `published_ns` and poses by `stamp_ns` gives that order again, whatever order
//! the recorder happened to receive them in. A beam's pose is interpolated between the poses
//! around its time, and every beam fires before its line is published, so the poses a line
//! needs are all in before it.
//!
//! A message that does not decode is skipped and named ([`Recording::skipped`]); the rest of the
//! file is read. A file cut short (a recorder killed before it closed it) or damaged part-way
//! keeps every message before the damage ([`Recording::damaged`] says where). Only a file with
//! nothing of a recording in it is an error.

use crate::format::{self, topics};
use shm_types::{AttackCandidates, Beam, ScanLineHeader, VehiclePose};

/// What the scorer takes.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A vehicle pose, as published.
    Pose(VehiclePose),
    /// A scan line, as published.
    Line(ScanLineHeader, Vec<Beam>),
}

impl Event {
    /// Host CLOCK_MONOTONIC ns at which the scorer takes it (a line when it was published, a pose
    /// at its stamp): the replay's clock.
    pub fn at_ns(&self) -> u64 {
        match self {
            Event::Pose(p) => p.stamp_ns,
            Event::Line(h, _) => h.published_ns,
        }
    }
}

/// A message left out, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skipped {
    /// Its channel.
    pub topic: String,
    /// Its place among that channel's messages (0-based).
    pub index: usize,
    /// Its log time, Unix ns.
    pub log_time: u64,
    /// What was wrong.
    pub why: String,
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} message {} (log time {} ns): {}",
            self.topic, self.index, self.log_time, self.why
        )
    }
}

/// A recording, read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// Lines and poses, in the order the scorer takes them.
    pub events: Vec<Event>,
    /// The candidate sets the daemon published live, in sweep order.
    pub live: Vec<AttackCandidates>,
    /// The daemon's configuration (TOML), if the recorder was given it.
    pub config: Option<String>,
    /// Messages that did not decode.
    pub skipped: Vec<Skipped>,
    /// Where the file stopped being readable, when it did before its end (a recorder killed
    /// before it closed the file, a damaged chunk): everything before it is kept.
    pub damaged: Option<String>,
}

impl Recording {
    /// Scan lines in it.
    pub fn lines(&self) -> usize {
        self.events
            .iter()
            .filter(|e| matches!(e, Event::Line(..)))
            .count()
    }

    /// Vehicle poses in it.
    pub fn poses(&self) -> usize {
        self.events.len() - self.lines()
    }
}

/// Why a file is not a recording.
#[derive(Debug)]
pub enum ReadError {
    /// It is not MCAP, or its records are damaged past reading.
    Mcap(String),
    /// It is MCAP but has none of pilepose's raw channels (a file of some other tool, or one
    /// written before recording began).
    NoRawChannels,
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Mcap(e) => write!(f, "not a readable MCAP file: {e}"),
            ReadError::NoRawChannels => write!(
                f,
                "no {}* channels: not a pile-view recording",
                topics::PREFIX
            ),
        }
    }
}

impl std::error::Error for ReadError {}

fn read_one<T: shm_types::bytes::Plain>(b: &[u8]) -> Result<T, String> {
    let (v, rest) = shm_types::bytes::read::<T>(b).map_err(|e| e.to_string())?;
    if rest.is_empty() {
        Ok(v)
    } else {
        Err(format!("{} bytes too many", rest.len()))
    }
}

/// Reads a recording from the bytes of an MCAP file.
pub fn read(bytes: &[u8]) -> Result<Recording, ReadError> {
    let mut rec = Recording::default();
    let mut raw_channels = false;
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let options = mcap::read::Options::IgnoreEndMagic | mcap::read::Options::ValidateChunkCrcs;
    let stream = mcap::MessageStream::new_with_options(bytes, options)
        .map_err(|e| ReadError::Mcap(e.to_string()))?;
    for (read_messages, m) in stream.enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(e) if read_messages > 0 => {
                rec.damaged = Some(format!("after {read_messages} messages: {e}"));
                break;
            }
            Err(e) => return Err(ReadError::Mcap(e.to_string())),
        };
        let topic = m.channel.topic.as_str();
        if !topic.starts_with(topics::PREFIX) {
            continue;
        }
        raw_channels = true;
        let index = {
            let n = counts.entry(topic.to_owned()).or_default();
            *n += 1;
            *n - 1
        };
        let decoded: Result<(), String> = if m.channel.message_encoding != format::ENCODING {
            Err(format!(
                "message encoding {:?}, not {:?}",
                m.channel.message_encoding,
                format::ENCODING
            ))
        } else {
            match topic {
                topics::SCAN_LINES => format::read_scan_line(&m.data)
                    .map(|(h, b)| rec.events.push(Event::Line(h, b)))
                    .map_err(|e| e.to_string()),
                topics::VEHICLE_POSE => {
                    read_one::<VehiclePose>(&m.data).map(|p| rec.events.push(Event::Pose(p)))
                }
                topics::CANDIDATES => {
                    read_one::<AttackCandidates>(&m.data).map(|c| rec.live.push(c))
                }
                _ => Ok(()),
            }
        };
        if let Err(why) = decoded {
            rec.skipped.push(Skipped {
                topic: topic.to_owned(),
                index,
                log_time: m.log_time,
                why,
            });
        }
    }
    if !raw_channels {
        return Err(ReadError::NoRawChannels);
    }
    // The metadata record comes first; a damaged tail does not hide it.
    if let Ok(records) = mcap::read::LinearReader::new_with_options(bytes, options) {
        for r in records.map_while(Result::ok) {
            if let mcap::records::Record::Metadata(m) = r
                && m.name == format::METADATA
            {
                rec.config = m.metadata.get("config").cloned();
            }
        }
    }
    // Stable: a pose and a line at the same nanosecond keep the file's order.
    rec.events.sort_by_key(Event::at_ns);
    rec.live.sort_by_key(|c| c.sweep_id);
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// An MCAP file with these (topic, encoding, payload) messages, in order.
    fn mcap(messages: &[(&str, &str, Vec<u8>)]) -> Vec<u8> {
        let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
        let schema = w.add_schema("s", "pilepose-layout-json", b"{}").unwrap();
        let mut channels = BTreeMap::new();
        for (i, (topic, encoding, data)) in messages.iter().enumerate() {
            let id = *channels.entry((*topic, *encoding)).or_insert_with(|| {
                w.add_channel(schema, topic, encoding, &BTreeMap::new())
                    .unwrap()
            });
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: i as u32,
                log_time: 1_000 + i as u64,
                publish_time: 1_000 + i as u64,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    fn pose(stamp_ns: u64) -> Vec<u8> {
        shm_types::bytes::of(&VehiclePose {
            stamp_ns,
            orientation: [0.0, 0.0, 0.0, 1.0],
            flags: shm_types::pose_flags::VALID,
            ..Default::default()
        })
        .to_vec()
    }

    fn line(published_ns: u64, beams: usize) -> Vec<u8> {
        let h = ScanLineHeader {
            published_ns,
            beam_count: beams as u32,
            echo_count: 1,
            ..Default::default()
        };
        format::scan_line(&h, &vec![Beam::default(); beams])
    }

    #[test]
    fn events_come_in_the_scorers_order_and_bad_messages_are_named() {
        let enc = format::ENCODING;
        let mut damaged = line(7, 3);
        damaged.truncate(damaged.len() - 12);
        let file = mcap(&[
            (topics::SCAN_LINES, enc, line(50, 3)),
            (topics::VEHICLE_POSE, enc, pose(40)),
            (topics::VEHICLE_POSE, enc, pose(60)[..20].to_vec()),
            (topics::SCAN_LINES, enc, damaged),
            (topics::VEHICLE_POSE, "json", b"{}".to_vec()),
            (topics::VEHICLE_POSE, enc, pose(55)),
            ("/pilepose/cloud", "protobuf", vec![1, 2, 3]),
        ]);
        let rec = read(&file).unwrap();
        // The pose at 40 before the line published at 50, the pose at 55 after it.
        let order: Vec<u64> = rec.events.iter().map(Event::at_ns).collect();
        assert_eq!(order, [40, 50, 55]);
        assert_eq!((rec.lines(), rec.poses()), (1, 2));
        let named: Vec<(String, usize)> = rec
            .skipped
            .iter()
            .map(|s| (s.topic.clone(), s.index))
            .collect();
        assert_eq!(
            named,
            [
                (topics::VEHICLE_POSE.to_owned(), 1),
                (topics::SCAN_LINES.to_owned(), 1),
                (topics::VEHICLE_POSE.to_owned(), 2),
            ]
        );
        assert!(
            rec.skipped[0].why.contains("20 bytes"),
            "{}",
            rec.skipped[0]
        );
        assert!(
            rec.skipped[1].why.contains("counts 3 beams, 2 follow"),
            "{}",
            rec.skipped[1]
        );
        assert!(
            rec.skipped[2].why.contains("\"json\""),
            "{}",
            rec.skipped[2]
        );
    }

    #[test]
    fn a_file_without_raw_channels_or_not_mcap_is_refused() {
        let other = mcap(&[("/camera", "jpeg", vec![0xff, 0xd8])]);
        assert!(matches!(read(&other), Err(ReadError::NoRawChannels)));
        assert!(matches!(read(b"not an mcap file"), Err(ReadError::Mcap(_))));
    }

    #[test]
    fn a_file_cut_short_keeps_what_came_before_the_cut() {
        let messages: Vec<_> = (0..3000u64)
            .map(|i| (topics::VEHICLE_POSE, format::ENCODING, pose(i)))
            .collect();
        let whole = mcap(&messages);
        assert_eq!(read(&whole).unwrap().poses(), 3000);
        assert_eq!(read(&whole).unwrap().damaged, None);
        // A recorder killed half-way: no summary, no footer, a chunk cut in two.
        let cut = &whole[..whole.len() / 2];
        let rec = read(cut).unwrap();
        assert!(rec.poses() > 500 && rec.poses() < 3000, "{}", rec.poses());
        assert!(rec.damaged.is_some());
        let stamps: Vec<u64> = rec.events.iter().map(Event::at_ns).collect();
        assert_eq!(stamps, (0..rec.poses() as u64).collect::<Vec<_>>());
    }
}
