//! Which attack pose is chosen, sweep after sweep, without jumping.
//!
//! The chosen pose is followed by its successor in each new sweep: the candidate within the
//! distance and heading gates that is nearest in both together ([`place_gap`]). It changes only when
//! - a challenger (the sweep's best candidate, if it is not the successor) beats the successor's
//!   score by the margin for M consecutive sweeps (the same challenger: each sweep's challenger must
//!   be within the gates of the last one), or
//!
//!   The margin is relative: a fraction of the score's scale, the magnitude of the sweep's best
//!   score. A held choice that falls behind the best by more than `max-deficit` (a larger
//!   fraction) moves to the best pose at its place (within the gates) if that one is within
//!   `max-deficit`, keeping its track, and is replaced at once if not: holding it would publish a
//!   clearly worse pose. An absolute margin is meaningless across methods and scenes (D's scores are a few
//!   hundredths, so a margin of 0.05 held the first choice for ever, up to a third below the
//!   best), and the scale of a relative one follows the scene: near-ties (within the margin)
//!   never flip, and a clearly better pose takes over after M sweeps.
//!
//! - the chosen pose is gone: no successor for more than `unseen-sweeps` sweeps (it left the view;
//!   until then it is held from its last sighting, unless the best is clearly better than it was),
//!   or the successor's trajectory holds less than `gone-volume-fraction` of the volume it held
//!   when chosen (its material was scooped).

//!
//! A first choice (at the start, after a reset or a rebase) waits until one place has scored within
//! the margin of each sweep's best for `confirm-sweeps` consecutive sweeps. The first sweeps of a
//! cloud see the piles from afar and in part: a far flank can come out best from the few points
//! on it and fall behind as the machine closes in, and choosing it would cost a jump later.

use crate::params::HysteresisParams;
use glam::DVec2;

/// What the chooser needs of a candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position, world xy.
    pub position: DVec2,
    /// Heading, rad, world.
    pub heading: f64,
    /// Score.
    pub score: f64,
    /// Pile volume in its trajectory, m³.
    pub volume: f64,
    /// How far off the line of sight from the vehicle its heading is, rad (0 to π; 0 when the
    /// vehicle is not known): how squarely the sweep saw the face it attacks.
    pub view: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Chosen {
    pose: Pose,
    volume_when_chosen: f64,
    track: u32,
    /// Consecutive sweeps it has had no successor in (held from its last sighting).
    unseen: u32,
}

/// What a sweep saw of the chosen pose's place, when no candidate was there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlaceView {
    /// Its trajectory was seen (in `min-coverage` of its columns), with no candidate on it.
    Seen,
    /// It lies within the sweep's view but was not seen: to the side of a nodding scanner,
    /// behind something.
    Hidden,
    /// It lies beyond everything the sweep saw (the machine moved on, a position jump).
    Away,
}

/// Why the choice changed, for the log: a person asking "why did it move?" wants the rule that
/// fired, not only that it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// A first choice: one place held within the margin of the best for `confirm-sweeps` sweeps.
    First,
    /// A challenger beat the choice by the margin for `sweeps` sweeps in a row.
    Challenger,
    /// The choice, and every pose at its place (within the gates), fell behind the best by more
    /// than `max-deficit`.
    FellBehind,
    /// No candidate where the choice was, and no hold (`unseen-sweeps` 0, or the best clearly
    /// better than the choice's last score).
    NoSuccessor,
    /// Its place was seen with no candidate on it for more than `unseen-sweeps` sweeps.
    SeenEmpty,
    /// Its place lies beyond everything the sweep saw (the machine moved on, a position jump).
    Away,
    /// Its successor's trajectory holds less than `gone-volume-fraction` of what it held.
    Scooped,
}

impl Change {
    /// The rule in a few words, for the log line that announces the new choice.
    pub fn describe(self) -> &'static str {
        match self {
            Change::First => "a first choice",
            Change::Challenger => "a challenger beat the choice by the margin for `sweeps` sweeps",
            Change::FellBehind => {
                "the choice and its place fell behind the best by more than `max-deficit`"
            }
            Change::NoSuccessor => "no candidate where the choice was",
            Change::SeenEmpty => {
                "the choice's place was seen with no candidate for `unseen-sweeps` sweeps"
            }
            Change::Away => "the choice's place is out of the sweep's view",
            Change::Scooped => "the choice's material was scooped out",
        }
    }
}

