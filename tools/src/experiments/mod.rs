//! The paper's experiments (section IV) and ours, for `pile-eval`: every scan runs through the
//! daemon's own code ([`chain`]).
//!
//! - [`edge`]: the fixed edge points of the twin-cone pile;
//! - [`consistency`]: Table I (distance, view angle, sweep speed, noise);
//! - [`profile`]: Figs. 5 and 6 as SVG and CSV;
//! - [`regret`]: which measure really picks the best attack (the true surface is known);
//! - [`robustness`]: what imperfect vehicle poses cost on the approach;
//! - [`beams`]: what real beams (noise, dropouts, dust, mixed pixels) cost on the approach;
//! - [`timing`]: time per pose and per stage, beside the paper's.

pub mod beams;
pub mod cells;
pub mod chain;
pub mod consistency;
pub mod edge;
pub mod plot;
pub mod profile;
pub mod regret;
pub mod robustness;
pub mod timing;
pub mod trust;
