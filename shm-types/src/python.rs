//! The Python module a planner imports to speak to pilepose over iceoryx2's Python binding:
//! `ctypes` declarations of every payload, the service names, their QoS and the flag values,
//! written from [`layout`](crate::layout) and the constants themselves. The module checks at import
//! that `ctypes` lays each type out as Rust does (size and every offset), so a platform whose C
//! layout differs fails there, not in a misread field.

use crate::layout::Element;
use crate::open::{self, Qos};
use crate::*;
use std::fmt::Write;

/// Where the generated module lives in the repository, and the command that rewrites it.
pub const MODULE_PATH: &str = "examples/python/pilepose_shm.py";
/// The command that writes [`MODULE_PATH`].
pub const REGENERATE: &str =
    "cargo run -q -p shm-types --example python-module > examples/python/pilepose_shm.py";

fn ctype(f: &crate::layout::Field) -> String {
    let element = match f.element {
        Element::Prim(p) => p.ctype().to_owned(),
        Element::Struct(name) => name.to_owned(),
    };
    if f.len == 1 {
        element
    } else {
        format!("{element} * {}", f.len)
    }
}

fn constants(out: &mut String, class: &str, doc: &str, items: &[(&str, u64)]) {
    let _ = writeln!(out, "\n\nclass {class}:\n    \"\"\"{doc}\"\"\"\n");
    for (name, value) in items {
        let _ = writeln!(out, "    {name} = {value}");
    }
}

