//! What a rig's match stage reads (see `matching.rs`), built once with the rig, and what its
//! learned heading reads (`heading.rs`): the motion
//! index as the runtime searches it, the tracker space of the rig's world, where the trackers
//! are among the effectors and which joints play the leg slots.

use std::sync::Arc;

use super::settings::RigSettings;
use crate::character::{Character, Slot};
use crate::database::PoseDatabase;
use crate::roles::{LimbPart, Side};
use crate::tracking::{HeadingModel, MatchIndex, TrackerSpace, LEG_SLOTS};

/// What a rig's match stage reads: the index, the tracker space, where its trackers are among
/// the effectors and which body joints play the leg slots.
#[derive(Debug)]
pub struct Matcher {
    pub(super) index: Arc<MatchIndex>,
    pub(super) space: TrackerSpace,
    /// The head's, the right hand's and the left hand's effector places.
    pub(super) trackers: [usize; 3],
    pub(super) legs: [Option<usize>; 8],
}

/// The head's, the right hand's and the left hand's places among `effectors` (joints of
/// `character`'s body); None unless all three are effectors.
pub(super) fn tracker_places(character: &Character, effectors: &[usize]) -> Option<[usize; 3]> {
    let body = character.body();
    let place = |slot| {
        let j = body.slot(slot)?;
        effectors.iter().position(|&e| e == j)
    };
    Some([
        place(Slot::Head)?,
        place(Slot::Limb(LimbPart::Hand, Side::Right))?,
        place(Slot::Limb(LimbPart::Hand, Side::Left))?,
    ])
}

impl Matcher {
    /// The matcher of a rig's parts (its settings, database, character and effector joints),
    /// None unless motion matching is on, the database has a motion index, the body is full and
    /// the head and both hands are effectors.
    pub(super) fn of(
        settings: &RigSettings,
        db: &PoseDatabase,
        character: &Character,
        effectors: &[usize],
    ) -> Option<Matcher> {
        if !(settings.full_body && settings.motion_matching) {
            return None;
        }
        let index = db.match_index()?;
        let body = character.body();
        let trackers = tracker_places(character, effectors)?;
        let floor = settings.floor_cm / character.skeleton().cm_per_unit();
        let space = TrackerSpace::of(character, db.body_size_cm(), floor);
        Some(Matcher {
            index,
            space,
            trackers,
            legs: LEG_SLOTS.map(|s| body.slot(s)),
        })
    }

    /// The foot and toe joints of side `side` (0 left, 1 right).
    pub(super) fn foot_joints(&self, side: usize) -> (Option<usize>, Option<usize>) {
        (self.legs[4 * side + 2], self.legs[4 * side + 3])
    }

    /// Rig units per centimetre at the library's body size.
    pub(super) fn space_units_per_cm(&self) -> f64 {
        self.space.units_per_cm()
    }
}

/// What a rig's learned heading reads.
#[derive(Debug)]
pub struct HeadingRig {
    pub(super) model: HeadingModel,
    pub(super) rate_hz: f64,
    pub(super) space: TrackerSpace,
    /// The head's, the right hand's and the left hand's effector places.
    pub(super) trackers: [usize; 3],
}

impl HeadingRig {
    /// None unless `learned_heading` is on, the body is full, the database's motion index has a
    /// heading model and the head and both hands are effectors.
    pub(super) fn of(
        settings: &RigSettings,
        db: &PoseDatabase,
        character: &Character,
        effectors: &[usize],
    ) -> Option<HeadingRig> {
        if !(settings.full_body && settings.learned_heading) {
            return None;
        }
        let header = &db.motion_index()?.header;
        let model = header.heading.clone()?;
        let floor = settings.floor_cm / character.skeleton().cm_per_unit();
        Some(HeadingRig {
            model,
            rate_hz: header.rate_hz,
            space: TrackerSpace::of(character, db.body_size_cm(), floor),
            trackers: tracker_places(character, effectors)?,
        })
    }
}
