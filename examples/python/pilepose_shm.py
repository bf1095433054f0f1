"""pilepose's iceoryx2 payloads for Python (ctypes), generated from the `shm-types` crate.

Do not edit: a test compares this file with what the crate writes. After a layout change run
    cargo run -q -p shm-types --example python-module > examples/python/pilepose_shm.py
Every field's unit and frame are documented in shm-types/src/lib.rs.
"""

import ctypes


class ScanLineHeader(ctypes.Structure):
    """`pilepose::ScanLineHeader.v1`: 112 bytes."""

    _fields_ = [
        ("first_beam_ns", ctypes.c_uint64),
        ("beam_interval_ns", ctypes.c_double),
        ("received_ns", ctypes.c_uint64),
        ("published_ns", ctypes.c_uint64),
        ("device_start_us", ctypes.c_uint64),
        ("device_transmit_us", ctypes.c_uint64),
        ("sweep_id", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("serial", ctypes.c_uint32),
        ("scan_counter", ctypes.c_uint16),
        ("telegram_counter", ctypes.c_uint16),
        ("start_angle_rad", ctypes.c_float),
        ("step_rad", ctypes.c_float),
        ("beam_count", ctypes.c_uint32),
        ("echo_count", ctypes.c_uint32),
        ("tilt_first_rad", ctypes.c_float),
        ("tilt_last_rad", ctypes.c_float),
        ("scans_lost_before", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("scan_frequency_hz", ctypes.c_float),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::ScanLineHeader.v1"


class Beam(ctypes.Structure):
    """`pilepose::Beam.v1`: 12 bytes."""

    _fields_ = [
        ("range_m", ctypes.c_float),
        ("tilt_rad", ctypes.c_float),
        ("rssi", ctypes.c_uint16),
        ("echo", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::Beam.v1"


class TiltSample(ctypes.Structure):
    """`pilepose::TiltSample.v1`: 48 bytes."""

    _fields_ = [
        ("received_ns", ctypes.c_uint64),
        ("device_us", ctypes.c_uint64),
        ("angle_rad", ctypes.c_double),
        ("rate_rad_s", ctypes.c_double),
        ("ticks", ctypes.c_uint32),
        ("source", ctypes.c_uint32),
        ("sweep_id", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::TiltSample.v1"


class VehiclePose(ctypes.Structure):
    """`pilepose::VehiclePose.v1`: 72 bytes."""

    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("position", ctypes.c_double * 3),
        ("orientation", ctypes.c_double * 4),
        ("position_sigma_m", ctypes.c_float),
        ("flags", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::VehiclePose.v1"


class AttackCandidate(ctypes.Structure):
    """`pilepose::AttackCandidate.v2`: 80 bytes."""

    _fields_ = [
        ("position", ctypes.c_double * 3),
        ("heading_rad", ctypes.c_double),
        ("score", ctypes.c_float),
        ("volume_m3", ctypes.c_float),
        ("quantities", ctypes.c_float * 8),
        ("coverage", ctypes.c_float),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::AttackCandidate.v2"


class AttackCandidates(ctypes.Structure):
    """`pilepose::AttackCandidates.v5`: 1544 bytes."""

    _fields_ = [
        ("sweep_id", ctypes.c_uint64),
        ("sweep_start_ns", ctypes.c_uint64),
        ("sweep_end_ns", ctypes.c_uint64),
        ("last_line_ns", ctypes.c_uint64),
        ("published_ns", ctypes.c_uint64),
        ("ground_normal", ctypes.c_double * 3),
        ("ground_offset", ctypes.c_double),
        ("cloud_evictions", ctypes.c_uint64),
        ("sweeps_scored", ctypes.c_uint64),
        ("lines_missed", ctypes.c_uint64),
        ("cloud_origin", ctypes.c_double * 3),
        ("cloud_rebases", ctypes.c_uint64),
        ("cloud_out_of_range", ctypes.c_uint64),
        ("mixed_pixels", ctypes.c_uint64),
        ("poses_accepted", ctypes.c_uint64),
        ("poses_rejected_content", ctypes.c_uint64),
        ("poses_rejected_stamp", ctypes.c_uint64),
        ("registration_translation", ctypes.c_double * 3),
        ("registration_yaw_rad", ctypes.c_double),
        ("registration_chunks", ctypes.c_uint64),
        ("registration_held_chunks", ctypes.c_uint64),
        ("pile_volume_m3", ctypes.c_float),
        ("lines", ctypes.c_uint32),
        ("cloud_points", ctypes.c_uint32),
        ("pile_points", ctypes.c_uint32),
        ("ground_points", ctypes.c_uint32),
        ("piles", ctypes.c_uint32),
        ("count", ctypes.c_uint32),
        ("chosen", ctypes.c_int32),
        ("chosen_track", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("method", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("candidates", AttackCandidate * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::AttackCandidates.v5"


class DaemonStatus(ctypes.Structure):
    """`pilepose::DaemonStatus.v5`: 408 bytes."""

    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("connects", ctypes.c_uint64),
        ("reconnects", ctypes.c_uint64),
        ("frames", ctypes.c_uint64),
        ("checksum_errors", ctypes.c_uint64),
        ("resyncs", ctypes.c_uint64),
        ("scans", ctypes.c_uint64),
        ("scans_lost", ctypes.c_uint64),
        ("duplicates", ctypes.c_uint64),
        ("watchdog_trips", ctypes.c_uint64),
        ("lines_published", ctypes.c_uint64),
        ("lines_dropped", ctypes.c_uint64),
        ("sweep_id", ctypes.c_uint64),
        ("sweeps_scored", ctypes.c_uint64),
        ("cloud_evictions", ctypes.c_uint64),
        ("cloud_points", ctypes.c_uint64),
        ("cloud_rebases", ctypes.c_uint64),
        ("cloud_out_of_range", ctypes.c_uint64),
        ("mixed_pixels", ctypes.c_uint64),
        ("poses_accepted", ctypes.c_uint64),
        ("poses_rejected_content", ctypes.c_uint64),
        ("poses_rejected_stamp", ctypes.c_uint64),
        ("device_restarts", ctypes.c_uint64),
        ("disconnects", ctypes.c_uint64),
        ("connect_failures", ctypes.c_uint64),
        ("device_errors", ctypes.c_uint64),
        ("tilt_datagrams", ctypes.c_uint64),
        ("tilt_foreign", ctypes.c_uint64),
        ("tilt_bad", ctypes.c_uint64),
        ("scan_rate_hz", ctypes.c_float),
        ("state", ctypes.c_uint32),
        ("last_error_len", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("last_error", ctypes.c_uint8 * 160),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::DaemonStatus.v5"


class ScoredCloudHeader(ctypes.Structure):
    """`pilepose::ScoredCloudHeader.v1`: 56 bytes."""

    _fields_ = [
        ("sweep_id", ctypes.c_uint64),
        ("last_line_ns", ctypes.c_uint64),
        ("published_ns", ctypes.c_uint64),
        ("origin", ctypes.c_double * 3),
        ("count", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::ScoredCloudHeader.v1"


class ScoredPoint(ctypes.Structure):
    """`pilepose::ScoredPoint.v1`: 20 bytes."""

    _fields_ = [
        ("offset", ctypes.c_float * 3),
        ("cluster", ctypes.c_uint32),
        ("class", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as the Rust side declares it."""
        return "pilepose::ScoredPoint.v1"


# The layout as Rust has it: size, alignment and every field's offset.
LAYOUT = {
    "ScanLineHeader": (112, 8, {"first_beam_ns": 0, "beam_interval_ns": 8, "received_ns": 16, "published_ns": 24, "device_start_us": 32, "device_transmit_us": 40, "sweep_id": 48, "sequence": 56, "serial": 64, "scan_counter": 68, "telegram_counter": 70, "start_angle_rad": 72, "step_rad": 76, "beam_count": 80, "echo_count": 84, "tilt_first_rad": 88, "tilt_last_rad": 92, "scans_lost_before": 96, "flags": 100, "scan_frequency_hz": 104, "reserved": 108}),
    "Beam": (12, 4, {"range_m": 0, "tilt_rad": 4, "rssi": 8, "echo": 10, "reserved": 11}),
    "TiltSample": (48, 8, {"received_ns": 0, "device_us": 8, "angle_rad": 16, "rate_rad_s": 24, "ticks": 32, "source": 36, "sweep_id": 40}),
    "VehiclePose": (72, 8, {"stamp_ns": 0, "position": 8, "orientation": 32, "position_sigma_m": 64, "flags": 68}),
    "AttackCandidate": (80, 8, {"position": 0, "heading_rad": 24, "score": 32, "volume_m3": 36, "quantities": 40, "coverage": 72, "reserved": 76}),
    "AttackCandidates": (1544, 8, {"sweep_id": 0, "sweep_start_ns": 8, "sweep_end_ns": 16, "last_line_ns": 24, "published_ns": 32, "ground_normal": 40, "ground_offset": 64, "cloud_evictions": 72, "sweeps_scored": 80, "lines_missed": 88, "cloud_origin": 96, "cloud_rebases": 120, "cloud_out_of_range": 128, "mixed_pixels": 136, "poses_accepted": 144, "poses_rejected_content": 152, "poses_rejected_stamp": 160, "registration_translation": 168, "registration_yaw_rad": 192, "registration_chunks": 200, "registration_held_chunks": 208, "pile_volume_m3": 216, "lines": 220, "cloud_points": 224, "pile_points": 228, "ground_points": 232, "piles": 236, "count": 240, "chosen": 244, "chosen_track": 248, "flags": 252, "method": 256, "reserved": 260, "candidates": 264}),
    "DaemonStatus": (408, 8, {"stamp_ns": 0, "connects": 8, "reconnects": 16, "frames": 24, "checksum_errors": 32, "resyncs": 40, "scans": 48, "scans_lost": 56, "duplicates": 64, "watchdog_trips": 72, "lines_published": 80, "lines_dropped": 88, "sweep_id": 96, "sweeps_scored": 104, "cloud_evictions": 112, "cloud_points": 120, "cloud_rebases": 128, "cloud_out_of_range": 136, "mixed_pixels": 144, "poses_accepted": 152, "poses_rejected_content": 160, "poses_rejected_stamp": 168, "device_restarts": 176, "disconnects": 184, "connect_failures": 192, "device_errors": 200, "tilt_datagrams": 208, "tilt_foreign": 216, "tilt_bad": 224, "scan_rate_hz": 232, "state": 236, "last_error_len": 240, "reserved": 244, "last_error": 248}),
    "ScoredCloudHeader": (56, 8, {"sweep_id": 0, "last_line_ns": 8, "published_ns": 16, "origin": 24, "count": 48, "reserved": 52}),
    "ScoredPoint": (20, 4, {"offset": 0, "cluster": 12, "class": 16, "reserved": 17}),
}


class services:
    """Service names (under pilepose/v1/)."""

    SCAN_LINES = "pilepose/v1/lidar/scan-lines"
    TILT = "pilepose/v1/tilt/samples"
    VEHICLE_POSE = "pilepose/v1/vehicle/pose"
    CANDIDATES = "pilepose/v1/scorer/candidates"
    STATUS = "pilepose/v1/daemon/status"
    CLOUD = "pilepose/v1/scorer/cloud"


# What each service is opened with, so that whoever comes first creates it as the daemon
# would ([ipc] max-subscribers and subscriber-buffer at their defaults).
QOS = {
    services.SCAN_LINES: {"max_publishers": 2, "max_subscribers": 8, "history_size": 0, "subscriber_max_buffer_size": 64, "enable_safe_overflow": True},
    services.TILT: {"max_publishers": 2, "max_subscribers": 8, "history_size": 0, "subscriber_max_buffer_size": 1024, "enable_safe_overflow": True},
    services.VEHICLE_POSE: {"max_publishers": 2, "max_subscribers": 8, "history_size": 1, "subscriber_max_buffer_size": 128, "enable_safe_overflow": True},
    services.CANDIDATES: {"max_publishers": 2, "max_subscribers": 8, "history_size": 1, "subscriber_max_buffer_size": 8, "enable_safe_overflow": True},
    services.STATUS: {"max_publishers": 2, "max_subscribers": 8, "history_size": 1, "subscriber_max_buffer_size": 4, "enable_safe_overflow": True},
    services.CLOUD: {"max_publishers": 2, "max_subscribers": 8, "history_size": 1, "subscriber_max_buffer_size": 2, "enable_safe_overflow": True},
}

MAX_CANDIDATES = 16
QUANTITIES = 8
MAX_BEAMS_PER_LINE = 5705
ERROR_TEXT_LEN = 160
# The quantities in AttackCandidate.quantities, by index.
QUANTITY_NAMES = ["AC", "AC_discrete", "BC", "BS", "CC", "CS", "DC", "DS"]


class pose_flags:
    """VehiclePose.flags."""

    VALID = 1


class candidate_flags:
    """AttackCandidates.flags."""

    NO_SCORER = 1
    NO_PILE = 2
    HELD = 4
    NEW_CHOICE = 8
    STALE_POSE = 16
    NO_POSE = 32
    NO_GROUND = 64
    CUT = 128
    CHOSEN_GONE = 256
    REBASED = 512
    BAD_POSE = 1024
    REGISTRATION_HELD = 2048
    CHOSEN_UNSEEN = 4096


class line_flags:
    """ScanLineHeader.flags."""

    GAP_BEFORE = 1
    TILT_REVERSAL = 2
    TILT_EXTRAPOLATED = 4
    TILT_FIXED = 8
    SWEEP_START = 16
    AFTER_RECONNECT = 32
    DEVICE_RESTART = 64
    SWEEP_END = 128


class point_class:
    """ScoredPoint.class."""

    UNKNOWN = 0
    GROUND = 1
    PILE = 2
    WALL = 3
    FRAGMENT = 4
    RAMP = 5
    NO_CLUSTER = 4294967295


# DaemonStatus.state, by value.
DAEMON_STATES = {0: "starting", 1: "connecting", 2: "configuring", 3: "streaming", 4: "backoff", 5: "stopping"}

# AttackCandidates.method (what ranked the candidates), by value.
METHODS = {0: "A", 1: "A-discrete", 2: "B", 3: "C", 4: "D", 5: "F"}


def _check_layout() -> None:
    """Fails the import if ctypes lays a type out otherwise than Rust does."""
    for name, (size, align, offsets) in LAYOUT.items():
        cls = globals()[name]
        if ctypes.sizeof(cls) != size or ctypes.alignment(cls) != align:
            raise ImportError(
                f"{name}: ctypes gives {ctypes.sizeof(cls)} bytes aligned to {ctypes.alignment(cls)}, "
                f"Rust {size} aligned to {align}"
            )
        for field, offset in offsets.items():
            if getattr(cls, field).offset != offset:
                raise ImportError(
                    f"{name}.{field}: ctypes puts it at byte {getattr(cls, field).offset}, Rust at {offset}"
                )


_check_layout()