/// The outcome of one sweep.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Choice {
    /// Index of the chosen candidate in the sweep's list.
    pub index: Option<usize>,
    /// The choice changed this sweep (a first choice, a challenger won, or the old one was gone).
    pub new: bool,
    /// A better-scoring candidate exists but hysteresis holds the chosen one.
    pub held: bool,
    /// The previous choice was gone (no successor, or its material scooped out).
    pub gone: bool,
    /// The chosen pose had no successor this sweep and is held from its last sighting
    /// ([`Chooser::chosen`]); `index` is then `None`. See `unseen-sweeps`.
    pub unseen: bool,
    /// The choice's own successor fell behind the best by more than `max-deficit`, and a better
    /// pose at its place (within the gates) took over, keeping the track.
    pub shifted: bool,
    /// Identifies the choice: bumped every time it changes.
    pub track: u32,
    /// Why it changed, when `new`.
    pub change: Option<Change>,
}

/// The chooser's state across sweeps.
#[derive(Debug, Clone, Default)]
pub struct Chooser {
    chosen: Option<Chosen>,
    challenger: Option<(Pose, u32)>,
    /// With nothing chosen: the place a first choice waits on, and the sweeps it has held.
    pending: Option<(Pose, u32)>,
    tracks: u32,
}

/// The smallest angle between two headings, rad.
pub fn heading_diff(a: f64, b: f64) -> f64 {
    ((a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs()
}

/// How unlike two places (world xy, heading rad) are, as one number: the position and the heading
/// difference, each over its gate, combined as a Euclidean length. `None` outside either gate.
///
/// The nearest match is the one with the smallest gap, not the nearest position: a foot point is
/// tried at several heading offsets, so the same point 10° off sits 0 m away, nearer than the same
/// heading a few centimetres along the foot. Matched by position alone, a held choice became its
/// own 10°-off variant (half its score on a cone) and was dropped for a place metres away.
pub fn place_gap(
    a: (DVec2, f64),
    b: (DVec2, f64),
    match_distance: f64,
    match_heading: f64,
) -> Option<f64> {
    let d = (a.0 - b.0).length();
    let h = heading_diff(a.1, b.1);
    if d > match_distance || h > match_heading {
        return None;
    }
    let rel = |x: f64, gate: f64| if gate > 0.0 { x / gate } else { 0.0 };
    Some(rel(d, match_distance).hypot(rel(h, match_heading)))
}

fn gap(a: &Pose, b: &Pose, p: &HysteresisParams) -> Option<f64> {
    place_gap(
        (a.position, a.heading),
        (b.position, b.heading),
        p.match_distance_m,
        p.match_heading_deg.to_radians(),
    )
}

fn within(a: &Pose, b: &Pose, p: &HysteresisParams) -> bool {
    gap(a, b, p).is_some()
}

impl Chooser {
    /// A chooser with nothing chosen.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the choice (a parameter change or a reset).
    pub fn reset(&mut self) {
        self.chosen = None;
        self.challenger = None;
        self.pending = None;
    }

    /// The chosen pose, if any.
    pub fn chosen(&self) -> Option<Pose> {
        self.chosen.map(|c| c.pose)
    }

    /// Chooses among this sweep's candidates, `ranked` best first, as if the chosen place were
    /// always in view (see [`Chooser::update_observing`]).
    pub fn update(&mut self, ranked: &[Pose], p: &HysteresisParams) -> Choice {
        self.update_observing(ranked, |_| PlaceView::Seen, p)
    }

    /// Chooses among this sweep's candidates, `ranked` best first. `view` says what this sweep
    /// saw of the chosen pose's place; it is asked only when the pose has no successor. A place
    /// within the view but hidden is held while it stays hidden (a nodding scanner sees little
    /// to its sides, so a machine driving along the face to the chosen place does not see it
    /// until it turns in); a place seen with no candidate on it is held for `unseen-sweeps`,
    /// then gone; a place beyond the view is gone at once.
    pub fn update_observing(
        &mut self,
        ranked: &[Pose],
        view: impl FnOnce(&Pose) -> PlaceView,
        p: &HysteresisParams,
    ) -> Choice {
        let Some(best) = ranked.first() else {
            let gone = self.chosen.is_some();
            self.reset();
            return Choice {
                gone,
                ..Choice::default()
            };
        };
        let successor_of = |pose: &Pose| {
            ranked
                .iter()
                .enumerate()
                .filter_map(|(i, k)| gap(k, pose, p).map(|g| (g, i, *k)))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, i, k)| (i, k))
        };
        if self.chosen.is_none() && p.confirm_sweeps > 1 {
            // A place seen squarely to start waiting on, if one is a near-tie of the best.
            let margin = p.first_margin * best.score.abs();
            let square = |k: &Pose| k.view <= p.first_max_view_deg.to_radians();
            let start = ranked
                .iter()
                .position(|k| square(k) && k.score >= best.score - margin)
                .unwrap_or(0);
            // The place a first choice waits on is a foot point: its pose nearest in position
            // within the gates, and of that foot point's heading offsets (which share its
            // position) the best-scoring, since `ranked` is best first and the first of equals
            // is taken. Once chosen, a pose is followed strictly (`successor_of`), so that it
            // does not hop between the offsets of one foot point. (Confirmed by the strict
            // successor, a first choice came late under load: the far-pile and ramp scoring
            // tests failed 2 runs in 3. By the best pose within the gates, it came early from
            // 20 m and jumped later: `pile-eval robustness` lost 0 jumps in 7 rows.)
            let pending = best_pending(self, &ranked[start]);
            let at_place = ranked
                .iter()
                .enumerate()
                .filter(|(_, k)| within(k, &pending, p))
                .min_by(|a, b| {
                    let da = (a.1.position - pending.position).length();
                    let db = (b.1.position - pending.position).length();
                    da.total_cmp(&db)
                })
                .map(|(i, k)| (i, *k));
            return self.confirm(ranked, start, at_place, p);
        }
        let successor = self
            .chosen
            .and_then(|c| successor_of(&c.pose).map(|(i, k)| (i, k, c)));
        let fresh = |this: &mut Chooser, i: usize, gone: bool, why: Change| {
            this.tracks += 1;
            this.chosen = Some(Chosen {
                pose: ranked[i],
                volume_when_chosen: ranked[i].volume,
                track: this.tracks,
                unseen: 0,
            });
            this.challenger = None;
            Choice {
                index: Some(i),
                new: true,
                gone,
                track: this.tracks,
                change: Some(why),
                ..Choice::default()
            }
        };
        let Some((si, succ, chosen)) = successor else {
            // No candidate where the choice was: out of view, or just not a candidate this sweep.
            // It is held from its last sighting while the sweeps do not see its place, and for
            // `unseen-sweeps` sweeps that see it with no candidate there, unless the best is
            // clearly better than it was; then it is gone. Dropped at once, a place that went out
            // of view as the machine turned to drive to it sent a planner across the pile and
            // back.
            if let Some(c) = self.chosen
                && p.unseen_sweeps > 0
                && best.score <= c.pose.score + p.max_deficit * best.score.abs()
            {
                let unseen = match view(&c.pose) {
                    PlaceView::Seen => c.unseen + 1,
                    PlaceView::Hidden => c.unseen,
                    PlaceView::Away => u32::MAX,
                };
                if unseen > p.unseen_sweeps {
                    let why = if unseen == u32::MAX {
                        Change::Away
                    } else {
                        Change::SeenEmpty
                    };
                    return fresh(self, 0, true, why);
                }
                self.chosen = Some(Chosen { unseen, ..c });
                self.challenger = None;
                return Choice {
                    held: true,
                    unseen: true,
                    track: c.track,
                    ..Choice::default()
                };
            }
            let gone = self.chosen.is_some();
            let why = if gone {
                Change::NoSuccessor
            } else {
                Change::First
            };
            return fresh(self, 0, gone, why);
        };
        if succ.volume < p.gone_volume_fraction * chosen.volume_when_chosen {
            // Scooped out: pick again among the rest (not the hollowed spot itself).
            let other = ranked
                .iter()
                .position(|k| !within(k, &chosen.pose, p))
                .unwrap_or(0);
            return fresh(self, other, true, Change::Scooped);
        }
        let deficit = p.max_deficit * best.score.abs();
        // A held choice that has fallen clearly behind (by more than `max-deficit` of the best)
        // is no longer worth holding. But first its place: the best pose within the gates of it
        // (`ranked` is best first), often a neighbouring foot point or heading a few centimetres
        // or degrees over, takes its place if it is within the deficit. A sweep's scores move by
        // 10–15 % at one pose (the scan lines fall differently on it), and of the choices that
        // fell behind on the approach 8 in 9 had such a neighbour; dropped, each was a jump of
        // metres to the far best and back later.
        let (si, succ, shifted) = if si != 0 && best.score > succ.score + deficit {
            match ranked
                .iter()
                .enumerate()
                .find(|(_, k)| within(k, &chosen.pose, p))
            {
                Some((i, k)) if best.score <= k.score + deficit => (i, *k, i != si),
                _ => return fresh(self, 0, false, Change::FellBehind),
            }
        } else {
            (si, succ, false)
        };
        self.chosen = Some(Chosen {
            pose: succ,
            unseen: 0,
            ..chosen
        });
        let margin = p.margin * best.score.abs();
        if si == 0 || best.score <= succ.score + margin {
            self.challenger = None;
            return Choice {
                index: Some(si),
                held: si != 0,
                shifted,
                track: chosen.track,
                ..Choice::default()
            };
        }
        let count = match self.challenger {
            Some((c, n)) if within(best, &c, p) => n + 1,
            _ => 1,
        };
        if count >= p.sweeps {
            return fresh(self, 0, false, Change::Challenger);
        }
        self.challenger = Some((*best, count));
        Choice {
            index: Some(si),
            held: true,
            shifted,
            track: chosen.track,
            ..Choice::default()
        }
    }
}