/// The module's text.
pub fn module() -> String {
    let types = layout::types();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\"\"\"pilepose's iceoryx2 payloads for Python (ctypes), generated from the `shm-types` crate.

Do not edit: a test compares this file with what the crate writes. After a layout change run
    {REGENERATE}
Every field's unit and frame are documented in shm-types/src/lib.rs.
\"\"\"

import ctypes"
    );
    for t in &types {
        let _ = writeln!(
            out,
            "\n\nclass {}(ctypes.Structure):\n    \"\"\"`{}`: {} bytes.\"\"\"\n\n    _fields_ = [",
            t.name, t.type_name, t.size
        );
        for f in &t.fields {
            let _ = writeln!(out, "        (\"{}\", {}),", f.name, ctype(f));
        }
        let _ = writeln!(
            out,
            "    ]\n\n    @staticmethod\n    def type_name() -> str:\n        \"\"\"The iceoryx2 type name, as the Rust side declares it.\"\"\"\n        return \"{}\"",
            t.type_name
        );
    }

    let _ = writeln!(
        out,
        "\n\n# The layout as Rust has it: size, alignment and every field's offset.\nLAYOUT = {{"
    );
    for t in &types {
        let _ = writeln!(
            out,
            "    \"{}\": ({}, {}, {{{}}}),",
            t.name,
            t.size,
            t.align,
            t.fields
                .iter()
                .map(|f| format!("\"{}\": {}", f.name, f.offset))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(out, "}}");

    let _ = writeln!(
        out,
        "\n\nclass services:\n    \"\"\"Service names (under pilepose/v1/).\"\"\"\n"
    );
    for (name, value) in [
        ("SCAN_LINES", services::SCAN_LINES),
        ("TILT", services::TILT),
        ("VEHICLE_POSE", services::VEHICLE_POSE),
        ("CANDIDATES", services::CANDIDATES),
        ("STATUS", services::STATUS),
        ("CLOUD", services::CLOUD),
    ] {
        let _ = writeln!(out, "    {name} = \"{value}\"");
    }

    let limits = open::Limits::default();
    let _ = writeln!(
        out,
        "\n\n# What each service is opened with, so that whoever comes first creates it as the daemon\n# would ([ipc] max-subscribers and subscriber-buffer at their defaults).\nQOS = {{"
    );
    let qos = |q: Qos| {
        format!(
            "{{\"max_publishers\": {}, \"max_subscribers\": {}, \"history_size\": {}, \"subscriber_max_buffer_size\": {}, \"enable_safe_overflow\": True}}",
            q.max_publishers,
            limits.max_subscribers,
            q.history_size,
            q.buffer(limits)
        )
    };
    for (name, q) in [
        ("SCAN_LINES", open::SCAN_LINES_QOS),
        ("TILT", open::TILT_QOS),
        ("VEHICLE_POSE", open::VEHICLE_POSE_QOS),
        ("CANDIDATES", open::CANDIDATES_QOS),
        ("STATUS", open::STATUS_QOS),
        ("CLOUD", open::CLOUD_QOS),
    ] {
        let _ = writeln!(out, "    services.{name}: {},", qos(q));
    }
    let _ = writeln!(out, "}}");

    let _ = writeln!(
        out,
        "\nMAX_CANDIDATES = {MAX_CANDIDATES}\nQUANTITIES = {QUANTITIES}\nMAX_BEAMS_PER_LINE = {MAX_BEAMS_PER_LINE}\nERROR_TEXT_LEN = {ERROR_TEXT_LEN}\n# The quantities in AttackCandidate.quantities, by index.\nQUANTITY_NAMES = [{}]",
        quantity::NAMES
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    );

    constants(
        &mut out,
        "pose_flags",
        "VehiclePose.flags.",
        &[("VALID", pose_flags::VALID.into())],
    );
    constants(
        &mut out,
        "candidate_flags",
        "AttackCandidates.flags.",
        &candidate_flags::ALL
            .iter()
            .map(|(bit, name)| (*name, u64::from(*bit)))
            .collect::<Vec<_>>(),
    );
    constants(
        &mut out,
        "line_flags",
        "ScanLineHeader.flags.",
        &[
            ("GAP_BEFORE", line_flags::GAP_BEFORE.into()),
            ("TILT_REVERSAL", line_flags::TILT_REVERSAL.into()),
            ("TILT_EXTRAPOLATED", line_flags::TILT_EXTRAPOLATED.into()),
            ("TILT_FIXED", line_flags::TILT_FIXED.into()),
            ("SWEEP_START", line_flags::SWEEP_START.into()),
            ("AFTER_RECONNECT", line_flags::AFTER_RECONNECT.into()),
            ("DEVICE_RESTART", line_flags::DEVICE_RESTART.into()),
            ("SWEEP_END", line_flags::SWEEP_END.into()),
        ],
    );
    constants(
        &mut out,
        "point_class",
        "ScoredPoint.class.",
        &[
            ("UNKNOWN", point_class::UNKNOWN.into()),
            ("GROUND", point_class::GROUND.into()),
            ("PILE", point_class::PILE.into()),
            ("WALL", point_class::WALL.into()),
            ("FRAGMENT", point_class::FRAGMENT.into()),
            ("RAMP", point_class::RAMP.into()),
            ("NO_CLUSTER", point_class::NO_CLUSTER.into()),
        ],
    );
    let named = |out: &mut String, var: &str, doc: &str, f: fn(u32) -> &'static str| {
        let entries: Vec<String> = (0..16)
            .map(|i| (i, f(i)))
            .take_while(|(_, n)| *n != "unknown")
            .map(|(i, n)| format!("{i}: \"{n}\""))
            .collect();
        let _ = writeln!(out, "\n# {doc}\n{var} = {{{}}}", entries.join(", "));
    };
    out.push('\n');
    named(
        &mut out,
        "DAEMON_STATES",
        "DaemonStatus.state, by value.",
        daemon_state::name,
    );
    named(
        &mut out,
        "METHODS",
        "AttackCandidates.method (what ranked the candidates), by value.",
        method::name,
    );

    let _ = writeln!(
        out,
        "

def _check_layout() -> None:
    \"\"\"Fails the import if ctypes lays a type out otherwise than Rust does.\"\"\"
    for name, (size, align, offsets) in LAYOUT.items():
        cls = globals()[name]
        if ctypes.sizeof(cls) != size or ctypes.alignment(cls) != align:
            raise ImportError(
                f\"{{name}}: ctypes gives {{ctypes.sizeof(cls)}} bytes aligned to {{ctypes.alignment(cls)}}, \"
                f\"Rust {{size}} aligned to {{align}}\"
            )
        for field, offset in offsets.items():
            if getattr(cls, field).offset != offset:
                raise ImportError(
                    f\"{{name}}.{{field}}: ctypes puts it at byte {{getattr(cls, field).offset}}, Rust at {{offset}}\"
                )


_check_layout()"
    );
    out
}
