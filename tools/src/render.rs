//! How telegram-dump shows a telegram: one JSON object per line, or readable text.

use driver_sick::scan::latin1;
use driver_sick::{
    Answer, Body, Channel, CompactImu, CompactTelegram, Request, ScanData, Telegram,
    set_scan_config_status_name, sopas_error_name,
};
use serde_json::{Map, Value, json};
use std::fmt::Write as _;

/// Where a telegram was found, for both renderings.
#[derive(Debug, Clone, Default)]
pub struct Meta {
    /// Stream byte offset of the frame.
    pub offset: u64,
    /// Capture (or receive) time, s.
    pub time_s: Option<f64>,
    /// Stream name, when a capture has several.
    pub flow: Option<String>,
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .fold(String::with_capacity(bytes.len() * 2), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

fn channel_json<T: Copy + Into<Value>>(c: &Channel<T>) -> Value {
    json!({
        "content": c.content.label(),
        "scale": c.scale,
        "offset": c.offset,
        "start_angle_deg": c.start_angle_deg(),
        "step_deg": c.step_deg(),
        "values": c.values.iter().map(|&v| v.into()).collect::<Vec<Value>>(),
    })
}

fn scan_json(o: &mut Map<String, Value>, s: &ScanData) {
    let mut put = |k: &str, v: Value| {
        o.insert(k.to_owned(), v);
    };
    put("version", json!(s.version));
    put("device_number", json!(s.device_number));
    put("serial", json!(s.serial));
    put("device_status", json!(s.device_status));
    put("telegram_counter", json!(s.telegram_counter));
    put("scan_counter", json!(s.scan_counter));
    put("time_since_startup_us", json!(s.time_since_startup_us));
    put("time_of_transmission_us", json!(s.time_of_transmission_us));
    put("input_status", json!(s.input_status));
    put("output_status", json!(s.output_status));
    put("layer_angle_deg", json!(f64::from(s.layer_angle) / 100.0));
    put("scan_frequency_hz", json!(s.scan_frequency_hz()));
    put("measurement_frequency_hz", json!(s.shot_rate_hz()));
    put(
        "encoders",
        Value::Array(
            s.encoders
                .iter()
                .map(|e| json!({"position": e.position, "speed": e.speed}))
                .collect(),
        ),
    );
    put(
        "channels_16bit",
        Value::Array(s.channels_16bit.iter().map(channel_json).collect()),
    );
    put(
        "channels_8bit",
        Value::Array(s.channels_8bit.iter().map(channel_json).collect()),
    );
    put(
        "position",
        s.position.map_or(Value::Null, |p| {
            json!({"x": p.xyz[0], "y": p.xyz[1], "z": p.xyz[2], "rot_x": p.rotation[0], "rot_y": p.rotation[1],
                   "rot_z": p.rotation[2], "rotation_type": p.rotation_type, "transmit_name": p.transmit_name})
        }),
    );
    put(
        "device_name",
        s.device_name
            .as_deref()
            .map_or(Value::Null, |n| json!(latin1(n))),
    );
    put(
        "comment",
        s.comment
            .as_deref()
            .map_or(Value::Null, |n| json!(latin1(n))),
    );
    put(
        "timestamp",
        s.timestamp.map_or(Value::Null, |t| {
            json!({"year": t.year, "month": t.month, "day": t.day, "hour": t.hour, "minute": t.minute,
                   "second": t.second, "microsecond": t.microsecond,
                   "iso": format!("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:06}", t.year, t.month, t.day, t.hour, t.minute, t.second, t.microsecond)})
        }),
    );
    put(
        "event",
        s.event.as_ref().map_or(Value::Null, |e| {
            json!({"type": latin1(&e.kind), "encoder_position": e.encoder_position, "time_us": e.time_us,
                   "angle_deg": f64::from(e.angle) / 10_000.0})
        }),
    );
}

fn sectors_json(sectors: &[driver_sick::Sector]) -> Value {
    Value::Array(
        sectors
            .iter()
            .map(|s| {
                json!({"resolution_deg": f64::from(s.resolution) / 10_000.0, "start_deg": f64::from(s.start) / 10_000.0,
                       "stop_deg": f64::from(s.stop) / 10_000.0})
            })
            .collect(),
    )
}

fn scan_data_config_json(c: &driver_sick::ScanDataConfig) -> Value {
    json!({"data_channel": c.data_channel, "remission": c.remission, "resolution": c.resolution, "unit": c.unit,
           "encoder": c.encoder, "position": c.position, "device_name": c.device_name, "comment": c.comment,
           "time": c.time, "output_interval": c.output_interval})
}

fn answer_json(o: &mut Map<String, Value>, a: &Answer) {
    let mut put = |k: &str, v: Value| {
        o.insert(k.to_owned(), v);
    };
    match a {
        Answer::AccessMode { granted } => put("granted", json!(granted)),
        Answer::DeviceIdent { name, version } => {
            put("device_name", json!(latin1(name)));
            put("device_version", json!(latin1(version)));
        }
        Answer::FirmwareVersion(s) | Answer::SerialNumber(s) | Answer::LocationName(s) => {
            put("value", json!(latin1(s)))
        }
        Answer::DeviceState(s) => {
            put("state", json!(s.code()));
            put("state_name", json!(format!("{s:?}").to_lowercase()));
        }
        Answer::LmsStatus(s) => {
            put("status", json!(s.status));
            put(
                "temperature_out_of_range",
                json!(s.temperature_out_of_range),
            );
            put("time", json!(latin1(&s.time)));
            put("date", json!(latin1(&s.date)));
            put("leds", json!(s.leds));
        }
        Answer::OperatingHours(v) => put("operating_hours", json!(f64::from(*v) / 10.0)),
        Answer::PowerOnCount(v) => put("power_on_count", json!(v)),
        Answer::ScanConfig(c) => {
            put("scan_frequency_hz", json!(f64::from(c.frequency) / 100.0));
            put("sectors", sectors_json(&c.sectors));
        }
        Answer::SetScanConfig { status, config } => {
            put("status", json!(status));
            put("status_name", json!(set_scan_config_status_name(*status)));
            put(
                "scan_frequency_hz",
                json!(f64::from(config.frequency) / 100.0),
            );
            put("sectors", sectors_json(&config.sectors));
        }
        Answer::ScanDataConfig(c) => put("config", scan_data_config_json(c)),
        Answer::OutputRange(r) => put("sectors", sectors_json(&r.sectors)),
        Answer::StartMeasurement { status } | Answer::StopMeasurement { status } => {
            put("status", json!(status))
        }
        Answer::Run { ok } => put("ok", json!(ok)),
        Answer::EventSubscription { on, .. } => put("subscribed", json!(on)),
        Answer::WriteAck(_) => {}
        Answer::Error { code } => {
            put("error_code", json!(code));
            put("error_name", json!(sopas_error_name(*code)));
        }
        Answer::Other { args, .. } => put("args_hex", json!(hex(args))),
    }
}

fn request_json(o: &mut Map<String, Value>, r: &Request) {
    let mut put = |k: &str, v: Value| {
        o.insert(k.to_owned(), v);
    };
    match r {
        Request::SetAccessMode {
            level,
            password_hash,
        } => {
            put("user_level", json!(level));
            put("password_hash", json!(format!("{password_hash:08X}")));
        }
        Request::SetScanConfig(c) => {
            put("scan_frequency_hz", json!(f64::from(c.frequency) / 100.0));
            put("sectors", sectors_json(&c.sectors));
        }
        Request::WriteScanDataConfig(c) => put("config", scan_data_config_json(c)),
        Request::WriteOutputRange(r) => put("sectors", sectors_json(&r.sectors)),
        Request::WriteEchoFilter(v)
        | Request::WriteEncoderSetting(v)
        | Request::WriteIncrementSource(v) => put("value", json!(v)),
        Request::WriteEncoderResolution(v) => put("value", json!(v)),
        Request::Subscribe { on, .. } => put("subscribe", json!(on)),
        Request::Other { args, .. } => put("args_hex", json!(hex(args))),
        Request::Read(_) | Request::StartMeasurement | Request::StopMeasurement | Request::Run => {}
    }
}

fn base(o: &mut Map<String, Value>, meta: &Meta) {
    o.insert("offset".into(), json!(meta.offset));
    if let Some(t) = meta.time_s {
        o.insert("time_s".into(), json!(t));
    }
    if let Some(f) = &meta.flow {
        o.insert("flow".into(), json!(f));
    }
}

/// One JSON object for a CoLa telegram.
pub fn telegram_json(t: &Telegram, meta: &Meta) -> Value {
    let mut o = Map::new();
    o.insert("dialect".into(), json!(t.dialect.label()));
    o.insert("type".into(), json!(t.kind.to_string()));
    o.insert(
        "command".into(),
        if t.name.is_empty() {
            Value::Null
        } else {
            json!(t.name)
        },
    );
    o.insert("direction".into(), json!(t.direction().label()));
    base(&mut o, meta);
    match &t.body {
        Body::Scan(s) => scan_json(&mut o, s),
        Body::Answer(a) => answer_json(&mut o, a),
        Body::Request(r) => request_json(&mut o, r),
    }
    Value::Object(o)
}

/// One JSON object for a compact telegram.
pub fn compact_json(t: &CompactTelegram, meta: &Meta) -> Value {
    let mut o = Map::new();
    o.insert("dialect".into(), json!("compact"));
    o.insert("type".into(), json!("compact"));
    o.insert(
        "command".into(),
        // IMU telegrams (command id 2) are `CompactImu`s: see `compact_imu_json`.
        json!(if t.command_id == 1 { "scan" } else { "other" }),
    );
    o.insert("direction".into(), json!("event"));
    base(&mut o, meta);
    o.insert("command_id".into(), json!(t.command_id));
    o.insert("telegram_counter".into(), json!(t.telegram_counter));
    o.insert(
        "timestamp_transmit_us".into(),
        json!(t.timestamp_transmit_us),
    );
    o.insert("version".into(), json!(t.version));
    let modules = t
        .modules
        .iter()
        .map(|m| {
            json!({
                "segment_counter": m.segment_counter, "frame_number": m.frame_number, "sender_id": m.sender_id,
                "beam_count": m.beam_count, "echo_count": m.echo_count, "distance_scale": m.distance_scale,
                "availability": m.availability,
                "layers": m.layers.iter().map(|l| json!({
                    "phi_rad": l.phi, "theta_start_rad": l.theta_start, "theta_stop_rad": l.theta_stop,
                    "timestamp_start_us": l.timestamp_start_us, "timestamp_stop_us": l.timestamp_stop_us,
                    "distances_mm": l.distances, "rssi": l.rssi, "theta_rad": l.theta, "properties": l.properties,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    o.insert("modules".into(), Value::Array(modules));
    Value::Object(o)
}

/// One JSON object for a compact IMU telegram (command id 2).
pub fn compact_imu_json(i: &CompactImu, meta: &Meta) -> Value {
    let mut o = Map::new();
    o.insert("dialect".into(), json!("compact"));
    o.insert("type".into(), json!("compact"));
    o.insert("command".into(), json!("imu"));
    o.insert("direction".into(), json!("event"));
    base(&mut o, meta);
    o.insert(
        "command_id".into(),
        json!(driver_sick::compact_imu::COMPACT_IMU_COMMAND),
    );
    o.insert("version".into(), json!(i.version));
    o.insert("acceleration_mps2".into(), json!(i.acceleration));
    o.insert("angular_rate_radps".into(), json!(i.angular_rate));
    o.insert("orientation_wxyz".into(), json!(i.orientation_wxyz));
    o.insert(
        "timestamp_transmit_us".into(),
        json!(i.timestamp_transmit_us),
    );
    Value::Object(o)
}

fn preview<T: std::fmt::Display>(values: &[T]) -> String {
    let mut s = values
        .iter()
        .take(8)
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    if values.len() > 8 {
        s.push_str(" …");
    }
    s
}

fn channel_text<T: Copy + std::fmt::Display + Ord>(out: &mut String, bits: u8, c: &Channel<T>) {
    let min = c.values.iter().min();
    let max = c.values.iter().max();
    let range = match (min, max) {
        (Some(a), Some(b)) => format!("{a}..{b}"),
        _ => "-".into(),
    };
    let _ = writeln!(
        out,
        "    {:<6}{bits:>2}-bit {:>5} values  start {:>9.4}°  step {:.4}°  scale {} offset {}  range {range}  [{}]",
        c.content.label(),
        c.values.len(),
        c.start_angle_deg(),
        c.step_deg(),
        c.scale,
        c.offset,
        preview(&c.values)
    );
}

/// Readable text for a CoLa telegram: one line, plus an indented block for a scan.
pub fn telegram_text(t: &Telegram, meta: &Meta) -> String {
    let mut out = String::new();
    let time = meta
        .time_s
        .map(|t| format!(" t={t:.6}s"))
        .unwrap_or_default();
    let flow = meta
        .flow
        .as_ref()
        .map(|f| format!(" [{f}]"))
        .unwrap_or_default();
    let _ = write!(
        out,
        "@{:<9} {} {} {}{time}{flow}",
        meta.offset,
        t.dialect.label(),
        t.kind,
        t.name
    );
    match &t.body {
        Body::Scan(s) => {
            let _ = writeln!(
                out,
                "  scan {} tel {} {:.2} Hz {} beams {} echo(es)",
                s.scan_counter,
                s.telegram_counter,
                s.scan_frequency_hz(),
                s.beam_count(),
                s.echo_count()
            );
            let _ = writeln!(
                out,
                "    device serial {} v{} dev#{} status {:02x} {:02x}  inputs {:02x} {:02x}  outputs {:02x} {:02x}",
                s.serial,
                s.version,
                s.device_number,
                s.device_status[0],
                s.device_status[1],
                s.input_status[0],
                s.input_status[1],
                s.output_status[0],
                s.output_status[1]
            );
            let _ = writeln!(
                out,
                "    timing start {} µs  transmit +{} µs  shots {} Hz  layer {:.2}°",
                s.time_since_startup_us,
                s.time_of_transmission_us
                    .wrapping_sub(s.time_since_startup_us),
                s.shot_rate_hz(),
                f64::from(s.layer_angle) / 100.0
            );
            for (i, e) in s.encoders.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "    encoder #{i} position {} speed {}",
                    e.position, e.speed
                );
            }
            for c in &s.channels_16bit {
                channel_text(&mut out, 16, c);
            }
            for c in &s.channels_8bit {
                channel_text(&mut out, 8, c);
            }
            if let Some(n) = &s.device_name {
                let _ = writeln!(out, "    name   {:?}", latin1(n));
            }
            if let Some(c) = &s.comment {
                let _ = writeln!(out, "    comment {:?}", latin1(c));
            }
            if let Some(p) = &s.position {
                let _ = writeln!(
                    out,
                    "    position {:?} rotation {:?} type {}",
                    p.xyz, p.rotation, p.rotation_type
                );
            }
            if let Some(ts) = &s.timestamp {
                let _ = writeln!(
                    out,
                    "    clock  {:04}-{:02}-{:02} {:02}:{:02}:{:02}.{:06}",
                    ts.year, ts.month, ts.day, ts.hour, ts.minute, ts.second, ts.microsecond
                );
            }
            if let Some(e) = &s.event {
                let _ = writeln!(
                    out,
                    "    event  {} encoder {} at {} µs angle {:.4}°",
                    latin1(&e.kind),
                    e.encoder_position,
                    e.time_us,
                    f64::from(e.angle) / 10_000.0
                );
            }
            out.pop();
        }
        Body::Answer(a) => {
            let detail = telegram_json(t, meta);
            let _ = write!(out, "  {}", details(&detail));
            if let Answer::Error { code } = a {
                let _ = write!(out, "  (error {code:#x} {})", sopas_error_name(*code));
            }
        }
        Body::Request(_) => {
            let detail = telegram_json(t, meta);
            let _ = write!(out, "  {}", details(&detail));
        }
    }
    out.trim_end().to_owned()
}

/// The fields a telegram has beyond the common ones, as `key=value`.
fn details(v: &Value) -> String {
    let skip = [
        "dialect",
        "type",
        "command",
        "direction",
        "offset",
        "time_s",
        "flow",
    ];
    let Some(o) = v.as_object() else {
        return String::new();
    };
    o.iter()
        .filter(|(k, _)| !skip.contains(&k.as_str()))
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Readable text for a compact telegram.
pub fn compact_text(t: &CompactTelegram, meta: &Meta) -> String {
    let mut out = format!("@{:<9} {t}", meta.offset);
    for m in &t.modules {
        let _ = write!(
            out,
            "\n    module segment {} frame {} layers {} beams {} echoes {}",
            m.segment_counter,
            m.frame_number,
            m.layers.len(),
            m.beam_count,
            m.echo_count
        );
        for l in &m.layers {
            let first = l.distances.first().map(|d| preview(d)).unwrap_or_default();
            let _ = write!(
                out,
                "\n      layer phi {:.4} rad theta {:.4}..{:.4} rad  [{first}]",
                l.phi, l.theta_start, l.theta_stop
            );
        }
    }
    out
}
