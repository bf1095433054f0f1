//! The machine's localisation: the true pose published (with the scene's pose errors), or the
//! poses another process publishes followed.

use super::*;

/// Publishes the machine's true pose 50 times a second, stamped on CLOCK_MONOTONIC at the sim time
/// it holds for (what a localisation system would publish).
pub(super) fn pose_loop(shared: &Arc<Shared>, prefix: &str) -> Result<(), String> {
    let node = shm_types::open::node(prefix).map_err(|e| e.to_string())?;
    let svc = shm_types::open::vehicle_pose(&node, shm_types::open::Limits::default())
        .map_err(|e| e.to_string())?;
    let publisher = svc
        .publisher_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let period = Duration::from_millis(20);
    let mut errors = PoseCorruptor::new(shared.cfg.scene.pose_errors, shared.cfg.seed);
    while !shared.stop.load(Ordering::SeqCst) {
        let pose = {
            let dev = shared.device();
            let t = dev.origin.elapsed().as_secs_f64();
            (dev.power_off_until.is_none() && t >= shared.cfg.poses_after_s).then(|| {
                let (p, yaw) = shared
                    .cfg
                    .path
                    .map_or((glam::DVec3::ZERO, 0.0), |path| path.at(t));
                let site = &shared.cfg.site;
                let (mut p, yaw) = (site.point(p), site.heading(yaw));
                if let Some((at, by)) = shared.cfg.pose_jump
                    && t >= at
                {
                    p += glam::DVec3::from(by);
                }
                // The localisation's errors (`[pose-errors]`): late, noisy, or none at all.
                let e = errors.publish(t, p, yaw)?;
                let q = glam::DQuat::from_rotation_z(e.heading);
                Some(shm_types::VehiclePose {
                    stamp_ns: dev.origin_ns + (e.stamp_s * 1e9) as u64,
                    position: e.position.to_array(),
                    orientation: [q.x, q.y, q.z, q.w],
                    position_sigma_m: 0.0,
                    flags: shm_types::pose_flags::VALID,
                })
            })
        };
        if let Some(p) = pose.flatten()
            && publisher.send_copy(p).is_ok()
        {
            shared.stats.poses_published.fetch_add(1, Ordering::Relaxed);
        }
        std::thread::sleep(period);
    }
    Ok(())
}

/// Reads the poses another process publishes (`follow_poses`) into the track the scanner rides on,
/// 50 times a second. Poses without `VALID`, with non-finite fields, or older than the newest are
/// left out, as the daemon leaves them out.
pub(super) fn follow_loop(shared: &Arc<Shared>, prefix: &str) -> Result<(), String> {
    let node = shm_types::open::node(prefix).map_err(|e| e.to_string())?;
    let svc = shm_types::open::vehicle_pose(&node, shm_types::open::Limits::default())
        .map_err(|e| e.to_string())?;
    let subscriber = svc
        .subscriber_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let site = shared.cfg.site;
    while !shared.stop.load(Ordering::SeqCst) {
        while let Ok(Some(sample)) = subscriber.receive() {
            let pose = *sample.payload();
            let finite = pose
                .position
                .iter()
                .chain(&pose.orientation)
                .all(|v| v.is_finite());
            if pose.flags & shm_types::pose_flags::VALID == 0 || !finite {
                continue;
            }
            let position = site.to_scene(glam::DVec3::from(pose.position));
            let yaw = crate::follow::yaw_of(pose.orientation) - site.yaw_deg.to_radians();
            if shared.track.push(TrackPose {
                stamp_ns: pose.stamp_ns,
                position,
                yaw,
            }) {
                shared.stats.poses_followed.fetch_add(1, Ordering::Relaxed);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}
