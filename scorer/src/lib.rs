//! # scorer
//!
//! Sans-IO pile scoring: 3D assembly of tilting scan lines, the rolling registered cloud, ground plane,
//! pile detection, candidate attack poses with the quantities of Magnusson & Almqvist (IROS 2011),
//! ranking and hysteresis.
//!
//! Status: built in the scorer issue; this crate is the place it will live.