/// The place a first choice waits on, or this sweep's best if none.
fn best_pending(c: &Chooser, best: &Pose) -> Pose {
    c.pending.map_or(*best, |(q, _)| q)
}

impl Chooser {
    /// With nothing chosen: the pending place's best pose (`succ`) counts a sweep if it scores
    /// within the margin of the best (and is seen squarely, when a near-tie of the best is), and
    /// is chosen once it has `confirm-sweeps` of them; else `ranked[start]` starts waiting: the
    /// best near-tie seen squarely, or the best.
    fn confirm(
        &mut self,
        ranked: &[Pose],
        start: usize,
        succ: Option<(usize, Pose)>,
        p: &HysteresisParams,
    ) -> Choice {
        let best = ranked[0];
        let margin = p.first_margin * best.score.abs();
        let square = |k: &Pose| k.view <= p.first_max_view_deg.to_radians();
        let counts =
            |k: &Pose| k.score >= best.score - margin && (square(k) || !square(&ranked[start]));
        let (index, pose, count) = match (self.pending, succ) {
            (Some((_, n)), Some((i, k))) if counts(&k) => (i, k, n + 1),
            _ => (start, ranked[start], 1),
        };
        if count < p.confirm_sweeps {
            self.pending = Some((pose, count));
            return Choice::default();
        }
        self.pending = None;
        self.tracks += 1;
        self.chosen = Some(Chosen {
            pose,
            volume_when_chosen: pose.volume,
            track: self.tracks,
            unseen: 0,
        });
        self.challenger = None;
        Choice {
            index: Some(index),
            new: true,
            track: self.tracks,
            change: Some(Change::First),
            ..Choice::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, score: f64) -> Pose {
        Pose {
            position: DVec2::new(x, 0.0),
            heading: 0.0,
            score,
            volume: 1.0,
            view: 0.0,
        }
    }

    /// The defaults, a first choice made at once (what these tests are not about).
    fn at_once() -> HysteresisParams {
        HysteresisParams {
            confirm_sweeps: 1,
            ..HysteresisParams::default()
        }
    }

    /// A margin of 10 %, a deficit of 20 % and 3 sweeps, a first choice at once.
    fn with_deficit() -> HysteresisParams {
        HysteresisParams {
            margin: 0.1,
            max_deficit: 0.2,
            sweeps: 3,
            ..at_once()
        }
    }

    fn ranked(mut v: Vec<Pose>) -> Vec<Pose> {
        v.sort_by(|a, b| b.score.total_cmp(&a.score));
        v
    }

    #[test]
    fn a_challenger_must_win_by_the_margin_for_m_sweeps() {
        let p = HysteresisParams {
            margin: 0.1,
            sweeps: 3,
            ..at_once()
        };
        let mut c = Chooser::new();
        let first = c.update(&ranked(vec![pose(0.0, 1.0), pose(5.0, 0.9)]), &p);
        assert!(first.new && first.index == Some(0));
        assert_eq!(first.change, Some(Change::First));
        // The other one is better, but within the margin: held, no count.
        let r = ranked(vec![pose(0.05, 1.0), pose(5.0, 1.05)]);
        let ch = c.update(&r, &p);
        assert!(!ch.new && ch.held && r[ch.index.unwrap()].position.x == 0.05);
        // Better by more than the margin: two sweeps held, the third switches.
        for sweep in 0..3 {
            let r = ranked(vec![
                pose(0.0, 1.0),
                pose(5.0 + 0.01 * f64::from(sweep), 1.2),
            ]);
            let ch = c.update(&r, &p);
            assert_eq!(ch.new, sweep == 2, "sweep {sweep}: {ch:?}");
            assert_eq!(ch.change, (sweep == 2).then_some(Change::Challenger));
            assert_eq!(r[ch.index.unwrap()].position.x > 4.0, sweep == 2);
        }
        assert!((c.chosen().unwrap().position.x - 5.02).abs() < 1e-12);
    }

    #[test]
    fn the_margin_is_relative_to_the_scores_scale() {
        // Scores of a few hundredths (D's) and of tens behave alike: a challenger 5 % better is a
        // near-tie under a 10 % margin and never takes over; one 15 % better takes over in M.
        let p = HysteresisParams {
            margin: 0.1,
            max_deficit: 10.0,
            sweeps: 3,
            ..at_once()
        };
        for scale in [0.04, 40.0] {
            let mut c = Chooser::new();
            c.update(&[pose(0.0, scale)], &p);
            for sweep in 0..20 {
                let ch = c.update(&ranked(vec![pose(0.0, scale), pose(5.0, 1.05 * scale)]), &p);
                assert!(!ch.new && ch.held, "scale {scale}, sweep {sweep}: {ch:?}");
            }
            let switched: Vec<bool> = (0..3)
                .map(|_| {
                    c.update(&ranked(vec![pose(0.0, scale), pose(5.0, 1.15 * scale)]), &p)
                        .new
                })
                .collect();
            assert_eq!(switched, [false, false, true], "scale {scale}");
            assert_eq!(c.chosen().unwrap().position.x, 5.0);
        }
        // Negative scores (sideload above convexity): the magnitude is the scale.
        let mut c = Chooser::new();
        c.update(&[pose(0.0, -1.0)], &p);
        let ch = c.update(&ranked(vec![pose(0.0, -1.0), pose(5.0, -0.95)]), &p);
        assert!(ch.held && !ch.new);
        for _ in 0..2 {
            assert!(
                !c.update(&ranked(vec![pose(0.0, -1.0), pose(5.0, -0.8)]), &p)
                    .new
            );
        }
        assert!(
            c.update(&ranked(vec![pose(0.0, -1.0), pose(5.0, -0.8)]), &p)
                .new
        );
    }

    #[test]
    fn a_choice_clearly_behind_is_dropped_at_once() {
        let p = with_deficit();
        let mut c = Chooser::new();
        c.update(&[pose(0.0, 1.0)], &p);
        // 15 % behind: held (a challenge begins); 25 % behind a challenger elsewhere: replaced.
        let ch = c.update(&ranked(vec![pose(0.0, 0.85), pose(5.0, 1.0)]), &p);
        assert!(ch.held && !ch.new);
        let ch = c.update(&ranked(vec![pose(0.0, 0.75), pose(-5.0, 1.0)]), &p);
        assert!(ch.new && !ch.gone, "{ch:?}");
        assert_eq!(ch.change, Some(Change::FellBehind));
        assert_eq!(c.chosen().unwrap().position.x, -5.0);
    }

    #[test]
    fn a_choice_that_dips_moves_to_a_better_pose_at_its_place() {
        // The held pose's own successor scores 30 % below the best one sweep (the scan lines fell
        // badly on it), but its neighbour 0.2 m along the foot is within `max-deficit`: the
        // choice moves there and keeps its track, and the best across the pile does not take
        // over. With no such neighbour it is replaced.
        let p = with_deficit();
        let mut c = Chooser::new();
        let track = c.update(&[pose(0.0, 1.0)], &p).track;
        let r = ranked(vec![pose(0.0, 0.7), pose(0.2, 0.85), pose(-5.0, 1.0)]);
        let ch = c.update(&r, &p);
        assert!(
            !ch.new && ch.held && ch.shifted && ch.track == track,
            "{ch:?}"
        );
        assert_eq!(r[ch.index.unwrap()].position.x, 0.2);
        assert_eq!(c.chosen().unwrap().position.x, 0.2);
        // Followed from there: the next sweep's successor of 0.2 is 0.25, not the old 0.0.
        let r = ranked(vec![pose(0.0, 0.9), pose(0.25, 0.9), pose(-5.0, 1.0)]);
        let ch = c.update(&r, &p);
        assert!(!ch.new && !ch.shifted && ch.track == track, "{ch:?}");
        assert_eq!(r[ch.index.unwrap()].position.x, 0.25);
        // Its whole place behind: the best takes over.
        let r = ranked(vec![pose(0.25, 0.7), pose(0.5, 0.75), pose(-5.0, 1.0)]);
        let ch = c.update(&r, &p);
        assert!(ch.new && ch.change == Some(Change::FellBehind), "{ch:?}");
        assert_eq!(c.chosen().unwrap().position.x, -5.0);
    }

    #[test]
    fn an_interrupted_challenge_starts_over() {
        let p = HysteresisParams {
            margin: 0.1,
            max_deficit: 10.0,
            sweeps: 2,
            ..at_once()
        };
        let mut c = Chooser::new();
        c.update(&[pose(0.0, 1.0)], &p);
        c.update(&ranked(vec![pose(0.0, 1.0), pose(5.0, 1.5)]), &p);
        // A different challenger elsewhere: the count restarts.
        let ch = c.update(&ranked(vec![pose(0.0, 1.0), pose(-5.0, 1.5)]), &p);
        assert!(!ch.new && ch.held);
        let ch = c.update(&ranked(vec![pose(0.0, 1.0), pose(-5.0, 1.5)]), &p);
        assert!(ch.new);
    }

    #[test]
    fn a_held_choice_follows_its_successor_as_it_drifts() {
        // Each sweep the chosen spot moves by 0.4 of the match distance: always a successor of
        // the last one, yet after ten sweeps four match distances from where it was first chosen.
        let p = at_once();
        let step = 0.4 * p.match_distance_m;
        let mut c = Chooser::new();
        let track = c.update(&[pose(0.0, 1.0)], &p).track;
        for sweep in 1..=10 {
            let x = step * f64::from(sweep);
            let ch = c.update(&ranked(vec![pose(x, 1.0), pose(-20.0, 0.5)]), &p);
            assert!(
                !ch.new && !ch.gone && ch.track == track,
                "sweep {sweep}: {ch:?}"
            );
            assert!((c.chosen().unwrap().position.x - x).abs() < 1e-12);
        }
    }

    #[test]
    fn a_held_choice_keeps_its_heading_not_its_nearest_variant() {
        // Each foot point is tried at 0° and ±10°. The chosen 0° pose's successor is the 0° pose
        // 5 cm along the foot, not the 10°-off variant at the same point (0 m away), which scores
        // half as much and, held, would fall behind by more than `max-deficit` and be dropped
        // for a place across the pile.
        let p = at_once();
        let at = |x: f64, y: f64, deg: f64, score: f64| Pose {
            position: DVec2::new(x, y),
            heading: deg.to_radians(),
            score,
            volume: 1.0,
            view: 0.0,
        };
        let mut c = Chooser::new();
        let track = c.update(&[at(8.0, 2.0, 0.0, 1.0)], &p).track;
        for sweep in 0..10 {
            let y = 2.0 + 0.05 * f64::from(sweep % 2);
            let r = ranked(vec![
                at(8.0, -2.0, 0.0, 1.05),
                at(8.0, y + 0.05, 0.0, 1.0),
                at(8.0, y, 10.0, 0.5),
                at(8.0, y, -10.0, 0.5),
            ]);
            let ch = c.update(&r, &p);
            assert!(!ch.new && ch.track == track, "sweep {sweep}: {ch:?}");
            assert_eq!(r[ch.index.unwrap()].heading, 0.0, "sweep {sweep}");
        }
    }

    #[test]
    fn a_first_choice_s_place_holds_by_its_best_heading_offset() {
        // The place waited on is a foot point, whichever of its heading offsets scores: the 0°
        // pose drops to half, its 10° one stays level with the best, so the place has held.
        let p = HysteresisParams {
            confirm_sweeps: 2,
            ..HysteresisParams::default()
        };
        let at = |x: f64, deg: f64, score: f64| Pose {
            position: DVec2::new(x, 0.0),
            heading: deg.to_radians(),
            score,
            volume: 1.0,
            view: 0.0,
        };
        let mut c = Chooser::new();
        assert_eq!(
            c.update(&[at(0.0, 0.0, 1.0), at(5.0, 0.0, 0.95)], &p),
            Choice::default()
        );
        let r = ranked(vec![
            at(5.0, 0.0, 1.0),
            at(0.0, 10.0, 0.98),
            at(0.0, 0.0, 0.5),
        ]);
        let ch = c.update(&r, &p);
        assert!(ch.new, "{ch:?}");
        let chosen = r[ch.index.unwrap()];
        assert_eq!((chosen.position.x, chosen.score), (0.0, 0.98));
    }

    #[test]
    fn the_gap_weighs_position_and_heading_each_against_its_gate() {
        let g = |d: f64, deg: f64| {
            place_gap(
                (DVec2::ZERO, 0.0),
                (DVec2::new(d, 0.0), deg.to_radians()),
                0.5,
                15f64.to_radians(),
            )
        };
        assert!((g(0.3, 0.0).unwrap() - 0.6).abs() < 1e-12);
        assert!((g(0.0, 9.0).unwrap() - 0.6).abs() < 1e-12);
        assert!((g(0.3, 12.0).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(g(0.51, 0.0), None);
        assert_eq!(g(0.0, 15.1), None);
        // Headings wrap: 359° and 1° are 2° apart.
        let wrap = place_gap(
            (DVec2::ZERO, 359f64.to_radians()),
            (DVec2::ZERO, 1f64.to_radians()),
            0.5,
            15f64.to_radians(),
        );
        assert!((wrap.unwrap() - 2.0 / 15.0).abs() < 1e-9);
    }

    #[test]
    fn an_unseen_choice_is_held_for_unseen_sweeps_then_gone() {
        let p = HysteresisParams {
            unseen_sweeps: 2,
            ..at_once()
        };
        let mut c = Chooser::new();
        let t0 = c.update(&[pose(0.0, 1.0), pose(3.0, 0.9)], &p).track;
        // Not a candidate for two sweeps: held from its last sighting, no index, same track.
        for sweep in 0..2 {
            let ch = c.update(&[pose(3.0, 0.95)], &p);
            assert!(
                ch.unseen && ch.held && !ch.new && !ch.gone && ch.index.is_none(),
                "sweep {sweep}: {ch:?}"
            );
            assert_eq!((ch.track, c.chosen().unwrap().position.x), (t0, 0.0));
        }
        // Seen again: followed as before, and the count starts over.
        let ch = c.update(&ranked(vec![pose(0.05, 1.0), pose(3.0, 0.95)]), &p);
        assert!(!ch.unseen && !ch.new && ch.index == Some(0) && ch.track == t0);
        for _ in 0..2 {
            assert!(c.update(&[pose(3.0, 0.95)], &p).unseen);
        }
        // A third sweep unseen: gone, the best of what is left.
        let ch = c.update(&[pose(3.0, 0.95)], &p);
        assert!(
            ch.new && ch.gone && !ch.unseen && ch.track == t0 + 1,
            "{ch:?}"
        );
        assert_eq!(ch.change, Some(Change::SeenEmpty));
        // A best clearly better than the unseen choice's last score takes over at once.
        let t1 = c.update(&[pose(10.0, 1.0)], &p).track;
        let ch = c.update(&[pose(20.0, 1.3)], &p);
        assert!(ch.new && ch.gone && ch.track == t1 + 1, "{ch:?}");
        assert_eq!(ch.change, Some(Change::NoSuccessor));
        assert_eq!(c.chosen().unwrap().position.x, 20.0);
    }

    #[test]
    fn a_choice_out_of_view_is_held_until_its_place_is_seen() {
        let p = HysteresisParams {
            unseen_sweeps: 2,
            ..at_once()
        };
        let mut c = Chooser::new();
        let t0 = c.update(&[pose(0.0, 1.0), pose(3.0, 0.9)], &p).track;
        // Ten sweeps that do not see its place: held through all of them.
        for sweep in 0..10 {
            let ch = c.update_observing(&[pose(3.0, 0.95)], |_| PlaceView::Hidden, &p);
            assert!(ch.unseen && ch.track == t0, "sweep {sweep}: {ch:?}");
        }
        // Seen, with no candidate there: two sweeps more, then gone.
        for _ in 0..2 {
            assert!(
                c.update_observing(&[pose(3.0, 0.95)], |_| PlaceView::Seen, &p)
                    .unseen
            );
        }
        let ch = c.update_observing(&[pose(3.0, 0.95)], |_| PlaceView::Seen, &p);
        assert!(ch.gone && ch.new && ch.track == t0 + 1, "{ch:?}");
        assert_eq!(ch.change, Some(Change::SeenEmpty));
        // Beyond the view (the machine moved on): gone at once.
        let ch = c.update_observing(&[pose(30.0, 0.95)], |_| PlaceView::Away, &p);
        assert!(ch.gone && ch.new && ch.track == t0 + 2, "{ch:?}");
        assert_eq!(ch.change, Some(Change::Away));
    }

    #[test]
    fn gone_by_leaving_the_view_or_by_scooping() {
        let p = HysteresisParams {
            unseen_sweeps: 0,
            ..at_once()
        };
        let mut c = Chooser::new();
        let t0 = c.update(&[pose(0.0, 1.0), pose(3.0, 0.5)], &p).track;
        // It left the view, and is not held unseen: the best of what is left, at once.
        let ch = c.update(&[pose(3.0, 0.5)], &p);
        assert!(ch.new && ch.gone && ch.track == t0 + 1);
        assert_eq!(ch.change, Some(Change::NoSuccessor));
        // Its material is scooped: the successor holds a fifth of the volume.
        let mut scooped = pose(3.0, 0.9);
        scooped.volume = 0.2;
        let ch = c.update(&ranked(vec![scooped, pose(8.0, 0.4)]), &p);
        assert!(ch.new && ch.gone);
        assert_eq!(ch.change, Some(Change::Scooped));
        assert_eq!(c.chosen().unwrap().position.x, 8.0, "not the hollowed spot");
        // Nothing at all: no choice.
        let ch = c.update(&[], &p);
        assert!(ch.index.is_none() && ch.gone);
    }

    #[test]
    fn a_first_choice_counts_near_ties_by_first_margin_and_a_challenger_beats_margin() {
        let p = HysteresisParams {
            margin: 0.15,
            first_margin: 0.1,
            confirm_sweeps: 2,
            sweeps: 1,
            max_deficit: 0.2,
            ..HysteresisParams::default()
        };
        let mut c = Chooser::new();
        // The first choice waits on the best; next sweep it is 12 % behind, beyond first-margin:
        // the wait starts over on the new best (under margin alone it would have held).
        assert_eq!(
            c.update(&ranked(vec![pose(0.0, 1.0), pose(10.0, 0.88)]), &p)
                .index,
            None
        );
        assert_eq!(
            c.update(&ranked(vec![pose(10.05, 1.0), pose(0.05, 0.88)]), &p)
                .index,
            None
        );
        let wide = HysteresisParams {
            first_margin: 0.15,
            ..p.clone()
        };
        let mut w = Chooser::new();
        let _ = w.update(&ranked(vec![pose(0.0, 1.0), pose(10.0, 0.88)]), &wide);
        let r = ranked(vec![pose(10.05, 1.0), pose(0.05, 0.88)]);
        let ch = w.update(&r, &wide);
        assert_eq!(r[ch.index.unwrap()].position.x, 0.05, "{ch:?}");
        // The place that held is chosen…
        let r = ranked(vec![pose(10.1, 1.0), pose(0.1, 0.9)]);
        let ch = c.update(&r, &p);
        assert!(ch.new && r[ch.index.unwrap()].position.x == 10.1, "{ch:?}");
        // …held while 12 % behind (within margin), replaced once a challenger beats it by 16 %.
        let r = ranked(vec![pose(0.1, 1.0), pose(10.1, 0.88)]);
        let ch = c.update(&r, &p);
        assert!(ch.held && r[ch.index.unwrap()].position.x == 10.1, "{ch:?}");
        let r = ranked(vec![pose(0.1, 1.0), pose(10.1, 0.84)]);
        let ch = c.update(&r, &p);
        assert!(ch.new && r[ch.index.unwrap()].position.x == 0.1, "{ch:?}");
        assert_eq!(ch.change, Some(Change::Challenger));
    }

    #[test]
    fn a_first_choice_waits_for_a_place_that_holds() {
        let p = HysteresisParams {
            margin: 0.1,
            confirm_sweeps: 2,
            ..HysteresisParams::default()
        };
        let mut c = Chooser::new();
        // A far flank comes out best from the first sweep's few points: nothing chosen yet.
        let ch = c.update(&ranked(vec![pose(10.0, 1.2), pose(0.0, 1.0)]), &p);
        assert_eq!(ch, Choice::default());
        // Next sweep it has fallen behind by more than the margin: the new best waits instead.
        let ch = c.update(&ranked(vec![pose(10.1, 0.85), pose(0.1, 1.0)]), &p);
        assert_eq!(ch.index, None);
        // The waiting place holds within the margin, though a near-tie is a little better: chosen.
        let r = ranked(vec![pose(0.15, 0.95), pose(10.1, 1.0)]);
        let ch = c.update(&r, &p);
        assert!(ch.new && !ch.held && ch.track == 1, "{ch:?}");
        assert_eq!(ch.change, Some(Change::First));
        assert_eq!(r[ch.index.unwrap()].position.x, 0.15);
        // From then on it is held as usual.
        let ch = c.update(&ranked(vec![pose(0.2, 0.97), pose(10.1, 1.0)]), &p);
        assert!(!ch.new && ch.held && ch.track == 1);
        // After a reset (a rebase, new settings) a first choice waits again.
        c.reset();
        assert_eq!(c.update(&[pose(0.2, 1.0)], &p).index, None);
        assert!(c.update(&[pose(0.2, 1.0)], &p).new);
        // With confirm-sweeps = 1, at once.
        let mut c = Chooser::new();
        let ch = c.update(&[pose(0.0, 1.0)], &at_once());
        assert!(ch.new && ch.change == Some(Change::First), "{ch:?}");
    }
}
