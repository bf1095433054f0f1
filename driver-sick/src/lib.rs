//! # driver-sick
//!
//! Everything pilepose knows about talking to SICK 2D lidars: LMS1xx, LMS5xx and TiM5xx/7xx over TCP in
//! CoLa A (ASCII) and CoLa B (binary), and picoScan/multiScan "compact" telegrams over UDP.
//!
//! The core is sans-IO and never panics on input:
//! - [`FrameDecoder`] turns arbitrary byte chunks into frames of all three framings, resyncing after
//!   damage without losing the good frames around it;
//! - [`Telegram::decode`] splits a frame into command type, name and typed arguments: one parser per
//!   telegram, driven by the counts inside, shared by both dialects through [`wire::ArgReader`];
//! - [`Telegram::encode`] writes every request (and answer, and scan) in either dialect;
//! - [`CompactTelegram::decode`] reads the compact UDP format's scans, [`CompactImu::decode`] its
//!   IMU telegrams, and [`CompactMessage::decode`] either;
//! - [`ScanTracker`] and [`ScanClock`] follow scan counters and map device µs to host time.
//!
//! The thin IO shell is [`session`]: a TCP session with dialect detection, login, configuration,
//! streaming, a watchdog and reconnection forever.
//!
//! ```
//! use driver_sick::{FrameDecoder, Telegram, Body, Dialect, Request};
//!
//! let wire = Telegram::request(Dialect::B, Request::Read("SCdevicestate".into())).encode();
//! let mut decoder = FrameDecoder::new();
//! for byte in &wire {
//!     decoder.push(std::slice::from_ref(byte)); // one byte at a time is fine
//! }
//! let frame = decoder.next_frame().expect("a frame").expect("no damage");
//! let telegram = Telegram::decode(&frame)?;
//! assert_eq!(telegram.name, "SCdevicestate");
//! assert!(matches!(telegram.body, Body::Request(Request::Read(_))));
//! # Ok::<(), driver_sick::TelegramError>(())
//! ```
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod answer;
pub mod clock;
pub mod command;
pub mod compact;
pub mod compact_imu;
pub mod config_types;
pub mod encoder_datagram;
pub mod frame;
pub mod fuzzing;
pub mod request;
pub mod scan;
pub mod session;
pub mod sopas_error;
pub mod telegram;
pub mod tracker;
pub mod wire;

pub use answer::{Answer, DeviceState, LmsStatus};
pub use clock::{ClockFit, ClockMapping, ScanClock, ScanTiming, TickUnwrapper};
pub use compact::{CompactEncodeError, CompactError, CompactLayer, CompactModule, CompactTelegram};
pub use compact_imu::{COMPACT_IMU_LEN, CompactImu, CompactMessage};
pub use config_types::{
    OutputRange, ScanConfig, ScanDataConfig, Sector, set_scan_config_status_name,
};
pub use encoder_datagram::{EncoderDatagram, EncoderDatagramError};
pub use frame::{Frame, FrameDecoder, FrameIssue, FrameStats, Framing};
pub use request::Request;
pub use scan::{Channel, ChannelContent, DeviceTime, Encoder, ScanData};
pub use sopas_error::sopas_error_name;
pub use telegram::{Body, CommandType, Dialect, Direction, Telegram, TelegramError};
pub use tracker::{ScanCounts, ScanOrder, ScanTracker};
