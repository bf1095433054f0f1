//! # scorer
//!
//! Sans-IO pile scoring: 3D assembly of tilting scan lines, the rolling registered cloud, ground plane,
//! pile detection, candidate attack poses with the quantities of Magnusson & Almqvist (IROS 2011),
//! ranking and hysteresis.

pub mod cloud;
pub mod cluster;
pub mod eigen;
pub mod features;
pub mod frame;
pub mod geometry;
pub mod ground;
pub mod hysteresis;
pub mod incremental;
mod near;
pub mod parallel;
pub mod params;
pub mod pipeline;
pub mod polygon;
pub mod pose_gate;
pub mod pose_smoothing;
pub mod quantities;
pub mod ramp;
pub mod ranking;
pub mod registration;
pub mod report;
pub mod repose;
pub mod rng;
pub mod smoothing;
pub mod surface;
