//! Frames for Foxglove: `world` (the site's, as the poses give it), `site` (a fixed point of the
//! world near the data), `vehicle`, `tilt_unit` and `lidar`.
//!
//! Why a `site` frame: GNSS poses put the world's origin thousands of kilometres away, and
//! Foxglove draws in f32, which at UTM-sized coordinates has half-metre steps. Every point and
//! marker is therefore given in `site`, a frame whose origin is the first place the data showed
//! (the first pose or cloud), with `world → site` published as a transform. The layout views
//! `site`; a user following `world` sees the same through the transform.

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use glam::{DQuat, DVec3, Vec3};
use scorer::geometry::{MountParams, Rigid, rpy_deg};

/// The frame names.
pub mod names {
    /// The localisation's frame.
    pub const WORLD: &str = "world";
    /// A fixed point of the world near the data; every point and marker is given in it.
    pub const SITE: &str = "site";
    /// The machine.
    pub const VEHICLE: &str = "vehicle";
    /// The tilt unit, turned by the tilt.
    pub const TILT_UNIT: &str = "tilt_unit";
    /// The lidar.
    pub const LIDAR: &str = "lidar";
}

/// Where the site frame sits in the world: fixed at the first place the data showed.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Site {
    origin: Option<DVec3>,
}

impl Site {
    /// Fixes the origin, if it is not yet (later calls change nothing).
    pub fn anchor(&mut self, p: DVec3) {
        if self.origin.is_none() && p.is_finite() {
            self.origin = Some(p);
        }
    }

    /// The origin in the world (the world's origin until anchored).
    pub fn origin(&self) -> DVec3 {
        self.origin.unwrap_or(DVec3::ZERO)
    }

    /// Whether it has been anchored.
    pub fn is_anchored(&self) -> bool {
        self.origin.is_some()
    }

    /// A world point in the site frame, as f32 (the difference is taken in f64).
    pub fn offset(&self, world: DVec3) -> Vec3 {
        (world - self.origin()).as_vec3()
    }
}

fn vector(v: DVec3) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn quaternion(q: DQuat) -> Quaternion {
    Quaternion {
        x: q.x,
        y: q.y,
        z: q.z,
        w: q.w,
    }
}

fn transform(parent: &str, child: &str, t: Rigid, stamp: Timestamp) -> FrameTransform {
    FrameTransform {
        timestamp: Some(stamp),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(vector(t.translation)),
        rotation: Some(quaternion(t.rotation)),
    }
}

/// The tree at one instant: world → site → vehicle → tilt_unit → lidar. `vehicle` is the
/// machine's pose in the world (vehicle → world), `tilt` the tilt unit's angle (rad, > 0 nose
/// down, about the unit's y axis).
pub fn tree(
    site: &Site,
    vehicle: Rigid,
    tilt: f64,
    mount: &MountParams,
    stamp: Timestamp,
) -> FrameTransforms {
    let axis = match mount.tilt_axis_quaternion {
        Some([x, y, z, w]) => DQuat::from_xyzw(x, y, z, w).normalize(),
        None => rpy_deg(mount.tilt_axis_rpy_deg),
    };
    let tilt_unit = Rigid {
        rotation: axis * DQuat::from_rotation_y(tilt),
        translation: DVec3::from(mount.tilt_axis_position),
    };
    let lidar = Rigid {
        rotation: rpy_deg(mount.lidar_rpy_deg),
        translation: DVec3::from(mount.lidar_position),
    };
    let in_site = Rigid {
        rotation: vehicle.rotation,
        translation: vehicle.translation - site.origin(),
    };
    FrameTransforms {
        transforms: vec![
            transform(
                names::WORLD,
                names::SITE,
                Rigid {
                    rotation: DQuat::IDENTITY,
                    translation: site.origin(),
                },
                stamp,
            ),
            transform(names::SITE, names::VEHICLE, in_site, stamp),
            transform(names::VEHICLE, names::TILT_UNIT, tilt_unit, stamp),
            transform(names::TILT_UNIT, names::LIDAR, lidar, stamp),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scorer::geometry::Mount;

    fn apply(t: &FrameTransform, p: DVec3) -> DVec3 {
        let r = t.rotation.as_ref().unwrap();
        let v = t.translation.as_ref().unwrap();
        DQuat::from_xyzw(r.x, r.y, r.z, r.w) * p + DVec3::new(v.x, v.y, v.z)
    }

    #[test]
    fn the_tree_puts_a_beam_where_the_scorer_does() {
        // A machine at UTM-sized coordinates turned 30°, the unit tilted 0.3 rad, a lidar offset.
        let mount = MountParams {
            tilt_axis_position: [0.4, -0.2, 3.0],
            tilt_axis_rpy_deg: [0.0, 2.0, 5.0],
            lidar_position: [0.05, 0.0, 0.1],
            lidar_rpy_deg: [1.0, 0.0, 0.0],
            ..Default::default()
        };
        let vehicle = Rigid {
            rotation: DQuat::from_rotation_z(30f64.to_radians()),
            translation: DVec3::new(512_345.6, 6_543_210.9, 120.0),
        };
        let mut site = Site::default();
        site.anchor(DVec3::new(512_300.0, 6_543_200.0, 118.0));
        site.anchor(DVec3::ZERO);
        let tilt = 0.3;
        let tree = tree(&site, vehicle, tilt, &mount, Timestamp::new(1, 0));
        let names: Vec<_> = tree
            .transforms
            .iter()
            .map(|t| (t.parent_frame_id.as_str(), t.child_frame_id.as_str()))
            .collect();
        assert_eq!(
            names,
            [
                ("world", "site"),
                ("site", "vehicle"),
                ("vehicle", "tilt_unit"),
                ("tilt_unit", "lidar")
            ]
        );
        // A beam 7 m out at 20° in the lidar's plane, through the tree to the world…
        let (r, theta) = (7.0, 20f64.to_radians());
        let mut p = DVec3::new(r * theta.cos(), r * theta.sin(), 0.0);
        for t in tree.transforms.iter().rev() {
            p = apply(t, p);
        }
        // …lands where the scorer's mount and the pose put it.
        let scorer =
            vehicle.apply(Mount::new(&mount).to_vehicle(r, theta.cos(), theta.sin(), tilt));
        assert!((p - scorer).length() < 1e-6, "{p} vs {scorer}");
        assert!((site.offset(scorer) - (scorer - site.origin()).as_vec3()).length() < 1e-3);
    }
}
